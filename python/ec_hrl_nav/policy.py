"""The shipped policies: a ``.policy`` file with its model card (``Policy``), and the
deployable controllers built from them (``Navigator``: the EC-HRL / HRL hierarchy, the low
level under fixed weights, or a flat baseline, reactive or planning on a memory of its
scans), which also act on a real sensor's scan."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any, Dict, List, Mapping, Optional, Sequence, overload

import numpy as np
import numpy.typing as npt

from . import _native, shipped
from .shipped import PathLike

METHOD_FILES = {
    "ec-hrl": "ec_hrl.policy",
    "ec-hrl-t": "ec_hrl_t.policy",
    "hrl": "hrl.policy",
    "low-level": "low_level.policy",
    "long": "long.policy",
    "gring": "gring.policy",
}
"""The policy file of each learned method inside a models folder (as ``nav-eval`` reads it)."""

FloatArray = npt.NDArray[np.float32]
"""A float32 numpy array."""


@overload
def _numbers(argument: str, values: None, count: int) -> None: ...


@overload
def _numbers(argument: str, values: Sequence[float], count: int) -> List[float]: ...


def _numbers(argument: str, values: Optional[Sequence[float]], count: int) -> Optional[List[float]]:
    """``values`` as ``count`` finite floats (``None`` stays ``None``); else a ValueError
    naming ``argument``."""
    if values is None:
        return None
    out = [float(x) for x in values]
    if len(out) != count:
        raise ValueError(f"{argument}: expected {count} numbers, got {len(out)}")
    for x in out:
        if not math.isfinite(x):
            raise ValueError(f"{argument}: {x} is not finite")
    return out


def _weights(weights: Sequence[float]) -> List[float]:
    """Five skill weights (finite; the native side clips them to [0, 0.2])."""
    out = _numbers("weights", weights, 5)
    assert out is not None
    return out


def _scan(argument: str, ranges: Any) -> FloatArray:
    """One scan as a contiguous 1-D float32 array of at least 2 beams."""
    array = np.ascontiguousarray(ranges, dtype=np.float32)
    if array.ndim != 1:
        raise ValueError(f"{argument}: expected one scan (1-D), got shape {array.shape}")
    if array.shape[0] < 2:
        raise ValueError(f"{argument}: a scan needs at least 2 beams, got {array.shape[0]}")
    return array


class Policy:
    """One policy file and its model card: deterministic actions on encoded observations,
    and its weights for export (``export_safetensors``, read back by ``NumpyPolicy``)."""

    def __init__(self, path: PathLike) -> None:
        self.path = Path(os.fspath(path))
        if not self.path.is_file():
            raise FileNotFoundError(f"path: no policy file at {self.path.absolute()} (shipped "
                                    "policies: Policy.shipped(name, models))")
        self._native = _native.NativePolicy(os.fspath(self.path))
        self.card: Dict[str, Any] = json.loads(self._native.card_json)
        self.layout: Dict[str, Any] = json.loads(self._native.layout_json)
        low, high = self._native.bounds
        self.action_low: FloatArray = np.asarray(low, dtype=np.float32)
        self.action_high: FloatArray = np.asarray(high, dtype=np.float32)

    @classmethod
    def shipped(cls, name: str, models: PathLike = shipped.DEFAULT_SET) -> "Policy":
        """The shipped policy ``name`` (``low_level``, ``ec_hrl``, ``hrl``, ``ec_hrl_t``,
        ``long``, ``gring``: the file's stem) of the model set ``models``."""
        folder = shipped.models(models)
        path = folder / f"{name}.policy"
        if not path.is_file():
            names = sorted(p.stem for p in folder.glob("*.policy"))
            raise FileNotFoundError(f"name: no policy {name!r} in {folder} (looked at {path}); "
                                    f"there: {', '.join(names)}")
        return cls(path)

    @property
    def stage(self) -> str:
        """The training stage: ``low_level``, ``ec_hrl``, ``ec_hrl_t``, ``hrl``, ``long`` or
        ``gring``."""
        return str(self._native.stage)

    @property
    def observation_len(self) -> int:
        """Length of an encoded observation."""
        return int(self._native.observation_len)

    def act(self, observation: npt.ArrayLike) -> FloatArray:
        """Deterministic actions for encoded observations: one (1-D) or a batch (2-D). A
        high level's actions are its skill weights, or, where its card has
        ``prior_weights``, the amounts (``action - 0.1``) by which it moves those weights
        (``Navigator`` applies them)."""
        obs = np.asarray(observation, dtype=np.float32)
        if obs.ndim not in (1, 2) or obs.shape[-1] != self.observation_len:
            raise ValueError(f"observation: expected (..., {self.observation_len}) values, "
                             f"got shape {obs.shape}")
        actions: FloatArray = self._native.act(np.ascontiguousarray(np.atleast_2d(obs)))
        return actions[0] if obs.ndim == 1 else actions

    def encode(self, observation: Mapping[str, Any],
               weights: Optional[Sequence[float]] = None) -> FloatArray:
        """The encoded observation of a hierarchy level for an env observation dict (its
        ``scan``, ``state`` and ``goal``); the low level also needs ``weights`` (or takes
        the dict's own ``weights``)."""
        if weights is None and self.card["stage"] == "low_level":
            weights = observation.get("weights")
        scan = np.ascontiguousarray(observation["scan"], dtype=np.float32)
        state = _numbers("state", observation["state"], 2)
        goal = _numbers("goal", observation["goal"], 2)
        encoded: FloatArray = self._native.encode(scan, state, goal,
                                                  _numbers("weights", weights, 5))
        return encoded

    def tensors(self) -> Dict[str, FloatArray]:
        """The actor's parameters by module path, as float32 arrays of their shapes."""
        return {name: values.reshape(shape) for name, shape, values in self._native.tensors()}

    def export_safetensors(self, path: PathLike) -> Path:
        """Writes the actor's weights and what a forward pass needs (layout, action bounds,
        stage, model card) to a safetensors file, atomically."""
        from safetensors.numpy import save_file

        target = Path(os.fspath(path))
        metadata = {
            "format": "ec-hrl-nav-policy-1",
            "stage": self.stage,
            "layout": json.dumps(self.layout),
            "action_low": json.dumps([float(x) for x in self.action_low]),
            "action_high": json.dumps([float(x) for x in self.action_high]),
            "card": json.dumps(self.card),
        }
        tmp = target.with_name(target.name + ".tmp")
        save_file({k: np.ascontiguousarray(v) for k, v in self.tensors().items()}, tmp,
                  metadata=metadata)
        os.replace(tmp, target)
        return target


class Navigator:
    """A deployable controller: ``act(observation)`` on the simulator's observations,
    ``act_scan(...)`` on a real sensor's scan. Build it with one of the class methods;
    ``reset()`` at the start of every run."""

    def __init__(self, native: Any, description: str) -> None:
        self._native = native
        self.description = description

    @classmethod
    def hierarchy(cls, high: PathLike, low: PathLike) -> "Navigator":
        """EC-HRL or HRL: the high-level policy file ``high`` over the low level ``low``."""
        return cls(_native.NativeNavigator.hierarchy(os.fspath(high), os.fspath(low)),
                   f"{Path(os.fspath(high)).name} over {Path(os.fspath(low)).name}")

    @classmethod
    def low_level(cls, low: PathLike, weights: Sequence[float]) -> "Navigator":
        """The low level alone under fixed skill weights (five numbers, clipped to [0, 0.2])."""
        w = _weights(weights)
        return cls(_native.NativeNavigator.low_level(os.fspath(low), w),
                   f"{Path(os.fspath(low)).name} with weights {w}")

    @classmethod
    def baseline(cls, path: PathLike) -> "Navigator":
        """A flat baseline policy file (LONG or GRING)."""
        return cls(_native.NativeNavigator.baseline(os.fspath(path)), Path(os.fspath(path)).name)

    @classmethod
    def from_models(cls, method: str = "ec-hrl", models: PathLike = shipped.DEFAULT_SET,
                    weights: Sequence[float] = (0.1,) * 5, memory: bool = False,
                    shield: bool = False) -> "Navigator":
        """A learned method of ``nav-eval``, set up as ``nav-eval`` sets it up by default:
        ``method`` is ``ec-hrl``, ``ec-hrl-t``, ``hrl``, ``low-level`` (under the fixed
        ``weights``), ``long`` or ``gring``; ``models`` a shipped set's name
        (:func:`ec_hrl_nav.shipped.model_sets`) or a models folder. ``memory=True`` plans
        routes on a memory of the scans it is given, placed at their odometry poses (the
        ``*-memory`` methods: no map; every action then needs ``odometry``).
        ``shield=True`` passes every command through the safety filter against the walkers
        of the scan (``nav-eval --config configs/eval/crowd-shield.toml``; every action then
        needs ``odometry``)."""
        if method not in METHOD_FILES:
            raise ValueError(f"method: {method!r} is not one of {sorted(METHOD_FILES)}")
        folder = shipped.models(models)
        name = f"{method}-memory" if memory else method
        native = _native.NativeNavigator.method(name, os.fspath(folder), _weights(weights),
                                                shield)
        return cls(native, f"{name}{' with the safety filter' if shield else ''} from {folder}")

    @property
    def beams(self) -> int:
        """Beams of the scan the policies read."""
        return int(self._native.beams)

    @property
    def weights(self) -> Optional[FloatArray]:
        """The skill weights in force after the last action (``None`` for a baseline)."""
        w = self._native.weights
        return None if w is None else np.asarray(w, dtype=np.float32)

    def reset(self) -> None:
        """Forgets the run's state (scan history, scan memory); call at the start of every
        run."""
        self._native.reset()

    @property
    def scans(self) -> int:
        """Scans the policies read: above 1 for policies that see motion (``crowds``)."""
        return int(self._native.scans)

    @property
    def needs_odometry(self) -> bool:
        """Whether ``act`` and ``act_scan`` need the ``odometry`` pose of every scan
        (policies that read more than one scan, and the scan memory)."""
        return bool(self._native.needs_odometry)

    def act(self, observation: Mapping[str, Any],
            odometry: Optional[Sequence[float]] = None) -> FloatArray:
        """``(v, w)`` for an env observation dict (``scan``, ``state``, ``goal``) and, where
        ``needs_odometry``, the odometry pose ``(x, y, heading)`` of the scan; called every
        0.2 s, the control period the policies were trained at."""
        scan = _scan("scan", observation["scan"])
        state = _numbers("state", observation["state"], 2)
        goal = _numbers("goal", observation["goal"], 2)
        action = self._native.act(scan, state, goal, _numbers("odometry", odometry, 3))
        return np.asarray(action, dtype=np.float32)

    def act_scan(self, ranges: npt.ArrayLike, angle_min: float, angle_increment: float,
                 range_min: float, range_max: float, speed: float, turn_rate: float,
                 goal: Sequence[float], odometry: Optional[Sequence[float]] = None) -> FloatArray:
        """``(v, w)`` for a real sensor's scan, as a ``sensor_msgs/LaserScan`` carries it
        (any beam count from 2, field of view and direction of rotation; NaN = no return,
        +inf = nothing in range, -inf = too close, finite values outside [range_min,
        range_max] invalid), the odometry's ``speed`` (m/s) and ``turn_rate`` (rad/s), and
        ``goal`` ``(x, y)`` in the robot frame (m, x forward, y left). The scan is resampled
        to the policy's layout (``resample_scan``). Where ``needs_odometry``, also the
        ``odometry`` pose ``(x, y, heading)`` of every scan."""
        g = _numbers("goal", goal, 2)
        action = self._native.act_scan(_scan("ranges", ranges), float(angle_min),
                                       float(angle_increment), float(range_min),
                                       float(range_max), float(speed), float(turn_rate), g,
                                       _numbers("odometry", odometry, 3))
        return np.asarray(action, dtype=np.float32)

    def resample_scan(self, ranges: npt.ArrayLike, angle_min: float, angle_increment: float,
                      range_min: float, range_max: float) -> FloatArray:
        """The scan ``act_scan`` feeds the policy: ``beams`` ranges over the full turn from
        ``-pi``; directions the sensor does not see, and no returns, read as the trained
        LiDAR range."""
        out: FloatArray = self._native.resample_scan(_scan("ranges", ranges), float(angle_min),
                                                     float(angle_increment), float(range_min),
                                                     float(range_max))
        return out

