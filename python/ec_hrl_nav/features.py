"""The EC features (variation rate and entropy of environment structure, Eqs. 1-3) of
LaserScan-style scans held in numpy arrays."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from . import _native


def ec_features(ranges: npt.ArrayLike, angle_min: float, angle_increment: float,
                range_max: float, directions: int = 36,
                neighbourhood: int = 7) -> npt.NDArray[np.float32]:
    """The ``2 * directions`` EC features ``[v_0 .. v_{n-1}, h_0 .. h_{n-1}]`` of a scan.

    ``ranges`` is one scan (1-D, giving a 1-D result) or a batch of scans with one scan per
    row (2-D, giving one row of features per scan), in the ROS ``LaserScan`` layout: beam
    ``j`` at ``angle_min + j * angle_increment`` radians. Invalid returns (NaN, infinite,
    <= 0, above ``range_max``) count as ``range_max``. The output is float32 and always
    finite; impossible input raises ``ValueError`` naming the problem.
    """
    array = np.asarray(ranges)
    if array.dtype.kind not in "fiu":
        raise ValueError(f"ranges: expected numbers, got an array of dtype {array.dtype}")
    if array.ndim not in (1, 2):
        raise ValueError(f"ranges: expected a 1-D scan or a 2-D batch, got {array.ndim} dimensions")
    if array.shape[-1] == 0:
        raise ValueError("ranges: a scan needs at least one beam")
    for name, value in (("angle_min", angle_min), ("angle_increment", angle_increment),
                        ("range_max", range_max)):
        if not np.isfinite(value):
            raise ValueError(f"{name}: {value} is not finite")
    if not range_max > 0:
        raise ValueError(f"range_max: {range_max} must be positive")
    for name, value in (("directions", directions), ("neighbourhood", neighbourhood)):
        if isinstance(value, bool) or int(value) != value or value < 1:
            raise ValueError(f"{name}: {value} must be a positive integer")
    batch = np.ascontiguousarray(np.atleast_2d(array), dtype=np.float32)
    out = _native.ec_features_batch(batch, float(angle_min), float(angle_increment),
                                    float(range_max), int(directions), int(neighbourhood))
    return out[0] if array.ndim == 1 else out
