//! Recorded human crowds: pedestrians replayed from a trajectory file, as the ETH and UCY
//! recordings are distributed, and the `[replay]` table of a scenario file that names one.
//!
//! ```toml
//! [replay]
//! file = "eth/biwi_eth.txt"   # relative to the scenario file
//! seconds_per_frame = 0.04    # ETH's frame numbers count 25 video frames a second
//! offset_m = [5.0, 3.0]       # added to every point, after the rotation
//! start_s = "random"          # or seconds from the recording's first frame
//! rotate_deg = 90.0           # about the origin, counterclockwise (default 0)
//! max_speed_mps = 3.0         # fastest a walker may move between two rows (default 3)
//! ```
//!
//! A trajectory file holds whitespace-separated rows `frame id x y`: the frame and the
//! walker's id are whole numbers (written `780` or `780.0`), x and y are metres. Rows come in
//! frame order, the rows of one frame in any id order; blank lines are skipped. A row's time
//! is `(frame - first frame) * seconds_per_frame`, so a recording starts at 0 s, and its
//! point is the file's point rotated by `rotate_deg` about the origin, then moved by
//! `offset_m`. A walker is present from its first row to its last, moving in a straight line
//! at constant speed from each of its rows to the next.
//!
//! Nothing is repaired or dropped silently. A file of more than [`MAX_REPLAY_FILE_BYTES`] or
//! [`MAX_REPLAY_ROWS`] rows, a number that is not one (or is NaN or infinite), a frame above
//! [`MAX_REPLAY_FRAME`], a coordinate beyond [`MAX_REPLAY_COORDINATE_M`], a second row of one
//! walker in one frame, a frame below an earlier row's and a walker faster than
//! `max_speed_mps` ([`MAX_WALKER_SPEED_MPS`] by default) between two of its rows are errors naming the file and the line;
//! the table's numbers are bounded too, and its errors name the field.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::Deserialize;

use crate::ros_map::read_bounded;

/// Largest trajectory file read: 64 MiB, 64 bytes a row at [`MAX_REPLAY_ROWS`] (the ETH and
/// UCY files take 20 to 40 bytes a row and hold at most a few tens of thousands of rows).
pub const MAX_REPLAY_FILE_BYTES: u64 = 64 << 20;

/// Most rows a trajectory file may hold.
pub const MAX_REPLAY_ROWS: usize = 1_000_000;

/// Largest frame number a row may give (at 25 frames a second, 46 days).
pub const MAX_REPLAY_FRAME: u64 = 100_000_000;

/// Farthest a row's x or y may lie from the file's origin (m).
pub const MAX_REPLAY_COORDINATE_M: f64 = 10_000.0;

/// Largest offset a `[replay]` table may add to each coordinate (m).
pub const MAX_REPLAY_OFFSET_M: f64 = 10_000.0;

/// Longest time between two frames a `[replay]` table may state (s).
pub const MAX_SECONDS_PER_FRAME: f64 = 60.0;

/// Largest rotation a `[replay]` table may apply, either way (degrees).
pub const MAX_ROTATE_DEG: f64 = 360.0;

/// Fastest a walker may move between two of its consecutive rows by default (m/s): faster
/// than people walk, so a faster walker is an annotation error (two people under one id, a
/// lost track). A table may allow more with `max_speed_mps`, up to
/// [`MAX_ALLOWED_WALKER_SPEED_MPS`].
pub const MAX_WALKER_SPEED_MPS: f64 = 3.0;

/// The most a table's `max_speed_mps` may allow (m/s): a sprinter.
pub const MAX_ALLOWED_WALKER_SPEED_MPS: f64 = 10.0;

fn default_max_speed_mps() -> f64 {
    MAX_WALKER_SPEED_MPS
}

/// The stream of the run seed's ChaCha8 generator that draws a `"random"` start: apart from
/// the environment's set-up, crowd and noise streams (0, 1 and 2).
const START_STREAM: u64 = 3;

