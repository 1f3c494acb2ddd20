//! Test runs as animated GIFs: the map, the robot's footprint and trail, the scan, the
//! pedestrians and, for a hierarchy, the high level's skill weights as five bars.
//!
//! Frames are drawn straight into a palette-indexed canvas (no anti-aliasing, so every
//! colour is one palette entry), and each frame after the first stores only the rectangle
//! that changed, with unchanged pixels transparent: a 1000-step run at a frame every second
//! step comes to a few hundred kilobytes to a few megabytes.
//!
//! The weight bars (top right, in the order collision, progress, speed, smoothness,
//! safety) span 0 to 0.2, the range of a skill weight.

use crate::navsim::ScenarioEnv;
use crate::scenario::ScenarioLayout;
use nav_sim::footprint::Footprint;

/// What one frame shows, in the map frame.
#[derive(Debug, Clone, PartialEq)]
pub struct AnimationFrame {
    /// The robot's pose `(x, y, heading)`.
    pub pose: [f32; 3],
    /// Pedestrians: centre and radius.
    pub pedestrians: Vec<([f32; 2], f32)>,
    /// Scan returns (beams shorter than the range limit), in the map frame.
    pub scan_points: Vec<[f32; 2]>,
    /// The high level's skill weights, for a hierarchy.
    pub weights: Option<[f32; 5]>,
    /// The robot crashed in the step that led to this frame.
    pub crashed: bool,
}

impl AnimationFrame {
    /// The current state of `env`, with the controller's `weights`.
    pub fn of(env: &ScenarioEnv, weights: Option<[f32; 5]>, crashed: bool) -> Self {
        let pose = crate::runner::EvalEnv::robot_pose(env);
        let scan = &crate::runner::EvalEnv::observation(env).scan;
        let (sin, cos) = pose[2].sin_cos();
        let scan_points = scan
            .ranges
            .iter()
            .enumerate()
            .filter(|(_, r)| **r < scan.range_max)
            .map(|(i, &r)| {
                let a = scan.angle(i);
                let (x, y) = (r * a.cos(), r * a.sin());
                [pose[0] + cos * x - sin * y, pose[1] + sin * x + cos * y]
            })
            .collect();
        Self {
            pose,
            pedestrians: env
                .env()
                .pedestrians()
                .iter()
                .map(|p| (p.position, p.radius))
                .collect(),
            scan_points,
            weights,
            crashed,
        }
    }
}

/// A simulator whose state can be drawn as an [`AnimationFrame`].
pub trait Animated {
    /// The current state, with the controller's skill `weights` and whether the last step
    /// crashed.
    fn frame(&self, weights: Option<[f32; 5]>, crashed: bool) -> AnimationFrame;
    /// The robot's outline.
    fn footprint(&self) -> Footprint;
}

impl Animated for ScenarioEnv {
    fn frame(&self, weights: Option<[f32; 5]>, crashed: bool) -> AnimationFrame {
        AnimationFrame::of(self, weights, crashed)
    }

    fn footprint(&self) -> Footprint {
        self.env().config().footprint
    }
}

/// Settings of an animation.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AnimationStyle {
    /// One frame per this many simulator steps (at least 1).
    pub steps_per_frame: usize,
    /// Display time of a frame, in hundredths of a second.
    pub delay_cs: u16,
    /// Pixels of the longer side of the frame.
    pub size_px: u32,
    /// Metres around the trajectory that the view keeps.
    pub margin_m: f32,
}

impl Default for AnimationStyle {
    /// A frame every 2 steps of 0.2 s shown for 0.1 s (4x real time), 560 px, 5 m margin.
    fn default() -> Self {
        Self {
            steps_per_frame: 2,
            delay_cs: 10,
            size_px: 560,
            margin_m: 5.0,
        }
    }
}

