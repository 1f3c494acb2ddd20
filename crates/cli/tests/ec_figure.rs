//! ec-figure draws a scan from a file, handles no-return values as a ROS driver sends them,
//! and rejects bad scans with the file, the scan and the problem named.

use std::path::Path;
use std::process::{Command, Output};

fn ec_figure(args: &[&str]) -> Output {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    Command::new(env!("CARGO_BIN_EXE_ec-figure"))
        .args(args)
        .current_dir(root)
        .output()
        .expect("ec-figure runs")
}

/// A scan file of `lines` in a fresh folder; returns the folder and the file.
fn scan_file(name: &str, lines: &[String]) -> (std::path::PathBuf, std::path::PathBuf) {
    let dir = std::env::temp_dir().join(format!("ec-figure-{name}-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("temporary folder");
    let file = dir.join("scans.txt");
    std::fs::write(&file, lines.join("\n")).expect("scan file written");
    (dir, file)
}

fn ring(value: &str, beams: usize) -> String {
    vec![value; beams].join(",")
}

#[test]
fn a_scan_file_gives_a_figure_and_36_finite_pairs_of_numbers() {
    // A scan of 2 m with a block of no-returns (NaN) and one of infinity.
    let mut beams: Vec<String> = vec!["2.0".into(); 512];
    for b in &mut beams[100..110] {
        *b = "nan".into();
    }
    for b in &mut beams[300..320] {
        *b = "inf".into();
    }
    let (dir, file) = scan_file("ok", &[beams.join(",")]);
    let out = dir.join("figure.svg");
    let o = ec_figure(&[
        "--scan",
        file.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let svg = std::fs::read_to_string(&out).expect("SVG written");
    assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
    assert!(out.with_extension("png").is_file());
    let stdout = String::from_utf8_lossy(&o.stdout);
    let rows: Vec<&str> = stdout
        .lines()
        .skip_while(|l| !l.starts_with("direction,"))
        .skip(1)
        .collect();
    assert_eq!(rows.len(), 36, "{stdout}");
    for row in rows {
        let fields: Vec<&str> = row.split(',').collect();
        for v in &fields[2..4] {
            let x: f32 = v.parse().expect("a number");
            assert!(x.is_finite() && x >= 0.0, "{row}");
        }
    }
    std::fs::remove_dir_all(dir).ok();
}

#[test]
fn bad_scans_are_errors_that_name_the_file_scan_and_problem() {
    let (dir, file) = scan_file(
        "bad",
        &[ring("-1", 512), "1,2,3".into(), ring("2.0,x", 256)],
    );
    let path = file.to_str().unwrap();
    for (line, expected) in [
        ("0", "scan 0, beam 0: range -1 is negative"),
        ("1", "scan of 3 beams"),
        ("2", "scan 2: invalid float literal"),
        ("3", "no scan 3"),
    ] {
        let o = ec_figure(&["--scan", path, "--line", line, "--out", "/dev/null/x.svg"]);
        assert!(!o.status.success(), "line {line}");
        let e = String::from_utf8_lossy(&o.stderr);
        assert!(
            e.contains("scans.txt") && e.contains(expected),
            "line {line}: {e}"
        );
        assert!(!e.contains("panicked"), "{e}");
    }
    std::fs::remove_dir_all(dir).ok();
}
