//! nav-eval: evaluates navigation methods on the test scenarios, or on a benchmark suite of
//! generated layouts, and writes tables and figures.

use anyhow::{Context, Result, bail};
use bench::mcnemar::{self, PairedTest};
use bench::navsim::NavScenario;
use bench::protocol::Protocol;
use bench::recovery::StuckRecovery;
use bench::social::{self, MethodMetrics};
use bench::stats::Summary;
use bench::suite::{Suite, SuiteRow};
use bench::table::{csv, json_lines, markdown, suite_csv, suite_json_lines, suite_markdown};
use clap::{Parser, ValueEnum};
use fileio::write_atomic;
use hrl::weights::{SkillWeights, WEIGHT_COUNT, WEIGHT_MAX, WEIGHT_NAMES};
use nav_cli::eval::{EvalPlan, SuiteResults, evaluate_scenario, evaluate_suite_methods};
use nav_cli::methods::{Method, MethodOptions, RECOVERY_HOLD_STEPS, Selected, select};
use nav_cli::provenance::Invocation;
use nav_sim::config::EnvConfig;
use nav_sim::explored::ExplorerConfig;
use nav_sim::planner::PlannerConfig;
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
    /// A benchmark suite file (configs/suites/*.toml) to evaluate in place of scenarios:
    /// tables per layout family and overall, with SPL.
    #[arg(long, conflicts_with = "scenario")]
    suite: Option<PathBuf>,
    /// Methods to evaluate; by default every method of the paper whose model is present
    /// (`low-level`, the low level alone with fixed weights, only when named).
    #[arg(long, value_enum, value_delimiter = ',', ignore_case = true)]
    method: Vec<Method>,
    /// Runs per method, scenario and protocol [default: 100]; with --suite, runs per layout
    /// [default: 2].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000))]
    runs: Option<u64>,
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
    /// Runs per method drawn on the map (with --suite: on the first layout of each family).
    #[arg(long, default_value_t = 10)]
    figure_runs: usize,
    /// With --suite: failed runs per method (the first K, in suite order) drawn each on its
    /// own layout.
    #[arg(long, default_value_t = 0, value_name = "K", requires = "suite")]
    figure_failures: usize,
    /// Runs per method (the first K) written as animated GIFs.
    #[arg(long, default_value_t = 0, value_name = "K")]
    animate: usize,
    /// Metres ahead on the route that the route-following methods (dwa-route, hrl-route,
    /// ec-hrl-route) steer for, in place of each one's default.
    #[arg(long)]
    route_lookahead: Option<f32>,
    /// The learned route methods (hrl-route, ec-hrl-route, low-level-route) turn in place
    /// toward the route's point once it lies more than DEG degrees off their heading, until
    /// it is within 20 (where the scan leaves the footprint room to turn); `off`: never.
    #[arg(long, value_name = "DEG|off", default_value = "45", value_parser = turn_above)]
    turn_in_place: TurnInPlace,
    /// Clearance in metres that the routes of the `*-memory` methods keep from the walls
    /// their scans have shown (the inflation of their planner).
    #[arg(long, value_name = "M", default_value_t = ExplorerConfig::default().planner.inflation)]
    memory_inflation: f32,
    /// The `*-memory` methods plan a new route on their scan memory every this many steps.
    #[arg(long, value_name = "STEPS", default_value_t = ExplorerConfig::default().replan_every)]
    memory_replan_every: u32,
    /// The `*-memory` methods' routes pay this many times the length of a cell no scan has
    /// seen yet (1: unseen space counts as free as space seen free; at most 10).
    #[arg(long, value_name = "X", default_value_t = ExplorerConfig::default().unseen_cost)]
    memory_unseen_cost: f32,
    /// The scan memory of the `*-memory` methods covers the box of start and goal widened by
    /// this many metres on each side.
    #[arg(long, value_name = "M", default_value_t = ExplorerConfig::default().margin_m)]
    memory_margin: f32,
    /// The `*-memory` methods take a route more than `--memory-detour` metres longer than what
    /// is left of their current one only after this many plans in a row proposed one
    /// (0: at once).
    #[arg(long, value_name = "PLANS", default_value_t = ExplorerConfig::default().detour_patience)]
    memory_detour_patience: u32,
    /// A new route of the `*-memory` methods more than this many metres longer than what is
    /// left of the current one is a detour (see `--memory-detour-patience`).
    #[arg(long, value_name = "M", default_value_t = ExplorerConfig::default().detour_m)]
    memory_detour: f32,
    /// The five fixed skill weights (collision, progress, speed, smoothness, safety; each in
    /// [0, 0.2]) of the low level alone (low-level, low-level-route, low-level-memory).
    #[arg(long, value_name = "W,W,W,W,W", value_parser = skill_weights)]
    low_level_weights: Option<SkillWeights>,
    /// The learned methods try other motions (turns in place, arcs, straight on) once their
    /// robot has not moved for STEPS steps under their commands, and hold the first that
    /// moves it for 1 s (off by default).
    #[arg(long, value_name = "STEPS", value_parser = clap::value_parser!(u32).range(1..))]
    stuck_recovery: Option<u32>,
}

