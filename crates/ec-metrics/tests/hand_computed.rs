//! Cases small enough to work out by hand: the corner and the flat wall of Fig. 2, a
//! circular room and a single close obstacle.

use core::f32::consts::{FRAC_PI_4, SQRT_2, TAU};

use ec_metrics::{
    EcConfig, EcError, Neighbourhood, ScanView, Topology, beam_metrics, features_from_points,
    features_from_scan, metrics_per_beam, point_metrics,
};

/// Fig. 2 uses one pair of neighbours: |N_i| = 3.
fn one_pair() -> Neighbourhood {
    Neighbourhood::new(3).unwrap()
}

/// Three beams 45 degrees apart, centred on angle `angle_min + pi / 4`.
fn three_beams(ranges: &[f32; 3], angle_min: f32) -> ScanView<'_> {
    ScanView {
        ranges,
        angle_min,
        angle_increment: FRAC_PI_4,
        range_max: 10.0,
    }
}

fn close(got: f32, expected: f64, tolerance: f64) -> bool {
    (f64::from(got) - expected).abs() <= tolerance * expected.abs().max(1.0)
}

#[test]
fn flat_wall_has_zero_variation() {
    // Wall x = 1 seen at -45, 0 and 45 degrees: P = (1, -1), (1, 0), (1, 1), and the sum
    // (P_1 - P_0) + (P_1 - P_2) = (0, 1) + (0, -1) is the zero vector (Fig. 2b).
    let ranges = [SQRT_2, 1.0, SQRT_2];
    let scan = three_beams(&ranges, -FRAC_PI_4);
    assert_eq!(scan.topology(), Topology::Open);
    let metrics = beam_metrics(&scan, one_pair(), 1).unwrap();
    assert!(metrics.variation_rate < 1e-7, "{}", metrics.variation_rate);
    assert_eq!(metrics.neighbours, 3);
    // p = (sqrt 2, 1, sqrt 2) / (1 + 2 sqrt 2): h = 1.567353732921695.
    assert!(close(metrics.entropy, 1.567_353_732_921_695, 1e-6));

    let points = [[1.0_f32, -1.0], [1.0, 0.0], [1.0, 1.0]];
    let from_points = point_metrics(&points, Topology::Open, one_pair(), 1).unwrap();
    assert_eq!(from_points.variation, [0.0, 0.0]);
    assert!(close(from_points.entropy, 1.567_353_732_921_695, 1e-6));
}

#[test]
fn corner_points_into_the_corner() {
    // Walls x = 1 and y = 1 seen at 0, 45 and 90 degrees: P = (1, 0), (1, 1), (0, 1).
    // Sum (P_1 - P_0) + (P_1 - P_2) = (0, 1) + (1, 0) = (1, 1) (Fig. 2a); divided by
    // |N| ||P_1|| = 3 sqrt 2 it is (1, 1) / (3 sqrt 2), of norm 1 / 3.
    let ranges = [1.0, SQRT_2, 1.0];
    let scan = three_beams(&ranges, 0.0);
    let metrics = beam_metrics(&scan, one_pair(), 1).unwrap();
    let component = 1.0 / (3.0 * core::f64::consts::SQRT_2);
    assert!(
        close(metrics.variation[0], component, 1e-6),
        "{:?}",
        metrics.variation
    );
    assert!(
        close(metrics.variation[1], component, 1e-6),
        "{:?}",
        metrics.variation
    );
    assert!(close(metrics.variation_rate, 1.0 / 3.0, 1e-6));
    // p = (1, sqrt 2, 1) / (2 + sqrt 2): h = 1.5644465219770645.
    assert!(close(metrics.entropy, 1.564_446_521_977_064_5, 1e-6));

    let points = [[1.0_f32, 0.0], [1.0, 1.0], [0.0, 1.0]];
    let from_points = point_metrics(&points, Topology::Open, one_pair(), 1).unwrap();
    assert!(close(from_points.variation_rate, 1.0 / 3.0, 1e-6));
    assert!(close(from_points.variation[0], component, 1e-6));
}

