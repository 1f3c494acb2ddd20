use super::*;
use nav_plan::route::PlannedRoute;
use std::sync::Mutex;

/// The first observation of a run: what pairing must keep equal across methods.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ToyObservation {
    x: f32,
    pedestrian: f32,
    noise_sigma: f32,
}

/// A robot on a line driving to `x = 1`, with a "pedestrian" and a noise level drawn from the
/// seed, and optionally a crash at a fixed step that puts the robot back (the paper's rule)
/// or, in a strict copy, leaves it where it crashed and ends the episode.
#[derive(Clone)]
struct ToyEnv {
    obs: ToyObservation,
    steps: u32,
    limit: u32,
    crash_at_step: Option<u32>,
    strict: bool,
}

impl ToyEnv {
    fn new(limit: u32, crash_at_step: Option<u32>) -> Self {
        let obs = ToyObservation {
            x: 0.0,
            pedestrian: 0.0,
            noise_sigma: 0.0,
        };
        Self {
            obs,
            steps: 0,
            limit,
            crash_at_step,
            strict: false,
        }
    }
}

#[derive(Debug, thiserror::Error)]
#[error("toy")]
struct ToyError;

impl EvalEnv for ToyEnv {
    type Observation = ToyObservation;
    type Error = ToyError;

    fn reset(&mut self, seed: u64) -> Result<(), ToyError> {
        let draw = episode_seed(seed, 7);
        self.obs = ToyObservation {
            x: 0.0,
            pedestrian: (draw % 1000) as f32 / 100.0,
            noise_sigma: ((draw >> 32) % 1000) as f32 * 0.05 / 1000.0,
        };
        self.steps = 0;
        Ok(())
    }

    fn observation(&self) -> &ToyObservation {
        &self.obs
    }

    fn step(&mut self, action: Action) -> Result<StepReport, ToyError> {
        self.steps += 1;
        let crashed = self.crash_at_step == Some(self.steps);
        if !crashed || self.strict {
            self.obs.x += action.v * self.dt();
        }
        let reached_goal = !crashed && self.obs.x >= 1.0 - 1e-6;
        Ok(StepReport {
            crashed,
            reached_goal,
            done: reached_goal || self.steps >= self.limit || (crashed && self.strict),
            clearance_m: 1.0 - self.obs.x,
            velocity: [action.v, action.w],
            ..StepReport::default()
        })
    }

    fn robot_pose(&self) -> [f32; 3] {
        [self.obs.x, 0.0, 0.0]
    }

    fn dt(&self) -> f32 {
        0.2
    }

    fn strict_fork(&self) -> Self {
        Self {
            strict: true,
            ..self.clone()
        }
    }
}

/// Drives at a fixed speed and writes down what it saw first in each run.
struct Constant {
    v: f32,
    first: Option<ToyObservation>,
    seen: &'static Mutex<Vec<(u64, ToyObservation)>>,
    seed: u64,
}

impl Controller<ToyObservation> for Constant {
    fn reset(&mut self, run_seed: u64, _route: Option<&PlannedRoute>) {
        self.seed = run_seed;
        self.first = None;
    }
    fn act(&mut self, o: &ToyObservation, _pose: [f32; 3]) -> Result<Action, ControllerError> {
        if self.first.is_none() {
            self.first = Some(*o);
            self.seen.lock().unwrap().push((self.seed, *o));
        }
        Ok(Action { v: self.v, w: 0.0 })
    }
}

struct ConstantFactory {
    v: f32,
    seen: &'static Mutex<Vec<(u64, ToyObservation)>>,
}

impl ControllerFactory<ToyObservation> for ConstantFactory {
    fn make(&self) -> Box<dyn Controller<ToyObservation>> {
        Box::new(Constant {
            v: self.v,
            first: None,
            seen: self.seen,
            seed: 0,
        })
    }
}

fn leak() -> &'static Mutex<Vec<(u64, ToyObservation)>> {
    Box::leak(Box::new(Mutex::new(Vec::new())))
}

fn config(runs: usize, protocol: Protocol) -> EvalConfig {
    EvalConfig {
        runs,
        seed: 42,
        protocol,
        max_steps: 10_000,
    }
}

