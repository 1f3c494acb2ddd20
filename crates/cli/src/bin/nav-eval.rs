//! nav-eval: evaluates navigation methods on the test scenarios and writes tables and figures.

use anyhow::{Context, Result, bail};
use bench::mcnemar::{self, PairedTest};
use bench::navsim::NavScenario;
use bench::protocol::Protocol;
use bench::social::{self, MethodMetrics};
use bench::stats::Summary;
use bench::table::{csv, json_lines, markdown};
use clap::{Parser, ValueEnum};
use fileio::write_atomic;
use nav_cli::eval::{EvalPlan, evaluate_scenario};
use nav_cli::methods::{Method, select};
use nav_sim::config::EnvConfig;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// The learned policies allocate every tensor; mimalloc reuses freed blocks.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Evaluate navigation methods on the test scenarios (paired runs, both crash protocols).
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Scenario names (files SCENARIOS/NAME.toml) or paths to scenario files.
    #[arg(long, value_delimiter = ',', default_values = ["corridor", "mall"])]
    scenario: Vec<String>,
    /// Methods to evaluate; by default every method of the paper whose model is present
    /// (`low-level`, the low level alone with fixed weights, only when named).
    #[arg(long, value_enum, value_delimiter = ',', ignore_case = true)]
    method: Vec<Method>,
    /// Runs per method, scenario and protocol.
    #[arg(long, default_value_t = 100, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    runs: u64,
    /// Base seed: run k of every method uses the same episode seed.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Crash protocol.
    #[arg(long, value_enum, default_value_t = ProtocolChoice::Both)]
    protocol: ProtocolChoice,
    /// Folder with the trained models.
    #[arg(long, default_value = "models")]
    models: PathBuf,
    /// Folder with the scenario files.
    #[arg(long, default_value = "configs/scenarios")]
    scenarios: PathBuf,
    /// Output folder for tables and figures.
    #[arg(long, default_value = "out/eval")]
    out: PathBuf,
    /// Format of the tables printed on stdout (all three are written to the output folder).
    #[arg(long, value_enum, default_value_t = Format::Markdown)]
    format: Format,
    /// Runs per method drawn on the map.
    #[arg(long, default_value_t = 10)]
    figure_runs: usize,
    /// Runs per method (the first K) written as animated GIFs.
    #[arg(long, default_value_t = 0, value_name = "K")]
    animate: usize,
}

/// Which crash protocols to evaluate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum ProtocolChoice {
    /// A crash puts the robot back and the run goes on (the paper's).
    Paper,
    /// The first crash ends the run.
    Strict,
    /// Both, one table each.
    Both,
}

/// Table format on stdout.
#[derive(Debug, Clone, Copy, PartialEq, Eq, ValueEnum)]
enum Format {
    /// Markdown tables in the paper's layout.
    Markdown,
    /// CSV with a header line.
    Csv,
    /// One JSON object per line.
    Json,
}

