//! Properties that hold for every scan: scale invariance, rotation equivariance, bounds,
//! finite output for any `f32` input, and success for every input the documentation allows.

use ec_metrics::{
    EcConfig, Neighbourhood, ScanView, Topology, features_from_points, features_from_scan,
    metrics_per_beam,
};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// Odd neighbourhood sizes 1..=9.
fn neighbourhood() -> impl Strategy<Value = Neighbourhood> {
    (0_usize..5).prop_map(|half| Neighbourhood::new(2 * half + 1).unwrap())
}

/// Ranges of a full-turn scan with 9..=120 beams, between 0.1 and 10.
fn ranges() -> impl Strategy<Value = Vec<f32>> {
    prop::collection::vec(0.1_f32..10.0, 9..120)
}

fn per_beam(scan: &ScanView<'_>, neighbourhood: Neighbourhood) -> (Vec<f32>, Vec<f32>) {
    let beams = scan.ranges.len();
    let (mut rates, mut entropies) = (vec![0.0; beams], vec![0.0; beams]);
    metrics_per_beam(scan, neighbourhood, &mut rates, &mut entropies).unwrap();
    (rates, entropies)
}

fn near(a: f32, b: f32) -> bool {
    (a - b).abs() <= 1e-4 * a.abs().max(b.abs()) + 1e-6
}

