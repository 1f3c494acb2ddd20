//! Social and motion metrics of test runs, beyond success and collision: how close the robot
//! came to people and how long it stayed in their space, what it crashed into, how efficient
//! its path was (SPL) and how smoothly it drove.
//!
//! Definitions (per run, from a [`RunRecord`]):
//! - **gap to a pedestrian**: the distance between the robot's footprint and a pedestrian's
//!   disc after a step, 0 at a crash into that pedestrian; the run's minimum over steps and
//!   pedestrians is `min_pedestrian_gap_m`;
//! - **time within 0.45 m / 1.2 m**: simulated seconds after steps whose gap was below
//!   0.45 m (intimate distance, Hall's proxemics) or 1.2 m (personal distance);
//! - **pedestrian and wall crashes**: a crash that touched a pedestrian counts as a
//!   pedestrian crash, one into walls alone as a wall crash;
//! - **SPL** (Anderson et al. 2018): `S l / max(p, l)` with `S` 1 on success and 0 otherwise,
//!   `l` the length of the map planner's A* route from the start to the goal and `p` the
//!   length driven; runs without a route are left out of the mean;
//! - **jerk**: with the driven speeds `v_1 .. v_T` of the steps and `v_0 = v_{-1} = 0` (at
//!   rest before the run), `j_t = (v_t - 2 v_{t-1} + v_{t-2}) / dt^2` for `t = 1 .. T`, the
//!   mean of `|j_t|` over the run, for the linear speed (m/s^3) and the turn rate (rad/s^3);
//! - **time standing still**: simulated seconds of steps whose linear speed was below
//!   [`STANDING_SPEED`].
//!
//! A method's figures are means over its runs; the minimum gap is also given as the smallest
//! over all runs.

use crate::csv;
use crate::protocol::Protocol;
use crate::runner::RunRecord;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// Gap below which a pedestrian's intimate space is entered, in metres.
pub const INTIMATE_M: f32 = 0.45;
/// Gap below which a pedestrian's personal space is entered, in metres.
pub const PERSONAL_M: f32 = 1.2;
/// Linear speed below which the robot counts as standing still, in m/s.
pub const STANDING_SPEED: f32 = 0.05;

/// The social and motion metrics of one run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunMetrics {
    /// Index of the run.
    pub run: usize,
    /// The run reached the goal.
    pub success: bool,
    /// Crashes of the run.
    pub crashes: u32,
    /// Crashes that touched a pedestrian.
    pub pedestrian_crashes: u32,
    /// Crashes into walls alone.
    pub wall_crashes: u32,
    /// Pedestrian crashes where the robot drove into the pedestrian.
    pub robot_drove_in_crashes: u32,
    /// Pedestrian crashes where the pedestrian walked into a robot standing still, passing
    /// by or moving away.
    pub walked_into_robot_crashes: u32,
    /// Smallest gap between the footprint and a pedestrian over the run, in metres; `None`
    /// without pedestrians.
    pub min_pedestrian_gap_m: Option<f64>,
    /// Seconds with a pedestrian closer than [`INTIMATE_M`].
    pub time_within_0_45_m_s: f64,
    /// Seconds with a pedestrian closer than [`PERSONAL_M`].
    pub time_within_1_2_m_s: f64,
    /// Success weighted by path length; `None` without a planned route.
    pub spl: Option<f64>,
    /// Length of the planner's route from the start to the goal, in metres.
    pub route_length_m: Option<f64>,
    /// Distance driven, in metres.
    pub path_length_m: f64,
    /// Mean absolute linear jerk, in m/s^3.
    pub linear_jerk: f64,
    /// Mean absolute angular jerk, in rad/s^3.
    pub angular_jerk: f64,
    /// Seconds with a linear speed below [`STANDING_SPEED`].
    pub standing_still_s: f64,
    /// Simulated duration of the run, in seconds.
    pub duration_s: f64,
    /// Routes the scan memory planned (`*-memory` methods; `None` for the others, and where a
    /// record written before these fields is read).
    pub memory_plans: Option<u32>,
    /// Of those, plans that found no route.
    pub memory_no_route: Option<u32>,
    /// Plans whose route needed the fallback inflation.
    pub memory_fallback_routes: Option<u32>,
    /// Plans that proposed a detour and waited.
    pub memory_detours_waited: Option<u32>,
    /// Detours taken (the route abandoned for a longer one).
    pub memory_detours_taken: Option<u32>,
    /// Steps whose command the safety filter replaced (`None` without a filter, and where a
    /// record written before this field is read).
    pub shield_replaced_steps: Option<u32>,
}

