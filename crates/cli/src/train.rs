//! `nav-train`: options, the progress display, Ctrl-C, and the learning-curve plot.

use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::{Context, Result, bail};
use bench::learned::RotationShim;
use bench::protocol::Protocol;
use bench::runner::EvalConfig;
use bench::shield::{Shield, ShieldedWorlds};
use bench::suite::{Suite, evaluate_suite, summarize_suite};
use clap::Parser;
use hrl::config::{Stage, TrainConfig, ValidationProtocol};
use hrl::run::{MetricsRow, RunDir};
use hrl::train::{CommandFilter, Finish, RunClaim, ValidateFn, ValidationScore, train_claimed};
use hrl::weights::SkillWeights;
use nav_plan::explored::ExplorerConfig;
use nav_sim::config::EnvConfig;

use crate::eval::eval_config;
use crate::methods::{Driver, FIXED_WEIGHTS, Guide, GuideSetup, Method, TurnInPlace, Wrappers};
use crate::provenance::source_commit;
use crate::tuning::{Tuning, TuningFlags};
use indicatif::{ProgressBar, ProgressStyle};
use sac::DeviceChoice;

/// nav-train: train one stage of the navigation stack from a TOML config, with checkpoints,
/// resume and Ctrl-C.
///
/// Stages: `low_level` (the reward-conditioned low level, Eq. 4), `ec_hrl` (the EC-HRL high
/// level, Eq. 5, over a trained low level), `hrl` (the same high level without EC features),
/// `long` and `gring` (the flat LONG and GRING baselines). A run folder gets the resolved
/// config, metrics.csv, curve.svg, checkpoint/ and at the end STAGE.policy with its model card.
/// Exit status: 0 when the step budget is reached, 130 when Ctrl-C stopped the run after
/// saving a checkpoint, 1 on an error.
#[derive(Debug, Parser)]
#[command(name = "nav-train", version, verbatim_doc_comment)]
pub struct TrainArgs {
    /// The run's TOML config (see configs/).
    #[arg(long, required_unless_present = "resume")]
    pub config: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint (its own config is used).
    #[arg(long, value_name = "DIR", conflicts_with = "config")]
    pub resume: Option<PathBuf>,
    /// Override the config's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Override the step budget (with --resume: extend the run to this many steps).
    #[arg(long)]
    pub steps: Option<u64>,
    /// Override the stage: low_level, ec_hrl, hrl, long or gring.
    #[arg(long)]
    pub stage: Option<Stage>,
    /// Override the low-level policy file the high levels drive.
    #[arg(long, value_name = "FILE")]
    pub low_level: Option<PathBuf>,
    /// Override the learner's device: flex, ndarray, cuda or wgpu.
    #[arg(long)]
    pub device: Option<DeviceChoice>,
    /// Override the CPU thread count.
    #[arg(long)]
    pub threads: Option<usize>,
    /// The run folder (default runs/<stage>-seed<seed>).
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
}

/// Runs `nav-train` with parsed options; says whether the run finished or was interrupted.
pub fn run(args: TrainArgs) -> Result<Finish> {
    let (mut config, run_dir, resume) = match (&args.config, &args.resume) {
        (_, Some(dir)) => {
            let path = RunDir::new(dir).config_path();
            let text = std::fs::read_to_string(&path)
                .with_context(|| format!("cannot resume {}: no config", dir.display()))?;
            let config = TrainConfig::from_toml_str(&text)
                .map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
            (config, RunDir::new(dir), true)
        }
        (Some(file), None) => {
            let config = TrainConfig::from_file(file)?;
            let out = args.out.clone().unwrap_or_else(|| {
                PathBuf::from(format!(
                    "runs/{}-seed{}",
                    config.stage.name(),
                    args.seed.unwrap_or(config.seed)
                ))
            });
            (config, RunDir::new(out), false)
        }
        (None, None) => bail!("give --config FILE or --resume DIR"),
    };
    if resume && (args.seed.is_some() || args.stage.is_some() || args.low_level.is_some()) {
        bail!("--seed, --stage and --low-level cannot change a run being resumed");
    }
    if let Some(seed) = args.seed {
        config.seed = seed;
    }
    if let Some(steps) = args.steps {
        config.steps = steps;
    }
    if let Some(stage) = args.stage {
        config.stage = stage;
    }
    if let Some(path) = &args.low_level {
        config.high_level.low_level_policy = path.clone();
    }
    if let Some(device) = args.device {
        config.device = device;
    }
    if let Some(threads) = args.threads {
        config.threads = threads;
    }
    config.validate()?;

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\nstopping: saving a checkpoint (Ctrl-C again to quit at once)");
        })
        .context("cannot install the Ctrl-C handler")?;
    }
    let shield = training_shield(&config)?;
    let mut validator = SuiteValidator::for_config(&config, shield.as_ref())?;
    let mut filter = shield.map(ShieldedWorlds::new).transpose()?;
    // Claimed (locked, repaired, checked) before anything is said about the run.
    let claim = RunClaim::new(&run_dir, resume)?;
    let commit = source_commit();
    let display = Display::new(config.steps);
    eprintln!(
        "training {} for {} steps into {} (seed {}, {} worlds, {} threads, device {})",
        config.stage.name(),
        config.steps,
        run_dir.root().display(),
        config.seed,
        config.envs,
        config.threads,
        config.device
    );
    let threads = config.threads;
    let finish = sac::with_cpu_threads(threads, || {
        let mut on_row = |row: &MetricsRow, total: u64| display.show(row, total);
        let mut validate = |policy: &Path| {
            let validator = validator.as_mut().ok_or("no validation suite")?;
            let score = validator.score(policy)?;
            display.note(&format!(
                "validation on {}: success {:.1} %, collision {:.1} %",
                validator.suite.name,
                100.0 * score.success,
                100.0 * score.collision
            ));
            Ok(score)
        };
        let validate: Option<&mut ValidateFn<'_>> = if config.validation.every > 0 {
            Some(&mut validate)
        } else {
            None
        };
        let filter = filter.as_mut().map(|f| f as &mut dyn CommandFilter);
        train_claimed(
            &config,
            claim,
            &commit,
            &stop,
            &mut on_row,
            validate,
            filter,
        )
    })??;
    display.finish();
    if let Some(filter) = &filter {
        eprintln!(
            "safety filter: replaced {} commands in this invocation",
            filter.replaced()
        );
    }
    plot_learning_curve(&run_dir)?;
    match finish {
        Finish::Completed => eprintln!(
            "done: policy {}",
            run_dir.policy_path(config.stage.name()).display()
        ),
        Finish::Interrupted => eprintln!(
            "interrupted: resume with nav-train --resume {}",
            run_dir.root().display()
        ),
    }
    Ok(finish)
}

