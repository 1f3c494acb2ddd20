//! Following a route that a global planner found on the map: the point a local controller
//! steers for, some metres ahead along the route (the usual pairing of a global and a local
//! planner), shared by DWA and the learned controllers.
//!
//! The follower tracks the robot's progress as its projection on the route (forward only,
//! and only onto route points in sight, so a thin wall between two legs of a U-turn never
//! moves it on), steers for the farthest route point within the lookahead that the robot can
//! drive to in a straight line with the planner's clearance (so it never cuts a corner into
//! a door frame), and plans a new route from where the robot is when it has left the route.

use std::fmt;
use std::sync::Arc;

use crate::planner::CoarsePlanner;

/// The map a route was planned on, as its follower uses it.
pub trait RouteMap: Send + Sync {
    /// Whether a robot centre driving straight from `from` to `to` keeps the planner's
    /// clearance from every wall.
    fn line_free(&self, from: [f32; 2], to: [f32; 2]) -> bool;
    /// Waypoints of a new route from `from` (or a free point near it) to `to`, ending at
    /// `to`; `None` when there is none.
    fn plan(&self, from: [f32; 2], to: [f32; 2]) -> Option<Vec<[f32; 2]>>;
}

impl fmt::Debug for dyn RouteMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("RouteMap")
    }
}

/// A route planned at the start of a run, with the map it was planned on.
#[derive(Debug, Clone)]
pub struct PlannedRoute {
    /// Where the robot started.
    pub start: [f32; 2],
    /// Waypoints from the start (excluded) to the goal (the last one).
    pub waypoints: Vec<[f32; 2]>,
    /// The map, for line-of-sight tests and new routes.
    pub map: Arc<dyn RouteMap>,
}

/// A lookahead that is not a finite number of metres above 0.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("route lookahead {0} m: must be a finite number of metres above 0")]
pub struct LookaheadError(pub f32);

/// Spacing in metres of the route points tried as the steered-for point.
const CARROT_STEP_M: f32 = 0.25;
/// A robot farther than this from every route point in sight has left the route (m).
const OFF_ROUTE_M: f32 = 1.5;
/// At most one new route per this many steps.
const REPLAN_EVERY: u32 = 10;
/// Route beyond the robot's progress searched for its projection, on top of the lookahead (m).
const PROJECTION_REACH_M: f32 = 2.0;

/// One run's route as a polyline from the start, with its arc lengths.
#[derive(Debug, Clone, Default)]
struct Polyline {
    points: Vec<[f32; 2]>,
    /// Arc length from the first point to each point.
    arc: Vec<f32>,
}

impl Polyline {
    fn new(start: [f32; 2], waypoints: &[[f32; 2]]) -> Self {
        let mut points = Vec::with_capacity(waypoints.len() + 1);
        points.push(start);
        points.extend_from_slice(waypoints);
        let mut arc = Vec::with_capacity(points.len());
        let mut total = 0.0;
        arc.push(0.0);
        for w in points.windows(2) {
            total += distance(w[0], w[1]);
            arc.push(total);
        }
        Self { points, arc }
    }

    fn length(&self) -> f32 {
        self.arc.last().copied().unwrap_or(0.0)
    }

    /// Index of the segment that holds arc length `s`.
    fn segment_at(&self, s: f32) -> usize {
        let last = self.points.len().saturating_sub(2);
        self.arc
            .partition_point(|&a| a <= s)
            .saturating_sub(1)
            .min(last)
    }

    /// The point at arc length `s` (clamped to the route).
    fn point_at(&self, s: f32) -> [f32; 2] {
        if self.points.len() < 2 {
            return self.points.first().copied().unwrap_or_default();
        }
        let i = self.segment_at(s);
        let (a, b) = (self.points[i], self.points[i + 1]);
        let length = self.arc[i + 1] - self.arc[i];
        let t = if length > 0.0 {
            ((s - self.arc[i]) / length).clamp(0.0, 1.0)
        } else {
            0.0
        };
        [a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])]
    }
}

