//! Reads full 360 degree scans from stdin, one per line, as comma-separated ranges
//! starting at angle 0 and evenly spaced counter-clockwise, and writes one line per scan:
//! the 2n EC features `v_0,..,v_{n-1},h_0,..,h_{n-1}`.
//!
//! ```text
//! cargo run -p ec-metrics --example features -- [--directions 36] [--neighbourhood 7] [--range-max 25] < scans.csv
//! ```

use std::io::{self, BufRead, BufWriter, Write};
use std::process::ExitCode;

use ec_metrics::{EcConfig, ScanView, features_from_scan};

/// Command-line settings.
struct Options {
    directions: usize,
    neighbourhood: usize,
    range_max: f32,
}

const USAGE: &str = "usage: features [--directions N] [--neighbourhood K] [--range-max R] < scans";

fn parse_options() -> Result<Options, String> {
    let mut options = Options {
        directions: EcConfig::PAPER_DIRECTIONS,
        neighbourhood: 7,
        range_max: 25.0,
    };
    let mut args = std::env::args().skip(1);
    while let Some(flag) = args.next() {
        if flag == "--help" || flag == "-h" {
            return Err(USAGE.to_string());
        }
        let value = args
            .next()
            .ok_or_else(|| format!("{flag}: missing value\n{USAGE}"))?;
        let bad = || format!("{flag}: {value:?} is not a valid number");
        match flag.as_str() {
            "--directions" => options.directions = value.parse().map_err(|_| bad())?,
            "--neighbourhood" => options.neighbourhood = value.parse().map_err(|_| bad())?,
            "--range-max" => options.range_max = value.parse().map_err(|_| bad())?,
            _ => return Err(format!("{flag}: unknown option\n{USAGE}")),
        }
    }
    Ok(options)
}

fn parse_ranges(line: &str, number: usize, ranges: &mut Vec<f32>) -> Result<(), String> {
    ranges.clear();
    for (field, text) in line.split(',').enumerate() {
        let text = text.trim();
        let range = text.parse().map_err(|_| {
            format!(
                "line {number}, field {}: {text:?} is not a number",
                field + 1
            )
        })?;
        ranges.push(range);
    }
    Ok(())
}

fn run() -> Result<(), String> {
    let options = parse_options()?;
    let config = EcConfig::new(options.directions, options.neighbourhood)
        .map_err(|error| error.to_string())?;
    let mut features = vec![0.0_f32; config.feature_len()];
    let mut ranges = Vec::new();
    let mut output = BufWriter::new(io::stdout().lock());
    let mut text = String::new();
    for (index, line) in io::stdin().lock().lines().enumerate() {
        let number = index + 1;
        let line = line.map_err(|error| format!("line {number}: cannot read: {error}"))?;
        parse_ranges(&line, number, &mut ranges)?;
        let scan = ScanView::full_turn(&ranges, options.range_max);
        features_from_scan(&scan, &config, &mut features)
            .map_err(|error| format!("line {number}: {error}"))?;
        text.clear();
        for (position, value) in features.iter().enumerate() {
            if position > 0 {
                text.push(',');
            }
            text.push_str(&value.to_string());
        }
        writeln!(output, "{text}").map_err(|error| format!("cannot write: {error}"))?;
    }
    output
        .flush()
        .map_err(|error| format!("cannot write: {error}"))
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(message) => {
            eprintln!("features: {message}");
            ExitCode::FAILURE
        }
    }
}