/// Where in the recording a run starts: `start_s` of the `[replay]` table.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ReplayStart {
    /// This many seconds after the recording's first frame.
    AtSeconds(f64),
    /// Drawn from the run seed (see [`Recording::random_start_s`]).
    Random,
}

impl<'de> Deserialize<'de> for ReplayStart {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        /// Visits a number of seconds or the string `"random"`.
        struct StartVisitor;
        impl serde::de::Visitor<'_> for StartVisitor {
            type Value = ReplayStart;
            fn expecting(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                write!(
                    f,
                    "a number of seconds from the recording's first frame or the string \"random\""
                )
            }
            fn visit_f64<E: serde::de::Error>(self, v: f64) -> Result<ReplayStart, E> {
                Ok(ReplayStart::AtSeconds(v))
            }
            fn visit_i64<E: serde::de::Error>(self, v: i64) -> Result<ReplayStart, E> {
                Ok(ReplayStart::AtSeconds(v as f64))
            }
            fn visit_u64<E: serde::de::Error>(self, v: u64) -> Result<ReplayStart, E> {
                Ok(ReplayStart::AtSeconds(v as f64))
            }
            fn visit_str<E: serde::de::Error>(self, v: &str) -> Result<ReplayStart, E> {
                if v == "random" {
                    Ok(ReplayStart::Random)
                } else {
                    Err(E::invalid_value(serde::de::Unexpected::Str(v), &self))
                }
            }
        }
        d.deserialize_any(StartVisitor)
    }
}

/// The `[replay]` table of a scenario file (see the module documentation).
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ReplayTable {
    /// The trajectory file, relative to the scenario file's folder.
    pub file: PathBuf,
    /// Time between two frames (s), in (0, [`MAX_SECONDS_PER_FRAME`]].
    pub seconds_per_frame: f64,
    /// Added to every point after the rotation (m), each within +-[`MAX_REPLAY_OFFSET_M`].
    #[serde(deserialize_with = "crate::arrays::exact")]
    pub offset_m: [f64; 2],
    /// Where in the recording a run starts.
    pub start_s: ReplayStart,
    /// Counterclockwise rotation about the origin applied before the offset (degrees), within
    /// +-[`MAX_ROTATE_DEG`].
    #[serde(default)]
    pub rotate_deg: f64,
    /// Fastest a walker may move between two of its rows (m/s; default
    /// [`MAX_WALKER_SPEED_MPS`], at most [`MAX_ALLOWED_WALKER_SPEED_MPS`]).
    #[serde(default = "default_max_speed_mps")]
    pub max_speed_mps: f64,
}

/// Why a recording could not be loaded: names the file, and the field or the line.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    /// A field of the `[replay]` table is unusable.
    #[error("{}: field `{field}`: {problem}", scenario.display())]
    Field {
        /// The scenario file holding the table.
        scenario: PathBuf,
        /// The field (`replay.seconds_per_frame`, `replay.start_s`, ...).
        field: &'static str,
        /// What is wrong with it.
        problem: String,
    },
    /// The trajectory file could not be read.
    #[error("{}: cannot read: {cause}", path.display())]
    Io {
        /// The trajectory file.
        path: PathBuf,
        /// What the system said (or that the file is larger than the limit).
        cause: std::io::Error,
    },
    /// A line of the trajectory file is wrong.
    #[error("{}: line {line}: {problem}", path.display())]
    Row {
        /// The trajectory file.
        path: PathBuf,
        /// The line (1-based).
        line: usize,
        /// What is wrong with it.
        problem: String,
    },
    /// The trajectory file holds no rows.
    #[error("{}: no rows: a recording needs at least one `frame id x y` row", path.display())]
    Empty {
        /// The trajectory file.
        path: PathBuf,
    },
}

