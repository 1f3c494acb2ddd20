use super::*;

/// An axis-aligned wall segment: `x = c` for `y` in `[lo, hi]` (vertical) or `y = c` for `x`
/// in `[lo, hi]` (horizontal).
#[derive(Clone, Copy)]
enum Wall {
    Vertical { x: f32, lo: f32, hi: f32 },
    Horizontal { y: f32, lo: f32, hi: f32 },
}

const BEAMS: usize = 512;
const RANGE_MAX: f32 = 25.0;

/// Exact ranges of a 512-beam, 360-degree scan from `pose` against `walls`.
fn scan(walls: &[Wall], pose: [f32; 3], out: &mut Vec<f32>) {
    out.clear();
    let inc = 2.0 * PI / BEAMS as f32;
    for i in 0..BEAMS {
        let a = pose[2] - PI + i as f32 * inc;
        let (dx, dy) = (a.cos(), a.sin());
        let mut best = RANGE_MAX;
        for wall in walls {
            let t = match *wall {
                Wall::Vertical { x, lo, hi } if dx.abs() > 1e-9 => {
                    let t = (x - pose[0]) / dx;
                    let y = pose[1] + t * dy;
                    (t > 0.0 && (lo..=hi).contains(&y)).then_some(t)
                }
                Wall::Horizontal { y, lo, hi } if dy.abs() > 1e-9 => {
                    let t = (y - pose[1]) / dy;
                    let x = pose[0] + t * dx;
                    (t > 0.0 && (lo..=hi).contains(&x)).then_some(t)
                }
                _ => None,
            };
            if let Some(t) = t {
                best = best.min(t);
            }
        }
        out.push(best);
    }
}

/// Smallest distance from `(x, y)` to any wall.
fn wall_distance(walls: &[Wall], x: f32, y: f32) -> f32 {
    walls
        .iter()
        .map(|wall| match *wall {
            Wall::Vertical { x: wx, lo, hi } => (x - wx).hypot(y - y.clamp(lo, hi)),
            Wall::Horizontal { y: wy, lo, hi } => (y - wy).hypot(x - x.clamp(lo, hi)),
        })
        .fold(f32::INFINITY, f32::min)
}

fn square_room(side: f32) -> Vec<Wall> {
    vec![
        Wall::Vertical {
            x: 0.0,
            lo: 0.0,
            hi: side,
        },
        Wall::Vertical {
            x: side,
            lo: 0.0,
            hi: side,
        },
        Wall::Horizontal {
            y: 0.0,
            lo: 0.0,
            hi: side,
        },
        Wall::Horizontal {
            y: side,
            lo: 0.0,
            hi: side,
        },
    ]
}

/// Result of driving DWA with exact unicycle steps.
struct Drive {
    reached_at: Option<usize>,
    min_wall_distance: f32,
    final_pose: [f32; 3],
}

/// Drives DWA from `start` towards `goal` for at most `steps` control periods; the run stops
/// when the centre comes within `goal_radius` of the goal.
fn drive(walls: &[Wall], start: [f32; 3], goal: [f32; 2], steps: usize) -> Drive {
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    let dt = dwa.config().dt;
    let (mut pose, mut v, mut w) = (start, 0.0f32, 0.0f32);
    let mut ranges = Vec::new();
    let mut min_wall_distance = wall_distance(walls, pose[0], pose[1]);
    for step in 0..steps {
        let (gx, gy) = (goal[0] - pose[0], goal[1] - pose[1]);
        let goal_distance = gx.hypot(gy);
        if goal_distance < 0.5 {
            return Drive {
                reached_at: Some(step),
                min_wall_distance,
                final_pose: pose,
            };
        }
        scan(walls, pose, &mut ranges);
        let input = DwaInput {
            scan: ScanView {
                ranges: &ranges,
                angle_min: -PI,
                angle_increment: 2.0 * PI / BEAMS as f32,
                range_max: RANGE_MAX,
            },
            goal_distance,
            goal_angle: wrap_angle(gy.atan2(gx) - pose[2]),
            v,
            w,
        };
        let choice = dwa.choose(&input);
        (v, w) = (choice.v, choice.w);
        pose = if w.abs() < 1e-6 {
            [
                pose[0] + v * dt * pose[2].cos(),
                pose[1] + v * dt * pose[2].sin(),
                pose[2],
            ]
        } else {
            let th = pose[2] + w * dt;
            let r = v / w;
            [
                pose[0] + r * (th.sin() - pose[2].sin()),
                pose[1] - r * (th.cos() - pose[2].cos()),
                th,
            ]
        };
        min_wall_distance = min_wall_distance.min(wall_distance(walls, pose[0], pose[1]));
    }
    Drive {
        reached_at: None,
        min_wall_distance,
        final_pose: pose,
    }
}

