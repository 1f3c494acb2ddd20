"""One simulated world as a ``gymnasium.Env``.

Observation (a ``Dict`` space, float32):

- ``scan``: the LiDAR ranges (m), ``beams`` of them over the full turn, beam ``j`` at
  ``-pi + j * 2 pi / beams`` rad from the heading, counter-clockwise (beam ``beams / 2``
  looks straight ahead), in ``[0, range_max]``;
- ``state``: the applied command ``(v, w)``: forward speed (m/s), turn rate (rad/s);
- ``goal``: the goal in the robot frame, ``(distance (m), angle (rad, 0 ahead, positive to
  the left))``;
- ``weights``: the episode's skill weights ``(collision, progress, speed, smoothness,
  safety)`` of Eq. 4, each in ``[0, 0.2]`` (a reward-conditioned agent reads them);
- ``ec`` (with ``ec_features=True``): the 72 EC features of the scan (36 directions,
  neighbourhood 7), ``[v_0 .. v_35, h_0 .. h_35]``.

Action: ``(v, w)`` in ``[v_min, v_max] x [-w_max, w_max]`` (the robot's limits; ``v_min`` is 0
unless the config lets the robot back up; values outside are clipped, non-finite ones count
as 0).

Reward: Eq. 4, ``success + w_c collision + w_p progress + w_f speed + w_r smoothness +
w_d safety`` with the episode's weights; ``info`` holds the six unweighted terms.
``terminated``: the goal was reached, or (with ``crash = "end_episode"`` in the config) the
robot crashed; ``truncated``: the step limit was hit.
"""

import json
import math
import os

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from . import _native

WEIGHT_NAMES = ("collision", "progress", "speed", "smoothness", "safety")
"""The five weighted reward terms of Eq. 4, in the order of the weights."""

TERM_NAMES = ("success",) + WEIGHT_NAMES
"""The six reward terms ``info`` reports (success is unweighted)."""

_SEED_SPACE = 2**63


def native_arguments(scenario=None, config=None, weights=None):
    """The native constructors' keyword arguments for the public ones.

    ``config`` is ``None`` (the defaults), a dict of simulator settings (keys of
    ``ec_hrl_nav._native.default_config_json()``; unknown keys are errors), or the path of
    a TOML file of them. ``weights`` is ``None`` (drawn per episode from ``U[0, 0.2]^5``, the
    low level's training distribution) or five numbers in ``[0, 0.2]``.
    """
    kwargs = {}
    if isinstance(config, dict):
        kwargs["config_json"] = json.dumps(config)
    elif config is not None:
        kwargs["config_path"] = os.fspath(config)
    if scenario is not None:
        kwargs["scenario"] = os.fspath(scenario)
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (5,):
            raise ValueError(f"weights: expected 5 numbers {WEIGHT_NAMES}, got shape {w.shape}")
        kwargs["weights"] = [float(x) for x in w]
    return kwargs


def observation_space(limits, ec_features):
    """The ``Dict`` observation space of one world (see the module docs)."""
    v_min, v_max, w_max, beams, range_max = limits
    parts = {
        "scan": spaces.Box(0.0, range_max, (beams,), np.float32),
        "state": spaces.Box(np.array([v_min, -w_max], np.float32),
                            np.array([v_max, w_max], np.float32), dtype=np.float32),
        "goal": spaces.Box(np.array([0.0, -math.pi], np.float32),
                           np.array([np.inf, math.pi], np.float32), dtype=np.float32),
        "weights": spaces.Box(0.0, 0.2, (5,), np.float32),
    }
    if ec_features:
        parts["ec"] = spaces.Box(0.0, np.inf, (72,), np.float32)
    return spaces.Dict(parts)


def action_space(limits):
    """The ``(v, w)`` box of the robot's limits."""
    v_min, v_max, w_max, _, _ = limits
    return spaces.Box(np.array([v_min, -w_max], np.float32), np.array([v_max, w_max], np.float32),
                      dtype=np.float32)


class NavEnv(gym.Env):
    """The navigation simulator as a Gymnasium environment (see the module docs).

    ``NavEnv()`` runs on randomised training maps with the skill weights drawn per episode
    from the paper's distribution. ``scenario`` is a scenario file
    (``configs/scenarios/*.toml``); ``config`` and ``weights`` are described in
    :func:`native_arguments`; ``ec_features`` adds the ``ec`` part to the observation.
    ``reset(seed=s)`` starts the simulator's episode ``s``: the same seed and actions give
    the same observations bit for bit, as in the Rust ``NavEnv``.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 5}

    def __init__(self, scenario=None, config=None, weights=None, ec_features=False,
                 render_mode=None, pixels_per_metre=20.0):
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of "
                             f"{self.metadata['render_modes']} or None")
        # What the env needs to rebuild itself (pickling, deep copies, subprocess vector envs).
        self._init_kwargs = dict(scenario=scenario, config=config, weights=weights,
                                 ec_features=ec_features, render_mode=render_mode,
                                 pixels_per_metre=pixels_per_metre)
        self._native = _native.NativeEnv(ec_features=bool(ec_features),
                                         **native_arguments(scenario, config, weights))
        limits = self._native.limits
        self.observation_space = observation_space(limits, ec_features)
        self.action_space = action_space(limits)
        self.render_mode = render_mode
        self.pixels_per_metre = float(pixels_per_metre)
        self._episode_seed = None

    def __getstate__(self):
        """The constructor's arguments: a copy is the same env, built anew (the running
        episode is not carried over; reset the copy, with a seed for the same episode)."""
        return {"init_kwargs": self._init_kwargs}

    def __setstate__(self, state):
        self.__init__(**state["init_kwargs"])

    @property
    def episode_seed(self):
        """The simulator seed of the running episode (``None`` before the first reset)."""
        return self._episode_seed

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            episode = int(seed)
        else:
            episode = int(self.np_random.integers(_SEED_SPACE))
        self._episode_seed = episode
        obs = self._native.reset(episode)
        info = {"episode_seed": episode, "noise_sigma": float(self._native.noise_sigma),
                "source": self._native.source_name}
        return obs, info

    def step(self, action):
        # The native step checks the action (a float32 array of shape (2,) is read as it is,
        # anything else converted by numpy, another shape a ValueError) and builds
        # Gymnasium's (obs, reward, terminated, truncated, info): the hot path is one call.
        # info: TERM_NAMES, then crashed, reached_goal, crashes, path_length, steps.
        return self._native.step(action)

    def render(self):
        if self.render_mode != "rgb_array":
            return None
        return self._native.render(self.pixels_per_metre)

    @property
    def pose(self):
        """The robot's pose ``(x, y, heading)`` in the map frame."""
        return self._native.pose
