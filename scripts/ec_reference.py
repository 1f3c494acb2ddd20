#!/usr/bin/env python3
"""Independent numpy reference of the EC features (variation rate and entropy of
environment structure), written straight from Eq. 1-3 of the EC-HRL paper.

Unlike the Rust crate it builds every point P_j = r_j (cos theta_j, sin theta_j) from the
beam's own angle and sums the vectors of Eq. 1 as written, in float64.

Usage:
  ec_reference.py generate OUT.csv      write golden scans and their features
  ec_reference.py features [--directions 36] [--neighbourhood 7] [--range-max 25]
                                        same stdin/stdout format as the crate's example
  ec_reference.py --bench [--beams 512] [--scans 20000]
                                        print one JSON line with ns per scan
"""

import argparse
import json
import math
import os
import sys
import time

import numpy as np


def sanitise(ranges, range_max):
    """Invalid returns (NaN, infinite, <= 0, > range_max) count as range_max."""
    ranges = np.asarray(ranges, dtype=np.float64)
    valid = np.isfinite(ranges) & (ranges > 0.0) & (ranges <= range_max)
    return np.where(valid, ranges, range_max)


def is_full_turn(beams, angle_increment):
    step = abs(float(angle_increment))
    return abs(beams * step - 2.0 * math.pi) <= 0.5 * step


