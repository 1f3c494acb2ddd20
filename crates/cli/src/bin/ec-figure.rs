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
//! rates and entropies. Every input is checked before any work, and the two files are written
//! only once both are complete.

use bench::dwa::DwaConfig;
use bench::dwa_controller::DwaFactory;
use bench::ec_figure::{EcNumbers, EcScene, ec_scene_svg};
use bench::figure::svg_to_png;
use bench::navsim::NavScenario;
use bench::protocol::Protocol;
use bench::runner::{ControllerFactory, EvalEnv};
use bench::scenario::TestScenario;
use clap::{ArgGroup, Parser};
use ec_metrics::{EcConfig, ScanView};
use fileio::write_atomic;
use nav_plan::grid::OccupancyGrid;
use nav_sim::config::EnvConfig;
use nav_sim::footprint::Footprint;
use nav_sim::lidar::MAX_BEAMS;
use nav_sim::lidar::{Disc, LaserScan, add_discs, beam_directions};
use nav_sim::scenario::{MAX_HEADING_RAD, MAX_SCENARIO_PEDESTRIANS};
use std::error::Error;
use std::fmt::Write as _;
use std::io::{BufRead, BufReader, Read, Write};
use std::ops::RangeInclusive;
use std::path::{Path, PathBuf};

type Result<T> = std::result::Result<T, Box<dyn Error + Send + Sync>>;

/// The longest line of a scan file that is read, in bytes: room for [`MAX_BEAMS`]
/// numbers of up to 63 characters, each with its separator.
const MAX_SCAN_LINE_BYTES: usize = 64 * MAX_BEAMS;

/// The half-widths `--view` may give, metres: the drawing shows at least 1 m around the
/// robot.
const VIEW_M: RangeInclusive<f32> = 1.0..=1000.0;

/// Draw the paper's Fig. 6 for a scene: the scene with chosen directions numbered, their
/// variation rate and entropy as bars, and all 36 of each around the robot.
///
/// Exit status: 0 when the SVG and the PNG are written; 1 on an error (one line on stderr,
/// nothing written); 2 when the command line does not parse.
#[derive(Debug, Parser)]
#[command(version, group(ArgGroup::new("place").args(["step", "pose"])))]
struct Args {
    /// A scenario file: the scene after --step steps of DWA along the route, or at --pose.
    #[arg(
        long,
        conflicts_with = "scan",
        required_unless_present = "scan",
        requires = "place"
    )]
    scenario: Option<PathBuf>,
    /// Steps of DWA along the A* route from the scenario's start (seeded episode).
    #[arg(long, conflicts_with_all = ["pose", "scan"])]
    step: Option<u32>,
    /// Episode seed for --step.
    #[arg(long, default_value_t = 0, conflicts_with_all = ["pose", "scan"])]
    seed: u64,
    /// The robot's pose `x,y,heading` (metres, radians) for a noise-free scan: finite, on the
    /// map and out of its walls, the heading within two turns either way.
    #[arg(
        long,
        value_name = "X,Y,HEADING",
        value_parser = pose,
        allow_hyphen_values = true,
        conflicts_with = "scan"
    )]
    pose: Option<[f32; 3]>,
    /// Pedestrians placed by hand with --pose: `x,y;x,y;...`, finite, on the map and out of
    /// its walls, at most 1000.
    #[arg(
        long,
        value_name = "X,Y;...",
        value_delimiter = ';',
        value_parser = numbers::<2>,
        allow_hyphen_values = true,
        requires = "pose",
        conflicts_with_all = ["step", "scan"]
    )]
    pedestrians: Vec<[f32; 2]>,
    /// A file of scans: one full-turn scan per line from -pi, comma or space separated, at
    /// most 8192 beams; NaN and infinity are no return.
    #[arg(long)]
    scan: Option<PathBuf>,
    /// Which scan of --scan to draw (0-based, blank lines skipped).
    #[arg(long, default_value_t = 0, conflicts_with = "scenario")]
    line: usize,
    /// The sensor's maximum range for --scan, metres (finite, above 0).
    #[arg(
        long,
        default_value_t = 25.0,
        value_parser = positive_metres,
        conflicts_with = "scenario"
    )]
    range_max: f32,
    /// The directions (of 36, 0 at -pi, each once) to number and draw as bars.
    #[arg(long, value_delimiter = ',', default_values_t = [9, 14, 18, 22, 27])]
    directions: Vec<usize>,
    /// Half-width of the drawn scene around the robot, metres, from 1 to 1000.
    #[arg(
        long = "view",
        default_value_t = 6.0,
        value_parser = view_metres,
        allow_hyphen_values = true
    )]
    view_m: f32,
    /// The SVG to write, ending in .svg (the PNG is written beside it, ending in .png).
    #[arg(long, default_value = "out/ec/figure.svg")]
    out: PathBuf,
    /// The figure's title (default: what the scene is), without control characters.
    #[arg(long, value_parser = title)]
    title: Option<String>,
}

