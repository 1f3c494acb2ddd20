//! Temporal features small enough to work out by hand: a still scene, pure ego motion in a
//! static world, a pedestrian walking towards the robot, objects that appear in or leave
//! empty space, and the refusals.

use core::f32::consts::{FRAC_PI_2, TAU};

use ec_metrics::{
    EcConfig, EcError, EgoMotion, ScanView, TemporalConfig, Topology, temporal_features,
};

/// The temporal features of `previous` and `current` and the predicted ranges left in the
/// scratch buffer.
fn features(
    previous: &[f32],
    current: &ScanView<'_>,
    motion: &EgoMotion,
    config: &TemporalConfig,
) -> (Vec<f32>, Vec<f32>) {
    let mut predicted = vec![0.0; current.ranges.len()];
    let mut out = vec![0.0; config.feature_len()];
    temporal_features(previous, current, motion, config, &mut predicted, &mut out).unwrap();
    (out, predicted)
}

/// A room that is not round: 2.5 to 3.5 m away, varying smoothly with the beam.
fn room(beams: usize) -> Vec<f32> {
    (0..beams)
        .map(|j| 3.0 + 0.5 * (j as f32 * TAU / beams as f32 * 3.0).sin())
        .collect()
}

#[test]
fn a_still_scene_shows_no_motion() {
    let ranges = room(512);
    let scan = ScanView::full_turn(&ranges, 25.0);
    let (out, predicted) = features(
        &ranges,
        &scan,
        &EgoMotion::stationary(0.2),
        &TemporalConfig::paper(),
    );
    assert!(out.iter().all(|&value| value == 0.0), "{out:?}");
    // Every point stays where it was.
    for (got, expected) in predicted.iter().zip(&ranges) {
        assert!((got - expected).abs() <= 1e-6, "{got} vs {expected}");
    }
}

#[test]
fn turning_by_whole_beams_is_compensated() {
    // The robot turns 10 beams to the left: what was on beam j + 10 is now on beam j.
    let previous = room(512);
    let mut ranges = previous.clone();
    ranges.rotate_left(10);
    let scan = ScanView::full_turn(&ranges, 25.0);
    let turn = EgoMotion {
        dtheta: 10.0 * scan.angle_increment,
        ..EgoMotion::stationary(0.2)
    };
    let config = TemporalConfig::paper();
    let (out, _) = features(&previous, &scan, &turn, &config);
    assert!(out.iter().all(|&value| value < 1e-5), "{out:?}");
    // Without the compensation the room's walls would seem to move.
    let (uncompensated, _) = features(&previous, &scan, &EgoMotion::stationary(0.2), &config);
    assert!(uncompensated[..36].iter().any(|&rate| rate > 0.5));
}

/// Beams of the partial scan of [`wall_ahead`]: one a degree from -90 to 90 degrees.
const WALL_BEAMS: usize = 181;

/// A partial scan of [`WALL_BEAMS`] beams.
fn half_turn(ranges: &[f32]) -> ScanView<'_> {
    ScanView {
        ranges,
        angle_min: -FRAC_PI_2,
        angle_increment: core::f32::consts::PI / (WALL_BEAMS - 1) as f32,
        range_max: 25.0,
    }
}

/// Ranges of [`half_turn`] facing a wall `distance` ahead; beams that miss it or meet it
/// beyond `range_max` read infinity.
fn wall_ahead(distance: f64) -> Vec<f32> {
    let view = half_turn(&[]);
    (0..WALL_BEAMS)
        .map(|j| {
            let angle = f64::from(view.angle_min) + j as f64 * f64::from(view.angle_increment);
            let range = distance / angle.cos();
            if range > 0.0 && range <= f64::from(view.range_max) {
                range as f32
            } else {
                f32::INFINITY
            }
        })
        .collect()
}

