//! nav-eval: evaluates navigation methods on the test scenarios, or on a benchmark suite of
//! generated layouts, and writes tables and figures.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use bench::protocol::Protocol;
use clap::{Parser, ValueEnum};
use hrl::weights::SkillWeights;
use nav_cli::eval::EvalPlan;
use nav_cli::methods::{Method, eval_env_config, requested, select};
use nav_cli::provenance::Invocation;
use nav_cli::report::Format;
use nav_cli::target::EvalTarget;
use nav_cli::tuning::{Tuning, TuningFlags};

/// The learned policies allocate every tensor; mimalloc reuses freed blocks.
#[global_allocator]
static ALLOCATOR: mimalloc::MiMalloc = mimalloc::MiMalloc;

/// Evaluate navigation methods on the test scenarios (paired runs, both crash protocols).
///
/// A method is a driver (gring, long, dwa, hrl, ec-hrl, low-level) under a guide: none (the
/// goal), `-route` (the A* route on the map) or `-memory` (routes on the robot's memory of
/// its own scans). By default the paper's comparison runs: gring, long, dwa, dwa-route, hrl,
/// ec-hrl.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// Scenario names (files SCENARIOS/NAME.toml) or paths to scenario files.
    #[arg(long, value_delimiter = ',', default_values = ["corridor", "mall"], help_heading = "What to evaluate on")]
    scenario: Vec<String>,
    /// A benchmark suite file (configs/suites/*.toml) to evaluate in place of scenarios:
    /// tables per layout family and overall, with SPL.
    #[arg(
        long,
        conflicts_with = "scenario",
        help_heading = "What to evaluate on"
    )]
    suite: Option<PathBuf>,
    /// Folder with the scenario files.
    #[arg(
        long,
        default_value = "configs/scenarios",
        help_heading = "What to evaluate on"
    )]
    scenarios: PathBuf,
    /// Runs per method, scenario and protocol [default: 100]; with --suite, runs per layout
    /// [default: 2].
    #[arg(long, value_parser = clap::value_parser!(u64).range(1..=100_000), help_heading = "What to evaluate on")]
    runs: Option<u64>,
    /// Base seed: run k of every method uses the same episode seed.
    #[arg(long, default_value_t = 0, help_heading = "What to evaluate on")]
    seed: u64,
    /// Crash protocol.
    #[arg(long, value_enum, default_value_t = ProtocolChoice::Both, help_heading = "What to evaluate on")]
    protocol: ProtocolChoice,

    /// Methods to evaluate (driver, driver-route or driver-memory); by default the paper's
    /// whose model is present.
    #[arg(
        long,
        value_enum,
        value_delimiter = ',',
        ignore_case = true,
        help_heading = "Methods"
    )]
    method: Vec<Method>,
    /// Folder with the trained models.
    #[arg(long, default_value = "models", help_heading = "Methods")]
    models: PathBuf,
    /// An evaluation config (TOML; tables [route], [turn_in_place], [memory], [recovery],
    /// [low_level], [shield]) that tunes the methods; the flags below override it.
    #[arg(long, value_name = "FILE", help_heading = "Methods")]
    config: Option<PathBuf>,
    /// Metres ahead on the route that the methods with a guide steer for, in place of each
    /// driver's default (DWA 1.5, the learned ones 2).
    #[arg(
        long,
        value_name = "M",
        allow_negative_numbers = true,
        help_heading = "Method tuning"
    )]
    route_lookahead: Option<f32>,
    /// The learned methods with a guide turn in place toward the route's point once it lies
    /// more than DEG degrees off their heading [default: 45], until it is within 20 (where
    /// the scan leaves the footprint room to turn); `off`: never.
    #[arg(long, value_name = "DEG|off", value_parser = turn_above, allow_negative_numbers = true, help_heading = "Method tuning")]
    turn_in_place: Option<TurnInPlaceFlag>,
    /// The five fixed skill weights (collision, progress, speed, smoothness, safety; each in
    /// [0, 0.2]) of the low level alone (low-level, low-level-route, low-level-memory)
    /// [default: 0.1 each].
    #[arg(long, value_name = "W,W,W,W,W", value_parser = skill_weights, help_heading = "Method tuning")]
    low_level_weights: Option<SkillWeights>,
    /// The learned methods try other motions (turns in place, arcs, straight on) once their
    /// robot has not moved for STEPS steps under their commands, and hold the first that
    /// moves it for 1 s (off by default).
    #[arg(long, value_name = "STEPS", value_parser = clap::value_parser!(u32).range(1..=100_000), help_heading = "Method tuning")]
    stuck_recovery: Option<u32>,

    /// Output folder for tables and figures.
    #[arg(long, default_value = "out/eval", help_heading = "Output")]
    out: PathBuf,
    /// Format of the tables printed on stdout (all three are written to the output folder).
    #[arg(long, value_enum, default_value_t = Format::Markdown, help_heading = "Output")]
    format: Format,
    /// Runs per method drawn on the map (with --suite: on the first layout of each family).
    #[arg(long, default_value_t = 10, value_parser = clap::value_parser!(u64).range(0..=1000), help_heading = "Output")]
    figure_runs: u64,
    /// With --suite: failed runs per method (the first K, in suite order) drawn each on its
    /// own layout.
    #[arg(long, default_value_t = 0, value_name = "K", requires = "suite", value_parser = clap::value_parser!(u64).range(0..=1000), help_heading = "Output")]
    figure_failures: u64,
    /// Runs per method (the first K) written as animated GIFs (scenarios only).
    #[arg(long, default_value_t = 0, value_name = "K", conflicts_with = "suite", value_parser = clap::value_parser!(u64).range(0..=1000), help_heading = "Output")]
    animate: u64,
    /// Folder for MCAP recordings of the first runs of every method (ROS 2 messages:
    /// /scan, /odom, /cmd_vel, /tf, /pedestrians; Foxglove opens them; scenarios only).
    #[arg(
        long,
        value_name = "DIR",
        conflicts_with = "suite",
        help_heading = "Output"
    )]
    record: Option<PathBuf>,
    /// With --record: runs per method recorded (the first K).
    #[arg(long, default_value_t = 1, value_name = "K", requires = "record", value_parser = clap::value_parser!(u64).range(1..=1000), help_heading = "Output")]
    record_runs: u64,
}

