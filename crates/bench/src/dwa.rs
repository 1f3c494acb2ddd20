//! The dynamic window approach (DWA, Fox, Burgard and Thrun 1997) over a 2-D LiDAR scan.
//!
//! Each call samples linear and angular speeds inside the dynamic window (the speeds reachable
//! from the current ones within one control period), simulates each pair as a circular arc over
//! a short horizon, drops the arcs that bring the robot's disc within reach of a scan point, and
//! picks the arc that maximises
//!
//! ```text
//! G(v, w) = heading_weight * heading(v, w) + clearance_weight * clearance(v, w)
//!         + speed_weight * v / v_max
//! ```
//!
//! with `heading = 1 - |angle from the arc's end heading to the goal| / pi` and
//! `clearance = min(smallest gap along the arc, clearance_cap) / clearance_cap`, all three
//! terms in `[0, 1]`. The robot is a disc around its centre of rotation; the goal is given in
//! the robot frame. When every arc collides (the robot is already too close to something) the
//! arc with the largest gap wins, which moves the robot away or turns it in place.

use nav_sim::robot::wrap_angle;
use serde::{Deserialize, Serialize};
use std::f32::consts::PI;

/// One 2-D LiDAR scan in the robot frame: beam `i` points at `angle_min + i * angle_increment`
/// (radians, counter-clockwise from the robot's heading).
#[derive(Debug, Clone, Copy)]
pub struct ScanView<'a> {
    /// Measured ranges in metres; values at or above `range_max` (or not finite) hit nothing.
    pub ranges: &'a [f32],
    /// Angle of the first beam in radians.
    pub angle_min: f32,
    /// Angle between consecutive beams in radians.
    pub angle_increment: f32,
    /// Maximum range in metres.
    pub range_max: f32,
}

/// Everything DWA reads at one control step.
#[derive(Debug, Clone, Copy)]
pub struct DwaInput<'a> {
    /// The current scan.
    pub scan: ScanView<'a>,
    /// Distance from the robot's centre to the goal in metres.
    pub goal_distance: f32,
    /// Direction of the goal in the robot frame, radians counter-clockwise from the heading.
    pub goal_angle: f32,
    /// Current linear speed in m/s.
    pub v: f32,
    /// Current angular speed in rad/s.
    pub w: f32,
}

/// Settings of the dynamic window approach.
///
/// The defaults fit the reference robot (unicycle, `v` in `[0, 0.5]` m/s, `w` in
/// `[-0.64, 0.64]` rad/s, control period 0.2 s) and a common DWA baseline setting (11 speeds x
/// 21 turn rates, 1.7 s horizon). The reference robot has no acceleration limit: the default
/// accelerations (2.5 m/s^2 and 6.4 rad/s^2) let the window span the whole speed range within
/// one period, so the default window is the full velocity space; lower them to model a robot
/// with inertia. The default radius, 0.81 m, is the smallest disc around the centre of rotation
/// that holds the reference footprint (the rectangle `x` in `[-0.7, 0.3]`, `y` in `[-0.4, 0.4]`;
/// its far corners lie `sqrt(0.7^2 + 0.4^2) = 0.806` m away), so an arc judged free never
/// brings the rectangle into contact with a scan point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DwaConfig {
    /// Largest linear speed in m/s (default 0.5); the smallest is 0 (no reversing).
    pub v_max: f32,
    /// Largest absolute angular speed in rad/s (default 0.64).
    pub w_max: f32,
    /// Control period in seconds (default 0.2): how long the chosen speeds are held.
    pub dt: f32,
    /// Linear acceleration limit of the dynamic window in m/s^2 (default 2.5).
    pub accel_v: f32,
    /// Angular acceleration limit of the dynamic window in rad/s^2 (default 6.4).
    pub accel_w: f32,
    /// Number of linear speeds sampled across the window (default 11).
    pub v_samples: usize,
    /// Number of angular speeds sampled across the window (default 21).
    pub w_samples: usize,
    /// How far ahead each arc is simulated, in seconds (default 1.7).
    pub horizon_s: f32,
    /// Time between two checked poses on an arc, in seconds (default 0.1).
    pub sim_step_s: f32,
    /// Radius of the robot's disc around its centre of rotation, in metres (default 0.81).
    pub radius_m: f32,
    /// Gaps at or above this many metres count as fully clear (default 1.0).
    pub clearance_cap_m: f32,
    /// Weight of the heading term (default 1.0).
    pub heading_weight: f32,
    /// Weight of the clearance term (default 0.4).
    pub clearance_weight: f32,
    /// Weight of the speed term (default 0.4).
    pub speed_weight: f32,
}