#[test]
fn driving_towards_a_wall_is_compensated() {
    // Facing a wall y = 5 (heading north) from (1, 2), the robot drives 0.2 m forward in
    // 0.2 s: the wall comes from 3 m to 2.8 m ahead, and reaches further to the sides.
    let previous = wall_ahead(3.0);
    let ranges = wall_ahead(2.8);
    let scan = half_turn(&ranges);
    assert_eq!(scan.topology(), Topology::Open);
    let motion = EgoMotion::between_poses([1.0, 2.0, FRAC_PI_2], [1.0, 2.2, FRAC_PI_2], 0.2);
    let config = TemporalConfig::new(EcConfig::new(18, 7).unwrap(), 5.0, 0.25).unwrap();
    let (out, _) = features(&previous, &scan, &motion, &config);
    let (motion_rates, moving_shares) = out.split_at(18);
    assert!(
        motion_rates.iter().all(|&rate| rate < 1e-3),
        "{motion_rates:?}"
    );
    assert!(moving_shares.iter().all(|&share| share == 0.0));
    // Taken as a robot standing still, the wall straight ahead (direction 9, beam 91 at
    // 1 degree) seems to come about 1 m/s closer.
    let (still, _) = features(&previous, &scan, &EgoMotion::stationary(0.2), &config);
    assert!((still[9] - 1.0).abs() < 1e-2, "{}", still[9]);
    assert_eq!(still[18 + 9], 0.0); // 0.2 m is below the 0.25 m threshold
}

/// A round room of 5 m with an object on beams `object` at `range` (360 beams).
fn room_with_object(object: core::ops::RangeInclusive<usize>, range: f32) -> Vec<f32> {
    let mut ranges = vec![5.0_f32; 360];
    ranges[object].fill(range);
    ranges
}

#[test]
fn a_pedestrian_walking_half_a_metre_in_a_fifth_of_a_second() {
    // Eleven beams (11 degrees) of a pedestrian on beam 90 (direction 9 of 36) come from
    // 3 m to 2.5 m in 0.2 s: 2.5 m/s towards the robot.
    let previous = room_with_object(85..=95, 3.0);
    let ranges = room_with_object(85..=95, 2.5);
    let scan = ScanView::full_turn(&ranges, 25.0);
    let config = TemporalConfig::paper();
    let (out, predicted) = features(&previous, &scan, &EgoMotion::stationary(0.2), &config);
    assert!((out[9] - 2.5).abs() < 1e-5, "m_9 = {}", out[9]);
    assert_eq!(out[36 + 9], 1.0);
    for direction in (0..36).filter(|&direction| direction != 9) {
        assert_eq!(out[direction], 0.0, "m_{direction}");
        assert_eq!(out[36 + direction], 0.0, "s_{direction}");
    }
    assert!((predicted[90] - 3.0).abs() < 1e-6);

    // The same while the robot turns 10 degrees to the left: the pedestrian is now seen
    // on beams 75..=85, around direction 8.
    let ranges = room_with_object(75..=85, 2.5);
    let scan = ScanView::full_turn(&ranges, 25.0);
    let turn = EgoMotion {
        dtheta: 10.0 * scan.angle_increment,
        ..EgoMotion::stationary(0.2)
    };
    let (out, _) = features(&previous, &scan, &turn, &config);
    assert!((out[8] - 2.5).abs() < 1e-5, "m_8 = {}", out[8]);
    assert_eq!(out[36 + 8], 1.0);
    assert!(
        out[..36]
            .iter()
            .enumerate()
            .all(|(d, &m)| d == 8 || m < 1e-5)
    );
}

#[test]
fn objects_appearing_in_and_leaving_empty_space_are_motion() {
    // No returns at all, then an object 2 m away on beams 85..=95: an invalid return
    // predicts range_max, so the change is 8 m, capped at 5 m/s.
    let empty = vec![f32::INFINITY; 360];
    let mut object = empty.clone();
    object[85..=95].fill(2.0);
    let config = TemporalConfig::paper();
    let motion = EgoMotion::stationary(0.2);
    let (out, _) = features(
        &empty,
        &ScanView::full_turn(&object, 10.0),
        &motion,
        &config,
    );
    assert_eq!((out[9], out[36 + 9]), (5.0, 1.0));
    // And back: the object's points predict 2 m where the scan now reads nothing.
    let (out, _) = features(
        &object,
        &ScanView::full_turn(&empty, 10.0),
        &motion,
        &config,
    );
    assert_eq!((out[9], out[36 + 9]), (5.0, 1.0));
    // Empty space that stays empty is no motion, whatever the robot does.
    let drive = EgoMotion {
        dx: 0.3,
        dy: -0.1,
        dtheta: 0.7,
        dt: 0.2,
    };
    let (out, _) = features(&empty, &ScanView::full_turn(&empty, 10.0), &drive, &config);
    assert!(out.iter().all(|&value| value == 0.0));
}

