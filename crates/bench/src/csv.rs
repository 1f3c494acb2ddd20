//! CSV cells shared by the result tables: quoted text, and numbers written with the
//! precision of the single-precision simulation they come from.

/// Significant digits of a number cell: an `f32` carries about seven.
const SIGNIFICANT_DIGITS: usize = 7;

/// A text cell, quoted when it holds a comma, a quote or a line break.
pub fn text(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number cell rounded to [`SIGNIFICANT_DIGITS`] significant digits and written in its
/// shortest form, so that a value widened from `f32` (0.2 s becoming 0.20000000298023224 s)
/// reads as the simulator's number: 200 rather than 200.00000298023224.
pub fn number(x: f64) -> String {
    if !x.is_finite() {
        return x.to_string();
    }
    let rounded: f64 = format!("{x:.prec$e}", prec = SIGNIFICANT_DIGITS - 1)
        .parse()
        .unwrap_or(x);
    rounded.to_string()
}

/// A number cell, empty for a missing value.
pub fn optional(x: Option<f64>) -> String {
    x.map_or(String::new(), number)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_widened_from_f32_read_as_written() {
        assert_eq!(number(1000.0 * f64::from(0.2f32)), "200");
        assert_eq!(number(f64::from(0.45f32)), "0.45");
        assert_eq!(number(1.0 / 3.0), "0.3333333");
        assert_eq!(number(-12345678.9), "-12345680");
        assert_eq!(number(0.0), "0");
        assert_eq!(optional(None), "");
        assert_eq!(optional(Some(2.5)), "2.5");
    }

    #[test]
    fn text_is_quoted_only_when_it_must_be() {
        assert_eq!(text("EC-HRL"), "EC-HRL");
        assert_eq!(text("a,b"), "\"a,b\"");
        assert_eq!(text("say \"hi\""), "\"say \"\"hi\"\"\"");
    }
}
