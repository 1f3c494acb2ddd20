//! Unicycle kinematics and robot-frame geometry.

use std::f32::consts::{PI, TAU};

/// Wraps an angle to `[-pi, pi)`.
pub fn wrap_angle(a: f32) -> f32 {
    let w = (a + PI).rem_euclid(TAU) - PI;
    if w.is_finite() { w } else { 0.0 }
}

/// The pose after driving `v` m/s forward while turning `w` rad/s for `dt` seconds, on the
/// exact arc (a straight line when `w` is 0).
pub fn unicycle_step(pose: [f32; 3], v: f32, w: f32, dt: f32) -> [f32; 3] {
    let [x, y, th] = pose;
    let th2 = th + w * dt;
    let (dx, dy) = if w.abs() < 1e-6 {
        let (s, c) = th.sin_cos();
        (v * dt * c, v * dt * s)
    } else {
        let r = v / w;
        (r * (th2.sin() - th.sin()), -r * (th2.cos() - th.cos()))
    };
    [x + dx, y + dy, wrap_angle(th2)]
}

/// The goal seen from `pose`: distance (m) and angle (rad, in `[-pi, pi)`, positive to the left).
pub fn goal_in_robot_frame(pose: [f32; 3], goal: [f32; 2]) -> [f32; 2] {
    let dx = goal[0] - pose[0];
    let dy = goal[1] - pose[1];
    let angle = if dx == 0.0 && dy == 0.0 {
        0.0
    } else {
        wrap_angle(dy.atan2(dx) - pose[2])
    };
    [dx.hypot(dy), angle]
}
