"""Many simulated worlds as one ``gymnasium.vector.VectorEnv``: batched arrays in and out,
stepped in parallel by the native vectorised environment (the GIL released), so the Python
cost is paid once per batch.

Autoreset follows Gymnasium's default, ``AutoresetMode.NEXT_STEP``: the step that ends an
episode returns its last observation; the next ``step`` call returns the first observation
of the next episode (reward 0, not terminated or truncated) and ignores that world's action.
World ``i``'s episode ``e`` is the simulator's episode ``episode_seed(seed, i, e)``, so it
is the same trajectory as a ``NavEnv`` reset with that seed.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Sequence, Tuple

import gymnasium as gym
import numpy as np
import numpy.typing as npt
from gymnasium.vector.utils import batch_space

from . import _native
from .env import (TERM_NAMES, Config, Observation, action_space, native_arguments,
                  observation_space)
from .shipped import PathLike

try:
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP: Any = AutoresetMode.NEXT_STEP
except ImportError:  # gymnasium 1.0 knew only this mode, without a name for it
    _NEXT_STEP = "next_step"

_SEED_SPACE = 2**63

# Columns of the native flags array.
_STEPPED, _TERMINATED, _TRUNCATED, _CRASHED, _REACHED, _RESET = range(6)

VecStep = Tuple[Observation, npt.NDArray[np.float64], npt.NDArray[np.bool_],
                npt.NDArray[np.bool_], Dict[str, Any]]
"""What ``step`` returns: observations, rewards, terminated, truncated, info."""


class NavVectorEnv(gym.vector.VectorEnv[Observation, npt.ArrayLike, npt.NDArray[Any]]):
    """``num_envs`` worlds on ``threads`` threads; the other arguments are ``NavEnv``'s.

    ``reset(seed=s)`` takes one integer (the base seed of all worlds); per-world seed lists
    are not supported, since the worlds' seeds derive from the base seed.
    ``reset(options={"reset_mask": mask})`` (a bool array, one entry per world, as in
    Gymnasium's vector API) starts the next episode of the masked worlds only and leaves
    the others as they are (their last observation is returned for them).
    """

    metadata = {"autoreset_mode": _NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs: int = 8, threads: int = 1, scenario: Optional[PathLike] = None,
                 config: Config = None, weights: Optional[Sequence[float]] = None,
                 ec_features: bool = False) -> None:
        self._native = _native.NativeVecEnv(int(num_envs), int(threads),
                                            ec_features=bool(ec_features),
                                            **native_arguments(scenario, config, weights))
        limits = self._native.limits
        self.num_envs = int(num_envs)
        self.single_observation_space = observation_space(limits, ec_features)
        self.single_action_space = action_space(limits)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._ec = bool(ec_features)
        self._autoreset = np.zeros(self.num_envs, dtype=bool)
        self._pending: Optional[Observation] = None  # reset observations due at the next step
        self._last: Optional[Observation] = None  # the observations last handed out
        self._base_seed: Optional[int] = None
        self._weights: Any = None

    @property
    def threads(self) -> int:
        """Threads stepping the worlds."""
        return int(self._native.threads)

    @property
    def base_seed(self) -> Optional[int]:
        """The base seed of the last full reset."""
        return self._base_seed

    def _obs(self, arrays: Tuple[Any, Any, Any, Any], weights: Any) -> Observation:
        scan, state, goal, ec = arrays
        obs = {"scan": scan, "state": state, "goal": goal, "weights": weights}
        if self._ec:
            obs["ec"] = ec
        return obs

    def _hand_out(self, obs: Observation) -> Observation:
        """Remembers ``obs`` (the last observation of every world, copied only when a
        reset_mask needs it) and returns it."""
        self._last = obs
        return obs

    def reset(self, *, seed: Optional[int] = None,
              options: Optional[Dict[str, Any]] = None) -> Tuple[Observation, Dict[str, Any]]:
        """Starts episode 0 of every world under the base seed ``seed`` (``None``: drawn
        from the env's generator), or, with ``options={"reset_mask": mask}``, the next
        episode of the masked worlds. ``info`` is empty."""
        if options is not None and "reset_mask" in options:
            return self._reset_masked(seed, options["reset_mask"])
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, (int, np.integer))):
            raise ValueError("seed: give one integer, the base seed of all worlds")
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(_SEED_SPACE))
        self._base_seed = int(seed)
        arrays = self._native.reset(self._base_seed)
        self._autoreset[:] = False
        self._pending = None
        self._weights = self._native.weights()
        return self._hand_out(self._obs(arrays, self._weights.copy())), {}

    def _reset_masked(self, seed: Optional[int], mask: Any) -> Tuple[Observation, Dict[str, Any]]:
        if seed is not None:
            raise ValueError("seed: with a reset_mask the masked worlds start their next "
                             "episode under the base seed of the last full reset; give no seed")
        if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ \
                or mask.shape != (self.num_envs,):
            raise ValueError(f"options['reset_mask']: expected a bool numpy array of shape "
                             f"({self.num_envs},), got {mask!r}")
        if not mask.any():
            raise ValueError("options['reset_mask']: no world is masked")
        if self._base_seed is None or self._last is None:
            raise ValueError("options['reset_mask']: reset every world (no reset_mask) first")
        obs = {k: v.copy() for k, v in self._last.items()}
        # A world that ended at the last step already holds its next episode's first
        # observation; the others start theirs now.
        pending = mask & self._autoreset
        if pending.any():
            assert self._pending is not None
            for key, value in self._pending.items():
                obs[key][pending] = value[pending]
        fresh = np.ascontiguousarray(mask & ~self._autoreset)
        if fresh.any():
            arrays = self._native.reset_some(fresh)
            weights = self._native.weights()
            new = self._obs(arrays, weights)
            for key, value in new.items():
                obs[key][fresh] = value[fresh]
            self._weights = weights
        self._autoreset[mask] = False
        return self._hand_out(obs), {}

    def step(self, actions: npt.ArrayLike) -> VecStep:
        """Steps every world with its row of ``actions`` (``num_envs x 2``); see the module
        docs for the autoreset. ``info`` holds ``NavEnv.step``'s entries as arrays, each
        with its ``_name`` mask of the worlds that stepped."""
        actions = np.ascontiguousarray(actions, dtype=np.float32)
        if actions.shape != (self.num_envs, 2):
            raise ValueError(f"actions: expected shape ({self.num_envs}, 2), got {actions.shape}")
        if self._base_seed is None:
            raise ValueError("step called before reset")
        active = np.ascontiguousarray(~self._autoreset)
        (arrays, reset_arrays, terms, reward, flags, counters,
         weights) = self._native.step(actions, active)
        # A world whose episode just ended still shows that episode's weights; the next
        # episode's come with its first observation.
        ended = flags[:, _RESET]
        obs = self._obs(arrays, np.where(ended[:, None], self._weights, weights))
        if self._autoreset.any():
            # The worlds that ended last step start their next episode now.
            done = self._autoreset
            assert self._pending is not None
            for key, value in self._pending.items():
                obs[key][done] = value[done]
        terminated = flags[:, _TERMINATED].copy()
        truncated = flags[:, _TRUNCATED].copy()
        stepped = flags[:, _STEPPED]
        info: Dict[str, Any] = {name: terms[:, k] for k, name in enumerate(TERM_NAMES)}
        crashes, path_length, steps = counters
        info.update(crashed=flags[:, _CRASHED], reached_goal=flags[:, _REACHED],
                    crashes=crashes.astype(np.int64), path_length=path_length,
                    steps=steps.astype(np.int64))
        for key in list(info):
            info["_" + key] = stepped.copy()
        self._pending = self._obs(reset_arrays, weights)
        self._weights = weights
        self._autoreset = terminated | truncated
        return self._hand_out(obs), reward.astype(np.float64), terminated, truncated, info

    def poses(self) -> npt.NDArray[np.float32]:
        """The robots' poses, ``num_envs x 3``."""
        poses: npt.NDArray[np.float32] = self._native.poses()
        return poses
