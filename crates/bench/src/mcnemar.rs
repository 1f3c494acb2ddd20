//! Paired significance tests: the exact McNemar test on paired success and on paired
//! collision, for every pair of methods evaluated on one scenario under one protocol.
//!
//! Run `k` of every method meets the same episode (same pedestrians, same sensor noise), so
//! two methods' outcomes form pairs. Only the discordant pairs carry evidence: `b` runs where
//! the first method had the event and the second did not, `c` runs the other way round.
//! Under the null hypothesis (both methods have the same rate) each discordant pair falls
//! either way with probability 1/2, so `b ~ Binomial(b + c, 1/2)`, and the exact two-sided
//! p-value is
//!
//! ```text
//! p = min(1, 2 * sum_{i = 0}^{min(b, c)} C(b + c, i) / 2^(b + c)),   p = 1 when b + c = 0.
//! ```

use crate::protocol::Protocol;
use crate::stats::RunOutcome;
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// The exact McNemar test of one event (success or collision) between two methods.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct McNemar {
    /// Runs where only the first method had the event.
    pub first_only: usize,
    /// Runs where only the second method had the event.
    pub second_only: usize,
    /// Exact two-sided p-value, in `[0, 1]`.
    pub p_value: f64,
}

impl McNemar {
    /// The test of the paired events `first[k]`, `second[k]`; `None` when the two slices
    /// differ in length (the runs are not paired).
    pub fn of(first: &[bool], second: &[bool]) -> Option<Self> {
        if first.len() != second.len() {
            return None;
        }
        let first_only = first
            .iter()
            .zip(second)
            .filter(|(a, b)| **a && !**b)
            .count();
        let second_only = first
            .iter()
            .zip(second)
            .filter(|(a, b)| !**a && **b)
            .count();
        Some(Self {
            first_only,
            second_only,
            p_value: exact_p_value(first_only, second_only),
        })
    }
}

/// The exact two-sided McNemar p-value for `b` and `c` discordant pairs (see the module
/// documentation). Summed in logarithms, so it stays accurate for any number of pairs.
pub fn exact_p_value(b: usize, c: usize) -> f64 {
    let n = b + c;
    // With b and c at most 1 apart the smaller tail holds at least half of the binomial
    // mass (exactly half for b + c odd), so the doubled tail is 1; said exactly here, as the
    // sum of logarithms below can fall a rounding error short of it.
    if b.abs_diff(c) <= 1 {
        return 1.0;
    }
    let k = b.min(c);
    // ln C(n, i) 2^-n for i = 0..=k, by the ratio C(n, i + 1) / C(n, i) = (n - i) / (i + 1).
    let mut term = -(n as f64) * std::f64::consts::LN_2;
    let mut terms = Vec::with_capacity(k + 1);
    for i in 0..=k {
        terms.push(term);
        term += ((n - i) as f64).ln() - ((i + 1) as f64).ln();
    }
    let top = terms.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let tail = top.exp() * terms.iter().map(|t| (t - top).exp()).sum::<f64>();
    (2.0 * tail).min(1.0)
}

/// The paired tests of two methods on one scenario under one protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedTest {
    /// Scenario name.
    pub scenario: String,
    /// Crash protocol of the runs.
    pub protocol: Protocol,
    /// The first method.
    pub first: String,
    /// The second method.
    pub second: String,
    /// Number of paired runs.
    pub runs: usize,
    /// The test on reaching the goal.
    pub success: McNemar,
    /// The test on having at least one crash.
    pub collision: McNemar,
}

/// Why paired tests cannot be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error(
    "{first} and {second} on {scenario} have {first_runs} and {second_runs} runs: runs must pair up"
)]
pub struct UnpairedRuns {
    /// Scenario name.
    pub scenario: String,
    /// The first method.
    pub first: String,
    /// Its number of runs.
    pub first_runs: usize,
    /// The second method.
    pub second: String,
    /// Its number of runs.
    pub second_runs: usize,
}

/// The paired tests of every pair of `methods` (name and outcomes in run order), in the
/// order of the list: (0, 1), (0, 2), ..., (1, 2), ...
pub fn paired_tests(
    scenario: &str,
    protocol: Protocol,
    methods: &[(&str, &[RunOutcome])],
) -> Result<Vec<PairedTest>, UnpairedRuns> {
    let mut tests = Vec::new();
    for (i, (first, a)) in methods.iter().enumerate() {
        for (second, b) in &methods[i + 1..] {
            let unpaired = || UnpairedRuns {
                scenario: scenario.to_string(),
                first: first.to_string(),
                first_runs: a.len(),
                second: second.to_string(),
                second_runs: b.len(),
            };
            let events = |runs: &[RunOutcome], f: fn(&RunOutcome) -> bool| -> Vec<bool> {
                runs.iter().map(f).collect()
            };
            let success = McNemar::of(&events(a, |o| o.success), &events(b, |o| o.success))
                .ok_or_else(unpaired)?;
            let collision = McNemar::of(
                &events(a, RunOutcome::collided),
                &events(b, RunOutcome::collided),
            )
            .ok_or_else(unpaired)?;
            tests.push(PairedTest {
                scenario: scenario.to_string(),
                protocol,
                first: first.to_string(),
                second: second.to_string(),
                runs: a.len(),
                success,
                collision,
            });
        }
    }
    Ok(tests)
}

