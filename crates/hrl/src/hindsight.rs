//! Hindsight relabelling of high-level decisions (Andrychowicz et al. 2017, "future"
//! strategy), as the reference trains its high level.
//!
//! The high level's reward (Eq. 5) depends only on whether the robot is at the goal, so a
//! decision can be replayed as if the goal had been a position the robot reached later in the
//! same episode: its observations get that goal (distance and angle from the robot's pose),
//! its reward counts -1 per low-level step except 0 for a final step that ends within the
//! goal radius, and it is terminal when it does; the crash cost of its crashes, if any, does
//! not depend on the goal and carries over. For decisions held over several steps the
//! relabelled goal is judged at the end of the decision only.

use nav_sim::robot::goal_in_robot_frame;
use rand::{Rng, RngExt};

use crate::error::HrlError;
use crate::observation::ObservationEncoder;

/// A decision of the high level after it closed, with the robot's poses around it.
#[derive(Debug, Clone, PartialEq)]
pub struct ClosedDecision {
    /// The encoded observation the decision was made on.
    pub obs: Vec<f32>,
    /// The action (skill weights).
    pub action: Vec<f32>,
    /// The encoded observation when the decision closed.
    pub next_obs: Vec<f32>,
    /// Low-level steps the decision lasted.
    pub steps: u32,
    /// Steps of the decision with a crash.
    pub crashes: u32,
    /// Robot pose `(x, y, heading)` when the decision was made.
    pub before: [f32; 3],
    /// Robot pose when it closed.
    pub after: [f32; 3],
}

/// A relabelled transition, ready for the replay buffer.
#[derive(Debug, Clone, PartialEq)]
pub struct Relabelled {
    /// Observation with the new goal.
    pub obs: Vec<f32>,
    /// The decision's action.
    pub action: Vec<f32>,
    /// Eq. 5's reward under the new goal.
    pub reward: f32,
    /// Next observation with the new goal.
    pub next_obs: Vec<f32>,
    /// The robot ended the decision within the goal radius of the new goal.
    pub terminated: bool,
}

/// `copies` relabelled transitions per decision of one finished episode, each with the
/// position after a decision drawn uniformly from this one and the later ones as its goal.
pub fn relabel_episode(
    episode: &[ClosedDecision],
    copies: usize,
    goal_radius: f32,
    crash_cost: f32,
    encoder: &ObservationEncoder,
    rng: &mut impl Rng,
) -> Result<Vec<Relabelled>, HrlError> {
    let mut out = Vec::with_capacity(episode.len() * copies);
    for (t, decision) in episode.iter().enumerate() {
        for _ in 0..copies {
            let j = rng.random_range(t..episode.len());
            let goal = [episode[j].after[0], episode[j].after[1]];
            let mut obs = decision.obs.clone();
            encoder.rewrite_goal(&mut obs, goal_in_robot_frame(decision.before, goal))?;
            let mut next_obs = decision.next_obs.clone();
            encoder.rewrite_goal(&mut next_obs, goal_in_robot_frame(decision.after, goal))?;
            let [x, y, _] = decision.after;
            let terminated = (x - goal[0]).hypot(y - goal[1]) < goal_radius;
            let reward = -(decision.steps as f32) + if terminated { 1.0 } else { 0.0 }
                - crash_cost * decision.crashes as f32;
            out.push(Relabelled {
                obs,
                action: decision.action.clone(),
                reward,
                next_obs,
                terminated,
            });
        }
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::observation::{Level, ObservationConfig};
    use nav_sim::config::RobotLimits;
    use nav_sim::env::Observation;
    use nav_sim::lidar::LaserScan;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn encoded(encoder: &ObservationEncoder, goal: [f32; 2]) -> Vec<f32> {
        let obs = Observation {
            scan: LaserScan {
                angle_min: -std::f32::consts::PI,
                angle_increment: std::f32::consts::TAU / 64.0,
                range_max: 25.0,
                ranges: vec![4.0; 64],
            },
            velocity: [0.5, 0.0],
            goal,
            odometry: [0.0; 3],
            history: Vec::new(),
        };
        let mut out = Vec::new();
        encoder.encode_into(&obs, None, &mut out).unwrap();
        out
    }

    #[test]
    fn relabelled_goals_are_later_positions_with_eq5_rewards_and_crash_costs() {
        let config = ObservationConfig {
            scan_sectors: 8,
            ec_directions: 8,
            ..ObservationConfig::default()
        };
        let encoder =
            ObservationEncoder::new(&config, Level::HighEc, RobotLimits::default(), 64).unwrap();
        // The robot drives along +x, 0.1 m per one-step decision; the real goal is far away.
        let episode: Vec<ClosedDecision> = (0..5)
            .map(|k| ClosedDecision {
                obs: encoded(&encoder, [30.0, 1.0]),
                action: vec![0.1; 5],
                next_obs: encoded(&encoder, [30.0, 1.0]),
                steps: 1,
                // Every other decision crashed once: its crash cost carries over.
                crashes: k % 2,
                before: [0.1 * k as f32, 0.0, 0.0],
                after: [0.1 * (k + 1) as f32, 0.0, 0.0],
            })
            .collect();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let cost = 3.0;
        let out = relabel_episode(&episode, 4, 0.05, cost, &encoder, &mut rng).unwrap();
        assert_eq!(out.len(), 20);
        for (i, r) in out.iter().enumerate() {
            let t = i / 4;
            // A high level's state segment ends with the three goal entries.
            let goal_index = encoder.len() - 3;
            // The next observation's goal distance tells which later position was drawn.
            let d_next = (r.next_obs[goal_index] + 1.0) / 2.0 * config.goal_distance_clip;
            let d_obs = (r.obs[goal_index] + 1.0) / 2.0 * config.goal_distance_clip;
            assert!((d_obs - d_next - 0.1).abs() < 1e-4, "{d_obs} {d_next}");
            let steps_ahead = (d_next / 0.1).round() as usize;
            assert!(t + steps_ahead < 5, "goal drawn from the past");
            // Goal straight ahead (angle 0) when it is not the current position.
            if steps_ahead > 0 {
                assert!((r.next_obs[goal_index + 2] - 1.0).abs() < 1e-6);
            }
            assert_eq!(r.terminated, steps_ahead == 0);
            let eq5 = if r.terminated { 0.0 } else { -1.0 };
            assert_eq!(r.reward, eq5 - cost * (t % 2) as f32);
            assert_eq!(r.action, vec![0.1; 5]);
        }
        assert!(out.iter().any(|r| r.terminated) && out.iter().any(|r| !r.terminated));
        // Same stream, same relabels.
        let again = relabel_episode(
            &episode,
            4,
            0.05,
            cost,
            &encoder,
            &mut ChaCha8Rng::seed_from_u64(3),
        )
        .unwrap();
        assert_eq!(out, again);
    }
}
