//! Summaries as Markdown tables (the paper's layout), CSV and JSON lines.

use crate::csv;
use crate::stats::{Rate, Summary};
use crate::suite::SuiteRow;
use std::fmt::Write;

/// A Markdown table of the summaries, one row per summary, in the paper's layout:
/// `Method | Success | Collision | Path length | Timeout | Time to goal`.
///
/// Rates are percentages with their Wilson 95 % interval; path length is shown as the mean
/// over successful runs, then the mean over all runs; time to goal is the mean over
/// successful runs. A value that does not exist (no successful run) is `n/a`.
pub fn markdown(summaries: &[Summary]) -> String {
    let mut out = String::from(
        "| Method | Success | Collision | Path length (success / all) | Timeout | Time to goal |\n\
         |---|---|---|---|---|---|\n",
    );
    for s in summaries {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} / {:.2} m | {} | {} |",
            s.method,
            percent(&s.success),
            percent(&s.collision),
            s.path_length_m
                .map_or("n/a".to_string(), |p| format!("{p:.2} m")),
            s.path_length_all_m,
            percent(&s.timeout),
            s.time_to_goal_s
                .map_or("n/a".to_string(), |t| format!("{t:.1} s")),
        );
    }
    out
}

fn percent(r: &Rate) -> String {
    format!(
        "{:.2} % [{:.1}, {:.1}]",
        100.0 * r.rate,
        100.0 * r.low,
        100.0 * r.high
    )
}

/// Column names of [`csv`].
pub const CSV_HEADER: &str = "method,scenario,protocol,runs,success_rate,success_low,\
success_high,collision_rate,collision_low,collision_high,timeout_rate,timeout_low,timeout_high,\
path_length_m,path_length_all_m,time_to_goal_s,crashes_per_run";

/// The summaries as CSV with a header line; rates in `[0, 1]`, missing values empty.
pub fn csv(summaries: &[Summary]) -> String {
    let mut out = format!("{CSV_HEADER}\n");
    for s in summaries {
        out.push_str(&csv_row(s));
        out.push('\n');
    }
    out
}

/// One summary as a CSV line of [`CSV_HEADER`]'s columns, without the line break.
fn csv_row(s: &Summary) -> String {
    format!(
        "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
        csv::text(&s.method),
        csv::text(&s.scenario),
        s.protocol,
        s.runs,
        csv::number(s.success.rate),
        csv::number(s.success.low),
        csv::number(s.success.high),
        csv::number(s.collision.rate),
        csv::number(s.collision.low),
        csv::number(s.collision.high),
        csv::number(s.timeout.rate),
        csv::number(s.timeout.low),
        csv::number(s.timeout.high),
        csv::optional(s.path_length_m),
        csv::number(s.path_length_all_m),
        csv::optional(s.time_to_goal_s),
        csv::number(s.crashes_per_run),
    )
}

/// A Markdown table of suite rows, one per (family, method) in the order given:
/// `Family | Method | Layouts x runs | Success | Collision | Timeout | Path length | SPL`,
/// rates with their Wilson 95 % interval, path length over successful runs and over all runs
/// next to the mean shortest route.
pub fn suite_markdown(rows: &[SuiteRow]) -> String {
    let mut out = String::from(
        "| Family | Method | Layouts x runs | Success | Collision | Timeout | Path length (success / all / route) | SPL |\n\
         |---|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let s = &r.summary;
        let _ = writeln!(
            out,
            "| {} | {} | {} x {} | {} | {} | {} | {} / {:.1} / {:.1} m | {:.3} |",
            s.scenario,
            s.method,
            r.layouts,
            s.runs / r.layouts.max(1),
            percent(&s.success),
            percent(&s.collision),
            percent(&s.timeout),
            s.path_length_m
                .map_or("n/a".to_string(), |p| format!("{p:.1}")),
            s.path_length_all_m,
            r.route_length_m,
            r.spl,
        );
    }
    out
}

/// Column names of [`suite_csv`]: those of [`CSV_HEADER`] (`scenario` holds the family, or
/// `all`), then the suite's name, the layouts counted, SPL and the mean shortest route.
pub const SUITE_CSV_HEADER: &str = "method,scenario,protocol,runs,success_rate,success_low,\
success_high,collision_rate,collision_low,collision_high,timeout_rate,timeout_low,timeout_high,\
path_length_m,path_length_all_m,time_to_goal_s,crashes_per_run,suite,layouts,spl,route_length_m";

/// Suite rows as CSV with a header line ([`SUITE_CSV_HEADER`]).
pub fn suite_csv(rows: &[SuiteRow]) -> String {
    let mut out = format!("{SUITE_CSV_HEADER}\n");
    for r in rows {
        let _ = writeln!(
            out,
            "{},{},{},{},{}",
            csv_row(&r.summary),
            csv::text(&r.suite),
            r.layouts,
            csv::number(r.spl),
            csv::number(r.route_length_m)
        );
    }
    out
}

