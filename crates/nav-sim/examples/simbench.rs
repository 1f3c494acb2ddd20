//! Simulator benchmarks, one JSON line per figure.
//!
//! ```text
//! simbench lidar --map maps/keti4floor.yaml --factor 1.5 --poses FILE [--caster grid|rapier]
//!               [--rounds 5]
//! simbench env-step [--steps 20000] [--seed 0]
//! simbench vec-env --threads 2 [--worlds 8] [--steps 2000] [--source corridor|training]
//!                  [--spin-us 200]
//! ```
//!
//! `env-step` runs one thread with random actions, 512 beams, on 50 x 50 m indoor training
//! maps with 15 pedestrians (a new map per episode, resets timed too) and on the corridor
//! scenario; `us_per_moving_step` is the mean time of the steps without a crash (the robot
//! moved and a new scan was cast), resets excluded. `vec-env` times the vectorised env on one thread and on `--threads` threads, and
//! reports the process CPU time per step for both (where `/proc/self/stat` exists), which
//! shows the work the threads add when the machine is too busy for wall-clock speed-ups.

use std::path::PathBuf;
use std::time::Instant;

use nav_sim::collision::StaticWalls;
use nav_sim::config::EnvConfig;
use nav_sim::env::{EnvSource, NavEnv};
use nav_sim::lidar::{GridRayCaster, LaserScan, beam_directions};
use nav_sim::ros_map::{MapFrame, load_ros_map};
use nav_sim::scenario::Scenario;
use nav_sim::vec_env::VecEnv;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let result = match args.first().map(String::as_str) {
        Some("lidar") => lidar(&args[1..]),
        Some("env-step") => env_step(&args[1..]),
        Some("vec-env") => vec_env(&args[1..]),
        _ => Err("usage: simbench lidar|env-step|vec-env [options]".to_string()),
    };
    if let Err(e) = result {
        eprintln!("simbench: {e}");
        std::process::exit(2);
    }
}

/// The value after `--name`, if given.
fn option<'a>(args: &'a [String], name: &str) -> Option<&'a str> {
    args.iter()
        .position(|a| a == name)
        .and_then(|i| args.get(i + 1))
        .map(String::as_str)
}

fn parse<T: std::str::FromStr>(args: &[String], name: &str, default: T) -> Result<T, String> {
    match option(args, name) {
        None => Ok(default),
        Some(v) => v.parse().map_err(|_| format!("{name}: cannot parse `{v}`")),
    }
}

fn read_poses(path: &str) -> Result<Vec<[f32; 3]>, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{path}: {e}"))?;
    text.lines()
        .filter(|l| !l.trim().is_empty())
        .enumerate()
        .map(|(n, line)| {
            let v: Vec<f32> = line
                .split(',')
                .map(|t| t.trim().parse::<f32>())
                .collect::<Result<_, _>>()
                .map_err(|e| format!("{path}: line {}: {e}", n + 1))?;
            match v[..] {
                [x, y, h] => Ok([x, y, h]),
                _ => Err(format!("{path}: line {}: expected x,y,heading", n + 1)),
            }
        })
        .collect()
}

