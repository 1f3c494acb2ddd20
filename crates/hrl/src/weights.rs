//! Skill weights: the five numbers of Eq. 4 that select a navigation behaviour of the
//! reward-conditioned low level, and the weighted reward they define.

use rand::{Rng, RngExt};

/// Number of weighted reward terms: collision, progress, speed, smoothness, safety.
pub const WEIGHT_COUNT: usize = 5;

/// Upper end of every weight; weights lie in `[0, WEIGHT_MAX]` (reference setup).
pub const WEIGHT_MAX: f32 = 0.2;

/// Names of the weighted terms, in order.
pub const WEIGHT_NAMES: [&str; WEIGHT_COUNT] =
    ["collision", "progress", "speed", "smoothness", "safety"];

/// The weight vector `w = [w_c, w_p, w_f, w_r, w_d]` of Eq. 4, each in `[0, 0.2]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkillWeights(pub [f32; WEIGHT_COUNT]);

impl SkillWeights {
    /// Draws each weight i.i.d. from `U[0, 0.2]`, as the low level is trained.
    pub fn sample(rng: &mut impl Rng) -> Self {
        let mut w = [0.0; WEIGHT_COUNT];
        for x in &mut w {
            *x = rng.random_range(0.0..=WEIGHT_MAX);
        }
        Self(w)
    }

    /// Weights given by a user: exactly [`WEIGHT_COUNT`] numbers, each in `[0, 0.2]`; the
    /// error says how many were given or which one is out of range.
    pub fn checked(numbers: &[f32]) -> Result<Self, String> {
        let weights: [f32; WEIGHT_COUNT] = numbers.try_into().map_err(|_| {
            format!(
                "{WEIGHT_COUNT} weights are needed ({}), {} given",
                WEIGHT_NAMES.join(", "),
                numbers.len()
            )
        })?;
        if let Some(x) = weights.iter().find(|x| !(0.0..=WEIGHT_MAX).contains(*x)) {
            return Err(format!("weight {x} is outside [0, {WEIGHT_MAX}]"));
        }
        Ok(Self(weights))
    }

    /// Weights from any numbers: NaN becomes 0, everything is clipped to `[0, 0.2]`.
    pub fn clamped(raw: [f32; WEIGHT_COUNT]) -> Self {
        Self(raw.map(|x| {
            if x.is_nan() {
                0.0
            } else {
                x.clamp(0.0, WEIGHT_MAX)
            }
        }))
    }

    /// The weights a high level's action `raw` (each in `[0, 0.2]`) chooses: `raw` itself
    /// without a prior; with one, the prior moved by `raw - 0.1`, so that the middle of the
    /// policy's range is the prior and its reach is 0.1 either side of it. Clamped as
    /// [`SkillWeights::clamped`].
    pub fn decided(raw: [f32; WEIGHT_COUNT], prior: Option<&SkillWeights>) -> Self {
        match prior {
            None => Self::clamped(raw),
            Some(prior) => {
                let mut moved = prior.0;
                for (w, r) in moved.iter_mut().zip(raw) {
                    *w += r - WEIGHT_MAX / 2.0;
                }
                Self::clamped(moved)
            }
        }
    }

    /// The weights as the low level sees them: mapped linearly to `[-0.5, 0.5]`.
    pub fn normalised(&self) -> [f32; WEIGHT_COUNT] {
        self.0.map(|x| x / WEIGHT_MAX - 0.5)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn eq4_reward_matches_hand_computation() {
        // The low level's reward is the simulator's terms weighted by these weights.
        let w = SkillWeights([0.1, 0.2, 0.05, 0.0, 0.15]);
        // A crash while 0.1 m closer, at v = 0.5 and w = 0.64, 40 % into the safety zone.
        let terms = nav_sim::reward::RewardTerms {
            success: 0.0,
            collision: -15.0,
            progress: 1.5,
            speed: 7.5,
            smoothness: -6.144,
            safety: -6.0,
        };
        // 0.1 * -15 + 0.2 * 1.5 + 0.05 * 7.5 + 0 * -6.144 + 0.15 * -6 = -1.725
        assert!((terms.weighted(w.0) + 1.725).abs() < 1e-5);
        let reached = nav_sim::reward::RewardTerms {
            success: 15.0,
            ..terms
        };
        assert!((reached.weighted(w.0) - 13.275).abs() < 1e-5);
    }

    #[test]
    fn samples_lie_in_range_and_are_seeded() {
        let mut a = ChaCha8Rng::seed_from_u64(7);
        let mut b = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..1000 {
            let w = SkillWeights::sample(&mut a);
            assert_eq!(w, SkillWeights::sample(&mut b));
            assert!(w.0.iter().all(|x| (0.0..=WEIGHT_MAX).contains(x)));
            assert!(w.normalised().iter().all(|x| (-0.5..=0.5).contains(x)));
        }
    }

    #[test]
    fn a_prior_is_the_middle_of_the_high_levels_range() {
        let prior = SkillWeights([0.05, 0.2, 0.2, 0.05, 0.0]);
        let middle = [WEIGHT_MAX / 2.0; WEIGHT_COUNT];
        assert_eq!(SkillWeights::decided(middle, Some(&prior)), prior);
        assert_eq!(SkillWeights::decided(middle, None).0, middle);
        // 0.1 either side of the prior, clipped to the weights' range.
        let moved = SkillWeights::decided([0.0, 0.2, 0.15, 0.2, f32::NAN], Some(&prior));
        let expected = [0.0, 0.2, 0.2, 0.15, 0.0];
        for (got, want) in moved.0.iter().zip(expected) {
            assert!((got - want).abs() < 1e-6, "{:?}", moved.0);
        }
    }

    #[test]
    fn clamping_removes_nan_and_out_of_range() {
        let w = SkillWeights::clamped([f32::NAN, -1.0, 0.1, 3.0, f32::INFINITY]);
        assert_eq!(w.0, [0.0, 0.0, 0.1, WEIGHT_MAX, WEIGHT_MAX]);
    }
}
