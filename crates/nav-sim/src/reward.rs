//! The raw reward terms of the paper's Eq. 4, unweighted, with the reference's definitions
//! and scale: the learner multiplies them by its weights.

/// The terms of one step. The paper's low-level reward is
/// `success + w_c collision + w_p progress + w_f speed + w_r smoothness + w_d safety`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct RewardTerms {
    /// `scale` on reaching the goal, else 0.
    pub success: f32,
    /// `-scale` on a crash, else 0.
    pub collision: f32,
    /// `scale * (previous goal distance - current goal distance)`.
    pub progress: f32,
    /// `scale * v`.
    pub speed: f32,
    /// `-scale * w^2`.
    pub smoothness: f32,
    /// `-scale * (1 - m)` inside the safety zone and not crashing, else 0; `m` is the
    /// smallest over beams of `(range - crash) / (discomfort - crash)`.
    pub safety: f32,
}

impl RewardTerms {
    /// The weighted sum with weights `[w_c, w_p, w_f, w_r, w_d]` for collision, progress,
    /// speed, smoothness and safety (success is unweighted).
    pub fn weighted(&self, w: [f32; 5]) -> f32 {
        self.success
            + w[0] * self.collision
            + w[1] * self.progress
            + w[2] * self.speed
            + w[3] * self.smoothness
            + w[4] * self.safety
    }
}

/// What one step did, as the reward needs it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepOutcome {
    /// The goal was reached.
    pub reached_goal: bool,
    /// The robot crashed.
    pub crashed: bool,
    /// Goal distance before the step.
    pub previous_goal_distance: f32,
    /// Goal distance after it.
    pub goal_distance: f32,
    /// Forward speed applied (m/s).
    pub v: f32,
    /// Turn rate applied (rad/s).
    pub w: f32,
}

/// The reward terms of `outcome`; `ranges` is the scan after the step, `crash` and
/// `discomfort` the per-beam distances to the footprint and to the safety zone boundary.
pub fn reward_terms(
    outcome: &StepOutcome,
    ranges: &[f32],
    crash: &[f32],
    discomfort: &[f32],
    scale: f32,
) -> RewardTerms {
    let closeness = ranges
        .iter()
        .zip(crash.iter().zip(discomfort))
        .map(|(&r, (&c, &d))| (r - c) / (d - c))
        .fold(f32::INFINITY, f32::min);
    let in_zone = closeness < 1.0;
    RewardTerms {
        success: if outcome.reached_goal { scale } else { 0.0 },
        collision: if outcome.crashed { -scale } else { 0.0 },
        progress: scale * (outcome.previous_goal_distance - outcome.goal_distance),
        speed: scale * outcome.v,
        smoothness: -scale * outcome.w * outcome.w,
        safety: if in_zone && !outcome.crashed {
            -scale * (1.0 - closeness.clamp(0.0, 1.0))
        } else {
            0.0
        },
    }
}
