//! Things that move, found in consecutive laser scans: each scan is cut into segments of
//! neighbouring returns, a short segment that stands in front of what lies beside it (a
//! person, a pillar) is a blob, and blobs are tracked from scan to scan in the odometry frame
//! by nearest neighbour, with velocities smoothed over the scans. Walls are long segments and
//! are never tracked; a short piece of wall seen between two nearer things is not a blob.

use nav_sim::lidar::LaserScan;

/// Two neighbouring returns belong to one segment when their points lie closer than this
/// (m), plus [`JOIN_PER_SPACING`] times the spacing of the beams at their range.
const JOIN_M: f32 = 0.2;
/// How many beam spacings at a return's range two neighbours may lie apart and still join.
const JOIN_PER_SPACING: f32 = 2.5;
/// A segment longer than this (end to end, m) is structure, not a blob.
const BLOB_MAX_M: f32 = 1.0;
/// A blob's neighbour that returns at least this much nearer (m) hides part of it: the blob
/// is background (a piece of wall between two nearer things) and is dropped.
const NEARER_M: f32 = 0.3;
/// Radius bounds of a blob's disc (m): half its length, kept within these.
const RADIUS_M: (f32, f32) = (0.2, 0.5);
/// A blob matches a track whose predicted position lies within this (m).
const GATE_M: f32 = 0.5;
/// Share of a new velocity measurement in a track's smoothed velocity.
const SMOOTHING: f32 = 0.5;
/// Scans a track may go unseen before it is dropped.
const MAX_MISSED: u32 = 5;
/// Scans a track must have been seen in before its velocity counts.
const MIN_AGE: u32 = 2;
/// Earlier positions a track keeps ([`Track::trail`]).
pub const TRAIL: usize = 5;

/// A blob of one scan: a disc in the odometry frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Blob {
    /// Centre (m, odometry frame): the centre of the disc whose near half the returns are.
    pub centre: [f32; 2],
    /// Radius (m).
    pub radius: f32,
    /// The beams it was seen by, `first..=last` (cyclic: `last` may be below `first`).
    pub beams: (usize, usize),
}

/// Something tracked over the scans.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Track {
    /// Where it was last seen (m, odometry frame).
    pub position: [f32; 2],
    /// Smoothed velocity (m/s, odometry frame).
    pub velocity: [f32; 2],
    /// Radius of its disc (m).
    pub radius: f32,
    /// Scans it was seen in.
    pub age: u32,
    /// Scans in a row it has not been seen in.
    pub missed: u32,
    /// Where it was seen before [`Self::position`], newest first, one entry per scan it was
    /// seen in (a new track's are all its first position).
    pub trail: [[f32; 2]; TRAIL],
}

impl Track {
    /// Its position `seconds` after it was last seen, at its velocity.
    pub fn position_after(&self, seconds: f32) -> [f32; 2] {
        [
            self.position[0] + self.velocity[0] * seconds,
            self.position[1] + self.velocity[1] * seconds,
        ]
    }

    /// Whether it has been seen long enough and moves at least `above_mps`.
    pub fn is_moving(&self, above_mps: f32) -> bool {
        self.age >= MIN_AGE && self.velocity[0].hypot(self.velocity[1]) >= above_mps
    }
}

/// The tracks of one run.
#[derive(Debug, Clone, Default)]
pub struct Tracker {
    tracks: Vec<Track>,
    /// The blobs of the newest scan, each with the index of the track it feeds.
    blobs: Vec<(Blob, usize)>,
}

impl Tracker {
    /// Forgets every track.
    pub fn reset(&mut self) {
        self.tracks.clear();
        self.blobs.clear();
    }

    /// The tracks after the newest scan.
    pub fn tracks(&self) -> &[Track] {
        &self.tracks
    }

    /// The blobs of the newest scan, each with the index of its track in [`Self::tracks`].
    pub fn blobs(&self) -> &[(Blob, usize)] {
        &self.blobs
    }

    /// The beams of the newest scan (of `beams` beams) in the blobs of the tracks `of`
    /// (indices of [`Self::tracks`]).
    pub fn beams_of(&self, of: &[usize], beams: usize) -> Vec<usize> {
        self.blobs
            .iter()
            .filter(|(_, track)| of.contains(track))
            .flat_map(move |(blob, _)| {
                let (first, last) = blob.beams;
                let count = (last + beams - first) % beams + 1;
                (0..count).map(move |k| (first + k) % beams)
            })
            .collect()
    }