impl RunMetrics {
    /// The metrics of `record`.
    pub fn of(record: &RunRecord) -> Self {
        let dt = record.dt_s;
        let o = &record.outcome;
        let seconds_below = |limit: f32| {
            let steps = record
                .pedestrian_gaps_m
                .iter()
                .filter(|&&g| g < limit)
                .count();
            steps as f64 * dt
        };
        let min_gap = record
            .pedestrian_gaps_m
            .iter()
            .copied()
            .filter(|g| g.is_finite())
            .reduce(f32::min)
            .map(f64::from);
        let spl = record.route_length_m.map(|l| {
            if !o.success {
                0.0
            } else if l <= 0.0 {
                1.0
            } else {
                l / o.path_length_m.max(l)
            }
        });
        let counts = record.memory_counts;
        let standing = record
            .velocities
            .iter()
            .filter(|v| v[0].abs() < STANDING_SPEED)
            .count();
        Self {
            run: record.run,
            success: o.success,
            crashes: o.crashes,
            pedestrian_crashes: record.pedestrian_crashes,
            wall_crashes: o.crashes.saturating_sub(record.pedestrian_crashes),
            robot_drove_in_crashes: record.robot_drove_in_crashes,
            walked_into_robot_crashes: record
                .pedestrian_crashes
                .saturating_sub(record.robot_drove_in_crashes),
            min_pedestrian_gap_m: min_gap,
            time_within_0_45_m_s: seconds_below(INTIMATE_M),
            time_within_1_2_m_s: seconds_below(PERSONAL_M),
            spl,
            route_length_m: record.route_length_m,
            path_length_m: o.path_length_m,
            linear_jerk: mean_abs_jerk(record.velocities.iter().map(|v| v[0]), dt),
            angular_jerk: mean_abs_jerk(record.velocities.iter().map(|v| v[1]), dt),
            standing_still_s: standing as f64 * dt,
            duration_s: f64::from(o.steps) * dt,
            memory_plans: counts.map(|c| c.plans),
            memory_no_route: counts.map(|c| c.no_route),
            memory_fallback_routes: counts.map(|c| c.fallback_routes),
            memory_detours_waited: counts.map(|c| c.detours_waited),
            memory_detours_taken: counts.map(|c| c.detours_taken),
            shield_replaced_steps: record.shield_replaced,
        }
    }
}

/// The mean of `|j_t|` over a run's speeds (see the module documentation); 0 for a run
/// without steps or with a non-positive `dt`.
pub fn mean_abs_jerk(speeds: impl Iterator<Item = f32>, dt: f64) -> f64 {
    if dt <= 0.0 {
        return 0.0;
    }
    let (mut previous, mut before) = (0.0f64, 0.0f64);
    let (mut sum, mut n) = (0.0f64, 0usize);
    for v in speeds {
        let v = f64::from(v);
        sum += (v - 2.0 * previous + before).abs();
        n += 1;
        before = previous;
        previous = v;
    }
    if n == 0 {
        0.0
    } else {
        sum / (n as f64 * dt * dt)
    }
}