/// One run's route and the robot's progress along it.
#[derive(Debug, Clone)]
pub struct RouteFollower {
    /// How far ahead on the route the steered-for point lies at most.
    lookahead_m: f32,
    /// The run's map (none: the goal is steered for).
    map: Option<Arc<dyn RouteMap>>,
    /// The route being followed.
    line: Polyline,
    /// Arc length of the robot's progress along `line`.
    progress_m: f32,
    /// Steps since the route was last planned.
    since_plan: u32,
}

impl RouteFollower {
    /// A follower that steers at most `lookahead_m` ahead along the route.
    pub fn new(lookahead_m: f32) -> Result<Self, LookaheadError> {
        if !(lookahead_m.is_finite() && lookahead_m > 0.0) {
            return Err(LookaheadError(lookahead_m));
        }
        Ok(Self {
            lookahead_m,
            map: None,
            line: Polyline::default(),
            progress_m: 0.0,
            since_plan: 0,
        })
    }

    /// The lookahead in metres.
    pub fn lookahead_m(&self) -> f32 {
        self.lookahead_m
    }

    /// The route being followed, from the point it was planned at (empty without one).
    pub fn route_points(&self) -> &[[f32; 2]] {
        &self.line.points
    }

    /// Starts a run along `route` (none: the goal is steered for).
    pub fn reset(&mut self, route: Option<&PlannedRoute>) {
        match route.filter(|r| !r.waypoints.is_empty()) {
            Some(r) => {
                self.map = Some(Arc::clone(&r.map));
                self.line = Polyline::new(r.start, &r.waypoints);
            }
            None => {
                self.map = None;
                self.line = Polyline::default();
            }
        }
        self.progress_m = 0.0;
        self.since_plan = 0;
    }

    /// The point to steer for, `(distance, angle)` in the robot frame at `pose`: the farthest
    /// route point at most the lookahead ahead of the robot's progress that is in sight, or
    /// `goal` (the observation's, in the same frame) once that is the point.
    pub fn steer_for(&mut self, goal: (f32, f32), pose: [f32; 3]) -> (f32, f32) {
        let Some(map) = self.map.clone() else {
            return goal;
        };
        let robot = [pose[0], pose[1]];
        self.since_plan = self.since_plan.saturating_add(1);
        let off_by = self.advance(robot, map.as_ref());
        if off_by > OFF_ROUTE_M && self.since_plan >= REPLAN_EVERY {
            let end = self.line.points[self.line.points.len() - 1];
            if let Some(waypoints) = map.plan(robot, end).filter(|w| !w.is_empty()) {
                self.line = Polyline::new(robot, &waypoints);
                self.progress_m = 0.0;
                self.since_plan = 0;
            }
        }
        let length = self.line.length();
        let farthest = (self.progress_m + self.lookahead_m).min(length);
        let mut s = farthest;
        let carrot = loop {
            let p = self.line.point_at(s);
            if s <= self.progress_m || map.line_free(robot, p) {
                break s;
            }
            s -= CARROT_STEP_M;
        };
        if carrot >= length {
            return goal;
        }
        // Nothing ahead in sight (the robot is off the free space, near a wall): a point just
        // ahead of its progress.
        let carrot = if carrot <= self.progress_m {
            (self.progress_m + CARROT_STEP_M).min(farthest)
        } else {
            carrot
        };
        let [x, y] = self.line.point_at(carrot);
        let angle = (y - pose[1]).atan2(x - pose[0]) - pose[2];
        (distance(robot, [x, y]), angle.sin().atan2(angle.cos()))
    }

    /// The distance from `robot` to the end of the route along it: to the point of its
    /// progress, then along the route (`None` without a route).
    pub fn distance_to_go(&self, robot: [f32; 2]) -> Option<f32> {
        self.map.as_ref()?;
        let along = self.line.length() - self.progress_m;
        Some(along + distance(robot, self.line.point_at(self.progress_m)))
    }

