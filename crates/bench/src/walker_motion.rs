//! A learned prediction of where the walkers of the scan go next, for the safety filter
//! ([`crate::shield`]): a gradient-boosted tree ensemble that corrects the constant-velocity
//! walk of a moving track from what the scan shows round it (its earlier positions, the walls
//! in eight sectors, its three nearest neighbours), fitted offline on the simulator's
//! walkers (`scripts/fit_walker_motion.py`, rows from the `walker_motion_data` example).
//!
//! Every feature and output lies in the walker's heading frame (x along its velocity, y to
//! its left); the outputs are, per horizon of [`HORIZONS_S`], the displacement along and
//! across minus the constant-velocity walk's (`speed * t`, 0).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use nav_sim::lidar::LaserScan;

use crate::tracks::{TRAIL, Track, returns_without};

/// Seconds ahead of the outputs.
pub const HORIZONS_S: [f32; 5] = [1.0, 2.0, 3.0, 5.0, 7.0];
/// Outputs of a model: along and across per horizon.
pub const OUTPUTS: usize = 2 * HORIZONS_S.len();
/// Earlier positions used, as indices of [`Track::trail`] (scans back, minus one).
const LAGS: [usize; 4] = [0, 1, 2, 4];
/// Sectors round the walker in which the nearest wall return is measured.
const SECTORS: usize = 8;
/// Farthest wall distance a sector reports (m).
pub const SECTOR_REACH_M: f32 = 8.0;
/// Neighbours described.
const NEIGHBOURS: usize = 3;
/// Farthest neighbour described (m); an absent one reads as standing this far ahead.
pub const NEIGHBOUR_REACH_M: f32 = 6.0;
/// Features of one walker.
pub const FEATURES: usize = 1 + 2 * LAGS.len() + SECTORS + 4 * NEIGHBOURS;
/// The features' names, in order (a model file lists them and must match).
pub const FEATURE_NAMES: [&str; FEATURES] = [
    "speed",
    "lag1_along",
    "lag1_across",
    "lag2_along",
    "lag2_across",
    "lag3_along",
    "lag3_across",
    "lag5_along",
    "lag5_across",
    "wall_ahead",
    "wall_ahead_left",
    "wall_left",
    "wall_behind_left",
    "wall_behind",
    "wall_behind_right",
    "wall_right",
    "wall_ahead_right",
    "n1_along",
    "n1_across",
    "n1_v_along",
    "n1_v_across",
    "n2_along",
    "n2_across",
    "n2_v_along",
    "n2_v_across",
    "n3_along",
    "n3_across",
    "n3_v_along",
    "n3_v_across",
];

/// The largest model file read (bytes): checked before anything is read.
pub const MAX_MODEL_BYTES: u64 = 64 << 20;

/// Tracks slower than this have no heading to predict along (m/s).
const MIN_SPEED_MPS: f32 = 1e-3;

/// The heading frame of a walker: its position and the unit vector of its velocity.
#[derive(Debug, Clone, Copy)]
struct Frame {
    origin: [f32; 2],
    cos: f32,
    sin: f32,
}

impl Frame {
    /// The frame of `track`, if it moves.
    fn of(track: &Track) -> Option<Self> {
        let [vx, vy] = track.velocity;
        let speed = vx.hypot(vy);
        (speed >= MIN_SPEED_MPS).then(|| Self {
            origin: track.position,
            cos: vx / speed,
            sin: vy / speed,
        })
    }

    /// A vector of the odometry frame in this frame.
    fn vector(&self, [x, y]: [f32; 2]) -> [f32; 2] {
        [self.cos * x + self.sin * y, -self.sin * x + self.cos * y]
    }

    /// A point of the odometry frame in this frame.
    fn point(&self, p: [f32; 2]) -> [f32; 2] {
        self.vector([p[0] - self.origin[0], p[1] - self.origin[1]])
    }

