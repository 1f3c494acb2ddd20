//! The trained agents (EC-HRL, HRL, the low level, LONG, GRING) as evaluation controllers.

use hrl::controller::BaselineController;
use hrl::controller::Navigator;
use hrl::error::HrlError;
use nav_sim::config::EnvConfig;
use nav_sim::env::Observation;
use nav_sim::lidar::LaserScan;

use crate::recovery::{RecoveryState, StuckRecovery};
use crate::runner::{Action, Controller, ControllerError, ControllerFactory, PedestrianTruth};
use crate::shield::{Shield, ShieldState};
use nav_plan::explored::{Explorer, ExplorerConfig, ExplorerCounts, ExplorerError, MemorySnapshot};
use nav_plan::planner::point_from_robot;
use nav_plan::route::{LookaheadError, PlannedRoute, RouteFollower};

/// A loaded policy that drives the robot from observations alone: [`Navigator`] (the
/// hierarchy, or the low level under fixed weights) or [`BaselineController`] (LONG, GRING).
pub trait LearnedDriver: Clone + Send + Sync + 'static {
    /// Forgets the state of the previous run.
    fn reset(&mut self);
    /// The command `(v, w)` for the run's newest observation.
    fn act(&mut self, observation: &Observation) -> Result<[f32; 2], HrlError>;
    /// The skill weights behind the last command, for a hierarchy.
    fn skill_weights(&self) -> Option<[f32; 5]>;
}

impl LearnedDriver for Navigator {
    fn reset(&mut self) {
        Navigator::reset(self);
    }

    fn act(&mut self, observation: &Observation) -> Result<[f32; 2], HrlError> {
        Navigator::act(self, observation)
    }

    fn skill_weights(&self) -> Option<[f32; 5]> {
        Some(self.weights().0)
    }
}

impl LearnedDriver for BaselineController {
    fn reset(&mut self) {
        BaselineController::reset(self);
    }

    fn act(&mut self, observation: &Observation) -> Result<[f32; 2], HrlError> {
        BaselineController::act(self, observation)
    }

    fn skill_weights(&self) -> Option<[f32; 5]> {
        None
    }
}

/// Turning in place toward a steered-for point that lies far to the side or behind, before
/// the policy drives on: the rotation shim that Nav2's controller server puts in front of
/// its path-following controllers. It only turns where the scan shows the footprint room to
/// sweep about its turning point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RotationShim {
    /// Turning starts once the point lies more than this far off the heading (rad)...
    pub start_rad: f32,
    /// ...and stops once it lies within this (rad).
    pub stop_rad: f32,
    /// Turn rate while turning (rad/s).
    pub turn_rate: f32,
    /// Nearest scan return that still lets the robot turn (m): the footprint's reach about
    /// its turning point with a margin (a range that is not a number counts as nearer).
    pub room_m: f32,
}

/// Turning angles that cannot work: the start must be finite, above the stop and at most
/// half a turn, the stop at least 0.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "turning in place above {start_deg} degrees until within {stop_deg}: the start must lie above the stop (at least 0) and at most at 180 degrees"
)]
pub struct RotationShimError {
    /// The start angle asked for (degrees).
    pub start_deg: f32,
    /// The stop angle asked for (degrees).
    pub stop_deg: f32,
}

impl RotationShim {
    /// Room kept beyond the footprint's reach while turning in place (m).
    pub const MARGIN_M: f32 = 0.1;

    /// A shim for `config`'s robot that turns at its top rate once the point is more than
    /// `start_deg` degrees off the heading, until it is within `stop_deg`.
    pub fn for_robot(
        config: &EnvConfig,
        start_deg: f32,
        stop_deg: f32,
    ) -> Result<Self, RotationShimError> {
        if !(stop_deg >= 0.0 && start_deg > stop_deg && start_deg <= 180.0) {
            return Err(RotationShimError {
                start_deg,
                stop_deg,
            });
        }
        Ok(Self {
            start_rad: start_deg.to_radians(),
            stop_rad: stop_deg.to_radians(),
            turn_rate: config.robot.w_max,
            room_m: config.footprint.bounding_radius() + Self::MARGIN_M,
        })
    }