fn lidar(args: &[String]) -> Result<(), String> {
    let map = option(args, "--map").ok_or("lidar: --map is required")?;
    let factor: f32 = parse(args, "--factor", 1.0)?;
    let poses = read_poses(option(args, "--poses").ok_or("lidar: --poses is required")?)?;
    let caster_name = option(args, "--caster").unwrap_or("grid");
    let rounds: usize = parse(args, "--rounds", 5)?;
    let frame = MapFrame {
        resolution_factor: factor,
        origin_at_zero: true,
        unknown_is_occupied: true,
    };
    let grid = load_ros_map(&PathBuf::from(map), &frame).map_err(|e| e.to_string())?;
    let beams = 512;
    let range_max = 25.0;
    let dirs = beam_directions(beams);
    let beam_dirs = dirs.clone();
    let mut scan = LaserScan::empty(beams, range_max);
    let build = Instant::now();
    let cast_all: Box<dyn Fn(&mut LaserScan) -> f64> = match caster_name {
        "grid" => {
            let caster = GridRayCaster::new(&grid);
            Box::new(move |scan: &mut LaserScan| {
                let mut sum = 0.0f64;
                for &pose in &poses {
                    caster.scan_into(pose, &dirs, range_max, &mut scan.ranges);
                    sum += scan.ranges.iter().map(|&r| f64::from(r)).sum::<f64>();
                }
                sum
            })
        }
        "rapier" => {
            let walls = StaticWalls::new(&grid);
            Box::new(move |scan: &mut LaserScan| {
                let mut sum = 0.0f64;
                for &pose in &poses {
                    let (s, c) = pose[2].sin_cos();
                    for (r, d) in scan.ranges.iter_mut().zip(&dirs) {
                        let dir = [c * d[0] - s * d[1], s * d[0] + c * d[1]];
                        *r = walls.cast_ray([pose[0], pose[1]], dir, range_max);
                    }
                    sum += scan.ranges.iter().map(|&r| f64::from(r)).sum::<f64>();
                }
                sum
            })
        }
        other => return Err(format!("--caster: `{other}` is not grid or rapier")),
    };
    let build_s = build.elapsed().as_secs_f64();
    let poses = read_poses(option(args, "--poses").unwrap_or_default())?;
    let scans = poses.len();
    let exit_as_max = mean_range_exit_as_max(&grid, &poses, &beam_dirs, range_max);
    let mut best = f64::INFINITY;
    let mut sum = 0.0;
    for _ in 0..rounds.max(1) {
        let t = Instant::now();
        sum = std::hint::black_box(cast_all(&mut scan));
        best = best.min(t.elapsed().as_secs_f64());
    }
    let rays = (scans * beams) as f64;
    println!(
        "{{\"bench\":\"lidar\",\"caster\":\"{caster_name}\",\"map\":\"{map}\",\"factor\":{factor},\"beams\":{beams},\"scans\":{scans},\"build_ms\":{:.1},\"us_per_scan\":{:.2},\"rays_per_s\":{:.0},\"mean_range_m\":{:.3},\"mean_range_exit_as_max_m\":{exit_as_max:.3}}}",
        build_s * 1e3,
        best / scans as f64 * 1e6,
        rays / best,
        sum / rays
    );
    Ok(())
}

/// The mean range of the grid caster's scans at `poses` under range_libc's rule for rays
/// that leave the map: they report the maximum range, where our caster (which treats the
/// outside as occupied) reports the distance to the map's edge.
fn mean_range_exit_as_max(
    grid: &nav_plan::grid::OccupancyGrid,
    poses: &[[f32; 3]],
    dirs: &[[f32; 2]],
    range_max: f32,
) -> f64 {
    let caster = GridRayCaster::new(grid);
    let mut ranges = vec![0.0; dirs.len()];
    let [ex, ey] = grid.extent();
    let [ox, oy] = grid.origin();
    // An end point within this distance of the edge is a hit on the outside.
    let edge = 1e-3 * grid.resolution();
    let mut sum = 0.0f64;
    for &pose in poses {
        caster.scan_into(pose, dirs, range_max, &mut ranges);
        let (s, c) = pose[2].sin_cos();
        for (&r, d) in ranges.iter().zip(dirs) {
            let x = pose[0] + r * (c * d[0] - s * d[1]) - ox;
            let y = pose[1] + r * (s * d[0] + c * d[1]) - oy;
            let left_map = x < edge || y < edge || x > ex - edge || y > ey - edge;
            sum += f64::from(if left_map { range_max } else { r });
        }
    }
    sum / (poses.len() * dirs.len()).max(1) as f64
}

/// The benchmark's training maps: indoor only, 15 pedestrians.
fn bench_config() -> EnvConfig {
    let mut cfg = EnvConfig::default();
    cfg.training_maps.indoor_ratio = 1.0;
    cfg.training_maps.pedestrians = [15, 15];
    cfg
}

fn corridor(cfg: &EnvConfig) -> Result<EnvSource, String> {
    let path = PathBuf::from("configs/scenarios/corridor.toml");
    let s = Scenario::load(&path, cfg).map_err(|e| e.to_string())?;
    Ok(EnvSource::Scenario(std::sync::Arc::new(s)))
}

fn random_action(rng: &mut ChaCha8Rng) -> [f32; 2] {
    [rng.random_range(0.0..0.5), rng.random_range(-0.64..0.64)]
}

