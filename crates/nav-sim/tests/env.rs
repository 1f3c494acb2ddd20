//! The environment: crashes, reward terms, pedestrians and determinism.

use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use nav_plan::grid::OccupancyGrid;
use nav_plan::planner::disc_clear;
use nav_sim::collision::{MovingBodies, StaticWalls};
use nav_sim::config::{CrashProtocol, EnvConfig};
use nav_sim::crowd::Pedestrian;
use nav_sim::env::{EnvSource, NavEnv};
use nav_sim::footprint::Footprint;
use nav_sim::lidar::{Disc, add_discs, beam_directions};
use nav_sim::reward::{StepOutcome, reward_terms};
use nav_sim::scenario::Scenario;
use nav_sim::vec_env::{VecEnv, episode_seed};

fn corridor(cfg: &EnvConfig) -> EnvSource {
    let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios/corridor.toml");
    EnvSource::Scenario(Arc::new(Scenario::load(&file, cfg).unwrap()))
}

#[test]
fn footprint_overlap_detects_walls_and_pedestrians() {
    // A wall cell column at x in [5.0, 5.1).
    let mut grid = OccupancyGrid::new_free(100, 100, 0.1, [0.0, 0.0]).unwrap();
    for iy in 0..100 {
        grid.set_occupied(50, iy, true);
    }
    let walls = StaticWalls::new(&grid);
    let mut bodies = MovingBodies::new(&Footprint::default(), &[0.3]);
    bodies.set_pedestrians([[1.0, 1.0]].into_iter());
    // Front edge at x + 0.3: touches the wall at x = 4.75, not at x = 4.65.
    bodies.set_robot([4.65, 5.0, 0.0]);
    assert!(!bodies.robot_hits_walls(&walls));
    bodies.set_robot([4.75, 5.0, 0.0]);
    assert!(bodies.robot_hits_walls(&walls));
    // Turned round, the long rear (0.7 m) reaches the wall instead.
    bodies.set_robot([4.25, 5.0, std::f32::consts::PI]);
    assert!(!bodies.robot_hits_walls(&walls));
    bodies.set_robot([5.75, 5.0, 0.0]);
    assert!(bodies.robot_hits_walls(&walls));
    // Pedestrian of radius 0.3 beside the robot: the side edge is at y + 0.4.
    bodies.set_robot([1.0, 0.25, 0.0]);
    assert!(!bodies.robot_hits_pedestrian());
    bodies.set_robot([1.0, 0.35, 0.0]);
    assert!(bodies.robot_hits_pedestrian());
}

#[test]
fn reward_terms_on_hand_built_steps() {
    let crash = vec![0.5; 4];
    let discomfort = vec![1.0; 4];
    let base = StepOutcome {
        reached_goal: false,
        crashed: false,
        previous_goal_distance: 5.0,
        goal_distance: 4.9,
        v: 0.5,
        w: 0.4,
    };
    let far = vec![5.0; 4];
    let r = reward_terms(&base, &far, &crash, &discomfort, 15.0);
    assert_eq!(r.success, 0.0);
    assert_eq!(r.collision, 0.0);
    assert!((r.progress - 1.5).abs() < 1e-5);
    assert!((r.speed - 7.5).abs() < 1e-6);
    assert!((r.smoothness + 2.4).abs() < 1e-5);
    assert_eq!(r.safety, 0.0);
    // One beam at 0.6 m: a fifth of the way from crash (0.5) to discomfort (1.0).
    let near = vec![5.0, 0.6, 0.8, 5.0];
    let r = reward_terms(&base, &near, &crash, &discomfort, 15.0);
    assert!((r.safety + 15.0 * 0.8).abs() < 1e-4, "{}", r.safety);
    // Crashing: collision, no safety term. Reaching the goal: success.
    let crashed = StepOutcome {
        crashed: true,
        ..base
    };
    let r = reward_terms(&crashed, &near, &crash, &discomfort, 15.0);
    assert_eq!((r.collision, r.safety), (-15.0, 0.0));
    let reached = StepOutcome {
        reached_goal: true,
        ..base
    };
    assert_eq!(
        reward_terms(&reached, &far, &crash, &discomfort, 15.0).success,
        15.0
    );
    assert!((r.weighted([1.0, 0.0, 0.0, 0.0, 0.0]) + 15.0).abs() < 1e-6);
}

