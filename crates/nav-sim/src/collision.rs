//! Crash detection with rapier2d: the static walls as fixed box colliders in rapier's BVH,
//! the robot and the pedestrians as kinematic bodies, and the robot footprint tested for
//! overlap against both.

use rapier2d::math::{Pose, Vec2};
use rapier2d::parry::query::{DefaultQueryDispatcher, QueryDispatcher, Ray};
use rapier2d::prelude::{
    BroadPhaseBvh, ColliderBuilder, ColliderHandle, ColliderSet, IntegrationParameters,
    QueryFilter, RigidBodyBuilder, RigidBodyHandle, RigidBodySet,
};

use crate::footprint::Footprint;
use crate::walls::merge_wall_boxes;
use nav_plan::grid::OccupancyGrid;

/// Thickness of the wall boxes put around the grid (outside the grid counts as occupied).
const BORDER: f32 = 1.0;

/// The walls of one map in rapier: merged boxes as fixed colliders in a BVH.
pub struct StaticWalls {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    broad_phase: BroadPhaseBvh,
    boxes: usize,
}

impl std::fmt::Debug for StaticWalls {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("StaticWalls")
            .field("boxes", &self.boxes)
            .finish()
    }
}

impl StaticWalls {
    /// Builds the colliders of `grid`'s walls, plus a border around the grid.
    pub fn new(grid: &OccupancyGrid) -> Self {
        let mut colliders = ColliderSet::new();
        let mut broad_phase = BroadPhaseBvh::new();
        let params = IntegrationParameters::default();
        let [ex, ey] = grid.extent();
        let [ox, oy] = grid.origin();
        let border = [
            ([ox - BORDER, oy - BORDER], [ox + ex + BORDER, oy]),
            ([ox - BORDER, oy + ey], [ox + ex + BORDER, oy + ey + BORDER]),
            ([ox - BORDER, oy], [ox, oy + ey]),
            ([ox + ex, oy], [ox + ex + BORDER, oy + ey]),
        ];
        let boxes = merge_wall_boxes(grid);
        let all = boxes
            .iter()
            .map(|b| (b.min, b.max))
            .chain(border.iter().copied());
        let mut count = 0;
        for (min, max) in all {
            let half = Vec2::new(0.5 * (max[0] - min[0]), 0.5 * (max[1] - min[1]));
            let collider = ColliderBuilder::cuboid(half.x, half.y)
                .translation(Vec2::new(min[0] + half.x, min[1] + half.y))
                .build();
            let aabb = collider.compute_aabb();
            let handle = colliders.insert(collider);
            broad_phase.set_aabb(&params, handle, aabb);
            count += 1;
        }
        Self {
            bodies: RigidBodySet::new(),
            colliders,
            broad_phase,
            boxes: count,
        }
    }

    /// Number of wall colliders (merged boxes and the four border boxes).
    pub fn collider_count(&self) -> usize {
        self.boxes
    }

    /// Whether `shape` placed at `pose` overlaps a wall.
    pub fn overlaps(&self, pose: &Pose, shape: &dyn rapier2d::parry::shape::Shape) -> bool {
        let pipeline = self.broad_phase.as_query_pipeline(
            &DefaultQueryDispatcher,
            &self.bodies,
            &self.colliders,
            QueryFilter::default(),
        );
        pipeline.intersect_shape(*pose, shape).next().is_some()
    }

    /// Distance along the unit vector `dir` from `from` to the first wall, through rapier's
    /// BVH (`max_range` when nothing is hit). Kept to compare against the grid caster.
    pub fn cast_ray(&self, from: [f32; 2], dir: [f32; 2], max_range: f32) -> f32 {
        let pipeline = self.broad_phase.as_query_pipeline(
            &DefaultQueryDispatcher,
            &self.bodies,
            &self.colliders,
            QueryFilter::default(),
        );
        let ray = Ray::new(Vec2::new(from[0], from[1]), Vec2::new(dir[0], dir[1]));
        pipeline
            .cast_ray(&ray, max_range, true)
            .map_or(max_range, |(_, toi)| toi)
    }
}

/// The robot and the pedestrians as kinematic rapier bodies.
#[derive(Clone)]
pub struct MovingBodies {
    bodies: RigidBodySet,
    colliders: ColliderSet,
    robot: (RigidBodyHandle, ColliderHandle),
    pedestrians: Vec<(RigidBodyHandle, ColliderHandle)>,
}

