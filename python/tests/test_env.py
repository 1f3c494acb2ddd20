"""The Gymnasium env: the checker, bit-for-bit parity with the Rust env, Eq. 4 rewards,
episode ends, seeding, rendering and argument errors."""

import json
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

import ec_hrl_nav
from conftest import CORRIDOR, ROOT, release_build
from ec_hrl_nav import NavEnv, TERM_NAMES, WEIGHT_NAMES


def actions(count, seed):
    """A reproducible action sequence, float32, some outside the limits."""
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(-0.1, 0.6, count), rng.uniform(-0.8, 0.8, count)],
                    axis=1).astype(np.float32)


@pytest.mark.parametrize("kwargs", [dict(), dict(scenario=CORRIDOR, ec_features=True)])
def test_gymnasium_env_checker_passes(kwargs):
    env = NavEnv(render_mode="rgb_array", **kwargs)
    check_env(env)
    check_env(env.unwrapped, skip_render_check=True)


def test_registered_id_makes_the_default_env():
    env = gym.make("EcHrlNav-v0")
    obs, _ = env.reset(seed=1)
    assert set(obs) == {"scan", "state", "goal", "weights"}
    assert obs["scan"].shape == (512,)


def test_the_registered_env_ends_an_episode_at_its_first_crash():
    env = gym.make("EcHrlNav-v0")
    env.reset(seed=4)
    crashed_at = None
    for step, action in enumerate(actions(400, 4)):
        _, _, terminated, truncated, info = env.step(action)
        if info["crashed"]:
            crashed_at = step
            assert terminated
            break
        assert not (terminated or truncated) or info["reached_goal"]
    assert crashed_at is not None, "no crash in 400 random steps"
    # The paper's behaviour stays one config away: the robot is put back, the episode goes on.
    paper = gym.make("EcHrlNav-v0", config={"crash": "restore_pose"})
    paper.reset(seed=4)
    for action in actions(400, 4)[: crashed_at + 1]:
        _, _, terminated, _, info = paper.step(action)
    assert info["crashed"] and not terminated


def test_the_env_pickles_and_deep_copies_as_itself():
    import copy
    import pickle

    env = NavEnv(scenario=CORRIDOR, ec_features=True, weights=[0.1] * 5)
    first, _ = env.reset(seed=7)
    for twin in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        again, _ = twin.reset(seed=7)
        for key in first:
            np.testing.assert_array_equal(first[key], again[key])
        step = twin.step(np.float32([0.3, 0.1]))
        expected = env.step(np.float32([0.3, 0.1]))
        np.testing.assert_array_equal(step[0]["scan"], expected[0]["scan"])
        assert step[1] == expected[1]
        env.reset(seed=7)


def rust_trajectory(seed, acts, scenario=None, config=None):
    args = [str(release_build() / "examples" / "dump_observations"), "--seed", str(seed)]
    if scenario is not None:
        args += ["--scenario", str(scenario)]
    if config is not None:
        args += ["--config-json", json.dumps(config)]
    stdin = "".join(f"{v!r} {w!r}\n" for v, w in acts.tolist())
    done = subprocess.run(args, cwd=ROOT, input=stdin, capture_output=True, text=True,
                          check=False)
    if done.returncode != 0:
        raise RuntimeError(f"{' '.join(args)} failed:\n{done.stderr[-3000:]}")
    return [json.loads(line) for line in done.stdout.splitlines()]


def bits(a):
    return np.asarray(a, dtype=np.float32).view(np.uint32).tolist()


@pytest.mark.parametrize("scenario,config,seed", [
    (None, {"max_steps": 40}, 11),
    (CORRIDOR, {"crash": "end_episode"}, 5),
])
def test_observations_equal_the_rust_env_bit_for_bit(scenario, config, seed):
    acts = actions(60, seed)
    # Python floats of float32 values print exactly, so the Rust side reads the same actions.
    expected = rust_trajectory(seed, acts, scenario, config)
    env = NavEnv(scenario=scenario, config=config)
    obs, _ = env.reset(seed=seed)
    got = [obs]
    flags = []
    for a in acts:
        obs, _, terminated, truncated, info = env.step(a)
        got.append((obs, info))
        flags.append((terminated, truncated))
        if terminated or truncated:
            break
    assert len(got) == len(expected) > 5
    first = expected[0]
    for key in ("scan", "state", "goal"):
        assert bits(got[0][key]) == first[key]
    for (obs, info), line, (terminated, truncated) in zip(got[1:], expected[1:], flags):
        for key in ("scan", "state", "goal"):
            assert bits(obs[key]) == line[key], key
        assert bits([info[name] for name in TERM_NAMES]) == line["terms"]
        assert (terminated, truncated) == (line["terminated"], line["truncated"])


def test_reward_is_eq4_with_the_construction_weights():
    weights = [0.2, 0.1, 0.05, 0.0, 0.15]
    env = NavEnv(scenario=CORRIDOR, weights=weights)
    obs, _ = env.reset(seed=3)
    assert np.array_equal(obs["weights"], np.float32(weights))
    for a in actions(30, 3):
        obs, reward, *_, info = env.step(a)
        terms = np.float32([info[name] for name in WEIGHT_NAMES])
        expected = np.float32(info["success"]) + np.sum(np.float32(weights) * terms,
                                                         dtype=np.float32)
        assert abs(reward - float(expected)) <= 1e-5 * max(1.0, abs(reward))
        assert obs["weights"].tolist() == np.float32(weights).tolist()


