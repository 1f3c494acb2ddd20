use super::*;
use crate::tracks::Track;

/// A track at `position` walking at `velocity`, seen one scan ago 0.2 s back along it.
fn walker(position: [f32; 2], velocity: [f32; 2]) -> Track {
    let back = [
        position[0] - 0.2 * velocity[0],
        position[1] - 0.2 * velocity[1],
    ];
    Track {
        position,
        velocity,
        radius: 0.3,
        age: 5,
        missed: 0,
        trail: [back; TRAIL],
    }
}

#[test]
fn features_lie_in_the_walkers_heading_frame() {
    // Walking up (+y) from (1, 1): the wall point 2 m to the west is on its left, the
    // neighbour 3 m ahead walks towards it.
    let tracks = [
        walker([1.0, 1.0], [0.0, 1.0]),
        walker([1.0, 4.0], [0.0, -0.5]),
    ];
    let x = features(&tracks, 0, &[[-1.0, 1.0]]).expect("a moving track");
    let at = |name: &str| x[FEATURE_NAMES.iter().position(|n| *n == name).unwrap()];
    assert!((at("speed") - 1.0).abs() < 1e-6);
    assert!((at("lag1_along") + 0.2).abs() < 1e-6 && at("lag1_across").abs() < 1e-6);
    assert!((at("wall_left") - 2.0).abs() < 1e-6);
    for sector in ["wall_ahead", "wall_right", "wall_behind", "wall_ahead_left"] {
        assert_eq!(at(sector), SECTOR_REACH_M, "{sector}");
    }
    assert!((at("n1_along") - 3.0).abs() < 1e-5 && at("n1_across").abs() < 1e-5);
    assert!((at("n1_v_along") + 0.5).abs() < 1e-6 && at("n1_v_across").abs() < 1e-6);
    assert_eq!(
        [
            at("n2_along"),
            at("n2_across"),
            at("n2_v_along"),
            at("n2_v_across")
        ],
        [NEIGHBOUR_REACH_M, 0.0, 0.0, 0.0]
    );
    // A walker that stands has no heading, and one that does not exist no features.
    let standing = [walker([0.0, 0.0], [0.0, 0.0])];
    assert!(features(&standing, 0, &[]).is_none());
    assert!(features(&tracks, 2, &[]).is_none());
}

/// A model file whose every output is one split on the speed: at most 1 m/s `low`, else
/// `high`; output `j` adds `j * step` to both.
fn stump_model(low: f32, high: f32, step: f32) -> String {
    let outputs: Vec<String> = (0..OUTPUTS)
        .map(|j| {
            let j = j as f32 * step;
            format!(
                r#"{{"baseline": 0.0, "trees": [{{"feature": [0, -1, -1], "threshold": [1.0, 0.0, 0.0], "left": [1, 0, 0], "right": [2, 0, 0], "value": [0.0, {}, {}]}}]}}"#,
                low + j,
                high + j
            )
        })
        .collect();
    format!(
        r#"{{"features": {:?}, "horizons_s": {:?}, "outputs": [{}]}}"#,
        FEATURE_NAMES,
        HORIZONS_S,
        outputs.join(", ")
    )
}

#[test]
fn a_model_corrects_the_constant_velocity_walk_in_the_heading_frame() {
    let file = Path::new("stump.json");
    let model = WalkerModel::from_json(&stump_model(0.5, -0.5, 0.0), file).expect("a model");
    // Walking up at 1 m/s (at most 1: the `low` leaf): 0.5 m more along and 0.5 m to the
    // left (-x) of the constant-velocity walk at every horizon.
    let tracks = [walker([1.0, 1.0], [0.0, 1.0])];
    let points = model.predict(&tracks, 0, &[]).expect("a moving track");
    for (p, t) in points.iter().zip(HORIZONS_S) {
        assert!((p[0] - 0.5).abs() < 1e-5, "{p:?} after {t} s");
        assert!((p[1] - (1.0 + t + 0.5)).abs() < 1e-5, "{p:?} after {t} s");
    }
    // Faster than 1 m/s: the other leaf.
    let fast = [walker([0.0, 0.0], [2.0, 0.0])];
    let points = model.predict(&fast, 0, &[]).unwrap();
    assert!((points[0][0] - 1.5).abs() < 1e-5 && (points[0][1] + 0.5).abs() < 1e-5);
    // Targets invert the prediction.
    let y = targets(&tracks[0], &model.predict(&tracks, 0, &[]).unwrap()).unwrap();
    for (j, v) in y.iter().enumerate() {
        assert!((v - 0.5).abs() < 1e-5, "target {j}: {v}");
    }
}

#[test]
fn the_walk_between_horizons_is_linear_and_goes_on_beyond_the_last() {
    let start = [0.0, 0.0];
    let points = HORIZONS_S.map(|t| [t, 0.0]);
    for t in [0.0, 0.5, 1.0, 2.5, 4.0, 7.0, 9.0] {
        let p = along_prediction(start, &points, t);
        assert!((p[0] - t).abs() < 1e-5 && p[1] == 0.0, "{p:?} at {t}");
    }
}

#[test]
fn unusable_model_files_name_the_field() {
    let file = Path::new("walker.json");
    let good = stump_model(0.0, 0.0, 0.1);
    assert!(WalkerModel::from_json(&good, file).is_ok());
    let cases: [(&str, &str, &str); 6] = [
        ("\"speed\"", "\"pace\"", "features"),
        (
            "\"horizons_s\": [1.0,",
            "\"horizons_s\": [0.5,",
            "horizons_s",
        ),
        (
            "\"left\": [1, 0, 0]",
            "\"left\": [0, 0, 0]",
            "outputs[0].trees[0]",
        ),
        (
            "\"feature\": [0, -1, -1]",
            "\"feature\": [99, -1, -1]",
            "outputs[0].trees[0]",
        ),
        // A number beyond f32 does not parse; the error gives its place in the file.
        (
            "\"baseline\": 0.0",
            "\"baseline\": 1e39",
            "out of range at line 1",
        ),
        (
            "\"value\": [0.0, 0, 0]",
            "\"value\": [0.0, 0]",
            "outputs[0].trees[0]",
        ),
    ];
    for (from, to, field) in cases {
        let bad = good.replacen(from, to, 1);
        assert_ne!(bad, good, "the edit {from} -> {to} applies");
        let err = WalkerModel::from_json(&bad, file).unwrap_err().to_string();
        assert!(err.starts_with("walker.json"), "{err}");
        assert!(err.contains(field), "{field}: {err}");
    }
    let unknown = good.replacen("\"features\"", "\"comment\": 1, \"features\"", 1);
    assert!(WalkerModel::from_json(&unknown, file).is_err());
    let missing = WalkerModel::load(Path::new("no/such/walker.json")).unwrap_err();
    assert!(
        missing.to_string().contains("no/such/walker.json"),
        "{missing}"
    );
    // A file above the bound is refused before it is read.
    let path = std::env::temp_dir().join(format!("walker-{}.json", std::process::id()));
    std::fs::write(&path, &good).unwrap();
    assert!(WalkerModel::load(&path).is_ok());
    let big = WalkerModel::load_at_most(&path, good.len() as u64 - 1)
        .unwrap_err()
        .to_string();
    assert!(big.contains("above the bound"), "{big}");
    std::fs::remove_file(path).unwrap();
}
