//! What each level of the hierarchy sees: the simulator's observation turned into the flat
//! vector that `sac` learns from, and the layout that tells `sac` how to encode it.
//!
//! Segments, in order:
//! - `scan`: the 512 ranges clipped to `[0, scan_clip]` m and normalised as
//!   `r / scan_clip - 0.5` (the reference's normalisation). `sac` min-pools them into
//!   `scan_sectors` sectors when a transition is stored, so the networks see the nearest
//!   obstacle of each sector at a fraction of the cost of the reference's Conv1d encoder.
//! - `history` (with `scan_history = k > 1`): the `k - 1` earlier scans of the observation,
//!   newest first, each normalised and pooled as the scan (LONG stacks 3 scans this way).
//! - `ec` (EC-HRL high levels only, Fig. 3's EC module): the 72 features of `ec-metrics`
//!   (36 directions, neighbourhood 7) on the raw scan (clipped at `ec_clip` when set),
//!   through their own MLP branch.
//! - `temporal` (with `temporal = true`, any level; beyond the paper): the 72 temporal
//!   features of `ec-metrics` between the previous scan and this one, the robot's motion
//!   between them taken from the odometry (motion rates divided by their 5 m/s cap, so
//!   that every feature lies in [0, 1]), through an MLP branch of the `ec` branch's widths.
//! - `state`: `(v - v_min) / (v_max - v_min) * 2 - 1` (`v / v_max * 2 - 1` for the paper's
//!   forward-only robot), `w / w_max`, `min(d, goal_distance_clip) /
//!   goal_distance_clip * 2 - 1`, `sin(angle)`, `cos(angle)` of the goal in the robot frame.
//!   The angle goes in as sine and cosine so that a goal straight behind the robot has no
//!   jump between -pi and pi.
//! - `weights` (low level only): the five skill weights mapped to `[-0.5, 0.5]`.

use ec_metrics::{
    EcConfig, EgoMotion, ScanView, TemporalConfig, features_from_scan, temporal_features,
};
use nav_sim::config::{MAX_SCAN_HISTORY, RobotLimits};
use nav_sim::env::Observation;
use sac::{ConvLayer, EncoderConfig, ObsLayout, Pool, Segment};
use serde::{Deserialize, Serialize};

use crate::error::HrlError;
use crate::weights::{SkillWeights, WEIGHT_COUNT};

/// Values in the `state` segment.
pub const STATE_LEN: usize = 5;

/// How observations are encoded; the same for both levels.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ObservationConfig {
    /// Ranges beyond this many metres are clipped (reference: 6 m).
    pub scan_clip: f32,
    /// Sectors the scan is min-pooled into before the networks (default 64, 5.6 degrees each).
    pub scan_sectors: usize,
    /// Hidden widths of the MLP on the pooled scan (default none: the sectors go straight to
    /// the trunk), or after the convolutions.
    pub scan_hidden: Vec<usize>,
    /// The paper's scan encoder (Fig. 3; the reference's layers are
    /// `[{ channels = 32, kernel = 5, stride = 2 }, { channels = 32, kernel = 3, stride = 2 }]`
    /// with `scan_hidden = [256]`): 1-D convolutions over all the clipped ranges in place of
    /// the pooled sectors. Empty (the default): the pooled sectors. Costly on a CPU.
    pub scan_conv: Vec<ConvLayer>,
    /// Hidden widths of the EC branch (default [64]).
    pub ec_hidden: Vec<usize>,
    /// EC directions (Table I: 36, so 72 features).
    pub ec_directions: usize,
    /// EC neighbourhood size |N_i| (Table I: 7).
    pub ec_neighbourhood: usize,
    /// EC features above this are clipped to it (default none: the paper's features as
    /// they are). Ranges near 0, as a pedestrian standing on the sensor gives, make the
    /// variation rate reach 1e8, beyond half precision (the replay buffer's default
    /// storage) and any useful input scale.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub ec_clip: Option<f32>,
    /// Goal distances beyond this many metres look the same (default 25 m).
    pub goal_distance_clip: f32,
    /// Scans the networks see: the current one and `scan_history - 1` earlier ones
    /// (default 1, the paper's; the observation must carry them: `[env] scan_history`).
    pub scan_history: usize,
    /// Adds the temporal features of `ec-metrics` between the previous and the current scan
    /// (default false, the paper's inputs; needs `[env] scan_history` of at least 2).
    pub temporal: bool,
}

