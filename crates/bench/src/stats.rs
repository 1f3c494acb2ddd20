//! Outcomes of test runs and their aggregation into rates with Wilson 95 % intervals.

use crate::protocol::Protocol;
use serde::{Deserialize, Serialize};

/// The normal quantile for a two-sided 95 % interval.
pub const Z_95: f64 = 1.959964;

/// What happened in one test run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct RunOutcome {
    /// The robot reached the goal.
    pub success: bool,
    /// Number of crashes (at most 1 under the strict protocol).
    pub crashes: u32,
    /// The run hit the step limit without reaching the goal (and, under the strict protocol,
    /// without crashing).
    pub timed_out: bool,
    /// Distance the robot's centre travelled, in metres.
    pub path_length_m: f64,
    /// Simulated time until the goal was reached, in seconds; `None` unless `success`.
    pub time_to_goal_s: Option<f64>,
    /// Control steps taken.
    pub steps: u32,
}

impl RunOutcome {
    /// The run had at least one crash.
    pub fn collided(&self) -> bool {
        self.crashes > 0
    }
}

/// A proportion with its Wilson score interval at 95 %.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    /// Runs counted.
    pub count: usize,
    /// `count / runs`, in `[0, 1]`.
    pub rate: f64,
    /// Lower end of the interval, in `[0, 1]`.
    pub low: f64,
    /// Upper end of the interval, in `[0, 1]`.
    pub high: f64,
}

impl Rate {
    /// The rate of `count` out of `n` with its interval; `None` when `n` is 0 or `count > n`.
    pub fn of(count: usize, n: usize) -> Option<Self> {
        let (low, high) = wilson_interval(count, n)?;
        Some(Self {
            count,
            rate: count as f64 / n as f64,
            low,
            high,
        })
    }
}

/// The Wilson score interval of `k` successes in `n` trials at 95 % (`z = 1.959964`):
///
/// ```text
/// p = k / n
/// centre    = (p + z^2 / (2n)) / (1 + z^2 / n)
/// half-width = z / (1 + z^2 / n) * sqrt(p (1 - p) / n + z^2 / (4 n^2))
/// ```
///
/// Unlike the normal approximation it stays inside `[0, 1]` and is not empty at `k = 0` or
/// `k = n`. `None` when `n` is 0 or `k > n`.
pub fn wilson_interval(k: usize, n: usize) -> Option<(f64, f64)> {
    if n == 0 || k > n {
        return None;
    }
    let n = n as f64;
    let p = k as f64 / n;
    let z2 = Z_95 * Z_95;
    let denom = 1.0 + z2 / n;
    let centre = (p + z2 / (2.0 * n)) / denom;
    let half = Z_95 / denom * (p * (1.0 - p) / n + z2 / (4.0 * n * n)).sqrt();
    Some(((centre - half).max(0.0), (centre + half).min(1.0)))
}

/// The statistics of one method on one scenario under one protocol.
///
/// Path length is reported two ways because the paper does not say which it uses:
/// `path_length_m` is the mean over successful runs, `path_length_all_m` the mean over all
/// runs. (The paper lists 14.27 m for GRING in the corridor with 0 % success, which only the
/// second reading can give.)
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Method name, e.g. `DWA`.
    pub method: String,
    /// Scenario name, e.g. `corridor`.
    pub scenario: String,
    /// Crash protocol of the runs.
    pub protocol: Protocol,
    /// Number of runs.
    pub runs: usize,
    /// Fraction of runs that reached the goal.
    pub success_rate: f64,
    /// Fraction of runs with at least one crash.
    pub collision_rate: f64,
    /// Fraction of runs that hit the step limit.
    pub timeout_rate: f64,
    /// Mean path length over successful runs in metres; `None` when no run succeeded.
    pub path_length_m: Option<f64>,
    /// Mean path length over all runs in metres.
    pub path_length_all_m: f64,
    /// Mean time to goal over successful runs in seconds; `None` when no run succeeded.
    pub time_to_goal_s: Option<f64>,
    /// Mean number of crashes per run.
    pub crashes_per_run: f64,
    /// Success count and Wilson 95 % interval.
    pub success: Rate,
    /// Collision count and Wilson 95 % interval.
    pub collision: Rate,
    /// Timeout count and Wilson 95 % interval.
    pub timeout: Rate,
}

