//! One scenario, or one benchmark suite, evaluated for every chosen method and protocol,
//! with figures.

use crate::methods::Selected;
use crate::progress::RunProgress;
use anyhow::{Context, Result};
use bench::animate::{Animated, AnimationStyle, animation_gif};
use bench::bars::bar_chart_svg;
use bench::figure::{DrawnPath, TrajectoryFigure, svg_to_png, trajectory_svg};
use bench::mcnemar::{PairedTest, paired_tests};
use bench::protocol::Protocol;
use bench::runner::{
    Controller, ControllerFactory, EvalConfig, EvalEnv, RunRecord, evaluate, evaluate_both,
    outcomes, run_observed,
};
use bench::scenario::TestScenario;
use bench::social::{MethodMetrics, RunMetrics, method_metrics};
use bench::stats::{RunOutcome, Summary, summarize};
use bench::suite::{Suite, SuiteRow, evaluate_suite, summarize_suite};
use fileio::write_atomic;
use nav_record::{Episode, Frame};
use nav_sim::env::Observation;
use std::collections::HashMap;
use std::path::Path;

/// How much to evaluate.
#[derive(Debug, Clone)]
pub struct EvalPlan<'a> {
    /// Runs per method, scenario and protocol.
    pub runs: usize,
    /// Base seed of the paired runs.
    pub seed: u64,
    /// Protocols, each evaluated separately.
    pub protocols: &'a [Protocol],
    /// How many runs per method to draw on the map.
    pub figure_runs: usize,
    /// With a suite: how many failed runs per method to draw, each on its own layout.
    pub figure_failures: usize,
    /// How many runs per method to write as animated GIFs.
    pub animate: usize,
    /// Where to write the first runs of every method as MCAP recordings, and how many.
    pub record: Option<(&'a Path, usize)>,
    /// Folder for figures.
    pub out: &'a Path,
}

/// The social and motion metrics of one method's runs under one protocol.
#[derive(Debug, Clone)]
pub struct MethodRuns {
    /// Method name.
    pub method: String,
    /// Crash protocol.
    pub protocol: Protocol,
    /// Per run, in run order.
    pub runs: Vec<RunMetrics>,
}

/// What the evaluation of one suite gives: the rows per family and overall, and every run,
/// protocols outermost, then methods.
#[derive(Debug, Clone, Default)]
pub struct SuiteResults {
    /// Rates, path lengths and SPL per method, protocol and family, then `all`.
    pub rows: Vec<SuiteRow>,
    /// The runs of each method on each layout (named by [`MethodRuns::method`] and the
    /// layout's name).
    pub runs: Vec<(String, MethodRuns)>,
}

/// What the evaluation of one scenario gives; each list has protocols outermost, then
/// methods in table order.
#[derive(Debug, Clone, Default)]
pub struct ScenarioResults {
    /// Success, collision, path length, ... per method and protocol (the paper's columns).
    pub summaries: Vec<Summary>,
    /// Social and motion metrics per method and protocol.
    pub metrics: Vec<MethodMetrics>,
    /// The same per run.
    pub runs: Vec<MethodRuns>,
    /// Exact McNemar tests of every pair of methods per protocol.
    pub paired: Vec<PairedTest>,
}

impl ScenarioResults {
    /// The summaries, metrics and paired tests of one protocol, in table order.
    pub fn of_protocol(
        &self,
        protocol: Protocol,
    ) -> (Vec<Summary>, Vec<MethodMetrics>, Vec<PairedTest>) {
        fn kept<T: Clone>(items: &[T], of: impl Fn(&T) -> bool) -> Vec<T> {
            items.iter().filter(|x| of(x)).cloned().collect()
        }
        (
            kept(&self.summaries, |s| s.protocol == protocol),
            kept(&self.metrics, |m| m.protocol == protocol),
            kept(&self.paired, |t| t.protocol == protocol),
        )
    }
}

/// Safety cap on a run's steps on top of the scenario's or layout's own limit (never reached
/// by the shipped scenarios and suites, whose limits are far lower).
pub const RUN_STEP_CAP: u32 = 100_000;

