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

from __future__ import annotations

import json
import math
import os
import sys
from typing import Any, Dict, Mapping, Optional, Sequence, SupportsFloat, Tuple, Union, cast

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium import spaces

from . import _native, shipped
from .shipped import PathLike

WEIGHT_NAMES = ("collision", "progress", "speed", "smoothness", "safety")
"""The five weighted reward terms of Eq. 4, in the order of the weights."""

TERM_NAMES = ("success",) + WEIGHT_NAMES
"""The six reward terms ``info`` reports (success is unweighted)."""

_SEED_SPACE = 2**63

Limits = Tuple[float, float, float, int, float]
"""``(v_min, v_max, w_max, beams, range_max)`` of a world."""

Config = Union[None, Mapping[str, Any], PathLike]
"""Simulator settings: ``None``, a dict, or a TOML file's path."""

Observation = Dict[str, npt.NDArray[np.float32]]
"""One observation (see the module docs)."""


def native_arguments(scenario: Optional[PathLike] = None, config: Config = None,
                     weights: Optional[Sequence[float]] = None) -> Dict[str, Any]:
    """The native constructors' keyword arguments for the public ones.

    ``scenario`` is a shipped scenario's name (:func:`ec_hrl_nav.shipped.scenarios`) or a
    scenario file. ``config`` is ``None`` (the defaults), a dict of simulator settings (keys
    of ``ec_hrl_nav._native.default_config_json()``; unknown keys are errors), or the path of
    a TOML file of them. ``weights`` is ``None`` (drawn per episode from ``U[0, 0.2]^5``, the
    low level's training distribution) or five numbers in ``[0, 0.2]``.
    """
    kwargs: Dict[str, Any] = {}
    if isinstance(config, Mapping):
        kwargs["config_json"] = json.dumps(dict(config))
    elif config is not None:
        path = os.fspath(config)
        if not os.path.isfile(path):
            raise FileNotFoundError(f"config: no settings file at {os.path.abspath(path)}")
        kwargs["config_path"] = path
    if scenario is not None:
        kwargs["scenario"] = os.fspath(shipped.scenario(scenario))
    if weights is not None:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (5,):
            raise ValueError(f"weights: expected 5 numbers {WEIGHT_NAMES}, got shape {w.shape}")
        if not np.all(np.isfinite(w)):
            raise ValueError(f"weights: {list(w)} are not all finite")
        kwargs["weights"] = [float(x) for x in w]
    return kwargs


