"""The logic of a ROS 2 navigation node, free of ROS imports so that it is testable without
rclpy: odometry and a goal in the odometry frame in, ``LaserScan`` fields in, a velocity
command out. ``examples/ros2_navigator.py`` wires it to rclpy topics."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Optional, Sequence, Tuple

from .policy import Navigator


def yaw_from_quaternion(x: float, y: float, z: float, w: float) -> float:
    """The heading (rad) of an orientation quaternion (rotation about z)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def goal_in_robot_frame(pose: Sequence[float], goal: Sequence[float]) -> Tuple[float, float]:
    """The goal ``(x, y)`` of the odometry frame seen from the robot at ``pose`` ``(x, y,
    heading)``: metres ahead and to the left."""
    dx, dy = goal[0] - pose[0], goal[1] - pose[1]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    return (c * dx + s * dy, -s * dx + c * dy)


@dataclass
class Command:
    """A velocity command (``geometry_msgs/Twist``: linear.x, angular.z)."""

    linear: float
    angular: float
    reached: bool = False


class ScanNavigator:
    """Turns the latest odometry, the goal and each scan into a command with a
    ``Navigator``. The robot stops within ``goal_radius`` of the goal, and when no odometry
    or goal has arrived yet. The odometry pose goes with every scan, for the navigators that
    need it (``Navigator.needs_odometry``: the scan memory, policies that see motion)."""

    def __init__(self, navigator: Navigator, goal_radius: float = 0.5) -> None:
        self.navigator = navigator
        self.goal_radius = float(goal_radius)
        self.goal: Optional[Tuple[float, float]] = None
        self.pose: Optional[Tuple[float, float, float]] = None
        self.speed = 0.0
        self.turn_rate = 0.0

    def set_goal(self, x: float, y: float) -> None:
        """A new goal in the odometry frame; the policy's run state starts afresh."""
        self.goal = (float(x), float(y))
        self.navigator.reset()

    def on_odometry(self, x: float, y: float, quaternion: Sequence[float], linear_x: float,
                    angular_z: float) -> None:
        """The pose and twist of a ``nav_msgs/Odometry`` message."""
        qx, qy, qz, qw = (float(q) for q in quaternion)
        self.pose = (float(x), float(y), yaw_from_quaternion(qx, qy, qz, qw))
        self.speed = float(linear_x)
        self.turn_rate = float(angular_z)

    def on_scan(self, scan: Any) -> Command:
        """The command for a ``sensor_msgs/LaserScan`` (any object with its fields)."""
        if self.goal is None or self.pose is None:
            return Command(0.0, 0.0)
        goal = goal_in_robot_frame(self.pose, self.goal)
        if math.hypot(*goal) <= self.goal_radius:
            return Command(0.0, 0.0, reached=True)
        v, w = self.navigator.act_scan(scan.ranges, scan.angle_min, scan.angle_increment,
                                       scan.range_min, scan.range_max, self.speed,
                                       self.turn_rate, goal, odometry=self.pose)
        return Command(float(v), float(w))