/// The safety filter of the config's `shield` (the `[shield]` table of that evaluation
/// config) for the trained robot; `None` without `shield`.
fn training_shield(config: &TrainConfig) -> Result<Option<Shield>> {
    let Some(path) = &config.shield else {
        return Ok(None);
    };
    let tuning = Tuning::resolve(Some(path), &TuningFlags::default())
        .with_context(|| format!("the config's `shield` ({})", path.display()))?;
    let shield = tuning
        .options
        .shield_for(&config.env, config.env.robot.v_min)
        .with_context(|| format!("the `[shield]` table of {}", path.display()))?;
    match shield {
        Some(shield) => Ok(Some(shield)),
        None => bail!(
            "the config's `shield` ({}): the file has no `[shield]` table, or it is not enabled",
            path.display()
        ),
    }
}

/// Scores a policy of the run on the config's validation suite: the mapless method of its
/// stage (along the A* route, or with `validation.memory` along the scan memory's routes,
/// with the run's lookahead, turning in place as `nav-eval` does by default only with
/// `validation.turn_in_place`, when the run trains with a route goal), under
/// `validation.protocol` (the paper's by default), `validation.runs` runs per layout on fixed
/// episode seeds (the same episodes at every validation and in every run, so that scores
/// compare); with the run's safety filter, where it trains with one.
struct SuiteValidator {
    suite: Suite,
    driver: Driver,
    low_level: PathBuf,
    lookahead_m: Option<f32>,
    shim: Option<RotationShim>,
    shield: Option<Shield>,
    memory: Option<ExplorerConfig>,
    eval: EvalConfig,
}

/// Base seed of the validation episodes.
const VALIDATION_SEED: u64 = 0;

impl SuiteValidator {
    /// The validator of `config`, if it validates.
    fn for_config(config: &TrainConfig, shield: Option<&Shield>) -> Result<Option<Self>> {
        if config.validation.every == 0 {
            return Ok(None);
        }
        // The suite's runs use the simulator's defaults with the trained robot's speed limits
        // and the scans its observations carry.
        let env = EnvConfig {
            robot: config.env.robot,
            scan_history: config.env.scan_history,
            ..EnvConfig::default()
        };
        let suite = Suite::load(&config.validation.suite, &env)
            .context("the validation suite of the config's [validation] table (`suite`)")?;
        let lookahead_m = config.env.route_goal.map(|r| r.lookahead_m);
        let shim = match lookahead_m {
            Some(_) if config.validation.turn_in_place => {
                let turn = TurnInPlace::default();
                Some(RotationShim::for_robot(
                    &env,
                    turn.above_deg,
                    turn.below_deg,
                )?)
            }
            _ => None,
        };
        Ok(Some(Self {
            suite,
            shim,
            shield: shield.cloned(),
            memory: config.validation.memory,
            driver: Driver::of_stage(config.stage),
            low_level: config.high_level.low_level_policy.clone(),
            lookahead_m,
            eval: eval_config(
                config.validation.runs,
                VALIDATION_SEED,
                match config.validation.protocol {
                    ValidationProtocol::Paper => Protocol::Paper,
                    ValidationProtocol::Strict => Protocol::Strict,
                },
            ),
        }))
    }