impl Default for ObservationConfig {
    fn default() -> Self {
        Self {
            scan_clip: 6.0,
            scan_sectors: 64,
            scan_hidden: Vec::new(),
            scan_conv: Vec::new(),
            ec_hidden: vec![64],
            ec_directions: 36,
            ec_neighbourhood: 7,
            ec_clip: None,
            goal_distance_clip: 25.0,
            scan_history: 1,
            temporal: false,
        }
    }
}

impl ObservationConfig {
    /// Scans an observation must carry for this encoding: the current one and the earlier
    /// ones it stacks or compares.
    pub fn scans_needed(&self) -> usize {
        self.scan_history.max(if self.temporal { 2 } else { 1 })
    }
}

/// Which agent an observation is for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// The reward-conditioned low level: scan, state and skill weights.
    Low,
    /// The EC-HRL high level: scan, EC features and state.
    HighEc,
    /// The HRL high level (Lee et al.): scan and state, no EC features.
    HighPlain,
}

/// Turns simulator observations into one level's flat observation vector.
#[derive(Debug, Clone)]
pub struct ObservationEncoder {
    config: ObservationConfig,
    level: Level,
    ec: EcConfig,
    /// The settings of the temporal segment (its directions are the EC segment's).
    temporal: TemporalConfig,
    limits: RobotLimits,
    beams: usize,
    /// Where the state segment starts in an encoded observation.
    state_start: usize,
}

impl ObservationEncoder {
    /// An encoder for `level`, for a robot with `limits` and a scan of `beams` beams.
    pub fn new(
        config: &ObservationConfig,
        level: Level,
        limits: RobotLimits,
        beams: usize,
    ) -> Result<Self, HrlError> {
        let bad = |field: &str, problem: String| HrlError::Config {
            field: format!("observation.{field}"),
            problem,
        };
        if !(config.scan_clip.is_finite() && config.scan_clip > 0.0) {
            return Err(bad("scan_clip", "must be a finite number > 0".into()));
        }
        if config.scan_sectors == 0 || config.scan_sectors > beams {
            return Err(bad(
                "scan_sectors",
                format!("must lie in 1..={beams} (the scan's beams)"),
            ));
        }
        if let Some(clip) = config.ec_clip
            && !(clip.is_finite() && clip > 0.0)
        {
            return Err(bad(
                "ec_clip",
                format!("{clip} must be a finite number > 0"),
            ));
        }
        if !(config.goal_distance_clip.is_finite() && config.goal_distance_clip > 0.0) {
            return Err(bad(
                "goal_distance_clip",
                "must be a finite number > 0".into(),
            ));
        }
        let conv_len = config.scan_conv.iter().try_fold(beams, |len, layer| {
            let out = if layer.channels == 0 || layer.kernel == 0 {
                0
            } else {
                layer.output_len(len)
            };
            (out > 0).then_some(out)
        });
        if !config.scan_conv.is_empty() && conv_len.is_none() {
            return Err(bad(
                "scan_conv",
                format!(
                    "every layer needs channels, kernel and stride of at least 1, and the \
                     kernels must fit the {beams} ranges after the strides"
                ),
            ));
        }
        if !(1..=MAX_SCAN_HISTORY).contains(&config.scan_history) {
            return Err(bad(
                "scan_history",
                format!(
                    "{} must be from 1 to {MAX_SCAN_HISTORY}",
                    config.scan_history
                ),
            ));
        }
        limits.check_v_min().map_err(|problem| HrlError::Config {
            field: "env.robot.v_min".into(),
            problem,
        })?;
        let ec = EcConfig::new(config.ec_directions, config.ec_neighbourhood)
            .map_err(|e| bad("ec_directions / ec_neighbourhood", e.to_string()))?;
        if config.ec_directions > beams {
            return Err(bad(
                "ec_directions",
                format!("must be at most {beams} (the scan's beams)"),
            ));
        }
        let temporal = TemporalConfig::new(
            ec,
            TemporalConfig::DEFAULT_MAX_SPEED,
            TemporalConfig::DEFAULT_MOVING_THRESHOLD,
        )
        .map_err(|e| bad("temporal", e.to_string()))?;
        let mut encoder = Self {
            config: config.clone(),
            level,
            ec,
            temporal,
            limits,
            beams,
            state_start: 0,
        };
        encoder.state_start = encoder
            .layout()
            .segments
            .iter()
            .take_while(|s| s.name != "state")
            .map(|s| s.len)
            .sum();
        Ok(encoder)
    }

