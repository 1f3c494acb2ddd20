//! The LiDAR against analytic geometry.

use nav_plan::grid::OccupancyGrid;
use nav_sim::collision::StaticWalls;
use nav_sim::lidar::{Disc, GridRayCaster, LaserScan, add_discs, add_noise, beam_directions};
use rand::SeedableRng;

/// A 10 x 10 m room (0.1 m cells) with walls one cell thick: free inside [0.1, 9.9]^2.
fn room() -> OccupancyGrid {
    let mut g = OccupancyGrid::new_free(100, 100, 0.1, [0.0, 0.0]).unwrap();
    for i in 0..100 {
        for (x, y) in [(i, 0), (i, 99), (0, i), (99, i)] {
            g.set_occupied(x, y, true);
        }
    }
    g
}

#[test]
fn square_room_ranges_match_geometry() {
    let grid = room();
    let caster = GridRayCaster::new(&grid);
    let walls = StaticWalls::new(&grid);
    let dirs = beam_directions(512);
    let mut scan = LaserScan::empty(512, 25.0);
    let pose = [3.0, 4.0, 0.3];
    caster.scan_into(pose, &dirs, 25.0, &mut scan.ranges);
    for (i, &r) in scan.ranges.iter().enumerate() {
        let a = pose[2] + scan.angle(i);
        let (c, s) = (a.cos(), a.sin());
        // Distance to the inner faces x = 0.1, x = 9.9, y = 0.1, y = 9.9.
        let tx = if c > 1e-9 {
            (9.9 - 3.0) / c
        } else if c < -1e-9 {
            (0.1 - 3.0) / c
        } else {
            f32::INFINITY
        };
        let ty = if s > 1e-9 {
            (9.9 - 4.0) / s
        } else if s < -1e-9 {
            (0.1 - 4.0) / s
        } else {
            f32::INFINITY
        };
        let expect = tx.min(ty);
        assert!((r - expect).abs() < 2e-3, "beam {i}: {r} vs {expect}");
        let rapier = walls.cast_ray([pose[0], pose[1]], [c, s], 25.0);
        assert!(
            (r - rapier).abs() < 2e-3,
            "beam {i}: grid {r} vs rapier {rapier}"
        );
    }
    // Short range limit, and a start inside a wall.
    assert_eq!(caster.cast([3.0, 4.0], [1.0, 0.0], 2.0), 2.0);
    assert_eq!(caster.cast([0.05, 4.0], [1.0, 0.0], 25.0), 0.0);
}

#[test]
fn disc_is_seen_only_within_its_angular_interval() {
    let mut ranges = vec![25.0; 512];
    let pose = [0.0, 0.0, 0.0];
    let disc = Disc {
        center: [5.0, 0.0],
        radius: 1.0,
    };
    add_discs(pose, -std::f32::consts::PI, &[disc], &mut ranges);
    let scan = LaserScan::empty(512, 25.0);
    let half = (1.0f32 / 5.0).asin();
    for (i, &r) in ranges.iter().enumerate() {
        let a = scan.angle(i);
        if a.abs() < half - 1e-4 {
            // Ray-circle intersection: t = d cos a - sqrt(r^2 - d^2 sin^2 a).
            let expect = 5.0 * a.cos() - (1.0 - 25.0 * a.sin().powi(2)).sqrt();
            assert!((r - expect).abs() < 1e-4, "beam {i}: {r} vs {expect}");
        } else if a.abs() > half + 1e-4 {
            assert_eq!(r, 25.0, "beam {i} at {a} should miss");
        }
    }
    assert!(
        (ranges[256] - 4.0).abs() < 1e-5,
        "straight ahead: {}",
        ranges[256]
    );
}

#[test]
fn noise_touches_only_hits_and_stays_in_range() {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut ranges = vec![1.0, 25.0, 0.001, 24.99];
    add_noise(&mut ranges, 0.05, 25.0, &mut rng);
    assert_ne!(ranges[0], 1.0);
    assert_eq!(ranges[1], 25.0);
    assert!(ranges.iter().all(|&r| (0.0..=25.0).contains(&r)));
}
