//! Getting a stuck robot moving again: when the commands of the policy leave the robot where
//! it is for several steps in a row (pressed against a wall, each step's motion undone), the
//! controller tries other motions in turn, holds the first one that moves the robot for a
//! moment, and then hands back to the policy. The recovery behaviours of a navigation stack
//! (Nav2's spin and drive-on) play this part in front of its local controllers.

use nav_sim::config::EnvConfig;

/// When and how a controller gets its robot moving again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StuckRecovery {
    /// Steps in a row with a command to move and the pose unchanged before recovering.
    pub after_steps: u32,
    /// Steps the escape that moved the robot is held before the policy drives again.
    pub hold_steps: u32,
    /// Forward speed of the escapes that drive (m/s).
    pub speed: f32,
    /// Turn rate of the escapes that turn (rad/s).
    pub turn_rate: f32,
    /// Speed of the escape that backs up straight (m/s, below 0), or 0 for a robot that
    /// drives forward only (the paper's): then there is no such escape.
    pub reverse_speed: f32,
}

/// Recovery settings that cannot work: both step counts must be at least 1.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error(
    "recovering after {after_steps} steps without motion, holding an escape {hold_steps} steps: both must be at least 1"
)]
pub struct StuckRecoveryError {
    /// The steps without motion asked for.
    pub after_steps: u32,
    /// The hold asked for.
    pub hold_steps: u32,
}

/// A pose change below this (metres, and radians of heading) counts as no motion.
const STILL_TOLERANCE: f32 = 1e-4;

impl StuckRecovery {
    /// Recovery for `config`'s robot, at half its top speed and its top turn rate, after
    /// `after_steps` steps without motion, holding an escape `hold_steps` steps.
    pub fn for_robot(
        config: &EnvConfig,
        after_steps: u32,
        hold_steps: u32,
    ) -> Result<Self, StuckRecoveryError> {
        if after_steps == 0 || hold_steps == 0 {
            return Err(StuckRecoveryError {
                after_steps,
                hold_steps,
            });
        }
        Ok(Self {
            after_steps,
            hold_steps,
            speed: 0.5 * config.robot.v_max,
            turn_rate: config.robot.w_max,
            reverse_speed: 0.5 * config.robot.v_min,
        })
    }

    /// These settings for a robot whose smallest forward speed is `v_min` (m/s, at most 0):
    /// one that can back up gets the escape that backs up at half that speed.
    pub fn backing_up_to(self, v_min: f32) -> Self {
        Self {
            reverse_speed: 0.5 * v_min.min(0.0),
            ..self
        }
    }

    /// The escapes in the order they are tried, turning first toward `side` (+1 left, -1
    /// right): a turn in place each way, backing up straight (for a robot that can), a
    /// forward arc each way, straight on.
    fn escape(&self, index: usize, side: f32) -> [f32; 2] {
        let w = self.turn_rate * side;
        let escapes = [
            [0.0, w],
            [0.0, -w],
            [self.reverse_speed, 0.0],
            [self.speed, w],
            [self.speed, -w],
            [self.speed, 0.0],
        ];
        let forward_only = self.reverse_speed >= 0.0;
        let k = index % (escapes.len() - usize::from(forward_only));
        escapes[if forward_only && k >= BACK_UP {
            k + 1
        } else {
            k
        }]
    }
}

/// Where backing up stands among the escapes.
const BACK_UP: usize = 2;

/// One run's recovery state.
#[derive(Debug, Clone, Default)]
pub struct RecoveryState {
    /// The pose of the last step and whether its command asked for motion.
    last: Option<([f32; 3], bool)>,
    /// Steps in a row that asked for motion and did not move.
    still: u32,
    /// The escape being tried: its index, the side turned to first, steps it has moved.
    escaping: Option<(usize, f32, u32)>,
    /// Recoveries started in this run.
    recoveries: u32,
}

impl RecoveryState {
    /// Forgets the previous run.
    pub fn reset(&mut self) {
        *self = Self::default();
    }

    /// Recoveries started since the last reset.
    pub fn recoveries(&self) -> u32 {
        self.recoveries
    }

    /// The command for this step: `policy` (the command the policy chose), or an escape of
    /// `recovery` while the robot, now at `pose`, is stuck; `ranges` is the scan (beam 0
    /// behind, counter-clockwise), which tells the side with more room.
    pub fn command(
        &mut self,
        recovery: &StuckRecovery,
        pose: [f32; 3],
        ranges: &[f32],
        policy: [f32; 2],
    ) -> [f32; 2] {
        let moved = self.last.is_none_or(|(last, _)| {
            last.iter()
                .zip(&pose)
                .any(|(a, b)| (a - b).abs() > STILL_TOLERANCE)
        });
        let asked_to_move = self.last.is_some_and(|(_, asked)| asked);
        self.still = if moved || !asked_to_move {
            0
        } else {
            self.still + 1
        };
        self.escaping = match self.escaping {
            // The escape moved the robot: hold it, then hand back to the policy.
            Some((index, side, held)) if moved => {
                (held + 1 < recovery.hold_steps).then_some((index, side, held + 1))
            }
            // It did not: the next one.
            Some((index, side, _)) => Some((index + 1, side, 0)),
            None if self.still >= recovery.after_steps => {
                self.recoveries += 1;
                Some((0, roomier_side(ranges), 0))
            }
            None => None,
        };
        let command = match self.escaping {
            Some((index, side, _)) => recovery.escape(index, side),
            None => policy,
        };
        self.last = Some((pose, command != [0.0, 0.0]));
        command
    }
}