impl ReplayTable {
    /// Checks the table's fields: `(field, problem)` for the first unusable one. Whether
    /// `start_s` lies within the recording is checked by [`ReplayTable::load`].
    pub fn validate(&self) -> Result<(), (&'static str, String)> {
        if self.file.as_os_str().is_empty() {
            return Err(("replay.file", "is empty".into()));
        }
        let spf = self.seconds_per_frame;
        if !(spf.is_finite() && spf > 0.0 && spf <= MAX_SECONDS_PER_FRAME) {
            return Err((
                "replay.seconds_per_frame",
                format!("{spf} must be above 0 and at most {MAX_SECONDS_PER_FRAME} s"),
            ));
        }
        let [x, y] = self.offset_m;
        if !(x.is_finite()
            && y.is_finite()
            && x.abs() <= MAX_REPLAY_OFFSET_M
            && y.abs() <= MAX_REPLAY_OFFSET_M)
        {
            return Err((
                "replay.offset_m",
                format!("[{x}, {y}] must be finite and within +-{MAX_REPLAY_OFFSET_M} m"),
            ));
        }
        let deg = self.rotate_deg;
        if !(deg.is_finite() && deg.abs() <= MAX_ROTATE_DEG) {
            return Err((
                "replay.rotate_deg",
                format!("{deg} must be a finite angle within +-{MAX_ROTATE_DEG} degrees"),
            ));
        }
        let speed = self.max_speed_mps;
        if !(speed.is_finite() && speed > 0.0 && speed <= MAX_ALLOWED_WALKER_SPEED_MPS) {
            return Err((
                "replay.max_speed_mps",
                format!("{speed} must be above 0 and at most {MAX_ALLOWED_WALKER_SPEED_MPS} m/s"),
            ));
        }
        if let ReplayStart::AtSeconds(s) = self.start_s
            && !(s.is_finite() && s >= 0.0)
        {
            return Err((
                "replay.start_s",
                format!("{s} must be a finite number of seconds >= 0, or \"random\""),
            ));
        }
        Ok(())
    }

    /// The trajectory file of the table in `scenario_file`: `file` relative to its folder.
    pub fn trajectory_path(&self, scenario_file: &Path) -> PathBuf {
        scenario_file
            .parent()
            .unwrap_or(Path::new(""))
            .join(&self.file)
    }

    /// Validates the table of `scenario_file`, reads and checks its trajectory file, and
    /// checks that a `start_s` in seconds lies within the recording.
    pub fn load(&self, scenario_file: &Path) -> Result<Recording, ReplayError> {
        let field_error = |field, problem| ReplayError::Field {
            scenario: scenario_file.to_path_buf(),
            field,
            problem,
        };
        self.validate()
            .map_err(|(field, problem)| field_error(field, problem))?;
        let path = self.trajectory_path(scenario_file);
        let data = read_bounded(&path, MAX_REPLAY_FILE_BYTES).map_err(|cause| ReplayError::Io {
            path: path.clone(),
            cause,
        })?;
        let text = String::from_utf8(data).map_err(|e| {
            let valid = &e.as_bytes()[..e.utf8_error().valid_up_to()];
            ReplayError::Row {
                path: path.clone(),
                line: valid.iter().filter(|&&b| b == b'\n').count() + 1,
                problem: format!("not UTF-8 text (byte {})", valid.len()),
            }
        })?;
        let recording = Recording::parse(&path, &text, self)?;
        if let ReplayStart::AtSeconds(s) = self.start_s
            && s > recording.duration_s
        {
            return Err(field_error(
                "replay.start_s",
                format!(
                    "{s} s is beyond the end of {}, which lasts {:.3} s",
                    path.display(),
                    recording.duration_s
                ),
            ));
        }
        Ok(recording)
    }

    /// The second of `recording` at which the run of `seed` starts: `start_s`, or for
    /// `"random"` [`Recording::random_start_s`] with `min_run_s`. A start outside the
    /// recording (only a table changed after [`ReplayTable::load`] can hold one) is moved
    /// into it.
    pub fn run_start_s(&self, recording: &Recording, seed: u64, min_run_s: f64) -> f64 {
        match self.start_s {
            ReplayStart::AtSeconds(s) if s.is_finite() => s.clamp(0.0, recording.duration_s),
            ReplayStart::AtSeconds(_) => 0.0,
            ReplayStart::Random => recording.random_start_s(seed, min_run_s),
        }
    }
}