/// The runner's settings for `runs` paired runs from `seed` under `protocol`.
pub fn eval_config(runs: usize, seed: u64, protocol: Protocol) -> EvalConfig {
    EvalConfig {
        runs,
        seed,
        protocol,
        max_steps: RUN_STEP_CAP,
    }
}

/// Evaluates every method of `methods` on `scenario` (named `name`) under every protocol of
/// the plan, draws the first runs of each on the map and the bar charts of each protocol,
/// and returns the summaries, metrics and paired tests.
pub fn evaluate_scenario<S>(
    name: &str,
    scenario: &S,
    methods: &Selected,
    plan: &EvalPlan<'_>,
) -> Result<ScenarioResults>
where
    S: TestScenario,
    S::Env: EvalEnv<Observation = Observation> + Animated,
{
    let mut results = ScenarioResults::default();
    let mut records = method_records(name, scenario, methods, plan)?;
    for &protocol in plan.protocols {
        let mut protocol_outcomes: Vec<(&str, Vec<RunOutcome>)> = Vec::new();
        let config = eval_config(plan.runs, plan.seed, protocol);
        for (index, selected) in methods.iter().enumerate() {
            let label = format!("{} {name} {protocol}", selected.label);
            let records = records
                .remove(&(index, protocol))
                .context("a method's records are missing")?;
            let run_outcomes = outcomes(&records);
            let summary = summarize(&selected.label, name, protocol, &run_outcomes)?;
            let runs: Vec<RunMetrics> = records.iter().map(RunMetrics::of).collect();
            results
                .metrics
                .extend(method_metrics(&selected.label, name, protocol, &runs));
            results.runs.push(MethodRuns {
                method: selected.label.clone(),
                protocol,
                runs,
            });
            protocol_outcomes.push((&selected.label, run_outcomes));
            if plan.figure_runs > 0 {
                let file = format!("{name}-{protocol}-{}", selected.method.name());
                let svg = figure(
                    &label,
                    scenario,
                    &records[..plan.figure_runs.min(records.len())],
                );
                let png = svg_to_png(&svg).with_context(|| format!("drawing {file}.png"))?;
                write_atomic(&plan.out.join(format!("{file}.svg")), svg.as_bytes())?;
                write_atomic(&plan.out.join(format!("{file}.png")), &png)?;
            }
            let file = format!("{name}-{protocol}-{}", selected.method.name());
            if plan.animate > 0 {
                animate(scenario, selected.factory.as_ref(), &config, plan, &file)?;
            }
            if let Some((dir, count)) = plan.record {
                record(
                    scenario,
                    selected.factory.as_ref(),
                    &config,
                    count.min(plan.runs),
                    dir,
                    &file,
                )?;
            }
            results.summaries.push(summary);
        }
        let named: Vec<(&str, &[RunOutcome])> = protocol_outcomes
            .iter()
            .map(|(m, o)| (*m, o.as_slice()))
            .collect();
        results.paired.extend(paired_tests(name, protocol, &named)?);
        let file = format!("{name}-{protocol}-bars");
        let (group, _, _) = results.of_protocol(protocol);
        let svg = bar_chart_svg(
            &format!("{name}, {protocol} protocol ({} runs)", plan.runs),
            &group,
        );
        let png = svg_to_png(&svg).with_context(|| format!("drawing {file}.png"))?;
        write_atomic(&plan.out.join(format!("{file}.svg")), svg.as_bytes())?;
        write_atomic(&plan.out.join(format!("{file}.png")), &png)?;
    }
    Ok(results)
}