    /// Success and collision rates of the policy at `policy` over the whole suite.
    fn score(&mut self, policy: &Path) -> Result<ValidationScore, String> {
        let guide = match (self.lookahead_m, self.memory) {
            (Some(lookahead), Some(memory)) => GuideSetup::Memory(lookahead, memory),
            (Some(lookahead), None) => GuideSetup::Route(lookahead),
            (None, _) => GuideSetup::Goal,
        };
        let label = Method::of(self.driver, Guide::Goal).default_label();
        let label = label.as_str();
        let factory = self
            .driver
            .factory(
                label,
                policy,
                &self.low_level,
                guide,
                SkillWeights(FIXED_WEIGHTS),
                Wrappers {
                    shim: self.shim,
                    shield: self.shield.clone(),
                    ..Wrappers::default()
                },
            )
            .map_err(|e| e.to_string())?;
        let records = evaluate_suite(&self.suite, factory.as_ref(), &self.eval, &|| {})
            .map_err(|e| e.to_string())?;
        let rows = summarize_suite(label, &self.suite, Protocol::Paper, &records)
            .map_err(|e| e.to_string())?;
        let all = rows.last().ok_or("the suite has no layouts")?;
        Ok(ValidationScore {
            success: all.summary.success_rate,
            collision: all.summary.collision_rate,
        })
    }
}

/// A progress bar on a terminal, plain lines otherwise.
struct Display {
    bar: Option<ProgressBar>,
}

impl Display {
    fn new(total: u64) -> Self {
        let bar = std::io::stderr().is_terminal().then(|| {
            let bar = ProgressBar::new(total);
            let style = ProgressStyle::with_template(
                "{bar:30} {pos}/{len} steps {per_sec} eta {eta} | {msg}",
            )
            .unwrap_or_else(|_| ProgressStyle::default_bar());
            bar.set_style(style);
            bar
        });
        Self { bar }
    }

    fn show(&self, row: &MetricsRow, total: u64) {
        let msg = format!(
            "success {:.0}% collision {:.0}% return {:.1} alpha {:.3} critic {:.3} actor {:.3}",
            row.success_rate * 100.0,
            row.collision_rate * 100.0,
            row.mean_return,
            row.alpha,
            row.critic_loss,
            row.actor_loss
        );
        match &self.bar {
            Some(bar) => {
                bar.set_position(row.env_steps.min(total));
                bar.set_message(msg);
            }
            None => eprintln!(
                "{}/{} steps {:.0} steps/s {:.0} s | {msg}",
                row.env_steps, total, row.steps_per_s, row.wall_seconds
            ),
        }
    }

    /// A line of its own above the bar.
    fn note(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None => eprintln!("{line}"),
        }
    }

    fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish();
        }
    }
}

/// Draws success rate, collision rate and mean return over steps into `curve.svg`.
fn plot_learning_curve(run: &RunDir) -> Result<()> {
    use plotters::prelude::*;
    let path = run.metrics_path();
    let text = std::fs::read_to_string(&path).with_context(|| path.display().to_string())?;
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .filter_map(|l| l.split(',').map(|x| x.parse().ok()).collect())
        .collect();
    if rows.is_empty() {
        return Ok(());
    }
    let col = |i: usize| -> Vec<(f64, f64)> { rows.iter().map(|r| (r[0], r[i])).collect() };
    let x_max = rows.iter().map(|r| r[0]).fold(1.0, f64::max);
    let returns = col(7);
    let (r_min, r_max) = returns
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &(_, y)| (a.min(y), b.max(y)));
    let (r_min, r_max) = if r_max > r_min {
        (r_min, r_max)
    } else {
        (r_min - 1.0, r_min + 1.0)
    };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 600)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, bottom) = root.split_vertically(300);
        let mut rates = ChartBuilder::on(&top)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, 0.0..1.0)?;
        rates
            .configure_mesh()
            .x_desc("environment steps")
            .y_desc("rate")
            .draw()?;
        rates
            .draw_series(LineSeries::new(col(5), &GREEN))?
            .label("success")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], GREEN));
        rates
            .draw_series(LineSeries::new(col(6), &RED))?
            .label("collision")
            .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RED));
        rates.configure_series_labels().border_style(BLACK).draw()?;
        let mut ret = ChartBuilder::on(&bottom)
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, r_min..r_max)?;
        ret.configure_mesh()
            .x_desc("environment steps")
            .y_desc("mean return")
            .draw()?;
        ret.draw_series(LineSeries::new(returns, &BLUE))?;
        root.present()?;
    }
    fileio::write_atomic(&run.root().join("curve.svg"), svg.as_bytes())?;
    Ok(())
}