    /// A point of this frame in the odometry frame.
    fn in_odometry(&self, [x, y]: [f32; 2]) -> [f32; 2] {
        [
            self.origin[0] + self.cos * x - self.sin * y,
            self.origin[1] + self.sin * x + self.cos * y,
        ]
    }
}

/// The features of `tracks[walker]` ([`FEATURE_NAMES`]), with `walls` the scan's returns
/// that are not movers (odometry frame); `None` when it stands or does not exist.
pub fn features(tracks: &[Track], walker: usize, walls: &[[f32; 2]]) -> Option<[f32; FEATURES]> {
    let track = tracks.get(walker)?;
    let frame = Frame::of(track)?;
    let mut out = [0.0f32; FEATURES];
    out[0] = track.velocity[0].hypot(track.velocity[1]);
    let mut at = 1;
    for &lag in &LAGS {
        let [x, y] = frame.point(track.trail[lag.min(TRAIL - 1)]);
        out[at] = x;
        out[at + 1] = y;
        at += 2;
    }
    let sectors = &mut out[at..at + SECTORS];
    sectors.fill(SECTOR_REACH_M);
    let width = std::f32::consts::TAU / SECTORS as f32;
    for &p in walls {
        let [x, y] = frame.point(p);
        let d = x.hypot(y);
        if !d.is_finite() || d >= SECTOR_REACH_M {
            continue;
        }
        let sector = ((y.atan2(x) / width).round() as i64).rem_euclid(SECTORS as i64) as usize;
        sectors[sector] = sectors[sector].min(d);
    }
    at += SECTORS;
    let mut near: Vec<(f32, usize)> = tracks
        .iter()
        .enumerate()
        .filter(|&(i, _)| i != walker)
        .map(|(i, t)| (crate::tracks::distance(t.position, track.position), i))
        .filter(|&(d, _)| d < NEIGHBOUR_REACH_M)
        .collect();
    near.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    for k in 0..NEIGHBOURS {
        let described = match near.get(k) {
            Some(&(_, i)) => {
                let [x, y] = frame.point(tracks[i].position);
                let [vx, vy] = frame.vector(tracks[i].velocity);
                [x, y, vx, vy]
            }
            None => [NEIGHBOUR_REACH_M, 0.0, 0.0, 0.0],
        };
        out[at..at + 4].copy_from_slice(&described);
        at += 4;
    }
    Some(out)
}

/// The returns of `scan` (taken at `pose`) in the odometry frame, leaving out the beams
/// `movers`: the walls the features see.
pub fn wall_points(scan: &LaserScan, pose: [f32; 3], movers: &[usize]) -> Vec<[f32; 2]> {
    returns_without(scan, pose, movers, scan.range_max)
}

/// One regression tree: node 0 is the root; a node with `feature` below 0 is a leaf.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct Tree {
    /// Feature a node splits on (below 0: a leaf).
    feature: Vec<i32>,
    /// A feature at most this goes left.
    threshold: Vec<f32>,
    /// Index of the left child.
    left: Vec<u32>,
    /// Index of the right child.
    right: Vec<u32>,
    /// A leaf's value.
    value: Vec<f32>,
}

impl Tree {
    /// The tree's value at `x`.
    fn eval(&self, x: &[f32; FEATURES]) -> f32 {
        let mut node = 0;
        loop {
            let feature = self.feature[node];
            if feature < 0 {
                return self.value[node];
            }
            node = if x[feature as usize] <= self.threshold[node] {
                self.left[node]
            } else {
                self.right[node]
            } as usize;
        }
    }