#[test]
fn beams_without_a_prediction_count_as_unchanged() {
    // Driving 1 m towards a round room's wall 2 m ahead, spread over few beams: the points
    // ahead spread apart and some beams get none.
    let previous = vec![2.0_f32; 16];
    let scan = ScanView::full_turn(&previous, 25.0);
    let forward = EgoMotion {
        dx: 1.0,
        ..EgoMotion::stationary(1.0)
    };
    let config = TemporalConfig::new(EcConfig::new(16, 1).unwrap(), 5.0, 0.25).unwrap();
    let (out, predicted) = features(&previous, &scan, &forward, &config);
    let empty: Vec<usize> = (0..16).filter(|&j| predicted[j].is_infinite()).collect();
    assert!(!empty.is_empty(), "{predicted:?}");
    for beam in empty {
        assert_eq!((out[beam], out[16 + beam]), (0.0, 0.0), "beam {beam}");
    }
}

#[test]
fn impossible_inputs_are_errors_not_panics() {
    let ranges = [4.0_f32; 64];
    let scan = ScanView::full_turn(&ranges, 25.0);
    let config = TemporalConfig::new(EcConfig::new(8, 7).unwrap(), 5.0, 0.25).unwrap();
    let mut predicted = [1.5_f32; 64];
    let mut out = [7.0_f32; 16];
    let still = EgoMotion::stationary(0.2);
    let mut run = |previous: &[f32], scan: &ScanView<'_>, motion: &EgoMotion| {
        temporal_features(previous, scan, motion, &config, &mut predicted, &mut out)
    };
    for dt in [0.0, -0.2, f32::NAN, f32::INFINITY] {
        let error = run(&ranges, &scan, &EgoMotion::stationary(dt)).unwrap_err();
        assert!(matches!(error, EcError::InvalidTimeStep { .. }), "dt {dt}");
    }
    let bad_dx = EgoMotion {
        dx: f32::NAN,
        ..still
    };
    assert!(matches!(
        run(&ranges, &scan, &bad_dx),
        Err(EcError::NonFiniteMotion {
            component: "dx",
            ..
        })
    ));
    let bad_turn = EgoMotion {
        dtheta: f32::NEG_INFINITY,
        ..still
    };
    assert_eq!(
        run(&ranges, &scan, &bad_turn),
        Err(EcError::NonFiniteMotion {
            component: "dtheta",
            value: f32::NEG_INFINITY
        })
    );
    assert_eq!(
        run(&ranges[..63], &scan, &still),
        Err(EcError::ScanLengthMismatch {
            previous: 63,
            current: 64
        })
    );
    let bad_scan = ScanView {
        range_max: 0.0,
        ..scan
    };
    assert_eq!(
        run(&ranges, &bad_scan, &still),
        Err(EcError::InvalidRangeMax { value: 0.0 })
    );
    // Nothing was written by the refusals above.
    assert_eq!((predicted, out), ([1.5; 64], [7.0; 16]));

    assert_eq!(
        temporal_features(
            &ranges,
            &scan,
            &still,
            &config,
            &mut predicted[..63],
            &mut out
        ),
        Err(EcError::BufferLength {
            buffer: "predicted",
            expected: 64,
            actual: 63
        })
    );
    assert_eq!(
        temporal_features(
            &ranges,
            &scan,
            &still,
            &config,
            &mut predicted,
            &mut out[..15]
        ),
        Err(EcError::BufferLength {
            buffer: "out",
            expected: 16,
            actual: 15
        })
    );
    let few = [4.0_f32; 7];
    let mut seven = [0.0_f32; 7];
    assert_eq!(
        temporal_features(
            &few,
            &ScanView::full_turn(&few, 25.0),
            &still,
            &config,
            &mut seven,
            &mut out
        ),
        Err(EcError::TooManyDirections {
            directions: 8,
            beams: 7
        })
    );
    let message = EcError::InvalidTimeStep { value: -0.2 }.to_string();
    assert!(
        message.contains("dt") && message.contains("-0.2"),
        "{message}"
    );
}