    /// Takes in the scan taken at `pose` (odometry frame), `dt` seconds after the previous.
    pub fn update(&mut self, scan: &LaserScan, pose: [f32; 3], dt: f32) {
        let found = blobs(scan, pose);
        // Nearest pairs first, each track and blob used once.
        let mut pairs: Vec<(f32, usize, usize)> = Vec::new();
        for (t, track) in self.tracks.iter().enumerate() {
            let ahead = track.position_after(dt * (track.missed + 1) as f32);
            for (b, blob) in found.iter().enumerate() {
                let d = distance(ahead, blob.centre);
                if d < GATE_M {
                    pairs.push((d, t, b));
                }
            }
        }
        pairs.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)).then(a.2.cmp(&b.2)));
        let mut track_of_blob = vec![None; found.len()];
        let mut matched = vec![false; self.tracks.len()];
        for (_, t, b) in pairs {
            if matched[t] || track_of_blob[b].is_some() {
                continue;
            }
            matched[t] = true;
            track_of_blob[b] = Some(t);
            let track = &mut self.tracks[t];
            let elapsed = dt * (track.missed + 1) as f32;
            let measured = [
                (found[b].centre[0] - track.position[0]) / elapsed,
                (found[b].centre[1] - track.position[1]) / elapsed,
            ];
            track.velocity = if track.age == 1 {
                measured
            } else {
                [
                    track.velocity[0] + SMOOTHING * (measured[0] - track.velocity[0]),
                    track.velocity[1] + SMOOTHING * (measured[1] - track.velocity[1]),
                ]
            };
            track.trail.rotate_right(1);
            track.trail[0] = track.position;
            track.position = found[b].centre;
            track.radius = found[b].radius;
            track.age += 1;
            track.missed = 0;
        }
        for (track, seen) in self.tracks.iter_mut().zip(&matched) {
            if !seen {
                track.missed += 1;
            }
        }
        // Drop the lost tracks, renumbering the matches.
        let mut new_index = vec![usize::MAX; self.tracks.len()];
        let mut kept = 0;
        for (t, track) in self.tracks.iter().enumerate() {
            if track.missed <= MAX_MISSED {
                new_index[t] = kept;
                kept += 1;
            }
        }
        self.tracks.retain(|track| track.missed <= MAX_MISSED);
        self.blobs.clear();
        for (blob, track) in found.into_iter().zip(track_of_blob) {
            let index = match track {
                Some(t) => new_index[t],
                None => {
                    self.tracks.push(Track {
                        position: blob.centre,
                        velocity: [0.0, 0.0],
                        radius: blob.radius,
                        age: 1,
                        missed: 0,
                        trail: [blob.centre; TRAIL],
                    });
                    self.tracks.len() - 1
                }
            };
            self.blobs.push((blob, index));
        }
    }
}

/// The return of beam `i` of `scan` in the odometry frame, for a scan taken at `pose` whose
/// heading has the sine and cosine `heading`.
pub fn return_point(scan: &LaserScan, i: usize, pose: [f32; 3], (s, c): (f32, f32)) -> [f32; 2] {
    let r = scan.ranges[i];
    let a = scan.angle(i);
    let (x, y) = (r * a.cos(), r * a.sin());
    [pose[0] + c * x - s * y, pose[1] + s * x + c * y]
}

/// The returns of `scan` (taken at `pose`) nearer than `below_m`, in the odometry frame,
/// leaving out the beams `skipped`.
pub fn returns_without(
    scan: &LaserScan,
    pose: [f32; 3],
    skipped: &[usize],
    below_m: f32,
) -> Vec<[f32; 2]> {
    let mut skip = vec![false; scan.ranges.len()];
    for &beam in skipped {
        if let Some(s) = skip.get_mut(beam) {
            *s = true;
        }
    }
    let heading = pose[2].sin_cos();
    (0..scan.ranges.len())
        .filter(|&i| !skip[i] && scan.ranges[i].is_finite() && scan.ranges[i] < below_m)
        .map(|i| return_point(scan, i, pose, heading))
        .collect()
}

/// The blobs of the scan taken at `pose`.
pub fn blobs(scan: &LaserScan, pose: [f32; 3]) -> Vec<Blob> {
    let n = scan.ranges.len();
    let mut out = Vec::new();
    if n < 3 {
        return out;
    }
    let returns = |i: usize| {
        let r = scan.ranges[i];
        r.is_finite() && r > 0.0 && r < scan.range_max
    };
    let point = |i: usize| {
        let r = scan.ranges[i];
        let a = scan.angle(i);
        [r * a.cos(), r * a.sin()]
    };
    let joined = |i: usize| {
        let j = (i + 1) % n;
        returns(i) && returns(j) && {
            let reach = JOIN_M + JOIN_PER_SPACING * scan.ranges[i] * scan.angle_increment.abs();
            distance(point(i), point(j)) < reach
        }
    };
    // Start after a break, so that no segment is cut at the end of the beam array.
    let Some(start) = (0..n).find(|&i| !joined(i)) else {
        return out;
    };
    let mut first = None;
    for k in 1..=n {
        let i = (start + k) % n;
        if !returns(i) {
            first = None;
            continue;
        }
        let from = *first.get_or_insert(i);
        if joined(i) {
            continue;
        }
        first = None;
        if let Some(blob) = blob_of(scan, from, i, &returns, &point) {
            let (s, c) = pose[2].sin_cos();
            let [x, y] = blob.centre;
            out.push(Blob {
                centre: [pose[0] + c * x - s * y, pose[1] + s * x + c * y],
                ..blob
            });
        }
    }
    out
}

