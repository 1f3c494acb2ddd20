"""Many simulated worlds as one ``gymnasium.vector.VectorEnv``: batched arrays in and out,
stepped in parallel by the native vectorised environment (the GIL released), so the Python
cost is paid once per batch.

Autoreset follows Gymnasium's default, ``AutoresetMode.NEXT_STEP``: the step that ends an
episode returns its last observation; the next ``step`` call returns the first observation
of the next episode (reward 0, not terminated or truncated) and ignores that world's action.
World ``i``'s episode ``e`` is the simulator's episode ``episode_seed(seed, i, e)``, so it
is the same trajectory as a ``NavEnv`` reset with that seed.
"""

import gymnasium as gym
import numpy as np
from gymnasium.vector.utils import batch_space

from . import _native
from .env import TERM_NAMES, action_space, native_arguments, observation_space

try:
    from gymnasium.vector import AutoresetMode

    _NEXT_STEP = AutoresetMode.NEXT_STEP
except ImportError:  # gymnasium 1.0 knew only this mode, without a name for it
    _NEXT_STEP = "next_step"

_SEED_SPACE = 2**63

# Columns of the native flags array.
_STEPPED, _TERMINATED, _TRUNCATED, _CRASHED, _REACHED, _RESET = range(6)


class NavVectorEnv(gym.vector.VectorEnv):
    """``num_envs`` worlds on ``threads`` threads; the other arguments are ``NavEnv``'s.

    ``reset(seed=s)`` takes one integer (the base seed of all worlds); per-world seed lists
    are not supported, since the worlds' seeds derive from the base seed.
    """

    metadata = {"autoreset_mode": _NEXT_STEP, "render_modes": []}

    def __init__(self, num_envs=8, threads=1, scenario=None, config=None, weights=None,
                 ec_features=False):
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
        self._pending = None  # the reset observations handed out at the next step
        self._base_seed = None
        self._weights = None

    @property
    def threads(self):
        """Threads stepping the worlds."""
        return self._native.threads

    @property
    def base_seed(self):
        """The base seed of the last reset."""
        return self._base_seed

    def _obs(self, arrays, weights):
        scan, state, goal, ec = arrays
        obs = {"scan": scan, "state": state, "goal": goal, "weights": weights}
        if self._ec:
            obs["ec"] = ec
        return obs

    def reset(self, *, seed=None, options=None):
        if seed is not None and not isinstance(seed, (int, np.integer)):
            raise ValueError("seed: give one integer, the base seed of all worlds")
        super().reset(seed=seed)
        if seed is None:
            seed = int(self.np_random.integers(_SEED_SPACE))
        self._base_seed = int(seed)
        arrays = self._native.reset(self._base_seed)
        self._autoreset[:] = False
        self._pending = None
        self._weights = self._native.weights()
        return self._obs(arrays, self._weights.copy()), {}

    def step(self, actions):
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
            for key, value in self._pending.items():
                obs[key][done] = value[done]
        terminated = flags[:, _TERMINATED].copy()
        truncated = flags[:, _TRUNCATED].copy()
        stepped = flags[:, _STEPPED]
        info = {name: terms[:, k] for k, name in enumerate(TERM_NAMES)}
        crashes, path_length, steps = counters
        info.update(crashed=flags[:, _CRASHED], reached_goal=flags[:, _REACHED],
                    crashes=crashes.astype(np.int64), path_length=path_length,
                    steps=steps.astype(np.int64))
        for key in list(info):
            info["_" + key] = stepped.copy()
        self._pending = self._obs(reset_arrays, weights)
        self._weights = weights
        self._autoreset = terminated | truncated
        return obs, reward.astype(np.float64), terminated, truncated, info

    def poses(self):
        """The robots' poses, ``num_envs x 3``."""
        return self._native.poses()