/// The social and motion metrics of one method on one scenario under one protocol: means
/// over its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MethodMetrics {
    /// Method name.
    pub method: String,
    /// Scenario name.
    pub scenario: String,
    /// Crash protocol.
    pub protocol: Protocol,
    /// Number of runs.
    pub runs: usize,
    /// Mean over runs of each run's smallest gap to a pedestrian, in metres; `None` without
    /// pedestrians.
    pub min_pedestrian_gap_m: Option<f64>,
    /// The smallest gap to a pedestrian in any run, in metres.
    pub min_pedestrian_gap_all_m: Option<f64>,
    /// Mean seconds per run within [`INTIMATE_M`] of a pedestrian.
    pub time_within_0_45_m_s: f64,
    /// Mean seconds per run within [`PERSONAL_M`] of a pedestrian.
    pub time_within_1_2_m_s: f64,
    /// Mean crashes into pedestrians per run.
    pub pedestrian_crashes_per_run: f64,
    /// Mean crashes into walls per run.
    pub wall_crashes_per_run: f64,
    /// Runs with at least one crash into a pedestrian.
    pub runs_with_pedestrian_crash: usize,
    /// Runs with at least one crash into walls.
    pub runs_with_wall_crash: usize,
    /// Mean pedestrian crashes per run where the robot drove into the pedestrian.
    pub robot_drove_in_per_run: f64,
    /// Mean pedestrian crashes per run where a pedestrian walked into the robot.
    pub walked_into_robot_per_run: f64,
    /// Mean SPL over the runs with a route; `None` when no run had one.
    pub spl: Option<f64>,
    /// Mean absolute linear jerk, in m/s^3.
    pub linear_jerk: f64,
    /// Mean absolute angular jerk, in rad/s^3.
    pub angular_jerk: f64,
    /// Mean seconds per run standing still.
    pub standing_still_s: f64,
}

/// The means of the runs' metrics; `None` for no runs.
pub fn method_metrics(
    method: &str,
    scenario: &str,
    protocol: Protocol,
    runs: &[RunMetrics],
) -> Option<MethodMetrics> {
    if runs.is_empty() {
        return None;
    }
    let mean = |f: &dyn Fn(&RunMetrics) -> f64| runs.iter().map(f).sum::<f64>() / runs.len() as f64;
    let mean_some = |f: &dyn Fn(&RunMetrics) -> Option<f64>| {
        let values: Vec<f64> = runs.iter().filter_map(f).collect();
        (!values.is_empty()).then(|| values.iter().sum::<f64>() / values.len() as f64)
    };
    Some(MethodMetrics {
        method: method.to_string(),
        scenario: scenario.to_string(),
        protocol,
        runs: runs.len(),
        min_pedestrian_gap_m: mean_some(&|r| r.min_pedestrian_gap_m),
        min_pedestrian_gap_all_m: runs
            .iter()
            .filter_map(|r| r.min_pedestrian_gap_m)
            .reduce(f64::min),
        time_within_0_45_m_s: mean(&|r| r.time_within_0_45_m_s),
        time_within_1_2_m_s: mean(&|r| r.time_within_1_2_m_s),
        pedestrian_crashes_per_run: mean(&|r| f64::from(r.pedestrian_crashes)),
        wall_crashes_per_run: mean(&|r| f64::from(r.wall_crashes)),
        runs_with_pedestrian_crash: runs.iter().filter(|r| r.pedestrian_crashes > 0).count(),
        runs_with_wall_crash: runs.iter().filter(|r| r.wall_crashes > 0).count(),
        robot_drove_in_per_run: mean(&|r| f64::from(r.robot_drove_in_crashes)),
        walked_into_robot_per_run: mean(&|r| f64::from(r.walked_into_robot_crashes)),
        spl: mean_some(&|r| r.spl),
        linear_jerk: mean(&|r| r.linear_jerk),
        angular_jerk: mean(&|r| r.angular_jerk),
        standing_still_s: mean(&|r| r.standing_still_s),
    })
}

