//! Following a route that a global planner found on the map: the point a local controller
//! steers for, some metres ahead along the route (the usual pairing of a global and a local
//! planner), shared by DWA and the learned controllers.

/// A lookahead that is not a finite number of metres above 0.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("route lookahead {0} m: must be a finite number of metres above 0")]
pub struct LookaheadError(pub f32);

/// One run's route and how far along it the steered-for point has got.
#[derive(Debug, Clone)]
pub struct RouteFollower {
    /// How far ahead on the route the steered-for point lies.
    lookahead_m: f32,
    /// The run's route (empty when it has none).
    route: Vec<[f32; 2]>,
    /// Index of the route's waypoint steered for.
    next: usize,
}

impl RouteFollower {
    /// A follower that steers for the first waypoint farther than `lookahead_m`.
    pub fn new(lookahead_m: f32) -> Result<Self, LookaheadError> {
        if !(lookahead_m.is_finite() && lookahead_m > 0.0) {
            return Err(LookaheadError(lookahead_m));
        }
        Ok(Self {
            lookahead_m,
            route: Vec::new(),
            next: 0,
        })
    }

    /// The lookahead in metres.
    pub fn lookahead_m(&self) -> f32 {
        self.lookahead_m
    }

    /// Starts a run along `route` (none: the goal is steered for).
    pub fn reset(&mut self, route: Option<&[[f32; 2]]>) {
        self.route.clear();
        self.route.extend_from_slice(route.unwrap_or_default());
        self.next = 0;
    }

    /// The point to steer for, `(distance, angle)` in the robot frame at `pose`: the first
    /// waypoint of the route farther than the lookahead (waypoints passed stay passed), or
    /// `goal` (the observation's, in the same frame) once that is the route's last.
    pub fn steer_for(&mut self, goal: (f32, f32), pose: [f32; 3]) -> (f32, f32) {
        let distance = |p: [f32; 2]| (p[0] - pose[0]).hypot(p[1] - pose[1]);
        while self.next + 1 < self.route.len() && distance(self.route[self.next]) < self.lookahead_m
        {
            self.next += 1;
        }
        if self.next + 1 >= self.route.len() {
            return goal;
        }
        let [x, y] = self.route[self.next];
        let angle = (y - pose[1]).atan2(x - pose[0]) - pose[2];
        (distance([x, y]), angle.sin().atan2(angle.cos()))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_follower_steers_for_the_first_waypoint_beyond_the_lookahead() {
        let mut follower = RouteFollower::new(1.5).expect("valid lookahead");
        // An L-shaped route: 3 m east, then 5 m north; the goal is north-east.
        let route = [
            [0.0, 0.0],
            [1.0, 0.0],
            [2.0, 0.0],
            [3.0, 0.0],
            [3.0, 1.0],
            [3.0, 2.0],
            [3.0, 3.0],
            [3.0, 4.0],
            [3.0, 5.0],
        ];
        follower.reset(Some(&route));
        let goal = (5.8, 1.03);
        // From the start, heading east: the waypoint 2 m ahead, straight on.
        let (distance, angle) = follower.steer_for(goal, [0.0, 0.0, 0.0]);
        assert_eq!(follower.next, 2);
        assert!((distance - 2.0).abs() < 1e-6 && angle.abs() < 1e-6);
        // At the corner, heading east: the waypoint 2 m north, to the left.
        let (distance, angle) = follower.steer_for(goal, [2.9, 0.0, 0.0]);
        assert_eq!(follower.next, 5);
        assert!((distance - 2.0).abs() < 0.01, "{distance}");
        assert!(angle > 1.5 && angle < 1.6, "{angle}");
        // Heading north further up: straight on again.
        let (_, angle) = follower.steer_for(goal, [3.0, 2.0, std::f32::consts::FRAC_PI_2]);
        assert_eq!(follower.next, 7);
        assert!(angle.abs() < 1e-6, "{angle}");
        // Near the end the observation's goal takes over, and passed waypoints stay passed.
        assert_eq!(follower.steer_for(goal, [3.0, 4.0, 0.0]), goal);
        assert_eq!(follower.steer_for(goal, [0.0, 0.0, 0.0]), goal);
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