/// Suite rows as JSON lines: the fields of [`Summary`] with `suite`, `layouts`, `spl` and
/// `route_length_m`.
pub fn suite_json_lines(rows: &[SuiteRow]) -> String {
    let mut out = String::new();
    for r in rows {
        // A row holds only strings, numbers and options: serialisation cannot fail.
        out.push_str(&serde_json::to_string(r).unwrap_or_default());
        out.push('\n');
    }
    out
}

/// The summaries as JSON lines: one object per (method, scenario, protocol) with the fields
/// of [`Summary`] (`success_rate`, `collision_rate`, `timeout_rate`, `path_length_m`, ...).
pub fn json_lines(summaries: &[Summary]) -> String {
    let mut out = String::new();
    for s in summaries {
        // A Summary holds only strings, numbers and options: serialisation cannot fail.
        out.push_str(&serde_json::to_string(s).unwrap_or_default());
        out.push('\n');
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::Protocol;
    use crate::stats::{RunOutcome, summarize};

    fn summaries() -> Vec<Summary> {
        let ok = RunOutcome {
            success: true,
            crashes: 1,
            timed_out: false,
            path_length_m: 43.0,
            time_to_goal_s: Some(90.0),
            steps: 450,
        };
        let stuck = RunOutcome {
            success: false,
            crashes: 0,
            timed_out: true,
            path_length_m: 5.0,
            time_to_goal_s: None,
            steps: 1000,
        };
        vec![
            summarize("DWA", "corridor", Protocol::Paper, &[ok, stuck]).unwrap(),
            summarize("EC-HRL, tuned", "corridor", Protocol::Paper, &[stuck]).unwrap(),
        ]
    }

    #[test]
    fn markdown_has_the_paper_columns_and_one_row_per_method() {
        let md = markdown(&summaries());
        let lines: Vec<&str> = md.lines().collect();
        assert_eq!(lines.len(), 4);
        assert!(lines[0].starts_with("| Method | Success | Collision | Path length"));
        assert_eq!(
            lines[2],
            "| DWA | 50.00 % [9.5, 90.5] | 50.00 % [9.5, 90.5] | 43.00 m / 24.00 m \
             | 50.00 % [9.5, 90.5] | 90.0 s |"
        );
        assert!(lines[3].contains("| n/a / 5.00 m |"), "{}", lines[3]);
    }

    #[test]
    fn csv_quotes_names_and_leaves_missing_values_empty() {
        let text = csv(&summaries());
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        let columns = CSV_HEADER.split(',').count();
        assert_eq!(lines[1].split(',').count(), columns);
        assert!(lines[1].starts_with("DWA,corridor,paper,2,0.5,"));
        assert!(lines[2].starts_with("\"EC-HRL, tuned\",corridor,paper,1,0,"));
        assert!(lines[2].contains(",,5,,0"), "{}", lines[2]);
    }

    #[test]
    fn suite_tables_carry_the_family_spl_and_route() {
        let rows: Vec<SuiteRow> = summaries()
            .into_iter()
            .map(|summary| SuiteRow {
                suite: "test".into(),
                summary,
                layouts: 1,
                spl: 0.25,
                route_length_m: 30.0,
            })
            .collect();
        let md = suite_markdown(&rows);
        let line = md.lines().nth(2).unwrap();
        assert_eq!(
            line,
            "| corridor | DWA | 1 x 2 | 50.00 % [9.5, 90.5] | 50.00 % [9.5, 90.5] \
             | 50.00 % [9.5, 90.5] | 43.0 / 24.0 / 30.0 m | 0.250 |"
        );
        let text = suite_csv(&rows);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], SUITE_CSV_HEADER);
        assert_eq!(
            lines[1].split(',').count(),
            SUITE_CSV_HEADER.split(',').count()
        );
        assert!(lines[1].ends_with(",test,1,0.25,30"), "{}", lines[1]);
        let json = suite_json_lines(&rows);
        let o: serde_json::Value = serde_json::from_str(json.lines().next().unwrap()).unwrap();
        assert_eq!(o["spl"], 0.25);
        assert_eq!(o["scenario"], "corridor");
        assert_eq!(o["success_rate"], 0.5);
        let back: SuiteRow = serde_json::from_str(json.lines().next().unwrap()).unwrap();
        assert_eq!(back, rows[0]);
    }

    #[test]
    fn json_lines_hold_one_object_per_summary_with_the_named_fields() {
        let text = json_lines(&summaries());
        let objects: Vec<serde_json::Value> = text
            .lines()
            .map(|l| serde_json::from_str(l).unwrap())
            .collect();
        assert_eq!(objects.len(), 2);
        let o = &objects[0];
        for key in [
            "method",
            "scenario",
            "protocol",
            "runs",
            "success_rate",
            "collision_rate",
            "timeout_rate",
            "path_length_m",
            "path_length_all_m",
            "time_to_goal_s",
        ] {
            assert!(o.get(key).is_some(), "missing {key}");
        }
        assert_eq!(o["success_rate"], 0.5);
        assert_eq!(o["path_length_m"], 43.0);
        let back: Summary = serde_json::from_str(text.lines().next().unwrap()).unwrap();
        assert_eq!(back, summaries()[0]);
    }
}