#[test]
fn reaches_a_goal_in_an_empty_room_without_touching_the_walls() {
    let walls = square_room(10.0);
    let out = drive(&walls, [2.0, 2.0, 0.0], [8.0, 7.0], 300);
    // 7.8 m at 0.5 m/s is 78 periods in a straight line; allow the turns.
    let reached = out.reached_at.expect("goal not reached");
    assert!(reached < 150, "took {reached} steps");
    assert!(out.min_wall_distance > DwaConfig::default().radius_m);
}

#[test]
fn reaches_a_goal_behind_its_back() {
    let walls = square_room(10.0);
    let out = drive(&walls, [7.0, 5.0, 0.0], [2.0, 5.0], 300);
    assert!(out.reached_at.is_some());
    assert!(out.min_wall_distance > DwaConfig::default().radius_m);
}

#[test]
fn never_drives_into_a_wall_between_it_and_the_goal() {
    let walls = [Wall::Vertical {
        x: 3.0,
        lo: -50.0,
        hi: 50.0,
    }];
    let out = drive(&walls, [0.0, 0.0, 0.0], [6.0, 0.0], 200);
    assert!(out.reached_at.is_none());
    assert!(
        out.min_wall_distance > DwaConfig::default().radius_m,
        "came within {} m of the wall",
        out.min_wall_distance
    );
    assert!(out.final_pose[0] < 3.0);
}

#[test]
fn slows_or_turns_when_a_wall_is_close_ahead() {
    let walls = [Wall::Vertical {
        x: 1.3,
        lo: -50.0,
        hi: 50.0,
    }];
    let mut ranges = Vec::new();
    scan(&walls, [0.0, 0.0, 0.0], &mut ranges);
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    let choice = dwa.choose(&DwaInput {
        scan: ScanView {
            ranges: &ranges,
            angle_min: -PI,
            angle_increment: 2.0 * PI / BEAMS as f32,
            range_max: RANGE_MAX,
        },
        goal_distance: 5.0,
        goal_angle: 0.0,
        v: 0.5,
        w: 0.0,
    });
    // Straight on at full speed reaches x = 0.85 within the horizon: 0.45 m from the wall,
    // inside the 0.81 m disc. The chosen arc must keep its gap.
    assert!(!choice.fallback);
    assert!(choice.clearance_m >= 0.0);
    assert!(choice.v < 0.5 || choice.w.abs() > 0.0, "{choice:?}");
}

#[test]
fn empty_scan_drives_straight_at_the_goal_at_full_speed() {
    let ranges = vec![RANGE_MAX; BEAMS];
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    let choice = dwa.choose(&DwaInput {
        scan: ScanView {
            ranges: &ranges,
            angle_min: -PI,
            angle_increment: 0.0123,
            range_max: RANGE_MAX,
        },
        goal_distance: 10.0,
        goal_angle: 0.0,
        v: 0.0,
        w: 0.0,
    });
    assert_eq!((choice.v, choice.w), (0.5, 0.0));
}

