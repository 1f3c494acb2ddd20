//! The EC metrics of one scene drawn as in the paper's Fig. 6: the scene (map, robot, scan
//! points, pedestrians) with chosen directions numbered, the variation rate and entropy of
//! those directions as bars, and all directions of each around the robot.
//!
//! The numbers come from `ec-metrics` alone ([`features_from_scan`] on the scan as given).

use crate::figure::titled_svg_start;
use ec_metrics::{EcConfig, EcError, ScanView, features_from_scan};
use nav_sim::footprint::Footprint;
use nav_sim::render::xml_escape;
use nav_sim::walls::WallBox;
use std::fmt::Write;

/// One scene: a scan in the robot frame and what to draw around it.
#[derive(Debug, Clone, Copy)]
pub struct EcScene<'a> {
    /// Title written above the drawing.
    pub title: &'a str,
    /// Wall boxes of the map (empty for a scan without a map).
    pub walls: &'a [WallBox],
    /// The robot's pose `(x, y, heading)` in the map frame.
    pub pose: [f32; 3],
    /// The robot's outline, drawn at the pose.
    pub footprint: Footprint,
    /// Pedestrians: centre (map frame) and radius, in metres.
    pub pedestrians: &'a [([f32; 2], f32)],
    /// The scan, in the robot frame.
    pub scan: ScanView<'a>,
    /// Indices of the directions to number (of the config's directions), in the order of
    /// their numbers 1, 2, ...
    pub chosen: &'a [usize],
    /// Half the side of the drawn map square around the robot, in metres.
    pub view_m: f32,
}

/// What [`ec_scene`] computed: the features of every direction.
#[derive(Debug, Clone, PartialEq)]
pub struct EcNumbers {
    /// Variation rate of each direction.
    pub variation: Vec<f32>,
    /// Entropy of each direction.
    pub entropy: Vec<f32>,
    /// Robot-frame angle of each direction's beam, in radians.
    pub angles: Vec<f32>,
}

/// Why a scene cannot be drawn.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EcFigureError {
    /// The metrics refused the scan or the settings.
    #[error("EC metrics: {0}")]
    Metrics(#[from] EcError),
    /// A chosen direction does not exist.
    #[error("direction {index} does not exist: there are {directions} directions, counted from 0")]
    Direction {
        /// The chosen index.
        index: usize,
        /// How many there are.
        directions: usize,
    },
}

/// The features of every direction of `scene.scan` under `config`.
pub fn ec_numbers(scan: &ScanView<'_>, config: &EcConfig) -> Result<EcNumbers, EcFigureError> {
    let n = config.directions();
    let mut features = vec![0.0f32; config.feature_len()];
    features_from_scan(scan, config, &mut features)?;
    let beams = scan.ranges.len();
    let angles = (0..n)
        .map(|d| scan.angle_min + config.direction_beam(d, beams) as f32 * scan.angle_increment)
        .collect();
    let entropy = features.split_off(n);
    Ok(EcNumbers {
        variation: features,
        entropy,
        angles,
    })
}

const MAP_PX: f32 = 520.0;
const TITLE_H: f32 = 30.0;
const RIGHT_X: f32 = MAP_PX + 40.0;
const RIGHT_W: f32 = 560.0;

/// Colours of the numbered directions.
const CHOSEN: [&str; 8] = [
    "#e15759", "#4e79a7", "#59a14f", "#f28e2b", "#b07aa1", "#76b7b2", "#edc948", "#9c755f",
];

