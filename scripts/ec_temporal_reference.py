#!/usr/bin/env python3
"""Independent numpy reference of the temporal EC features of two consecutive scans (the
motion rate and the moving share of each direction, with the robot's own motion taken
out), written straight from the definitions in crates/ec-metrics/README.md, in float64.

Unlike the Rust crate it moves all previous points at once, picks each point's beam from
the formula and checks that it is the nearest beam by angle, fills the z-buffer with
numpy's unbuffered minimum, and takes every beam's interval of current ranges from one
array of neighbour indices.

Usage:
  ec_temporal_reference.py generate OUT.csv
      write golden scan pairs of simulated scenes and their temporal features

A golden line is
  name,directions,neighbourhood,max_speed,moving_threshold,range_max,angle_min,
  angle_increment,dx,dy,dtheta,dt,beams,previous r_0..r_{B-1},current r_0..r_{B-1},
  m_0..m_{n-1},s_0..s_{n-1}
with every setting written as the float32 the crate reads and ranges with four decimals
(or nan/inf/...), read back as float32 here as in the Rust test.
"""

import argparse
import math
import os
import sys

import numpy as np

# Shared with the spatial reference: the invalid-return rule, the full-turn rule, the beam
# of each direction, float32 rounding and the range format.
from ec_reference import direction_beams, f32, fmt_range, is_full_turn, sanitise

# Cases whose numbers sit this close to a decision of the definition (a range change at
# the moving threshold, a point half-way between two beams) are drawn again, so that the
# crate's float32 arithmetic and this float64 one take the same decisions.
THRESHOLD_MARGIN = 1e-4  # metres
BEAM_MARGIN = 1e-6  # beams


def valid_returns(ranges, range_max):
    ranges = np.asarray(ranges, dtype=np.float64)
    return np.isfinite(ranges) & (ranges > 0.0) & (ranges <= range_max)


def beam_positions(phi, beams, angle_min, angle_increment):
    """y = ((phi - angle_min) / angle_increment + 1/2) mod T, T = 2 pi / |angle_increment|.

    The point lands on beam floor(y): on a full turn B counts as beam 0, on a partial
    field of view y >= B lands nowhere. Returns (y, beam, lands).
    """
    turn = 2.0 * math.pi / abs(angle_increment)
    y = np.mod((phi - angle_min) / angle_increment + 0.5, turn)
    beam = np.floor(y).astype(np.int64)
    if is_full_turn(beams, angle_increment):
        lands = np.ones(beam.shape, dtype=bool)
        beam = beam % beams
    else:
        lands = beam < beams
        beam = np.where(lands, beam, 0)
    return y, beam, lands


def check_nearest(phi, beam, lands, beams, angle_min, angle_increment):
    """Every point that lands is on the nearest beam by angle, within half a beam."""
    theta = angle_min + np.arange(beams) * angle_increment
    gap = np.abs(np.angle(np.exp(1j * (phi[:, None] - theta[None, :]))))  # (points, B)
    nearest = np.argmin(gap, axis=1)
    half = 0.5 * abs(angle_increment) * (1.0 + 1e-9)
    own = gap[np.arange(len(phi)), beam]
    assert np.all(~lands | (own <= half)), "a point landed more than half a beam away"
    assert np.all(~lands | (own <= gap[np.arange(len(phi)), nearest] + 1e-12))


def predicted_ranges(previous, range_max, angle_min, angle_increment, dx, dy, dtheta):
    """The z-buffer r^ of the previous scan moved into the current frame.

    The current pose in the previous frame is (dx, dy, dtheta): a previous point P moves
    to Q = R(-dtheta) (P - (dx, dy)). An invalid previous return is a point at infinity,
    of direction theta_j - dtheta. Each beam keeps min(||Q||, range_max) of the nearest
    point that lands on it; inf where none does. Also returns the beam positions y of the
    points that landed (for the margin check).
    """
    beams = len(previous)
    theta = angle_min + np.arange(beams) * angle_increment
    r = np.asarray(previous, dtype=np.float64)
    valid = valid_returns(r, range_max)
    px = np.where(valid, r, 0.0) * np.cos(theta) - dx
    py = np.where(valid, r, 0.0) * np.sin(theta) - dy
    c, s = math.cos(dtheta), math.sin(dtheta)
    qx, qy = c * px + s * py, -s * px + c * py
    phi = np.where(valid, np.arctan2(qy, qx), theta - dtheta)
    rho = np.where(valid, np.hypot(qx, qy), np.inf)
    y, beam, lands = beam_positions(phi, beams, angle_min, angle_increment)
    check_nearest(phi, beam, lands, beams, angle_min, angle_increment)
    zbuffer = np.full(beams, np.inf)
    np.minimum.at(zbuffer, beam[lands], np.minimum(rho[lands], range_max))
    return zbuffer, y[lands]


