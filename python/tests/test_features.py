"""ec_features against the independent numpy reference of Eqs. 1-3 (scripts/ec_reference.py)."""

import importlib.util
import math

import numpy as np
import pytest

from conftest import ROOT
from ec_hrl_nav import ec_features

spec = importlib.util.spec_from_file_location("ec_reference", ROOT / "scripts" / "ec_reference.py")
reference = importlib.util.module_from_spec(spec)
spec.loader.exec_module(reference)


def close(got, expected):
    """The crate's promise: within 1e-5 relative or 1e-6 absolute of the float64 reference."""
    err = np.abs(got.astype(np.float64) - expected)
    return bool(np.all((err <= 1e-6) | (err <= 1e-5 * np.abs(expected))))


def scans(rng, beams, count, range_max, invalid):
    out = []
    for k in range(count):
        r = reference.room_scan(rng, beams, range_max)
        if invalid and k % 2:
            r = np.array([float(x) for x in reference.with_invalid_returns(rng, r, range_max)])
        out.append(r)
    return np.array(out, dtype=np.float32)


@pytest.mark.parametrize("beams,directions,neighbourhood", [(512, 36, 7), (360, 36, 7),
                                                            (90, 36, 5), (720, 24, 9)])
def test_full_turn_scans_match_the_reference(beams, directions, neighbourhood):
    rng = np.random.default_rng(beams)
    batch = scans(rng, beams, 24, 25.0, invalid=True)
    inc = float(np.float32(2 * math.pi) / np.float32(beams))
    got = ec_features(batch, 0.0, inc, 25.0, directions, neighbourhood)
    expected = reference.features(batch.astype(np.float64), directions, neighbourhood, 25.0, 0.0, inc)
    assert got.shape == (24, 2 * directions) and got.dtype == np.float32
    assert close(got, expected)
    # One scan gives one row, as a 1-D array.
    one = ec_features(batch[3], 0.0, inc, 25.0, directions, neighbourhood)
    assert one.shape == (2 * directions,)
    assert np.array_equal(one, got[3])


@pytest.mark.parametrize("clockwise", [False, True])
def test_partial_fields_of_view_match_the_reference(clockwise):
    rng = np.random.default_rng(17 + clockwise)
    beams, span = 270, 1.5 * math.pi
    sign = -1.0 if clockwise else 1.0
    inc = float(np.float32(span / (beams - 1))) * sign
    angle_min = float(np.float32(-0.5 * span)) * sign
    batch = scans(rng, beams, 10, 25.0, invalid=True)
    got = ec_features(batch, angle_min, inc, 25.0, 18, 7)
    expected = reference.features(batch.astype(np.float64), 18, 7, 25.0, angle_min, inc)
    assert close(got, expected)


def test_inputs_of_any_numeric_dtype_and_layout_are_accepted():
    rng = np.random.default_rng(3)
    batch = scans(rng, 512, 4, 25.0, invalid=False)
    inc = float(np.float32(2 * math.pi) / np.float32(512))
    a = ec_features(batch, 0.0, inc, 25.0)
    b = ec_features(np.asfortranarray(batch.astype(np.float64)), 0.0, inc, 25.0)
    c = ec_features(batch.tolist(), 0.0, inc, 25.0)
    assert np.array_equal(a, b) and np.array_equal(a, c)


def test_invalid_returns_never_give_nan():
    inc = 2 * math.pi / 512
    for bad in (np.nan, np.inf, -np.inf, 0.0, -3.0, 1e9):
        out = ec_features(np.full(512, bad), 0.0, inc, 25.0)
        assert np.isfinite(out).all()


@pytest.mark.parametrize("kwargs,message", [
    (dict(directions=0), "directions"),
    (dict(neighbourhood=6), "neighbourhood"),
    (dict(range_max=-1.0), "range_max"),
    (dict(range_max=float("nan")), "range_max"),
    (dict(angle_increment=0.0), "angle_increment"),
    (dict(directions=1000), "directions"),
    (dict(ranges=np.zeros((2, 3, 512))), "ranges"),
    (dict(ranges=np.zeros((4, 0))), "ranges"),
    (dict(ranges=np.array(["a"] * 512)), "ranges"),
])
def test_bad_input_raises_value_error_naming_the_problem(kwargs, message):
    args = dict(ranges=np.full(512, 3.0), angle_min=0.0, angle_increment=2 * math.pi / 512,
                range_max=25.0)
    args.update(kwargs)
    with pytest.raises(ValueError, match=message):
        ec_features(**args)