/// Why a set of outcomes cannot be summarised.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StatsError {
    /// There were no runs.
    #[error("no runs to summarise for {method} on {scenario}")]
    NoRuns {
        /// Method name.
        method: String,
        /// Scenario name.
        scenario: String,
    },
    /// A run has a path length or time that is negative or not finite.
    #[error("run {run} of {method} on {scenario} has a bad {field}: {value}")]
    BadOutcome {
        /// Method name.
        method: String,
        /// Scenario name.
        scenario: String,
        /// Index of the run.
        run: usize,
        /// The field that is wrong.
        field: &'static str,
        /// Its value.
        value: f64,
    },
}

/// Aggregates the outcomes of `method` on `scenario` under `protocol`.
pub fn summarize(
    method: &str,
    scenario: &str,
    protocol: Protocol,
    outcomes: &[RunOutcome],
) -> Result<Summary, StatsError> {
    let bad = |run: usize, field: &'static str, value: f64| StatsError::BadOutcome {
        method: method.to_string(),
        scenario: scenario.to_string(),
        run,
        field,
        value,
    };
    for (run, o) in outcomes.iter().enumerate() {
        if !(o.path_length_m.is_finite() && o.path_length_m >= 0.0) {
            return Err(bad(run, "path_length_m", o.path_length_m));
        }
        if let Some(t) = o.time_to_goal_s
            && !(t.is_finite() && t >= 0.0)
        {
            return Err(bad(run, "time_to_goal_s", t));
        }
    }
    let n = outcomes.len();
    let count = |f: fn(&RunOutcome) -> bool| outcomes.iter().filter(|o| f(o)).count();
    let rate = |k| {
        Rate::of(k, n).ok_or_else(|| StatsError::NoRuns {
            method: method.to_string(),
            scenario: scenario.to_string(),
        })
    };
    let success = rate(count(|o| o.success))?;
    let collision = rate(count(RunOutcome::collided))?;
    let timeout = rate(count(|o| o.timed_out))?;
    let successful = || outcomes.iter().filter(|o| o.success);
    Ok(Summary {
        method: method.to_string(),
        scenario: scenario.to_string(),
        protocol,
        runs: n,
        success_rate: success.rate,
        collision_rate: collision.rate,
        timeout_rate: timeout.rate,
        path_length_m: mean(successful().map(|o| o.path_length_m)),
        path_length_all_m: mean(outcomes.iter().map(|o| o.path_length_m)).unwrap_or(0.0),
        time_to_goal_s: mean(successful().filter_map(|o| o.time_to_goal_s)),
        crashes_per_run: mean(outcomes.iter().map(|o| f64::from(o.crashes))).unwrap_or(0.0),
        success,
        collision,
        timeout,
    })
}

/// Success weighted by path length (SPL, Anderson et al. 2018): the mean over runs of
/// `S * l / max(p, l)`, with `S` 1 for a successful run and 0 otherwise, `p` the length the
/// robot drove and `l` the length of the shortest route of the run's task. `None` when there
/// are no runs or some `l` is not a positive finite number.
pub fn spl(runs: &[(RunOutcome, f64)]) -> Option<f64> {
    if runs.iter().any(|&(_, l)| !(l.is_finite() && l > 0.0)) {
        return None;
    }
    mean(runs.iter().map(|&(o, l)| {
        if o.success {
            l / o.path_length_m.max(l)
        } else {
            0.0
        }
    }))
}

