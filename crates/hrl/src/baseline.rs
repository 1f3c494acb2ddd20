//! The flat learned baselines of the paper's comparison, LONG (Long et al. 2018) and GRING
//! (Guldenring et al. 2020): one policy from the scan and the goal straight to `(v, w)`, with
//! no skill weights and no planner.
//!
//! Each keeps its own paper's inputs and reward, as their public code sets them up:
//! - LONG: the front 180 degrees of the last three scans, clipped to 6 m and normalised as
//!   `r / 6 - 0.5`; reward `2.5 * progress + 15` at the goal `- 15` on a crash, and
//!   `-0.1 |w|` when `|w| > 1.05` rad/s (beyond this robot's limit, so never).
//! - GRING: 90 beams spread over 360 degrees, clipped to 10 m and normalised as
//!   `r / 10 - 0.5`; reward `4.5 * progress` when approaching the goal and `5.5 *
//!   progress` when moving away, `+10` at the goal, `-7` on a crash, and
//!   [`STANDING_PENALTY`] for every step slower than [`STANDING_SPEED`].
//!
//! Progress is the drop in goal distance in metres. Both see the state segment of the other
//! agents (speed, turn rate, goal distance and direction). What differs from the originals,
//! and why, is in docs/ARCHITECTURE.md: SAC instead of PPO, and the scan through min-pooled
//! sectors (LONG) or an MLP (GRING) instead of their convolutions.

use std::collections::VecDeque;

use nav_sim::config::RobotLimits;
use nav_sim::env::{Observation, Step};
use sac::{EncoderConfig, ObsLayout, Pool, Segment};
use serde::{Deserialize, Serialize};

use crate::error::HrlError;
use crate::observation::{STATE_LEN, state_features};

/// GRING's penalty per step while the robot (nearly) stands still.
pub const STANDING_PENALTY: f32 = -0.01;

/// Forward speeds below this many m/s count as standing still for GRING's reward.
pub const STANDING_SPEED: f32 = 0.05;

/// A flat baseline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Baseline {
    /// Long et al. 2018.
    Long,
    /// Guldenring et al. 2020.
    Gring,
}

impl Baseline {
    /// Scans the observation stacks, newest first.
    pub fn frames(self) -> usize {
        match self {
            Self::Long => 3,
            Self::Gring => 1,
        }
    }

    /// Ranges beyond this many metres are clipped.
    pub fn clip_m(self) -> f32 {
        match self {
            Self::Long => 6.0,
            Self::Gring => 10.0,
        }
    }

    /// The beams of a full-turn scan of `beams` beams (beam 0 behind the robot, as
    /// `nav-sim` casts them) that this baseline reads, in order.
    pub fn picked_beams(self, beams: usize) -> Vec<usize> {
        match self {
            // Robot-frame angles in [-pi/2, pi/2): the front half.
            Self::Long => (beams / 4..beams / 4 + beams / 2).collect(),
            Self::Gring => (0..90)
                .map(|k| (k * beams + 45) / 90 % beams.max(1))
                .collect(),
        }
    }

    /// This baseline's reward for one step; `scale` is the simulator's reward scale (its
    /// progress term is `scale` times the drop in goal distance).
    pub fn reward(self, step: &Step, scale: f32) -> f32 {
        let [v, w] = step.observation.velocity;
        let progress = step.reward.progress / scale;
        let goal = step.info.reached_goal;
        let crash = step.info.crashed;
        let flag = |b: bool, value: f32| if b { value } else { 0.0 };
        match self {
            Self::Long => {
                let spin = if w.abs() > 1.05 { -0.1 * w.abs() } else { 0.0 };
                2.5 * progress + flag(goal, 15.0) + flag(crash, -15.0) + spin
            }
            Self::Gring => {
                let rate = if progress >= 0.0 { 4.5 } else { 5.5 };
                let standing = v.abs() < STANDING_SPEED;
                rate * progress
                    + flag(goal, 10.0)
                    + flag(crash, -7.0)
                    + flag(standing, STANDING_PENALTY)
            }
        }
    }
}

/// The last scans of one robot, as a baseline reads them (picked, clipped, normalised),
/// newest first.
#[derive(Debug, Clone, PartialEq)]
pub struct ScanHistory {
    frames: VecDeque<Vec<f32>>,
}