def neighbourhoods(centres, beams, neighbourhood, full_turn):
    """Indices (C x |N|) of the `neighbourhood` beams around each centre and whether each
    is in the scan (wrapped on a full turn, cut at the ends of a partial one)."""
    k = neighbourhood // 2
    index = centres[:, None] + np.arange(-k, k + 1)[None, :]
    if full_turn:
        return index % beams, np.ones(index.shape, dtype=bool)
    used = (index >= 0) & (index < beams)
    return np.clip(index, 0, beams - 1), used


def temporal(case):
    """The 2n temporal features [m_0 .. m_{n-1}, s_0 .. s_{n-1}] of one case, and the
    smallest distance of the case's numbers from a decision (threshold, beam border)."""
    beams = len(case["current"])
    zbuffer, y = predicted_ranges(
        case["previous"], case["range_max"], case["angle_min"], case["angle_increment"],
        case["dx"], case["dy"], case["dtheta"])
    full_turn = is_full_turn(beams, case["angle_increment"])
    # The interval of the current ranges of each beam and its two neighbours.
    current = sanitise(case["current"], case["range_max"])
    index, used = neighbourhoods(np.arange(beams), beams, 3, full_turn)
    low = np.where(used, current[index], np.inf).min(axis=1)
    high = np.where(used, current[index], -np.inf).max(axis=1)
    predicted = np.isfinite(zbuffer)
    r_hat = np.where(predicted, zbuffer, 0.0)
    change = np.where(predicted, np.maximum.reduce([low - r_hat, r_hat - high, 0.0 * r_hat]), 0.0)
    speed = np.minimum(change / case["dt"], case["max_speed"])
    moving = change > case["moving_threshold"]
    centres = direction_beams(case["directions"], beams)
    index, used = neighbourhoods(centres, beams, case["neighbourhood"], full_turn)
    count = used.sum(axis=1)
    motion_rate = np.where(used, speed[index], 0.0).sum(axis=1) / count
    moving_share = np.where(used, moving[index], False).sum(axis=1) / count
    in_window = np.zeros(beams, dtype=bool)
    in_window[index[used]] = True
    near = in_window & predicted
    threshold_margin = np.min(np.abs(change[near] - case["moving_threshold"]), initial=np.inf)
    beam_margin = np.min(np.abs(y - np.round(y)), initial=np.inf)
    return np.concatenate([motion_rate, moving_share]), threshold_margin, beam_margin


# Scenes: walls as segments and discs (pillars and pedestrians) in the world frame.

