//! ec-figure: the paper's Fig. 6 for any scene, the EC metrics of chosen directions drawn
//! beside the scene.
//!
//! ```sh
//! # a scenario after N steps of DWA along the A* route (seeded episode)
//! cargo run --release --bin ec-figure -- --scenario configs/scenarios/corridor.toml \
//!     --step 40 --seed 0 --directions 9,14,18,22,27 --out out/ec/corridor.svg
//! # a scenario at a pose, with pedestrians placed by hand (noise-free scan)
//! cargo run --release --bin ec-figure -- --scenario configs/scenarios/corridor.toml \
//!     --pose 14,23.4,0 --pedestrians 16,24.2 --directions 9,14,18,22,27 --out out/ec/a.svg
//! # a scan from a file: one full-turn scan per line, comma or space separated, from -pi
//! cargo run --release --bin ec-figure -- --scan scans.txt --line 3 \
//!     --range-max 25 --directions 9,14,18,22,27 --out out/ec/scan.svg
//! ```
//!
//! Writes the SVG, a PNG beside it (text is left out of PNGs) and prints the 36 variation
//! rates and entropies.

use bench::dwa::DwaConfig;
use bench::dwa_controller::DwaFactory;
use bench::ec_figure::{EcScene, ec_scene_svg};
use bench::figure::svg_to_png;
use bench::navsim::NavScenario;
use bench::protocol::Protocol;
use bench::runner::{ControllerFactory, EvalEnv};
use bench::scenario::TestScenario;
use clap::Parser;
use ec_metrics::{EcConfig, ScanView};
use fileio::write_atomic;
use nav_sim::config::EnvConfig;
use nav_sim::footprint::Footprint;
use nav_sim::lidar::{Disc, LaserScan, add_discs, beam_directions};
use std::error::Error;
use std::path::{Path, PathBuf};

type Result<T> = std::result::Result<T, Box<dyn Error + Send + Sync>>;

/// Draw the paper's Fig. 6 for a scene: the scene with chosen directions numbered, their
/// variation rate and entropy as bars, and all 36 of each around the robot.
#[derive(Debug, Parser)]
#[command(version)]
struct Args {
    /// A scenario file: the scene after --step steps of DWA along the route, or at --pose.
    #[arg(long, conflicts_with = "scan", required_unless_present = "scan")]
    scenario: Option<PathBuf>,
    /// Steps of DWA along the A* route from the scenario's start (seeded episode).
    #[arg(long, conflicts_with = "pose")]
    step: Option<u32>,
    /// Episode seed for --step.
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// The robot's pose `x,y,heading` (metres, radians) for a noise-free scan.
    #[arg(long, value_parser = numbers::<3>, allow_hyphen_values = true)]
    pose: Option<[f32; 3]>,
    /// Pedestrians placed by hand with --pose: `x,y;x,y;...`.
    #[arg(long, value_delimiter = ';', value_parser = numbers::<2>, allow_hyphen_values = true)]
    pedestrians: Vec<[f32; 2]>,
    /// A file of scans: one full-turn scan per line from -pi, comma or space separated.
    #[arg(long)]
    scan: Option<PathBuf>,
    /// Which scan of --scan to draw (0-based, blank lines skipped).
    #[arg(long, default_value_t = 0)]
    line: usize,
    /// The sensor's maximum range for --scan, metres.
    #[arg(long, default_value_t = 25.0)]
    range_max: f32,
    /// The directions (of 36, 0 at -pi) to number and draw as bars.
    #[arg(long, value_delimiter = ',', default_values_t = [9, 14, 18, 22, 27])]
    directions: Vec<usize>,
    /// Half-width of the drawn scene around the robot, metres.
    #[arg(long = "view", default_value_t = 6.0)]
    view_m: f32,
    /// The SVG to write (a PNG is written beside it).
    #[arg(long, default_value = "out/ec/figure.svg")]
    out: PathBuf,
    /// The figure's title (default: what the scene is).
    #[arg(long)]
    title: Option<String>,
}

/// `N` numbers separated by commas.
fn numbers<const N: usize>(text: &str) -> std::result::Result<[f32; N], String> {
    let values: Vec<f32> = text
        .split(',')
        .map(|v| v.trim().parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| format!("{text}: {e}"))?;
    values
        .try_into()
        .map_err(|_| format!("{text}: expected {N} numbers separated by commas"))
}

/// What the figure draws, owned.
struct Scene {
    walls: Vec<nav_sim::walls::WallBox>,
    pose: [f32; 3],
    footprint: Footprint,
    pedestrians: Vec<([f32; 2], f32)>,
    scan: LaserScan,
    title: String,
}