#[test]
fn crash_protocols_restore_pose_or_end_the_episode() {
    for protocol in [CrashProtocol::RestorePose, CrashProtocol::EndEpisode] {
        let cfg = EnvConfig {
            crash: protocol,
            ..EnvConfig::default()
        };
        let mut env = NavEnv::new(cfg.clone(), corridor(&cfg)).unwrap();
        env.reset(7).unwrap();
        // Drive straight down (heading -pi/2) into the corridor's lower wall.
        let mut crashed = None;
        for _ in 0..100 {
            let before = env.robot_pose().unwrap();
            let w = if before[2] > -1.5 { -0.64 } else { 0.0 };
            let step = env.step([0.5, w]).unwrap();
            if step.info.crashed {
                crashed = Some((before, step));
                break;
            }
        }
        let (before, step) = crashed.expect("never reached the wall");
        assert_eq!(step.reward.collision, -15.0);
        match protocol {
            CrashProtocol::RestorePose => {
                assert_eq!(env.robot_pose().unwrap(), before);
                assert!(!step.terminated);
                assert!(env.step([0.0, 0.0]).is_ok());
            }
            CrashProtocol::EndEpisode => {
                assert!(step.terminated);
                assert!(env.step([0.0, 0.0]).is_err());
            }
        }
    }
}

/// The scan a fresh cast at the robot's pose gives (walls, then pedestrians; no noise).
fn fresh_scan(env: &NavEnv, beams: usize, range_max: f32) -> Vec<f32> {
    let pose = env.robot_pose().unwrap();
    let mut ranges = vec![0.0; beams];
    env.world()
        .unwrap()
        .caster
        .scan_into(pose, &beam_directions(beams), range_max, &mut ranges);
    let discs: Vec<Disc> = env.pedestrians().iter().map(Pedestrian::disc).collect();
    add_discs(pose, -std::f32::consts::PI, &discs, &mut ranges);
    ranges
}

#[test]
fn steps_that_keep_the_pose_reuse_the_static_scan_exactly() {
    let mut cfg = EnvConfig {
        crash: CrashProtocol::RestorePose,
        ..EnvConfig::default()
    };
    cfg.lidar.noise_sigma_max = 0.0;
    let (beams, range_max) = (cfg.lidar.beams, cfg.lidar.range_max);
    let mut env = NavEnv::new(cfg.clone(), corridor(&cfg)).unwrap();
    env.reset(3).unwrap();
    let mut kept = 0;
    for i in 0..300 {
        // Turn towards the wall and drive into it: crashes restore the previous pose;
        // every fifth step stands still.
        let before = env.robot_pose().unwrap();
        let action = if i % 5 == 0 {
            [0.0, 0.0]
        } else if before[2] > -1.5 {
            [0.5, -0.64]
        } else {
            [0.5, 0.0]
        };
        let step = env.step(action).unwrap();
        if env.robot_pose().unwrap() == before {
            kept += 1;
        }
        assert_eq!(
            step.observation.scan.ranges,
            fresh_scan(&env, beams, range_max),
            "step {i}"
        );
    }
    assert!(kept > 50, "only {kept} steps kept the pose");
}

#[test]
fn goal_is_reached_and_observed_in_the_robot_frame() {
    let cfg = EnvConfig::default();
    let mut env = NavEnv::new(cfg.clone(), corridor(&cfg)).unwrap();
    let obs = env.reset(1).unwrap();
    // Start (10, 23.4) heading 0, goal (16.2, 40): distance and bearing.
    let (dx, dy) = (6.2f32, 16.6f32);
    assert!((obs.goal[0] - dx.hypot(dy)).abs() < 1e-4);
    assert!((obs.goal[1] - dy.atan2(dx)).abs() < 1e-5);
    assert_eq!(obs.scan.ranges.len(), 512);
    let step = env.step([f32::NAN, 9.0]).unwrap();
    assert_eq!(step.observation.velocity, [0.0, 0.64]);
}