impl Default for DwaConfig {
    fn default() -> Self {
        Self {
            v_max: 0.5,
            w_max: 0.64,
            dt: 0.2,
            accel_v: 2.5,
            accel_w: 6.4,
            v_samples: 11,
            w_samples: 21,
            horizon_s: 1.7,
            sim_step_s: 0.1,
            radius_m: 0.81,
            clearance_cap_m: 1.0,
            heading_weight: 1.0,
            clearance_weight: 0.4,
            speed_weight: 0.4,
        }
    }
}

/// A `DwaConfig` field that cannot be used.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("DWA setting `{field}` = {value}: {problem}")]
pub struct DwaConfigError {
    /// The field's name as written in a config file.
    pub field: &'static str,
    /// The rejected value.
    pub value: String,
    /// What is wrong with it.
    pub problem: &'static str,
}

impl DwaConfig {
    /// Checks every field; the error names the first bad one.
    pub fn validate(&self) -> Result<(), DwaConfigError> {
        let positive = [
            ("v_max", self.v_max),
            ("w_max", self.w_max),
            ("dt", self.dt),
            ("accel_v", self.accel_v),
            ("accel_w", self.accel_w),
            ("horizon_s", self.horizon_s),
            ("sim_step_s", self.sim_step_s),
            ("clearance_cap_m", self.clearance_cap_m),
        ];
        for (field, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(bad(field, value, "must be a positive finite number"));
            }
        }
        let non_negative = [
            ("radius_m", self.radius_m),
            ("heading_weight", self.heading_weight),
            ("clearance_weight", self.clearance_weight),
            ("speed_weight", self.speed_weight),
        ];
        for (field, value) in non_negative {
            if !(value.is_finite() && value >= 0.0) {
                return Err(bad(field, value, "must be a finite number >= 0"));
            }
        }
        for (field, value) in [("v_samples", self.v_samples), ("w_samples", self.w_samples)] {
            if !(1..=1000).contains(&value) {
                return Err(bad(field, value, "must be between 1 and 1000"));
            }
        }
        if self.sim_step_s > self.horizon_s {
            return Err(bad(
                "sim_step_s",
                self.sim_step_s,
                "must not exceed horizon_s",
            ));
        }
        Ok(())
    }

    /// Number of checked poses on each arc.
    fn arc_poses(&self) -> usize {
        ((self.horizon_s / self.sim_step_s).round() as usize).max(1)
    }
}

fn bad(field: &'static str, value: impl ToString, problem: &'static str) -> DwaConfigError {
    DwaConfigError {
        field,
        value: value.to_string(),
        problem,
    }
}

/// A DWA controller with its working buffers; one per robot (not shared between threads).
#[derive(Debug, Clone)]
pub struct Dwa {
    config: DwaConfig,
    /// Scan returns of the current call, `(range, x, y)` in the robot frame, only those close
    /// enough to matter, sorted by range.
    returns: Vec<[f32; 3]>,
    /// The ranges of `returns`, in the same order.
    ranges: Vec<f32>,
    /// The x coordinates of `returns`, in the same order (kept apart for vectorised loops).
    xs: Vec<f32>,
    /// The y coordinates of `returns`, in the same order.
    ys: Vec<f32>,
    /// Poses `(x, y, heading)` along every sampled arc of the window `arcs_window`, arc
    /// `i * w_samples + j` at `[(i * w_samples + j) * arc_poses ..]`: the arcs depend only on
    /// the window, which with the default accelerations is the same at every call.
    arcs: Vec<[f32; 3]>,
    /// Distance of each pose of `arcs` from the origin, in the same order.
    arc_norms: Vec<f32>,
    /// The window `(v_lo, v_hi, w_lo, w_hi)` that `arcs` were simulated for.
    arcs_window: Option<[f32; 4]>,
}

