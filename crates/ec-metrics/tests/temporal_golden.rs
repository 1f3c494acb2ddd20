//! Golden vectors of the temporal features: scan pairs of simulated scenes (static rooms
//! and walls while the robot moves and turns, pedestrians, invalid returns, open space,
//! partial fields of view in both turning directions) and the features that the
//! independent numpy reference (`scripts/ec_temporal_reference.py generate`) computed.

use ec_metrics::{EcConfig, EgoMotion, ScanView, TemporalConfig, Topology, temporal_features};

/// Relative tolerance of the motion rates.
const RELATIVE: f64 = 1e-5;
/// Absolute tolerance of the motion rates in m/s: the crate keeps predicted ranges as
/// `f32` (within 1e-6 m at 25 m), and the change is divided by dt (0.1 s at least here).
const ABSOLUTE_SPEED: f64 = 1e-5;
/// Absolute tolerance of the moving shares, which are ratios of small integers; the
/// reference draws its scenes again where a range change comes within 1e-4 m of the
/// threshold, so that both sides count the same beams.
const ABSOLUTE_SHARE: f64 = 1e-6;

/// One golden case read from the data file.
struct Case {
    line: usize,
    name: String,
    config: TemporalConfig,
    range_max: f32,
    angle_min: f32,
    angle_increment: f32,
    motion: EgoMotion,
    previous: Vec<f32>,
    current: Vec<f32>,
    expected: Vec<f64>,
}

fn field<T: std::str::FromStr>(fields: &[&str], index: usize, line: usize) -> T {
    fields[index].parse().unwrap_or_else(|_| {
        panic!(
            "temporal_golden.csv line {line}: field {} = {:?} does not parse",
            index + 1,
            fields[index]
        )
    })
}

/// Fields before the ranges: name, 11 settings and the beam count.
const HEAD: usize = 13;

fn cases() -> Vec<Case> {
    let text = include_str!("data/temporal_golden.csv");
    let mut cases = Vec::new();
    for (number, text_line) in text.lines().enumerate() {
        let line = number + 1;
        if text_line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = text_line.split(',').collect();
        let number = |index| field::<f32>(&fields, index, line);
        let directions: usize = field(&fields, 1, line);
        let beams: usize = field(&fields, 12, line);
        assert_eq!(
            fields.len(),
            HEAD + 2 * beams + 2 * directions,
            "temporal_golden.csv line {line}: field count"
        );
        let ec_config =
            EcConfig::new(directions, field(&fields, 2, line)).expect("golden settings are valid");
        let ranges = |start: usize| -> Vec<f32> {
            (start..start + beams)
                .map(|index| field(&fields, index, line))
                .collect()
        };
        cases.push(Case {
            line,
            name: fields[0].to_owned(),
            config: TemporalConfig::new(ec_config, number(3), number(4))
                .expect("golden settings are valid"),
            range_max: number(5),
            angle_min: number(6),
            angle_increment: number(7),
            motion: EgoMotion {
                dx: number(8),
                dy: number(9),
                dtheta: number(10),
                dt: number(11),
            },
            previous: ranges(HEAD),
            current: ranges(HEAD + beams),
            expected: (HEAD + 2 * beams..fields.len())
                .map(|index| field(&fields, index, line))
                .collect(),
        });
    }
    cases
}

#[test]
fn temporal_features_match_the_numpy_reference() {
    let cases = cases();
    assert!(cases.len() >= 30, "only {} golden cases", cases.len());
    let (mut partial, mut static_scenes) = (0, 0);
    let mut worst_speed = 0.0_f64;
    for case in &cases {
        let scan = ScanView {
            ranges: &case.current,
            angle_min: case.angle_min,
            angle_increment: case.angle_increment,
            range_max: case.range_max,
        };
        if scan.topology() == Topology::Open {
            partial += 1;
        }
        let mut predicted = vec![0.0_f32; case.current.len()];
        let mut out = vec![0.0_f32; case.config.feature_len()];
        temporal_features(
            &case.previous,
            &scan,
            &case.motion,
            &case.config,
            &mut predicted,
            &mut out,
        )
        .unwrap();
        let directions = case.config.ec_config().directions();
        for (index, (&got, &expected)) in out.iter().zip(&case.expected).enumerate() {
            let error = (f64::from(got) - expected).abs();
            let tolerance = if index < directions {
                worst_speed = worst_speed.max(error);
                RELATIVE * expected.abs() + ABSOLUTE_SPEED
            } else {
                ABSOLUTE_SHARE
            };
            assert!(
                error <= tolerance,
                "temporal_golden.csv line {} ({}): feature {index} is {got}, reference {expected}",
                case.line,
                case.name
            );
        }
        // Nothing moves in these scenes but the robot: no beam may count as moving.
        if ["still", "static_", "wall_ahead_"]
            .iter()
            .any(|prefix| case.name.starts_with(prefix))
        {
            static_scenes += 1;
            assert!(
                out[directions..].iter().all(|&share| share == 0.0),
                "line {} ({}): a static scene has moving beams",
                case.line,
                case.name
            );
        }
    }
    assert!(partial >= 6, "only {partial} partial-field-of-view cases");
    assert!(static_scenes >= 10, "only {static_scenes} static scenes");
    println!("worst motion-rate error: {worst_speed:e} m/s");
}