fn main() -> ExitCode {
    match run(Args::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("nav-eval: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

fn run(args: Args) -> Result<()> {
    let protocols: &[Protocol] = match args.protocol {
        ProtocolChoice::Paper => &[Protocol::Paper],
        ProtocolChoice::Strict => &[Protocol::Strict],
        ProtocolChoice::Both => &Protocol::ALL,
    };
    let files = args
        .scenario
        .iter()
        .map(|s| scenario_file(&args.scenarios, s))
        .collect::<Result<Vec<_>>>()?;
    let (methods, skipped) = select(&args.method, &args.models)?;
    for reason in &skipped {
        eprintln!("nav-eval: warning: skipping {reason}");
    }
    if methods.is_empty() {
        bail!("no method can be evaluated");
    }
    check_writable(&args.out)?;
    let plan = EvalPlan {
        runs: args.runs as usize,
        seed: args.seed,
        protocols,
        figure_runs: args.figure_runs,
        animate: args.animate,
        out: &args.out,
    };
    let mut all: Vec<Summary> = Vec::new();
    let mut all_metrics: Vec<MethodMetrics> = Vec::new();
    let mut all_paired: Vec<PairedTest> = Vec::new();
    let mut runs_csv = format!("{}\n", social::RUNS_CSV_HEADER);
    let mut runs_json = String::new();
    // The Markdown report: one headed table per scenario and protocol.
    let mut report = String::new();
    for (name, file) in &files {
        let scenario = NavScenario::load(file, EnvConfig::default())?;
        let results = evaluate_scenario(name, &scenario, &methods, &plan)?;
        for &protocol in protocols {
            let group: Vec<Summary> = results
                .summaries
                .iter()
                .filter(|s| s.protocol == protocol)
                .cloned()
                .collect();
            let metrics: Vec<MethodMetrics> = results
                .metrics
                .iter()
                .filter(|m| m.protocol == protocol)
                .cloned()
                .collect();
            let paired: Vec<PairedTest> = results
                .paired
                .iter()
                .filter(|t| t.protocol == protocol)
                .cloned()
                .collect();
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
            if args.format == Format::Markdown {
                print!("{section}");
            }
            report.push_str(&section);
        }
        for m in &results.runs {
            runs_csv.push_str(&social::runs_csv(&m.method, name, m.protocol, &m.runs));
            runs_json.push_str(&social::runs_json_lines(
                &m.method, name, m.protocol, &m.runs,
            ));
        }
        all.extend(results.summaries);
        all_metrics.extend(results.metrics);
        all_paired.extend(results.paired);
    }
    match args.format {
        Format::Markdown => {}
        Format::Csv => print!("{}", csv(&all)),
        Format::Json => print!("{}", json_lines(&all)),
    }
    write_atomic(&args.out.join("summary.md"), report.trim_start().as_bytes())?;
    write_atomic(&args.out.join("summary.csv"), csv(&all).as_bytes())?;
    write_atomic(&args.out.join("summary.jsonl"), json_lines(&all).as_bytes())?;
    write_atomic(
        &args.out.join("metrics.csv"),
        social::csv(&all_metrics).as_bytes(),
    )?;
    write_atomic(
        &args.out.join("metrics.jsonl"),
        social::json_lines(&all_metrics).as_bytes(),
    )?;
    write_atomic(&args.out.join("runs.csv"), runs_csv.as_bytes())?;
    write_atomic(&args.out.join("runs.jsonl"), runs_json.as_bytes())?;
    write_atomic(
        &args.out.join("paired.jsonl"),
        mcnemar::json_lines(&all_paired).as_bytes(),
    )?;
    Ok(())
}

/// Fails now, not after the evaluation, when the output folder cannot be written.
fn check_writable(out: &Path) -> Result<()> {
    let probe = out.join(".nav-eval-write-test");
    write_atomic(&probe, b"")
        .and_then(|()| std::fs::remove_file(&probe).map_err(|e| fileio::FileError::io(&probe, e)))
        .with_context(|| format!("--out {} cannot be written", out.display()))
}

/// The name and file of a scenario given by name (looked up in `dir`) or by path.
fn scenario_file(dir: &Path, given: &str) -> Result<(String, PathBuf)> {
    if given.ends_with(".toml") {
        let path = PathBuf::from(given);
        let name = path
            .file_stem()
            .map(|s| s.to_string_lossy().into_owned())
            .with_context(|| format!("scenario path {given} has no file name"))?;
        if !path.is_file() {
            bail!("scenario file {} not found", path.display());
        }
        return Ok((name, path));
    }
    let path = dir.join(format!("{given}.toml"));
    if path.is_file() {
        return Ok((given.to_string(), path));
    }
    let mut known: Vec<String> = std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .filter_map(|e| e.ok())
                .filter_map(|e| {
                    let p = e.path();
                    if p.extension()? != "toml" {
                        return None;
                    }
                    Some(p.file_stem()?.to_string_lossy().into_owned())
                })
                .collect()
        })
        .unwrap_or_default();
    known.sort();
    bail!(
        "unknown scenario `{given}`: no file {} (known scenarios: {})",
        path.display(),
        if known.is_empty() {
            "none".to_string()
        } else {
            known.join(", ")
        }
    )
}
