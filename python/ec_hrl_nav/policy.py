"""The shipped policies: a ``.policy`` file with its model card (``Policy``), and the
deployable controllers built from them (``Navigator``: the EC-HRL / HRL hierarchy, the low
level under fixed weights, or a flat baseline), which also act on a real sensor's scan."""

import json
import os
from pathlib import Path

import numpy as np

from . import _native

METHOD_FILES = {
    "ec-hrl": "ec_hrl.policy",
    "ec-hrl-t": "ec_hrl_t.policy",
    "hrl": "hrl.policy",
    "low-level": "low_level.policy",
    "long": "long.policy",
    "gring": "gring.policy",
}
"""The policy file of each learned method inside a models folder (as ``nav-eval`` reads it)."""


class Policy:
    """One policy file and its model card: deterministic actions on encoded observations,
    and its weights for export (``export_safetensors``, read back by ``NumpyPolicy``)."""

    def __init__(self, path):
        self.path = Path(path)
        self._native = _native.NativePolicy(os.fspath(self.path))
        self.card = json.loads(self._native.card_json)
        self.layout = json.loads(self._native.layout_json)
        low, high = self._native.bounds
        self.action_low = np.asarray(low, dtype=np.float32)
        self.action_high = np.asarray(high, dtype=np.float32)

    @property
    def stage(self):
        """The training stage: ``low_level``, ``ec_hrl``, ``hrl``, ``long`` or ``gring``."""
        return self._native.stage

    @property
    def observation_len(self):
        """Length of an encoded observation."""
        return self._native.observation_len

    def act(self, observation):
        """Deterministic actions for encoded observations: one (1-D) or a batch (2-D)."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.observation_len:
            raise ValueError(f"observation: expected (..., {self.observation_len}) values, "
                             f"got shape {obs.shape}")
        actions = self._native.act(np.ascontiguousarray(np.atleast_2d(obs)))
        return actions[0] if obs.ndim == 1 else actions

    def encode(self, observation, weights=None):
        """The encoded observation of a hierarchy level for an env observation dict (its
        ``scan``, ``state`` and ``goal``); the low level also needs ``weights`` (or takes
        the dict's own ``weights``)."""
        if weights is None and self.card["stage"] == "low_level":
            weights = observation.get("weights")
        scan = np.ascontiguousarray(observation["scan"], dtype=np.float32)
        state = [float(x) for x in observation["state"]]
        goal = [float(x) for x in observation["goal"]]
        w = None if weights is None else [float(x) for x in weights]
        return self._native.encode(scan, state, goal, w)

    def tensors(self):
        """The actor's parameters by module path, as float32 arrays of their shapes."""
        return {name: values.reshape(shape) for name, shape, values in self._native.tensors()}

    def export_safetensors(self, path):
        """Writes the actor's weights and what a forward pass needs (layout, action bounds,
        stage, model card) to a safetensors file, atomically."""
        from safetensors.numpy import save_file

        path = Path(path)
        metadata = {
            "format": "ec-hrl-nav-policy-1",
            "stage": self.stage,
            "layout": json.dumps(self.layout),
            "action_low": json.dumps([float(x) for x in self.action_low]),
            "action_high": json.dumps([float(x) for x in self.action_high]),
            "card": json.dumps(self.card),
        }
        tmp = path.with_name(path.name + ".tmp")
        save_file({k: np.ascontiguousarray(v) for k, v in self.tensors().items()}, tmp,
                  metadata=metadata)
        os.replace(tmp, path)
        return path


class Navigator:
    """A deployable controller: ``act(observation)`` on the simulator's observations,
    ``act_scan(...)`` on a real sensor's scan. Build it with one of the class methods."""

    def __init__(self, native, description):
        self._native = native
        self.description = description

    @classmethod
    def hierarchy(cls, high, low):
        """EC-HRL or HRL: the high-level policy file ``high`` over the low level ``low``."""
        return cls(_native.NativeNavigator.hierarchy(os.fspath(high), os.fspath(low)),
                   f"{Path(high).name} over {Path(low).name}")

    @classmethod
    def low_level(cls, low, weights):
        """The low level alone under fixed skill weights (five numbers, clipped to [0, 0.2])."""
        w = [float(x) for x in weights]
        if len(w) != 5:
            raise ValueError(f"weights: expected 5 numbers, got {len(w)}")
        return cls(_native.NativeNavigator.low_level(os.fspath(low), w),
                   f"{Path(low).name} with weights {w}")

    @classmethod
    def baseline(cls, path):
        """A flat baseline policy file (LONG or GRING)."""
        return cls(_native.NativeNavigator.baseline(os.fspath(path)), Path(path).name)

    @classmethod
    def from_models(cls, models="models", method="ec-hrl", weights=(0.1,) * 5):
        """A learned method of ``nav-eval`` from a models folder (``ec-hrl``, ``ec-hrl-t``,
        ``hrl``, ``low-level`` with ``weights``, ``long``, ``gring``)."""
        if method not in METHOD_FILES:
            raise ValueError(f"method: {method!r} is not one of {sorted(METHOD_FILES)}")
        models = Path(models)
        path = models / METHOD_FILES[method]
        if method in ("ec-hrl", "ec-hrl-t", "hrl"):
            return cls.hierarchy(path, models / METHOD_FILES["low-level"])
        if method == "low-level":
            return cls.low_level(path, weights)
        return cls.baseline(path)

    @property
    def beams(self):
        """Beams of the scan the policies read."""
        return self._native.beams

    @property
    def weights(self):
        """The skill weights in force after the last action (``None`` for a baseline)."""
        w = self._native.weights
        return None if w is None else np.asarray(w, dtype=np.float32)

    def reset(self):
        """Forgets the run's state; call at the start of every run."""
        self._native.reset()

    @property
    def scans(self):
        """Scans the policies read: above 1 (policies that see motion, ``models/crowds``),
        ``act`` and ``act_scan`` need the ``odometry`` pose of every scan."""
        return self._native.scans

    def act(self, observation, odometry=None):
        """``(v, w)`` for an env observation dict (``scan``, ``state``, ``goal``) and, for
        policies that read earlier scans, the ``odometry`` pose ``(x, y, heading)`` of the
        scan; called every 0.2 s, the control period the policies were trained at."""
        scan = np.ascontiguousarray(observation["scan"], dtype=np.float32)
        state = [float(x) for x in observation["state"]]
        goal = [float(x) for x in observation["goal"]]
        pose = None if odometry is None else [float(x) for x in odometry]
        return np.asarray(self._native.act(scan, state, goal, pose), dtype=np.float32)

    def act_scan(self, ranges, angle_min, angle_increment, range_min, range_max, speed,
                 turn_rate, goal, odometry=None):
        """``(v, w)`` for a real sensor's scan, as a ``sensor_msgs/LaserScan`` carries it
        (any beam count, field of view and direction of rotation; NaN = no return, +inf =
        nothing in range, -inf = too close, finite values outside [range_min, range_max]
        invalid), the odometry's ``speed`` (m/s) and ``turn_rate`` (rad/s), and ``goal``
        ``(x, y)`` in the robot frame (m, x forward, y left). The scan is resampled to the
        policy's layout (``resample_scan``). Policies that read earlier scans also need the
        ``odometry`` pose ``(x, y, heading)`` of every scan (``scans`` above 1)."""
        g = [float(x) for x in goal]
        if len(g) != 2:
            raise ValueError(f"goal: expected (x, y) in the robot frame, got {len(g)} numbers")
        ranges = np.ascontiguousarray(ranges, dtype=np.float32)
        if ranges.ndim != 1:
            raise ValueError(f"ranges: expected one scan (1-D), got shape {ranges.shape}")
        action = self._native.act_scan(ranges, float(angle_min), float(angle_increment),
                                       float(range_min), float(range_max), float(speed),
                                       float(turn_rate), g,
                                       None if odometry is None else [float(x) for x in odometry])
        return np.asarray(action, dtype=np.float32)

    def resample_scan(self, ranges, angle_min, angle_increment, range_min, range_max):
        """The scan ``act_scan`` feeds the policy: ``beams`` ranges over the full turn from
        ``-pi``; directions the sensor does not see, and no returns, read as the trained
        LiDAR range."""
        ranges = np.ascontiguousarray(ranges, dtype=np.float32)
        if ranges.ndim != 1:
            raise ValueError(f"ranges: expected one scan (1-D), got shape {ranges.shape}")
        return self._native.resample_scan(ranges, float(angle_min), float(angle_increment),
                                          float(range_min), float(range_max))