/// The pair of speeds DWA chose, with how it judged them.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DwaChoice {
    /// Linear speed command in m/s.
    pub v: f32,
    /// Angular speed command in rad/s.
    pub w: f32,
    /// Smallest gap between the robot's disc and a scan point along the chosen arc, in metres
    /// (`clearance_cap_m` or more when nothing is near).
    pub clearance_m: f32,
    /// Whether every sampled arc collided, so the least bad one was taken.
    pub fallback: bool,
}

impl Dwa {
    /// A controller with checked settings.
    pub fn new(config: DwaConfig) -> Result<Self, DwaConfigError> {
        config.validate()?;
        Ok(Self {
            config,
            returns: Vec::with_capacity(1024),
            ranges: Vec::with_capacity(1024),
            xs: Vec::with_capacity(1024),
            ys: Vec::with_capacity(1024),
            arcs: Vec::new(),
            arc_norms: Vec::new(),
            arcs_window: None,
        })
    }

    /// The settings in use.
    pub fn config(&self) -> &DwaConfig {
        &self.config
    }

    /// Chooses the speeds for the next control period.
    ///
    /// Non-finite inputs are treated as harmless: a non-finite range as no return, a non-finite
    /// current speed as zero, a non-finite goal as straight ahead.
    pub fn choose(&mut self, input: &DwaInput<'_>) -> DwaChoice {
        let c = self.config;
        self.collect_points(&input.scan);
        let v_now = finite_or_zero(input.v).clamp(0.0, c.v_max);
        let w_now = finite_or_zero(input.w).clamp(-c.w_max, c.w_max);
        let goal_distance = if input.goal_distance.is_finite() {
            input.goal_distance.max(0.0)
        } else {
            0.0
        };
        let goal_angle = finite_or_zero(input.goal_angle);
        let goal = [
            goal_distance * goal_angle.cos(),
            goal_distance * goal_angle.sin(),
        ];
        let (v_lo, v_hi) = window(v_now, c.accel_v * c.dt, 0.0, c.v_max);
        let (w_lo, w_hi) = window(w_now, c.accel_w * c.dt, -c.w_max, c.w_max);

        let window = [v_lo, v_hi, w_lo, w_hi];
        if self.arcs_window.map(|a| a.map(f32::to_bits)) != Some(window.map(f32::to_bits)) {
            self.simulate_arcs(window);
        }
        let poses = c.arc_poses();
        let mut best: Option<(f32, DwaChoice)> = None;
        let mut least_bad: Option<(f32, f32, DwaChoice)> = None;
        for i in 0..c.v_samples {
            let v = sample(v_lo, v_hi, i, c.v_samples);
            for j in 0..c.w_samples {
                let w = sample(w_lo, w_hi, j, c.w_samples);
                let first = (i * c.w_samples + j) * poses;
                let arc = &self.arcs[first..first + poses];
                let norms = &self.arc_norms[first..first + poses];
                let (gap, collides) = self.arc_gap(arc, norms, v);
                let end = arc[arc.len() - 1];
                let score = c.heading_weight * heading_score(end, goal)
                    + c.clearance_weight * gap.clamp(0.0, c.clearance_cap_m) / c.clearance_cap_m
                    + c.speed_weight * v / c.v_max;
                let choice = DwaChoice {
                    v,
                    w,
                    clearance_m: gap,
                    fallback: collides,
                };
                if collides {
                    let better =
                        least_bad.is_none_or(|(g, s, _)| gap > g || (gap == g && score > s));
                    if better {
                        least_bad = Some((gap, score, choice));
                    }
                } else if best.is_none_or(|(s, _)| score > s) {
                    best = Some((score, choice));
                }
            }
        }
        match (best, least_bad) {
            (Some((_, choice)), _) => choice,
            (None, Some((_, _, choice))) => choice,
            (None, None) => DwaChoice {
                v: 0.0,
                w: 0.0,
                clearance_m: 0.0,
                fallback: true,
            },
        }
    }