fn scenario_scene(args: &Args, file: &Path) -> Result<Scene> {
    let mut config = EnvConfig::default();
    if args.pose.is_some() {
        // A pose given by hand is drawn with a noise-free scan.
        config.lidar.noise_sigma_max = 0.0;
    }
    let scenario = NavScenario::load(file, config.clone())?;
    let walls = scenario.layout().walls.to_vec();
    let footprint = config.footprint;
    let radius = config.crowd.radius;
    if let Some(pose) = args.pose {
        let world = &scenario.scenario().world;
        let beams = config.lidar.beams;
        let mut scan = LaserScan::empty(beams, config.lidar.range_max);
        world.caster.scan_into(
            pose,
            &beam_directions(beams),
            scan.range_max,
            &mut scan.ranges,
        );
        let discs: Vec<Disc> = args
            .pedestrians
            .iter()
            .map(|&center| Disc { center, radius })
            .collect();
        add_discs(pose, scan.angle_min, &discs, &mut scan.ranges);
        return Ok(Scene {
            walls,
            pose,
            footprint,
            pedestrians: args.pedestrians.iter().map(|&c| (c, radius)).collect(),
            scan,
            title: format!(
                "{} at ({}, {}, {})",
                file.display(),
                pose[0],
                pose[1],
                pose[2]
            ),
        });
    }
    let steps = args
        .step
        .ok_or("give --step N or --pose x,y,heading with --scenario")?;
    let mut env = scenario.make_env(Protocol::Paper)?;
    env.reset(args.seed)?;
    let factory = DwaFactory::following_routes(DwaConfig::default(), 1.5)?;
    let mut controller = ControllerFactory::<nav_sim::env::Observation>::make(&factory);
    controller.reset(args.seed, env.route().as_ref());
    for _ in 0..steps {
        let action = controller.act(env.observation(), env.robot_pose())?;
        if env.step(action)?.done {
            break;
        }
    }
    Ok(Scene {
        walls,
        pose: env.robot_pose(),
        footprint,
        pedestrians: env
            .env()
            .pedestrians()
            .iter()
            .map(|p| (p.position, p.radius))
            .collect(),
        scan: env.observation().scan.clone(),
        title: format!(
            "{} after {steps} steps of DWA along the route (seed {})",
            file.display(),
            args.seed
        ),
    })
}

fn file_scene(args: &Args, file: &Path) -> Result<Scene> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    let line = text
        .lines()
        .filter(|l| !l.trim().is_empty())
        .nth(args.line)
        .ok_or_else(|| {
            format!(
                "{}: no scan {} (blank lines skipped)",
                file.display(),
                args.line
            )
        })?;
    let ranges: Vec<f32> = line
        .split(|c: char| c == ',' || c.is_whitespace())
        .filter(|v| !v.is_empty())
        .map(|v| v.parse::<f32>())
        .collect::<std::result::Result<_, _>>()
        .map_err(|e| format!("{}: scan {}: {e}", file.display(), args.line))?;
    // As a ROS driver sends them: NaN and infinity mean no return; a negative range is wrong.
    if let Some(beam) = ranges.iter().position(|&r| r < 0.0) {
        return Err(format!(
            "{}: scan {}, beam {beam}: range {} is negative",
            file.display(),
            args.line,
            ranges[beam]
        )
        .into());
    }
    let mut scan = LaserScan::empty(ranges.len(), args.range_max);
    scan.ranges = ranges;
    Ok(Scene {
        walls: Vec::new(),
        pose: [0.0; 3],
        footprint: Footprint::default(),
        pedestrians: Vec::new(),
        scan,
        title: format!("{}, scan {}", file.display(), args.line),
    })
}

fn main() -> std::process::ExitCode {
    match run(&Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("ec-figure: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

fn run(args: &Args) -> Result<()> {
    let scene = if let Some(file) = &args.scenario {
        scenario_scene(args, file)?
    } else if let Some(file) = &args.scan {
        file_scene(args, file)?
    } else {
        return Err("give either --scenario FILE or --scan FILE".into());
    };
    let title = args.title.clone().unwrap_or_else(|| scene.title.clone());
    let svg_scene = EcScene {
        title: &title,
        walls: &scene.walls,
        pose: scene.pose,
        footprint: scene.footprint,
        pedestrians: &scene.pedestrians,
        scan: ScanView {
            ranges: &scene.scan.ranges,
            angle_min: scene.scan.angle_min,
            angle_increment: scene.scan.angle_increment,
            range_max: scene.scan.range_max,
        },
        chosen: &args.directions,
        view_m: args.view_m,
    };
    let (svg, numbers) = ec_scene_svg(&svg_scene, &EcConfig::paper())
        .map_err(|e| format!("{}: {e}", scene.title))?;
    write_atomic(&args.out, svg.as_bytes())?;
    let png = args.out.with_extension("png");
    write_atomic(&png, &svg_to_png(&svg)?)?;
    println!("pose {:?}", scene.pose);
    println!("direction,angle_deg,variation_rate,entropy,number");
    for d in 0..numbers.variation.len() {
        let number = args
            .directions
            .iter()
            .position(|&c| c == d)
            .map_or(String::new(), |k| (k + 1).to_string());
        println!(
            "{d},{:.1},{:.4},{:.4},{number}",
            numbers.angles[d].to_degrees(),
            numbers.variation[d],
            numbers.entropy[d]
        );
    }
    eprintln!("wrote {} and {}", args.out.display(), png.display());
    Ok(())
}