/// The `--turn-in-place` setting: an angle in degrees, or `off` (`None`).
#[derive(Debug, Clone, Copy)]
struct TurnInPlaceFlag(Option<f32>);

/// Parses `--turn-in-place`: `off`, or a number of degrees (checked with the other settings).
fn turn_above(text: &str) -> Result<TurnInPlaceFlag, String> {
    if text == "off" {
        return Ok(TurnInPlaceFlag(None));
    }
    text.parse::<f32>()
        .map(|deg| TurnInPlaceFlag(Some(deg)))
        .map_err(|_| format!("`{text}` is neither a number of degrees nor `off`"))
}

/// Parses `--low-level-weights`: five comma-separated numbers, each in [0, 0.2].
fn skill_weights(text: &str) -> Result<SkillWeights, String> {
    let numbers = text
        .split(',')
        .map(|part| {
            let part = part.trim();
            part.parse::<f32>()
                .map_err(|_| format!("`{part}` is not a number"))
        })
        .collect::<Result<Vec<f32>, String>>()?;
    SkillWeights::checked(&numbers)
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
    let flags = TuningFlags {
        route_lookahead: args.route_lookahead,
        turn_in_place: args.turn_in_place.map(|t| t.0),
        low_level_weights: args.low_level_weights,
        stuck_recovery: args.stuck_recovery,
    };
    let tuning = Tuning::resolve(args.config.as_deref(), &flags)?;
    tuning.check_used_by(&requested(&args.method))?;
    if !args.models.is_dir() {
        bail!(
            "--models {}: no such folder (the trained models; `models` of a checkout by default)",
            args.models.display()
        );
    }
    let (methods, skipped) = select(&args.method, &args.models, &tuning.options)?;
    for reason in &skipped {
        eprintln!("nav-eval: warning: skipping {reason}");
    }
    if methods.is_empty() {
        bail!("no method can be evaluated");
    }
    // Every scenario (or the suite) is loaded before anything runs or is written.
    let env_config = eval_env_config(&methods);
    let target = match &args.suite {
        Some(file) => EvalTarget::suite(file, &env_config)?,
        None => EvalTarget::scenarios(&args.scenarios, &args.scenario, &env_config)?,
    };
    let protocols: &[Protocol] = match args.protocol {
        ProtocolChoice::Paper => &[Protocol::Paper],
        ProtocolChoice::Strict => &[Protocol::Strict],
        ProtocolChoice::Both => &Protocol::ALL,
    };
    let default_runs = if args.suite.is_some() {
        SUITE_RUNS
    } else {
        SCENARIO_RUNS
    };
    if let Some(dir) = &args.record {
        fileio::create_dir_all(dir)
            .with_context(|| format!("--record {} cannot be written", dir.display()))?;
    }
    let plan = EvalPlan {
        runs: args.runs.unwrap_or(default_runs) as usize,
        seed: args.seed,
        protocols,
        figure_runs: args.figure_runs as usize,
        figure_failures: args.figure_failures as usize,
        animate: args.animate as usize,
        record: args
            .record
            .as_deref()
            .map(|dir| (dir, args.record_runs as usize)),
        out: &args.out,
    };
    target.evaluate(
        &methods,
        &plan,
        args.format,
        &Invocation::of_this_process("nav-eval"),
    )
}