/// A Markdown table of paired tests: per pair, the runs only the first and only the second
/// method succeeded (collided) in, and the exact McNemar p-value.
pub fn markdown(tests: &[PairedTest]) -> String {
    let mut out = String::from(
        "| First | Second | Success: first only / second only | p | \
         Collision: first only / second only | p |\n|---|---|---|---|---|---|\n",
    );
    for t in tests {
        let _ = writeln!(
            out,
            "| {} | {} | {} / {} | {} | {} / {} | {} |",
            t.first,
            t.second,
            t.success.first_only,
            t.success.second_only,
            p_text(t.success.p_value),
            t.collision.first_only,
            t.collision.second_only,
            p_text(t.collision.p_value),
        );
    }
    out
}

/// A p-value for a table: four significant digits, scientific below 0.001.
fn p_text(p: f64) -> String {
    if p < 1e-3 {
        format!("{p:.2e}")
    } else {
        format!("{p:.4}")
    }
}

/// The tests as JSON lines, one object per pair with the fields of [`PairedTest`].
pub fn json_lines(tests: &[PairedTest]) -> String {
    let mut out = String::new();
    for t in tests {
        // Strings, integers and finite floats only: serialisation cannot fail.
        out.push_str(&serde_json::to_string(t).unwrap_or_default());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() <= 1e-12 * b.max(1e-300)
    }

    #[test]
    fn p_values_match_hand_computed_binomial_tails() {
        // No discordant pair: no evidence.
        assert_eq!(exact_p_value(0, 0), 1.0);
        // b = 0, c = 5: 2 / 32.
        assert!(close(exact_p_value(0, 5), 0.0625));
        assert!(close(exact_p_value(5, 0), 0.0625));
        // b = 1, c = 9: 2 (1 + 10) / 1024 = 22 / 1024.
        assert!(close(exact_p_value(1, 9), 22.0 / 1024.0));
        // b = 2, c = 8: 2 (1 + 10 + 45) / 1024 = 112 / 1024.
        assert!(close(exact_p_value(8, 2), 112.0 / 1024.0));
        // Balanced: the doubled tail passes 1 and is capped.
        assert_eq!(exact_p_value(3, 3), 1.0);
        assert_eq!(exact_p_value(4, 5), 1.0);
        // b = 0, c = 30: 2^-29.
        assert!(close(exact_p_value(0, 30), 2f64.powi(-29)));
        // b = 10, c = 30: 2 sum_{i <= 10} C(40, i) / 2^40, the sum in integers.
        let tail: u128 = (0..=10u128).map(|i| binomial(40, i)).sum();
        let exact = 2.0 * tail as f64 / 2f64.powi(40);
        assert!(
            close(exact_p_value(10, 30), exact),
            "{}",
            exact_p_value(10, 30)
        );
        // 5000 pairs: close to the continuity-corrected normal approximation,
        // z = (100 - 1) / sqrt(5000) = 1.400, p = 0.1615.
        let p = exact_p_value(2450, 2550);
        assert!((p - 0.1615).abs() < 0.003, "{p}");
    }

    fn binomial(n: u128, k: u128) -> u128 {
        (0..k).fold(1, |acc, i| acc * (n - i) / (i + 1))
    }

    fn outcome(success: bool, crashes: u32) -> RunOutcome {
        RunOutcome {
            success,
            crashes,
            timed_out: !success,
            path_length_m: 1.0,
            time_to_goal_s: success.then_some(1.0),
            steps: 5,
        }
    }

    #[test]
    fn pairs_count_discordant_runs_of_both_events() {
        let a = [
            outcome(true, 0),
            outcome(true, 1),
            outcome(false, 0),
            outcome(true, 0),
        ];
        let b = [
            outcome(false, 1),
            outcome(true, 0),
            outcome(false, 1),
            outcome(false, 0),
        ];
        let c = [outcome(true, 0); 4];
        let tests = paired_tests(
            "corridor",
            Protocol::Paper,
            &[("A", &a), ("B", &b), ("C", &c)],
        )
        .unwrap();
        let pairs: Vec<(&str, &str)> = tests
            .iter()
            .map(|t| (t.first.as_str(), t.second.as_str()))
            .collect();
        assert_eq!(pairs, [("A", "B"), ("A", "C"), ("B", "C")]);
        let ab = &tests[0];
        assert_eq!((ab.success.first_only, ab.success.second_only), (2, 0));
        assert!(close(ab.success.p_value, 0.5));
        assert_eq!((ab.collision.first_only, ab.collision.second_only), (1, 2));
        assert_eq!(ab.collision.p_value, 1.0);
        let bc = &tests[2];
        assert_eq!((bc.success.first_only, bc.success.second_only), (0, 3));
        assert!(close(bc.success.p_value, 0.25));
        assert_eq!(bc.runs, 4);
        let err = paired_tests("mall", Protocol::Strict, &[("A", &a), ("B", &b[..3])]).unwrap_err();
        assert!(err.to_string().contains("4 and 3 runs"), "{err}");
    }

    #[test]
    fn tables_hold_every_pair_and_its_p_values() {
        let a = [outcome(true, 0); 12];
        let b = [outcome(false, 1); 12];
        let tests = paired_tests("mall", Protocol::Paper, &[("A", &a), ("B", &b)]).unwrap();
        let md = markdown(&tests);
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 3);
        // 12 discordant pairs one way: p = 2 / 4096 = 4.88e-4.
        assert_eq!(lines[2], "| A | B | 12 / 0 | 4.88e-4 | 0 / 12 | 4.88e-4 |");
        let json: serde_json::Value =
            serde_json::from_str(json_lines(&tests).lines().next().unwrap()).unwrap();
        assert_eq!(json["success"]["first_only"], 12);
        assert!(close(
            json["collision"]["p_value"].as_f64().unwrap(),
            2.0 / 4096.0
        ));
        assert_eq!(json["protocol"], "paper");
    }
}