    /// The level this encoder serves.
    pub fn level(&self) -> Level {
        self.level
    }

    /// Length of the encoded observation.
    pub fn len(&self) -> usize {
        self.layout().raw_dim()
    }

    /// Always false: an observation has at least a scan.
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The layout `sac` needs to build its networks for this level.
    pub fn layout(&self) -> ObsLayout {
        let scan = if self.config.scan_conv.is_empty() {
            EncoderConfig::Sectors {
                sectors: self.config.scan_sectors,
                pool: Pool::Min,
                hidden: self.config.scan_hidden.clone(),
            }
        } else {
            EncoderConfig::Conv1d {
                layers: self.config.scan_conv.clone(),
                hidden: self.config.scan_hidden.clone(),
            }
        };
        let earlier = self.config.scan_history - 1;
        let history = (earlier > 0).then(|| Segment {
            name: "history".into(),
            len: earlier * self.beams,
            encoder: match &scan {
                EncoderConfig::Sectors {
                    sectors,
                    pool,
                    hidden,
                } => EncoderConfig::Sectors {
                    sectors: earlier * sectors,
                    pool: *pool,
                    hidden: hidden.clone(),
                },
                other => other.clone(),
            },
        });
        let feature_branch = || {
            if self.config.ec_hidden.is_empty() {
                EncoderConfig::Identity
            } else {
                EncoderConfig::Mlp {
                    hidden: self.config.ec_hidden.clone(),
                }
            }
        };
        let mut segments = vec![Segment {
            name: "scan".into(),
            len: self.beams,
            encoder: scan,
        }];
        segments.extend(history);
        if self.level == Level::HighEc {
            segments.push(Segment {
                name: "ec".into(),
                len: self.ec.feature_len(),
                encoder: feature_branch(),
            });
        }
        if self.config.temporal {
            segments.push(Segment {
                name: "temporal".into(),
                len: self.ec.feature_len(),
                encoder: feature_branch(),
            });
        }
        segments.push(Segment {
            name: "state".into(),
            len: STATE_LEN,
            encoder: EncoderConfig::Identity,
        });
        if self.level == Level::Low {
            segments.push(Segment {
                name: "weights".into(),
                len: WEIGHT_COUNT,
                encoder: EncoderConfig::Identity,
            });
        }
        ObsLayout { segments }
    }

