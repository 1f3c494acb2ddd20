//! `render_mode="rgb_array"` frames: the occupancy grid and the moving parts rasterised into
//! an RGB image, north up.

use nav_plan::grid::OccupancyGrid;
use nav_sim::crowd::Pedestrian;
use nav_sim::footprint::Footprint;

/// What a frame shows.
#[derive(Debug, Clone, Copy)]
pub struct FrameScene<'a> {
    /// The map.
    pub grid: &'a OccupancyGrid,
    /// The robot's pose `(x, y, heading)`.
    pub pose: [f32; 3],
    /// The robot's outline.
    pub footprint: &'a Footprint,
    /// The goal and its radius.
    pub goal: ([f32; 2], f32),
    /// The pedestrians.
    pub pedestrians: &'a [Pedestrian],
}

const FREE: [u8; 3] = [255, 255, 255];
const WALL: [u8; 3] = [51, 51, 51];
const GOAL: [u8; 3] = [44, 160, 44];
const PEDESTRIAN: [u8; 3] = [31, 119, 180];
const ROBOT: [u8; 3] = [214, 39, 40];

/// Whether the map-frame point `p` lies inside the robot's footprint at `pose`.
fn in_footprint(footprint: &Footprint, pose: [f32; 3], p: [f32; 2]) -> bool {
    let (sin, cos) = pose[2].sin_cos();
    let (dx, dy) = (p[0] - pose[0], p[1] - pose[1]);
    let (x, y) = (cos * dx + sin * dy, -sin * dx + cos * dy);
    match *footprint {
        Footprint::Rectangle {
            x_min,
            x_max,
            y_min,
            y_max,
        } => (x_min..=x_max).contains(&x) && (y_min..=y_max).contains(&y),
        Footprint::Circle { radius } => x.hypot(y) <= radius,
    }
}

/// The frame as `(height, width, rgb bytes)`: `pixels_per_metre`, reduced so that the
/// longer side has at most `max_side` pixels (at least 1 pixel each way).
pub fn render_frame(
    scene: &FrameScene,
    pixels_per_metre: f32,
    max_side: usize,
) -> (usize, usize, Vec<u8>) {
    let [ox, oy] = scene.grid.origin();
    let [ex, ey] = scene.grid.extent();
    let wanted = if pixels_per_metre.is_finite() && pixels_per_metre > 0.0 {
        pixels_per_metre
    } else {
        20.0
    };
    let scale = wanted.min(max_side.max(1) as f32 / ex.max(ey).max(1e-3));
    let width = ((ex * scale).round() as usize).max(1);
    let height = ((ey * scale).round() as usize).max(1);
    let mut pixels = Vec::with_capacity(width * height * 3);
    let (goal, goal_radius) = scene.goal;
    for row in 0..height {
        // Row 0 is the top of the picture: the largest y.
        let y = oy + ey - (row as f32 + 0.5) / scale;
        for col in 0..width {
            let x = ox + (col as f32 + 0.5) / scale;
            let p = [x, y];
            let near = |c: [f32; 2], r: f32| (p[0] - c[0]).hypot(p[1] - c[1]) <= r;
            let colour = if in_footprint(scene.footprint, scene.pose, p) {
                ROBOT
            } else if scene
                .pedestrians
                .iter()
                .any(|ped| near(ped.position, ped.radius))
            {
                PEDESTRIAN
            } else if near(goal, goal_radius) {
                GOAL
            } else if scene.grid.occupied_at(x, y) {
                WALL
            } else {
                FREE
            };
            pixels.extend_from_slice(&colour);
        }
    }
    (height, width, pixels)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_robot_walls_and_goal_land_where_they_are() {
        let mut grid = OccupancyGrid::new_free(100, 50, 0.1, [0.0, 0.0]).unwrap();
        for iy in 0..50 {
            grid.set_occupied(0, iy, true);
        }
        let footprint = Footprint::Circle { radius: 0.5 };
        let scene = FrameScene {
            grid: &grid,
            pose: [5.0, 2.5, 0.0],
            footprint: &footprint,
            goal: ([8.0, 2.5], 0.5),
            pedestrians: &[],
        };
        let (h, w, px) = render_frame(&scene, 10.0, 800);
        assert_eq!((h, w), (50, 100));
        let at = |row: usize, col: usize| &px[(row * w + col) * 3..(row * w + col) * 3 + 3];
        assert_eq!(at(25, 50), ROBOT);
        assert_eq!(at(25, 80), GOAL);
        assert_eq!(at(10, 0), WALL);
        assert_eq!(at(5, 30), FREE);
        // A cap on the longer side shrinks the frame, keeping the aspect ratio.
        let (h, w, _) = render_frame(&scene, 10.0, 40);
        assert_eq!((h, w), (20, 40));
    }
}
