"""The shipped policies: Rust actions, the numpy forward pass of the exported weights, the
hierarchy as one object, and a real sensor's scan."""

import json
import math
import subprocess

import numpy as np
import pytest

from conftest import CORRIDOR, MODELS, ROOT, release_build
from ec_hrl_nav import NavEnv, Navigator, NumpyPolicy, Policy

STAGES = ["low_level", "ec_hrl", "hrl", "long", "gring"]


def rollout_observations(steps=40, seed=4):
    env = NavEnv(scenario=CORRIDOR, weights=[0.1, 0.15, 0.05, 0.02, 0.2])
    obs, _ = env.reset(seed=seed)
    out = [obs]
    rng = np.random.default_rng(seed)
    for _ in range(steps):
        obs, *_ = env.step(np.float32([rng.uniform(0, 0.5), rng.uniform(-0.6, 0.6)]))
        out.append(obs)
    return out


def random_observations(policy, n, seed):
    """Encoded-looking inputs: scans in [-0.5, 0.5], everything else in [-1, 1]."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (n, policy.observation_len)).astype(np.float32) * 0.5


@pytest.mark.parametrize("stage", STAGES)
def test_numpy_forward_pass_gives_the_rust_actions(stage, tmp_path):
    policy = Policy(MODELS / f"{stage}.policy")
    assert policy.stage == stage
    exported = policy.export_safetensors(tmp_path / f"{stage}.safetensors")
    numpy_policy = NumpyPolicy(exported)
    batches = [random_observations(policy, 64, 1)]
    if stage in ("low_level", "ec_hrl", "hrl"):
        batches.append(np.stack([policy.encode(o) for o in rollout_observations()]))
    for obs in batches:
        rust = policy.act(obs)
        ours = numpy_policy.act(obs)
        assert rust.shape == ours.shape == (len(obs), len(policy.action_low))
        assert np.max(np.abs(rust - ours)) <= 1e-5
        assert np.all(rust >= policy.action_low) and np.all(rust <= policy.action_high)
    one = batches[-1][0]
    assert np.abs(policy.act(one) - numpy_policy.act(one)).max() <= 1e-5


def test_exported_files_name_their_format(tmp_path):
    path = tmp_path / "bad.safetensors"
    from safetensors.numpy import save_file

    save_file({"x": np.zeros(3, np.float32)}, path, metadata={"format": "other"})
    with pytest.raises(ValueError, match="format"):
        NumpyPolicy(path)


def test_the_hierarchy_is_the_high_level_choosing_the_low_levels_weights():
    navigator = Navigator.from_models("ec-hrl", MODELS)
    high = Policy(MODELS / "ec_hrl.policy")
    low = Policy(MODELS / "low_level.policy")
    navigator.reset()
    for obs in rollout_observations(10):
        action = navigator.act(obs)
        weights = np.clip(high.act(high.encode(obs)), 0.0, 0.2)
        assert np.array_equal(navigator.weights, weights)
        expected = low.act(low.encode(obs, weights=weights))
        assert np.array_equal(action, expected)


@pytest.mark.parametrize("method", ["ec-hrl", "hrl", "low-level", "long", "gring"])
def test_every_method_drives_from_observations_and_from_a_sensor_scan(method):
    navigator = Navigator.from_models(method, MODELS)
    obs = rollout_observations(3)[-1]
    navigator.reset()
    a = navigator.act(obs)
    # The simulator's own layout through act_scan: the same command.
    d, angle = (float(x) for x in obs["goal"])
    navigator.reset()
    b = navigator.act_scan(obs["scan"], -math.pi, 2 * math.pi / 512, 0.0, 25.0,
                           float(obs["state"][0]), float(obs["state"][1]),
                           (d * math.cos(angle), d * math.sin(angle)))
    assert a.shape == b.shape == (2,)
    assert np.abs(a - b).max() <= 1e-4


def test_a_ros_style_scan_is_resampled_with_invalid_returns_handled():
    navigator = Navigator.from_models("ec-hrl", MODELS)
    # A 270-degree, 1081-beam sensor (a typical 2-D safety LiDAR), clockwise, with every
    # kind of invalid return.
    n, span = 1081, 1.5 * math.pi
    ranges = np.full(n, 4.0, np.float32)
    ranges[540] = np.nan            # ahead: no return
    ranges[100] = np.inf            # nothing in range
    ranges[200] = -np.inf           # too close
    ranges[300] = 0.0               # invalid reading
    ranges[400] = 100.0             # beyond range_max
    args = (ranges, span / 2, -span / (n - 1), 0.05, 30.0)
    scan = navigator.resample_scan(*args)
    assert scan.shape == (512,) and np.isfinite(scan).all()
    assert scan[256] == 4.0          # neighbours of the NaN beam fall into that sector too
    assert scan.min() == np.float32(0.05)
    assert scan[0] == 25.0           # behind the robot: outside the field of view
    action = navigator.act_scan(*args, 0.2, 0.0, (3.0, 1.0))
    assert np.isfinite(action).all()
    assert 0.0 <= action[0] <= 0.5 and abs(action[1]) <= 0.64
    with pytest.raises(ValueError, match="angle_increment"):
        navigator.act_scan(ranges, 0.0, 0.0, 0.05, 30.0, 0.2, 0.0, (3.0, 1.0))
    with pytest.raises(ValueError, match="speed"):
        navigator.act_scan(ranges, *args[1:], float("nan"), 0.0, (3.0, 1.0))
    with pytest.raises(ValueError, match="scan"):
        navigator.act({"scan": np.ones(100, np.float32), "state": [0, 0], "goal": [1, 0]})


def test_missing_files_and_bad_arguments_are_errors_naming_them():
    with pytest.raises(FileNotFoundError, match="no_such.policy"):
        Policy(MODELS / "no_such.policy")
    with pytest.raises(ValueError, match="method"):
        Navigator.from_models("teleport", MODELS)
    with pytest.raises(FileNotFoundError, match="models: 'nowhere'.*shipped: default, "):
        Navigator.from_models("ec-hrl", "nowhere")
    navigator = Navigator.from_models("ec-hrl", MODELS)
    obs = rollout_observations(1)[0]
    with pytest.raises(ValueError, match="goal: nan is not finite"):
        navigator.act({**obs, "goal": [float("nan"), 0.0]})
    with pytest.raises(ValueError, match="ranges: a scan needs at least 2 beams"):
        navigator.act_scan([1.0], 0.0, 0.1, 0.05, 30.0, 0.0, 0.0, (1.0, 0.0))
    with pytest.raises(ValueError, match="goal: expected 2 numbers"):
        navigator.act_scan([1.0, 2.0], 0.0, 0.1, 0.05, 30.0, 0.0, 0.0, (1.0,))


@pytest.mark.parametrize("method", ["low-level", "ec-hrl-t", "ec-hrl", "hrl"])
def test_policies_that_see_motion_need_the_odometry_of_every_scan(method):
    navigator = Navigator.from_models(method, MODELS / "crowds")
    assert navigator.scans == 2
    reactive = method if method != "ec-hrl-t" else "ec-hrl"
    assert Navigator.from_models(reactive, MODELS).scans == 1
    obs = rollout_observations(3)
    navigator.reset()
    with pytest.raises(ValueError, match="odometry"):
        navigator.act(obs[0])
    with pytest.raises(ValueError, match="odometry: nan is not finite"):
        navigator.act(obs[0], odometry=(0.0, float("nan"), 0.0))
    navigator.reset()
    first = [navigator.act(o, odometry=(1.0, 2.0, 0.3)) for o in obs]
    # The same run again gives the same commands: reset forgets the earlier scans.
    navigator.reset()
    again = [navigator.act(o, odometry=(1.0, 2.0, 0.3)) for o in obs]
    assert np.array_equal(np.array(first), np.array(again))
    assert np.isfinite(np.array(first)).all()
    # The robot's own reverse limit bounds the commands.
    assert all(-0.25 - 1e-6 <= a[0] <= 0.5 + 1e-6 for a in first)


def rust_method_actions(method, models, seed, steps, scenario=CORRIDOR, shield=False):
    """The commands and poses of `nav-eval`'s `method` driving one episode of `scenario`."""
    args = [str(release_build() / "examples" / "method_actions"), "--method", method,
            "--models", str(models), "--seed", str(seed), "--steps", str(steps),
            "--scenario", str(scenario)] + (["--shield"] if shield else [])
    done = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{done.stderr[-3000:]}")
    return [json.loads(line) for line in done.stdout.splitlines()]