/// `N` finite numbers separated by commas.
fn numbers<const N: usize>(text: &str) -> std::result::Result<[f32; N], String> {
    let values: Vec<f32> = text
        .split(',')
        .map(|v| match v.trim().parse::<f32>() {
            Ok(x) if x.is_finite() => Ok(x),
            Ok(_) => Err(format!("{} is not a finite number", v.trim())),
            Err(e) => Err(format!("{}: {e}", v.trim())),
        })
        .collect::<std::result::Result<_, _>>()?;
    values
        .try_into()
        .map_err(|_| format!("expected {N} numbers separated by commas"))
}

/// A pose `x,y,heading`: finite, the heading within [`MAX_HEADING_RAD`] either way.
fn pose(text: &str) -> std::result::Result<[f32; 3], String> {
    let pose = numbers::<3>(text)?;
    if pose[2].abs() > MAX_HEADING_RAD {
        return Err(format!(
            "heading {} rad is beyond two turns (+-{MAX_HEADING_RAD} rad)",
            pose[2]
        ));
    }
    Ok(pose)
}

/// A finite length above 0, in metres.
fn positive_metres(text: &str) -> std::result::Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(v) => Err(format!("{v} m is not a finite length above 0")),
        Err(e) => Err(e.to_string()),
    }
}

/// A half-width of the drawing within [`VIEW_M`], in metres.
fn view_metres(text: &str) -> std::result::Result<f32, String> {
    match text.trim().parse::<f32>() {
        Ok(v) if VIEW_M.contains(&v) => Ok(v),
        Ok(v) => Err(format!(
            "{v} m is outside the valid range [{}, {}] m",
            VIEW_M.start(),
            VIEW_M.end()
        )),
        Err(e) => Err(e.to_string()),
    }
}

/// A title that can be written as SVG text: no control characters.
fn title(text: &str) -> std::result::Result<String, String> {
    if text.chars().any(char::is_control) {
        return Err("contains a control character".into());
    }
    Ok(text.to_string())
}

/// What the figure draws, owned.
struct Scene {
    walls: Vec<nav_sim::walls::WallBox>,
    pose: [f32; 3],
    footprint: Footprint,
    pedestrians: Vec<([f32; 2], f32)>,
    scan: LaserScan,
    title: String,
    /// Where the scene comes from, as errors about it name it.
    source: String,
}

/// Checks the options that clap cannot check alone, before any work (the output path is
/// checked once the inputs are read and drawn, see [`check_out`]).
fn check_args(args: &Args) -> Result<()> {
    if args.pedestrians.len() > MAX_SCENARIO_PEDESTRIANS {
        return Err(format!(
            "--pedestrians: {} pedestrians, more than the limit of {MAX_SCENARIO_PEDESTRIANS}",
            args.pedestrians.len()
        )
        .into());
    }
    check_directions(&args.directions, EcConfig::paper().directions())
}

/// Every chosen direction exists and is chosen once.
fn check_directions(chosen: &[usize], directions: usize) -> Result<()> {
    for (k, &d) in chosen.iter().enumerate() {
        if d >= directions {
            return Err(format!(
                "--directions: direction {d} does not exist: there are {directions}, counted from 0"
            )
            .into());
        }
        if chosen[..k].contains(&d) {
            return Err(format!("--directions: direction {d} is given more than once").into());
        }
    }
    Ok(())
}