    /// Moves the progress to the robot's nearest projection on the route ahead of it that is
    /// in sight (within the off-route distance when the robot is off the free space), and
    /// returns the robot's distance from it (from the progress point when there is none).
    fn advance(&mut self, robot: [f32; 2], map: &dyn RouteMap) -> f32 {
        let reach = self.progress_m + self.lookahead_m + PROJECTION_REACH_M;
        // Off the free space (close to a wall) nothing is in sight: near points do instead.
        let robot_free = map.line_free(robot, robot);
        let mut best: Option<(f32, f32)> = None;
        let first = self.line.segment_at(self.progress_m);
        for i in first..self.line.points.len().saturating_sub(1) {
            if self.line.arc[i] > reach {
                break;
            }
            let (a, b) = (self.line.points[i], self.line.points[i + 1]);
            let (t, d) = project(robot, a, b);
            let s = (self.line.arc[i] + t * (self.line.arc[i + 1] - self.line.arc[i]))
                .max(self.progress_m);
            let usable = if robot_free {
                map.line_free(robot, self.line.point_at(s))
            } else {
                d <= OFF_ROUTE_M
            };
            if usable && best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, s));
            }
        }
        match best {
            Some((d, s)) => {
                self.progress_m = s;
                d
            }
            None => distance(robot, self.line.point_at(self.progress_m)),
        }
    }
}

/// A planner's grid as a route follower uses it: line of sight and new routes over its free
/// cells (the walls inflated by its margin).
impl RouteMap for CoarsePlanner {
    fn line_free(&self, from: [f32; 2], to: [f32; 2]) -> bool {
        self.segment_free(from, to)
    }

    fn plan(&self, from: [f32; 2], to: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        let from = self.nearest_free_point(from, REPLAN_SNAP_M)?;
        self.path(from, to)
    }
}

/// How far a new route's start may lie from the robot, when the robot is off the free space.
const REPLAN_SNAP_M: f32 = 1.0;

/// A floor without walls: every line is free and every new route goes straight to its end.
#[derive(Debug, Clone, Copy, Default)]
pub struct OpenFloor;

impl RouteMap for OpenFloor {
    fn line_free(&self, _from: [f32; 2], _to: [f32; 2]) -> bool {
        true
    }

    fn plan(&self, _from: [f32; 2], to: [f32; 2]) -> Option<Vec<[f32; 2]>> {
        Some(vec![to])
    }
}

