//! Rows for fitting the scan memory's prior of unseen cells (`nav_plan::unseen_prior`), from
//! buildings of the `training` set: a robot that follows the memory's routes exactly (0.1 m a
//! step, turning at once, stopped by the true walls) takes noisy 512-beam scans, and every 25
//! steps unseen cells near the memory's shortest route are sampled (those the memory's
//! planner can take on a way to the goal at most [`NEAR_ROUTE`] times its shortest) with
//! their features and a label: 1 where the true way from the robot through the cell to the
//! goal is more than 1.25 times the memory's plus 2 m, or there is none (a false shortcut of
//! the free-space assumption), else 0. CSV on stdout.
//!
//! `cargo run --release -p bench --example unseen_prior_data -- [SUITE] [MEMORY_CONFIG] [LAYOUTS_PER_SUITE_LAYOUT] [SAMPLE] [WINDOW_HALF]`
//!
//! The suite (default `configs/suites/validation-wide.toml`) gives only the families and
//! difficulties: each of its layouts stands for that many layouts of the same family and
//! difficulty drawn from the `training` set (default 1), so no held-out building is read.
//! The memory settings are the `[memory]` table of an evaluation config (default
//! `configs/eval/memory-doors.toml`); SAMPLE is the share of reachable unseen cells kept
//! (default 0.01). After the label each row gives the memory's and the true way through the
//! cell, the memory's shortest way, the cell's distances to the goal and the robot, and, where
//! WINDOW_HALF is above 0, the memory round the cell (`FeatureGrid::window`, that many
//! 0.5 m cells each side, turned toward the goal) as one digit per cell.

use bench::suite::Suite;
use nav_plan::explored::{Explorer, ExplorerConfig};
use nav_plan::planner::{CoarsePlanner, disc_clear, dist};
use nav_plan::scan::LaserScan;
use nav_plan::unseen_prior::{FEATURE_NAMES, FeatureGrid};
use nav_sim::config::EnvConfig;
use nav_sim::layouts::{Layout, LayoutSeed, LayoutSet};
use nav_sim::lidar::{GridRayCaster, add_noise, beam_directions};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Deserialize;
use std::collections::HashMap;
use std::fmt::Write as _;
use std::path::PathBuf;

/// Beams and top range of the scan (the simulator's LiDAR).
const BEAMS: usize = 512;
/// Top range of the scan (m).
const RANGE_MAX: f32 = 25.0;
/// Scan noise (m).
const NOISE_M: f32 = 0.03;
/// The robot's step (m: 0.5 m/s for 0.2 s).
const STEP_M: f32 = 0.1;
/// Radius of the disc the robot's moves keep clear of the true walls (m).
const ROBOT_RADIUS_M: f32 = 0.45;
/// Steps between two samples of the memory.
const SAMPLE_EVERY: usize = 25;
/// Sampled cells lie on ways to the goal through the memory at most this many times its
/// shortest.
const NEAR_ROUTE: f32 = 1.3;
/// The label's tolerance: a cell is a false shortcut where its true way is longer than the
/// memory's times this plus [`LABEL_SLACK_M`].
const LABEL_RATIO: f32 = 1.25;
/// See [`LABEL_RATIO`] (m).
const LABEL_SLACK_M: f32 = 2.0;
/// Steps the robot may stand blocked before its run ends.
const BLOCKED_STEPS: usize = 30;
/// The widest window a row may carry (feature cells each side of the cell).
const MAX_WINDOW_HALF: usize = 32;
/// Training-set indices start here, clear of the first indices a training run draws.
const FIRST_INDEX: u64 = 100_000;

/// Which cells are sampled and what their rows carry.
#[derive(Clone, Copy)]
struct Draw {
    /// The share of the reachable unseen cells kept.
    sample: f32,
    /// Feature cells each side of the cell in its row's `window` (none where 0).
    window_half: usize,
}