/// The figure as SVG, and the numbers it shows.
pub fn ec_scene_svg(
    scene: &EcScene<'_>,
    config: &EcConfig,
) -> Result<(String, EcNumbers), EcFigureError> {
    let numbers = ec_numbers(&scene.scan, config)?;
    let n = config.directions();
    if let Some(&index) = scene.chosen.iter().find(|&&d| d >= n) {
        return Err(EcFigureError::Direction {
            index,
            directions: n,
        });
    }
    let width = RIGHT_X + RIGHT_W + 20.0;
    let height = TITLE_H + MAP_PX + 20.0;
    let mut out = titled_svg_start(width, height, scene.title);
    draw_map(&mut out, scene, &numbers);
    let max_h = (config.neighbourhood().size() as f32).log2();
    draw_chosen_bars(&mut out, scene.chosen, &numbers, max_h);
    let rose_y = TITLE_H + 300.0;
    draw_rose(
        &mut out,
        "Variation rate, all directions",
        [RIGHT_X + 130.0, rose_y + 110.0],
        &numbers.variation,
        numbers.variation.iter().copied().fold(0.0f32, f32::max),
        &numbers.angles,
        scene.chosen,
    );
    draw_rose(
        &mut out,
        &format!(
            "Entropy (0 to log2 {}), all directions",
            config.neighbourhood().size()
        ),
        [RIGHT_X + 410.0, rose_y + 110.0],
        &numbers.entropy,
        max_h,
        &numbers.angles,
        scene.chosen,
    );
    out.push_str("</svg>\n");
    Ok((out, numbers))
}