fn run(v: f32, crash: Option<u32>, cfg: &EvalConfig) -> Vec<RunRecord> {
    let factory = ConstantFactory { v, seen: leak() };
    let make = move || Ok::<_, ToyError>(ToyEnv::new(50, crash));
    evaluate(&make, &factory, cfg, &|| ()).unwrap()
}

#[test]
fn runs_are_paired_across_methods() {
    let (fast, slow) = (leak(), leak());
    let make = || Ok::<_, ToyError>(ToyEnv::new(50, None));
    let cfg = config(16, Protocol::Paper);
    evaluate(&make, &ConstantFactory { v: 0.5, seen: fast }, &cfg, &|| ()).unwrap();
    evaluate(
        &make,
        &ConstantFactory {
            v: 0.05,
            seen: slow,
        },
        &cfg,
        &|| (),
    )
    .unwrap();
    let mut a = fast.lock().unwrap().clone();
    let mut b = slow.lock().unwrap().clone();
    a.sort_by_key(|p| p.0);
    b.sort_by_key(|p| p.0);
    assert_eq!(a.len(), 16);
    assert_eq!(a, b);
    // The draws differ between runs.
    let distinct: std::collections::BTreeSet<u32> =
        a.iter().map(|p| p.1.pedestrian.to_bits()).collect();
    assert!(distinct.len() > 10);
    let seeds: Vec<u64> = (0..16).map(|k| episode_seed(42, k)).collect();
    let mut expected = seeds.clone();
    expected.sort();
    assert_eq!(a.iter().map(|p| p.0).collect::<Vec<_>>(), expected);
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let cfg = config(12, Protocol::Paper);
    let with = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| run(0.3, Some(2), &cfg))
    };
    let one = with(1);
    assert_eq!(one, with(2));
    assert_eq!(one, with(3));
    assert_eq!(
        one.iter().map(|r| r.run).collect::<Vec<_>>(),
        (0..12).collect::<Vec<_>>()
    );
}

#[test]
fn paper_protocol_goes_on_after_a_crash_and_can_succeed() {
    let records = run(0.5, Some(3), &config(2, Protocol::Paper));
    let o = records[0].outcome;
    // 1 m at 0.1 m per step is 10 moving steps, plus the step lost to the crash.
    assert!(o.success && o.collided() && !o.timed_out, "{o:?}");
    assert_eq!((o.crashes, o.steps), (1, 11));
    assert!((o.path_length_m - 1.0).abs() < 1e-5);
    assert!((o.time_to_goal_s.unwrap() - 2.2).abs() < 1e-6);
    assert_eq!(records[0].crash_points, vec![[0.2, 0.0]]);
    assert_eq!(records[0].poses.len(), 12);
}

#[test]
fn strict_protocol_ends_at_the_first_crash() {
    let records = run(0.5, Some(3), &config(2, Protocol::Strict));
    let o = records[0].outcome;
    assert!(!o.success && o.collided() && !o.timed_out, "{o:?}");
    assert_eq!((o.crashes, o.steps), (1, 3));
    assert_eq!(o.time_to_goal_s, None);
}

#[test]
fn standing_still_times_out_at_the_simulator_limit() {
    for protocol in Protocol::ALL {
        let o = run(0.0, None, &config(1, protocol))[0].outcome;
        assert!(o.timed_out && !o.success && !o.collided());
        assert_eq!(o.steps, 50);
        assert_eq!(o.path_length_m, 0.0);
    }
    let capped = EvalConfig {
        max_steps: 7,
        ..config(1, Protocol::Paper)
    };
    let o = run(0.0, None, &capped)[0].outcome;
    assert!(o.timed_out);
    assert_eq!(o.steps, 7);
}

#[test]
fn bad_settings_and_build_failures_are_errors() {
    let factory = ConstantFactory {
        v: 0.1,
        seen: leak(),
    };
    let make = || Ok::<_, ToyError>(ToyEnv::new(5, None));
    let err = evaluate(&make, &factory, &config(0, Protocol::Paper), &|| ()).unwrap_err();
    assert!(err.to_string().contains("runs"), "{err}");
    let broken = || Err::<ToyEnv, _>(ToyError);
    let err = evaluate(&broken, &factory, &config(3, Protocol::Paper), &|| ()).unwrap_err();
    assert!(matches!(err, EvalError::Build(_)), "{err}");
}