/// The blob (in the robot frame) of the segment of beams `first..=last`, if it is one.
fn blob_of(
    scan: &LaserScan,
    first: usize,
    last: usize,
    returns: &dyn Fn(usize) -> bool,
    point: &dyn Fn(usize) -> [f32; 2],
) -> Option<Blob> {
    let n = scan.ranges.len();
    let count = (last + n - first) % n + 1;
    if count < 2 {
        return None;
    }
    let length = distance(point(first), point(last));
    if length > BLOB_MAX_M {
        return None;
    }
    let hidden = |edge: usize, beside: usize| {
        returns(beside) && scan.ranges[beside] < scan.ranges[edge] - NEARER_M
    };
    if hidden(first, (first + n - 1) % n) || hidden(last, (last + 1) % n) {
        return None;
    }
    let mut sum = [0.0f32; 2];
    for k in 0..count {
        let p = point((first + k) % n);
        sum[0] += p[0];
        sum[1] += p[1];
    }
    let mean = [sum[0] / count as f32, sum[1] / count as f32];
    let radius = (0.5 * length).clamp(RADIUS_M.0, RADIUS_M.1);
    // The mean of a disc's near half lies 2r/pi in front of its centre, seen from the robot.
    let norm = mean[0].hypot(mean[1]).max(f32::EPSILON);
    let back = 2.0 * radius / std::f32::consts::PI / norm;
    Some(Blob {
        centre: [mean[0] * (1.0 + back), mean[1] * (1.0 + back)],
        radius,
        beams: (first, last),
    })
}

/// Euclidean distance between two points (m).
pub(crate) fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A scan from the origin (heading 0) of a wall 4 m to the left (y = 4) and a disc of
    /// `radius` at `centre`.
    fn scan_with_disc(centre: [f32; 2], radius: f32) -> LaserScan {
        let mut scan = LaserScan::empty(512, 10.0);
        for i in 0..scan.ranges.len() {
            let a = scan.angle(i);
            let (s, c) = a.sin_cos();
            let mut r = scan.range_max;
            if s > 0.0 {
                r = r.min(4.0 / s);
            }
            // Ray-disc intersection.
            let b = c * centre[0] + s * centre[1];
            let d = b * b - (centre[0].powi(2) + centre[1].powi(2) - radius * radius);
            if d >= 0.0 && b - d.sqrt() > 0.0 {
                r = r.min(b - d.sqrt());
            }
            scan.ranges[i] = r;
        }
        scan
    }

    #[test]
    fn a_disc_in_front_of_a_wall_is_one_blob_and_the_wall_is_none() {
        let found = blobs(&scan_with_disc([3.0, 0.0], 0.3), [0.0; 3]);
        assert_eq!(found.len(), 1, "{found:?}");
        let blob = found[0];
        assert!(distance(blob.centre, [3.0, 0.0]) < 0.1, "{blob:?}");
        assert!((0.2..=0.4).contains(&blob.radius), "{blob:?}");
        // Seen from a pose elsewhere, the centre is in the odometry frame.
        let moved = blobs(
            &scan_with_disc([3.0, 0.0], 0.3),
            [1.0, 2.0, 0.5 * std::f32::consts::PI],
        );
        assert!(distance(moved[0].centre, [1.0, 5.0]) < 0.1, "{moved:?}");
    }

    #[test]
    fn a_walker_is_tracked_with_its_velocity_and_a_standing_one_does_not_move() {
        let dt = 0.2;
        let mut tracker = Tracker::default();
        for step in 0..6 {
            let x = 3.0 - 1.2 * dt * step as f32;
            tracker.update(&scan_with_disc([x, -1.0], 0.3), [0.0; 3], dt);
        }
        let moving: Vec<_> = tracker
            .tracks()
            .iter()
            .filter(|t| t.is_moving(0.3))
            .collect();
        assert_eq!(moving.len(), 1, "{:?}", tracker.tracks());
        let v = moving[0].velocity;
        assert!((v[0] + 1.2).abs() < 0.15 && v[1].abs() < 0.15, "{v:?}");
        assert!(distance(moving[0].position_after(1.0), [3.0 - 1.2 * 2.0, -1.0]) < 0.2);

        tracker.reset();
        for _ in 0..6 {
            tracker.update(&scan_with_disc([3.0, -1.0], 0.3), [0.0; 3], dt);
        }
        assert!(tracker.tracks().iter().all(|t| !t.is_moving(0.3)));
        assert_eq!(tracker.blobs().len(), 1);
    }

    #[test]
    fn scans_without_returns_or_with_too_few_beams_give_no_blobs() {
        assert!(blobs(&LaserScan::empty(512, 10.0), [0.0; 3]).is_empty());
        assert!(blobs(&LaserScan::empty(2, 10.0), [0.0; 3]).is_empty());
        let mut nan = scan_with_disc([3.0, 0.0], 0.3);
        nan.ranges.iter_mut().for_each(|r| *r = f32::NAN);
        assert!(blobs(&nan, [0.0; 3]).is_empty());
    }
}