fn env_step(args: &[String]) -> Result<(), String> {
    let steps: usize = parse(args, "--steps", 20_000)?;
    let seed: u64 = parse(args, "--seed", 0)?;
    let cfg = bench_config();
    for (name, source) in [
        ("training-indoor-50m-15ped", EnvSource::TrainingMaps),
        ("corridor", corridor(&cfg)?),
    ] {
        let mut env = NavEnv::new(cfg.clone(), source).map_err(|e| e.to_string())?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut episode = 0u64;
        let mut reset_time = 0.0f64;
        let cpu0 = process_cpu_seconds();
        let t0 = Instant::now();
        env.reset(seed).map_err(|e| e.to_string())?;
        reset_time += t0.elapsed().as_secs_f64();
        let (mut crashes, mut pedestrians) = (0usize, env.pedestrians().len());
        // Steps without a crash move the robot and cast a new scan; crash steps put it back
        // and reuse the last one. Their times are kept apart.
        let mut moving_time = 0.0f64;
        for _ in 0..steps {
            let t = Instant::now();
            let step = env
                .step(random_action(&mut rng))
                .map_err(|e| e.to_string())?;
            if !step.info.crashed {
                moving_time += t.elapsed().as_secs_f64();
            }
            crashes += usize::from(step.info.crashed);
            if step.terminated || step.truncated {
                episode += 1;
                let t = Instant::now();
                env.reset(seed.wrapping_add(episode))
                    .map_err(|e| e.to_string())?;
                reset_time += t.elapsed().as_secs_f64();
                pedestrians = pedestrians.max(env.pedestrians().len());
            }
        }
        let total = t0.elapsed().as_secs_f64();
        let cpu = match (cpu0, process_cpu_seconds()) {
            (Some(a), Some(b)) => {
                format!(",\"cpu_us_per_step\":{:.2}", (b - a) / steps as f64 * 1e6)
            }
            _ => String::new(),
        };
        println!(
            "{{\"bench\":\"env-step\",\"source\":\"{name}\",\"threads\":1,\"beams\":{},\"pedestrians\":{pedestrians},\"steps\":{steps},\"episodes_reset\":{episode},\"crashes\":{crashes},\"reset_share\":{:.3},\"us_per_step\":{:.2},\"steps_per_s\":{:.0},\"us_per_moving_step\":{:.2}{cpu}}}",
            cfg.lidar.beams,
            reset_time / total,
            total / steps as f64 * 1e6,
            steps as f64 / total,
            moving_time / (steps - crashes).max(1) as f64 * 1e6
        );
    }
    Ok(())
}

fn vec_env(args: &[String]) -> Result<(), String> {
    let threads: usize = parse(args, "--threads", 2)?;
    let worlds: usize = parse(args, "--worlds", 8)?;
    let steps: usize = parse(args, "--steps", 2000)?;
    let spin_us: u64 = parse(args, "--spin-us", VecEnv::DEFAULT_SPIN.as_micros() as u64)?;
    let spin = std::time::Duration::from_micros(spin_us);
    let cfg = bench_config();
    let source = match option(args, "--source").unwrap_or("corridor") {
        "corridor" => corridor(&cfg)?,
        "training" => EnvSource::TrainingMaps,
        other => return Err(format!("--source: `{other}` is not corridor or training")),
    };
    // The two envs take turns in blocks of `block` steps, so that a change in the
    // machine's load hits both alike.
    let block = 100.min(steps.max(1));
    let mut runs = Vec::new();
    for n in [1, threads] {
        let mut venv =
            VecEnv::with_spin(&cfg, &source, worlds, 0, n, spin).map_err(|e| e.to_string())?;
        venv.reset().map_err(|e| e.to_string())?;
        runs.push((venv, ChaCha8Rng::seed_from_u64(1), 0.0_f64, 0.0_f64));
    }
    for _ in 0..steps.div_ceil(block) {
        for (venv, rng, wall, cpu) in &mut runs {
            let cpu_before = process_cpu_seconds();
            let t = Instant::now();
            for _ in 0..block {
                let actions: Vec<[f32; 2]> = (0..worlds).map(|_| random_action(rng)).collect();
                venv.step(&actions).map_err(|e| e.to_string())?;
            }
            *wall += t.elapsed().as_secs_f64();
            if let (Some(before), Some(after)) = (cpu_before, process_cpu_seconds()) {
                *cpu += after - before;
            }
        }
    }
    let total = (steps.div_ceil(block) * block * worlds) as f64;
    let rates: Vec<f64> = runs.iter().map(|r| total / r.2).collect();
    let cpu_per_step: Vec<f64> = match process_cpu_seconds() {
        Some(_) => runs.iter().map(|r| r.3 / total * 1e6).collect(),
        None => Vec::new(),
    };
    let cpu = match cpu_per_step[..] {
        [one, many] => {
            format!(",\"cpu_us_per_step_1_thread\":{one:.1},\"cpu_us_per_step\":{many:.1}")
        }
        _ => String::new(),
    };
    println!(
        "{{\"bench\":\"vec-env\",\"worlds\":{worlds},\"threads\":{threads},\"spin_us\":{spin_us},\"steps_per_s_1_thread\":{:.0},\"steps_per_s\":{:.0},\"speedup\":{:.2}{cpu}}}",
        rates[0],
        rates[1],
        rates[1] / rates[0]
    );
    Ok(())
}

/// CPU time of this process so far (all threads, user and system), from `/proc/self/stat`;
/// `None` where that file is missing. The resolution is one clock tick (10 ms).
fn process_cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // Fields after the parenthesised command name; utime and stime are fields 14 and 15.
    let rest = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = rest.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}