/// Turns simulator observations into a baseline's flat observation vector:
/// `frames` picked scans, newest first, then the state segment.
#[derive(Debug, Clone)]
pub struct BaselineEncoder {
    baseline: Baseline,
    picks: Vec<usize>,
    beams: usize,
    limits: RobotLimits,
    goal_distance_clip: f32,
}

impl BaselineEncoder {
    /// An encoder for `baseline` on scans of `beams` beams.
    pub fn new(
        baseline: Baseline,
        limits: RobotLimits,
        beams: usize,
        goal_distance_clip: f32,
    ) -> Result<Self, HrlError> {
        let picks = baseline.picked_beams(beams);
        let enough = match baseline {
            Baseline::Long => beams >= 8 && beams.is_multiple_of(8),
            Baseline::Gring => beams >= 90,
        };
        if !enough {
            return Err(HrlError::Config {
                field: "env.lidar.beams".into(),
                problem: format!(
                    "{beams} beams do not fit {baseline:?} (LONG needs a multiple of 8, GRING \
                     at least 90)"
                ),
            });
        }
        if !(goal_distance_clip.is_finite() && goal_distance_clip > 0.0) {
            return Err(HrlError::Config {
                field: "observation.goal_distance_clip".into(),
                problem: "must be a finite number > 0".into(),
            });
        }
        Ok(Self {
            baseline,
            picks,
            beams,
            limits,
            goal_distance_clip,
        })
    }

    /// The baseline this encoder serves.
    pub fn baseline(&self) -> Baseline {
        self.baseline
    }

    /// Length of the encoded observation.
    pub fn len(&self) -> usize {
        self.baseline.frames() * self.picks.len() + STATE_LEN
    }

    /// Always false: an observation has at least a scan.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The layout `sac` builds the networks from.
    pub fn layout(&self) -> ObsLayout {
        let scan_len = self.baseline.frames() * self.picks.len();
        let encoder = match self.baseline {
            // Sectors of 4 beams (2.8 degrees), never across two frames.
            Baseline::Long => EncoderConfig::Sectors {
                sectors: scan_len / 4,
                pool: Pool::Min,
                hidden: vec![256],
            },
            Baseline::Gring => EncoderConfig::Mlp { hidden: vec![256] },
        };
        ObsLayout {
            segments: vec![
                Segment {
                    name: "scan".into(),
                    len: scan_len,
                    encoder,
                },
                Segment {
                    name: "state".into(),
                    len: STATE_LEN,
                    encoder: EncoderConfig::Identity,
                },
            ],
        }
    }

    /// The picked, clipped and normalised ranges of `obs`.
    fn frame(&self, obs: &Observation) -> Result<Vec<f32>, HrlError> {
        let ranges = &obs.scan.ranges;
        if ranges.len() != self.beams {
            return Err(HrlError::Input(format!(
                "scan has {} beams, the encoder expects {}",
                ranges.len(),
                self.beams
            )));
        }
        let clip = self.baseline.clip_m();
        Ok(self
            .picks
            .iter()
            .map(|&i| {
                let r = ranges[i];
                let r = if r.is_nan() { clip } else { r.clamp(0.0, clip) };
                r / clip - 0.5
            })
            .collect())
    }

    /// The history at the start of an episode: every frame is the first scan.
    pub fn start(&self, obs: &Observation) -> Result<ScanHistory, HrlError> {
        let frame = self.frame(obs)?;
        Ok(ScanHistory {
            frames: std::iter::repeat_n(frame, self.baseline.frames()).collect(),
        })
    }

    /// Adds the scan of `obs` as the newest frame of `history`.
    pub fn observe(&self, history: &mut ScanHistory, obs: &Observation) -> Result<(), HrlError> {
        let frame = self.frame(obs)?;
        history.frames.pop_back();
        history.frames.push_front(frame);
        Ok(())
    }