    /// Appends the encoded `obs` to `out`. `weights` is used by the low level only (it must
    /// be given there).
    pub fn encode_into(
        &self,
        obs: &Observation,
        weights: Option<&SkillWeights>,
        out: &mut Vec<f32>,
    ) -> Result<(), HrlError> {
        let scan = &obs.scan;
        if scan.ranges.len() != self.beams {
            return Err(HrlError::Input(format!(
                "scan has {} beams, the encoder expects {}",
                scan.ranges.len(),
                self.beams
            )));
        }
        let needed = self.config.scans_needed() - 1;
        if obs.history.len() < needed {
            return Err(HrlError::Input(format!(
                "the observation carries {} earlier scans, this encoding needs {needed} \
                 (observation.scan_history or observation.temporal; a simulator gives them \
                 with [env] scan_history of at least {})",
                obs.history.len(),
                needed + 1
            )));
        }
        if let Some(past) = obs.history[..needed]
            .iter()
            .find(|p| p.ranges.len() != self.beams)
        {
            return Err(HrlError::Input(format!(
                "an earlier scan has {} beams, the encoder expects {}",
                past.ranges.len(),
                self.beams
            )));
        }
        let clip = self.config.scan_clip;
        let normalised = |ranges: &[f32], out: &mut Vec<f32>| {
            out.extend(ranges.iter().map(|&r| {
                let r = if r.is_nan() { clip } else { r.clamp(0.0, clip) };
                r / clip - 0.5
            }));
        };
        normalised(&scan.ranges, out);
        for past in &obs.history[..self.config.scan_history - 1] {
            normalised(&past.ranges, out);
        }
        let view = ScanView {
            ranges: &scan.ranges,
            angle_min: scan.angle_min,
            angle_increment: scan.angle_increment,
            range_max: scan.range_max,
        };
        if self.level == Level::HighEc {
            let start = out.len();
            out.resize(start + self.ec.feature_len(), 0.0);
            features_from_scan(&view, &self.ec, &mut out[start..])
                .map_err(|e| HrlError::Input(format!("EC features: {e}")))?;
            if let Some(clip) = self.config.ec_clip {
                for x in &mut out[start..] {
                    *x = x.min(clip);
                }
            }
        }
        if self.config.temporal {
            let previous = &obs.history[0];
            let start = out.len();
            out.resize(start + self.ec.feature_len(), 0.0);
            let motion = EgoMotion::between_poses(previous.odometry, obs.odometry, previous.age_s);
            let mut predicted = vec![0.0; self.beams];
            let features = &mut out[start..];
            temporal_features(
                &previous.ranges,
                &view,
                &motion,
                &self.temporal,
                &mut predicted,
                features,
            )
            .map_err(|e| HrlError::Input(format!("temporal features: {e}")))?;
            let rates = self.ec.directions();
            for rate in &mut features[..rates] {
                *rate /= TemporalConfig::DEFAULT_MAX_SPEED;
            }
        }
        out.extend(state_features(
            obs,
            &self.limits,
            self.config.goal_distance_clip,
        ));
        if self.level == Level::Low {
            let weights = weights.ok_or_else(|| {
                HrlError::Input("the low level's observation needs skill weights".into())
            })?;
            out.extend(weights.normalised());
        }
        Ok(())
    }
}

impl ObservationEncoder {
    /// Replaces the goal in an observation this encoder wrote (`encoded`, one observation)
    /// by `goal` = `(distance, angle)` in the robot frame: hindsight relabelling.
    pub fn rewrite_goal(&self, encoded: &mut [f32], goal: [f32; 2]) -> Result<(), HrlError> {
        if encoded.len() != self.len() {
            return Err(HrlError::Input(format!(
                "an encoded observation has {} numbers, this encoder writes {}",
                encoded.len(),
                self.len()
            )));
        }
        // Every segment before the state, then (v, w) before the goal entries.
        let start = self.state_start + 2;
        encoded[start..start + 3]
            .copy_from_slice(&goal_features(goal, self.config.goal_distance_clip));
        Ok(())
    }
}

/// The state segment of `obs` (see the module docs), for a robot with `limits`.
pub(crate) fn state_features(
    obs: &Observation,
    limits: &RobotLimits,
    goal_distance_clip: f32,
) -> [f32; STATE_LEN] {
    let [v, w] = obs.velocity;
    let [d, sin, cos] = goal_features(obs.goal, goal_distance_clip);
    let span = limits.v_max - limits.v_min;
    [
        finite_or((v - limits.v_min) / span, 0.0).clamp(0.0, 1.0) * 2.0 - 1.0,
        finite_or(w / limits.w_max, 0.0).clamp(-1.0, 1.0),
        d,
        sin,
        cos,
    ]
}

