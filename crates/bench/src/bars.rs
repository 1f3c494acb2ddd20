//! Bar charts of success, collision and path length per method (the layout of the paper's
//! Fig. 8) as SVG, with Wilson 95 % whiskers on the rates.
//!
//! Three panels side by side: success rate and collision rate in percent (bar: the rate,
//! whisker: its Wilson interval), and path length in metres (bar: the mean over all runs,
//! the paper's reading; a black diamond: the mean over successful runs, where there is one).
//! Each method keeps one colour in all three panels.

use crate::figure::titled_svg_start;
use crate::stats::{Rate, Summary};
use nav_sim::render::xml_escape;
use std::fmt::Write;

/// Colours of the methods, in table order (the Tableau 10 palette, as the trajectories).
const COLOURS: [&str; 10] = [
    "#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#b07aa1", "#ff9da7",
    "#9c755f", "#bab0ac",
];

/// Size of one panel's plotting area in pixels.
const PANEL_W: f32 = 300.0;
const PANEL_H: f32 = 240.0;
/// Margins around a panel: left (axis labels), top (panel title), bottom (method names).
const LEFT: f32 = 48.0;
const TOP: f32 = 56.0;
const BOTTOM: f32 = 110.0;

/// One method's bar: height, whisker `(low, high)`, extra marker.
type Bar = (f64, Option<(f64, f64)>, Option<f64>);

/// One panel: a value (and optional interval or marker) per method.
struct Panel<'a> {
    title: &'a str,
    unit: &'a str,
    /// One bar per method.
    values: Vec<Bar>,
    /// Top of the axis.
    top: f64,
}

fn rate_bar(r: &Rate) -> Bar {
    (100.0 * r.rate, Some((100.0 * r.low, 100.0 * r.high)), None)
}

/// A round number at or above `x` for the path-length axis (1, 2 or 5 times a power of 10).
fn nice_ceiling(x: f64) -> f64 {
    if !(x.is_finite() && x > 0.0) {
        return 1.0;
    }
    let power = 10f64.powf(x.log10().floor());
    [1.0, 2.0, 5.0, 10.0]
        .into_iter()
        .map(|m| m * power)
        .find(|&c| c >= x)
        .unwrap_or(10.0 * power)
}

/// The bar chart of the summaries of one scenario under one protocol, titled `title`.
pub fn bar_chart_svg(title: &str, summaries: &[Summary]) -> String {
    let longest = summaries
        .iter()
        .flat_map(|s| [Some(s.path_length_all_m), s.path_length_m])
        .flatten()
        .fold(0.0f64, f64::max);
    let panels = [
        Panel {
            title: "Success",
            unit: "%",
            values: summaries.iter().map(|s| rate_bar(&s.success)).collect(),
            top: 100.0,
        },
        Panel {
            title: "Collision",
            unit: "%",
            values: summaries.iter().map(|s| rate_bar(&s.collision)).collect(),
            top: 100.0,
        },
        Panel {
            title: "Path length (bar: all runs, diamond: successful)",
            unit: "m",
            values: summaries
                .iter()
                .map(|s| (s.path_length_all_m, None, s.path_length_m))
                .collect(),
            top: nice_ceiling(longest),
        },
    ];
    let cell_w = LEFT + PANEL_W + 24.0;
    let width = 3.0 * cell_w;
    let height = TOP + PANEL_H + BOTTOM;
    let mut out = titled_svg_start(width, height, title);
    for (p, panel) in panels.iter().enumerate() {
        let x0 = p as f32 * cell_w + LEFT;
        draw_panel(&mut out, panel, x0, summaries);
    }
    out.push_str("</svg>\n");
    out
}