/// The mean of the values, `None` when there are none.
fn mean(values: impl Iterator<Item = f64>) -> Option<f64> {
    let (sum, n) = values.fold((0.0, 0usize), |(s, n), x| (s + x, n + 1));
    (n > 0).then(|| sum / n as f64)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn outcome(success: bool, crashes: u32, timed_out: bool, path: f64) -> RunOutcome {
        RunOutcome {
            success,
            crashes,
            timed_out,
            path_length_m: path,
            time_to_goal_s: success.then_some(path / 0.5),
            steps: 10,
        }
    }

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 5e-5
    }

    #[test]
    fn wilson_matches_hand_computed_values() {
        // 5/10: centre 0.5, half-width 1.959964 / 1.384146 * sqrt(0.025 + 0.009604) = 0.263386.
        let (lo, hi) = wilson_interval(5, 10).unwrap();
        assert!(close(lo, 0.2366) && close(hi, 0.7634), "{lo} {hi}");
        // 0/10: [0, z^2 / (n + z^2)] = [0, 3.841459 / 13.841459].
        let (lo, hi) = wilson_interval(0, 10).unwrap();
        assert_eq!(lo, 0.0);
        assert!(close(hi, 0.2775), "{hi}");
        // 10/10 mirrors 0/10.
        let (lo, hi) = wilson_interval(10, 10).unwrap();
        assert!(close(lo, 0.7225) && close(hi, 1.0), "{lo} {hi}");
        // 45/100: centre 0.451850, half-width 0.095704.
        let (lo, hi) = wilson_interval(45, 100).unwrap();
        assert!(close(lo, 0.3561) && close(hi, 0.5476), "{lo} {hi}");
        assert_eq!(wilson_interval(0, 0), None);
        assert_eq!(wilson_interval(3, 2), None);
    }

    #[test]
    fn summary_counts_collisions_that_still_succeed() {
        let runs = [
            outcome(true, 0, false, 40.0),
            outcome(true, 2, false, 44.0),
            outcome(false, 1, true, 12.0),
            outcome(false, 0, true, 4.0),
        ];
        let s = summarize("DWA", "corridor", Protocol::Paper, &runs).unwrap();
        assert_eq!(s.runs, 4);
        assert_eq!(s.success_rate, 0.5);
        assert_eq!(s.collision_rate, 0.5);
        assert_eq!(s.timeout_rate, 0.5);
        assert_eq!(s.success.count, 2);
        assert_eq!(s.path_length_m, Some(42.0));
        assert_eq!(s.path_length_all_m, 25.0);
        assert_eq!(s.time_to_goal_s, Some(84.0));
        assert_eq!(s.crashes_per_run, 0.75);
        assert!(s.success.low < 0.5 && s.success.high > 0.5);
    }

    #[test]
    fn summary_without_successes_has_no_success_path_length() {
        let runs = [outcome(false, 1, false, 3.0), outcome(false, 0, true, 5.0)];
        let s = summarize("DWA", "mall", Protocol::Strict, &runs).unwrap();
        assert_eq!(s.path_length_m, None);
        assert_eq!(s.time_to_goal_s, None);
        assert_eq!(s.path_length_all_m, 4.0);
        let json = serde_json::to_string(&s).unwrap();
        assert!(json.contains("\"path_length_m\":null"), "{json}");
        assert!(json.contains("\"protocol\":\"strict\""), "{json}");
    }

    #[test]
    fn spl_weighs_successes_by_the_shortest_route_over_the_driven_path() {
        let runs = [
            (outcome(true, 0, false, 20.0), 10.0),
            (outcome(true, 1, false, 8.0), 10.0),
            (outcome(false, 0, true, 3.0), 10.0),
            (outcome(true, 0, false, 12.5), 10.0),
        ];
        // (0.5 + 1 + 0 + 0.8) / 4: a path shorter than the route (the goal radius) counts 1.
        assert!(close(spl(&runs).unwrap(), 0.575));
        assert_eq!(spl(&[]), None);
        assert_eq!(spl(&[(outcome(true, 0, false, 1.0), 0.0)]), None);
        assert_eq!(spl(&[(outcome(true, 0, false, 1.0), f64::NAN)]), None);
    }

    #[test]
    fn summary_rejects_empty_and_bad_outcomes() {
        let err = summarize("DWA", "mall", Protocol::Paper, &[]).unwrap_err();
        assert!(matches!(err, StatsError::NoRuns { .. }));
        let err = summarize(
            "DWA",
            "mall",
            Protocol::Paper,
            &[outcome(false, 0, true, f64::NAN)],
        )
        .unwrap_err();
        assert!(err.to_string().contains("path_length_m"), "{err}");
    }
}