/// A Markdown table of the methods' metrics, one row per method.
pub fn markdown(methods: &[MethodMetrics]) -> String {
    let mut out = String::from(
        "| Method | Min gap to a pedestrian (mean / least) | Time within 0.45 m | \
         Time within 1.2 m | Crashes into pedestrians / walls per run | \
         Pedestrian crashes: robot drove in / walked into robot | SPL | \
         Jerk linear / angular | Standing still |\n|---|---|---|---|---|---|---|---|---|\n",
    );
    let opt = |x: Option<f64>, unit: &str| x.map_or("n/a".to_string(), |x| format!("{x:.2}{unit}"));
    for m in methods {
        let _ = writeln!(
            out,
            "| {} | {} / {} | {:.1} s | {:.1} s | {:.2} / {:.2} | {:.2} / {:.2} | {} | {:.2} m/s³ / {:.2} rad/s³ | {:.1} s |",
            m.method,
            opt(m.min_pedestrian_gap_m, " m"),
            opt(m.min_pedestrian_gap_all_m, " m"),
            m.time_within_0_45_m_s,
            m.time_within_1_2_m_s,
            m.pedestrian_crashes_per_run,
            m.wall_crashes_per_run,
            m.robot_drove_in_per_run,
            m.walked_into_robot_per_run,
            opt(m.spl, ""),
            m.linear_jerk,
            m.angular_jerk,
            m.standing_still_s,
        );
    }
    out
}

/// Column names of [`csv`].
pub const CSV_HEADER: &str = "method,scenario,protocol,runs,min_pedestrian_gap_m,\
min_pedestrian_gap_all_m,time_within_0_45_m_s,time_within_1_2_m_s,pedestrian_crashes_per_run,\
wall_crashes_per_run,runs_with_pedestrian_crash,runs_with_wall_crash,spl,linear_jerk,\
angular_jerk,standing_still_s,robot_drove_in_per_run,walked_into_robot_per_run";

/// The methods' metrics as CSV with a header line, missing values empty.
pub fn csv(methods: &[MethodMetrics]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for m in methods {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv::text(&m.method),
            csv::text(&m.scenario),
            m.protocol,
            m.runs,
            csv::optional(m.min_pedestrian_gap_m),
            csv::optional(m.min_pedestrian_gap_all_m),
            csv::number(m.time_within_0_45_m_s),
            csv::number(m.time_within_1_2_m_s),
            csv::number(m.pedestrian_crashes_per_run),
            csv::number(m.wall_crashes_per_run),
            m.runs_with_pedestrian_crash,
            m.runs_with_wall_crash,
            csv::optional(m.spl),
            csv::number(m.linear_jerk),
            csv::number(m.angular_jerk),
            csv::number(m.standing_still_s),
            csv::number(m.robot_drove_in_per_run),
            csv::number(m.walked_into_robot_per_run),
        );
    }
    out
}

/// Column names of [`runs_csv`].
pub const RUNS_CSV_HEADER: &str = "method,scenario,protocol,run,success,crashes,\
pedestrian_crashes,wall_crashes,min_pedestrian_gap_m,time_within_0_45_m_s,time_within_1_2_m_s,\
spl,route_length_m,path_length_m,linear_jerk,angular_jerk,standing_still_s,duration_s,\
robot_drove_in_crashes,walked_into_robot_crashes,memory_plans,memory_no_route,\
memory_fallback_routes,memory_detours_waited,memory_detours_taken,shield_replaced_steps";

