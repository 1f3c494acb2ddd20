//! How a controller drives, beyond success and collision: speed, turning and clearance,
//! summarised over finished runs. The low-level study (`examples/low_level_behaviour.rs`)
//! uses it to show that different skill weights give different driving.

use crate::runner::RunRecord;
use nav_sim::robot::wrap_angle;
use serde::Serialize;

/// Driving statistics of a set of runs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DrivingSummary {
    /// Number of runs.
    pub runs: usize,
    /// Fraction of runs that reached the goal.
    pub success_rate: f64,
    /// Fraction of runs with at least one crash.
    pub collision_rate: f64,
    /// Fraction of runs that hit the step limit.
    pub timeout_rate: f64,
    /// Mean forward speed over all steps of all runs (m/s): distance driven / time.
    pub mean_speed_mps: f64,
    /// Mean turn rate magnitude over all steps (rad/s), from the heading changes.
    pub mean_turn_rate: f64,
    /// Mean over all steps of the gap between footprint and nearest obstacle (m).
    pub mean_clearance_m: f64,
    /// Fraction of steps with a gap below `near_m` (inside the safety zone).
    pub near_fraction: f64,
}

/// Summarises `records` of a controller whose simulator steps last `dt` seconds; a step
/// counts as near an obstacle when its clearance is below `near_m`. An empty input gives
/// zeros, never NaN.
pub fn summarise_driving(records: &[RunRecord], dt: f32, near_m: f32) -> DrivingSummary {
    let runs = records.len();
    let rate = |count: usize| {
        if runs == 0 {
            0.0
        } else {
            count as f64 / runs as f64
        }
    };
    let mut steps = 0usize;
    let (mut distance, mut turned, mut clearance) = (0.0f64, 0.0f64, 0.0f64);
    let mut near = 0usize;
    for record in records {
        distance += record.outcome.path_length_m;
        for pair in record.poses.windows(2) {
            turned += f64::from(wrap_angle(pair[1][2] - pair[0][2]).abs());
        }
        for &c in &record.clearances_m {
            clearance += f64::from(c);
            near += usize::from(c < near_m);
        }
        steps += record.clearances_m.len();
    }
    let per_step = |total: f64| {
        if steps == 0 {
            0.0
        } else {
            total / steps as f64
        }
    };
    let seconds = steps as f64 * f64::from(dt);
    let per_second = |total: f64| if seconds > 0.0 { total / seconds } else { 0.0 };
    DrivingSummary {
        runs,
        success_rate: rate(records.iter().filter(|r| r.outcome.success).count()),
        collision_rate: rate(records.iter().filter(|r| r.outcome.collided()).count()),
        timeout_rate: rate(records.iter().filter(|r| r.outcome.timed_out).count()),
        mean_speed_mps: per_second(distance),
        mean_turn_rate: per_second(turned),
        mean_clearance_m: per_step(clearance),
        near_fraction: per_step(near as f64),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::RunOutcome;

    fn record(
        success: bool,
        crashes: u32,
        poses: Vec<[f32; 3]>,
        clearances: Vec<f32>,
    ) -> RunRecord {
        let path: f64 = poses
            .windows(2)
            .map(|p| f64::from((p[1][0] - p[0][0]).hypot(p[1][1] - p[0][1])))
            .sum();
        RunRecord {
            run: 0,
            seed: 0,
            outcome: RunOutcome {
                success,
                crashes,
                timed_out: !success && crashes == 0,
                path_length_m: path,
                time_to_goal_s: None,
                steps: clearances.len() as u32,
            },
            poses,
            crash_points: Vec::new(),
            pedestrian_crashes: 0,
            robot_drove_in_crashes: 0,
            pedestrian_gaps_m: vec![f32::INFINITY; clearances.len()],
            velocities: vec![[0.0; 2]; clearances.len()],
            clearances_m: clearances,
            route_length_m: None,
            dt_s: 0.2,
            memory_counts: None,
            shield_replaced: None,
            memory: None,
        }
    }

    #[test]
    fn hand_computed_summary() {
        // Run 1: two steps of 0.1 m straight ahead, clearances 1.0 and 0.2.
        let a = record(
            true,
            0,
            vec![[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]],
            vec![1.0, 0.2],
        );
        // Run 2: turns on the spot by 0.1 rad, then across the -pi/pi seam by 0.1 rad.
        let b = record(
            false,
            1,
            vec![
                [0.0, 0.0, 3.1],
                [0.0, 0.0, 3.2 - std::f32::consts::TAU],
                [0.0, 0.0, -3.0],
            ],
            vec![0.4, 0.6],
        );
        let s = summarise_driving(&[a, b], 0.5, 0.5);
        assert_eq!(s.runs, 2);
        assert_eq!(s.success_rate, 0.5);
        assert_eq!(s.collision_rate, 0.5);
        assert_eq!(s.timeout_rate, 0.0);
        // 0.2 m in 4 steps of 0.5 s.
        assert!((s.mean_speed_mps - 0.1).abs() < 1e-6, "{s:?}");
        // 0.1 + (3.2 - 2 pi + pi ... ) : the second turn is -3.0 - (3.2 - 2 pi) = 0.0832 rad.
        let second = f64::from(-3.0f32 - (3.2f32 - std::f32::consts::TAU));
        assert!(
            (s.mean_turn_rate - (0.1 + second) / 2.0).abs() < 1e-5,
            "{s:?}"
        );
        assert!((s.mean_clearance_m - 0.55).abs() < 1e-6, "{s:?}");
        assert_eq!(s.near_fraction, 0.5);
    }

    #[test]
    fn no_runs_give_zeros_not_nan() {
        let s = summarise_driving(&[], 0.2, 0.5);
        assert_eq!(s.runs, 0);
        assert_eq!(s.success_rate, 0.0);
        assert_eq!(s.mean_speed_mps, 0.0);
        assert_eq!(s.mean_clearance_m, 0.0);
    }
}