#[test]
fn acceleration_limit_narrows_the_window() {
    let config = DwaConfig {
        accel_v: 0.5,
        accel_w: 1.0,
        ..DwaConfig::default()
    };
    let ranges = vec![RANGE_MAX; BEAMS];
    let mut dwa = Dwa::new(config).unwrap();
    let choice = dwa.choose(&DwaInput {
        scan: ScanView {
            ranges: &ranges,
            angle_min: -PI,
            angle_increment: 0.0123,
            range_max: RANGE_MAX,
        },
        goal_distance: 10.0,
        goal_angle: 2.0,
        v: 0.0,
        w: 0.0,
    });
    assert!(choice.v <= 0.1 + 1e-6, "{choice:?}");
    assert!((choice.w - 0.2).abs() < 1e-6, "{choice:?}");
}

#[test]
fn non_finite_inputs_give_finite_commands() {
    let mut ranges = vec![RANGE_MAX; BEAMS];
    ranges[3] = f32::NAN;
    ranges[4] = f32::NEG_INFINITY;
    ranges[5] = 0.9;
    let mut dwa = Dwa::new(DwaConfig::default()).unwrap();
    let choice = dwa.choose(&DwaInput {
        scan: ScanView {
            ranges: &ranges,
            angle_min: -PI,
            angle_increment: 0.0123,
            range_max: RANGE_MAX,
        },
        goal_distance: f32::NAN,
        goal_angle: f32::INFINITY,
        v: f32::NAN,
        w: 0.1,
    });
    assert!(choice.v.is_finite() && choice.w.is_finite() && choice.clearance_m.is_finite());
}

#[test]
fn config_rejects_unknown_keys_and_bad_values() {
    let err = toml::from_str::<DwaConfig>("v_max = 0.5\nspeed = 1.0\n").unwrap_err();
    assert!(err.to_string().contains("speed"), "{err}");
    let partial: DwaConfig = toml::from_str("radius_m = 0.5\n").unwrap();
    assert_eq!(partial.radius_m, 0.5);
    assert_eq!(partial.v_samples, 11);
    let err = Dwa::new(DwaConfig {
        horizon_s: -1.0,
        ..DwaConfig::default()
    })
    .unwrap_err();
    assert_eq!(err.field, "horizon_s");
    let err = Dwa::new(DwaConfig {
        w_samples: 0,
        ..DwaConfig::default()
    })
    .unwrap_err();
    assert_eq!(err.field, "w_samples");
    assert!(err.to_string().contains("w_samples"));
}

#[test]
fn range_bound_search_finds_the_minimum_over_all_points() {
    // Points of a scan-like cloud sorted by range, poses around the robot, and starting minima
    // from none to tight: the bounded search must give exactly the full search's minimum.
    let mut points: Vec<[f32; 3]> = (0..300)
        .map(|i| {
            let a = i as f32 * 0.021;
            let r = 0.4 + 3.5 * ((i * 7919) % 300) as f32 / 300.0;
            [r, r * a.cos(), r * a.sin()]
        })
        .collect();
    points.sort_unstable_by(|a, b| a[0].total_cmp(&b[0]));
    let ranges: Vec<f32> = points.iter().map(|p| p[0]).collect();
    let xs: Vec<f32> = points.iter().map(|p| p[1]).collect();
    let ys: Vec<f32> = points.iter().map(|p| p[2]).collect();
    let mut pruned = 0;
    for k in 0..40 {
        let (x, y) = (0.05 * k as f32 - 1.0, 0.8 - 0.04 * k as f32);
        let full = min_squared_distance(&xs, &ys, x, y);
        for best in [f32::INFINITY, 4.0, full * 1.01, full, full * 0.5] {
            let pose = [x, y, x.hypot(y)];
            let bounded = min_squared_distance_below(&ranges, &xs, &ys, pose, best);
            assert_eq!(
                bounded.to_bits(),
                best.min(full).to_bits(),
                "pose {k}, best {best}"
            );
            let lower = ranges[ranges.len() - BOUND_BLOCK] - pose[2] - BOUND_SLACK_M;
            pruned += usize::from(lower > 0.0 && lower * lower > best.min(full));
        }
    }
    assert!(pruned > 0, "the bound never stopped a search");
}