/// +1 when the left half of the scan sees more room in all than the right, else -1 (beam 0
/// looks behind, beam `n / 2` ahead, the beams turn counter-clockwise: the right side comes
/// first). A range that is not a number counts as no room.
fn roomier_side(ranges: &[f32]) -> f32 {
    let half = ranges.len() / 2;
    let room = |beams: &[f32]| -> f32 { beams.iter().filter(|r| r.is_finite()).sum() };
    if room(&ranges[half..]) > room(&ranges[..half]) {
        1.0
    } else {
        -1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn recovery() -> StuckRecovery {
        StuckRecovery::for_robot(&EnvConfig::default(), 3, 2).expect("valid settings")
    }

    #[test]
    fn a_robot_that_stops_moving_tries_escapes_holds_the_one_that_moves_then_the_policy_drives() {
        let r = recovery();
        let mut state = RecoveryState::default();
        // More room on the left (the second half of the scan).
        let mut ranges = vec![1.0f32; 8];
        ranges[4..].fill(5.0);
        let forward = [0.5, 0.0];
        let stuck = [1.0, 2.0, 0.3];
        // The first step, then three steps that asked to move and did not: the policy still
        // drives until the third.
        assert_eq!(state.command(&r, stuck, &ranges, forward), forward);
        assert_eq!(state.command(&r, stuck, &ranges, forward), forward);
        assert_eq!(state.command(&r, stuck, &ranges, forward), forward);
        // Stuck for 3 steps: a turn in place to the left, the roomier side.
        assert_eq!(
            state.command(&r, stuck, &ranges, forward),
            [0.0, r.turn_rate]
        );
        assert_eq!(state.recoveries(), 1);
        // It did not move: the other way, then a forward arc.
        assert_eq!(
            state.command(&r, stuck, &ranges, forward),
            [0.0, -r.turn_rate]
        );
        assert_eq!(
            state.command(&r, stuck, &ranges, forward),
            [r.speed, r.turn_rate]
        );
        // The arc moved the robot: held one more step (hold 2), then the policy drives.
        let moved = [1.05, 2.0, 0.4];
        assert_eq!(
            state.command(&r, moved, &ranges, forward),
            [r.speed, r.turn_rate]
        );
        let moved_on = [1.1, 2.02, 0.5];
        assert_eq!(state.command(&r, moved_on, &ranges, forward), forward);
        assert_eq!(state.recoveries(), 1);
        state.reset();
        assert_eq!(state.recoveries(), 0);
    }

    #[test]
    fn a_robot_that_can_back_up_tries_backing_up_after_the_turns_in_place() {
        let r = recovery().backing_up_to(-0.2);
        assert_eq!(r.reverse_speed, -0.1);
        let w = r.turn_rate;
        let order: Vec<[f32; 2]> = (0..7).map(|k| r.escape(k, 1.0)).collect();
        assert_eq!(
            order,
            [
                [0.0, w],
                [0.0, -w],
                [-0.1, 0.0],
                [r.speed, w],
                [r.speed, -w],
                [r.speed, 0.0],
                [0.0, w],
            ]
        );
        // Forward only: five escapes, none backs up.
        let forward = recovery();
        assert!((0..10).all(|k| forward.escape(k, 1.0)[0] >= 0.0));
        assert_eq!(forward.escape(5, 1.0), [0.0, w]);
        assert_eq!(recovery().backing_up_to(0.3), forward);
    }

    #[test]
    fn standing_still_on_purpose_or_moving_is_not_being_stuck() {
        let r = recovery();
        let mut state = RecoveryState::default();
        let ranges = [2.0f32; 8];
        let pose = [0.0, 0.0, 0.0];
        // The policy asks to stand still: the pose stays, nothing to recover from.
        for _ in 0..10 {
            assert_eq!(state.command(&r, pose, &ranges, [0.0, 0.0]), [0.0, 0.0]);
        }
        // A robot that moves a little every step is not stuck either.
        for k in 0..10 {
            let pose = [0.01 * k as f32, 0.0, 0.0];
            assert_eq!(state.command(&r, pose, &ranges, [0.1, 0.0]), [0.1, 0.0]);
        }
        assert_eq!(state.recoveries(), 0);
    }

    #[test]
    fn the_right_is_chosen_when_it_has_more_room_and_bad_settings_are_rejected() {
        let mut ranges = vec![5.0f32; 8];
        ranges[4..].fill(1.0);
        assert_eq!(roomier_side(&ranges), -1.0);
        ranges[4..].fill(f32::NAN);
        assert_eq!(roomier_side(&ranges), -1.0);
        let config = EnvConfig::default();
        assert!(StuckRecovery::for_robot(&config, 0, 5).is_err());
        assert!(StuckRecovery::for_robot(&config, 5, 0).is_err());
    }
}