    /// The turn in place for a point at `angle` (rad, positive to the left), or `None` to
    /// let the policy drive; `turning` says whether the last step turned and is updated.
    fn command(&self, angle: f32, scan: &[f32], turning: &mut bool) -> Option<[f32; 2]> {
        let off = angle.abs();
        let wanted = off > self.start_rad || (*turning && off > self.stop_rad);
        // The scan is searched only when a turn is wanted (most steps it is not).
        *turning = wanted && scan.iter().all(|&r| r >= self.room_m);
        turning.then(|| [0.0, self.turn_rate.copysign(angle)])
    }
}

/// Makes controllers that share one loaded driver (its policies are shared; each controller
/// keeps its own run state).
#[derive(Debug, Clone)]
pub struct LearnedFactory<D> {
    prototype: D,
    /// Set when the controllers steer along a route.
    route: Option<RouteSource>,
    /// Set when they turn in place toward a route point far off their heading.
    shim: Option<RotationShim>,
    /// Set when they get the robot moving again once it is stuck.
    recovery: Option<StuckRecovery>,
    /// Set when their commands are checked against where the movers of the scan are going.
    shield: Option<Shield>,
}

/// Where a learned controller's routes come from.
#[derive(Debug, Clone)]
enum RouteSource {
    /// The route planned on the map at the start of each run.
    Map(RouteFollower),
    /// Routes planned on the robot's memory of its own scans ([`Explorer`]): no map.
    Memory(Box<Explorer>),
}

impl RouteSource {
    fn reset(&mut self, route: Option<&PlannedRoute>) {
        match self {
            RouteSource::Map(follower) => follower.reset(route),
            RouteSource::Memory(explorer) => explorer.reset(),
        }
    }

    /// The point to steer for, for the observation's `goal` (distance, angle) and `scan`
    /// taken at `pose`.
    fn steer_for(
        &mut self,
        goal: [f32; 2],
        scan: &LaserScan,
        pose: [f32; 3],
    ) -> Result<(f32, f32), ExplorerError> {
        let goal = (goal[0], goal[1]);
        match self {
            RouteSource::Map(follower) => Ok(follower.steer_for(goal, pose)),
            RouteSource::Memory(explorer) => explorer.steer_for(goal, scan, pose),
        }
    }
}

impl<D: LearnedDriver> LearnedFactory<D> {
    /// Wraps a loaded driver; its controllers see the observations as they are.
    pub fn new(prototype: D) -> Self {
        Self {
            prototype,
            route: None,
            shim: None,
            recovery: None,
            shield: None,
        }
    }

    /// Wraps a loaded driver as a local controller under a global planner: its controllers
    /// see, in place of the goal, the point `lookahead_m` ahead on each run's route (the goal
    /// itself once that is near, or where a run has no route).
    pub fn following_routes(prototype: D, lookahead_m: f32) -> Result<Self, LookaheadError> {
        Ok(Self {
            prototype,
            route: Some(RouteSource::Map(RouteFollower::new(lookahead_m)?)),
            shim: None,
            recovery: None,
            shield: None,
        })
    }

    /// Wraps a loaded driver as a local controller under routes planned on the robot's
    /// memory of its own scans (no map): its controllers see the point `lookahead_m` ahead on
    /// the newest route in place of the goal.
    pub fn exploring(
        prototype: D,
        lookahead_m: f32,
        config: ExplorerConfig,
    ) -> Result<Self, ExplorerError> {
        Ok(Self {
            prototype,
            route: Some(RouteSource::Memory(Box::new(Explorer::new(
                lookahead_m,
                config,
            )?))),
            shim: None,
            recovery: None,
            shield: None,
        })
    }

    /// The same controllers turning in place with `shim` where the route's point lies far
    /// off their heading (only when following routes, from the map or from memory).
    pub fn with_rotation_shim(self, shim: RotationShim) -> Self {
        Self {
            shim: Some(shim),
            ..self
        }
    }

    /// The same controllers trying other motions, as `recovery` says, whenever the robot
    /// stops moving under their commands.
    pub fn with_recovery(self, recovery: StuckRecovery) -> Self {
        Self {
            recovery: Some(recovery),
            ..self
        }
    }

    /// The same controllers with every command checked by `shield` (last, after the turn in
    /// place and the recovery) against where the movers of the scan are going.
    pub fn with_shield(self, shield: Shield) -> Self {
        Self {
            shield: Some(shield),
            ..self
        }
    }
}

impl<D: LearnedDriver> ControllerFactory<Observation> for LearnedFactory<D> {
    fn make(&self) -> Box<dyn Controller<Observation>> {
        Box::new(LearnedController {
            driver: self.prototype.clone(),
            route: self.route.clone(),
            shim: self.shim,
            recovery: self.recovery,
            recovering: RecoveryState::default(),
            shield: self.shield.clone().map(|s| (s, ShieldState::default())),
            turning: false,
            steered: None,
        })
    }
}

