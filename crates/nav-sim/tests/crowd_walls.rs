//! Long runs: pedestrians never overlap a wall cell, in training maps and a narrow corridor,
//! and the same seed gives bit-identical trajectories.

use nav_plan::grid::OccupancyGrid;
use nav_plan::planner::{CoarsePlanner, PlannerConfig, disc_clear};
use nav_sim::crowd::{Crowd, CrowdConfig, RouteEnd};
use nav_sim::mapgen::{MapKind, TrainingMapConfig, generate};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;

/// A robot centre that drives back and forth between two points, to push pedestrians around.
fn shuttle(a: [f32; 2], b: [f32; 2], step: usize, period: usize) -> [f32; 2] {
    let phase = (step % (2 * period)) as f32 / period as f32;
    let t = if phase < 1.0 { phase } else { 2.0 - phase };
    [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
}

/// Steps the crowd, asserting after every step that every disc is clear of the walls;
/// returns the total distance walked.
fn run_checked(
    crowd: &mut Crowd,
    grid: &OccupancyGrid,
    planner: &CoarsePlanner,
    steps: usize,
    robot: impl Fn(usize) -> ([f32; 2], f32),
    rng: &mut ChaCha8Rng,
) -> f32 {
    let mut walked = 0.0;
    for step in 0..steps {
        let before: Vec<[f32; 2]> = crowd.pedestrians().iter().map(|p| p.position).collect();
        crowd.step(0.2, grid, planner, robot(step), rng);
        for (i, (ped, b)) in crowd.pedestrians().iter().zip(&before).enumerate() {
            assert!(
                disc_clear(grid, ped.position, ped.radius),
                "step {step}: pedestrian {i} at {:?} overlaps a wall",
                ped.position
            );
            walked += ((ped.position[0] - b[0]).powi(2) + (ped.position[1] - b[1]).powi(2)).sqrt();
        }
    }
    walked
}

#[test]
fn wandering_pedestrians_stay_out_of_walls_in_training_maps() {
    for (seed, indoor_ratio) in [(21, 1.0), (22, 0.0)] {
        let cfg = TrainingMapConfig {
            indoor_ratio,
            ..TrainingMapConfig::default()
        };
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let map = generate(&cfg, &mut rng).unwrap();
        assert_eq!(map.kind == MapKind::Indoor, indoor_ratio == 1.0);
        let planner = CoarsePlanner::new(&map.grid, &PlannerConfig::default());
        let crowd_cfg = CrowdConfig::default();
        let mut crowd = Crowd::wandering(
            &planner,
            15,
            &[(map.start, 4.0)],
            None,
            &crowd_cfg,
            &mut rng,
        )
        .unwrap();
        let (a, b) = (map.start, map.goal);
        let walked = run_checked(
            &mut crowd,
            &map.grid,
            &planner,
            3000,
            |s| (shuttle(a, b, s, 150), 0.5),
            &mut rng,
        );
        // 15 pedestrians at 0.3 m/s on average for 600 s would walk 2700 m: most must move.
        assert!(walked > 1000.0, "seed {seed}: only {walked} m walked");
    }
}

#[test]
fn pedestrians_pushing_through_a_narrow_corridor_stay_out_of_its_walls() {
    // A 12 x 2.2 m corridor (0.05 m cells) inside solid wall: the inflated coarse grid leaves a
    // lane two cells (0.5 m) wide, so the walkers crowd; a robot disc of radius 0.9 m shuttles
    // along the middle and pushes them hard against the walls (its push beats the walls').
    let (w, h) = (280, 80);
    let mut cells = vec![true; w * h];
    for iy in 18..62 {
        for ix in 20..260 {
            cells[iy * w + ix] = false;
        }
    }
    let grid = OccupancyGrid::from_cells(w, h, 0.05, [0.0, 0.0], cells).unwrap();
    let planner = CoarsePlanner::new(&grid, &PlannerConfig::default());
    let cfg = CrowdConfig {
        speed_range: [0.3, 0.6],
        ..CrowdConfig::default()
    };
    let routes: Vec<([f32; 2], [f32; 2])> = (0..6)
        .map(|k| {
            let x = 2.0 + k as f32 * 0.9;
            if k % 2 == 0 {
                ([x, 2.0], [12.0, 2.0])
            } else {
                ([x, 2.0], [2.0, 2.0])
            }
        })
        .collect();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    let mut crowd = Crowd::on_routes(&planner, &routes, &cfg, RouteEnd::Return, &mut rng).unwrap();
    let walked = run_checked(
        &mut crowd,
        &grid,
        &planner,
        3000,
        |s| (shuttle([1.6, 2.0], [12.4, 2.0], s, 200), 0.9),
        &mut rng,
    );
    assert!(walked > 100.0, "only {walked} m walked");
}

/// Every pedestrian position of a 500-step wandering run, as bits.
fn trajectory(seed: u64) -> Vec<[u32; 2]> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let map = generate(&TrainingMapConfig::default(), &mut rng).unwrap();
    let planner = CoarsePlanner::new(&map.grid, &PlannerConfig::default());
    let mut crowd = Crowd::wandering(
        &planner,
        map.pedestrians,
        &[(map.start, 4.0), (map.goal, 1.0)],
        None,
        &CrowdConfig::default(),
        &mut rng,
    )
    .unwrap();
    let mut out = Vec::new();
    for step in 0..500 {
        let robot = shuttle(map.start, map.goal, step, 100);
        crowd.step(0.2, &map.grid, &planner, (robot, 0.5), &mut rng);
        out.extend(
            crowd
                .pedestrians()
                .iter()
                .map(|p| [p.position[0].to_bits(), p.position[1].to_bits()]),
        );
    }
    out
}

#[test]
fn same_seed_gives_bit_identical_trajectories() {
    assert_eq!(trajectory(3), trajectory(3));
    assert_ne!(trajectory(3), trajectory(4));
}
