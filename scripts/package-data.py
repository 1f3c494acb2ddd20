#!/usr/bin/env python3
"""Keeps the data the Python wheel ships in step with the checkout: `python/ec_hrl_nav/data/`
mirrors the checkout's layout with one relative symlink per shipped file, so that maturin
copies the files into the wheel and the package finds them with `importlib.resources`
(scenario files name their maps relative to themselves, training configs their low levels:
the mirrored layout keeps those paths valid).

Shipped: every file of `configs/` and `maps/`, the policies with their model cards at the
top of `models/` and of the deployable sets under it (`SETS`), without their seed folders, and
the other model files that shipped configs name (`MODEL_FILES`).

Usage: scripts/package-data.py [--check]    (stdlib only)
Without flags it writes the links anew; `--check` exits 1, naming the differences, when the
committed links are not what the rule gives.
"""

import os
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DATA = ROOT / "python" / "ec_hrl_nav" / "data"
SETS = ("buildings", "route", "memory", "crowds")
"""The model sets shipped beside the top of `models/`."""
MODEL_FILES = ("models/walker-motion/model.json",)
"""Other model files that shipped configs name."""


def shipped():
    """The checkout-relative paths of every shipped file, sorted."""
    files = []
    for folder in ("configs", "maps"):
        files += [p for p in (ROOT / folder).rglob("*") if p.is_file()]
    for folder in ("models", *(f"models/{s}" for s in SETS)):
        for pattern in ("*.policy", "*.card.json"):
            files += (ROOT / folder).glob(pattern)
    files += [ROOT / f for f in MODEL_FILES]
    return sorted(p.relative_to(ROOT).as_posix() for p in files)


def wanted_links():
    """{link path under DATA: its relative target}."""
    links = {}
    for rel in shipped():
        link = DATA / rel
        links[rel] = os.path.relpath(ROOT / rel, link.parent)
    return links


def present_links():
    """{link path under DATA: its target} of what is there now (plain files count too)."""
    found = {}
    if DATA.is_dir():
        for p in DATA.rglob("*"):
            if p.is_symlink():
                found[p.relative_to(DATA).as_posix()] = os.readlink(p)
            elif p.is_file():
                found[p.relative_to(DATA).as_posix()] = None
    return found


def main(argv):
    wanted, present = wanted_links(), present_links()
    if argv == ["--check"]:
        problems = [f"missing: {k}" for k in sorted(wanted.keys() - present.keys())]
        problems += [f"not shipped by the rule: {k}" for k in sorted(present.keys() - wanted.keys())]
        problems += [f"wrong target: {k} -> {present[k]} (want {wanted[k]})"
                     for k in sorted(wanted.keys() & present.keys()) if present[k] != wanted[k]]
        for line in problems:
            print(f"python/ec_hrl_nav/data: {line}", file=sys.stderr)
        if problems:
            print("run scripts/package-data.py to write the links anew", file=sys.stderr)
        return 1 if problems else 0
    if argv:
        print(__doc__, file=sys.stderr)
        return 2
    for rel in present.keys() - wanted.keys():
        (DATA / rel).unlink()
    for rel, target in wanted.items():
        link = DATA / rel
        link.parent.mkdir(parents=True, exist_ok=True)
        if link.is_symlink() or link.exists():
            link.unlink()
        link.symlink_to(target)
    for folder in sorted(DATA.rglob("*"), reverse=True):
        if folder.is_dir() and not any(folder.iterdir()):
            folder.rmdir()
    print(f"{len(wanted)} links under {DATA.relative_to(ROOT)}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
