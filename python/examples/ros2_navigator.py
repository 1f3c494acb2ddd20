#!/usr/bin/env python3
"""A ROS 2 node driving a robot with a shipped EC-HRL (or HRL, LONG, GRING) policy.

Subscribes to ``/scan`` (sensor_msgs/LaserScan, any beam count and field of view),
``/odom`` (nav_msgs/Odometry) and ``/goal_pose`` (geometry_msgs/PoseStamped, in the odometry
frame); publishes ``/cmd_vel`` (geometry_msgs/Twist) once per scan. With ``--memory`` it
plans routes on a memory of its scans placed at their ``/odom`` poses (no map needed; the
shipped ``memory`` set is trained for it); with ``--shield`` every command is checked
against the walkers the scans show (the safety filter of ``configs/eval/crowd-shield.toml``).

    python3 ros2_navigator.py --method ec-hrl --models memory --memory
    python3 ros2_navigator.py --method low-level --models crowds --shield

Needs a ROS 2 installation (rclpy and the message packages come with ROS, not from pip), so
this script is not run by the tests; the logic it calls (``ec_hrl_nav.ros.ScanNavigator``:
frames, stopping at the goal, the scan resampling and the policy) is tested in
``python/tests/test_ros.py``.
"""

from __future__ import annotations

import argparse

import rclpy
from geometry_msgs.msg import PoseStamped, Twist
from nav_msgs.msg import Odometry
from rclpy.node import Node
from sensor_msgs.msg import LaserScan

from ec_hrl_nav import Navigator
from ec_hrl_nav.ros import ScanNavigator


# Where ROS is not installed (as in CI), Node is Any, which strict mypy refuses to subclass.
class NavigatorNode(Node):  # type: ignore[misc, unused-ignore]
    """The node: ``/scan``, ``/odom`` and ``/goal_pose`` in, ``/cmd_vel`` out, through a
    ``ScanNavigator``."""

    def __init__(self, navigator: Navigator, goal_radius: float) -> None:
        super().__init__("ec_hrl_navigator")
        self.logic = ScanNavigator(navigator, goal_radius)
        self.cmd = self.create_publisher(Twist, "/cmd_vel", 10)
        self.create_subscription(LaserScan, "/scan", self.on_scan, 10)
        self.create_subscription(Odometry, "/odom", self.on_odom, 10)
        self.create_subscription(PoseStamped, "/goal_pose", self.on_goal, 10)

    def on_goal(self, msg: PoseStamped) -> None:
        """A new goal (in the odometry frame)."""
        self.logic.set_goal(msg.pose.position.x, msg.pose.position.y)
        self.get_logger().info(f"goal {msg.pose.position.x:.2f}, {msg.pose.position.y:.2f}")

    def on_odom(self, msg: Odometry) -> None:
        """The robot's pose and twist."""
        p, q, t = msg.pose.pose.position, msg.pose.pose.orientation, msg.twist.twist
        self.logic.on_odometry(p.x, p.y, (q.x, q.y, q.z, q.w), t.linear.x, t.angular.z)

    def on_scan(self, msg: LaserScan) -> None:
        """Publishes the command for the scan."""
        command = self.logic.on_scan(msg)
        twist = Twist()
        twist.linear.x = command.linear
        twist.angular.z = command.angular
        self.cmd.publish(twist)


def main() -> None:
    """Runs the node until it is stopped."""
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--models", default="default",
                        help="a shipped model set (default, buildings, route, memory, crowds) "
                             "or a models folder")
    parser.add_argument("--method", default="ec-hrl")
    parser.add_argument("--memory", action="store_true",
                        help="plan routes on a memory of the scans (needs /odom)")
    parser.add_argument("--shield", action="store_true",
                        help="check every command against the walkers of the scan (needs /odom)")
    parser.add_argument("--goal-radius", type=float, default=0.5)
    args = parser.parse_args()
    rclpy.init()
    navigator = Navigator.from_models(args.method, args.models, memory=args.memory,
                                      shield=args.shield)
    node = NavigatorNode(navigator, args.goal_radius)
    try:
        rclpy.spin(node)
    finally:
        node.destroy_node()
        rclpy.shutdown()


if __name__ == "__main__":
    main()
