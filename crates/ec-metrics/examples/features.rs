//! Reads full 360 degree scans from stdin, one per line, as comma-separated ranges
//! starting at angle 0 and evenly spaced counter-clockwise, and writes one line per scan:
//! the 2n EC features `v_0,..,v_{n-1},h_0,..,h_{n-1}`.
//!
//! ```text
//! cargo run -p ec-metrics --example features -- [--directions 36] [--neighbourhood 7] [--range-max 25] < scans.csv
//! ```
//!
//! A line may be at most [`MAX_LINE_BYTES`] long; a bad field is quoted in the error message
//! cut to [`MAX_ECHO_CHARS`] characters.

use std::io::{self, BufRead, BufWriter, Read, Write};
use std::process::ExitCode;

use ec_metrics::{EcConfig, ScanView, features_from_scan};

/// Command-line settings.
struct Options {
    directions: usize,
    neighbourhood: usize,
    range_max: f32,
}

const USAGE: &str = "usage: features [--directions N] [--neighbourhood K] [--range-max R] < scans";

/// Longest input line read: 1 MiB, room for a scan of about 100 000 beams.
const MAX_LINE_BYTES: usize = 1 << 20;

/// Most characters of a bad value quoted back in an error message.
const MAX_ECHO_CHARS: usize = 40;

/// `text` quoted for an error message, cut to [`MAX_ECHO_CHARS`] characters with its length
/// said when it is longer.
fn quoted(text: &str) -> String {
    match text.char_indices().nth(MAX_ECHO_CHARS) {
        Some((end, _)) => format!("{:?}... ({} bytes)", &text[..end], text.len()),
        None => format!("{text:?}"),
    }
}

/// Reads the next line (without its line ending) into `line`, reading at most
/// [`MAX_LINE_BYTES`] and one more byte; `Ok(false)` at the end of the input.
fn read_line(input: &mut impl BufRead, number: usize, bytes: &mut Vec<u8>) -> Result<bool, String> {
    bytes.clear();
    input
        .by_ref()
        .take(MAX_LINE_BYTES as u64 + 1)
        .read_until(b'\n', bytes)
        .map_err(|error| format!("line {number}: cannot read: {error}"))?;
    if bytes.is_empty() {
        return Ok(false);
    }
    if bytes.last() == Some(&b'\n') {
        bytes.pop();
        if bytes.last() == Some(&b'\r') {
            bytes.pop();
        }
    }
    if bytes.len() > MAX_LINE_BYTES {
        return Err(format!(
            "line {number}: longer than the limit of {MAX_LINE_BYTES} bytes"
        ));
    }
    Ok(true)
}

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
            .ok_or_else(|| format!("{}: missing value\n{USAGE}", quoted(&flag)))?;
        let bad = || format!("{flag}: {} is not a valid number", quoted(&value));
        match flag.as_str() {
            "--directions" => options.directions = value.parse().map_err(|_| bad())?,
            "--neighbourhood" => options.neighbourhood = value.parse().map_err(|_| bad())?,
            "--range-max" => options.range_max = value.parse().map_err(|_| bad())?,
            _ => return Err(format!("{}: unknown option\n{USAGE}", quoted(&flag))),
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
                "line {number}, field {}: {} is not a number",
                field + 1,
                quoted(text)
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
    let mut input = io::stdin().lock();
    let mut bytes = Vec::new();
    for number in 1.. {
        if !read_line(&mut input, number, &mut bytes)? {
            break;
        }
        let line = std::str::from_utf8(&bytes)
            .map_err(|error| format!("line {number}: not UTF-8 text: {error}"))?;
        parse_ranges(line, number, &mut ranges)?;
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_huge_bad_field_is_quoted_cut_short() {
        let field = "x".repeat(10 << 20);
        let mut ranges = Vec::new();
        let message = parse_ranges(&format!("1.0,{field}"), 3, &mut ranges).unwrap_err();
        assert!(message.len() < 200, "{} bytes", message.len());
        assert!(message.starts_with("line 3, field 2: \"xxx"), "{message}");
        assert!(message.ends_with(&format!("... ({} bytes) is not a number", 10 << 20)));
        // A short field is quoted whole.
        let message = parse_ranges("1.0,abc", 1, &mut ranges).unwrap_err();
        assert_eq!(message, "line 1, field 2: \"abc\" is not a number");
    }

    #[test]
    fn lines_are_read_within_the_limit() {
        let mut bytes = Vec::new();
        let mut input = io::Cursor::new(b"1,2\r\n3\n\n4".to_vec());
        let mut lines = Vec::new();
        for number in 1.. {
            if !read_line(&mut input, number, &mut bytes).unwrap() {
                break;
            }
            lines.push(String::from_utf8(bytes.clone()).unwrap());
        }
        assert_eq!(lines, ["1,2", "3", "", "4"]);
        // A stream without newlines stops one byte past the limit with an error.
        let endless = io::repeat(b'7').take(u64::MAX);
        let mut input = io::BufReader::new(endless);
        let message = read_line(&mut input, 1, &mut bytes).unwrap_err();
        assert!(message.contains("longer than the limit"), "{message}");
        assert_eq!(bytes.len(), MAX_LINE_BYTES + 1);
        // A line of exactly the limit is fine.
        let mut exact = vec![b'5'; MAX_LINE_BYTES];
        exact.push(b'\n');
        let mut input = io::Cursor::new(exact);
        assert!(read_line(&mut input, 1, &mut bytes).unwrap());
        assert_eq!(bytes.len(), MAX_LINE_BYTES);
    }
}