/// Why an animation could not be written.
#[derive(Debug, thiserror::Error)]
pub enum AnimationError {
    /// There is nothing to draw.
    #[error("an animation needs at least one frame")]
    NoFrames,
    /// The GIF encoder failed.
    #[error("GIF encoding: {0}")]
    Encode(#[from] gif::EncodingError),
}

/// Palette entries.
const BACKGROUND: u8 = 0;
const WALL: u8 = 1;
const TRAIL: u8 = 2;
const ROBOT: u8 = 3;
const OUTLINE: u8 = 4;
const SCAN: u8 = 5;
const PEDESTRIAN: u8 = 6;
const GOAL: u8 = 7;
const START: u8 = 8;
const CRASH: u8 = 9;
const BAR_FRAME: u8 = 10;
const BARS: [u8; 5] = [11, 12, 13, 14, 15];
const TRANSPARENT: u8 = 16;
/// RGB of each entry, in the order of the constants above (32 entries: a 5-bit table).
const PALETTE: [[u8; 3]; 32] = {
    let mut p = [[0u8; 3]; 32];
    p[0] = [255, 255, 255];
    p[1] = [85, 85, 85];
    p[2] = [78, 121, 167];
    p[3] = [158, 202, 225];
    p[4] = [0, 0, 0];
    p[5] = [214, 39, 40];
    p[6] = [245, 197, 66];
    p[7] = [0, 51, 204];
    p[8] = [34, 170, 34];
    p[9] = [200, 0, 0];
    p[10] = [160, 160, 160];
    p[11] = [225, 87, 89];
    p[12] = [89, 161, 79];
    p[13] = [242, 142, 43];
    p[14] = [118, 183, 178];
    p[15] = [176, 122, 161];
    p[16] = [255, 0, 255];
    p
};

/// A palette-indexed canvas with a map-to-pixel transform.
struct Canvas {
    width: usize,
    height: usize,
    pixels: Vec<u8>,
    origin: [f32; 2],
    top: f32,
    scale: f32,
}

impl Canvas {
    fn px(&self, p: [f32; 2]) -> (f32, f32) {
        (
            (p[0] - self.origin[0]) * self.scale,
            (self.top - p[1]) * self.scale,
        )
    }

    fn set(&mut self, x: i64, y: i64, colour: u8) {
        if x >= 0 && y >= 0 && (x as usize) < self.width && (y as usize) < self.height {
            self.pixels[y as usize * self.width + x as usize] = colour;
        }
    }

    fn fill_rect(&mut self, x0: f32, y0: f32, x1: f32, y1: f32, colour: u8) {
        let (xa, xb) = (x0.min(x1).floor() as i64, x0.max(x1).ceil() as i64);
        let (ya, yb) = (y0.min(y1).floor() as i64, y0.max(y1).ceil() as i64);
        for y in ya.max(0)..yb.min(self.height as i64) {
            for x in xa.max(0)..xb.min(self.width as i64) {
                self.set(x, y, colour);
            }
        }
    }

    fn disc(&mut self, c: (f32, f32), r: f32, colour: u8) {
        let r = r.max(1.0);
        let (xa, xb) = ((c.0 - r).floor() as i64, (c.0 + r).ceil() as i64);
        let (ya, yb) = ((c.1 - r).floor() as i64, (c.1 + r).ceil() as i64);
        for y in ya..=yb {
            for x in xa..=xb {
                let (dx, dy) = (x as f32 + 0.5 - c.0, y as f32 + 0.5 - c.1);
                if dx * dx + dy * dy <= r * r {
                    self.set(x, y, colour);
                }
            }
        }
    }

    fn line(&mut self, a: (f32, f32), b: (f32, f32), colour: u8) {
        let steps = (b.0 - a.0).abs().max((b.1 - a.1).abs()).ceil().max(1.0) as usize;
        for k in 0..=steps {
            let t = k as f32 / steps as f32;
            let x = a.0 + (b.0 - a.0) * t;
            let y = a.1 + (b.1 - a.1) * t;
            self.set(x.floor() as i64, y.floor() as i64, colour);
        }
    }