#[test]
fn pedestrians_stay_out_of_walls_in_long_runs() {
    let cfg = EnvConfig::default();
    let mut env = NavEnv::new(cfg.clone(), EnvSource::TrainingMaps).unwrap();
    for seed in 0..2 {
        env.reset(seed).unwrap();
        for _ in 0..400 {
            let step = env.step([0.3, 0.2]).unwrap();
            let grid = &env.world().unwrap().grid;
            for p in env.pedestrians() {
                assert!(
                    disc_clear(grid, p.position, p.radius),
                    "seed {seed}: {:?}",
                    p.position
                );
            }
            if step.terminated || step.truncated {
                break;
            }
        }
    }
}

/// A trajectory fingerprint: every pose, pedestrian position and range, as bits.
fn run(env: &mut NavEnv, seed: u64, steps: usize) -> Vec<u32> {
    let mut out = Vec::new();
    let obs = env.reset(seed).unwrap();
    out.extend(obs.scan.ranges.iter().map(|r| r.to_bits()));
    for k in 0..steps {
        let step = env.step([0.4, ((k % 7) as f32 - 3.0) * 0.2]).unwrap();
        out.extend(env.robot_pose().unwrap().iter().map(|v| v.to_bits()));
        out.extend(
            env.pedestrians()
                .iter()
                .flat_map(|p| p.position)
                .map(f32::to_bits),
        );
        out.extend(step.observation.scan.ranges.iter().map(|r| r.to_bits()));
        if step.terminated || step.truncated {
            break;
        }
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_trajectories() {
    let cfg = EnvConfig::default();
    for source in [corridor(&cfg), EnvSource::TrainingMaps] {
        let mut a = NavEnv::new(cfg.clone(), source.clone()).unwrap();
        let mut b = NavEnv::new(cfg.clone(), source).unwrap();
        let ra = run(&mut a, 11, 60);
        assert_eq!(ra, run(&mut b, 11, 60));
        assert_ne!(ra, run(&mut b, 12, 60));
    }
}

#[test]
fn vec_env_results_do_not_depend_on_thread_count() {
    let cfg = EnvConfig::default();
    let EnvSource::Scenario(scenario) = corridor(&cfg) else {
        unreachable!()
    };
    let short = Scenario {
        max_steps: 15,
        ..(*scenario).clone()
    };
    let source = EnvSource::Scenario(Arc::new(short));
    let fingerprint = |threads: usize, spin: Duration| {
        let mut venv = VecEnv::with_spin(&cfg, &source, 4, 99, threads, spin).unwrap();
        assert_eq!(venv.threads(), threads);
        let mut bits = Vec::new();
        venv.reset().unwrap();
        let mut resets = 0;
        for k in 0..40 {
            let actions: Vec<[f32; 2]> = (0..4)
                .map(|i| [0.1 * i as f32, 0.1 * (k % 5) as f32 - 0.2])
                .collect();
            for s in venv.step(&actions).unwrap() {
                bits.extend(s.step.observation.scan.ranges.iter().map(|r| r.to_bits()));
                resets += usize::from(s.reset_observation.is_some());
            }
        }
        (bits, resets)
    };
    let (one, resets) = fingerprint(1, VecEnv::DEFAULT_SPIN);
    assert!(resets >= 8, "auto-reset should have run: {resets}");
    let one = (one, resets);
    assert_eq!(one, fingerprint(2, VecEnv::DEFAULT_SPIN));
    assert_eq!(one, fingerprint(3, VecEnv::DEFAULT_SPIN));
    // Helpers that park after every round (no spin) must be woken for the next one.
    assert_eq!(one, fingerprint(2, Duration::ZERO));
}

#[test]
fn vec_env_rejects_a_wrong_number_of_actions() {
    let cfg = EnvConfig::default();
    let mut venv = VecEnv::new(&cfg, &corridor(&cfg), 3, 5, 2).unwrap();
    assert_eq!(venv.robot_pose(0), None, "no pose before the first reset");
    venv.reset().unwrap();
    assert!(venv.robot_pose(2).is_some());
    assert_eq!(venv.robot_pose(3), None);
    for actions in [vec![[0.1, 0.0]; 2], vec![[0.1, 0.0]; 4]] {
        let err = venv.step(&actions).unwrap_err();
        assert_eq!(
            err.to_string(),
            format!("{} actions for 3 worlds", actions.len())
        );
    }
    assert_eq!(venv.step(&[[0.1, 0.0]; 3]).unwrap().len(), 3);
}

#[test]
fn vec_env_step_some_leaves_idle_worlds_as_they_are() {
    let cfg = EnvConfig::default();
    let source = corridor(&cfg);
    let mut all = VecEnv::new(&cfg, &source, 2, 7, 2).unwrap();
    let mut some = VecEnv::new(&cfg, &source, 2, 7, 2).unwrap();
    all.reset().unwrap();
    some.reset().unwrap();
    // World 1 idles in the first round of `some`, then both step: world 0 must follow
    // `all`'s world 0 throughout, world 1 one round late.
    let first = some.step_some(&[Some([0.3, 0.1]), None]).unwrap();
    assert!(first[0].is_some() && first[1].is_none());
    assert_eq!(some.robot_pose(1), all.robot_pose(1));
    let reference = all.step(&[[0.3, 0.1], [0.3, 0.1]]).unwrap();
    assert_eq!(first[0].as_ref(), Some(&reference[0]));
    let second = some
        .step_some(&[Some([0.2, 0.0]), Some([0.3, 0.1])])
        .unwrap();
    assert_eq!(second[1].as_ref(), Some(&reference[1]));
    assert!(some.step_some(&[None]).is_err());
}

#[test]
fn vec_env_reset_some_starts_the_next_episode_of_the_masked_worlds_only() {
    let cfg = EnvConfig::default();
    let source = corridor(&cfg);
    let mut venv = VecEnv::new(&cfg, &source, 2, 7, 2).unwrap();
    venv.reset().unwrap();
    venv.step(&[[0.3, 0.1], [0.3, 0.1]]).unwrap();
    let before = venv.robot_pose(1);
    let got = venv.reset_some(&[true, false]).unwrap();
    assert!(got[1].is_none());
    assert_eq!(
        venv.robot_pose(1),
        before,
        "an unmasked world is left as it is"
    );
    // World 0 is now in its episode 1: what a lone env reset with that episode's seed gives.
    let mut lone = NavEnv::new(cfg.clone(), source.clone()).unwrap();
    let expected = lone.reset(episode_seed(7, 0, 1)).unwrap();
    assert_eq!(got[0].as_ref(), Some(&expected));
    let next = venv.step(&[[0.2, 0.0], [0.2, 0.0]]).unwrap();
    assert_eq!(next[0].step, lone.step([0.2, 0.0]).unwrap());
    assert!(venv.reset_some(&[true]).is_err());
}

#[test]
fn training_buildings_mix_layouts_into_the_training_maps() {
    use nav_sim::layouts::LayoutFamily;
    let mut cfg = EnvConfig::default();
    cfg.training_buildings.ratio = 1.0;
    cfg.training_buildings.families = vec![LayoutFamily::Warehouse, LayoutFamily::Hall];
    let mut env = NavEnv::new(cfg.clone(), EnvSource::TrainingMaps).unwrap();
    let mut other = NavEnv::new(cfg.clone(), EnvSource::TrainingMaps).unwrap();
    let mut paper = NavEnv::new(EnvConfig::default(), EnvSource::TrainingMaps).unwrap();
    for seed in 0..3 {
        env.reset(seed).unwrap();
        let grid = &env.world().unwrap().grid;
        let side = [grid.width(), grid.height()].map(|c| c as f32 * grid.resolution());
        assert!(side.iter().all(|&s| s >= 20.0), "{side:?}");
        // Same seed, same building; not the paper's map of that seed.
        let fingerprint = run(&mut env, seed, 30);
        assert_eq!(fingerprint, run(&mut other, seed, 30));
        assert_ne!(fingerprint, run(&mut paper, seed, 30));
    }
    // Off (the default), the paper's maps are drawn exactly as before.
    cfg.training_buildings.ratio = 0.0;
    let mut off = NavEnv::new(cfg.clone(), EnvSource::TrainingMaps).unwrap();
    assert_eq!(run(&mut paper, 5, 30), run(&mut off, 5, 30));
    // Bad settings name the field.
    for spoil in [
        |c: &mut EnvConfig| c.training_buildings.ratio = 1.5,
        |c: &mut EnvConfig| c.training_buildings.families.clear(),
        |c: &mut EnvConfig| c.training_buildings.distance_m = [2.0, 80.0],
    ] {
        let mut bad = EnvConfig::default();
        bad.training_buildings.ratio = 0.5;
        spoil(&mut bad);
        let err = NavEnv::new(bad, EnvSource::TrainingMaps).err().unwrap();
        assert!(err.to_string().contains("training_buildings"), "{err}");
    }
}

#[test]
fn with_a_route_goal_a_controller_that_steers_for_its_goal_input_drives_the_corridor() {
    use nav_sim::config::RouteGoal;
    let drive = |route_goal: Option<RouteGoal>| {
        let cfg = EnvConfig {
            route_goal,
            crash: CrashProtocol::RestorePose,
            ..EnvConfig::default()
        };
        let mut env = NavEnv::new(cfg.clone(), corridor(&cfg)).unwrap();
        let mut obs = env.reset(5).unwrap();
        let first_goal = obs.goal;
        let (mut progress, mut crashes) = (0.0f32, 0);
        loop {
            // Full speed, turning towards the goal input (on the spot when it is behind).
            let [_, angle] = obs.goal;
            let v = if angle.abs() < 0.6 { 0.5 } else { 0.0 };
            let step = env.step([v, 2.0 * angle]).unwrap();
            progress += step.reward.progress;
            crashes += usize::from(step.info.crashed);
            obs = step.observation;
            if step.terminated || step.truncated {
                return (first_goal, step.info.reached_goal, crashes, progress);
            }
        }
    };
    let lookahead = 2.0;
    let (first, reached, crashes, progress) = drive(Some(RouteGoal {
        lookahead_m: lookahead,
    }));
    // The goal input is a point on the route, not the goal more than 10 m away.
    assert!(first[0] <= lookahead + 1e-4, "{first:?}");
    assert!(reached, "the route leads to the goal ({crashes} crashes)");
    // Progress counts the route driven: about its length times the reward scale.
    assert!(progress > 15.0 * 20.0, "{progress}");
    // Steering for the goal itself, the same controller never gets there.
    let (first, reached, _, _) = drive(None);
    assert!(first[0] > 10.0, "{first:?}");
    assert!(!reached);
}

#[test]
fn a_route_goal_needs_a_positive_lookahead_and_no_unknown_keys() {
    let bad = EnvConfig {
        route_goal: Some(nav_sim::config::RouteGoal { lookahead_m: 0.0 }),
        ..EnvConfig::default()
    };
    let err = bad.validate().unwrap_err().to_string();
    assert!(err.contains("route_goal.lookahead_m"), "{err}");
    let err = toml::from_str::<EnvConfig>("[route_goal]\nlookahead_m = 2.0\nahead = 1.0\n")
        .unwrap_err()
        .to_string();
    assert!(err.contains("ahead"), "{err}");
    let ok: EnvConfig = toml::from_str("[route_goal]\nlookahead_m = 2.5\n").unwrap();
    assert_eq!(ok.route_goal.map(|r| r.lookahead_m), Some(2.5));
}

#[test]
fn observations_carry_the_earlier_scans_with_their_odometry() {
    let cfg = EnvConfig {
        scan_history: 3,
        ..EnvConfig::default()
    };
    let mut env = NavEnv::new(cfg.clone(), corridor(&cfg)).unwrap();
    let first = env.reset(3).unwrap();
    assert_eq!(first.history.len(), 2);
    let start = env.robot_pose().unwrap();
    assert_eq!(first.odometry, start);
    for (k, past) in first.history.iter().enumerate() {
        assert_eq!(
            past.ranges, first.scan.ranges,
            "the start fills the history"
        );
        assert_eq!(past.odometry, start);
        assert!((past.age_s - cfg.dt * (k + 1) as f32).abs() < 1e-6);
    }
    let second = env.step([0.4, 0.2]).unwrap().observation;
    let third = env.step([0.4, 0.2]).unwrap().observation;
    assert_eq!(third.odometry, env.robot_pose().unwrap());
    assert_eq!(third.history[0].ranges, second.scan.ranges);
    assert_eq!(third.history[0].odometry, second.odometry);
    assert_eq!(third.history[1].ranges, first.scan.ranges);
    assert_eq!(third.history[1].odometry, start);
    assert_ne!(third.odometry, second.odometry);
    // One scan: no history at all.
    let single = EnvConfig {
        scan_history: 1,
        ..EnvConfig::default()
    };
    let mut env = NavEnv::new(single.clone(), corridor(&single)).unwrap();
    assert!(env.reset(3).unwrap().history.is_empty());
    for bad in [0, nav_sim::config::MAX_SCAN_HISTORY + 1] {
        let cfg = EnvConfig {
            scan_history: bad,
            ..EnvConfig::default()
        };
        let err = NavEnv::new(cfg.clone(), EnvSource::TrainingMaps).unwrap_err();
        assert!(err.to_string().contains("scan_history"), "{err}");
    }
}

#[test]
fn a_robot_with_a_reverse_limit_backs_up_and_the_paper_robot_does_not() {
    for (v_min, backs_up) in [(0.0, false), (-0.25, true)] {
        let mut cfg = EnvConfig::default();
        cfg.robot.v_min = v_min;
        let mut env = NavEnv::new(cfg.clone(), corridor(&cfg)).unwrap();
        env.reset(5).unwrap();
        let start = env.robot_pose().unwrap();
        let step = env.step([-1.0, 0.0]).unwrap();
        let pose = env.robot_pose().unwrap();
        // Heading 0 in the corridor: backing up lowers x.
        assert_eq!(pose[0] < start[0], backs_up, "v_min {v_min}");
        assert_eq!(step.observation.velocity[0], v_min);
        assert!(step.reward.speed <= 0.0);
    }
    for bad in [0.1, -0.6, f32::NAN] {
        let mut cfg = EnvConfig::default();
        cfg.robot.v_min = bad;
        let err = NavEnv::new(cfg, EnvSource::TrainingMaps).unwrap_err();
        assert!(err.to_string().contains("robot.v_min"), "{err}");
    }
}

#[test]
fn the_forecast_of_robot_blind_walkers_is_where_they_walk() {
    let cfg = EnvConfig::default();
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../configs/scenarios/corridor-nonreactive.toml");
    let source = EnvSource::Scenario(Arc::new(Scenario::load(&file, &cfg).unwrap()));
    let mut env = NavEnv::new(cfg, source).unwrap();
    assert!(env.pedestrian_forecast(3).is_empty());
    env.reset(7).unwrap();
    for _ in 0..10 {
        env.step([0.3, 0.2]).unwrap();
    }
    let forecast = env.pedestrian_forecast(15);
    assert_eq!(forecast.len(), 15);
    let before: Vec<[f32; 2]> = env.pedestrians().iter().map(|p| p.position).collect();
    for (k, discs) in forecast.iter().enumerate() {
        // The robot drives on, unlike the forecast's robot: the walkers do not care.
        env.step([0.5, -0.1]).unwrap();
        let now: Vec<Disc> = env.pedestrians().iter().map(Pedestrian::disc).collect();
        assert_eq!(discs, &now, "step {k}");
    }
    let after: Vec<[f32; 2]> = env.pedestrians().iter().map(|p| p.position).collect();
    assert_ne!(before, after, "the walkers moved");
}