/// The part of an evaluation config that this reads.
#[derive(Deserialize)]
struct EvalConfig {
    #[serde(default)]
    memory: ExplorerConfig,
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let arg = |i: usize, default: &str| args.get(i).map_or(default.to_string(), Clone::clone);
    let suite_file = PathBuf::from(arg(0, "configs/suites/validation-wide.toml"));
    let config_file = PathBuf::from(arg(1, "configs/eval/memory-doors.toml"));
    let per_layout: u64 = arg(2, "1")
        .parse()
        .map_err(|e| format!("argument 3: {e}"))?;
    let sample: f32 = arg(3, "0.01")
        .parse()
        .map_err(|e| format!("argument 4: {e}"))?;
    if !(sample > 0.0 && sample <= 1.0) {
        return Err(format!("argument 4 (SAMPLE) is {sample}: it must be in (0, 1]").into());
    }
    let window_half: usize = arg(4, "0")
        .parse()
        .map_err(|e| format!("argument 5: {e}"))?;
    if window_half > MAX_WINDOW_HALF {
        return Err(format!(
            "argument 5 (WINDOW_HALF) is {window_half}: it must be at most {MAX_WINDOW_HALF}"
        )
        .into());
    }
    let draw = Draw {
        sample,
        window_half,
    };
    let text = std::fs::read_to_string(&config_file)
        .map_err(|e| format!("{}: {e}", config_file.display()))?;
    let memory = toml::from_str::<EvalConfig>(&text)
        .map_err(|e| format!("{}: {e}", config_file.display()))?
        .memory;
    memory
        .validate()
        .map_err(|e| format!("{}: {e}", config_file.display()))?;
    let suite = Suite::load(&suite_file, &EnvConfig::default())?;
    let mut jobs = Vec::new();
    for (i, held_out) in suite.layouts.iter().enumerate() {
        for k in 0..per_layout {
            jobs.push((
                held_out.generated().clone(),
                FIRST_INDEX + i as u64 * per_layout + k,
            ));
        }
    }
    let blocks: Vec<Result<String, String>> = jobs
        .par_iter()
        .map(|(held_out, index)| {
            let seed = LayoutSeed {
                set: LayoutSet::Training,
                index: *index,
            };
            let layout = held_out
                .family
                .generate(seed, &held_out.difficulty)
                .map_err(|e| e.to_string())?;
            Ok(rows_of(&layout, memory, draw, *index))
        })
        .collect();
    let mut out = format!(
        "layout,step,{},label,memory_m,true_m,shortest_m,goal_m,robot_m{}\n",
        FEATURE_NAMES.join(","),
        if window_half > 0 { ",window" } else { "" }
    );
    for block in blocks {
        match block {
            Ok(rows) => out.push_str(&rows),
            // A difficulty the training set cannot draw leaves that layout out.
            Err(e) => eprintln!("skipped: {e}"),
        }
    }
    print!("{out}");
    Ok(())
}

/// The rows of one run on `layout`.
fn rows_of(layout: &Layout, memory: ExplorerConfig, draw: Draw, index: u64) -> String {
    let map = &layout.map;
    let caster = GridRayCaster::new(&map.grid);
    let dirs = beam_directions(BEAMS);
    let truth = CoarsePlanner::new(&map.grid, &memory.planner);
    let Some(truth_to_goal) = truth.path_lengths_from(map.goal) else {
        return format!(
            "# {}: the goal is not free on the true map\n",
            layout.name()
        );
    };
    let truth = Truth {
        planner: truth,
        to_goal: lookup(truth_to_goal, memory.planner.cell),
    };
    let mut rng = ChaCha8Rng::seed_from_u64(index);
    let mut explorer = match Explorer::new(2.0, memory) {
        Ok(e) => e,
        Err(e) => return format!("# {e}\n"),
    };
    let mut pose = [map.start[0], map.start[1], map.start_heading];
    let mut scan = LaserScan::empty(BEAMS, RANGE_MAX);
    let max_steps = (layout.route_m * 20.0) as usize;
    let name = layout.name();
    let mut out = String::new();
    let mut blocked = 0;
    for step in 0..max_steps {
        let robot = [pose[0], pose[1]];
        if dist(robot, map.goal) < 1.0 || blocked > BLOCKED_STEPS {
            break;
        }
        caster.scan_into(pose, &dirs, RANGE_MAX, &mut scan.ranges);
        add_noise(&mut scan.ranges, NOISE_M, RANGE_MAX, &mut rng);
        let to_goal = [map.goal[0] - pose[0], map.goal[1] - pose[1]];
        let goal = (
            dist(robot, map.goal),
            to_goal[1].atan2(to_goal[0]) - pose[2],
        );
        let Ok((ahead, angle)) = explorer.steer_for(goal, &scan, pose) else {
            break;
        };
        if step % SAMPLE_EVERY == 0
            && let Some(memory_map) = explorer.map()
        {
            let at = Sampling {
                name: &name,
                step,
                robot,
                goal: map.goal,
            };
            sample_cells(&mut out, &at, memory_map, &truth, &memory, draw, &mut rng);
        }
        let heading = pose[2] + angle;
        let reach = ahead.min(STEP_M);
        let next = [
            pose[0] + reach * heading.cos(),
            pose[1] + reach * heading.sin(),
        ];
        if disc_clear(&map.grid, next, ROBOT_RADIUS_M) {
            pose = [next[0], next[1], heading];
            blocked = 0;
        } else {
            pose[2] = heading;
            blocked += 1;
        }
    }
    out
}

