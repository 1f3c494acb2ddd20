//! The ROS map loader on good and broken files.

mod common;

use common::scratch_folder;
use std::path::PathBuf;

use nav_sim::ros_map::{MapFrame, load_ros_map};

const YAML: &str = "image: m.pgm\nresolution: 0.05\norigin: [-1.0, 2.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196 # comment\n";

fn write(dir: &std::path::Path, yaml: &str, pgm: &[u8]) -> PathBuf {
    std::fs::write(dir.join("m.pgm"), pgm).unwrap();
    let y = dir.join("m.yaml");
    std::fs::write(&y, yaml).unwrap();
    y
}

fn error_of(name: &str, yaml: &str, pgm: &[u8]) -> String {
    let (_guard, dir) = scratch_folder(&format!("map-{name}"));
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
        let (_guard, dir) = scratch_folder(&format!("map-{name}"));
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
    let (_guard, dir) = scratch_folder("map-negate");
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
    let (_guard, dir) = scratch_folder("map-noimage");
    std::fs::write(dir.join("m.yaml"), YAML).unwrap();
    let msg = load_ros_map(&dir.join("m.yaml"), &MapFrame::default())
        .unwrap_err()
        .to_string();
    assert!(
        msg.contains("m.pgm") && msg.contains("cannot read"),
        "{msg}"
    );
}

#[test]
fn huge_pgm_headers_are_refused_before_anything_is_allocated() {
    use nav_sim::ros_map::MAX_MAP_CELLS;
    let limit = MAX_MAP_CELLS.to_string();
    // 2^32 x 2^31 pixels of two bytes: 2^64 bytes, once a "capacity overflow" panic.
    let msg = error_of(
        "huge16",
        YAML,
        b"P5 4294967296 2147483648 65535\n\x00\x01\x02\x03",
    );
    assert!(
        msg.contains("m.pgm: PGM width") && msg.contains("4294967296 x 2147483648"),
        "{msg}"
    );
    assert!(msg.contains(&limit), "{msg}");
    // 10^10 ASCII pixels, once a 10 GB reservation.
    let msg = error_of("huge-ascii", YAML, b"P2 100000 100000 255 0 1 2 3");
    assert!(
        msg.contains("100000 x 100000") && msg.contains(&limit),
        "{msg}"
    );
    // Within the limit but with the data missing: refused by what the file holds, before
    // room for the pixels is reserved.
    let msg = error_of("ascii-short", YAML, b"P2 4096 4096 255 0 1 2 3");
    assert!(
        msg.contains("PGM pixels: truncated") && msg.contains("cannot hold"),
        "{msg}"
    );
    let msg = error_of("binary-short", YAML, b"P5 4096 4096 65535\n\x00\x01");
    assert!(msg.contains("PGM pixels: truncated: 2 bytes"), "{msg}");
    // One more pixel than the limit.
    let msg = error_of(
        "over-by-one",
        YAML,
        format!("P5 {} 1 255\n", MAX_MAP_CELLS + 1).as_bytes(),
    );
    assert!(msg.contains(&limit), "{msg}");
}

#[test]
fn pgm_files_are_read_within_their_declared_size() {
    use nav_sim::ros_map::MAX_PGM_HEADER_BYTES;
    // A header drowned in comments.
    let mut long = b"P5\n".to_vec();
    long.extend(
        std::iter::repeat_n(b"# padding\n".as_slice(), MAX_PGM_HEADER_BYTES / 10 + 1).flatten(),
    );
    long.extend_from_slice(b"2 1 255\n\x00\xff");
    let msg = error_of("long-header", YAML, &long);
    assert!(msg.contains("PGM header: is longer than"), "{msg}");
    // An ASCII image far larger than its pixels need.
    let mut padded = b"P2 2 1 255 0 255".to_vec();
    padded.resize(padded.len() + 2 * MAX_PGM_HEADER_BYTES, b' ');
    let msg = error_of("ascii-padded", YAML, &padded);
    assert!(msg.contains("bytes a pixel"), "{msg}");
    // Bytes after a binary image's pixels are not read and do no harm.
    let mut trailing = b"P5 2 1 255\n\x00\xff".to_vec();
    trailing.resize(4 * MAX_PGM_HEADER_BYTES, 7);
    let (_guard, dir) = scratch_folder("map-trailing");
    let grid = load_ros_map(&write(&dir, YAML, &trailing), &MapFrame::default()).unwrap();
    assert_eq!(grid.cells(), &[true, false]);
    // A 60 kB bad token is quoted cut short.
    let mut token = b"P5 ".to_vec();
    token.resize(60_000, b'9');
    token.extend_from_slice(b"x 1 255\n");
    let msg = error_of("long-token", YAML, &token);
    assert!(
        msg.len() < 300 && msg.contains("PGM "),
        "{} bytes: {}",
        msg.len(),
        &msg[..msg.len().min(300)]
    );
}

#[test]
fn yaml_files_are_bounded_and_keys_given_once() {
    use nav_sim::ros_map::MAX_TEXT_FILE_BYTES;
    let good = b"P5 2 1 255\n\x00\xff".to_vec();
    let msg = error_of("twice", &format!("{YAML}resolution: 0.1\n"), &good);
    assert!(
        msg.contains("m.yaml: field `resolution`: given twice (lines 2 and 7)"),
        "{msg}"
    );
    let msg = error_of("line", &YAML.replace("0.65", "high"), &good);
    assert!(
        msg.contains("field `occupied_thresh`") && msg.contains("(line 5)"),
        "{msg}"
    );
    let huge = format!("{YAML}#{}\n", "x".repeat(MAX_TEXT_FILE_BYTES as usize));
    let msg = error_of("huge-yaml", &huge, &good);
    assert!(
        msg.contains("m.yaml: cannot read") && msg.contains("limit"),
        "{msg}"
    );
    // A resolution whose map reaches past the largest float.
    let msg = error_of("far", &YAML.replace("0.05", "3e38"), &good);
    assert!(
        msg.contains("m.yaml: field `resolution`") && msg.contains("beyond"),
        "{msg}"
    );
}

#[test]
fn far_origins_and_lines_without_a_key_are_named() {
    let good = b"P5 2 1 255\n\x00\xff".to_vec();
    let far = YAML.replace("origin: [-1.0, 2.0, 0.0]", "origin: [1e38, 2.0, 0.0]");
    let e = error_of("far-origin", &far, &good);
    assert!(
        e.contains("field `origin`") && e.contains("farther than"),
        "{e}"
    );
    let keyless = format!("{YAML}: stray\n");
    let e = error_of("keyless", &keyless, &good);
    assert!(e.contains("line 7") && e.contains("no key"), "{e}");
    assert!(!e.contains("field ``"), "{e}");
}
