"""The ROS node's logic (rclpy itself is not installable here): frames, stopping, commands."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from conftest import MODELS
from ec_hrl_nav import Navigator
from ec_hrl_nav.ros import ScanNavigator, goal_in_robot_frame, yaw_from_quaternion


def quaternion(yaw):
    return (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))


def test_frames():
    assert yaw_from_quaternion(*quaternion(1.2)) == pytest.approx(1.2)
    # A robot at (1, 1) facing +y sees a goal at (1, 3) 2 m ahead, one at (0, 1) 1 m left.
    assert goal_in_robot_frame((1.0, 1.0, math.pi / 2), (1.0, 3.0)) == pytest.approx((2.0, 0.0))
    assert goal_in_robot_frame((1.0, 1.0, math.pi / 2), (0.0, 1.0)) == pytest.approx((0.0, 1.0))


def test_commands_from_scans():
    logic = ScanNavigator(Navigator.from_models("ec-hrl", MODELS), goal_radius=0.5)
    scan = SimpleNamespace(ranges=np.full(720, 3.0, np.float32).tolist(), angle_min=-math.pi,
                           angle_increment=2 * math.pi / 720, range_min=0.1, range_max=20.0)
    assert logic.on_scan(scan).linear == 0.0, "no goal and no odometry yet: stand still"
    logic.set_goal(4.0, 0.0)
    logic.on_odometry(0.0, 0.0, quaternion(0.0), 0.0, 0.0)
    command = logic.on_scan(scan)
    assert not command.reached and math.isfinite(command.linear) and math.isfinite(command.angular)
    assert 0.0 <= command.linear <= 0.5 and abs(command.angular) <= 0.64
    # The same as calling the navigator on the goal in the robot frame.
    logic.navigator.reset()
    expected = logic.navigator.act_scan(scan.ranges, scan.angle_min, scan.angle_increment,
                                        0.1, 20.0, 0.0, 0.0, (4.0, 0.0))
    logic.navigator.reset()
    again = logic.on_scan(scan)
    assert (again.linear, again.angular) == pytest.approx(tuple(float(x) for x in expected))
    logic.on_odometry(3.8, 0.1, quaternion(0.3), 0.2, 0.0)
    stop = logic.on_scan(scan)
    assert stop.reached and stop.linear == 0.0 and stop.angular == 0.0


def test_the_node_feeds_the_scan_memory_the_odometry_pose_of_every_scan():
    navigator = Navigator.from_models("low-level", MODELS / "memory", memory=True)
    logic = ScanNavigator(navigator, goal_radius=0.5)
    scan = SimpleNamespace(ranges=np.full(360, 4.0, np.float32).tolist(), angle_min=-math.pi,
                           angle_increment=2 * math.pi / 360, range_min=0.1, range_max=20.0)
    logic.set_goal(6.0, 2.0)
    commands = []
    for k in range(5):
        logic.on_odometry(0.1 * k, 0.0, quaternion(0.05 * k), 0.3, 0.1)
        c = logic.on_scan(scan)
        assert math.isfinite(c.linear) and math.isfinite(c.angular)
        commands.append((c.linear, c.angular))
    # The same scans at the same poses straight into the navigator: the same commands.
    navigator.reset()
    for k in range(5):
        pose = (0.1 * k, 0.0, 0.05 * k)
        goal = goal_in_robot_frame(pose, (6.0, 2.0))
        v, w = navigator.act_scan(scan.ranges, scan.angle_min, scan.angle_increment, 0.1, 20.0,
                                  0.3, 0.1, goal, odometry=pose)
        assert (float(v), float(w)) == pytest.approx(commands[k])