    /// Fills a convex polygon (pixel centres inside every edge's half-plane).
    fn convex(&mut self, corners: &[(f32, f32)], colour: u8) {
        let (mut xa, mut xb, mut ya, mut yb) = (f32::MAX, f32::MIN, f32::MAX, f32::MIN);
        for &(x, y) in corners {
            (xa, xb, ya, yb) = (xa.min(x), xb.max(x), ya.min(y), yb.max(y));
        }
        let area: f32 = (0..corners.len())
            .map(|i| {
                let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
                a.0 * b.1 - b.0 * a.1
            })
            .sum();
        let sign = area.signum();
        for y in ya.floor() as i64..=yb.ceil() as i64 {
            for x in xa.floor() as i64..=xb.ceil() as i64 {
                let p = (x as f32 + 0.5, y as f32 + 0.5);
                let inside = (0..corners.len()).all(|i| {
                    let (a, b) = (corners[i], corners[(i + 1) % corners.len()]);
                    sign * ((b.0 - a.0) * (p.1 - a.1) - (b.1 - a.1) * (p.0 - a.0)) >= 0.0
                });
                if inside {
                    self.set(x, y, colour);
                }
            }
        }
        for i in 0..corners.len() {
            self.line(corners[i], corners[(i + 1) % corners.len()], OUTLINE);
        }
    }
}

/// The view: the trajectory's bounding box grown by the margin, inside the map.
fn view(layout: &ScenarioLayout<'_>, frames: &[AnimationFrame], margin: f32) -> [[f32; 2]; 2] {
    let mut lo = [
        layout.start[0].min(layout.goal[0]),
        layout.start[1].min(layout.goal[1]),
    ];
    let mut hi = [
        layout.start[0].max(layout.goal[0]),
        layout.start[1].max(layout.goal[1]),
    ];
    for f in frames {
        for k in 0..2 {
            lo[k] = lo[k].min(f.pose[k]);
            hi[k] = hi[k].max(f.pose[k]);
        }
    }
    let [map_lo, map_hi] = layout.extent;
    [
        [
            (lo[0] - margin).max(map_lo[0]),
            (lo[1] - margin).max(map_lo[1]),
        ],
        [
            (hi[0] + margin).min(map_hi[0]),
            (hi[1] + margin).min(map_hi[1]),
        ],
    ]
}

/// The frames as an animated GIF (looping), drawn on the scenario's map.
pub fn animation_gif(
    layout: &ScenarioLayout<'_>,
    footprint: &Footprint,
    frames: &[AnimationFrame],
    style: &AnimationStyle,
) -> Result<Vec<u8>, AnimationError> {
    if frames.is_empty() {
        return Err(AnimationError::NoFrames);
    }
    let [lo, hi] = view(layout, frames, style.margin_m);
    let span = (hi[0] - lo[0]).max(hi[1] - lo[1]).max(1.0);
    let scale = style.size_px.clamp(64, 4096) as f32 / span;
    let width = (((hi[0] - lo[0]) * scale).ceil() as usize).clamp(16, 4096);
    let height = (((hi[1] - lo[1]) * scale).ceil() as usize).clamp(16, 4096);
    let mut base = Canvas {
        width,
        height,
        pixels: vec![BACKGROUND; width * height],
        origin: lo,
        top: hi[1],
        scale,
    };
    for b in layout.walls {
        let (x0, y0) = base.px([b.min[0], b.max[1]]);
        let (x1, y1) = base.px([b.max[0], b.min[1]]);
        base.fill_rect(x0, y0, x1, y1, WALL);
    }
    let goal = base.px(layout.goal);
    let ring = (layout.goal_radius * scale).max(3.0);
    for k in 0..180 {
        let a = k as f32 * std::f32::consts::TAU / 180.0;
        base.set(
            (goal.0 + ring * a.cos()) as i64,
            (goal.1 + ring * a.sin()) as i64,
            GOAL,
        );
    }
    base.disc(base.px(layout.start), 4.0, START);

    let palette: Vec<u8> = PALETTE.iter().flatten().copied().collect();
    let mut bytes = Vec::new();
    {
        let mut encoder = gif::Encoder::new(&mut bytes, width as u16, height as u16, &palette)?;
        encoder.set_repeat(gif::Repeat::Infinite)?;
        let mut trail = base.pixels.clone();
        let mut previous: Option<Vec<u8>> = None;
        let every = style.steps_per_frame.max(1);
        let last = frames.len() - 1;
        let mut drawn_until = 0usize;
        for (i, frame) in frames.iter().enumerate() {
            if i % every != 0 && i != last {
                continue;
            }
            // The trail (and crash marks) accumulate on their own layer.
            let mut layer = Canvas {
                pixels: std::mem::take(&mut trail),
                ..clone_geometry(&base)
            };
            for f in &frames[drawn_until.saturating_sub(1)..=i] {
                if f.crashed {
                    let c = layer.px([f.pose[0], f.pose[1]]);
                    layer.line((c.0 - 4.0, c.1 - 4.0), (c.0 + 4.0, c.1 + 4.0), CRASH);
                    layer.line((c.0 - 4.0, c.1 + 4.0), (c.0 + 4.0, c.1 - 4.0), CRASH);
                }
            }
            for pair in frames[drawn_until.saturating_sub(1)..=i].windows(2) {
                let a = layer.px([pair[0].pose[0], pair[0].pose[1]]);
                let b = layer.px([pair[1].pose[0], pair[1].pose[1]]);
                layer.line(a, b, TRAIL);
            }
            drawn_until = i + 1;
            trail = layer.pixels.clone();
            draw_frame(&mut layer, footprint, frame);
            let delay = if i == last { 200 } else { style.delay_cs };
            write_frame(&mut encoder, &layer, previous.as_deref(), delay)?;
            previous = Some(layer.pixels);
        }
        encoder.into_inner()?;
    }
    Ok(bytes)
}

fn clone_geometry(c: &Canvas) -> Canvas {
    Canvas {
        width: c.width,
        height: c.height,
        pixels: Vec::new(),
        origin: c.origin,
        top: c.top,
        scale: c.scale,
    }
}

/// Pedestrians, scan, footprint and weight bars of one frame.
fn draw_frame(canvas: &mut Canvas, footprint: &Footprint, frame: &AnimationFrame) {
    for &(c, r) in &frame.pedestrians {
        let p = canvas.px(c);
        canvas.disc(p, r * canvas.scale, PEDESTRIAN);
    }
    for &p in &frame.scan_points {
        let q = canvas.px(p);
        canvas.set(q.0 as i64, q.1 as i64, SCAN);
    }
    let [x, y, heading] = frame.pose;
    let (sin, cos) = heading.sin_cos();
    let corners = footprint.outline(16);
    let pixels: Vec<(f32, f32)> = corners
        .iter()
        .map(|c| canvas.px([x + cos * c[0] - sin * c[1], y + sin * c[0] + cos * c[1]]))
        .collect();
    canvas.convex(&pixels, ROBOT);
    let nose = canvas.px([x + cos * 0.6, y + sin * 0.6]);
    canvas.line(canvas.px([x, y]), nose, OUTLINE);
    if let Some(weights) = frame.weights {
        let (w, h) = (canvas.width as f32, 60.0f32.min(canvas.height as f32 / 3.0));
        let x0 = w - 5.0 * 12.0 - 8.0;
        canvas.fill_rect(x0 - 4.0, 4.0, w - 4.0, h + 8.0, BACKGROUND);
        canvas.line((x0 - 4.0, h + 8.0), (w - 4.0, h + 8.0), BAR_FRAME);
        for (k, &v) in weights.iter().enumerate() {
            let bar = (v / 0.2).clamp(0.0, 1.0) * h;
            let bx = x0 + 12.0 * k as f32;
            canvas.fill_rect(bx, h + 8.0 - bar, bx + 9.0, h + 8.0, BARS[k]);
        }
    }
}

/// Writes `canvas` as a frame: the whole canvas first, then only the rectangle that differs
/// from `previous`, with unchanged pixels transparent.
fn write_frame<W: std::io::Write>(
    encoder: &mut gif::Encoder<W>,
    canvas: &Canvas,
    previous: Option<&[u8]>,
    delay_cs: u16,
) -> Result<(), gif::EncodingError> {
    let (w, h) = (canvas.width, canvas.height);
    let (mut left, mut top, mut right, mut bottom) = (0, 0, w, h);
    let mut buffer = canvas.pixels.clone();
    let mut transparent = None;
    if let Some(prev) = previous {
        let changed = |i: usize| canvas.pixels[i] != prev[i];
        let rows: Vec<usize> = (0..h)
            .filter(|&y| (0..w).any(|x| changed(y * w + x)))
            .collect();
        let cols: Vec<usize> = (0..w)
            .filter(|&x| (0..h).any(|y| changed(y * w + x)))
            .collect();
        match (rows.first(), rows.last(), cols.first(), cols.last()) {
            (Some(&t), Some(&b), Some(&l), Some(&r)) => {
                (left, top, right, bottom) = (l, t, r + 1, b + 1);
            }
            // Nothing changed: a single transparent pixel keeps the frame's time.
            _ => (left, top, right, bottom) = (0, 0, 1, 1),
        }
        buffer = Vec::with_capacity((right - left) * (bottom - top));
        for y in top..bottom {
            for x in left..right {
                let i = y * w + x;
                buffer.push(if changed(i) {
                    canvas.pixels[i]
                } else {
                    TRANSPARENT
                });
            }
        }
        transparent = Some(TRANSPARENT);
    }
    let frame = gif::Frame {
        delay: delay_cs,
        dispose: gif::DisposalMethod::Keep,
        transparent,
        left: left as u16,
        top: top as u16,
        width: (right - left) as u16,
        height: (bottom - top) as u16,
        buffer: std::borrow::Cow::Owned(buffer),
        ..gif::Frame::default()
    };
    encoder.write_frame(&frame)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nav_sim::walls::WallBox;

    fn frames(n: usize) -> Vec<AnimationFrame> {
        (0..n)
            .map(|k| AnimationFrame {
                pose: [1.0 + 0.05 * k as f32, 2.0, 0.0],
                pedestrians: vec![([6.0 - 0.02 * k as f32, 3.0], 0.25)],
                scan_points: vec![[8.0, 2.0], [1.0, 0.6]],
                weights: Some([0.05, 0.1, 0.15, 0.2, 0.0]),
                crashed: k == 3,
            })
            .collect()
    }

    #[test]
    fn the_gif_holds_one_frame_per_steps_per_frame_and_changed_rectangles() {
        let walls = [WallBox {
            min: [0.0, 0.0],
            max: [10.0, 0.5],
        }];
        let layout = ScenarioLayout {
            walls: &walls,
            extent: [[0.0, 0.0], [10.0, 5.0]],
            start: [1.0, 2.0],
            goal: [9.0, 2.0],
            goal_radius: 0.5,
        };
        let style = AnimationStyle::default();
        let bytes = animation_gif(&layout, &Footprint::default(), &frames(41), &style).unwrap();
        let mut options = gif::DecodeOptions::new();
        options.set_color_output(gif::ColorOutput::Indexed);
        let mut decoder = options.read_info(bytes.as_slice()).unwrap();
        let (width, height) = (decoder.width(), decoder.height());
        // The whole 10 x 5 m map: 560 x 280 px.
        assert_eq!((width, height), (560, 280));
        let mut sizes = Vec::new();
        while let Some(frame) = decoder.read_next_frame().unwrap() {
            sizes.push((frame.width, frame.height, frame.delay));
        }
        // Frames 0, 2, ..., 40: 21.
        assert_eq!(sizes.len(), 21);
        assert_eq!(sizes[0], (560, 280, 10));
        // Later frames cover only what moved, well short of the whole canvas.
        assert!(
            sizes[1..]
                .iter()
                .all(|&(w, h, _)| u32::from(w) * u32::from(h) < 560 * 280 / 4)
        );
        assert_eq!(sizes.last().unwrap().2, 200);
        assert!(matches!(
            animation_gif(&layout, &Footprint::default(), &[], &style),
            Err(AnimationError::NoFrames)
        ));
    }
}