/// Parses `--low-level-weights`: five comma-separated numbers, each in [0, 0.2].
fn skill_weights(text: &str) -> Result<SkillWeights, String> {
    let numbers = text
        .split(',')
        .map(|part| {
            let x: f32 = part
                .trim()
                .parse()
                .map_err(|_| format!("`{}` is not a number", part.trim()))?;
            if (0.0..=WEIGHT_MAX).contains(&x) {
                Ok(x)
            } else {
                Err(format!("weight {x} is outside [0, {WEIGHT_MAX}]"))
            }
        })
        .collect::<Result<Vec<f32>, String>>()?;
    let weights: [f32; WEIGHT_COUNT] = numbers.try_into().map_err(|given: Vec<f32>| {
        format!(
            "{WEIGHT_COUNT} weights are needed ({}), {} given",
            WEIGHT_NAMES.join(", "),
            given.len()
        )
    })?;
    Ok(SkillWeights(weights))
}

/// The `--turn-in-place` setting: an angle in degrees, or none.
#[derive(Debug, Clone, Copy)]
struct TurnInPlace(Option<f32>);

/// Parses `--turn-in-place`: `off`, or a number of degrees (checked when the methods load).
fn turn_above(text: &str) -> Result<TurnInPlace, String> {
    if text == "off" {
        return Ok(TurnInPlace(None));
    }
    text.parse::<f32>()
        .map(|deg| TurnInPlace(Some(deg)))
        .map_err(|_| format!("`{text}` is neither a number of degrees nor `off`"))
}

/// Runs per layout of a suite when --runs is not given.
const SUITE_RUNS: u64 = 2;
/// Runs per scenario when --runs is not given.
const SCENARIO_RUNS: u64 = 100;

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
    let options = MethodOptions {
        lookahead_m: args.route_lookahead,
        turn_above_deg: args.turn_in_place.0,
        memory: ExplorerConfig {
            planner: PlannerConfig {
                inflation: args.memory_inflation,
                ..ExplorerConfig::default().planner
            },
            replan_every: args.memory_replan_every,
            unseen_cost: args.memory_unseen_cost,
            margin_m: args.memory_margin,
            detour_m: args.memory_detour,
            detour_patience: args.memory_detour_patience,
            ..ExplorerConfig::default()
        },
        low_level_weights: args
            .low_level_weights
            .unwrap_or(MethodOptions::default().low_level_weights),
        recovery: args
            .stuck_recovery
            .map(|steps| {
                StuckRecovery::for_robot(&EnvConfig::default(), steps, RECOVERY_HOLD_STEPS)
            })
            .transpose()?,
    };
    let (methods, skipped) = select(&args.method, &args.models, &options)?;
    for reason in &skipped {
        eprintln!("nav-eval: warning: skipping {reason}");
    }
    if methods.is_empty() {
        bail!("no method can be evaluated");
    }
    check_writable(&args.out)?;
    fileio::write_json(
        &args.out.join("command.json"),
        &Invocation::of_this_process("nav-eval"),
    )?;
    let default_runs = if args.suite.is_some() {
        SUITE_RUNS
    } else {
        SCENARIO_RUNS
    };
    let plan = EvalPlan {
        runs: args.runs.unwrap_or(default_runs) as usize,
        seed: args.seed,
        protocols,
        figure_runs: args.figure_runs,
        figure_failures: args.figure_failures,
        animate: args.animate,
        out: &args.out,
    };
    if let Some(file) = &args.suite {
        return run_suite(file, &methods, &plan, args.format);
    }
    let files = args
        .scenario
        .iter()
        .map(|s| scenario_file(&args.scenarios, s))
        .collect::<Result<Vec<_>>>()?;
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

/// Evaluates the suite in `file` and prints and writes its tables.
fn run_suite(file: &Path, methods: &Selected, plan: &EvalPlan<'_>, format: Format) -> Result<()> {
    let suite = Suite::load(file, &EnvConfig::default())?;
    let SuiteResults { rows, runs } = evaluate_suite_methods(&suite, methods, plan)?;
    let mut report = String::new();
    for &protocol in plan.protocols {
        let mut group: Vec<SuiteRow> = rows
            .iter()
            .filter(|r| r.summary.protocol == protocol)
            .cloned()
            .collect();
        // Families outermost (the `all` row last), methods in table order within each.
        let families = suite.families();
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
        Format::Csv => print!("{}", suite_csv(&rows)),
        Format::Json => print!("{}", suite_json_lines(&rows)),
    }
    let mut runs_csv = format!("{}\n", social::RUNS_CSV_HEADER);
    let mut runs_json = String::new();
    for (layout, m) in &runs {
        runs_csv.push_str(&social::runs_csv(&m.method, layout, m.protocol, &m.runs));
        runs_json.push_str(&social::runs_json_lines(
            &m.method, layout, m.protocol, &m.runs,
        ));
    }
    write_atomic(&plan.out.join("summary.md"), report.trim_start().as_bytes())?;
    write_atomic(&plan.out.join("summary.csv"), suite_csv(&rows).as_bytes())?;
    write_atomic(
        &plan.out.join("summary.jsonl"),
        suite_json_lines(&rows).as_bytes(),
    )?;
    write_atomic(&plan.out.join("runs.csv"), runs_csv.as_bytes())?;
    write_atomic(&plan.out.join("runs.jsonl"), runs_json.as_bytes())?;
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