    /// What is wrong with the tree, if anything: arrays of one length, children after their
    /// parent (so every walk ends), features within range.
    fn problem(&self) -> Option<String> {
        let n = self.feature.len();
        if n == 0 {
            return Some("a tree has no nodes".into());
        }
        let lengths = [
            self.threshold.len(),
            self.left.len(),
            self.right.len(),
            self.value.len(),
        ];
        if lengths.iter().any(|&l| l != n) {
            return Some(format!(
                "a tree's arrays differ in length ({n} features, {lengths:?} thresholds, left, right, values)"
            ));
        }
        for i in 0..n {
            if self.feature[i] < 0 {
                continue;
            }
            if self.feature[i] as usize >= FEATURES {
                return Some(format!(
                    "node {i} splits on feature {} of {FEATURES}",
                    self.feature[i]
                ));
            }
            for child in [self.left[i], self.right[i]] {
                let child = child as usize;
                if child <= i || child >= n {
                    return Some(format!(
                        "node {i} has the child {child}: children come after their parent, within the {n} nodes"
                    ));
                }
            }
        }
        None
    }
}

/// One output: its baseline plus the sum of its trees.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct Output {
    baseline: f32,
    trees: Vec<Tree>,
}

/// A model file as written by `scripts/fit_walker_motion.py`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
struct ModelFile {
    /// The feature names the model was fitted on ([`FEATURE_NAMES`]).
    features: Vec<String>,
    /// The horizons of its outputs ([`HORIZONS_S`]).
    horizons_s: Vec<f32>,
    /// Along and across per horizon.
    outputs: Vec<Output>,
}

/// A model file that cannot be used.
#[derive(Debug, thiserror::Error)]
pub enum WalkerModelError {
    /// The file could not be read.
    #[error("{file}: {source}")]
    Read {
        /// The model file.
        file: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// The file is not a model.
    #[error("{file}: {source}")]
    Parse {
        /// The model file.
        file: PathBuf,
        /// Why.
        source: serde_json::Error,
    },
    /// A field holds something unusable.
    #[error("{file}: {field}: {problem}")]
    Field {
        /// The model file.
        file: PathBuf,
        /// The field.
        field: String,
        /// What is wrong.
        problem: String,
    },
}

/// The learned walker prediction.
#[derive(Debug, Clone, PartialEq)]
pub struct WalkerModel {
    outputs: Vec<Output>,
}

impl WalkerModel {
    /// Loads and checks a model file of at most [`MAX_MODEL_BYTES`].
    pub fn load(file: &Path) -> Result<Self, WalkerModelError> {
        Self::load_at_most(file, MAX_MODEL_BYTES)
    }

    /// [`Self::load`] with a bound of `max_bytes`, checked before the file is read.
    fn load_at_most(file: &Path, max_bytes: u64) -> Result<Self, WalkerModelError> {
        let read = |source| WalkerModelError::Read {
            file: file.to_path_buf(),
            source,
        };
        let bytes = std::fs::metadata(file).map_err(read)?.len();
        if bytes > max_bytes {
            return Err(WalkerModelError::Field {
                file: file.to_path_buf(),
                field: "(the file)".into(),
                problem: format!("{bytes} bytes, above the bound of {max_bytes}"),
            });
        }
        let text = std::fs::read_to_string(file).map_err(read)?;
        Self::from_json(&text, file)
    }

    /// Parses and checks the text of a model file (`file` names it in errors).
    pub fn from_json(text: &str, file: &Path) -> Result<Self, WalkerModelError> {
        let model: ModelFile =
            serde_json::from_str(text).map_err(|source| WalkerModelError::Parse {
                file: file.to_path_buf(),
                source,
            })?;
        let field = |field: &str, problem: String| WalkerModelError::Field {
            file: file.to_path_buf(),
            field: field.to_string(),
            problem,
        };
        if model.features != FEATURE_NAMES {
            return Err(field(
                "features",
                format!(
                    "{:?}, where this build computes {FEATURE_NAMES:?}",
                    model.features
                ),
            ));
        }
        if model.horizons_s != HORIZONS_S {
            return Err(field(
                "horizons_s",
                format!(
                    "{:?}, where this build predicts {HORIZONS_S:?}",
                    model.horizons_s
                ),
            ));
        }
        if model.outputs.len() != OUTPUTS {
            return Err(field(
                "outputs",
                format!(
                    "{} outputs, where {OUTPUTS} are needed (along and across per horizon)",
                    model.outputs.len()
                ),
            ));
        }
        // JSON holds no infinity or NaN, and a number beyond f32 fails to parse: every
        // number read is finite.
        for (j, output) in model.outputs.iter().enumerate() {
            for (t, tree) in output.trees.iter().enumerate() {
                if let Some(problem) = tree.problem() {
                    return Err(field(&format!("outputs[{j}].trees[{t}]"), problem));
                }
            }
        }
        Ok(Self {
            outputs: model.outputs,
        })
    }