impl std::fmt::Debug for MovingBodies {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("MovingBodies")
            .field("pedestrians", &self.pedestrians.len())
            .finish()
    }
}

impl MovingBodies {
    /// A robot with `footprint` and one pedestrian disc per entry of `pedestrian_radii`.
    pub fn new(footprint: &Footprint, pedestrian_radii: &[f32]) -> Self {
        let mut bodies = RigidBodySet::new();
        let mut colliders = ColliderSet::new();
        let body = bodies.insert(RigidBodyBuilder::kinematic_position_based().build());
        let collider = match *footprint {
            Footprint::Rectangle {
                x_min,
                x_max,
                y_min,
                y_max,
            } => ColliderBuilder::cuboid(0.5 * (x_max - x_min), 0.5 * (y_max - y_min))
                .translation(Vec2::new(0.5 * (x_min + x_max), 0.5 * (y_min + y_max))),
            Footprint::Circle { radius } => ColliderBuilder::ball(radius),
        };
        let collider = colliders.insert_with_parent(collider.build(), body, &mut bodies);
        let pedestrians = pedestrian_radii
            .iter()
            .map(|&radius| {
                let body = bodies.insert(RigidBodyBuilder::kinematic_position_based().build());
                let collider = colliders.insert_with_parent(
                    ColliderBuilder::ball(radius).build(),
                    body,
                    &mut bodies,
                );
                (body, collider)
            })
            .collect();
        Self {
            bodies,
            colliders,
            robot: (body, collider),
            pedestrians,
        }
    }

    /// Number of pedestrian bodies.
    pub fn pedestrian_count(&self) -> usize {
        self.pedestrians.len()
    }

    /// Moves the robot to `pose` (x, y, heading).
    pub fn set_robot(&mut self, pose: [f32; 3]) {
        let p = Pose::new(Vec2::new(pose[0], pose[1]), pose[2]);
        if let Some(body) = self.bodies.get_mut(self.robot.0) {
            body.set_position(p, true);
        }
        if let Some(collider) = self.colliders.get_mut(self.robot.1) {
            let local = *collider.position_wrt_parent().unwrap_or(&Pose::IDENTITY);
            collider.set_position(p * local);
        }
    }

    /// Moves pedestrian `i` (in creation order) to each of `centers`.
    pub fn set_pedestrians(&mut self, centers: impl Iterator<Item = [f32; 2]>) {
        for (&(body, collider), center) in self.pedestrians.iter().zip(centers) {
            let p = Pose::from_translation(Vec2::new(center[0], center[1]));
            if let Some(b) = self.bodies.get_mut(body) {
                b.set_position(p, true);
            }
            if let Some(c) = self.colliders.get_mut(collider) {
                c.set_position(p);
            }
        }
    }

    /// The robot collider's shape and world pose.
    fn robot_shape(&self) -> Option<(&dyn rapier2d::parry::shape::Shape, Pose)> {
        let c = self.colliders.get(self.robot.1)?;
        Some((c.shape(), *c.position()))
    }

    /// Whether the robot overlaps a wall of `walls`.
    pub fn robot_hits_walls(&self, walls: &StaticWalls) -> bool {
        self.robot_shape()
            .is_some_and(|(shape, pose)| walls.overlaps(&pose, shape))
    }

    /// Whether the robot overlaps a pedestrian.
    pub fn robot_hits_pedestrian(&self) -> bool {
        self.pedestrians_touching_robot().next().is_some()
    }

    /// The indices (in [`MovingBodies::set_pedestrians`] order) of the pedestrians the robot
    /// overlaps.
    pub fn pedestrians_touching_robot(&self) -> impl Iterator<Item = usize> + '_ {
        let robot = self.robot_shape();
        self.pedestrians
            .iter()
            .enumerate()
            .filter(move |&(_, &(_, handle))| {
                let Some((shape, pose)) = robot else {
                    return false;
                };
                self.colliders.get(handle).is_some_and(|c| {
                    let rel = pose.inv_mul(c.position());
                    DefaultQueryDispatcher
                        .intersection_test(&rel, shape, c.shape())
                        .is_ok_and(|hit| hit.intersecting)
                })
            })
            .map(|(i, _)| i)
    }
}