/// One run's driver.
struct LearnedController<D> {
    driver: D,
    route: Option<RouteSource>,
    shim: Option<RotationShim>,
    recovery: Option<StuckRecovery>,
    /// The run's recovery state (unused without `recovery`).
    recovering: RecoveryState,
    /// The safety filter and its run state, when commands are checked.
    shield: Option<(Shield, ShieldState)>,
    /// The last step turned in place.
    turning: bool,
    /// The observation with its goal replaced by the route's point, when following routes.
    steered: Option<Observation>,
}

impl<D> LearnedController<D> {
    /// The run's scan memory, for controllers that explore.
    fn explorer(&self) -> Option<&Explorer> {
        match &self.route {
            Some(RouteSource::Memory(explorer)) => Some(explorer),
            _ => None,
        }
    }
}

impl<D: LearnedDriver> Controller<Observation> for LearnedController<D> {
    fn reset(&mut self, _run_seed: u64, route: Option<&PlannedRoute>) {
        // The deployed policies are deterministic: nothing to seed.
        self.driver.reset();
        self.turning = false;
        self.recovering.reset();
        if let Some((_, state)) = &mut self.shield {
            state.reset();
        }
        if let Some(source) = &mut self.route {
            source.reset(route);
        }
    }

    fn act(
        &mut self,
        observation: &Observation,
        pose: [f32; 3],
    ) -> Result<Action, ControllerError> {
        // The scan the memory gets: without the movers' returns where the filter says so.
        let mut for_memory = None;
        let explores = self.explorer().is_some();
        if let Some((shield, state)) = &mut self.shield {
            shield.observe(state, &observation.scan, pose);
            if shield.keeps_movers_out_of_memory() && explores {
                let mut masked = observation.scan.clone();
                shield.without_movers(state, &mut masked.ranges);
                for_memory = Some(masked);
            }
        }
        let seen = match &mut self.route {
            None => observation,
            Some(source) => {
                let scan = for_memory.as_ref().unwrap_or(&observation.scan);
                let (distance, angle) = source.steer_for(observation.goal, scan, pose)?;
                let steered = self.steered.get_or_insert_with(|| observation.clone());
                steered.clone_from(observation);
                steered.goal = [distance, angle];
                &*steered
            }
        };
        // The driver sees every observation, so its state runs on while the shim turns.
        let [v, w] = self.driver.act(seen)?;
        let shim = self.route.as_ref().and(self.shim.as_ref());
        let turn = shim.and_then(|s| s.command(seen.goal[1], &seen.scan.ranges, &mut self.turning));
        let mut command = turn.unwrap_or([v, w]);
        if let Some(recovery) = &self.recovery {
            command = self
                .recovering
                .command(recovery, pose, &seen.scan.ranges, command);
        }
        if let Some((shield, state)) = &mut self.shield {
            let [distance, angle] = seen.goal;
            let target = point_from_robot(pose, (distance, angle));
            command = shield.command(state, &seen.scan, pose, command, target);
        }
        let [v, w] = command;
        Ok(Action { v, w })
    }

    fn skill_weights(&self) -> Option<[f32; 5]> {
        self.driver.skill_weights()
    }

    fn memory_counts(&self) -> Option<ExplorerCounts> {
        self.explorer().map(|e| e.counts())
    }

    fn shield_replaced(&self) -> Option<u32> {
        self.shield.as_ref().map(|(_, state)| state.replaced())
    }

    fn pedestrian_truth_wanted(&self) -> Option<usize> {
        self.shield.as_ref()?.0.truth_steps_wanted()
    }

    fn see_pedestrian_truth(&mut self, truth: PedestrianTruth) {
        if let Some((_, state)) = &mut self.shield {
            state.see_truth(truth);
        }
    }

