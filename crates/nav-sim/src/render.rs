//! Pictures of maps and runs as hand-written SVG: walls as merged boxes, the robot with its
//! footprint, pedestrians, LiDAR rays, the goal, pedestrian routes and trajectories.
//!
//! Coordinates are metres in the map frame; the picture flips y so that north is up.

use std::fmt::Write as _;
use std::path::Path;

use crate::footprint::Footprint;
use crate::lidar::{Disc, LaserScan};
use crate::walls::merge_wall_boxes;
use nav_plan::grid::OccupancyGrid;

/// A polyline drawn in one colour with a legend label.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trajectory<'a> {
    /// Points in metres.
    pub points: &'a [[f32; 2]],
    /// Any SVG colour (`"#d62728"`, `"blue"`).
    pub colour: &'a str,
    /// Legend text.
    pub label: &'a str,
}

/// What to draw on top of the map; every part is optional.
#[derive(Debug, Clone, Default)]
pub struct Scene<'a> {
    /// The robot's pose (x, y, heading) and outline.
    pub robot: Option<([f32; 3], Footprint)>,
    /// The goal and its radius.
    pub goal: Option<([f32; 2], f32)>,
    /// Pedestrians.
    pub pedestrians: &'a [Disc],
    /// A scan taken at the robot's pose (every 4th ray is drawn).
    pub scan: Option<&'a LaserScan>,
    /// Pedestrian routes (start to goal), drawn as dashed arrows.
    pub routes: &'a [([f32; 2], [f32; 2])],
    /// Trajectories of runs, with a legend.
    pub trajectories: &'a [Trajectory<'a>],
    /// A title written at the top.
    pub title: &'a str,
}

/// The SVG text of `scene` over `grid`, `pixels_per_metre` wide.
pub fn render_svg(grid: &OccupancyGrid, scene: &Scene, pixels_per_metre: f32) -> String {
    let [ox, oy] = grid.origin();
    let [ex, ey] = grid.extent();
    let (wpx, hpx) = (ex * pixels_per_metre, ey * pixels_per_metre);
    let mut s = String::new();
    // Writing to a String cannot fail.
    let _ = writeln!(
        s,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{wpx:.0}" height="{hpx:.0}" viewBox="{ox} {} {ex} {ey}">"#,
        -(oy + ey)
    );
    let _ = writeln!(
        s,
        r#"<rect x="{ox}" y="{}" width="{ex}" height="{ey}" fill="white"/><g transform="scale(1,-1)">"#,
        -(oy + ey)
    );
    let _ = write!(s, r##"<path fill="#333" d=""##);
    for b in merge_wall_boxes(grid) {
        let _ = write!(
            s,
            "M{:.3} {:.3}h{:.3}v{:.3}h{:.3}z",
            b.min[0],
            b.min[1],
            b.max[0] - b.min[0],
            b.max[1] - b.min[1],
            b.min[0] - b.max[0]
        );
    }
    let _ = writeln!(s, r#""/>"#);
    let line = 0.08;
    for &(a, b) in scene.routes {
        let _ = writeln!(
            s,
            r##"<line x1="{}" y1="{}" x2="{}" y2="{}" stroke="#9467bd" stroke-width="{line}" stroke-dasharray="0.4 0.3"/><circle cx="{}" cy="{}" r="0.3" fill="#9467bd"/><circle cx="{}" cy="{}" r="0.2" fill="none" stroke="#9467bd" stroke-width="{line}"/>"##,
            a[0], a[1], b[0], b[1], a[0], a[1], b[0], b[1]
        );
    }
    if let (Some(scan), Some((pose, _))) = (scene.scan, scene.robot) {
        let _ = write!(s, r##"<path stroke="#ff7f0e" stroke-width="0.02" d=""##);
        for (i, &r) in scan.ranges.iter().enumerate().step_by(4) {
            let a = pose[2] + scan.angle(i);
            let _ = write!(
                s,
                "M{:.3} {:.3}L{:.3} {:.3}",
                pose[0],
                pose[1],
                pose[0] + r * a.cos(),
                pose[1] + r * a.sin()
            );
        }
        let _ = writeln!(s, r#""/>"#);
    }
    for t in scene.trajectories {
        let pts: Vec<String> = t
            .points
            .iter()
            .map(|p| format!("{:.2},{:.2}", p[0], p[1]))
            .collect();
        let _ = writeln!(
            s,
            r#"<polyline points="{}" fill="none" stroke="{}" stroke-width="{}"/>"#,
            pts.join(" "),
            t.colour,
            line * 1.5
        );
    }
    for p in scene.pedestrians {
        let _ = writeln!(
            s,
            r##"<circle cx="{}" cy="{}" r="{}" fill="#1f77b4"/>"##,
            p.center[0], p.center[1], p.radius
        );
    }
    if let Some((g, r)) = scene.goal {
        let _ = writeln!(
            s,
            r##"<circle cx="{}" cy="{}" r="{r}" fill="#2ca02c" fill-opacity="0.35" stroke="#2ca02c" stroke-width="{line}"/>"##,
            g[0], g[1]
        );
    }
    if let Some((pose, fp)) = scene.robot {
        let deg = pose[2].to_degrees();
        let body = match fp {
            Footprint::Rectangle {
                x_min,
                x_max,
                y_min,
                y_max,
            } => format!(
                r#"<rect x="{x_min}" y="{y_min}" width="{}" height="{}"/>"#,
                x_max - x_min,
                y_max - y_min
            ),
            Footprint::Circle { radius } => format!(r#"<circle r="{radius}"/>"#),
        };
        let _ = writeln!(
            s,
            r##"<g transform="translate({} {}) rotate({deg})" fill="#d62728" fill-opacity="0.6" stroke="#d62728" stroke-width="0.04">{body}<line x1="0" y1="0" x2="0.6" y2="0" stroke="black"/></g>"##,
            pose[0], pose[1]
        );
    }
    let _ = writeln!(s, "</g>");
    let font = (ey / 40.0).max(0.5);
    let _ = writeln!(
        s,
        r#"<text x="{}" y="{}" font-size="{font}" font-family="sans-serif">{}</text>"#,
        ox + font,
        -(oy + ey) + 1.3 * font,
        xml_escape(scene.title)
    );
    for (k, t) in scene.trajectories.iter().enumerate() {
        let y = -(oy + ey) + (2.6 + 1.2 * k as f32) * font;
        let _ = writeln!(
            s,
            r#"<rect x="{}" y="{}" width="{font}" height="{}" fill="{}"/><text x="{}" y="{y}" font-size="{}" font-family="sans-serif">{}</text>"#,
            ox + font,
            y - 0.7 * font,
            0.6 * font,
            t.colour,
            ox + 2.4 * font,
            0.9 * font,
            xml_escape(t.label)
        );
    }
    s.push_str("</svg>\n");
    s
}

/// `text` with the characters that XML reserves in text content escaped.
pub fn xml_escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Writes `svg` to `path` atomically (a temporary file next to it, then a rename).
pub fn write_svg(path: &Path, svg: &str) -> std::io::Result<()> {
    let mut tmp = path.as_os_str().to_owned();
    tmp.push(".tmp");
    let tmp = std::path::PathBuf::from(tmp);
    std::fs::write(&tmp, svg)?;
    std::fs::rename(&tmp, path)
}