/// One row of a walker: when and where it was.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordedSample {
    /// Seconds after the recording's first frame.
    pub time_s: f64,
    /// The point, rotated and offset as the table says (m).
    pub position: [f32; 2],
}

/// One walker of a recording: its rows in frame order.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordedWalker {
    id: u32,
    samples: Vec<RecordedSample>,
}

impl RecordedWalker {
    /// The id the trajectory file gives it.
    pub fn id(&self) -> u32 {
        self.id
    }

    /// Its rows, in frame order (at least one; times strictly increasing).
    pub fn samples(&self) -> &[RecordedSample] {
        &self.samples
    }

    /// The walker's point at `t_s` seconds after the recording's first frame, between its
    /// rows on a straight line; `None` before its first row and after its last.
    pub fn position_at(&self, t_s: f64) -> Option<[f32; 2]> {
        let (first, last) = (self.samples.first()?, self.samples.last()?);
        if !(first.time_s <= t_s && t_s <= last.time_s) {
            return None;
        }
        let next = self.samples.partition_point(|s| s.time_s <= t_s);
        let Some(b) = self.samples.get(next) else {
            return Some(last.position);
        };
        let a = self.samples.get(next.checked_sub(1)?)?;
        let span = b.time_s - a.time_s;
        let f = if span > 0.0 {
            ((t_s - a.time_s) / span).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let lerp = |i: usize| {
            let (p, q) = (f64::from(a.position[i]), f64::from(b.position[i]));
            (p + (q - p) * f) as f32
        };
        Some([lerp(0), lerp(1)])
    }
}

/// A checked trajectory file: its walkers, in the scenario's frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Recording {
    walkers: Vec<RecordedWalker>,
    duration_s: f64,
}

/// A walker being read, with its last row for the checks of the next.
struct WalkerSoFar {
    walker: RecordedWalker,
    frame: u64,
    line: usize,
    xy: [f64; 2],
}

/// `text` as a number named `name`: an error for anything else, NaN and infinities.
fn number(text: &str, name: &str) -> Result<f64, String> {
    let v: f64 = text
        .parse()
        .map_err(|_| format!("{name} `{text}` is not a number"))?;
    if v.is_nan() {
        Err(format!("{name} is NaN"))
    } else if v.is_infinite() {
        Err(format!("{name} `{text}` is infinite"))
    } else {
        Ok(v)
    }
}

/// `text` as a whole number in `[0, max]` (written as an integer or an integral float).
fn whole_number(text: &str, name: &str, max: u64) -> Result<u64, String> {
    let v = number(text, name)?;
    if v.fract() == 0.0 && (0.0..=max as f64).contains(&v) {
        Ok(v as u64)
    } else {
        Err(format!(
            "{name} `{text}` is not a whole number in [0, {max}]"
        ))
    }
}

/// `text` as a coordinate within +-[`MAX_REPLAY_COORDINATE_M`].
fn coordinate(text: &str, name: &str) -> Result<f64, String> {
    let v = number(text, name)?;
    if v.abs() <= MAX_REPLAY_COORDINATE_M {
        Ok(v)
    } else {
        Err(format!(
            "{name} {v} m is beyond +-{MAX_REPLAY_COORDINATE_M} m"
        ))
    }
}

