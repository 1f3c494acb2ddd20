"""The logic of a ROS 2 navigation node, free of ROS imports so that it is testable without
rclpy: odometry and a goal in the odometry frame in, ``LaserScan`` fields in, a velocity
command out. ``examples/ros2_navigator.py`` wires it to rclpy topics."""

import math
from dataclasses import dataclass


def yaw_from_quaternion(x, y, z, w):
    """The heading (rad) of an orientation quaternion (rotation about z)."""
    return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def goal_in_robot_frame(pose, goal):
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
    or goal has arrived yet."""

    def __init__(self, navigator, goal_radius=0.5):
        self.navigator = navigator
        self.goal_radius = float(goal_radius)
        self.goal = None
        self.pose = None
        self.speed = 0.0
        self.turn_rate = 0.0

    def set_goal(self, x, y):
        """A new goal in the odometry frame; the policy's run state starts afresh."""
        self.goal = (float(x), float(y))
        self.navigator.reset()

    def on_odometry(self, x, y, quaternion, linear_x, angular_z):
        """The pose and twist of a ``nav_msgs/Odometry`` message."""
        self.pose = (float(x), float(y), yaw_from_quaternion(*quaternion))
        self.speed = float(linear_x)
        self.turn_rate = float(angular_z)

    def on_scan(self, scan):
        """The command for a ``sensor_msgs/LaserScan`` (any object with its fields)."""
        if self.goal is None or self.pose is None:
            return Command(0.0, 0.0)
        goal = goal_in_robot_frame(self.pose, self.goal)
        if math.hypot(*goal) <= self.goal_radius:
            return Command(0.0, 0.0, reached=True)
        v, w = self.navigator.act_scan(scan.ranges, scan.angle_min, scan.angle_increment,
                                       scan.range_min, scan.range_max, self.speed,
                                       self.turn_rate, goal)
        return Command(float(v), float(w))
