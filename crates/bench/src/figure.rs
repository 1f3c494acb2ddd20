//! Trajectories drawn on the map as SVG (the layout of the paper's Fig. 7), and the same
//! drawing rasterised to PNG.

use nav_plan::explored::MemorySnapshot;
use nav_sim::render::xml_escape;
use nav_sim::walls::WallBox;
use std::fmt::Write;

/// The opening of a white `width` x `height` SVG chart with `title` in its top-left corner;
/// the caller appends the drawing and `</svg>`.
pub fn titled_svg_start(width: f32, height: f32, title: &str) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{width:.0}" height="{height:.0}" viewBox="0 0 {width:.0} {height:.0}" font-family="sans-serif">"#
    );
    let _ = writeln!(
        out,
        r#"<rect width="100%" height="100%" fill="white"/><text x="8" y="20" font-size="16">{}</text>"#,
        xml_escape(title)
    );
    out
}

/// One robot trajectory to draw.
#[derive(Debug, Clone, Copy)]
pub struct DrawnPath<'a> {
    /// Robot positions `(x, y)` in metres, in order.
    pub points: &'a [[f32; 2]],
    /// Whether the run reached the goal (drawn solid) or not (drawn dashed).
    pub success: bool,
    /// Positions where the robot crashed (drawn as red crosses).
    pub crashes: &'a [[f32; 2]],
}

/// What goes on one figure.
#[derive(Debug, Clone, Copy)]
pub struct TrajectoryFigure<'a> {
    /// Title written above the map.
    pub title: &'a str,
    /// Wall boxes of the map.
    pub walls: &'a [WallBox],
    /// Bottom-left and top-right corners of the drawn area in metres.
    pub view: [[f32; 2]; 2],
    /// Robot start.
    pub start: [f32; 2],
    /// Goal and its radius in metres.
    pub goal: ([f32; 2], f32),
    /// Trajectories, each in its own colour.
    pub paths: &'a [DrawnPath<'a>],
    /// A scan memory to draw under the paths: its wall cells in orange, its route as a dotted
    /// black line.
    pub memory: Option<&'a MemorySnapshot>,
}

/// Pixels per metre of the drawing, chosen so the longer side is about 1000 px.
fn scale(view: [[f32; 2]; 2]) -> f32 {
    let w = (view[1][0] - view[0][0]).max(1e-3);
    let h = (view[1][1] - view[0][1]).max(1e-3);
    1000.0 / w.max(h)
}

/// Ten distinct colours (the Tableau 10 palette).
const COLOURS: [&str; 10] = [
    "#4e79a7", "#f28e2b", "#59a14f", "#e15759", "#76b7b2", "#edc948", "#b07aa1", "#ff9da7",
    "#9c755f", "#bab0ac",
];