/// Every method's run records on `scenario` under every protocol of the plan, keyed by
/// the method's index in `methods` and the protocol. With both protocols in the plan each run is simulated once
/// ([`evaluate_both`]: the strict run is the paper run up to its first crash).
fn method_records<S>(
    name: &str,
    scenario: &S,
    methods: &Selected,
    plan: &EvalPlan<'_>,
) -> Result<HashMap<(usize, Protocol), Vec<RunRecord>>>
where
    S: TestScenario,
    S::Env: EvalEnv<Observation = Observation>,
{
    let both = Protocol::ALL.iter().all(|p| plan.protocols.contains(p));
    let protocols: &[Protocol] = if both { &Protocol::ALL } else { plan.protocols };
    let names: Vec<&str> = protocols.iter().map(|p| p.name()).collect();
    let mut records = HashMap::new();
    for (index, selected) in methods.iter().enumerate() {
        let label = format!("{} {name} {}", selected.label, names.join("+"));
        let progress = RunProgress::start(&label, plan.runs);
        let context = || format!("evaluating {} on {name} ({label})", selected.label);
        let tick = || progress.tick();
        let evaluated: Vec<(Protocol, Vec<RunRecord>)> = if both {
            let config = eval_config(plan.runs, plan.seed, Protocol::Paper);
            let make_env = || scenario.make_env(Protocol::Paper);
            let (paper, strict) =
                evaluate_both(&make_env, selected.factory.as_ref(), &config, &tick)
                    .with_context(context)?;
            vec![(Protocol::Paper, paper), (Protocol::Strict, strict)]
        } else {
            let mut evaluated = Vec::new();
            for &protocol in protocols {
                let config = eval_config(plan.runs, plan.seed, protocol);
                let make_env = || scenario.make_env(protocol);
                let runs = evaluate(&make_env, selected.factory.as_ref(), &config, &tick)
                    .with_context(context)?;
                evaluated.push((protocol, runs));
            }
            evaluated
        };
        let mut lines = Vec::new();
        for (protocol, runs) in &evaluated {
            let summary = summarize(&selected.label, name, *protocol, &outcomes(runs))?;
            lines.push(format!(
                "{protocol}: success {:.0} %, collision {:.0} %, timeout {:.0} %",
                100.0 * summary.success_rate,
                100.0 * summary.collision_rate,
                100.0 * summary.timeout_rate
            ));
        }
        progress.finish(&lines.join("; "));
        for (protocol, runs) in evaluated {
            records.insert((index, protocol), runs);
        }
    }
    Ok(records)
}

/// Runs the first `count` runs of `factory` again, exactly as the evaluation ran them, each
/// with its own simulator and controller, in parallel: `each` runs run `run` with them
/// (`what` names the job in errors).
fn rerun<S>(
    scenario: &S,
    factory: &dyn ControllerFactory<Observation>,
    config: &EvalConfig,
    count: usize,
    what: &str,
    each: impl Fn(usize, &mut S::Env, &mut dyn Controller<Observation>) -> Result<()> + Sync,
) -> Result<()>
where
    S: TestScenario,
    S::Env: EvalEnv<Observation = Observation>,
{
    use rayon::prelude::*;
    (0..count)
        .into_par_iter()
        .try_for_each(|run| -> Result<()> {
            let mut env = scenario
                .make_env(config.protocol)
                .with_context(|| what.to_string())?;
            let mut controller = factory.make();
            each(run, &mut env, controller.as_mut()).with_context(|| format!("{what}, run {run}"))
        })
}

/// Runs the first `plan.animate` runs of `factory` again, exactly as the evaluation ran them,
/// and writes each as `{file}-run{k}.gif`.
fn animate<S>(
    scenario: &S,
    factory: &dyn ControllerFactory<Observation>,
    config: &EvalConfig,
    plan: &EvalPlan<'_>,
    file: &str,
) -> Result<()>
where
    S: TestScenario,
    S::Env: EvalEnv<Observation = Observation> + Animated,
{
    let count = plan.animate.min(plan.runs);
    rerun(
        scenario,
        factory,
        config,
        count,
        &format!("animating {file}"),
        |run, env, controller| {
            let mut frames = Vec::new();
            run_observed(
                env,
                controller,
                config,
                run,
                &mut |env, controller, report| {
                    frames.push(env.frame(controller.skill_weights(), report.crashed));
                },
            )?;
            let gif = animation_gif(
                &scenario.layout(),
                &env.footprint(),
                &frames,
                &AnimationStyle::default(),
            )?;
            write_atomic(&plan.out.join(format!("{file}-run{run}.gif")), &gif)?;
            Ok(())
        },
    )
}