/// Path lengths by coarse cell.
struct Lengths {
    cell: f32,
    by_cell: HashMap<(i64, i64), f32>,
}

/// [`CoarsePlanner::path_lengths_from`]'s answer keyed by the `cell` that holds each point.
fn lookup(lengths: Vec<([f32; 2], f32)>, cell: f32) -> Lengths {
    let by_cell = lengths
        .into_iter()
        .map(|(p, d)| (key(p, cell), d))
        .collect();
    Lengths { cell, by_cell }
}

/// The cell of side `cell` that holds `p`.
fn key(p: [f32; 2], cell: f32) -> (i64, i64) {
    ((p[0] / cell).floor() as i64, (p[1] / cell).floor() as i64)
}

impl Lengths {
    /// The shortest length at `p`'s cell or a neighbour (the memory's cells need not line up
    /// with the true map's).
    fn at(&self, p: [f32; 2]) -> Option<f32> {
        let (kx, ky) = key(p, self.cell);
        [(0, 0), (1, 0), (-1, 0), (0, 1), (0, -1)]
            .iter()
            .filter_map(|(dx, dy)| self.by_cell.get(&(kx + dx, ky + dy)).copied())
            .reduce(f32::min)
    }
}

/// The true map's planner and its lengths to the goal.
struct Truth {
    planner: CoarsePlanner,
    to_goal: Lengths,
}

/// Where and when a sample is taken.
struct Sampling<'a> {
    name: &'a str,
    step: usize,
    robot: [f32; 2],
    goal: [f32; 2],
}

/// Appends the rows of the unseen cells sampled from `memory_map` near its shortest route.
fn sample_cells(
    out: &mut String,
    at: &Sampling,
    memory_map: &nav_plan::explored::ExploredMap,
    truth: &Truth,
    memory: &ExplorerConfig,
    draw: Draw,
    rng: &mut ChaCha8Rng,
) {
    let cell = memory.planner.cell;
    let optimistic = CoarsePlanner::new(&memory_map.occupancy(), &memory.planner);
    let (Some(hoped_from), Some(hoped_to), Some(real_from)) = (
        optimistic.path_lengths_from(at.robot),
        optimistic
            .path_lengths_from(at.goal)
            .map(|l| lookup(l, cell)),
        truth
            .planner
            .path_lengths_from(at.robot)
            .map(|l| lookup(l, cell)),
    ) else {
        return;
    };
    let Some(shortest) = hoped_to.at(at.robot) else {
        return;
    };
    let features = FeatureGrid::of(memory_map);
    for (p, from_m) in hoped_from {
        let Some(hoped_m) = hoped_to.at(p).map(|to| from_m + to) else {
            continue;
        };
        if hoped_m > NEAR_ROUTE * shortest || rng.random::<f32>() >= draw.sample {
            continue;
        }
        let Some(f) = features.at(p, at.robot, at.goal) else {
            continue;
        };
        let true_m = real_from.at(p).zip(truth.to_goal.at(p)).map(|(a, b)| a + b);
        let label = true_m.is_none_or(|t| t > LABEL_RATIO * hoped_m + LABEL_SLACK_M);
        let _ = write!(out, "{},{}", at.name, at.step);
        for v in f {
            let _ = write!(out, ",{v}");
        }
        let true_text = true_m.map_or("inf".to_string(), |t| t.to_string());
        let _ = write!(
            out,
            ",{},{hoped_m},{true_text},{shortest},{},{}",
            u8::from(label),
            dist(p, at.goal),
            dist(p, at.robot),
        );
        if draw.window_half > 0 {
            out.push(',');
            out.extend(
                features
                    .window(p, at.goal, draw.window_half)
                    .into_iter()
                    .map(|c| char::from(b'0' + c)),
            );
        }
        out.push('\n');
    }
}
