#!/usr/bin/env python3
"""Checks that the release binaries, the Python module and the workspace's tests build every
shared dependency with the same features, so that one set of compiled dependencies serves
all three (crates/workspace-hack turns on what the binaries would otherwise lack).

Usage: scripts/check-features.py    (from anywhere in the checkout; needs cargo; stdlib only)
Prints the dependencies whose features differ, by build, and exits 1 if there are any.
"""

import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
# cargo tree's "{p} [{f}]" lines: name, version, an optional source or "(proc-macro)", "[features]".
LINE = re.compile(r"^(\S+) (v\S+).*\[(.*)\]$")
BUILDS = {
    "release binaries (nav-cli)": ["-p", "nav-cli", "-e", "normal,build"],
    "Python module (ec-hrl-nav-py)": ["-p", "ec-hrl-nav-py", "-e", "normal,build"],
}
TESTS = ["--workspace", "-e", "normal,build,dev"]


def features(args):
    """{(name, version): {frozenset of features, one per way the crate is built}}."""
    done = subprocess.run(
        ["cargo", "tree", "--quiet", "--prefix", "none", "-f", "{p} [{f}]", *args],
        cwd=ROOT, capture_output=True, text=True, check=True)
    found = {}
    for line in done.stdout.splitlines():
        match = LINE.match(line.strip())
        if match:
            name, version, listed = match.groups()
            feats = frozenset(f for f in listed.split(",") if f)
            found.setdefault((name, version), set()).add(feats)
    return found


def main():
    tests = features(TESTS)
    differing = 0
    for label, args in BUILDS.items():
        build = features(args)
        for package, sets in sorted(build.items()):
            missing = tests.get(package, set()) - sets
            for feats in sorted(missing, key=sorted):
                differing += 1
                print(f"{label}: {package[0]} {package[1]} is built by the tests with "
                      f"[{', '.join(sorted(feats))}], by this build only with "
                      f"{[', '.join(sorted(s)) for s in sets]}")
    if differing:
        print(f"{differing} dependencies differ: add the missing features to "
              "crates/workspace-hack/Cargo.toml", file=sys.stderr)
        return 1
    print("every shared dependency is built with one set of features")
    return 0


if __name__ == "__main__":
    sys.exit(main())