#[test]
fn windows_are_cut_at_the_ends_of_a_partial_scan() {
    // Beam 0 of the corner has only beam 1 as neighbour: |N_0| = 2.
    // P_0 - P_1 = (1, 0) - (1, 1) = (0, -1): v_0 = 1 / (2 * 1) = 0.5.
    let ranges = [1.0, SQRT_2, 1.0];
    let metrics = beam_metrics(&three_beams(&ranges, 0.0), one_pair(), 0).unwrap();
    assert_eq!(metrics.neighbours, 2);
    assert!(close(metrics.variation_rate, 0.5, 1e-6));
    assert!(
        close(metrics.variation[1], -0.5, 1e-6),
        "{:?}",
        metrics.variation
    );
    assert!(metrics.entropy <= 1.0);
}

/// v_i of a circle: sum over m = +-1..k of (1 - cos(m delta)) / |N|, in the beam's frame.
fn circle_variation(half_width: usize, delta: f64) -> f64 {
    let sum: f64 = (1..=half_width)
        .map(|m| 2.0 * (1.0 - (m as f64 * delta).cos()))
        .sum();
    sum / (2 * half_width + 1) as f64
}

#[test]
fn circular_room_has_maximal_entropy_everywhere() {
    let ranges = [4.0_f32; 512];
    let scan = ScanView::full_turn(&ranges, 25.0);
    let mut features = [0.0_f32; 72];
    features_from_scan(&scan, &EcConfig::paper(), &mut features).unwrap();
    let delta = f64::from(TAU / 512.0);
    let expected_v = circle_variation(3, delta);
    for (direction, &v) in features[..36].iter().enumerate() {
        assert!(
            close(v, expected_v, 1e-5) && v > 0.0,
            "v_{direction} = {v}, expected {expected_v}"
        );
    }
    for (direction, &h) in features[36..].iter().enumerate() {
        assert!(
            (f64::from(h) - 7f64.log2()).abs() < 1e-6,
            "h_{direction} = {h}"
        );
    }
}

#[test]
fn a_single_close_obstacle_stands_out() {
    // A room of 10 m with one return at 1 m on beam 90 of 360 (direction 9 of 36).
    let mut ranges = [10.0_f32; 360];
    ranges[90] = 1.0;
    let scan = ScanView::full_turn(&ranges, 25.0);
    let mut features = [0.0_f32; 72];
    features_from_scan(&scan, &EcConfig::paper(), &mut features).unwrap();
    let delta = f64::from(TAU / 360.0);
    // In beam 90's frame every neighbour is 10 (cos, +-sin): the y parts cancel and
    // x = sum over 6 neighbours of (1 - 10 cos(m delta)).
    let x: f64 = (1..=3)
        .map(|m| 2.0 * (1.0 - 10.0 * (m as f64 * delta).cos()))
        .sum();
    assert!(
        close(features[9], x.abs() / 7.0, 1e-5),
        "v_9 = {}",
        features[9]
    );
    // p = (10, 10, 10, 1, 10, 10, 10) / 61: h = 2.6632670802966283.
    assert!(close(features[36 + 9], 2.663_267_080_296_628_3, 1e-5));
    // Directions 8 and 10 (beams 80 and 100) do not see the obstacle: a circle.
    for direction in [8, 10] {
        assert!(close(features[direction], circle_variation(3, delta), 1e-5));
        assert!((f64::from(features[36 + direction]) - 7f64.log2()).abs() < 1e-6);
        assert!(features[9] > 100.0 * features[direction]);
    }
}

#[test]
fn invalid_returns_read_as_range_max() {
    let mut ranges = [25.0_f32; 64];
    let mut with_invalid = ranges;
    for (beam, value) in [
        (3, f32::NAN),
        (10, f32::INFINITY),
        (20, 0.0),
        (30, -2.0),
        (40, 30.0),
    ] {
        with_invalid[beam] = value;
    }
    ranges[50] = 3.0;
    with_invalid[50] = 3.0;
    let config = EcConfig::new(64, 7).unwrap();
    let (mut expected, mut got) = ([0.0_f32; 128], [0.0_f32; 128]);
    features_from_scan(&ScanView::full_turn(&ranges, 25.0), &config, &mut expected).unwrap();
    features_from_scan(&ScanView::full_turn(&with_invalid, 25.0), &config, &mut got).unwrap();
    assert_eq!(expected, got);
}