/// Runs the first `count` runs of `factory` again, exactly as the evaluation ran them, and
/// writes each as `dir/{file}-run{k}.mcap` (ROS 2 messages, `nav_record`).
fn record<S>(
    scenario: &S,
    factory: &dyn ControllerFactory<Observation>,
    config: &EvalConfig,
    count: usize,
    dir: &Path,
    file: &str,
) -> Result<()>
where
    S: TestScenario,
    S::Env: EvalEnv<Observation = Observation> + Animated,
{
    rerun(
        scenario,
        factory,
        config,
        count,
        &format!("recording {file}"),
        |run, env, controller| {
            let mut episode = Episode::new(&dir.join(format!("{file}-run{run}.mcap")))?;
            let mut failed = None;
            let period = nav_record::period_ns(env.dt());
            run_observed(env, controller, config, run, &mut |env, _, report| {
                if failed.is_some() {
                    return;
                }
                let state = env.frame(None, report.crashed);
                let frame = Frame {
                    time_ns: period * (episode.steps() as u64 + 1),
                    pose: state.pose,
                    velocity: report.velocity,
                    command: report.velocity,
                    scan: &env.observation().scan,
                    pedestrians: &state.pedestrians,
                };
                failed = episode.record(&frame).err();
            })?;
            if let Some(e) = failed {
                return Err(e.into());
            }
            episode.finish()?;
            Ok(())
        },
    )
}

/// Evaluates every method of `methods` on every layout of `suite` (`plan.runs` runs per
/// layout) under every protocol of the plan, draws the first runs of each method on the
/// first layout of each family and its first failed runs on their layouts, and returns the
/// rows per family and overall with every run.
pub fn evaluate_suite_methods(
    suite: &Suite,
    methods: &Selected,
    plan: &EvalPlan<'_>,
) -> Result<SuiteResults> {
    let mut results = SuiteResults::default();
    let runs = plan.runs * suite.layouts.len();
    for &protocol in plan.protocols {
        let config = eval_config(plan.runs, plan.seed, protocol);
        for selected in methods {
            let label = format!("{} {} {protocol}", selected.label, suite.name);
            let progress = RunProgress::start(&label, runs);
            let records = evaluate_suite(suite, selected.factory.as_ref(), &config, &|| {
                progress.tick()
            })
            .with_context(|| format!("evaluating {label}"))?;
            let method_rows = summarize_suite(&selected.label, suite, protocol, &records)?;
            if let Some(all) = method_rows.last() {
                progress.finish(&format!(
                    "success {:.0} %, collision {:.0} %, timeout {:.0} %, SPL {:.2}",
                    100.0 * all.summary.success_rate,
                    100.0 * all.summary.collision_rate,
                    100.0 * all.summary.timeout_rate,
                    all.spl
                ));
            }
            let mut drawn: Vec<(usize, &[RunRecord])> = Vec::new();
            if plan.figure_runs > 0 {
                for family in suite.families() {
                    if let Some(j) = suite
                        .layouts
                        .iter()
                        .position(|l| l.generated().family == family)
                    {
                        drawn.push((j, &records[j][..plan.figure_runs.min(records[j].len())]));
                    }
                }
            }
            let failed = records.iter().enumerate().flat_map(|(j, layout_records)| {
                layout_records
                    .iter()
                    .enumerate()
                    .filter(|(_, r)| !r.outcome.success)
                    .map(move |(k, _)| (j, &layout_records[k..=k]))
            });
            drawn.extend(failed.take(plan.figure_failures));
            for (j, shown) in drawn {
                let layout = &suite.layouts[j];
                let name = layout.generated().name();
                let mut file = format!(
                    "{}-{name}-{protocol}-{}",
                    suite.name,
                    selected.method.name()
                );
                let mut title = format!("{} {name} {protocol}", selected.label);
                if let [only] = shown
                    && !only.outcome.success
                {
                    file.push_str(&format!("-failed-run{}", only.run));
                    title.push_str(&format!(", run {} (failed)", only.run));
                }
                let svg = figure(&title, layout, shown);
                let png = svg_to_png(&svg).with_context(|| format!("drawing {file}.png"))?;
                write_atomic(&plan.out.join(format!("{file}.svg")), svg.as_bytes())?;
                write_atomic(&plan.out.join(format!("{file}.png")), &png)?;
            }
            for (layout, layout_records) in suite.layouts.iter().zip(&records) {
                results.runs.push((
                    layout.generated().name(),
                    MethodRuns {
                        method: selected.label.clone(),
                        protocol,
                        runs: layout_records.iter().map(RunMetrics::of).collect(),
                    },
                ));
            }
            results.rows.extend(method_rows);
        }
    }
    Ok(results)
}