def direction_beams(directions, beams):
    """Beam of direction d: round(d * B / n) mod B, halves rounded up."""
    d = np.arange(directions, dtype=np.int64)
    return ((2 * d * beams + directions) // (2 * directions)) % beams


def window_metrics(ranges, centres, neighbourhood, range_max, angle_min, angle_increment):
    """Variation rate and entropy at beams `centres` of every scan in `ranges` (S x B).

    Returns two arrays of shape (S, len(centres)).
    """
    r = sanitise(ranges, range_max)
    beams = r.shape[1]
    k = neighbourhood // 2
    offsets = np.arange(-k, k + 1)
    index = centres[:, None] + offsets[None, :]  # (C, 2k+1)
    if is_full_turn(beams, angle_increment):
        used = np.ones(index.shape, dtype=bool)
        index = index % beams
    else:
        used = (index >= 0) & (index < beams)
        index = np.clip(index, 0, beams - 1)
    # Only the beams of the neighbourhoods become points P_j = r_j (cos theta_j, sin theta_j).
    theta = angle_min + index.astype(np.float64) * angle_increment  # (C, 2k+1)
    wr = r[:, index]  # (S, C, 2k+1)
    wx = wr * np.cos(theta)[None]
    wy = wr * np.sin(theta)[None]
    count = used.sum(axis=1)  # (C,)
    cx, cy, cr = wx[:, :, k], wy[:, :, k], wr[:, :, k]
    # Eq. 1: sum over j in N_i, j != i of (P_i - P_j); the j = i term is zero anyway.
    sx = np.where(used, cx[:, :, None] - wx, 0.0).sum(axis=2)
    sy = np.where(used, cy[:, :, None] - wy, 0.0).sum(axis=2)
    variation = np.hypot(sx, sy) / (count[None, :] * cr)
    # Eq. 2-3.
    total = np.where(used, wr, 0.0).sum(axis=2, keepdims=True)
    p = np.where(used, wr / total, 1.0)
    entropy = -(p * np.log2(p)).sum(axis=2)
    return variation, entropy


def features(ranges, directions, neighbourhood, range_max, angle_min=0.0, angle_increment=None):
    """The 2n features [v_0 .. v_{n-1}, h_0 .. h_{n-1}] of every scan (S x B) -> (S x 2n)."""
    ranges = np.atleast_2d(ranges)
    beams = ranges.shape[1]
    if angle_increment is None:
        angle_increment = float(np.float32(2.0 * math.pi) / np.float32(beams))
    centres = direction_beams(directions, beams)
    v, h = window_metrics(ranges, centres, neighbourhood, range_max, angle_min, angle_increment)
    return np.concatenate([v, h], axis=1)


def f32(x):
    """A float64 holding exactly the float32 nearest x (what the Rust crate reads)."""
    return float(np.float32(x))


def room_scan(rng, beams, range_max):
    """A scan of a random polygonal room with a few round obstacles, by ray casting."""
    theta = np.arange(beams) * (2.0 * math.pi / beams)
    d = np.stack([np.cos(theta), np.sin(theta)], axis=1)
    best = np.full(beams, np.inf)
    corners = rng.integers(3, 9)
    angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, corners))
    radii = rng.uniform(1.0, range_max * 0.8, corners)
    poly = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    for a, b in zip(poly, np.roll(poly, -1, axis=0)):
        e = b - a
        den = d[:, 0] * e[1] - d[:, 1] * e[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (a[0] * e[1] - a[1] * e[0]) / den
            s = (a[0] * d[:, 1] - a[1] * d[:, 0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        best = np.where(hit & (t < best), t, best)
    for _ in range(rng.integers(0, 5)):
        c = rng.uniform(-3.0, 3.0, 2)
        rad = rng.uniform(0.1, 0.6)
        if np.hypot(*c) <= rad + 0.05:
            continue
        b = d @ c
        disc = b * b - (c @ c - rad * rad)
        t = b - np.sqrt(np.maximum(disc, 0.0))
        hit = (disc >= 0) & (t > 0)
        best = np.where(hit & (t < best), t, best)
    best = np.where(np.isfinite(best), best, np.inf)
    noise = rng.normal(0.0, 0.01, beams)
    return np.where(np.isfinite(best), np.maximum(best + noise, 0.02), np.inf)


def with_invalid_returns(rng, ranges, range_max):
    out = ranges.astype(object)
    picks = rng.choice(len(ranges), size=max(1, len(ranges) // 20), replace=False)
    for j in picks:
        out[j] = rng.choice(["nan", "inf", "-inf", "0", "-1.5", f"{range_max * 1.5:.4f}"])
    return out


def fmt_range(value):
    if isinstance(value, str):
        return value
    if not np.isfinite(value):
        return "inf"
    return f"{value:.4f}"


def parse_range(text):
    return f32(float(text))


def generate(path):
    """Golden cases: one line per scan.

    directions,neighbourhood,range_max,angle_min,angle_increment,beams,r_0..r_{B-1},
    f_0..f_{2n-1}. Ranges are written with four decimals (or nan/inf/...); the reference
    reads them back as float32, exactly as the Rust test does, so both see the same input.
    """
    rng = np.random.default_rng(20260101)
    lines = ["# ec-metrics golden cases, written by scripts/ec_reference.py generate"]
    lines.append(
        "# directions,neighbourhood,range_max,angle_min,angle_increment,beams,"
        "ranges...,variation_rates...,entropies..."
    )
    cases = []
    for beams, directions, neighbourhood, count in [
        (512, 36, 7, 160),
        (360, 36, 7, 60),
        (90, 36, 5, 20),
        (720, 24, 9, 20),
        (64, 64, 7, 10),
        (21, 21, 21, 5),
    ]:
        for index in range(count):
            range_max = [25.0, 10.0, 30.0][index % 3]
            ranges = np.minimum(room_scan(rng, beams, range_max), np.inf)
            fields = [fmt_range(x) for x in ranges]
            if index % 4 == 1:
                fields = [fmt_range(x) for x in with_invalid_returns(rng, ranges, range_max)]
            inc = f32(np.float32(2.0 * math.pi) / np.float32(beams))
            cases.append((directions, neighbourhood, range_max, 0.0, inc, fields))
    # Partial fields of view (windows cut at the ends), one counter-clockwise and one
    # clockwise, with angle_min not zero.
    for index in range(30):
        beams = [270, 181, 100][index % 3]
        span = [1.5 * math.pi, math.pi, 0.5 * math.pi][index % 3]
        inc = f32(span / (beams - 1)) * (1 if index % 2 == 0 else -1)
        angle_min = f32(-0.5 * span) * (1 if index % 2 == 0 else -1)
        range_max = 25.0
        ranges = room_scan(rng, beams, range_max)
        fields = [fmt_range(x) for x in with_invalid_returns(rng, ranges, range_max)]
        cases.append((18, [7, 5, 11][index % 3], range_max, angle_min, inc, fields))
    for directions, neighbourhood, range_max, angle_min, inc, fields in cases:
        ranges = np.array([[parse_range(x) for x in fields]])
        out = features(ranges, directions, neighbourhood, range_max, angle_min, inc)[0]
        head = [str(directions), str(neighbourhood), repr(range_max), repr(angle_min),
                repr(inc), str(len(fields))]
        lines.append(",".join(head + fields + [f"{x:.9g}" for x in out]))
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(path + ".tmp", path)
    print(f"wrote {len(cases)} cases to {path}", file=sys.stderr)


def features_cli(args):
    for number, line in enumerate(sys.stdin, start=1):
        try:
            ranges = np.array([[f32(float(x)) for x in line.strip().split(",")]])
        except ValueError as error:
            sys.exit(f"line {number}: {error}")
        out = features(ranges, args.directions, args.neighbourhood, args.range_max)[0]
        print(",".join(f"{np.float32(x)}" for x in out))


def bench(args):
    rng = np.random.default_rng(7)
    beams = args.beams
    ranges = rng.uniform(0.1, 25.0, size=(args.scans, beams)).astype(np.float32)
    ranges[rng.random(ranges.shape) < 0.05] = np.inf
    ranges = ranges.astype(np.float64)

    def timed(fn, repeats):
        best = math.inf
        for _ in range(repeats):
            start = time.perf_counter_ns()
            fn()
            best = min(best, time.perf_counter_ns() - start)
        return best

    batch = timed(lambda: features(ranges, 36, 7, 25.0), 5) / args.scans
    singles = ranges[: args.single]

    def one_by_one():
        for scan in singles:
            features(scan[None, :], 36, 7, 25.0)

    single = timed(one_by_one, 5) / len(singles)
    print(json.dumps({
        "tool": "numpy",
        "numpy": np.__version__,
        "beams": beams,
        "directions": 36,
        "neighbourhood": 7,
        "batch_scans": args.scans,
        "batch_ns_per_scan": round(batch, 1),
        "single_scans": len(singles),
        "single_ns_per_scan": round(single, 1),
    }))


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--bench", action="store_true", help="time the reference, print JSON")
    parser.add_argument("--beams", type=int, default=512)
    parser.add_argument("--scans", type=int, default=20000, help="scans in the batch timing")
    parser.add_argument("--single", type=int, default=2000, help="scans in the per-scan timing")
    parser.add_argument("--directions", type=int, default=36)
    parser.add_argument("--neighbourhood", type=int, default=7)
    parser.add_argument("--range-max", type=float, default=25.0)
    parser.add_argument("command", nargs="*", help="generate OUT.csv | features")
    args = parser.parse_args()
    if args.bench:
        bench(args)
    elif args.command[:1] == ["generate"] and len(args.command) == 2:
        generate(args.command[1])
    elif args.command == ["features"]:
        features_cli(args)
    else:
        parser.error("give --bench, 'generate OUT.csv' or 'features'")


if __name__ == "__main__":
    main()