/// The goal entries of the state segment for a goal at `(distance, angle)` in the robot
/// frame; distances beyond `d_clip` look the same.
fn goal_features([distance, angle]: [f32; 2], d_clip: f32) -> [f32; 3] {
    let angle = finite_or(angle, 0.0);
    [
        finite_or(distance, d_clip).clamp(0.0, d_clip) / d_clip * 2.0 - 1.0,
        angle.sin(),
        angle.cos(),
    ]
}

/// `x` when finite, else `fallback`.
fn finite_or(x: f32, fallback: f32) -> f32 {
    if x.is_finite() { x } else { fallback }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use nav_sim::lidar::LaserScan;

    /// A full-turn scan of `ranges` (25 m range) with the robot's `velocity` and `goal`.
    pub(crate) fn observation_with(
        ranges: Vec<f32>,
        velocity: [f32; 2],
        goal: [f32; 2],
    ) -> Observation {
        let n = ranges.len();
        Observation {
            scan: LaserScan {
                angle_min: -std::f32::consts::PI,
                angle_increment: std::f32::consts::TAU / n as f32,
                range_max: 25.0,
                ranges,
            },
            velocity,
            goal,
            odometry: [0.0; 3],
            history: Vec::new(),
        }
    }

    fn observation(ranges: Vec<f32>) -> Observation {
        observation_with(ranges, [0.25, -0.32], [5.0, std::f32::consts::FRAC_PI_2])
    }

    fn encoder(level: Level) -> ObservationEncoder {
        ObservationEncoder::new(
            &ObservationConfig::default(),
            level,
            RobotLimits::default(),
            512,
        )
        .unwrap()
    }

    #[test]
    fn layouts_match_encoded_lengths() {
        let obs = observation((0..512).map(|i| 1.0 + (i % 13) as f32).collect());
        let w = SkillWeights([0.1; 5]);
        for (level, len) in [
            (Level::Low, 512 + STATE_LEN + 5),
            (Level::HighEc, 512 + 72 + STATE_LEN),
            (Level::HighPlain, 512 + STATE_LEN),
        ] {
            let e = encoder(level);
            let mut out = Vec::new();
            e.encode_into(&obs, Some(&w), &mut out).unwrap();
            assert_eq!(out.len(), len);
            assert_eq!(e.layout().raw_dim(), len);
            assert!(out.iter().all(|x| x.is_finite()));
        }
    }

    #[test]
    fn rewritten_goal_equals_encoding_with_that_goal() {
        let obs = observation((0..512).map(|i| 1.0 + (i % 7) as f32).collect());
        let w = SkillWeights([0.1; 5]);
        for level in [Level::Low, Level::HighEc, Level::HighPlain] {
            let e = encoder(level);
            let mut relabelled = Vec::new();
            e.encode_into(&obs, Some(&w), &mut relabelled).unwrap();
            let new_goal = [2.5, -3.0];
            e.rewrite_goal(&mut relabelled, new_goal).unwrap();
            let mut direct = Vec::new();
            let moved = Observation {
                goal: new_goal,
                ..obs.clone()
            };
            e.encode_into(&moved, Some(&w), &mut direct).unwrap();
            assert_eq!(relabelled, direct, "{level:?}");
            assert!(e.rewrite_goal(&mut relabelled[1..], new_goal).is_err());
        }
    }

    #[test]
    fn state_and_scan_are_normalised() {
        let mut ranges = vec![3.0; 512];
        ranges[0] = 100.0;
        ranges[1] = f32::NAN;
        let obs = observation(ranges);
        let mut out = Vec::new();
        let w = SkillWeights([0.0, 0.2, 0.1, 0.05, 0.15]);
        encoder(Level::Low)
            .encode_into(&obs, Some(&w), &mut out)
            .unwrap();
        assert_eq!(out[0], 0.5);
        assert_eq!(out[1], 0.5);
        assert_eq!(out[2], 0.0);
        let state = &out[512..512 + STATE_LEN];
        assert!((state[0] - 0.0).abs() < 1e-6); // v = v_max / 2
        assert!((state[1] + 0.5).abs() < 1e-6); // w = -w_max / 2
        assert!((state[2] - (5.0 / 25.0 * 2.0 - 1.0)).abs() < 1e-6);
        assert!((state[3] - 1.0).abs() < 1e-6 && state[4].abs() < 1e-6);
        assert_eq!(&out[512 + STATE_LEN..], &[-0.5, 0.5, 0.0, -0.25, 0.25]);
    }

    #[test]
    fn ec_segment_equals_ec_metrics_on_the_same_scan() {
        let ranges: Vec<f32> = (0..512)
            .map(|i| 2.0 + ((i * 7) % 31) as f32 * 0.3)
            .collect();
        let obs = observation(ranges.clone());
        let mut out = Vec::new();
        encoder(Level::HighEc)
            .encode_into(&obs, None, &mut out)
            .unwrap();
        let mut expected = [0.0f32; 72];
        let view = ScanView {
            ranges: &ranges,
            angle_min: obs.scan.angle_min,
            angle_increment: obs.scan.angle_increment,
            range_max: 25.0,
        };
        features_from_scan(&view, &EcConfig::paper(), &mut expected).unwrap();
        assert_eq!(&out[512..512 + 72], &expected[..]);
    }

    #[test]
    fn low_level_without_weights_and_bad_configs_are_errors() {
        let obs = observation(vec![3.0; 512]);
        assert!(
            encoder(Level::Low)
                .encode_into(&obs, None, &mut Vec::new())
                .is_err()
        );
        let bad = ObservationConfig {
            scan_sectors: 0,
            ..ObservationConfig::default()
        };
        let err = ObservationEncoder::new(&bad, Level::Low, RobotLimits::default(), 512)
            .unwrap_err()
            .to_string();
        assert!(err.contains("observation.scan_sectors"), "{err}");
        let bad_configs = [
            ObservationConfig {
                ec_neighbourhood: 6,
                ..ObservationConfig::default()
            },
            ObservationConfig {
                scan_history: 0,
                ..ObservationConfig::default()
            },
            ObservationConfig {
                ec_clip: Some(f32::NAN),
                ..ObservationConfig::default()
            },
        ];
        for bad in bad_configs {
            let made = ObservationEncoder::new(&bad, Level::HighEc, RobotLimits::default(), 512);
            assert!(made.is_err(), "{bad:?}");
        }
    }

    /// `obs` with one earlier scan `previous`, taken `age_s` earlier at `odometry`.
    fn with_previous(mut obs: Observation, previous: Vec<f32>, odometry: [f32; 3]) -> Observation {
        obs.history = vec![nav_sim::env::PastScan {
            ranges: previous,
            odometry,
            age_s: 0.2,
        }];
        obs
    }

    #[test]
    fn history_and_temporal_segments_hold_the_earlier_scan_and_its_motion_features() {
        let ranges: Vec<f32> = (0..512).map(|i| 2.0 + (i % 9) as f32 * 0.4).collect();
        let previous: Vec<f32> = ranges.iter().map(|r| r + 0.3).collect();
        let mut obs = with_previous(observation(ranges.clone()), previous.clone(), [0.0; 3]);
        obs.odometry = [0.1, 0.0, 0.05];
        let config = ObservationConfig {
            scan_history: 2,
            temporal: true,
            ..ObservationConfig::default()
        };
        let w = SkillWeights([0.1; 5]);
        for level in [Level::Low, Level::HighEc, Level::HighPlain] {
            let e = ObservationEncoder::new(&config, level, RobotLimits::default(), 512).unwrap();
            let mut out = Vec::new();
            e.encode_into(&obs, Some(&w), &mut out).unwrap();
            assert_eq!(out.len(), e.layout().raw_dim());
            let layout = e.layout();
            let names: Vec<&str> = layout.segments.iter().map(|s| s.name.as_str()).collect();
            let ec = usize::from(level == Level::HighEc) * 72;
            // The earlier scan follows the current one, normalised the same way.
            assert_eq!(out[512], (previous[0] / 6.0).min(1.0) - 0.5);
            assert_eq!(&names[..2], &["scan", "history"]);
            // The temporal features are ec-metrics' own, the motion rates over their cap.
            let mut expected = [0.0f32; 72];
            let mut predicted = vec![0.0; 512];
            temporal_features(
                &previous,
                &ScanView {
                    ranges: &ranges,
                    angle_min: obs.scan.angle_min,
                    angle_increment: obs.scan.angle_increment,
                    range_max: 25.0,
                },
                &EgoMotion::between_poses([0.0; 3], obs.odometry, 0.2),
                &TemporalConfig::paper(),
                &mut predicted,
                &mut expected,
            )
            .unwrap();
            let start = 1024 + ec;
            for (k, (&got, &want)) in out[start..start + 72].iter().zip(&expected).enumerate() {
                let want = if k < 36 { want / 5.0 } else { want };
                assert!((got - want).abs() < 1e-6, "{level:?} feature {k}");
                assert!((0.0..=1.0).contains(&got));
            }
            assert!(expected[..36].iter().any(|&m| m > 0.0));
            // The goal is rewritten behind every new segment.
            let mut moved = obs.clone();
            moved.goal = [1.0, 0.5];
            let mut direct = Vec::new();
            e.encode_into(&moved, Some(&w), &mut direct).unwrap();
            e.rewrite_goal(&mut out, moved.goal).unwrap();
            assert_eq!(out, direct, "{level:?}");
        }
        // Without the earlier scan the encoding is refused, and says what to set.
        let e = ObservationEncoder::new(&config, Level::Low, RobotLimits::default(), 512).unwrap();
        let err = e
            .encode_into(&observation(ranges), Some(&w), &mut Vec::new())
            .unwrap_err()
            .to_string();
        assert!(err.contains("scan_history"), "{err}");
    }

    #[test]
    fn ec_clip_bounds_the_features_of_a_scan_near_zero_and_is_off_by_default() {
        let ranges: Vec<f32> = (0..512)
            .map(|i| {
                if i % 7 == 0 {
                    1e-7
                } else if i % 11 == 3 {
                    0.04
                } else {
                    0.0
                }
            })
            .collect();
        let obs = observation(ranges);
        let features = |config: &ObservationConfig| {
            let mut out = Vec::new();
            ObservationEncoder::new(config, Level::HighEc, RobotLimits::default(), 512)
                .unwrap()
                .encode_into(&obs, None, &mut out)
                .unwrap();
            out[512..512 + 72].to_vec()
        };
        let raw = features(&ObservationConfig::default());
        assert!(raw.iter().any(|&x| x > 1e6), "{raw:?}");
        let clipped = features(&ObservationConfig {
            ec_clip: Some(100.0),
            ..ObservationConfig::default()
        });
        for (c, r) in clipped.iter().zip(&raw) {
            assert_eq!(*c, r.min(100.0));
        }
    }

    #[test]
    fn a_robot_that_backs_up_maps_its_speed_range_onto_minus_one_to_one() {
        let limits = RobotLimits {
            v_min: -0.25,
            ..RobotLimits::default()
        };
        for (v, want) in [(-0.25, -1.0), (0.125, 0.0), (0.5, 1.0), (f32::NAN, -1.0)] {
            let obs = observation_with(vec![3.0; 8], [v, 0.0], [1.0, 0.0]);
            let got = state_features(&obs, &limits, 25.0)[0];
            assert!((got - want).abs() < 1e-6, "v = {v}: {got}");
        }
        // The paper's robot: the same numbers as before the option.
        let obs = observation_with(vec![3.0; 8], [0.2, 0.0], [1.0, 0.0]);
        let got = state_features(&obs, &RobotLimits::default(), 25.0)[0];
        assert_eq!(got, (0.2f32 / 0.5).clamp(0.0, 1.0) * 2.0 - 1.0);
    }
}