impl Recording {
    /// Parses the rows of `text`, the content of the trajectory file `path`, with the time
    /// step, rotation and offset of `table` (validated before).
    fn parse(path: &Path, text: &str, table: &ReplayTable) -> Result<Self, ReplayError> {
        let row_error = |line: usize, problem: String| ReplayError::Row {
            path: path.to_path_buf(),
            line,
            problem,
        };
        let spf = table.seconds_per_frame;
        let (sin, cos) = table.rotate_deg.to_radians().sin_cos();
        let [dx, dy] = table.offset_m;
        let place = |[x, y]: [f64; 2]| {
            [
                (cos * x - sin * y + dx) as f32,
                (sin * x + cos * y + dy) as f32,
            ]
        };
        let mut walkers: Vec<WalkerSoFar> = Vec::new();
        let mut index: HashMap<u32, usize> = HashMap::new();
        // The first row's frame, and the last row's frame and line.
        let mut first_frame = None;
        let mut last_row: Option<(u64, usize)> = None;
        let mut rows = 0usize;
        for (i, raw) in text.lines().enumerate() {
            let line = i + 1;
            let mut words = raw.split_whitespace();
            let fields: [Option<&str>; 5] = std::array::from_fn(|_| words.next());
            let [Some(frame), Some(id), Some(x), Some(y), None] = fields else {
                let given = fields.iter().flatten().count() + words.count();
                if given == 0 {
                    continue;
                }
                return Err(row_error(
                    line,
                    format!("expected 4 fields `frame id x y`, found {given}"),
                ));
            };
            rows += 1;
            if rows > MAX_REPLAY_ROWS {
                return Err(row_error(
                    line,
                    format!("more than {MAX_REPLAY_ROWS} rows, the limit"),
                ));
            }
            let frame =
                whole_number(frame, "frame", MAX_REPLAY_FRAME).map_err(|p| row_error(line, p))?;
            let id = whole_number(id, "id", u32::MAX.into()).map_err(|p| row_error(line, p))?;
            let id =
                u32::try_from(id).map_err(|_| row_error(line, format!("id {id} is too large")))?;
            let xy = [
                coordinate(x, "x").map_err(|p| row_error(line, p))?,
                coordinate(y, "y").map_err(|p| row_error(line, p))?,
            ];
            if let Some((before, before_line)) = last_row
                && frame < before
            {
                return Err(row_error(
                    line,
                    format!(
                        "frame {frame} comes after frame {before} (line {before_line}): rows must be in frame order"
                    ),
                ));
            }
            last_row = Some((frame, line));
            let first = *first_frame.get_or_insert(frame);
            let sample = RecordedSample {
                time_s: (frame - first) as f64 * spf,
                position: place(xy),
            };
            let Some(&k) = index.get(&id) else {
                index.insert(id, walkers.len());
                walkers.push(WalkerSoFar {
                    walker: RecordedWalker {
                        id,
                        samples: vec![sample],
                    },
                    frame,
                    line,
                    xy,
                });
                continue;
            };
            let so_far = &mut walkers[k];
            if so_far.frame == frame {
                return Err(row_error(
                    line,
                    format!(
                        "walker {id} has a second row for frame {frame} (the first is line {})",
                        so_far.line
                    ),
                ));
            }
            let seconds = (frame - so_far.frame) as f64 * spf;
            let metres = (xy[0] - so_far.xy[0]).hypot(xy[1] - so_far.xy[1]);
            if metres > table.max_speed_mps * seconds {
                return Err(row_error(
                    line,
                    format!(
                        "walker {id} moves {metres:.3} m in {seconds:.3} s since its row on line {} \
                         ({:.2} m/s, faster than the {} m/s a walker may move: \
                         `replay.max_speed_mps`)",
                        so_far.line,
                        metres / seconds,
                        table.max_speed_mps
                    ),
                ));
            }
            so_far.walker.samples.push(sample);
            so_far.frame = frame;
            so_far.line = line;
            so_far.xy = xy;
        }
        let (Some(first), Some((last, _))) = (first_frame, last_row) else {
            return Err(ReplayError::Empty {
                path: path.to_path_buf(),
            });
        };
        let mut walkers: Vec<RecordedWalker> = walkers.into_iter().map(|w| w.walker).collect();
        walkers.sort_unstable_by_key(|w| w.id);
        Ok(Self {
            walkers,
            duration_s: (last - first) as f64 * spf,
        })
    }

