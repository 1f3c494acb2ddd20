//! Golden vectors: features computed by the independent numpy reference
//! (`scripts/ec_reference.py generate`) for scans of random rooms, with invalid returns,
//! several beam counts and neighbourhoods, and partial fields of view in both turning
//! directions.

use ec_metrics::{EcConfig, ScanView, features_from_scan};

/// Relative tolerance of the comparison.
const RELATIVE: f64 = 1e-5;
/// Absolute floor, for values that are zero in exact arithmetic (a flat wall's variation
/// rate) where a relative comparison means nothing; f32 rounding of the ranges alone
/// moves such values by about 1e-7.
const ABSOLUTE: f64 = 1e-6;

/// One golden case read from the data file.
struct Case {
    line: usize,
    config: EcConfig,
    range_max: f32,
    angle_min: f32,
    angle_increment: f32,
    ranges: Vec<f32>,
    expected: Vec<f64>,
}

fn field<T: std::str::FromStr>(fields: &[&str], index: usize, line: usize) -> T {
    fields[index].parse().unwrap_or_else(|_| {
        panic!(
            "golden.csv line {line}: field {} = {:?} does not parse",
            index + 1,
            fields[index]
        )
    })
}

fn cases() -> Vec<Case> {
    let text = include_str!("data/golden.csv");
    let mut cases = Vec::new();
    for (number, line) in text.lines().enumerate() {
        let line_number = number + 1;
        if line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').collect();
        let directions: usize = field(&fields, 0, line_number);
        let neighbourhood: usize = field(&fields, 1, line_number);
        let beams: usize = field(&fields, 5, line_number);
        assert_eq!(
            fields.len(),
            6 + beams + 2 * directions,
            "golden.csv line {line_number}: field count"
        );
        let ranges = (6..6 + beams)
            .map(|i| field(&fields, i, line_number))
            .collect();
        let expected = (6 + beams..fields.len())
            .map(|i| field(&fields, i, line_number))
            .collect();
        cases.push(Case {
            line: line_number,
            config: EcConfig::new(directions, neighbourhood).expect("golden settings are valid"),
            range_max: field(&fields, 2, line_number),
            angle_min: field(&fields, 3, line_number),
            angle_increment: field(&fields, 4, line_number),
            ranges,
            expected,
        });
    }
    cases
}

#[test]
fn features_match_the_numpy_reference() {
    let cases = cases();
    assert!(cases.len() >= 300, "only {} golden cases", cases.len());
    let mut worst_relative = 0.0_f64;
    let mut partial = 0;
    for case in &cases {
        let scan = ScanView {
            ranges: &case.ranges,
            angle_min: case.angle_min,
            angle_increment: case.angle_increment,
            range_max: case.range_max,
        };
        if scan.topology() == ec_metrics::Topology::Open {
            partial += 1;
        }
        let mut out = vec![0.0_f32; case.config.feature_len()];
        features_from_scan(&scan, &case.config, &mut out).unwrap();
        for (index, (&got, &expected)) in out.iter().zip(&case.expected).enumerate() {
            let error = (f64::from(got) - expected).abs();
            assert!(
                error <= RELATIVE * expected.abs() + ABSOLUTE,
                "golden.csv line {}: feature {index} is {got}, reference {expected}",
                case.line
            );
            if expected.abs() > 1e-3 {
                worst_relative = worst_relative.max(error / expected.abs());
            }
        }
    }
    assert!(partial >= 30, "only {partial} partial-field-of-view cases");
    println!("worst relative error above 1e-3: {worst_relative:e}");
}
