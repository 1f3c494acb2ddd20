"""The vector env: the same trajectories as single envs under Gymnasium's next-step
autoreset, independent of the thread count."""

import numpy as np
import pytest

from conftest import CORRIDOR
from ec_hrl_nav import NavEnv, NavVectorEnv, episode_seed

N = 4


def policy_actions(steps, seed):
    rng = np.random.default_rng(seed)
    return np.stack([rng.uniform(0.0, 0.5, (steps, N)), rng.uniform(-0.64, 0.64, (steps, N))],
                    axis=2).astype(np.float32)


def run_vector(threads, acts, base_seed, **kwargs):
    venv = NavVectorEnv(num_envs=N, threads=threads, **kwargs)
    obs, _ = venv.reset(seed=base_seed)
    out = [(obs, None, None, None)]
    for a in acts:
        obs, reward, terminated, truncated, _ = venv.step(a)
        out.append((obs, reward, terminated, truncated))
    return out


def run_singles(acts, base_seed, **kwargs):
    """N single envs reset by hand with the vector env's seeds, next-step autoreset."""
    envs = [NavEnv(**kwargs) for _ in range(N)]
    episodes = [0] * N
    last = [env.reset(seed=episode_seed(base_seed, i, 0))[0] for i, env in enumerate(envs)]
    done = [False] * N
    out = [(last, None, None, None)]
    for a in acts:
        step = []
        for i, env in enumerate(envs):
            if done[i]:
                episodes[i] += 1
                obs, _ = env.reset(seed=episode_seed(base_seed, i, episodes[i]))
                step.append((obs, 0.0, False, False))
                done[i] = False
            else:
                obs, reward, terminated, truncated, _ = env.step(a[i])
                step.append((obs, reward, terminated, truncated))
                done[i] = terminated or truncated
        out.append(([s[0] for s in step], np.array([s[1] for s in step]),
                    np.array([s[2] for s in step]), np.array([s[3] for s in step])))
    return out


@pytest.mark.parametrize("kwargs", [
    dict(config={"max_steps": 12, "crash": "end_episode"}),
    dict(config={"max_steps": 9}, ec_features=True, weights=[0.1, 0.2, 0.0, 0.05, 0.1]),
])
def test_vector_env_equals_single_envs(kwargs):
    acts = policy_actions(30, 1)
    vec = run_vector(2, acts, 77, **kwargs)
    single = run_singles(acts, 77, **kwargs)
    ends = 0
    for t, ((vobs, vr, vterm, vtrunc), (sobs, sr, sterm, strunc)) in enumerate(zip(vec, single)):
        for i in range(N):
            for key in sobs[i]:
                assert np.array_equal(vobs[key][i], sobs[i][key]), (t, i, key)
        if t:
            assert np.array_equal(vr.astype(np.float32), sr.astype(np.float32)), t
            assert np.array_equal(vterm, sterm) and np.array_equal(vtrunc, strunc), t
            ends += int(vterm.sum() + vtrunc.sum())
    assert ends >= N, "episodes must have ended and restarted"


def test_results_do_not_depend_on_the_thread_count():
    acts = policy_actions(20, 2)
    kwargs = dict(config={"max_steps": 7})
    one = run_vector(1, acts, 5, **kwargs)
    two = run_vector(2, acts, 5, **kwargs)
    for (a, ra, *_), (b, rb, *_) in zip(one, two):
        assert all(np.array_equal(a[k], b[k]) for k in a)
        if ra is not None:
            assert np.array_equal(ra, rb)


def test_spaces_and_errors():
    venv = NavVectorEnv(num_envs=N, scenario=CORRIDOR)
    assert venv.observation_space["scan"].shape == (N, 512)
    assert venv.action_space.shape == (N, 2)
    obs, _ = venv.reset(seed=3)
    assert venv.observation_space.contains(obs)
    obs, reward, terminated, truncated, info = venv.step(venv.action_space.sample())
    assert venv.observation_space.contains(obs)
    assert reward.shape == (N,) and info["progress"].shape == (N,) and info["_progress"].all()
    with pytest.raises(ValueError, match="shape"):
        venv.step(np.zeros((N + 1, 2), np.float32))
    with pytest.raises(ValueError, match="one integer"):
        venv.reset(seed=[1, 2, 3, 4])
    with pytest.raises(ValueError, match="num_envs"):
        NavVectorEnv(num_envs=0)