#[test]
fn progress_is_reported_once_per_run() {
    let count = std::sync::atomic::AtomicUsize::new(0);
    let factory = ConstantFactory {
        v: 0.5,
        seen: leak(),
    };
    let make = || Ok::<_, ToyError>(ToyEnv::new(50, None));
    let tick = || {
        count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    };
    evaluate(&make, &factory, &config(9, Protocol::Paper), &tick).unwrap();
    assert_eq!(count.into_inner(), 9);
}

#[test]
fn episode_seeds_differ_between_runs_and_base_seeds() {
    let a: std::collections::BTreeSet<u64> = (0..1000).map(|k| episode_seed(1, k)).collect();
    assert_eq!(a.len(), 1000);
    assert_ne!(episode_seed(1, 0), episode_seed(2, 0));
    assert_eq!(episode_seed(5, 3), episode_seed(5, 3));
    // The value every shipped evaluation table was drawn with.
    assert_eq!(episode_seed(0, 0), 0xE220_A839_7B1D_CDAF);
}

/// Fails at its third command of run 2, drives at 0.1 m/s otherwise.
struct FailsInRunTwo {
    seed: u64,
    steps: u32,
}

impl Controller<ToyObservation> for FailsInRunTwo {
    fn reset(&mut self, run_seed: u64, _route: Option<&PlannedRoute>) {
        self.seed = run_seed;
        self.steps = 0;
    }
    fn act(&mut self, _o: &ToyObservation, _pose: [f32; 3]) -> Result<Action, ControllerError> {
        self.steps += 1;
        if self.seed == episode_seed(42, 2) && self.steps == 3 {
            return Err("the policy's input has 3 entries, expected 4".into());
        }
        Ok(Action { v: 0.1, w: 0.0 })
    }
}

struct FailsInRunTwoFactory;

impl ControllerFactory<ToyObservation> for FailsInRunTwoFactory {
    fn make(&self) -> Box<dyn Controller<ToyObservation>> {
        Box::new(FailsInRunTwo { seed: 0, steps: 0 })
    }
}

#[test]
fn a_failing_controller_ends_the_evaluation_naming_the_run_and_step() {
    let make = || Ok::<_, ToyError>(ToyEnv::new(50, None));
    let err = evaluate(
        &make,
        &FailsInRunTwoFactory,
        &config(5, Protocol::Paper),
        &|| (),
    )
    .unwrap_err();
    match &err {
        EvalError::Controller { run, step, .. } => assert_eq!((*run, *step), (2, 3)),
        other => panic!("wrong error: {other}"),
    }
    let text = err.to_string();
    assert!(text.contains("run 2") && text.contains("step 3"), "{text}");
    let cause = std::error::Error::source(&err).unwrap().to_string();
    assert!(cause.contains("expected 4"), "{cause}");
}

#[test]
fn both_protocols_from_one_simulation_equal_separate_evaluations() {
    for crash in [None, Some(1), Some(3), Some(40)] {
        for v in [0.05, 0.5] {
            let factory = ConstantFactory { v, seen: leak() };
            let paper_env = move || Ok::<_, ToyError>(ToyEnv::new(50, crash));
            let strict_env = move || {
                Ok::<_, ToyError>(ToyEnv {
                    strict: true,
                    ..ToyEnv::new(50, crash)
                })
            };
            let (paper_cfg, strict_cfg) = (config(5, Protocol::Paper), config(5, Protocol::Strict));
            let (paper, strict) = evaluate_both(&paper_env, &factory, &paper_cfg, &|| ()).unwrap();
            let label = format!("crash {crash:?}, v {v}");
            assert_eq!(
                paper,
                evaluate(&paper_env, &factory, &paper_cfg, &|| ()).unwrap(),
                "{label}"
            );
            assert_eq!(
                strict,
                evaluate(&strict_env, &factory, &strict_cfg, &|| ()).unwrap(),
                "{label}"
            );
            let paper_crashes = paper[0].outcome.crashes;
            assert_eq!(strict[0].outcome.crashes, paper_crashes.min(1), "{label}");
        }
    }
}