    /// The walkers, by increasing id.
    pub fn walkers(&self) -> &[RecordedWalker] {
        &self.walkers
    }

    /// Seconds from the recording's first frame to its last.
    pub fn duration_s(&self) -> f64 {
        self.duration_s
    }

    /// The most walkers present at one time.
    pub fn most_present(&self) -> usize {
        // Arrivals sort before departures at the same second: both are present then.
        let mut events: Vec<(f64, i8)> = self
            .walkers
            .iter()
            .filter_map(|w| {
                Some([
                    (w.samples.first()?.time_s, -1),
                    (w.samples.last()?.time_s, 1),
                ])
            })
            .flatten()
            .collect();
        events.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        let (mut now, mut most) = (0usize, 0usize);
        for (_, kind) in events {
            if kind < 0 {
                now += 1;
                most = most.max(now);
            } else {
                now = now.saturating_sub(1);
            }
        }
        most
    }

    /// The walkers present `t_s` seconds after the first frame, by increasing id, with their
    /// points (see [`RecordedWalker::position_at`]).
    pub fn positions_at(&self, t_s: f64) -> Vec<(u32, [f32; 2])> {
        let mut out = Vec::new();
        self.fill_positions_at(t_s, &mut out);
        out
    }

    /// [`Recording::positions_at`] into `out` (cleared first), to reuse its allocation.
    pub fn fill_positions_at(&self, t_s: f64, out: &mut Vec<(u32, [f32; 2])>) {
        out.clear();
        out.extend(
            self.walkers
                .iter()
                .filter_map(|w| w.position_at(t_s).map(|p| (w.id, p))),
        );
    }

    /// A start drawn for the run of `seed`: uniform in `[0, duration - min_run_s]`, or 0 when
    /// the recording is no longer than `min_run_s` (a NaN or negative `min_run_s` counts as
    /// 0). The same seed gives the same start; the draw uses a ChaCha8 stream of the seed of
    /// its own, so it changes none of the environment's other draws.
    pub fn random_start_s(&self, seed: u64, min_run_s: f64) -> f64 {
        let latest = (self.duration_s - min_run_s.max(0.0)).max(0.0);
        if latest > 0.0 {
            let mut rng = ChaCha8Rng::seed_from_u64(seed);
            rng.set_stream(START_STREAM);
            rng.random_range(0.0..=latest)
        } else {
            0.0
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn whole_numbers_may_be_written_as_integral_floats() {
        for text in ["780", "780.0", "7.8e2", "+780"] {
            assert_eq!(whole_number(text, "frame", 1000), Ok(780), "{text}");
        }
        assert_eq!(whole_number("-0.0", "id", 5), Ok(0));
        for text in ["780.5", "-1", "1001", "1e300"] {
            let err = whole_number(text, "frame", 1000).unwrap_err();
            assert!(err.contains("not a whole number in [0, 1000]"), "{err}");
        }
        assert_eq!(number("nan", "x"), Err("x is NaN".into()));
        assert_eq!(number("-inf", "y"), Err("y `-inf` is infinite".into()));
        assert_eq!(number("1,5", "x"), Err("x `1,5` is not a number".into()));
    }

    #[test]
    fn a_walker_between_its_rows_moves_on_a_straight_line() {
        let sample = |time_s, x, y| RecordedSample {
            time_s,
            position: [x, y],
        };
        let walker = RecordedWalker {
            id: 4,
            samples: vec![sample(1.0, 0.0, 0.0), sample(3.0, 4.0, -2.0)],
        };
        assert_eq!(walker.position_at(1.0), Some([0.0, 0.0]));
        assert_eq!(walker.position_at(1.5), Some([1.0, -0.5]));
        assert_eq!(walker.position_at(3.0), Some([4.0, -2.0]));
        for t in [0.999, 3.001, f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(walker.position_at(t), None, "{t}");
        }
    }
}
