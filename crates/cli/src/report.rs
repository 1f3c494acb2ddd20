//! The results of `nav-eval`: the tables printed on stdout and every result file written into
//! the output folder, for scenarios and for suites, in one place.

use std::path::Path;

use anyhow::Result;
use bench::mcnemar::{self, PairedTest};
use bench::social::{self, MethodMetrics};
use bench::stats::Summary;
use bench::suite::{Suite, SuiteRow};
use bench::table::{csv, json_lines, markdown, suite_csv, suite_json_lines, suite_markdown};
use clap::ValueEnum;
use fileio::write_atomic;

use crate::eval::{EvalPlan, MethodRuns, ScenarioResults, SuiteResults};

/// Table format on stdout (all three are written to the output folder).
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
pub enum Format {
    /// Markdown tables in the paper's layout.
    Markdown,
    /// CSV with a header line.
    Csv,
    /// One JSON object per line.
    Json,
}

/// The results of the scenarios evaluated so far: each scenario's Markdown sections are
/// printed as it is added, the files are written by [`ScenarioReport::write`].
#[derive(Debug, Clone)]
pub struct ScenarioReport {
    format: Format,
    markdown: String,
    summaries: Vec<Summary>,
    metrics: Vec<MethodMetrics>,
    paired: Vec<PairedTest>,
    runs_csv: String,
    runs_json: String,
}

impl ScenarioReport {
    /// An empty report printing in `format`.
    pub fn new(format: Format) -> Self {
        Self {
            format,
            markdown: String::new(),
            summaries: Vec::new(),
            metrics: Vec::new(),
            paired: Vec::new(),
            runs_csv: format!("{}\n", social::RUNS_CSV_HEADER),
            runs_json: String::new(),
        }
    }

    /// Adds the results of scenario `name`, one headed section per protocol of the plan
    /// (printed now in Markdown format).
    pub fn add(&mut self, name: &str, results: ScenarioResults, plan: &EvalPlan<'_>) {
        for &protocol in plan.protocols {
            let (group, metrics, paired) = results.of_protocol(protocol);
            let section = format!(
                "\n### {name}, {protocol} protocol ({} runs, seed {})\n\n{}\n\
                 Social and motion metrics (means per run):\n\n{}\n\
                 Paired tests (exact McNemar, two-sided):\n\n{}",
                plan.runs,
                plan.seed,
                markdown(&group),
                social::markdown(&metrics),
                mcnemar::markdown(&paired),
            );
            if self.format == Format::Markdown {
                print!("{section}");
            }
            self.markdown.push_str(&section);
        }
        for m in &results.runs {
            self.add_runs(name, m);
        }
        self.summaries.extend(results.summaries);
        self.metrics.extend(results.metrics);
        self.paired.extend(results.paired);
    }

    fn add_runs(&mut self, place: &str, m: &MethodRuns) {
        self.runs_csv
            .push_str(&social::runs_csv(&m.method, place, m.protocol, &m.runs));
        self.runs_json.push_str(&social::runs_json_lines(
            &m.method, place, m.protocol, &m.runs,
        ));
    }

    /// Prints the CSV or JSON tables (in those formats) and writes every result file into
    /// `out`.
    pub fn write(&self, out: &Path) -> Result<()> {
        match self.format {
            Format::Markdown => {}
            Format::Csv => print!("{}", csv(&self.summaries)),
            Format::Json => print!("{}", json_lines(&self.summaries)),
        }
        let files = [
            ("summary.md", self.markdown.trim_start().to_string()),
            ("summary.csv", csv(&self.summaries)),
            ("summary.jsonl", json_lines(&self.summaries)),
            ("metrics.csv", social::csv(&self.metrics)),
            ("metrics.jsonl", social::json_lines(&self.metrics)),
            ("runs.csv", self.runs_csv.clone()),
            ("runs.jsonl", self.runs_json.clone()),
            ("paired.jsonl", mcnemar::json_lines(&self.paired)),
        ];
        write_files(out, &files)
    }
}

/// Prints the tables of a suite's results in `format` and writes its result files into the
/// plan's output folder.
pub fn write_suite(
    suite: &Suite,
    results: &SuiteResults,
    plan: &EvalPlan<'_>,
    format: Format,
) -> Result<()> {
    let SuiteResults { rows, runs } = results;
    let mut report = String::new();
    let families = suite.families();
    for &protocol in plan.protocols {
        let mut group: Vec<SuiteRow> = rows
            .iter()
            .filter(|r| r.summary.protocol == protocol)
            .cloned()
            .collect();
        // Families outermost (the `all` row last), methods in table order within each.
        group.sort_by_key(|r| {
            families
                .iter()
                .position(|f| f.name() == r.summary.scenario)
                .unwrap_or(usize::MAX)
        });
        let section = format!(
            "\n### suite {}, {protocol} protocol ({} layouts, {} runs each, seed {})\n\n{}",
            suite.name,
            suite.layouts.len(),
            plan.runs,
            plan.seed,
            suite_markdown(&group)
        );
        if format == Format::Markdown {
            print!("{section}");
        }
        report.push_str(&section);
    }
    match format {
        Format::Markdown => {}
        Format::Csv => print!("{}", suite_csv(rows)),
        Format::Json => print!("{}", suite_json_lines(rows)),
    }
    let mut runs_csv = format!("{}\n", social::RUNS_CSV_HEADER);
    let mut runs_json = String::new();
    for (layout, m) in runs {
        runs_csv.push_str(&social::runs_csv(&m.method, layout, m.protocol, &m.runs));
        runs_json.push_str(&social::runs_json_lines(
            &m.method, layout, m.protocol, &m.runs,
        ));
    }
    let files = [
        ("summary.md", report.trim_start().to_string()),
        ("summary.csv", suite_csv(rows)),
        ("summary.jsonl", suite_json_lines(rows)),
        ("runs.csv", runs_csv),
        ("runs.jsonl", runs_json),
    ];
    write_files(plan.out, &files)
}

fn write_files(out: &Path, files: &[(&str, String)]) -> Result<()> {
    for (name, text) in files {
        write_atomic(&out.join(name), text.as_bytes())?;
    }
    Ok(())
}