    /// Appends the encoded observation (the frames of `history`, then the state of `obs`) to
    /// `out`.
    pub fn encode_into(
        &self,
        history: &ScanHistory,
        obs: &Observation,
        out: &mut Vec<f32>,
    ) -> Result<(), HrlError> {
        if history.frames.len() != self.baseline.frames()
            || history.frames.iter().any(|f| f.len() != self.picks.len())
        {
            return Err(HrlError::Input(
                "the scan history was not started by this encoder".into(),
            ));
        }
        for frame in &history.frames {
            out.extend_from_slice(frame);
        }
        out.extend(state_features(obs, &self.limits, self.goal_distance_clip));
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::tests::observation_with;
    use nav_sim::env::StepInfo;
    use nav_sim::reward::RewardTerms;

    fn observation(ranges: Vec<f32>, velocity: [f32; 2]) -> Observation {
        observation_with(ranges, velocity, [4.0, 0.3])
    }

    fn step(progress_m: f32, goal: bool, crash: bool, velocity: [f32; 2]) -> Step {
        Step {
            observation: observation(vec![3.0; 512], velocity),
            reward: RewardTerms {
                progress: 15.0 * progress_m,
                ..RewardTerms::default()
            },
            terminated: goal || crash,
            truncated: false,
            info: StepInfo {
                crashed: crash,
                pedestrian_crash: false,
                robot_drove_into_pedestrian: false,
                reached_goal: goal,
                crashes: usize::from(crash),
                path_length: 1.0,
                steps: 1,
            },
        }
    }

    #[test]
    fn rewards_follow_the_papers() {
        let long = Baseline::Long;
        assert!((long.reward(&step(0.1, false, false, [0.3, 0.2]), 15.0) - 0.25).abs() < 1e-6);
        assert!((long.reward(&step(0.0, true, false, [0.3, 0.2]), 15.0) - 15.0).abs() < 1e-6);
        assert!((long.reward(&step(0.0, false, true, [0.3, 0.2]), 15.0) + 15.0).abs() < 1e-6);
        assert!((long.reward(&step(0.0, false, false, [0.3, 2.0]), 15.0) + 0.2).abs() < 1e-6);
        let gring = Baseline::Gring;
        assert!((gring.reward(&step(0.1, false, false, [0.3, 0.0]), 15.0) - 0.45).abs() < 1e-6);
        assert!((gring.reward(&step(-0.1, false, false, [0.3, 0.0]), 15.0) + 0.55).abs() < 1e-6);
        assert!((gring.reward(&step(0.0, true, false, [0.3, 0.0]), 15.0) - 10.0).abs() < 1e-6);
        assert!((gring.reward(&step(0.0, false, true, [0.3, 0.0]), 15.0) + 7.0).abs() < 1e-6);
        assert!(
            (gring.reward(&step(0.0, false, false, [0.0, 0.0]), 15.0) - STANDING_PENALTY).abs()
                < 1e-6
        );
    }

    #[test]
    fn picked_beams_cover_the_papers_fields_of_view() {
        let long = Baseline::Long.picked_beams(512);
        assert_eq!(long.len(), 256);
        // Beam i looks at -pi + i * 2 pi / 512: the front half runs from -pi/2 to pi/2.
        assert_eq!((long[0], long[255]), (128, 383));
        let gring = Baseline::Gring.picked_beams(512);
        assert_eq!(gring.len(), 90);
        assert!(gring.windows(2).all(|p| p[1] > p[0]) && gring[89] < 512);
        assert!(BaselineEncoder::new(Baseline::Gring, RobotLimits::default(), 60, 25.0).is_err());
        assert!(BaselineEncoder::new(Baseline::Long, RobotLimits::default(), 100, 25.0).is_err());
    }

    #[test]
    fn history_stacks_the_newest_scan_first() {
        let e = BaselineEncoder::new(Baseline::Long, RobotLimits::default(), 512, 25.0).unwrap();
        let first = observation(vec![1.5; 512], [0.0, 0.0]);
        let mut history = e.start(&first).unwrap();
        let second = observation(vec![4.5; 512], [0.2, 0.0]);
        e.observe(&mut history, &second).unwrap();
        let mut out = Vec::new();
        e.encode_into(&history, &second, &mut out).unwrap();
        assert_eq!(out.len(), e.len());
        assert_eq!(e.layout().raw_dim(), e.len());
        // 4.5 / 6 - 0.5, then the first scan twice (1.5 / 6 - 0.5).
        assert_eq!(out[0], 0.25);
        assert_eq!(out[256], -0.25);
        assert_eq!(out[512], -0.25);
        assert!(out.iter().all(|x| x.is_finite()));
        let wrong = observation(vec![1.0; 100], [0.0, 0.0]);
        assert!(e.observe(&mut history, &wrong).is_err());
        let g = BaselineEncoder::new(Baseline::Gring, RobotLimits::default(), 512, 25.0).unwrap();
        assert!(g.encode_into(&history, &second, &mut out).is_err());
    }
}