/// The first runs drawn on the scenario's map.
fn figure<S: TestScenario>(title: &str, scenario: &S, records: &[RunRecord]) -> String {
    let layout = scenario.layout();
    let points: Vec<Vec<[f32; 2]>> = records
        .iter()
        .map(|r| r.poses.iter().map(|p| [p[0], p[1]]).collect())
        .collect();
    let paths: Vec<DrawnPath<'_>> = records
        .iter()
        .zip(&points)
        .map(|(r, pts)| DrawnPath {
            points: pts,
            success: r.outcome.success,
            crashes: &r.crash_points,
        })
        .collect();
    trajectory_svg(&TrajectoryFigure {
        title,
        walls: layout.walls,
        view: layout.extent,
        start: layout.start,
        goal: (layout.goal, layout.goal_radius),
        paths: &paths,
        // A failed run drawn alone shows what its scan memory held at its end.
        memory: match records {
            [only] if !only.outcome.success => only.memory.as_ref(),
            _ => None,
        },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::methods::{Driver, EnvNeeds, Guide, Method, SelectedMethod};
    use bench::navsim::NavScenario;
    use bench::runner::{Action, Controller, ControllerError, ControllerFactory};
    use nav_plan::route::PlannedRoute;
    use nav_sim::config::EnvConfig;

    /// A policy that breaks at its first command.
    struct Broken;

    impl Controller<Observation> for Broken {
        fn reset(&mut self, _run_seed: u64, _route: Option<&PlannedRoute>) {}
        fn act(&mut self, _o: &Observation, _pose: [f32; 3]) -> Result<Action, ControllerError> {
            Err("policy input has 584 entries, the network expects 656".into())
        }
    }

    struct BrokenFactory;

    impl ControllerFactory<Observation> for BrokenFactory {
        fn make(&self) -> Box<dyn Controller<Observation>> {
            Box::new(Broken)
        }
    }

    #[test]
    fn a_failing_policy_is_an_error_naming_method_scenario_and_run() {
        let file = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs/scenarios/corridor.toml");
        let scenario = NavScenario::load(&file, EnvConfig::default()).unwrap();
        let broken: Box<dyn ControllerFactory<Observation>> = Box::new(BrokenFactory);
        let methods: Selected = vec![SelectedMethod {
            method: Method::of(Driver::EcHrl, Guide::Goal),
            label: "EC-HRL".to_string(),
            factory: broken,
            needs: EnvNeeds::default(),
        }];
        let out = std::env::temp_dir().join(format!("nav-eval-broken-{}", std::process::id()));
        let plan = EvalPlan {
            runs: 1,
            seed: 0,
            protocols: &[Protocol::Paper],
            figure_runs: 0,
            figure_failures: 0,
            animate: 0,
            record: None,
            out: &out,
        };
        let err = evaluate_scenario("corridor", &scenario, &methods, &plan).unwrap_err();
        let text = format!("{err:#}");
        for part in ["EC-HRL", "corridor", "run 0", "step 1", "expects 656"] {
            assert!(text.contains(part), "`{part}` missing from: {text}");
        }
        assert!(!out.exists(), "nothing is written for a failed evaluation");
    }
}