/// Distance between two points.
fn distance(a: [f32; 2], b: [f32; 2]) -> f32 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// The fraction along segment `a`-`b` of the point nearest to `p`, and its distance from `p`.
fn project(p: [f32; 2], a: [f32; 2], b: [f32; 2]) -> (f32, f32) {
    let d = [b[0] - a[0], b[1] - a[1]];
    let len2 = d[0] * d[0] + d[1] * d[1];
    let t = if len2 > 0.0 {
        (((p[0] - a[0]) * d[0] + (p[1] - a[1]) * d[1]) / len2).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (t, distance(p, [a[0] + t * d[0], a[1] + t * d[1]]))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A floor with one wall, the rectangle `[x0, y0, x1, y1]`.
    #[derive(Debug)]
    struct Walled([f32; 4]);

    impl RouteMap for Walled {
        fn line_free(&self, from: [f32; 2], to: [f32; 2]) -> bool {
            let [x0, y0, x1, y1] = self.0;
            (0..=1000).all(|k| {
                let t = k as f32 / 1000.0;
                let [x, y] = [
                    from[0] + t * (to[0] - from[0]),
                    from[1] + t * (to[1] - from[1]),
                ];
                !(x > x0 && x < x1 && y > y0 && y < y1)
            })
        }

        fn plan(&self, _from: [f32; 2], to: [f32; 2]) -> Option<Vec<[f32; 2]>> {
            Some(vec![to])
        }
    }

    /// 3 m east, then 5 m north, one waypoint a metre.
    const L_ROUTE: [[f32; 2]; 8] = [
        [1.0, 0.0],
        [2.0, 0.0],
        [3.0, 0.0],
        [3.0, 1.0],
        [3.0, 2.0],
        [3.0, 3.0],
        [3.0, 4.0],
        [3.0, 5.0],
    ];

    fn open_floor_route(start: [f32; 2], waypoints: &[[f32; 2]]) -> PlannedRoute {
        PlannedRoute {
            start,
            waypoints: waypoints.to_vec(),
            map: Arc::new(OpenFloor),
        }
    }

    fn near(a: (f32, f32), b: (f32, f32)) -> bool {
        (a.0 - b.0).abs() < 1e-4 && (a.1 - b.1).abs() < 1e-4
    }

    #[test]
    fn a_follower_steers_the_lookahead_ahead_of_its_progress_along_the_route() {
        let mut follower = RouteFollower::new(1.5).expect("valid lookahead");
        follower.reset(Some(&open_floor_route([0.0, 0.0], &L_ROUTE)));
        let goal = (5.8, 1.03);
        // From the start, heading east: 1.5 m ahead, straight on.
        assert!(near(follower.steer_for(goal, [0.0, 0.0, 0.0]), (1.5, 0.0)));
        // Near the corner, heading east: 1.4 m up the northern leg, to the left.
        let (distance, angle) = follower.steer_for(goal, [2.9, 0.0, 0.0]);
        assert!((follower.progress_m - 2.9).abs() < 1e-5);
        assert!((distance - 0.1f32.hypot(1.4)).abs() < 1e-4, "{distance}");
        assert!(angle > 1.4 && angle < 1.57, "{angle}");
        // Heading north further up: straight on again.
        let (_, angle) = follower.steer_for(goal, [3.0, 2.0, std::f32::consts::FRAC_PI_2]);
        assert!(angle.abs() < 1e-5, "{angle}");
        // Near the end the observation's goal takes over, and progress is never lost.
        assert_eq!(follower.steer_for(goal, [3.0, 4.0, 0.0]), goal);
        assert_eq!(follower.steer_for(goal, [3.0, 3.9, 0.0]), goal);
    }

    #[test]
    fn a_follower_does_not_cut_a_corner_through_a_wall() {
        // The inner corner of the L is a wall's corner at (2.5, 0.5).
        let walled = PlannedRoute {
            map: Arc::new(Walled([-10.0, 0.5, 2.5, 10.0])),
            ..open_floor_route([0.0, 0.0], &L_ROUTE)
        };
        let mut follower = RouteFollower::new(3.0).expect("valid lookahead");
        follower.reset(Some(&walled));
        let pose = [1.5, 0.0, 0.0];
        let (distance, angle) = follower.steer_for((5.8, 1.03), pose);
        let carrot = [
            pose[0] + distance * angle.cos(),
            pose[1] + distance * angle.sin(),
        ];
        assert!(
            walled.map.line_free([pose[0], pose[1]], carrot),
            "{carrot:?}"
        );
        // On the route, past the corner, short of the 3 m an open floor gives.
        assert!(
            (carrot[0] - 3.0).abs() < 1e-4 && carrot[1] > 0.0,
            "{carrot:?}"
        );
        let mut open = RouteFollower::new(3.0).expect("valid lookahead");
        open.reset(Some(&open_floor_route([0.0, 0.0], &L_ROUTE)));
        let (_, open_angle) = open.steer_for((5.8, 1.03), pose);
        assert!(open_angle > angle + 0.2, "{open_angle} {angle}");
    }

    #[test]
    fn a_follower_plans_a_new_route_once_the_robot_has_left_it() {
        let mut follower = RouteFollower::new(1.5).expect("valid lookahead");
        follower.reset(Some(&open_floor_route([0.0, 0.0], &L_ROUTE)));
        // Pushed 4 m south of the route: within the first steps the old route holds...
        let pose = [1.0, -4.0, 0.0];
        let goal = (5.8, 1.03);
        let first = follower.steer_for(goal, pose);
        for _ in 1..REPLAN_EVERY - 1 {
            assert_eq!(follower.steer_for(goal, pose), first);
        }
        // ... then the new one (straight to the end of the route, on this floor) takes over.
        let (_, angle) = follower.steer_for(goal, pose);
        let to_end = 9.0f32.atan2(2.0);
        assert!((angle - to_end).abs() < 1e-4, "{angle} {to_end}");
    }

    #[test]
    fn without_a_route_the_goal_is_steered_for() {
        let mut follower = RouteFollower::new(1.5).expect("valid lookahead");
        follower.reset(None);
        assert_eq!(
            follower.steer_for((3.0, -0.5), [1.0, 2.0, 0.3]),
            (3.0, -0.5)
        );
    }

    #[test]
    fn an_unusable_lookahead_is_an_error() {
        for lookahead in [0.0, -1.0, f32::NAN, f32::INFINITY] {
            assert!(RouteFollower::new(lookahead).is_err(), "{lookahead}");
        }
    }
}
