#!/usr/bin/env python3
"""Compares nav-eval evaluations of the same runs, run by run.

Reads the runs.csv of several nav-eval folders (the same suite or scenario and runs) and
prints, for every method of every folder, its success rate, and then the rate of runs that
at least one of them reached the goal in: the success of a chooser that knew, before each
run, which of them would reach the goal. Folders of the same method under other `--seed`s
measure how much of that comes from chance alone. Standard library only.

Usage: best-of-runs.py RUNS.csv [RUNS.csv ...] [--protocol paper]
"""

import argparse
import csv
import os
import sys


def read(paths, protocol):
    """{"method [folder]": {(scenario, run): success}} for the rows of `protocol`."""
    methods = {}
    for path in paths:
        folder = os.path.basename(os.path.dirname(os.path.abspath(path)))
        with open(path, newline="") as f:
            for row in csv.DictReader(f):
                if row["protocol"] != protocol:
                    continue
                key = (row["scenario"], int(row["run"]))
                name = f"{row['method']} [{folder}]"
                runs = methods.setdefault(name, {})
                if key in runs:
                    sys.exit(f"{path}: {row['method']} has run {key} twice")
                runs[key] = row["success"] == "true"
    return methods


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", help="runs.csv files of nav-eval")
    parser.add_argument("--protocol", default="paper")
    args = parser.parse_args()
    methods = read(args.runs, args.protocol)
    if not methods:
        sys.exit(f"no {args.protocol} runs in {', '.join(args.runs)}")
    keys = set(next(iter(methods.values())))
    for name, runs in methods.items():
        if set(runs) != keys:
            sys.exit(f"{name} ran other runs than the first method: not comparable")
    for name, runs in sorted(methods.items(), key=lambda m: -sum(m[1].values())):
        print(f"{100 * sum(runs.values()) / len(keys):6.2f} %  {name}")
    reached = sum(any(runs[k] for runs in methods.values()) for k in keys)
    never = len(keys) - reached
    print(f"{100 * reached / len(keys):6.2f} %  any of the {len(methods)} ({len(keys)} runs; "
          f"{never} reached by none)")


if __name__ == "__main__":
    main()