/// The SVG ends in `.svg`, neither it nor its PNG is a folder, and every folder above them
/// that exists is a folder.
fn check_out(out: &Path) -> Result<()> {
    if out.extension().is_none_or(|e| e != "svg") {
        return Err(format!(
            "--out {}: give a file ending in .svg (its PNG is written beside it)",
            out.display()
        )
        .into());
    }
    for file in [out.to_path_buf(), out.with_extension("png")] {
        if file.is_dir() {
            return Err(format!(
                "--out {}: {} is a folder, not a file",
                out.display(),
                file.display()
            )
            .into());
        }
    }
    let folders = out
        .ancestors()
        .skip(1)
        .filter(|a| !a.as_os_str().is_empty());
    for folder in folders {
        if folder.is_dir() {
            break;
        }
        if folder.exists() {
            return Err(format!(
                "--out {}: {} is a file, not a folder",
                out.display(),
                folder.display()
            )
            .into());
        }
    }
    Ok(())
}

/// Checks that `point`, given with `flag`, lies on the map of `scenario` and not in a wall.
fn check_on_map(grid: &OccupancyGrid, scenario: &Path, flag: &str, point: [f32; 2]) -> Result<()> {
    let (lo, size) = (grid.origin(), grid.extent());
    let hi = [lo[0] + size[0], lo[1] + size[1]];
    let [x, y] = point;
    if !((lo[0]..hi[0]).contains(&x) && (lo[1]..hi[1]).contains(&y)) {
        return Err(format!(
            "{flag} ({x}, {y}) is outside the map's extent [{:.2}, {:.2}] x [{:.2}, {:.2}] m of {}",
            lo[0],
            hi[0],
            lo[1],
            hi[1],
            scenario.display()
        )
        .into());
    }
    if grid.occupied_at(x, y) {
        return Err(format!(
            "{flag} ({x}, {y}) is inside a wall of the map of {}",
            scenario.display()
        )
        .into());
    }
    Ok(())
}

/// The scene of the scenario `file`: at `--pose` with a noise-free scan, or after `--step`
/// steps of DWA.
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
    let source = file.display().to_string();
    if let Some(pose) = args.pose {
        let world = &scenario.scenario().world;
        check_on_map(&world.grid, file, "--pose", [pose[0], pose[1]])?;
        for &p in &args.pedestrians {
            check_on_map(&world.grid, file, "--pedestrians", p)?;
        }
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
            title: format!("{source} at ({}, {}, {})", pose[0], pose[1], pose[2]),
            source,
        });
    }
    let steps = args.step.ok_or("give --step N or --pose X,Y,HEADING")?;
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
            "{source} after {steps} steps of DWA along the route (seed {})",
            args.seed
        ),
        source,
    })
}

/// Scan `index` of `file` (blank lines skipped) and its line number, counted from 1; every
/// line read up to it is at most [`MAX_SCAN_LINE_BYTES`] long.
fn scan_line(file: &Path, index: usize) -> Result<(String, usize)> {
    let name = file.display();
    let opened = std::fs::File::open(file).map_err(|e| format!("{name}: {e}"))?;
    let mut reader = BufReader::new(opened);
    let mut bytes = Vec::new();
    let mut scans = 0;
    let mut number = 0;
    loop {
        number += 1;
        bytes.clear();
        let read = reader
            .by_ref()
            .take(MAX_SCAN_LINE_BYTES as u64 + 1)
            .read_until(b'\n', &mut bytes)
            .map_err(|e| format!("{name}:{number}: {e}"))?;
        if read == 0 {
            return Err(format!(
                "{name}: no scan {index}: its {} lines hold {scans} scans, counted from 0 (blank lines skipped)",
                number - 1
            )
            .into());
        }
        let line = bytes.strip_suffix(b"\n").unwrap_or(&bytes);
        if line.len() > MAX_SCAN_LINE_BYTES {
            return Err(format!(
                "{name}:{number}: line longer than {MAX_SCAN_LINE_BYTES} bytes: a scan has at most {MAX_BEAMS} beams"
            )
            .into());
        }
        let line =
            std::str::from_utf8(line).map_err(|e| format!("{name}:{number}: not text: {e}"))?;
        if line.trim().is_empty() {
            continue;
        }
        if scans == index {
            return Ok((line.to_string(), number));
        }
        scans += 1;
    }
}