def cast(pose, angles, segments, discs, range_max):
    """Ranges from pose (x, y, heading) along beam angles (robot frame); inf for no hit."""
    x, y, heading = pose
    d = np.stack([np.cos(heading + angles), np.sin(heading + angles)], axis=1)
    best = np.full(len(angles), np.inf)
    for a, b in segments:
        a, e = np.asarray(a, dtype=np.float64) - (x, y), np.asarray(b, dtype=np.float64) - a
        den = d[:, 0] * e[1] - d[:, 1] * e[0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (a[0] * e[1] - a[1] * e[0]) / den
            s = (a[0] * d[:, 1] - a[1] * d[:, 0]) / den
        hit = (np.abs(den) > 1e-12) & (t > 0) & (s >= 0) & (s <= 1)
        best = np.where(hit & (t < best), t, best)
    for cx, cy, radius in discs:
        c = np.array([cx - x, cy - y])
        b = d @ c
        disc = b * b - (c @ c - radius * radius)
        t = b - np.sqrt(np.maximum(disc, 0.0))
        hit = (disc >= 0) & (t > 0)
        best = np.where(hit & (t < best), t, best)
    return np.where(best <= range_max, best, np.inf)


def polygon_room(rng, range_max):
    """A star-shaped room around the origin whose walls stay at least 1 m from it."""
    while True:
        corners = rng.integers(5, 9)
        angles = np.sort(rng.uniform(0.0, 2.0 * math.pi, corners))
        gaps = np.diff(np.concatenate([angles, [angles[0] + 2.0 * math.pi]]))
        if gaps.max() < 2.0 * math.pi / 3.0:
            break
    radii = rng.uniform(2.0, min(12.0, 0.8 * range_max), corners)
    poly = np.stack([radii * np.cos(angles), radii * np.sin(angles)], axis=1)
    return list(zip(poly, np.roll(poly, -1, axis=0)))


def moved_pose(pose, dx, dy, dtheta):
    """The pose after moving (dx, dy, dtheta) in the frame of `pose`."""
    x, y, heading = pose
    c, s = math.cos(heading), math.sin(heading)
    return (x + c * dx - s * dy, y + s * dx + c * dy, heading + dtheta)


def pedestrians(rng, count):
    """Discs (x, y, radius, vx, vy) 1.2 to 4 m from the origin, walking at 0.5 to 1.5 m/s."""
    people = []
    for _ in range(count):
        distance, bearing = rng.uniform(1.2, 4.0), rng.uniform(0.0, 2.0 * math.pi)
        speed, heading = rng.uniform(0.5, 1.5), rng.uniform(0.0, 2.0 * math.pi)
        people.append((distance * math.cos(bearing), distance * math.sin(bearing),
                       rng.uniform(0.25, 0.35),
                       speed * math.cos(heading), speed * math.sin(heading)))
    return people


def with_invalid_returns(rng, fields, range_max):
    fields = list(fields)
    for j in rng.choice(len(fields), size=max(1, len(fields) // 25), replace=False):
        fields[j] = str(rng.choice(["nan", "inf", "-inf", "0", "-1.5", f"{range_max * 1.5:.4f}"]))
    return fields


def scene_case(rng, name, beams, directions, neighbourhood, motion, dt, walls="room",
               people=0, pillars=0, noise=0.0, invalid=False, span=None, clockwise=False,
               range_max=25.0, max_speed=5.0, moving_threshold=0.25):
    """One scan pair of a simulated scene; `span` (radians) makes a partial field of view
    centred ahead, `motion` is (dx, dy, dtheta) of the current pose in the previous one."""
    if span is None:
        angle_increment = f32(np.float32(2.0 * math.pi) / np.float32(beams))
        angle_min = 0.0
    else:
        sign = -1.0 if clockwise else 1.0
        angle_increment = f32(sign * span / (beams - 1))
        angle_min = f32(-sign * 0.5 * span)
    dx, dy, dtheta = (f32(value) for value in motion)
    angles = angle_min + np.arange(beams) * angle_increment
    if walls == "room":
        segments = polygon_room(rng, range_max)
    elif walls == "wall ahead":
        segments = [((3.0, -50.0), (3.0, 50.0))]
    else:
        segments = []
    distances, bearings = rng.uniform(1.5, 4.0, pillars), rng.uniform(0, 2 * math.pi, pillars)
    statics = [(d * math.cos(b), d * math.sin(b), rng.uniform(0.15, 0.4))
               for d, b in zip(distances, bearings)]
    crowd = pedestrians(rng, people)
    # Facing the wall ahead (x = 3) where there is one, any heading elsewhere.
    heading = 0.0 if walls == "wall ahead" else rng.uniform(-math.pi, math.pi)
    start = (rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), heading)
    end = moved_pose(start, dx, dy, dtheta)
    before = statics + [(x, y, r) for x, y, r, _, _ in crowd]
    after = statics + [(x + vx * dt, y + vy * dt, r) for x, y, r, vx, vy in crowd]
    scans = []
    for pose, discs in [(start, before), (end, after)]:
        ranges = cast(pose, angles, segments, discs, range_max)
        hit = np.isfinite(ranges)
        ranges = np.where(hit, np.maximum(ranges + rng.normal(0.0, noise, beams), 0.02), np.inf)
        fields = [fmt_range(x) for x in ranges]
        scans.append(with_invalid_returns(rng, fields, range_max) if invalid else fields)
    return {
        "name": name, "directions": directions, "neighbourhood": neighbourhood,
        "max_speed": f32(max_speed), "moving_threshold": f32(moving_threshold),
        "range_max": f32(range_max), "angle_min": angle_min, "angle_increment": angle_increment,
        "dx": dx, "dy": dy, "dtheta": dtheta, "dt": f32(dt),
        "previous_fields": scans[0], "current_fields": scans[1],
    }


def scenes():
    """(name, settings) of the golden scenes; each is drawn a few times."""
    full = dict(beams=512, directions=36, neighbourhood=7)
    return [
        ("static_forward", dict(full, motion=(0.16, 0.0, 0.0), dt=0.2, pillars=3)),
        ("static_turning", dict(full, motion=(0.1, 0.02, 0.23), dt=0.2, pillars=2)),
        ("static_noisy", dict(full, motion=(0.15, 0.0, -0.1), dt=0.2, pillars=2, noise=0.05)),
        ("wall_ahead_forward", dict(beams=181, directions=18, neighbourhood=7,
                                    motion=(0.2, 0.0, 0.0), dt=0.2, walls="wall ahead",
                                    span=math.pi)),
        ("wall_ahead_clockwise", dict(beams=241, directions=24, neighbourhood=5,
                                      motion=(0.15, -0.05, 0.05), dt=0.1, walls="wall ahead",
                                      span=2.0 * math.pi / 3.0, clockwise=True)),
        ("pedestrian", dict(full, motion=(0.12, 0.0, 0.1), dt=0.2, people=1, pillars=1)),
        ("crowd_invalid", dict(full, motion=(0.1, 0.03, -0.2), dt=0.2, people=3, noise=0.01,
                               invalid=True)),
        ("open_space", dict(beams=360, directions=36, neighbourhood=7, motion=(0.05, 0.0, 0.3),
                            dt=0.25, walls="none", people=2, range_max=10.0)),
        ("partial_crowd", dict(beams=270, directions=18, neighbourhood=9,
                               motion=(0.2, 0.0, 0.15), dt=0.2, people=3, invalid=True,
                               span=1.5 * math.pi, noise=0.01)),
        ("wide_windows", dict(beams=720, directions=24, neighbourhood=9, motion=(0.3, 0.1, 0.0),
                              dt=0.3, people=2, max_speed=3.0, moving_threshold=0.15)),
        ("coarse_scan", dict(beams=90, directions=18, neighbourhood=5, motion=(0.05, 0.0, 0.5),
                             dt=0.1, people=2, range_max=10.0, moving_threshold=0.1)),
    ]


def still_case(rng):
    """A robot that did not move and a scene that did not change: all features zero."""
    case = scene_case(rng, "still", 512, 36, 7, (0.0, 0.0, 0.0), 0.2, pillars=3)
    case["current_fields"] = list(case["previous_fields"])
    return case


def parse(fields):
    return np.array([f32(float(x)) for x in fields])


def generate(path):
    rng = np.random.default_rng(20260214)
    cases = [still_case(rng)]
    for name, settings in scenes():
        for _ in range(3):
            while True:
                case = scene_case(rng, name, **settings)
                case["previous"] = parse(case["previous_fields"])
                case["current"] = parse(case["current_fields"])
                out, threshold_margin, beam_margin = temporal(case)
                if threshold_margin > THRESHOLD_MARGIN and beam_margin > BEAM_MARGIN:
                    break
            cases.append(case)
    lines = [
        "# ec-metrics temporal golden cases, written by scripts/ec_temporal_reference.py generate",
        "# name,directions,neighbourhood,max_speed,moving_threshold,range_max,angle_min,"
        "angle_increment,dx,dy,dtheta,dt,beams,"
        "previous...,current...,motion_rates...,moving_shares...",
    ]
    for case in cases:
        case["previous"] = parse(case["previous_fields"])
        case["current"] = parse(case["current_fields"])
        out, _, _ = temporal(case)
        head = [case["name"], str(case["directions"]), str(case["neighbourhood"])] + [
            repr(case[key]) for key in ["max_speed", "moving_threshold", "range_max", "angle_min",
                                        "angle_increment", "dx", "dy", "dtheta", "dt"]
        ] + [str(len(case["current_fields"]))]
        lines.append(",".join(head + case["previous_fields"] + case["current_fields"]
                              + [f"{x:.9g}" for x in out]))
        n = case["directions"]
        print(f"{case['name']:22s} motion rate max {out[:n].max():7.4f} mean {out[:n].mean():7.4f}"
              f"  moving share max {out[n:].max():.3f}", file=sys.stderr)
    with open(path + ".tmp", "w") as f:
        f.write("\n".join(lines) + "\n")
    os.replace(path + ".tmp", path)
    print(f"wrote {len(cases)} cases to {path}", file=sys.stderr)


def main():
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("command", nargs="*", help="generate OUT.csv")
    args = parser.parse_args()
    if args.command[:1] == ["generate"] and len(args.command) == 2:
        generate(args.command[1])
    else:
        parser.error("give 'generate OUT.csv'")


if __name__ == "__main__":
    main()