proptest! {
    // A fixed seed: the same cases on every run, so a test run is reproducible.
    #![proptest_config(ProptestConfig { rng_seed: RngSeed::Fixed(0), ..ProptestConfig::default() })]

    #[test]
    fn scaling_all_ranges_changes_nothing(
        ranges in ranges(),
        neighbourhood in neighbourhood(),
        scale in 0.1_f32..10.0,
        partial in any::<bool>(),
    ) {
        let scaled: Vec<f32> = ranges.iter().map(|r| r * scale).collect();
        let step = if partial { 0.01 } else { core::f32::consts::TAU / ranges.len() as f32 };
        // range_max stays far above every range, so no return turns invalid.
        let view = |ranges| ScanView { ranges, angle_min: 0.3, angle_increment: step, range_max: 1000.0 };
        let (v, h) = per_beam(&view(&ranges), neighbourhood);
        let (v_scaled, h_scaled) = per_beam(&view(&scaled), neighbourhood);
        for beam in 0..ranges.len() {
            prop_assert!(near(v[beam], v_scaled[beam]), "v_{}: {} vs {}", beam, v[beam], v_scaled[beam]);
            prop_assert!(near(h[beam], h_scaled[beam]), "h_{}: {} vs {}", beam, h[beam], h_scaled[beam]);
        }
    }

    #[test]
    fn scaling_points_changes_nothing(
        ranges in ranges(),
        scale in 0.01_f32..100.0,
    ) {
        let points: Vec<[f32; 3]> = ranges
            .iter()
            .enumerate()
            .map(|(j, &r)| [r * (j as f32).cos(), r * (j as f32).sin(), 0.1 * r])
            .collect();
        let scaled: Vec<[f32; 3]> = points.iter().map(|p| p.map(|c| c * scale)).collect();
        let config = EcConfig::new(9, 7).unwrap();
        let (mut a, mut b) = ([0.0_f32; 18], [0.0_f32; 18]);
        features_from_points(&points, Topology::Closed, &config, &mut a).unwrap();
        features_from_points(&scaled, Topology::Closed, &config, &mut b).unwrap();
        for index in 0..18 {
            prop_assert!(near(a[index], b[index]), "feature {}: {} vs {}", index, a[index], b[index]);
        }
    }

    #[test]
    fn rotating_by_whole_beams_shifts_the_metrics(
        ranges in ranges(),
        neighbourhood in neighbourhood(),
        shift in 0_usize..1000,
    ) {
        let beams = ranges.len();
        let shift = shift % beams;
        let mut rotated = ranges.clone();
        rotated.rotate_right(shift);
        let (v, h) = per_beam(&ScanView::full_turn(&ranges, 25.0), neighbourhood);
        let (v_rot, h_rot) = per_beam(&ScanView::full_turn(&rotated, 25.0), neighbourhood);
        for beam in 0..beams {
            let moved = (beam + shift) % beams;
            prop_assert_eq!(v[beam], v_rot[moved], "v of beam {}", beam);
            prop_assert_eq!(h[beam], h_rot[moved], "h of beam {}", beam);
        }
    }

    #[test]
    fn metrics_stay_within_their_bounds(
        ranges in prop::collection::vec(prop_oneof![0.001_f32..30.0, Just(f32::NAN), Just(0.0)], 9..120),
        neighbourhood in neighbourhood(),
        partial in any::<bool>(),
    ) {
        let step = if partial { -0.02 } else { core::f32::consts::TAU / ranges.len() as f32 };
        let scan = ScanView { ranges: &ranges, angle_min: 0.0, angle_increment: step, range_max: 25.0 };
        let (v, h) = per_beam(&scan, neighbourhood);
        for beam in 0..ranges.len() {
            let size = neighbourhood.size() as f32;
            prop_assert!(v[beam] >= 0.0 && v[beam].is_finite(), "v_{} = {}", beam, v[beam]);
            prop_assert!(h[beam] >= 0.0 && h[beam] <= size.log2() + 1e-6, "h_{} = {}", beam, h[beam]);
        }
    }

    #[test]
    fn any_f32_input_gives_finite_features_or_an_error(
        ranges in prop_oneof![
            prop::collection::vec(any::<f32>(), 1..80),
            prop::collection::vec(-1e3_f32..1e3, 1..80),
        ],
        range_max in prop_oneof![any::<f32>(), 0.01_f32..100.0],
        angle_min in prop_oneof![any::<f32>(), -10.0_f32..10.0],
        angle_increment in prop_oneof![any::<f32>(), -1.0_f32..1.0],
        directions in 1_usize..12,
        half_width in 0_usize..5,
    ) {
        let config = EcConfig::new(directions, 2 * half_width + 1).unwrap();
        let size = 2 * half_width + 1;
        let scan = ScanView { ranges: &ranges, angle_min, angle_increment, range_max };
        let mut out = vec![0.0_f32; config.feature_len()];
        // Exactly the documented refusals: bad scan fields, or a scan too short for the
        // directions or the neighbourhood. Any range value, NaN included, is accepted.
        let scan_valid = range_max.is_finite()
            && range_max > 0.0
            && angle_min.is_finite()
            && angle_increment.is_finite()
            && angle_increment != 0.0
            && directions <= ranges.len()
            && size <= ranges.len();
        let result = features_from_scan(&scan, &config, &mut out);
        prop_assert_eq!(result.is_ok(), scan_valid, "{:?}", result);
        if result.is_ok() {
            prop_assert!(out.iter().all(|x| x.is_finite()), "{:?}", out);
        }
        let points: Vec<[f32; 2]> = ranges.chunks(2).map(|c| [c[0], *c.last().unwrap()]).collect();
        // Finite points that fit must succeed; a non-finite point may be refused.
        let points_valid = points.iter().flatten().all(|c| c.is_finite())
            && directions <= points.len()
            && size <= points.len();
        let result = features_from_points(&points, Topology::Open, &config, &mut out);
        if points_valid {
            prop_assert!(result.is_ok(), "{:?}", result);
        }
        if result.is_ok() {
            prop_assert!(out.iter().all(|x| x.is_finite()), "{:?}", out);
        }
    }

    #[test]
    fn any_valid_range_max_gives_finite_features(
        ranges in prop::collection::vec(any::<f32>(), 9..80),
        range_max in prop_oneof![1e-30_f32..1e30, Just(f32::MAX), Just(f32::MIN_POSITIVE)],
    ) {
        let scan = ScanView::full_turn(&ranges, range_max);
        let config = EcConfig::new(9, 7).unwrap();
        let mut out = [0.0_f32; 18];
        features_from_scan(&scan, &config, &mut out).unwrap();
        prop_assert!(out.iter().all(|x| x.is_finite()), "{:?}", out);
    }
}