fn draw_panel(out: &mut String, panel: &Panel<'_>, x0: f32, summaries: &[Summary]) {
    let y_of = |v: f64| TOP + PANEL_H - (v / panel.top).clamp(0.0, 1.0) as f32 * PANEL_H;
    let _ = writeln!(
        out,
        r#"<text x="{x0:.1}" y="{:.1}" font-size="13">{}</text>"#,
        TOP - 14.0,
        xml_escape(panel.title)
    );
    // Axis with five ticks and light grid lines.
    for k in 0..=4 {
        let v = panel.top * f64::from(k) / 4.0;
        let y = y_of(v);
        let _ = writeln!(
            out,
            r##"<line x1="{x0:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="#ddd"/><text x="{:.1}" y="{:.1}" font-size="11" text-anchor="end">{}{}</text>"##,
            x0 + PANEL_W,
            x0 - 4.0,
            y + 4.0,
            trim_number(v),
            panel.unit
        );
    }
    let _ = writeln!(
        out,
        r#"<path d="M{x0:.1} {TOP:.1}V{:.1}H{:.1}" fill="none" stroke="black"/>"#,
        TOP + PANEL_H,
        x0 + PANEL_W
    );
    let n = panel.values.len().max(1) as f32;
    let slot = PANEL_W / n;
    let bar_w = (slot * 0.6).min(40.0);
    for (i, &(value, whisker, marker)) in panel.values.iter().enumerate() {
        let cx = x0 + slot * (i as f32 + 0.5);
        let y = y_of(value);
        let colour = COLOURS[i % COLOURS.len()];
        let _ = writeln!(
            out,
            r#"<rect x="{:.1}" y="{y:.1}" width="{bar_w:.1}" height="{:.1}" fill="{colour}"/>"#,
            cx - bar_w / 2.0,
            TOP + PANEL_H - y
        );
        if let Some((low, high)) = whisker {
            let (yl, yh) = (y_of(low), y_of(high));
            let cap = bar_w / 4.0;
            let _ = writeln!(
                out,
                r#"<path d="M{cx:.1} {yl:.1}V{yh:.1}M{:.1} {yl:.1}H{:.1}M{:.1} {yh:.1}H{:.1}" stroke="black" stroke-width="1.5"/>"#,
                cx - cap,
                cx + cap,
                cx - cap,
                cx + cap
            );
        }
        if let Some(m) = marker {
            let ym = y_of(m);
            let _ = writeln!(
                out,
                r#"<path d="M{cx:.1} {:.1}L{:.1} {ym:.1}L{cx:.1} {:.1}L{:.1} {ym:.1}Z" fill="black"/>"#,
                ym - 5.0,
                cx + 5.0,
                ym + 5.0,
                cx - 5.0
            );
        }
        let _ = writeln!(
            out,
            r#"<text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle">{}</text>"#,
            cx,
            y - 4.0,
            trim_number(value)
        );
        let name = summaries.get(i).map_or("", |s| s.method.as_str());
        let ly = TOP + PANEL_H + 12.0;
        let _ = writeln!(
            out,
            r#"<text x="{cx:.1}" y="{ly:.1}" font-size="11" text-anchor="end" transform="rotate(-40 {cx:.1} {ly:.1})">{}</text>"#,
            xml_escape(name)
        );
    }
}

/// A value with at most one decimal, without a trailing `.0`.
fn trim_number(v: f64) -> String {
    let text = format!("{v:.1}");
    text.strip_suffix(".0").map_or(text.clone(), str::to_string)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::protocol::Protocol;
    use crate::stats::{RunOutcome, summarize};

    fn outcome(success: bool, crashes: u32, path: f64) -> RunOutcome {
        RunOutcome {
            success,
            crashes,
            timed_out: !success,
            path_length_m: path,
            time_to_goal_s: success.then_some(10.0),
            steps: 50,
        }
    }

    #[test]
    fn bars_whiskers_and_markers_follow_the_summaries() {
        let a = summarize(
            "EC-HRL",
            "mall",
            Protocol::Paper,
            &[outcome(true, 0, 40.0), outcome(false, 1, 20.0)],
        )
        .unwrap();
        let b = summarize(
            "DWA <x>",
            "mall",
            Protocol::Paper,
            &[outcome(false, 0, 10.0)],
        )
        .unwrap();
        let svg = bar_chart_svg("mall, paper protocol", &[a, b]);
        assert!(svg.starts_with("<svg") && svg.trim_end().ends_with("</svg>"));
        // Two methods, three panels: six bars; rates have whiskers, path lengths do not;
        // one diamond (only EC-HRL succeeded).
        assert_eq!(svg.matches("<rect x=").count(), 6);
        assert_eq!(svg.matches(r#"stroke-width="1.5""#).count(), 4);
        assert_eq!(svg.matches(r#"Z" fill="black""#).count(), 1);
        assert!(svg.contains("DWA &lt;x&gt;"));
        // Success 50 %: the bar's top is half-way up the 240 px panel from y = 296.
        assert!(svg.contains(r#"y="176.0" width="#), "{svg}");
        // Path axis: the longest mean (40 m over successes) rounds up to 50 m.
        assert!(svg.contains(">50m</text>"), "{svg}");
        assert!(crate::figure::svg_to_png(&svg).is_ok());
    }

    #[test]
    fn axis_tops_are_round() {
        assert_eq!(nice_ceiling(43.2), 50.0);
        assert_eq!(nice_ceiling(14.0), 20.0);
        assert_eq!(nice_ceiling(0.0), 1.0);
        assert_eq!(nice_ceiling(100.0), 100.0);
        assert_eq!(trim_number(50.0), "50");
        assert_eq!(trim_number(12.34), "12.3");
    }
}