def bits(values):
    return np.asarray(values, dtype=np.float32).view(np.uint32).tolist()


def drive(navigator, env, seed, steps):
    """The poses and commands (as bits) of `navigator` driving the episode `seed` of `env`
    for at most `steps` steps, and the last observation."""
    obs, _ = env.reset(seed=seed)
    got = []
    for _ in range(steps):
        pose = env.pose
        action = navigator.act(obs, odometry=pose)
        got.append({"pose": bits(pose), "action": bits(action)})
        obs, _, terminated, truncated, _ = env.step(action)
        if terminated or truncated:
            break
    return got, obs


@pytest.mark.parametrize("method", ["ec-hrl", "low-level", "hrl"])
def test_the_memory_navigator_gives_the_rust_methods_commands_bit_for_bit(method):
    steps = 80
    expected = rust_method_actions(f"{method}-memory", MODELS / "memory", 3, steps)
    navigator = Navigator.from_models(method, MODELS / "memory", memory=True)
    assert navigator.needs_odometry
    env = NavEnv(scenario=CORRIDOR)
    got, obs = drive(navigator, env, 3, steps)
    assert len(got) == len(expected) > 40
    assert got == expected
    # Without odometry the memory has nowhere to put the scan.
    navigator.reset()
    with pytest.raises(ValueError, match="odometry"):
        navigator.act(obs)
    # A goal farther than the memory can hold is an error that names the settings.
    far = dict(obs)
    far["goal"] = np.array([500.0, 0.0], dtype=np.float32)
    with pytest.raises(ValueError, match="resolution_m"):
        navigator.act(far, odometry=env.pose)


def test_the_safety_filter_gives_the_rust_methods_commands_bit_for_bit():
    # The non-reactive corridor: walkers that do not step aside come the robot's way.
    scenario = CORRIDOR.with_name("corridor-nonreactive.toml")
    steps = 250
    models = MODELS / "crowds"
    expected = rust_method_actions("low-level", models, 0, steps, scenario, shield=True)
    plain = rust_method_actions("low-level", models, 0, steps, scenario)
    navigator = Navigator.from_models("low-level", models, shield=True)
    assert navigator.needs_odometry
    got, obs = drive(navigator, NavEnv(scenario=scenario), 0, steps)
    assert got == expected
    # The filter stepped in: the same episode without it drives otherwise.
    assert [a["action"] for a in plain] != [a["action"] for a in expected]
    navigator.reset()
    with pytest.raises(ValueError, match="odometry"):
        navigator.act(obs)