    /// Where `tracks[walker]` is predicted after each horizon of [`HORIZONS_S`] (odometry
    /// frame), counted from when it was last seen; `None` when it stands or does not exist.
    pub fn predict(
        &self,
        tracks: &[Track],
        walker: usize,
        walls: &[[f32; 2]],
    ) -> Option<[[f32; 2]; HORIZONS_S.len()]> {
        let x = features(tracks, walker, walls)?;
        let frame = Frame::of(&tracks[walker])?;
        let speed = x[0];
        let mut out = [[0.0; 2]; HORIZONS_S.len()];
        for (h, (at, t)) in out.iter_mut().zip(HORIZONS_S).enumerate() {
            let [along, across] = [2 * h, 2 * h + 1].map(|j| {
                let output = &self.outputs[j];
                output.baseline + output.trees.iter().map(|tree| tree.eval(&x)).sum::<f32>()
            });
            *at = frame.in_odometry([speed * t + along, across]);
        }
        Some(out)
    }
}

/// What a model of `track` is fitted to, from where its walker is after each horizon of
/// [`HORIZONS_S`] (odometry frame): along and across per horizon in its heading frame, minus
/// the constant-velocity walk's; `None` when it stands.
pub fn targets(track: &Track, future: &[[f32; 2]; HORIZONS_S.len()]) -> Option<[f32; OUTPUTS]> {
    let frame = Frame::of(track)?;
    let speed = track.velocity[0].hypot(track.velocity[1]);
    let mut out = [0.0; OUTPUTS];
    for (h, (&at, t)) in future.iter().zip(HORIZONS_S).enumerate() {
        let [along, across] = frame.point(at);
        out[2 * h] = along - speed * t;
        out[2 * h + 1] = across;
    }
    Some(out)
}

/// The point `seconds` after the start on the walk from `start` through `points` (one per
/// horizon of [`HORIZONS_S`]), linear between them and on at the last leg's pace beyond.
pub fn along_prediction(
    start: [f32; 2],
    points: &[[f32; 2]; HORIZONS_S.len()],
    seconds: f32,
) -> [f32; 2] {
    let mut from = (0.0, start);
    for (&t, &p) in HORIZONS_S.iter().zip(points) {
        if seconds <= t {
            return lerp(from, (t, p), seconds);
        }
        from = (t, p);
    }
    let n = HORIZONS_S.len();
    lerp((HORIZONS_S[n - 2], points[n - 2]), from, seconds)
}

/// The point at time `t` on the line through `(t0, p0)` and `(t1, p1)`.
fn lerp((t0, p0): (f32, [f32; 2]), (t1, p1): (f32, [f32; 2]), t: f32) -> [f32; 2] {
    let u = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
    [p0[0] + u * (p1[0] - p0[0]), p0[1] + u * (p1[1] - p0[1])]
}

/// A model that adds `along` and `across` (m) to the constant-velocity walk at every
/// horizon, whatever it sees.
#[cfg(test)]
pub(crate) fn constant_model(along: f32, across: f32) -> WalkerModel {
    let leaf = |value: f32| Output {
        baseline: value,
        trees: Vec::new(),
    };
    WalkerModel {
        outputs: (0..OUTPUTS)
            .map(|j| leaf(if j % 2 == 0 { along } else { across }))
            .collect(),
    }
}

#[cfg(test)]
mod tests;