    /// Converts the scan to points in the robot frame, keeping only returns near enough to
    /// change a gap below the cap on some arc, nearest first.
    fn collect_points(&mut self, scan: &ScanView<'_>) {
        let c = &self.config;
        let reach = c.v_max * c.horizon_s + c.radius_m + c.clearance_cap_m;
        self.returns.clear();
        for (i, &r) in scan.ranges.iter().enumerate() {
            if !r.is_finite() || r >= scan.range_max || r > reach || r < 0.0 {
                continue;
            }
            let angle = scan.angle_min + i as f32 * scan.angle_increment;
            self.returns.push([r, r * angle.cos(), r * angle.sin()]);
        }
        self.returns.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]));
        self.ranges.clear();
        self.xs.clear();
        self.ys.clear();
        self.ranges.extend(self.returns.iter().map(|p| p[0]));
        self.xs.extend(self.returns.iter().map(|p| p[1]));
        self.ys.extend(self.returns.iter().map(|p| p[2]));
    }

    /// Fills `self.arcs` with the arcs of every sampled pair of speeds in `window`.
    fn simulate_arcs(&mut self, window: [f32; 4]) {
        let c = self.config;
        let [v_lo, v_hi, w_lo, w_hi] = window;
        self.arcs.clear();
        self.arc_norms.clear();
        for i in 0..c.v_samples {
            let v = sample(v_lo, v_hi, i, c.v_samples);
            for j in 0..c.w_samples {
                let w = sample(w_lo, w_hi, j, c.w_samples);
                self.simulate_arc(v, w);
            }
        }
        self.arcs_window = Some(window);
    }

    /// Appends to `self.arcs` the poses of the unicycle arc `(v, w)` started at the origin.
    fn simulate_arc(&mut self, v: f32, w: f32) {
        let c = &self.config;
        for k in 1..=c.arc_poses() {
            let t = k as f32 * c.sim_step_s;
            let theta = w * t;
            let (x, y) = if w.abs() < 1e-6 {
                (v * t, 0.0)
            } else {
                let r = v / w;
                (r * theta.sin(), r * (1.0 - theta.cos()))
            };
            self.arcs.push([x, y, theta]);
            self.arc_norms.push(x.hypot(y));
        }
    }

    /// Smallest gap between the disc and a point along `arc` (the arc of speed `v`), and
    /// whether it is negative. Only points that some pose can come within the cap of are read;
    /// stops at the first collision, the gap then being the one found so far.
    /// `norms` are the poses' distances from the origin: a point at range `r` is at least
    /// `r - norm` from a pose, which lets the search over points sorted by range stop early
    /// ([`min_squared_distance_below`]) without changing the gap.
    fn arc_gap(&self, arc: &[[f32; 3]], norms: &[f32], v: f32) -> (f32, bool) {
        let c = &self.config;
        let radius_sq = c.radius_m * c.radius_m;
        let reach = v * c.horizon_s + c.radius_m + c.clearance_cap_m;
        let n = self.returns.partition_point(|p| p[0] <= reach);
        let (ranges, xs, ys) = (&self.ranges[..n], &self.xs[..n], &self.ys[..n]);
        let mut min_sq = f32::INFINITY;
        for (pose, &norm) in arc.iter().zip(norms) {
            min_sq = min_squared_distance_below(ranges, xs, ys, [pose[0], pose[1], norm], min_sq);
            if min_sq < radius_sq {
                return (min_sq.sqrt() - c.radius_m, true);
            }
        }
        if n == 0 {
            return (c.clearance_cap_m.max(reach - c.radius_m), false);
        }
        (min_sq.sqrt() - c.radius_m, false)
    }
}

