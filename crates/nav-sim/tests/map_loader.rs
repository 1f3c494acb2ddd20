//! The ROS map loader on good and broken files.

use std::path::PathBuf;

use nav_sim::ros_map::{MapFrame, load_ros_map};

/// A fresh folder for one test's files.
fn folder(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("nav-sim-map-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const YAML: &str = "image: m.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196 # comment\n";

fn write(dir: &std::path::Path, yaml: &str, pgm: &[u8]) -> PathBuf {
    std::fs::write(dir.join("m.pgm"), pgm).unwrap();
    let y = dir.join("m.yaml");
    std::fs::write(&y, yaml).unwrap();
    y
}

fn error_of(name: &str, yaml: &str, pgm: &[u8]) -> String {
    let dir = folder(name);
    load_ros_map(&write(&dir, yaml, pgm), &MapFrame::default())
        .unwrap_err()
        .to_string()
}

#[test]
fn binary_and_ascii_maps_load_with_rows_flipped() {
    // 3 x 2 image, top row: black, white, grey(205); bottom row: white, white, black.
    let mut p5 = b"P5\n# made by hand\n3 2\n255\n".to_vec();
    p5.extend_from_slice(&[0, 255, 205, 255, 255, 0]);
    let p2 = b"P2\n3 2\n255\n0 255 205\n255 255 0\n".to_vec();
    for (name, pgm) in [("p5", p5), ("p2", p2)] {
        let dir = folder(name);
        let grid = load_ros_map(&write(&dir, YAML, &pgm), &MapFrame::default()).unwrap();
        assert_eq!((grid.width(), grid.height()), (3, 2));
        assert_eq!(grid.resolution(), 0.05);
        assert_eq!(grid.origin(), [-1.0, 2.0]);
        // Grid row 0 is the image's bottom row.
        assert_eq!(grid.cells(), &[false, false, true, true, false, true]);
        let scaled = MapFrame {
            resolution_factor: 1.5,
            origin_at_zero: true,
            unknown_is_occupied: false,
        };
        let g2 = load_ros_map(&dir.join("m.yaml"), &scaled).unwrap();
        assert!((g2.resolution() - 0.075).abs() < 1e-7);
        assert_eq!(g2.origin(), [0.0, 0.0]);
        assert!(!g2.is_occupied(2, 1), "grey is unknown, here free");
    }
}

#[test]
fn negate_swaps_black_and_white() {
    let yaml = YAML.replace("negate: 0", "negate: 1");
    let dir = folder("negate");
    let grid = load_ros_map(
        &write(&dir, &yaml, b"P2 2 1 255 0 255"),
        &MapFrame::default(),
    )
    .unwrap();
    assert_eq!(grid.cells(), &[false, true]);
}

#[test]
fn broken_files_give_errors_naming_file_and_field() {
    let good = b"P5 2 1 255\n\x00\xff".to_vec();
    let cases: Vec<(&str, String, Vec<u8>, &str)> = vec![
        (
            "magic",
            YAML.into(),
            b"P6 2 1 255\n\x00\xff".to_vec(),
            "magic",
        ),
        (
            "truncated",
            YAML.into(),
            b"P5 2 2 255\n\x00\xff".to_vec(),
            "pixels: truncated",
        ),
        (
            "ascii-trunc",
            YAML.into(),
            b"P2 2 2 255 0 1 2".to_vec(),
            "pixels: truncated",
        ),
        (
            "key",
            format!("{YAML}colour: red\n"),
            good.clone(),
            "field `colour`: unknown key",
        ),
        (
            "value",
            YAML.replace("0.05", "fast"),
            good.clone(),
            "field `resolution`",
        ),
        (
            "thresh",
            YAML.replace("0.65", "1.5"),
            good.clone(),
            "field `occupied_thresh`",
        ),
        (
            "origin",
            YAML.replace("[-1.0, 2.0, 0.0]", "[1, 2]"),
            good.clone(),
            "field `origin`",
        ),
        (
            "missing",
            YAML.replace("free_thresh", "#"),
            good.clone(),
            "field `free_thresh`: missing",
        ),
    ];
    for (name, yaml, pgm, expect) in cases {
        let msg = error_of(name, &yaml, &pgm);
        assert!(msg.contains(expect), "{name}: {msg}");
        assert!(
            msg.contains("m.pgm") || msg.contains("m.yaml"),
            "{name}: {msg}"
        );
    }
    let dir = folder("noimage");
    std::fs::write(dir.join("m.yaml"), YAML).unwrap();
    let msg = load_ros_map(&dir.join("m.yaml"), &MapFrame::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("m.pgm") && msg.contains("cannot read"),
        "{msg}"
    );
}
