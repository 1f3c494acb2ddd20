//! Properties of the temporal features for every scan pair: turning by whole beams in a
//! static world changes nothing, and any `f32` input gives bounded, finite features or one
//! of the documented refusals.

use ec_metrics::{EcConfig, EgoMotion, ScanView, TemporalConfig, temporal_features};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

/// The temporal features of a scan pair and the predicted ranges, or the refusal.
fn run(
    previous: &[f32],
    current: &ScanView<'_>,
    motion: &EgoMotion,
    config: &TemporalConfig,
) -> Result<(Vec<f32>, Vec<f32>), ec_metrics::EcError> {
    let mut predicted = vec![0.0; current.ranges.len()];
    let mut out = vec![0.0; config.feature_len()];
    temporal_features(previous, current, motion, config, &mut predicted, &mut out)?;
    Ok((out, predicted))
}

proptest! {
    // A fixed seed: the same cases on every run, so a test run is reproducible.
    #![proptest_config(ProptestConfig { rng_seed: RngSeed::Fixed(0), ..ProptestConfig::default() })]

    #[test]
    fn turning_by_whole_beams_in_a_static_world_changes_nothing(
        previous in prop::collection::vec(
            prop_oneof![4 => 0.1_f32..10.0, 1 => Just(f32::NAN)],
            9..120,
        ),
        shift in 0_usize..1000,
        half_width in 0_usize..4,
        partial in any::<bool>(),
    ) {
        let beams = previous.len();
        let shift = shift % beams;
        // Turning left by `shift` beams: what was on beam j + shift is now on beam j.
        let mut ranges = previous.clone();
        ranges.rotate_left(shift);
        if partial {
            // A partial field of view loses the beams that turn out of it and sees new ones.
            ranges[beams - shift..].fill(3.0);
        }
        let angle_increment = if partial { 0.01 } else { core::f32::consts::TAU / beams as f32 };
        let scan = ScanView { ranges: &ranges, angle_min: -0.3, angle_increment, range_max: 25.0 };
        let dtheta = shift as f32 * angle_increment;
        let turn = EgoMotion { dtheta, ..EgoMotion::stationary(0.1) };
        let windows = EcConfig::new(9, 2 * half_width + 1).unwrap();
        let config = TemporalConfig::new(windows, 5.0, 0.1).unwrap();
        let (out, _) = run(&previous, &scan, &turn, &config).unwrap();
        prop_assert!(out[..9].iter().all(|&rate| rate < 1e-4), "motion rates {:?}", &out[..9]);
        prop_assert!(out[9..].iter().all(|&share| share == 0.0), "moving shares {:?}", &out[9..]);
    }

    #[test]
    fn any_f32_input_gives_bounded_features_or_an_error(
        previous in prop_oneof![
            prop::collection::vec(any::<f32>(), 1..80),
            prop::collection::vec(-1e3_f32..1e3, 1..80),
        ],
        current in prop_oneof![
            prop::collection::vec(any::<f32>(), 1..80),
            prop::collection::vec(-1e3_f32..1e3, 1..80),
        ],
        same_length in prop::bool::weighted(0.8),
        range_max in prop_oneof![any::<f32>(), 0.01_f32..100.0],
        angle_min in prop_oneof![any::<f32>(), -10.0_f32..10.0],
        angle_increment in prop_oneof![any::<f32>(), -1.0_f32..1.0],
        motion in prop::array::uniform4(prop_oneof![any::<f32>(), -10.0_f32..10.0]),
        directions in 1_usize..12,
        half_width in 0_usize..5,
        max_speed in prop_oneof![Just(f32::MAX), 1e-6_f32..100.0],
    ) {
        let previous: Vec<f32> = if same_length {
            previous.iter().copied().cycle().take(current.len()).collect()
        } else {
            previous
        };
        let [dx, dy, dtheta, dt] = motion;
        let motion = EgoMotion { dx, dy, dtheta, dt };
        let size = 2 * half_width + 1;
        let windows = EcConfig::new(directions, size).unwrap();
        let config = TemporalConfig::new(windows, max_speed, 0.1).unwrap();
        let scan = ScanView { ranges: &current, angle_min, angle_increment, range_max };
        // Exactly the documented refusals; any range value, NaN included, is accepted.
        let valid = range_max.is_finite()
            && range_max > 0.0
            && angle_min.is_finite()
            && angle_increment.is_finite()
            && angle_increment != 0.0
            && previous.len() == current.len()
            && [dx, dy, dtheta].iter().all(|value| value.is_finite())
            && dt.is_finite()
            && dt > 0.0
            && directions <= current.len()
            && size <= current.len();
        let result = run(&previous, &scan, &motion, &config);
        prop_assert_eq!(result.is_ok(), valid, "{:?}", result);
        if let Ok((out, predicted)) = result {
            let (motion_rates, moving_shares) = out.split_at(directions);
            let bounded = |values: &[f32], high: f32| {
                values.iter().all(|&value| (0.0..=high).contains(&value))
            };
            prop_assert!(bounded(motion_rates, max_speed), "{:?}", motion_rates);
            prop_assert!(bounded(moving_shares, 1.0), "{:?}", moving_shares);
            let landed: Vec<f32> = predicted.iter().copied().filter(|r| r.is_finite()).collect();
            prop_assert!(bounded(&landed, range_max), "{:?}", predicted);
            prop_assert!(predicted.iter().all(|r| !r.is_nan()), "{:?}", predicted);
        }
    }
}