def observation_space(limits: Limits, ec_features: bool) -> spaces.Dict:
    """The ``Dict`` observation space of one world (see the module docs)."""
    v_min, v_max, w_max, beams, range_max = limits
    parts: Dict[str, spaces.Space[Any]] = {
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


def action_space(limits: Limits) -> spaces.Box:
    """The ``(v, w)`` box of the robot's limits."""
    v_min, v_max, w_max, _, _ = limits
    return spaces.Box(np.array([v_min, -w_max], np.float32), np.array([v_max, w_max], np.float32),
                      dtype=np.float32)


def _why_no_window() -> Optional[str]:
    """Why ``render_mode="human"`` cannot show frames here (``None``: it can): no matplotlib,
    or (on Linux) no display to show them on."""
    try:
        import matplotlib  # noqa: F401
    except ImportError:
        return "matplotlib, which shows the frames, is not installed (pip install matplotlib)"
    if sys.platform.startswith("linux") and not (os.environ.get("DISPLAY")
                                                 or os.environ.get("WAYLAND_DISPLAY")):
        return "there is no display (neither DISPLAY nor WAYLAND_DISPLAY is set)"
    return None


# Observations as Dict[str, Any]: gymnasium types a spaces.Dict as a Space of dicts of spaces.
def _writable_folder(folder: PathLike) -> str:
    """``folder``, created if missing; a ValueError naming ``record`` where it cannot be
    written."""
    path = os.fspath(folder)
    try:
        os.makedirs(path, exist_ok=True)
    except OSError as e:
        raise ValueError(f"record: the folder {os.path.abspath(path)} cannot be created: "
                         f"{e.strerror}") from e
    if not os.access(path, os.W_OK | os.X_OK):
        raise ValueError(f"record: the folder {os.path.abspath(path)} cannot be written")
    return path


class NavEnv(gym.Env[Dict[str, Any], npt.ArrayLike]):
    """The navigation simulator as a Gymnasium environment (see the module docs).

    ``NavEnv()`` runs on randomised training maps with the skill weights drawn per episode
    from the paper's distribution. ``scenario`` is a shipped scenario's name (``corridor``,
    ``mall``, ...: :func:`ec_hrl_nav.shipped.scenarios`) or a scenario file; ``config`` and
    ``weights`` are described in :func:`native_arguments`; ``ec_features`` adds the ``ec``
    part to the observation. ``reset(seed=s)`` starts the simulator's episode ``s``: the
    same seed and actions give the same observations bit for bit, as in the Rust
    ``NavEnv``. ``render_mode`` is ``None``, ``"rgb_array"`` (``render()`` returns the frame)
    or ``"human"`` (frames shown with matplotlib at every reset and step, where a display
    exists). ``record`` is a folder where every episode is written as an MCAP file of ROS 2
    messages, ``episode-SEED.mcap`` (``/scan``, ``/odom``, ``/cmd_vel``, ``/tf``,
    ``/pedestrians``; Foxglove opens them), finished at the next reset or at ``close()``.
    Copies and pickles rebuild the env from its arguments.
    """

    metadata = {"render_modes": ["human", "rgb_array"], "render_fps": 5}

    def __init__(self, scenario: Optional[PathLike] = None, config: Config = None,
                 weights: Optional[Sequence[float]] = None, ec_features: bool = False,
                 render_mode: Optional[str] = None, pixels_per_metre: float = 20.0,
                 record: Optional[PathLike] = None) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode: {render_mode!r} is not one of "
                             f"{self.metadata['render_modes']} or None")
        if not (math.isfinite(pixels_per_metre) and pixels_per_metre > 0):
            raise ValueError(f"pixels_per_metre: {pixels_per_metre} must be positive")
        # What the env needs to rebuild itself (pickling, deep copies, subprocess vector envs).
        self._init_kwargs = dict(scenario=scenario, config=config, weights=weights,
                                 ec_features=ec_features, render_mode=render_mode,
                                 pixels_per_metre=pixels_per_metre, record=record)
        self._native = _native.NativeEnv(ec_features=bool(ec_features),
                                         **native_arguments(scenario, config, weights))
        if record is not None:
            self._native.record_to(os.fspath(_writable_folder(record)))
        limits: Limits = self._native.limits
        self.observation_space = observation_space(limits, ec_features)
        self.action_space = action_space(limits)
        self.render_mode = render_mode
        self.pixels_per_metre = float(pixels_per_metre)
        self._episode_seed: Optional[int] = None
        self._window: Any = None  # (figure, image) of "human", or False where none can open

    def __getstate__(self) -> Dict[str, Any]:
        """The constructor's arguments: a copy is the same env, built anew (the running
        episode is not carried over; reset the copy, with a seed for the same episode)."""
        return {"init_kwargs": self._init_kwargs}

    def __setstate__(self, state: Dict[str, Any]) -> None:
        """Rebuilds the env from the constructor's arguments in ``state``."""
        self.__init__(**state["init_kwargs"])  # type: ignore[misc]

    @property
    def episode_seed(self) -> Optional[int]:
        """The simulator seed of the running episode (``None`` before the first reset)."""
        return self._episode_seed

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[Observation, Dict[str, Any]]:
        """Starts an episode: the simulator's episode ``seed``, or (``seed=None``) one drawn
        from the env's generator. Returns the first observation and ``info`` with
        ``episode_seed``, ``noise_sigma`` (the episode's LiDAR noise, m) and ``source`` (the
        map's name). ``options`` are accepted and ignored."""
        super().reset(seed=seed)
        if seed is not None:
            episode = int(seed)
        else:
            episode = int(self.np_random.integers(_SEED_SPACE))
        self._episode_seed = episode
        obs: Observation = self._native.reset(episode)
        # The native env has a noise_sigma from its first reset on.
        info = {"episode_seed": episode,
                "noise_sigma": float(cast(float, self._native.noise_sigma)),
                "source": self._native.source_name}
        if self.render_mode == "human":
            self._show()
        return obs, info

    def step(self, action: npt.ArrayLike
             ) -> Tuple[Observation, SupportsFloat, bool, bool, Dict[str, Any]]:
        """One control period (0.2 s) under ``action`` ``(v, w)``. Returns Gymnasium's
        ``(observation, reward, terminated, truncated, info)``; ``info`` holds the six reward
        terms (``TERM_NAMES``), then ``crashed``, ``reached_goal``, ``crashes``,
        ``path_length`` (m) and ``steps`` of the episode so far. A wrong action shape is a
        ``ValueError``."""
        # The native step checks the action (a float32 array of shape (2,) is read as it is,
        # anything else converted by numpy, another shape a ValueError) and builds the
        # tuple: the hot path is one call.
        out: Tuple[Observation, SupportsFloat, bool, bool, Dict[str, Any]] = \
            self._native.step(action)
        if self.render_mode == "human":
            self._show()
        return out

    def render(self) -> Optional[npt.NDArray[np.uint8]]:
        """The current frame, ``height x width x 3`` uint8, for ``render_mode="rgb_array"``
        (``pixels_per_metre`` sets its scale); ``None`` otherwise (``"human"`` shows the
        frames itself at every reset and step)."""
        if self.render_mode != "rgb_array":
            return None
        frame: npt.NDArray[np.uint8] = self._native.render(self.pixels_per_metre)
        return frame

    def _show(self) -> None:
        """Shows the current frame in a matplotlib window (``render_mode="human"``); where
        none can open, warns once and shows nothing."""
        if self._window is False:
            return
        if self._window is None:
            why = _why_no_window()
            if why is not None:
                gym.logger.warn(f"render_mode='human': {why}; no frames are shown "
                                "(render_mode='rgb_array' returns them as arrays)")
                self._window = False
                return
        import matplotlib.pyplot as plt

        frame = self._native.render(self.pixels_per_metre)
        if self._window is None or not plt.fignum_exists(self._window[0].number):
            plt.ion()
            figure, axes = plt.subplots()
            axes.set_axis_off()
            self._window = (figure, axes.imshow(frame))
        else:
            self._window[1].set_data(frame)
        plt.pause(1.0 / float(self.metadata["render_fps"]))

    def close(self) -> None:
        """Writes the running episode's recording (with ``record``) and closes the
        ``"human"`` window, if one is open."""
        self._native.finish_recording()
        if self._window:
            import matplotlib.pyplot as plt

            plt.close(self._window[0])
        self._window = None

    @property
    def pose(self) -> Optional[Tuple[float, float, float]]:
        """The robot's pose ``(x, y, heading)`` in the map frame (``None`` before the first
        reset)."""
        pose = self._native.pose
        return None if pose is None else (float(pose[0]), float(pose[1]), float(pose[2]))