/// One method's runs as CSV rows (no header; see [`RUNS_CSV_HEADER`]).
pub fn runs_csv(method: &str, scenario: &str, protocol: Protocol, runs: &[RunMetrics]) -> String {
    let mut out = String::new();
    for r in runs {
        let _ = writeln!(
            out,
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
            csv::text(method),
            csv::text(scenario),
            protocol,
            r.run,
            r.success,
            r.crashes,
            r.pedestrian_crashes,
            r.wall_crashes,
            csv::optional(r.min_pedestrian_gap_m),
            csv::number(r.time_within_0_45_m_s),
            csv::number(r.time_within_1_2_m_s),
            csv::optional(r.spl),
            csv::optional(r.route_length_m),
            csv::number(r.path_length_m),
            csv::number(r.linear_jerk),
            csv::number(r.angular_jerk),
            csv::number(r.standing_still_s),
            csv::number(r.duration_s),
            r.robot_drove_in_crashes,
            r.walked_into_robot_crashes,
            count(r.memory_plans),
            count(r.memory_no_route),
            count(r.memory_fallback_routes),
            count(r.memory_detours_waited),
            count(r.memory_detours_taken),
            count(r.shield_replaced_steps),
        );
    }
    out
}

/// A count for a CSV cell: empty where there is none.
fn count(n: Option<u32>) -> String {
    n.map_or_else(String::new, |n| n.to_string())
}

/// One JSON object per line: `T`'s fields (no field of these types can fail to serialise).
pub fn json_lines<T: Serialize>(items: &[T]) -> String {
    let mut out = String::new();
    for item in items {
        out.push_str(&serde_json::to_string(item).unwrap_or_default());
        out.push('\n');
    }
    out
}