    fn memory_snapshot(&self) -> Option<MemorySnapshot> {
        self.explorer()?.snapshot()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shim() -> RotationShim {
        RotationShim::for_robot(&EnvConfig::default(), 45.0, 20.0).expect("valid angles")
    }

    #[test]
    fn the_shim_turns_toward_a_point_far_off_the_heading_until_it_is_near_ahead() {
        let shim = shim();
        let open = [5.0f32; 16];
        let mut turning = false;
        // 30 degrees off: the policy drives.
        assert_eq!(shim.command(30f32.to_radians(), &open, &mut turning), None);
        // 100 degrees to the right: a turn in place to the right at the top rate.
        let w_max = EnvConfig::default().robot.w_max;
        assert_eq!(
            shim.command(-100f32.to_radians(), &open, &mut turning),
            Some([0.0, -w_max])
        );
        // Once turning it goes on below the start angle, down to the stop angle.
        assert_eq!(
            shim.command(-30f32.to_radians(), &open, &mut turning),
            Some([0.0, -w_max])
        );
        assert_eq!(shim.command(-15f32.to_radians(), &open, &mut turning), None);
        assert_eq!(shim.command(-30f32.to_radians(), &open, &mut turning), None);
        // Behind and to the left: to the left.
        assert_eq!(
            shim.command(170f32.to_radians(), &open, &mut turning),
            Some([0.0, w_max])
        );
    }

    #[test]
    fn the_shim_leaves_the_policy_to_drive_where_a_wall_is_within_the_footprints_reach() {
        let shim = shim();
        let mut near = [5.0f32; 16];
        near[7] = shim.room_m - 0.05;
        let mut turning = true;
        assert_eq!(shim.command(120f32.to_radians(), &near, &mut turning), None);
        assert!(!turning);
        // A return just beyond the reach leaves room.
        near[7] = shim.room_m + 0.05;
        assert!(
            shim.command(120f32.to_radians(), &near, &mut turning)
                .is_some()
        );
        // The reach covers the footprint's far corner (0.7 m behind, 0.4 m aside).
        assert!(shim.room_m > 0.7f32.hypot(0.4));
    }

    #[test]
    fn unusable_angles_are_rejected() {
        let config = EnvConfig::default();
        for (start, stop) in [(20.0, 20.0), (190.0, 20.0), (f32::NAN, 20.0), (45.0, -1.0)] {
            assert!(
                RotationShim::for_robot(&config, start, stop).is_err(),
                "{start} {stop}"
            );
        }
    }

    /// A policy that always drives straight on.
    #[derive(Clone)]
    struct StraightOn;

    impl LearnedDriver for StraightOn {
        fn reset(&mut self) {}

        fn act(&mut self, _observation: &Observation) -> Result<[f32; 2], HrlError> {
            Ok([0.5, 0.0])
        }

        fn skill_weights(&self) -> Option<[f32; 5]> {
            None
        }
    }

    #[test]
    fn a_controller_with_recovery_tries_another_motion_once_the_robot_stays_put() {
        let config = EnvConfig::default();
        let recovery = StuckRecovery::for_robot(&config, 2, 5).expect("valid settings");
        let observation = Observation {
            scan: nav_sim::lidar::LaserScan {
                angle_min: -std::f32::consts::PI,
                angle_increment: std::f32::consts::TAU / 8.0,
                range_max: 25.0,
                ranges: vec![3.0; 8],
            },
            velocity: [0.0, 0.0],
            goal: [5.0, 0.0],
            odometry: [0.0; 3],
            history: Vec::new(),
        };
        let factory = LearnedFactory::new(StraightOn);
        let commands = |factory: &dyn ControllerFactory<Observation>| -> Vec<[f32; 2]> {
            let mut controller = factory.make();
            controller.reset(0, None);
            (0..4)
                .map(|_| {
                    let a = controller.act(&observation, [1.0, 1.0, 0.0]).unwrap();
                    [a.v, a.w]
                })
                .collect()
        };
        // Without recovery the policy pushes on for ever.
        assert_eq!(commands(&factory), vec![[0.5, 0.0]; 4]);
        // A safety filter with nothing moving in the scan leaves every command as it is, and
        // counts what it replaced (nothing) where one is there.
        let shield = crate::shield::Shield::for_robot(Default::default(), &config, 0.0)
            .expect("valid settings");
        let filtered = LearnedFactory::new(StraightOn).with_shield(shield);
        assert_eq!(commands(&filtered), vec![[0.5, 0.0]; 4]);
        assert_eq!(filtered.make().shield_replaced(), Some(0));
        assert_eq!(factory.make().shield_replaced(), None);
        // With it, after two steps without motion (the second and third) a turn in place.
        let with = factory.with_recovery(recovery);
        let got = commands(&with);
        assert_eq!(got[..2], [[0.5, 0.0]; 2]);
        assert_eq!(got[2][0], 0.0);
        assert_eq!(got[2][1].abs(), config.robot.w_max);
    }
}
