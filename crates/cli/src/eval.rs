//! One scenario, or one benchmark suite, evaluated for every chosen method and protocol,
//! with figures.

use crate::methods::Selected;
use crate::progress::RunProgress;
use anyhow::{Context, Result};
use bench::figure::{DrawnPath, TrajectoryFigure, svg_to_png, trajectory_svg};
use bench::protocol::Protocol;
use bench::runner::{EvalConfig, EvalEnv, RunRecord, evaluate, outcomes};
use bench::scenario::TestScenario;
use bench::stats::{Summary, summarize};
use bench::suite::{Suite, SuiteRow, evaluate_suite, summarize_suite};
use fileio::write_atomic;
use nav_sim::env::Observation;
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
    /// Folder for figures.
    pub out: &'a Path,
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
/// the plan, draws the first runs of each on the map, and returns one summary per method and
/// protocol, protocols outermost.
pub fn evaluate_scenario<S>(
    name: &str,
    scenario: &S,
    methods: &Selected,
    plan: &EvalPlan<'_>,
) -> Result<Vec<Summary>>
where
    S: TestScenario,
    S::Env: EvalEnv<Observation = Observation>,
{
    let mut summaries = Vec::new();
    for &protocol in plan.protocols {
        let config = eval_config(plan.runs, plan.seed, protocol);
        for (method, factory) in methods {
            let label = format!("{} {name} {protocol}", method.label());
            let progress = RunProgress::start(&label, plan.runs);
            let make_env = || scenario.make_env(protocol);
            let records = evaluate(&make_env, factory.as_ref(), &config, &|| progress.tick())
                .with_context(|| format!("evaluating {label}"))?;
            let summary = summarize(method.label(), name, protocol, &outcomes(&records))?;
            progress.finish(&format!(
                "success {:.0} %, collision {:.0} %, timeout {:.0} %",
                100.0 * summary.success_rate,
                100.0 * summary.collision_rate,
                100.0 * summary.timeout_rate
            ));
            if plan.figure_runs > 0 {
                let file = format!("{name}-{protocol}-{}", method.slug());
                let svg = figure(
                    &label,
                    scenario,
                    &records[..plan.figure_runs.min(records.len())],
                );
                let png = svg_to_png(&svg).with_context(|| format!("drawing {file}.png"))?;
                write_atomic(&plan.out.join(format!("{file}.svg")), svg.as_bytes())?;
                write_atomic(&plan.out.join(format!("{file}.png")), &png)?;
            }
            summaries.push(summary);
        }
    }
    Ok(summaries)
}

/// Evaluates every method of `methods` on every layout of `suite` (`plan.runs` runs per
/// layout) under every protocol of the plan, draws the first runs of each method on the
/// first layout of each family, and returns the rows per family and overall, protocols
/// outermost, then methods.
pub fn evaluate_suite_methods(
    suite: &Suite,
    methods: &Selected,
    plan: &EvalPlan<'_>,
) -> Result<Vec<SuiteRow>> {
    let mut rows = Vec::new();
    let runs = plan.runs * suite.layouts.len();
    for &protocol in plan.protocols {
        let config = eval_config(plan.runs, plan.seed, protocol);
        for (method, factory) in methods {
            let label = format!("{} {} {protocol}", method.label(), suite.name);
            let progress = RunProgress::start(&label, runs);
            let records = evaluate_suite(suite, factory.as_ref(), &config, &|| progress.tick())
                .with_context(|| format!("evaluating {label}"))?;
            let method_rows = summarize_suite(method.label(), suite, protocol, &records)?;
            if let Some(all) = method_rows.last() {
                progress.finish(&format!(
                    "success {:.0} %, collision {:.0} %, timeout {:.0} %, SPL {:.2}",
                    100.0 * all.summary.success_rate,
                    100.0 * all.summary.collision_rate,
                    100.0 * all.summary.timeout_rate,
                    all.spl
                ));
            }
            if plan.figure_runs > 0 {
                for family in suite.families() {
                    let Some(j) = suite
                        .layouts
                        .iter()
                        .position(|l| l.generated().family == family)
                    else {
                        continue;
                    };
                    let layout = &suite.layouts[j];
                    let name = layout.generated().name();
                    let file = format!("{}-{name}-{protocol}-{}", suite.name, method.slug());
                    let title = format!("{} {name} {protocol}", method.label());
                    let shown = &records[j][..plan.figure_runs.min(records[j].len())];
                    let svg = figure(&title, layout, shown);
                    let png = svg_to_png(&svg).with_context(|| format!("drawing {file}.png"))?;
                    write_atomic(&plan.out.join(format!("{file}.svg")), svg.as_bytes())?;
                    write_atomic(&plan.out.join(format!("{file}.png")), &png)?;
                }
            }
            rows.extend(method_rows);
        }
    }
    Ok(rows)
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
    })
}