/// At most 40 characters of `text`, for an error message.
fn shortened(text: &str) -> String {
    match text.char_indices().nth(40) {
        Some((end, _)) => format!("{}...", &text[..end]),
        None => text.to_string(),
    }
}

/// The scene of scan `--line` of the scan file `file`: the scan alone, without a map.
fn file_scene(args: &Args, file: &Path) -> Result<Scene> {
    let (line, number) = scan_line(file, args.line)?;
    let source = format!("{}:{number}: scan {}", file.display(), args.line);
    let fields = || {
        line.split(|c: char| c == ',' || c.is_whitespace())
            .filter(|v| !v.is_empty())
    };
    let beams = fields().count();
    if beams > MAX_BEAMS {
        return Err(format!("{source}: {beams} beams, more than the limit of {MAX_BEAMS}").into());
    }
    let ranges: Vec<f32> = fields()
        .enumerate()
        .map(|(beam, v)| {
            v.parse::<f32>()
                .map_err(|e| format!("{source}: {e} (beam {beam}: `{}`)", shortened(v)))
        })
        .collect::<std::result::Result<_, _>>()?;
    // As a ROS driver sends them: NaN and infinity mean no return; a negative range is wrong.
    if let Some(beam) = ranges.iter().position(|&r| r < 0.0) {
        return Err(format!("{source}, beam {beam}: range {} is negative", ranges[beam]).into());
    }
    let mut scan = LaserScan::empty(ranges.len(), args.range_max);
    scan.ranges = ranges;
    Ok(Scene {
        walls: Vec::new(),
        pose: [0.0; 3],
        footprint: Footprint::default(),
        pedestrians: Vec::new(),
        scan,
        title: format!("{}, scan {} (line {number})", file.display(), args.line),
        source,
    })
}

fn main() -> std::process::ExitCode {
    match run(&Args::parse()) {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            // A closed stderr must not turn the error into a panic.
            let _ = writeln!(std::io::stderr(), "ec-figure: {e}");
            std::process::ExitCode::FAILURE
        }
    }
}

/// Writes `svg` to `out` and `png` beside it; when the PNG cannot be written, the SVG is
/// removed again, so that no figure is left without its PNG.
fn write_figure(out: &Path, png_path: &Path, svg: &str, png: &[u8]) -> Result<()> {
    write_atomic(out, svg.as_bytes())?;
    if let Err(e) = write_atomic(png_path, png) {
        let _ = std::fs::remove_file(out);
        return Err(e.into());
    }
    Ok(())
}

/// The table printed after the figure: the pose, then each direction's angle, variation
/// rate, entropy and number in the figure (blank when not numbered).
fn numbers_table(pose: [f32; 3], numbers: &EcNumbers, chosen: &[usize]) -> String {
    let mut table = format!("pose {pose:?}\ndirection,angle_deg,variation_rate,entropy,number\n");
    for d in 0..numbers.variation.len() {
        let number = chosen
            .iter()
            .position(|&c| c == d)
            .map_or(String::new(), |k| (k + 1).to_string());
        let _ = writeln!(
            table,
            "{d},{:.1},{:.4},{:.4},{number}",
            numbers.angles[d].to_degrees(),
            numbers.variation[d],
            numbers.entropy[d]
        );
    }
    table
}

fn run(args: &Args) -> Result<()> {
    check_args(args)?;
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
        .map_err(|e| format!("{}: {e}", scene.source))?;
    // Every error of the inputs (the scan's for the metrics too) is told before one of the
    // output path, which is checked before the PNG is made and anything is written.
    check_out(&args.out)?;
    let png = svg_to_png(&svg).map_err(|e| format!("{}: {e}", scene.source))?;
    let png_path = args.out.with_extension("png");
    write_figure(&args.out, &png_path, &svg, &png)?;
    std::io::stdout()
        .lock()
        .write_all(numbers_table(scene.pose, &numbers, &args.directions).as_bytes())
        .map_err(|e| format!("printing the numbers: {e}"))?;
    let _ = writeln!(
        std::io::stderr(),
        "wrote {} and {}",
        args.out.display(),
        png_path.display()
    );
    Ok(())
}