def test_default_weights_follow_the_paper_distribution_per_episode():
    env = NavEnv()
    seen = []
    for seed in range(6):
        obs, _ = env.reset(seed=seed)
        w = obs["weights"]
        assert w.shape == (5,) and np.all((w >= 0) & (w <= 0.2))
        seen.append(w.tolist())
    assert len({tuple(w) for w in seen}) == 6


def test_truncation_and_termination_follow_gymnasium():
    env = NavEnv(scenario=CORRIDOR, config={"crash": "end_episode"}, weights=[0.1] * 5)
    env.reset(seed=0)
    # Spinning on the spot never reaches the goal: the scenario's step limit truncates.
    steps = 0
    while True:
        _, _, terminated, truncated, info = env.step(np.float32([0.0, 0.6]))
        steps += 1
        if terminated or truncated:
            break
    assert truncated and not terminated and steps == info["steps"] == 1000
    with pytest.raises(ValueError, match="reset"):
        env.step(np.float32([0.1, 0.0]))
    # Turning a quarter turn on the spot, then driving at full speed into the corridor's
    # side wall ends the episode with a crash.
    env.reset(seed=0)
    for k in range(1000):
        action = [0.0, 0.64] if k < 12 else [0.5, 0.0]
        _, reward, terminated, truncated, info = env.step(np.float32(action))
        if terminated or truncated:
            break
    assert terminated and info["crashed"] and info["collision"] < 0 and not truncated


def test_reset_seeds_are_reproducible():
    env = NavEnv()
    a, _ = env.reset(seed=42)
    b, _ = NavEnv().reset(seed=42)
    c, _ = env.reset(seed=43)
    assert all(np.array_equal(a[k], b[k]) for k in a)
    assert not np.array_equal(a["scan"], c["scan"])
    # Unseeded resets after a seeded one follow from that seed.
    env.reset(seed=5)
    d, info_d = env.reset()
    env.reset(seed=5)
    e, info_e = env.reset()
    assert info_d["episode_seed"] == info_e["episode_seed"]
    assert np.array_equal(d["scan"], e["scan"])


def test_rgb_frames_show_the_robot():
    env = NavEnv(scenario=CORRIDOR, render_mode="rgb_array")
    env.reset(seed=0)
    frame = env.render()
    assert frame.dtype == np.uint8 and frame.ndim == 3 and frame.shape[2] == 3
    assert max(frame.shape[:2]) <= 800
    red = np.all(frame == [214, 39, 40], axis=2)
    assert red.sum() > 10
    env.step(np.float32([0.5, 0.0]))
    assert not np.array_equal(env.render(), frame)
    assert NavEnv(scenario=CORRIDOR).render() is None


@pytest.mark.parametrize("kwargs,message", [
    (dict(weights=[0.1, 0.1, 0.1, 0.1, 0.5]), "weights"),
    (dict(weights=[0.1, 0.1]), "weights"),
    (dict(config={"max_stepz": 3}), "max_stepz"),
    (dict(config={"dt": -1.0}), "dt"),
    (dict(render_mode="movie"), "render_mode"),
    (dict(pixels_per_metre=0.0), "pixels_per_metre"),
])
def test_bad_arguments_are_value_errors_naming_the_problem(kwargs, message):
    with pytest.raises(ValueError, match=message):
        NavEnv(**kwargs)


def test_human_rendering_without_a_display_warns_once_and_shows_nothing(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = NavEnv(scenario=CORRIDOR, render_mode="human")
    with pytest.warns(UserWarning, match="render_mode='human': .*no frames are shown"):
        env.reset(seed=0)
    env.step(np.float32([0.3, 0.0]))
    assert env.render() is None
    env.close()


def test_a_missing_scenario_says_where_it_looked_and_what_is_shipped():
    with pytest.raises(FileNotFoundError, match=r"scenario: 'no/such/scenario.toml' is neither.*"
                                                r"shipped: corridor, corridor-nonreactive, mall"):
        NavEnv(scenario="no/such/scenario.toml")
    with pytest.raises(FileNotFoundError, match="config: no settings file"):
        NavEnv(config="no/such/settings.toml")


def test_bad_actions_are_value_errors():
    env = NavEnv(scenario=CORRIDOR)
    with pytest.raises(ValueError, match="before reset"):
        env.step(np.float32([0.1, 0.0]))
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.float32([0.1, 0.0, 0.3]))
    with pytest.raises(ValueError, match=r"shape \(2,\) \(v, w\), got \(1, 2\)"):
        env.step([[0.1, 0.0]])
    # Non-finite commands count as zero, as in the Rust env.
    obs, *_ = env.step(np.float32([np.nan, np.inf]))
    assert obs["state"].tolist() == [0.0, 0.0]


def test_any_array_like_action_steps_as_its_float32_array():
    a, b = NavEnv(scenario=CORRIDOR), NavEnv(scenario=CORRIDOR)
    a.reset(seed=3)
    b.reset(seed=3)
    for cmd in [(0.4, 0.3), (0.5, -0.2), (0.123456789, 0.1)]:
        oa = a.step(np.float32(cmd))[0]
        ob = b.step(list(cmd))[0]
        assert all(np.array_equal(oa[k], ob[k]) for k in oa)


def test_default_config_is_documented():
    config = json.loads(ec_hrl_nav._native.default_config_json())
    assert config["lidar"]["beams"] == 512 and config["robot"]["v_max"] == 0.5
