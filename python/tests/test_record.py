"""Recordings as MCAP files of ROS 2 messages, read back with the MCAP project's own ROS 2
decoder (not this project's code): message counts, stamps, scans and poses."""

import subprocess
from collections import defaultdict

import numpy as np
import pytest
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import CORRIDOR, MODELS, ROOT, release_build
from ec_hrl_nav import NavEnv

TOPICS = {"/scan", "/odom", "/cmd_vel", "/tf", "/pedestrians"}


def read(path):
    """{topic: [(log_time, decoded message)]} of an MCAP file."""
    out = defaultdict(list)
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for _, channel, message, decoded in reader.iter_decoded_messages():
            out[channel.topic].append((message.log_time, decoded))
    return out


def test_the_env_records_every_step_of_every_episode(tmp_path):
    env = NavEnv(scenario=CORRIDOR, weights=[0.1] * 5, record=tmp_path / "runs")
    obs, _ = env.reset(seed=3)
    scans, poses, commands = [obs["scan"]], [env.pose], [(0.0, 0.0)]
    rng = np.random.default_rng(0)
    for _ in range(25):
        action = np.float32([rng.uniform(0, 0.5), rng.uniform(-0.5, 0.5)])
        obs, *_ = env.step(action)
        scans.append(obs["scan"])
        poses.append(env.pose)
        commands.append(tuple(float(x) for x in action))
    env.reset(seed=4)  # finishes episode 3
    env.close()  # finishes episode 4 (one frame)
    assert sorted(p.name for p in (tmp_path / "runs").iterdir()) == [
        "episode-3.mcap", "episode-4.mcap"]
    topics = read(tmp_path / "runs" / "episode-3.mcap")
    assert set(topics) == TOPICS
    for topic, messages in topics.items():
        assert len(messages) == 26, topic
        assert [t for t, _ in messages] == [k * 200_000_000 for k in range(26)], topic
    for k, (_, scan) in enumerate(topics["/scan"]):
        assert scan.header.frame_id == "base_link"
        assert scan.header.stamp.sec * 10**9 + scan.header.stamp.nanosec == k * 200_000_000
        assert np.array_equal(np.asarray(scan.ranges, np.float32), scans[k])
        assert scan.range_max == 25.0 and len(scan.ranges) == 512
    for k, (_, odom) in enumerate(topics["/odom"]):
        p = odom.pose.pose
        assert (p.position.x, p.position.y) == pytest.approx(poses[k][:2], abs=1e-6)
        yaw = 2 * np.arctan2(p.orientation.z, p.orientation.w)
        assert np.cos(yaw - poses[k][2]) == pytest.approx(1.0, abs=1e-9)
        assert odom.header.frame_id == "odom" and odom.child_frame_id == "base_link"
    for k, (_, twist) in enumerate(topics["/cmd_vel"]):
        assert (twist.linear.x, twist.angular.z) == pytest.approx(commands[k], abs=1e-7)
    tf = topics["/tf"][5][1].transforms[0]
    assert tf.child_frame_id == "base_link"
    assert tf.transform.translation.x == pytest.approx(poses[5][0], abs=1e-6)
    markers = topics["/pedestrians"][0][1].markers
    assert markers[0].action == 3 and len(markers) == 1 + 4  # delete-all, the 4 walkers
    assert all(m.type == 3 and m.header.frame_id == "odom" for m in markers[1:])
    assert len(read(tmp_path / "runs" / "episode-4.mcap")["/scan"]) == 1


def test_a_recording_folder_that_cannot_be_written_is_an_error_naming_it(tmp_path):
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    with pytest.raises(ValueError, match="record: the folder .*file/runs cannot be created"):
        NavEnv(scenario=CORRIDOR, record=blocker / "runs")


def test_nav_eval_records_the_first_runs_of_every_method(tmp_path):
    args = [str(release_build() / "nav-eval"), "--scenario", str(CORRIDOR), "--models",
            str(MODELS / "memory"), "--method", "low-level-memory", "--runs", "2",
            "--protocol", "strict", "--figure-runs", "0", "--record", str(tmp_path / "rec"),
            "--record-runs", "2", "--out", str(tmp_path / "out")]
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, check=False)
    assert done.returncode == 0, done.stderr[-3000:]
    files = sorted(p.name for p in (tmp_path / "rec").iterdir())
    assert files == ["corridor-strict-low-level-memory-run0.mcap",
                     "corridor-strict-low-level-memory-run1.mcap"]
    topics = read(tmp_path / "rec" / files[0])
    counts = {topic: len(messages) for topic, messages in topics.items()}
    assert set(counts) == TOPICS and len(set(counts.values())) == 1
    steps = counts["/scan"]
    assert steps > 10
    # Frames after each step, 0.2 s apart, from the first step on.
    assert [t for t, _ in topics["/odom"]] == [k * 200_000_000 for k in range(1, steps + 1)]
    # A folder nav-eval cannot write is refused before anything runs.
    blocker = tmp_path / "blocker"
    blocker.write_text("")
    bad = args[:args.index("--record") + 1] + [str(blocker / "rec")] + args[args.index(
        "--record") + 2:]
    done = subprocess.run(bad, cwd=ROOT, capture_output=True, text=True, check=False)
    assert done.returncode != 0 and "--record" in done.stderr and "cannot be written" in done.stderr