#[test]
fn per_beam_metrics_agree_with_features_and_single_beams() {
    let ranges: Vec<f32> = (0..90).map(|j| 2.0 + (j as f32 * 0.37).sin()).collect();
    let scan = ScanView::full_turn(&ranges, 25.0);
    let neighbourhood = Neighbourhood::PAPER;
    let (mut rates, mut entropies) = (vec![0.0; 90], vec![0.0; 90]);
    metrics_per_beam(&scan, neighbourhood, &mut rates, &mut entropies).unwrap();
    let config = EcConfig::new(90, 7).unwrap();
    let mut features = vec![0.0; 180];
    features_from_scan(&scan, &config, &mut features).unwrap();
    assert_eq!(&features[..90], &rates[..]);
    assert_eq!(&features[90..], &entropies[..]);
    for beam in [0, 1, 44, 89] {
        let single = beam_metrics(&scan, neighbourhood, beam).unwrap();
        assert_eq!(single.variation_rate, rates[beam]);
        assert_eq!(single.entropy, entropies[beam]);
        assert_eq!(single.neighbours, 7);
        let norm = single.variation[0].hypot(single.variation[1]);
        assert!((norm - single.variation_rate).abs() <= 1e-6 * norm.max(1.0));
    }
}

#[test]
fn a_ring_of_points_matches_its_scan() {
    let ranges: Vec<f32> = (0..128)
        .map(|j| 3.0 + 0.5 * (j as f32 * 0.21).cos())
        .collect();
    let scan = ScanView::full_turn(&ranges, 25.0);
    let points: Vec<[f32; 3]> = ranges
        .iter()
        .enumerate()
        .map(|(j, &r)| {
            let angle = f64::from(scan.angle_increment) * j as f64;
            [
                (f64::from(r) * angle.cos()) as f32,
                (f64::from(r) * angle.sin()) as f32,
                0.0,
            ]
        })
        .collect();
    let config = EcConfig::paper();
    let (mut from_scan, mut from_points) = ([0.0_f32; 72], [0.0_f32; 72]);
    features_from_scan(&scan, &config, &mut from_scan).unwrap();
    features_from_points(&points, Topology::Closed, &config, &mut from_points).unwrap();
    for (index, (a, b)) in from_scan.iter().zip(&from_points).enumerate() {
        assert!(
            (a - b).abs() <= 1e-5 * a.abs() + 1e-6,
            "feature {index}: {a} vs {b}"
        );
    }
}

#[test]
fn impossible_inputs_are_errors_not_panics() {
    let ranges = [1.0_f32; 30];
    let scan = ScanView::full_turn(&ranges, 25.0);
    let mut out = [0.0_f32; 72];
    assert_eq!(
        features_from_scan(&scan, &EcConfig::paper(), &mut out),
        Err(EcError::TooManyDirections {
            directions: 36,
            beams: 30
        })
    );
    let config = EcConfig::new(10, 31).unwrap();
    assert_eq!(
        features_from_scan(&scan, &config, &mut out[..20]),
        Err(EcError::NeighbourhoodTooWide {
            size: 31,
            beams: 30
        })
    );
    let config = EcConfig::new(10, 7).unwrap();
    assert_eq!(
        features_from_scan(&scan, &config, &mut out),
        Err(EcError::BufferLength {
            buffer: "out",
            expected: 20,
            actual: 72
        })
    );
    let mut short = [0.0_f32; 29];
    let mut entropies = [0.0_f32; 30];
    assert_eq!(
        metrics_per_beam(&scan, Neighbourhood::PAPER, &mut short, &mut entropies),
        Err(EcError::BufferLength {
            buffer: "variation_rates",
            expected: 30,
            actual: 29
        })
    );
    assert_eq!(
        beam_metrics(&scan, Neighbourhood::PAPER, 30),
        Err(EcError::IndexOutOfRange {
            index: 30,
            beams: 30
        })
    );
    let bad = ScanView {
        range_max: 0.0,
        ..scan
    };
    assert_eq!(
        features_from_scan(&bad, &config, &mut out[..20]),
        Err(EcError::InvalidRangeMax { value: 0.0 })
    );
    let message = EcError::InvalidRangeMax { value: -1.0 }.to_string();
    assert!(
        message.contains("range_max") && message.contains("-1"),
        "{message}"
    );
}