/// Points read between two tests of the range bound in [`min_squared_distance_below`].
const BOUND_BLOCK: usize = 32;

/// Slack of that bound in metres, far above the rounding error of coordinates of a few metres.
const BOUND_SLACK_M: f32 = 1e-3;

/// The smaller of `best` and the smallest squared distance from the pose `(x, y)` at
/// distance `norm` from the origin to the points `(xs[i], ys[i])`, whose ranges `ranges[i]`
/// ascend. A point at range `r` is at least `r - norm` from the pose, so the search stops at
/// the first block of points that cannot come closer than `best`; a minimum has no rounding,
/// so the result is the one over all points.
fn min_squared_distance_below(
    ranges: &[f32],
    xs: &[f32],
    ys: &[f32],
    [x, y, norm]: [f32; 3],
    mut best: f32,
) -> f32 {
    for start in (0..xs.len()).step_by(BOUND_BLOCK) {
        let lower = ranges[start] - norm - BOUND_SLACK_M;
        if lower > 0.0 && lower * lower > best {
            break;
        }
        let end = (start + BOUND_BLOCK).min(xs.len());
        best = best.min(min_squared_distance(&xs[start..end], &ys[start..end], x, y));
    }
    best
}

/// Smallest squared distance from `(x, y)` to the points `(xs[i], ys[i])`, infinite if there
/// are none. Written in lanes of 8 so that it vectorises.
fn min_squared_distance(xs: &[f32], ys: &[f32], x: f32, y: f32) -> f32 {
    const LANES: usize = 8;
    let mut lanes = [f32::INFINITY; LANES];
    let mut cx = xs.chunks_exact(LANES);
    let mut cy = ys.chunks_exact(LANES);
    for (bx, by) in (&mut cx).zip(&mut cy) {
        for k in 0..LANES {
            let dx = bx[k] - x;
            let dy = by[k] - y;
            let d = dx * dx + dy * dy;
            lanes[k] = if d < lanes[k] { d } else { lanes[k] };
        }
    }
    let mut best = lanes.iter().copied().fold(f32::INFINITY, f32::min);
    for (&px, &py) in cx.remainder().iter().zip(cy.remainder()) {
        let dx = px - x;
        let dy = py - y;
        best = best.min(dx * dx + dy * dy);
    }
    best
}

fn finite_or_zero(x: f32) -> f32 {
    if x.is_finite() { x } else { 0.0 }
}

/// The interval reachable from `now` with a change of at most `reach`, inside `[lo, hi]`.
fn window(now: f32, reach: f32, lo: f32, hi: f32) -> (f32, f32) {
    let a = (now - reach).max(lo);
    let b = (now + reach).min(hi);
    if a <= b { (a, b) } else { (now, now) }
}

/// Sample `i` of `n` evenly spaced values from `lo` to `hi` inclusive (the midpoint if `n` is 1).
fn sample(lo: f32, hi: f32, i: usize, n: usize) -> f32 {
    if n == 1 {
        0.5 * (lo + hi)
    } else {
        lo + (hi - lo) * i as f32 / (n - 1) as f32
    }
}

/// `1 - |angle between the pose's heading and the direction to the goal| / pi`, in `[0, 1]`.
fn heading_score(pose: [f32; 3], goal: [f32; 2]) -> f32 {
    let dx = goal[0] - pose[0];
    let dy = goal[1] - pose[1];
    if dx * dx + dy * dy < 1e-12 {
        return 1.0;
    }
    let error = wrap_angle(dy.atan2(dx) - pose[2]);
    1.0 - error.abs() / PI
}

#[cfg(test)]
mod tests;