/// The figure as a standalone SVG document: walls in grey, start as a green disc, the goal
/// as a blue ring of the goal radius, one coloured polyline per path, crashes as red crosses.
pub fn trajectory_svg(fig: &TrajectoryFigure<'_>) -> String {
    let s = scale(fig.view);
    let [lo, hi] = fig.view;
    let width = (hi[0] - lo[0]) * s;
    let height = (hi[1] - lo[1]) * s;
    let title_h = 28.0;
    // Map metres to pixels; y grows downwards in SVG.
    let px = |p: [f32; 2]| ((p[0] - lo[0]) * s, title_h + (hi[1] - p[1]) * s);
    let mut out = String::new();
    let _ = writeln!(
        out,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{:.0}" height="{:.0}" viewBox="0 0 {width:.1} {:.1}">"#,
        width,
        height + title_h,
        height + title_h
    );
    let _ = writeln!(
        out,
        r#"<rect width="100%" height="100%" fill="white"/><text x="8" y="20" font-family="sans-serif" font-size="16">{}</text>"#,
        xml_escape(fig.title)
    );
    out.push_str(r##"<g fill="#555" stroke="none">"##);
    for b in fig.walls {
        if b.max[0] < lo[0] || b.min[0] > hi[0] || b.max[1] < lo[1] || b.min[1] > hi[1] {
            continue;
        }
        let (x, y) = px([b.min[0], b.max[1]]);
        let _ = write!(
            out,
            r#"<rect x="{x:.2}" y="{y:.2}" width="{:.2}" height="{:.2}"/>"#,
            (b.max[0] - b.min[0]) * s,
            (b.max[1] - b.min[1]) * s
        );
    }
    out.push_str("</g>\n");
    if let Some(memory) = fig.memory {
        let side = memory.cell_m * s;
        out.push_str(r##"<g fill="#f28e2b" fill-opacity="0.6" stroke="none">"##);
        for &w in &memory.walls {
            if w[0] < lo[0] || w[0] > hi[0] || w[1] < lo[1] || w[1] > hi[1] {
                continue;
            }
            let (x, y) = px(w);
            let _ = write!(
                out,
                r#"<rect x="{:.2}" y="{:.2}" width="{side:.2}" height="{side:.2}"/>"#,
                x - 0.5 * side,
                y - 0.5 * side
            );
        }
        out.push_str("</g>\n");
        if !memory.route.is_empty() {
            out.push_str(r##"<polyline fill="none" stroke="#111" stroke-width="1.5" stroke-dasharray="2 3" points=""##);
            for &p in &memory.route {
                let (x, y) = px(p);
                let _ = write!(out, "{x:.1},{y:.1} ");
            }
            out.push_str("\"/>\n");
        }
    }
    for (i, path) in fig.paths.iter().enumerate() {
        let colour = COLOURS[i % COLOURS.len()];
        let dash = if path.success {
            ""
        } else {
            r#" stroke-dasharray="6 4""#
        };
        out.push_str(r#"<polyline fill="none" stroke-width="2" stroke-opacity="0.85""#);
        let _ = write!(out, r#" stroke="{colour}"{dash} points=""#);
        for &p in path.points {
            let (x, y) = px(p);
            let _ = write!(out, "{x:.1},{y:.1} ");
        }
        out.push_str("\"/>\n");
        for &c in path.crashes {
            let (x, y) = px(c);
            let _ = writeln!(
                out,
                r##"<path d="M{:.1} {:.1}L{:.1} {:.1}M{:.1} {:.1}L{:.1} {:.1}" stroke="#d00" stroke-width="2"/>"##,
                x - 5.0,
                y - 5.0,
                x + 5.0,
                y + 5.0,
                x - 5.0,
                y + 5.0,
                x + 5.0,
                y - 5.0
            );
        }
    }
    let (sx, sy) = px(fig.start);
    let _ = writeln!(
        out,
        r##"<circle cx="{sx:.1}" cy="{sy:.1}" r="7" fill="#2a2" stroke="black"/>"##
    );
    let (gx, gy) = px(fig.goal.0);
    let _ = writeln!(
        out,
        r##"<circle cx="{gx:.1}" cy="{gy:.1}" r="{:.1}" fill="none" stroke="#03c" stroke-width="3"/>"##,
        (fig.goal.1 * s).max(4.0)
    );
    out.push_str("</svg>\n");
    out
}

/// The bounding box of the points, grown by `margin` metres on every side.
pub fn bounding_view(points: impl IntoIterator<Item = [f32; 2]>, margin: f32) -> [[f32; 2]; 2] {
    let mut lo = [f32::INFINITY; 2];
    let mut hi = [f32::NEG_INFINITY; 2];
    for p in points {
        if p[0].is_finite() && p[1].is_finite() {
            for k in 0..2 {
                lo[k] = lo[k].min(p[k]);
                hi[k] = hi[k].max(p[k]);
            }
        }
    }
    if lo[0] > hi[0] {
        return [[0.0, 0.0], [1.0, 1.0]];
    }
    [
        [lo[0] - margin, lo[1] - margin],
        [hi[0] + margin, hi[1] + margin],
    ]
}

/// Why an SVG drawing could not be rasterised.
#[derive(Debug, thiserror::Error)]
pub enum PngError {
    /// The SVG text does not parse.
    #[error("the drawing is not valid SVG: {0}")]
    Svg(String),
    /// The drawing has no area, or is too large to allocate.
    #[error("the drawing's size {0} x {1} px cannot be rasterised")]
    Size(u32, u32),
    /// PNG encoding failed.
    #[error("PNG encoding failed: {0}")]
    Encode(String),
}

/// The font the PNGs' text is drawn in: DejaVu Sans, bundled (licence in
/// `crates/bench/fonts/LICENSE-DejaVu`) so that every machine draws the same pixels.
const FONT: &[u8] = include_bytes!("../fonts/DejaVuSans.ttf");

/// Its family name, which stands for every generic family the figures name.
const FONT_FAMILY: &str = "DejaVu Sans";

/// The SVG options of [`svg_to_png`]: the bundled font and nothing of the system's, made once.
static OPTIONS: std::sync::LazyLock<resvg::usvg::Options<'static>> =
    std::sync::LazyLock::new(|| {
        let mut options = resvg::usvg::Options {
            font_family: FONT_FAMILY.to_string(),
            ..resvg::usvg::Options::default()
        };
        let fonts = options.fontdb_mut();
        fonts.load_font_data(FONT.to_vec());
        fonts.set_sans_serif_family(FONT_FAMILY);
        fonts.set_serif_family(FONT_FAMILY);
        fonts.set_monospace_family(FONT_FAMILY);
        options
    });

/// Rasterises SVG text (as [`trajectory_svg`] writes it) to PNG bytes at its own size, its
/// text (titles, axis labels, legends) in the bundled font.
pub fn svg_to_png(svg: &str) -> Result<Vec<u8>, PngError> {
    use resvg::{tiny_skia, usvg};
    let tree = usvg::Tree::from_str(svg, &OPTIONS).map_err(|e| PngError::Svg(e.to_string()))?;
    let size = tree.size().to_int_size();
    let mut pixmap = tiny_skia::Pixmap::new(size.width(), size.height())
        .ok_or(PngError::Size(size.width(), size.height()))?;
    resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
    pixmap
        .encode_png()
        .map_err(|e| PngError::Encode(e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn png_is_the_drawing_rasterised() {
        let svg = trajectory_svg(&TrajectoryFigure {
            title: "t",
            walls: &[WallBox {
                min: [0.0, 0.0],
                max: [10.0, 1.0],
            }],
            view: [[0.0, 0.0], [10.0, 5.0]],
            start: [1.0, 2.0],
            goal: ([9.0, 4.0], 0.5),
            paths: &[],
            memory: None,
        });
        let png = svg_to_png(&svg).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        // Width and height (big-endian, in the IHDR chunk) are the SVG's own, to a pixel.
        let attribute = |name: &str| -> f32 {
            let start = svg.find(&format!(" {name}=\"")).unwrap() + name.len() + 3;
            let end = start + svg[start..].find('"').unwrap();
            svg[start..end].parse().unwrap()
        };
        let width = u32::from_be_bytes(png[16..20].try_into().unwrap()) as f32;
        let height = u32::from_be_bytes(png[20..24].try_into().unwrap()) as f32;
        assert!((width - attribute("width")).abs() <= 1.0, "{width}");
        assert!((height - attribute("height")).abs() <= 1.0, "{height}");
        assert!(matches!(svg_to_png("<svg"), Err(PngError::Svg(_))));
    }

    #[test]
    fn png_text_is_drawn_in_the_bundled_font() {
        let page = |text: &str| {
            format!(
                r#"<svg xmlns="http://www.w3.org/2000/svg" width="120" height="30" font-family="sans-serif"><rect width="100%" height="100%" fill="white"/><text x="4" y="20" font-size="16">{text}</text></svg>"#
            )
        };
        let dark_pixels = |svg: &str| {
            use resvg::{tiny_skia, usvg};
            let tree = usvg::Tree::from_str(svg, &OPTIONS).unwrap();
            let mut pixmap = tiny_skia::Pixmap::new(120, 30).unwrap();
            resvg::render(&tree, tiny_skia::Transform::default(), &mut pixmap.as_mut());
            pixmap.pixels().iter().filter(|p| p.red() < 128).count()
        };
        assert_eq!(dark_pixels(&page("")), 0);
        let title = dark_pixels(&page("EC-HRL 95 %"));
        assert!(title > 50, "{title} dark pixels");
        // Serif and monospace requests fall back to the same bundled font.
        let serif = page("EC-HRL 95 %").replace("sans-serif", "serif");
        assert_eq!(dark_pixels(&serif), title);
    }

    #[test]
    fn svg_has_walls_paths_start_and_goal_in_pixel_space() {
        let walls = [WallBox {
            min: [0.0, 0.0],
            max: [10.0, 1.0],
        }];
        let points = [[1.0, 2.0], [5.0, 2.0], [9.0, 9.0]];
        let paths = [
            DrawnPath {
                points: &points,
                success: true,
                crashes: &[],
            },
            DrawnPath {
                points: &points[..2],
                success: false,
                crashes: &[[5.0, 2.0]],
            },
        ];
        let svg = trajectory_svg(&TrajectoryFigure {
            title: "DWA <corridor>",
            walls: &walls,
            view: [[0.0, 0.0], [10.0, 10.0]],
            start: [1.0, 2.0],
            goal: ([9.0, 9.0], 1.0),
            paths: &paths,
            memory: None,
        });
        assert!(svg.starts_with("<svg"));
        assert!(svg.trim_end().ends_with("</svg>"));
        assert!(svg.contains("DWA &lt;corridor&gt;"));
        // 100 px per metre: the wall spans x 0..1000, y 928..1028 (28 px title band).
        assert!(svg.contains(r#"<rect x="0.00" y="928.00" width="1000.00" height="100.00"/>"#));
        assert_eq!(svg.matches("<polyline").count(), 2);
        assert_eq!(svg.matches("stroke-dasharray").count(), 1);
        assert!(svg.contains("100.0,828.0 500.0,828.0 900.0,128.0"));
        assert!(svg.contains(r#"r="100.0""#), "goal ring of 1 m");
    }

    #[test]
    fn a_memory_is_drawn_as_wall_cells_and_a_dotted_route() {
        let memory = MemorySnapshot {
            walls: vec![[5.05, 5.05], [5.05, 5.15], [50.0, 50.0]],
            cell_m: 0.1,
            route: vec![[1.0, 2.0], [4.0, 2.0]],
        };
        let svg = trajectory_svg(&TrajectoryFigure {
            title: "m",
            walls: &[],
            view: [[0.0, 0.0], [10.0, 10.0]],
            start: [1.0, 2.0],
            goal: ([9.0, 9.0], 1.0),
            paths: &[],
            memory: Some(&memory),
        });
        // 100 px per metre: a 10 px square centred on (505, 28 + 495); the cell outside the
        // view is left out.
        assert!(svg.contains(r#"<rect x="500.00" y="518.00" width="10.00" height="10.00"/>"#));
        assert_eq!(svg.matches(r#"width="10.00""#).count(), 2);
        assert!(svg.contains(r#"stroke-dasharray="2 3" points="100.0,828.0 400.0,828.0 ""#));
    }

    #[test]
    fn bounding_view_ignores_non_finite_points() {
        let v = bounding_view([[1.0, 2.0], [f32::NAN, 0.0], [3.0, -1.0]], 0.5);
        assert_eq!(v, [[0.5, -1.5], [3.5, 2.5]]);
        assert_eq!(bounding_view([], 1.0), [[0.0, 0.0], [1.0, 1.0]]);
    }
}