/// One method's runs as JSON lines: each [`RunMetrics`] with the method, scenario and
/// protocol in front.
pub fn runs_json_lines(
    method: &str,
    scenario: &str,
    protocol: Protocol,
    runs: &[RunMetrics],
) -> String {
    let mut out = String::new();
    for r in runs {
        let mut object = serde_json::Map::new();
        object.insert("method".into(), method.into());
        object.insert("scenario".into(), scenario.into());
        object.insert("protocol".into(), protocol.name().into());
        if let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(r) {
            object.extend(fields);
        }
        out.push_str(&serde_json::Value::Object(object).to_string());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::stats::RunOutcome;

    fn record(success: bool, crashes: u32, path: f64) -> RunRecord {
        RunRecord {
            run: 3,
            seed: 7,
            outcome: RunOutcome {
                success,
                crashes,
                timed_out: !success,
                path_length_m: path,
                time_to_goal_s: success.then_some(1.0),
                steps: 5,
            },
            poses: vec![[0.0; 3]; 6],
            crash_points: Vec::new(),
            clearances_m: vec![1.0; 5],
            pedestrian_crashes: 1,
            robot_drove_in_crashes: 1,
            // Two steps inside 1.2 m, one of them inside 0.45 m.
            pedestrian_gaps_m: vec![3.0, 1.0, 0.3, 2.0, f32::INFINITY],
            // Linear speeds 0.5, 0.5, 0, 0, 0.5; turn rates 0, 1, 1, 0, 0.
            velocities: vec![[0.5, 0.0], [0.5, 1.0], [0.0, 1.0], [0.0, 0.0], [0.5, 0.0]],
            route_length_m: Some(8.0),
            dt_s: 0.5,
            memory_counts: None,
            shield_replaced: None,
            memory: None,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-9
    }

    #[test]
    fn run_metrics_match_hand_computed_values() {
        let m = RunMetrics::of(&record(true, 3, 10.0));
        assert_eq!((m.crashes, m.pedestrian_crashes, m.wall_crashes), (3, 1, 2));
        assert_eq!(
            (m.robot_drove_in_crashes, m.walked_into_robot_crashes),
            (1, 0)
        );
        assert!(close(m.min_pedestrian_gap_m.unwrap(), f64::from(0.3f32)));
        assert!(close(m.time_within_0_45_m_s, 0.5));
        assert!(close(m.time_within_1_2_m_s, 1.0));
        // SPL: 8 / max(10, 8).
        assert!(close(m.spl.unwrap(), 0.8));
        // Linear, v = 0.5, 0.5, 0, 0, 0.5 after two zeros: second differences 0.5, -0.5,
        // -0.5, 0.5, 0.5; mean |.| = 0.5, over dt^2 = 0.25: 2.
        assert!(close(m.linear_jerk, 2.0), "{}", m.linear_jerk);
        // Angular: w = 0, 1, 1, 0, 0: 0, 1, -1, -1, 1: mean 0.8 / 0.25 = 3.2.
        assert!(close(m.angular_jerk, 3.2), "{}", m.angular_jerk);
        // Two steps at v = 0.
        assert!(close(m.standing_still_s, 1.0));
        assert!(close(m.duration_s, 2.5));
        // A failed run scores 0, a shorter drive than the route 1.
        assert_eq!(RunMetrics::of(&record(false, 0, 10.0)).spl, Some(0.0));
        assert_eq!(RunMetrics::of(&record(true, 1, 6.0)).spl, Some(1.0));
    }

    #[test]
    fn method_metrics_are_means_and_runs_without_pedestrians_have_no_gap() {
        let mut lonely = record(false, 0, 4.0);
        lonely.pedestrian_gaps_m = vec![f32::INFINITY; 5];
        lonely.pedestrian_crashes = 0;
        lonely.route_length_m = None;
        let runs = [
            RunMetrics::of(&record(true, 3, 10.0)),
            RunMetrics::of(&lonely),
        ];
        assert_eq!(runs[1].min_pedestrian_gap_m, None);
        let m = method_metrics("EC-HRL", "mall", Protocol::Paper, &runs).unwrap();
        assert_eq!(m.runs, 2);
        assert!(close(m.min_pedestrian_gap_m.unwrap(), f64::from(0.3f32)));
        assert!(close(m.time_within_0_45_m_s, 0.25));
        assert!(close(m.pedestrian_crashes_per_run, 0.5));
        assert!(close(m.wall_crashes_per_run, 1.0));
        assert_eq!(
            (m.runs_with_pedestrian_crash, m.runs_with_wall_crash),
            (1, 1)
        );
        // Only the run with a route enters the SPL mean.
        assert!(close(m.spl.unwrap(), 0.8));
        assert!(method_metrics("EC-HRL", "mall", Protocol::Paper, &[]).is_none());
    }

    #[test]
    fn tables_have_one_row_per_method_and_named_columns() {
        let runs = [RunMetrics::of(&record(true, 3, 10.0))];
        let m = method_metrics("EC-HRL, tuned", "mall", Protocol::Paper, &runs).unwrap();
        let md = markdown(std::slice::from_ref(&m));
        let row = md.lines().nth(2).unwrap();
        assert!(
            row.starts_with(
                "| EC-HRL, tuned | 0.30 m / 0.30 m | 0.5 s | 1.0 s | 1.00 / 2.00 | 1.00 / 0.00 | 0.80 |"
            ),
            "{row}"
        );
        let text = csv(std::slice::from_ref(&m));
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0].split(',').count(), CSV_HEADER.split(',').count());
        assert_eq!(
            lines[1].split(',').count(),
            CSV_HEADER.split(',').count() + 1
        );
        assert!(lines[1].starts_with("\"EC-HRL, tuned\",mall,paper,1,"));
        let rows = runs_csv("DWA", "mall", Protocol::Strict, &runs);
        assert_eq!(
            rows.lines().next().unwrap().split(',').count(),
            RUNS_CSV_HEADER.split(',').count()
        );
        let line = runs_json_lines("DWA", "mall", Protocol::Strict, &runs);
        let run: serde_json::Value = serde_json::from_str(line.trim()).unwrap();
        assert_eq!(
            (run["method"].as_str(), run["protocol"].as_str()),
            (Some("DWA"), Some("strict"))
        );
        assert_eq!(run["run"], 3);
        assert_eq!(run["wall_crashes"], 2);
        let json: serde_json::Value = serde_json::from_str(json_lines(&[m]).trim()).unwrap();
        assert_eq!(json["spl"], 0.8);
        assert_eq!(json["runs_with_wall_crash"], 1);
    }
}