/// The map square around the robot with walls, pedestrians, scan points, the footprint and
/// the numbered directions.
fn draw_map(out: &mut String, scene: &EcScene<'_>, numbers: &EcNumbers) {
    let [x, y, heading] = scene.pose;
    let half = scene.view_m.max(1.0);
    let s = MAP_PX / (2.0 * half);
    let px = |p: [f32; 2]| ((p[0] - x + half) * s, TITLE_H + (y + half - p[1]) * s);
    let (sin, cos) = heading.sin_cos();
    let world = |local: [f32; 2]| {
        [
            x + cos * local[0] - sin * local[1],
            y + sin * local[0] + cos * local[1],
        ]
    };
    // Everything of the scene is clipped to its square, so far scan points stay out of the
    // panels beside it.
    let _ = writeln!(
        out,
        r##"<defs><clipPath id="scene"><rect x="0" y="{TITLE_H}" width="{MAP_PX}" height="{MAP_PX}"/></clipPath></defs><rect x="0" y="{TITLE_H}" width="{MAP_PX}" height="{MAP_PX}" fill="#fafafa" stroke="#999"/><g clip-path="url(#scene)">"##
    );
    out.push_str(r##"<g fill="#555">"##);
    for b in scene.walls {
        if b.max[0] < x - half || b.min[0] > x + half || b.max[1] < y - half || b.min[1] > y + half
        {
            continue;
        }
        let lo = [b.min[0].max(x - half), b.min[1].max(y - half)];
        let hi = [b.max[0].min(x + half), b.max[1].min(y + half)];
        let (l, t) = px([lo[0], hi[1]]);
        let _ = write!(
            out,
            r#"<rect x="{l:.1}" y="{t:.1}" width="{:.1}" height="{:.1}"/>"#,
            (hi[0] - lo[0]) * s,
            (hi[1] - lo[1]) * s
        );
    }
    out.push_str("</g>\n");
    for &(c, r) in scene.pedestrians {
        let (cx, cy) = px(c);
        let _ = writeln!(
            out,
            r##"<circle cx="{cx:.1}" cy="{cy:.1}" r="{:.1}" fill="#f5c542" stroke="#8a6d00"/>"##,
            (r * s).max(2.0)
        );
    }
    let scan = &scene.scan;
    out.push_str(r##"<g fill="#d62728">"##);
    for (i, &r) in scan.ranges.iter().enumerate() {
        if !(r.is_finite() && r > 0.0 && r < scan.range_max) {
            continue;
        }
        let a = scan.angle_min + i as f32 * scan.angle_increment;
        let (cx, cy) = px(world([r * a.cos(), r * a.sin()]));
        let _ = write!(out, r#"<circle cx="{cx:.1}" cy="{cy:.1}" r="1.6"/>"#);
    }
    out.push_str("</g>\n");
    let outline = scene.footprint.outline(24);
    out.push_str(r##"<polygon fill="#9ecae1" stroke="black" points=""##);
    for &p in &outline {
        let (px_, py_) = px(world(p));
        let _ = write!(out, "{px_:.1},{py_:.1} ");
    }
    out.push_str("\"/>\n");
    let (rx, ry) = px([x, y]);
    let (hx, hy) = px(world([0.5, 0.0]));
    let _ = writeln!(
        out,
        r#"<line x1="{rx:.1}" y1="{ry:.1}" x2="{hx:.1}" y2="{hy:.1}" stroke="black" stroke-width="2"/>"#
    );
    for (k, &d) in scene.chosen.iter().enumerate() {
        let colour = CHOSEN[k % CHOSEN.len()];
        let a = numbers.angles[d];
        let beam = ((a - scan.angle_min) / scan.angle_increment).round() as usize;
        let r = scan
            .ranges
            .get(beam)
            .copied()
            .filter(|r| r.is_finite() && *r > 0.0)
            .unwrap_or(scan.range_max)
            .min(scan.range_max)
            // The number's circle stays inside the square.
            .min(half - 0.6);
        let (ex, ey) = px(world([r * a.cos(), r * a.sin()]));
        let (lx, ly) = px(world([(r + 0.5) * a.cos(), (r + 0.5) * a.sin()]));
        let _ = writeln!(
            out,
            r#"<line x1="{rx:.1}" y1="{ry:.1}" x2="{ex:.1}" y2="{ey:.1}" stroke="{colour}" stroke-width="2.5" stroke-dasharray="6 3"/><circle cx="{lx:.1}" cy="{ly:.1}" r="9" fill="white" stroke="{colour}" stroke-width="2"/><text x="{lx:.1}" y="{:.1}" font-size="12" text-anchor="middle" fill="{colour}">{}</text>"#,
            ly + 4.0,
            k + 1
        );
    }
    out.push_str("</g>\n");
}

/// The chosen directions' variation rate and entropy as two bar groups.
fn draw_chosen_bars(out: &mut String, chosen: &[usize], numbers: &EcNumbers, max_h: f32) {
    let top = TITLE_H + 30.0;
    let h = 190.0;
    let group_w = RIGHT_W / 2.0 - 30.0;
    let max_v = chosen
        .iter()
        .map(|&d| numbers.variation[d])
        .fold(0.0f32, f32::max)
        .max(1e-6);
    let groups: [(&str, Vec<f32>, f32); 2] = [
        (
            "Variation rate",
            chosen.iter().map(|&d| numbers.variation[d]).collect(),
            max_v,
        ),
        (
            "Entropy",
            chosen.iter().map(|&d| numbers.entropy[d]).collect(),
            max_h,
        ),
    ];
    for (g, (name, values, scale)) in groups.iter().enumerate() {
        let x0 = RIGHT_X + g as f32 * (group_w + 60.0);
        let _ = writeln!(
            out,
            r#"<text x="{x0:.1}" y="{:.1}" font-size="13">{name} of the numbered directions</text><path d="M{x0:.1} {top:.1}V{:.1}H{:.1}" fill="none" stroke="black"/>"#,
            top - 10.0,
            top + h,
            x0 + group_w
        );
        let slot = group_w / values.len().max(1) as f32;
        for (k, &v) in values.iter().enumerate() {
            let bar_h = (v / scale).clamp(0.0, 1.0) * h;
            let bx = x0 + slot * k as f32 + slot * 0.2;
            let colour = CHOSEN[k % CHOSEN.len()];
            let _ = writeln!(
                out,
                r#"<rect x="{bx:.1}" y="{:.1}" width="{:.1}" height="{bar_h:.1}" fill="{colour}"/><text x="{:.1}" y="{:.1}" font-size="10" text-anchor="middle">{v:.3}</text><text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text>"#,
                top + h - bar_h,
                slot * 0.6,
                bx + slot * 0.3,
                top + h - bar_h - 4.0,
                bx + slot * 0.3,
                top + h + 15.0,
                k + 1
            );
        }
    }
}

/// All directions' values as spokes around a centre, longest `radius` at `max`; the chosen
/// directions in their colours, numbered.
fn draw_rose(
    out: &mut String,
    title: &str,
    centre: [f32; 2],
    values: &[f32],
    max: f32,
    angles: &[f32],
    chosen: &[usize],
) {
    let radius = 100.0;
    let [cx, cy] = centre;
    let _ = writeln!(
        out,
        r##"<text x="{:.1}" y="{:.1}" font-size="12" text-anchor="middle">{}</text><circle cx="{cx:.1}" cy="{cy:.1}" r="{radius}" fill="none" stroke="#ccc"/><circle cx="{cx:.1}" cy="{cy:.1}" r="4" fill="black"/>"##,
        cx,
        cy - radius - 12.0,
        xml_escape(title)
    );
    for (d, (&v, &a)) in values.iter().zip(angles).enumerate() {
        let len = if max > 0.0 {
            (v / max).clamp(0.0, 1.0) * radius
        } else {
            0.0
        };
        // Robot frame: x forward drawn upwards, y (left) drawn to the left.
        let (dx, dy) = (-a.sin(), -a.cos());
        let pick = chosen.iter().position(|&c| c == d);
        let colour = pick.map_or("#666", |k| CHOSEN[k % CHOSEN.len()]);
        let width = if pick.is_some() { 4.0 } else { 2.0 };
        let _ = writeln!(
            out,
            r#"<line x1="{cx:.1}" y1="{cy:.1}" x2="{:.1}" y2="{:.1}" stroke="{colour}" stroke-width="{width}"/>"#,
            cx + dx * len,
            cy + dy * len
        );
        if let Some(k) = pick {
            let _ = writeln!(
                out,
                r#"<text x="{:.1}" y="{:.1}" font-size="11" text-anchor="middle" fill="{colour}">{}</text>"#,
                cx + dx * (radius + 10.0),
                cy + dy * (radius + 10.0) + 4.0,
                k + 1
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_are_the_metrics_of_the_scan_and_the_drawing_numbers_the_directions() {
        // A 4 m round room with a pillar straight ahead (beam 256 of 512, angle 0).
        let mut ranges = vec![4.0f32; 512];
        ranges[256] = 1.0;
        let scan = ScanView {
            ranges: &ranges,
            angle_min: -std::f32::consts::PI,
            angle_increment: std::f32::consts::TAU / 512.0,
            range_max: 25.0,
        };
        let config = EcConfig::paper();
        let scene = EcScene {
            title: "room <pillar>",
            walls: &[],
            pose: [1.0, 2.0, 0.5],
            footprint: Footprint::default(),
            pedestrians: &[([2.0, 2.0], 0.25)],
            scan,
            chosen: &[18, 9, 0],
            view_m: 5.0,
        };
        let (svg, numbers) = ec_scene_svg(&scene, &config).unwrap();
        let mut expected = [0.0f32; 72];
        features_from_scan(&scan, &config, &mut expected).unwrap();
        assert_eq!(numbers.variation, expected[..36]);
        assert_eq!(numbers.entropy, expected[36..]);
        // Direction 18 is straight ahead and sees the pillar.
        assert!(numbers.angles[18].abs() < 1e-6);
        assert!(numbers.variation[18] > 10.0 * numbers.variation[9]);
        assert!(svg.contains("room &lt;pillar&gt;"));
        // Three numbered rays on the map, three of 36 spokes per rose highlighted.
        assert_eq!(svg.matches("stroke-dasharray=\"6 3\"").count(), 3);
        assert_eq!(svg.matches("stroke-width=\"4\"").count(), 6);
        assert_eq!(svg.matches("<line x1=").count(), 1 + 3 + 72);
        // Every beam returns inside range_max: 512 scan points.
        assert_eq!(svg.matches(r#"r="1.6""#).count(), 512);
        assert!(crate::figure::svg_to_png(&svg).is_ok());
        let bad = EcScene {
            chosen: &[36],
            ..scene
        };
        let err = ec_scene_svg(&bad, &config).unwrap_err();
        assert!(err.to_string().contains("direction 36"), "{err}");
    }
}
