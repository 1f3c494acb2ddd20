"""A policy's deterministic forward pass in numpy alone, from the safetensors file that
``Policy.export_safetensors`` writes: what a robot without the native package (or a
framework of its own) needs to run a shipped policy.

The network, as the ``sac`` crate builds it: the encoded observation splits into the
layout's segments; a ``sectors`` segment is pooled (min or mean over equal sectors), a
``conv1d`` one goes through its convolutions (ReLU after each, flattened channel by channel);
every segment's dense layers follow, each with a ReLU; the segments' outputs are
concatenated into a trunk of dense layers with ReLUs between them; the first half of the
output is the Gaussian mean, whose ``tanh`` is scaled to the action bounds.
"""

from __future__ import annotations

import json
import re
from typing import TYPE_CHECKING, Any, Dict, List, Tuple

import numpy as np
import numpy.typing as npt

if TYPE_CHECKING:
    from .shipped import PathLike

_PARAM = re.compile(r"^net\.(?:encoders\.(\d+)\.(convs|dense)|(trunk))\.(\d+)\.(weight|bias)$")

_F64 = npt.NDArray[np.float64]
_Layer = Dict[str, _F64]  # "weight" and "bias"


def _load(path: PathLike) -> Tuple[Dict[str, npt.NDArray[Any]], Dict[str, str]]:
    from safetensors import safe_open
    from safetensors.numpy import load_file

    tensors = load_file(str(path))
    with safe_open(str(path), framework="numpy") as f:
        metadata = f.metadata() or {}
    if metadata.get("format") != "ec-hrl-nav-policy-1":
        raise ValueError(f"{path}: not a policy exported by ec_hrl_nav (metadata 'format' is "
                         f"{metadata.get('format')!r})")
    return tensors, metadata


class NumpyPolicy:
    """The forward pass of an exported policy; ``act`` takes encoded observations."""

    def __init__(self, path: PathLike) -> None:
        tensors, metadata = _load(path)
        self.path = path
        self.stage = metadata["stage"]
        self.layout: Dict[str, Any] = json.loads(metadata["layout"])
        self.card: Dict[str, Any] = json.loads(metadata["card"])
        self.action_low = np.asarray(json.loads(metadata["action_low"]), dtype=np.float64)
        self.action_high = np.asarray(json.loads(metadata["action_high"]), dtype=np.float64)
        segments = self.layout["segments"]
        self.encoders: List[Dict[str, List[_Layer]]] = [{"convs": [], "dense": []}
                                                        for _ in segments]
        trunk: List[_Layer] = []
        groups: Dict[Tuple[Any, ...], Dict[int, _Layer]] = {}
        for name, value in tensors.items():
            m = _PARAM.match(name)
            if m is None:
                raise ValueError(f"{path}: unexpected tensor {name!r}")
            segment, kind, is_trunk, index, part = m.groups()
            key: Tuple[Any, ...] = ("trunk",) if is_trunk else (int(segment), kind)
            groups.setdefault(key, {}).setdefault(int(index), {})[part] = value.astype(np.float64)
        for key, layers in groups.items():
            ordered = [layers[i] for i in sorted(layers)]
            if key == ("trunk",):
                trunk = ordered
            else:
                segment, kind = key
                if segment >= len(segments):
                    raise ValueError(f"{path}: encoder {segment} but only {len(segments)} segments")
                self.encoders[segment][kind] = ordered
        if not trunk:
            raise ValueError(f"{path}: no trunk layers")
        self.trunk = trunk
        self.observation_len: int = sum(s["len"] for s in segments)
        self.action_dim = len(self.action_low)

    def _stored(self, obs: _F64) -> List[_F64]:
        """The fixed part of each segment's encoder: sector pooling."""
        parts, start = [], 0
        for s in self.layout["segments"]:
            values = obs[:, start:start + s["len"]]
            start += s["len"]
            enc = s["encoder"]
            if enc["kind"] == "sectors":
                n, length = enc["sectors"], s["len"]
                reduce = np.min if enc["pool"] == "min" else np.mean
                values = np.stack([reduce(values[:, i * length // n:(i + 1) * length // n], axis=1)
                                   for i in range(n)], axis=1)
            parts.append(values)
        return parts

    @staticmethod
    def _conv(x: _F64, layer: _Layer, stride: int) -> _F64:
        weight, bias = layer["weight"], layer["bias"]  # [out, in, kernel], [out]
        kernel = weight.shape[2]
        steps = (x.shape[2] - kernel) // stride + 1
        index = np.arange(steps)[:, None] * stride + np.arange(kernel)[None, :]
        windows = x[:, :, index]  # [batch, in, steps, kernel]
        y: _F64 = np.einsum("bcsk,ock->bos", windows, weight) + bias[None, :, None]
        return np.maximum(y, 0.0)

    def _encode(self, segment: int, x: _F64) -> _F64:
        enc = self.encoders[segment]
        spec = self.layout["segments"][segment]["encoder"]
        if enc["convs"]:
            y = x[:, None, :]
            for layer, conv in zip(enc["convs"], spec["layers"]):
                y = self._conv(y, layer, conv["stride"])
            x = y.reshape(y.shape[0], -1)
        for layer in enc["dense"]:
            x = np.maximum(x @ layer["weight"][0] + layer["bias"][0], 0.0)
        return x

    def act(self, observation: npt.ArrayLike) -> npt.NDArray[np.float32]:
        """Deterministic actions ``tanh(mean)``, scaled to the bounds, for one encoded
        observation (1-D) or a batch (2-D)."""
        obs: npt.NDArray[Any] = np.asarray(observation, dtype=np.float32)
        single = obs.ndim == 1
        obs = np.atleast_2d(obs).astype(np.float64)
        if obs.ndim != 2 or obs.shape[1] != self.observation_len:
            raise ValueError(f"observation: expected (..., {self.observation_len}) values, "
                             f"got shape {np.shape(observation)}")
        if not np.isfinite(obs).all():
            raise ValueError("observation: holds a non-finite value")
        parts = [self._encode(i, x) for i, x in enumerate(self._stored(obs))]
        x = np.concatenate(parts, axis=1)
        for k, layer in enumerate(self.trunk):
            x = x @ layer["weight"][0] + layer["bias"][0]
            if k + 1 < len(self.trunk):
                x = np.maximum(x, 0.0)
        squashed = np.tanh(x[:, :self.action_dim])
        low, high = self.action_low, self.action_high
        actions: npt.NDArray[np.float32] = (
            low + (np.clip(squashed, -1.0, 1.0) + 1.0) * 0.5 * (high - low)).astype(np.float32)
        return actions[0] if single else actions
