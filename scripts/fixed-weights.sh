#!/usr/bin/env bash
# How much a high level could gain by choosing skill weights: the low level alone (under
# scan-memory routes by default) with each of a set of fixed weight vectors, on one suite.
# Usage: scripts/fixed-weights.sh SUITE [MODELS] [OUT] [METHOD]
#   SUITE   a suite file, e.g. configs/suites/validation-wide.toml
#   MODELS  the models folder whose low_level.policy runs (default models/memory)
#   OUT     where each vector's nav-eval folder goes (default out/fixed-weights/<suite name>)
#   METHOD  low-level-memory (default), low-level (mapless) or low-level-route
# Then scripts/best-of-runs.py OUT/*/runs.csv compares them run by run.
set -euo pipefail
cd "$(dirname "$0")/.."
suite="$1"
models="${2:-models/memory}"
out="${3:-out/fixed-weights/$(basename "$suite" .toml)}"
method="${4:-low-level-memory}"
nav_eval="${NAV_EVAL:-target/release/nav-eval}"
# name = collision,progress,speed,smoothness,safety (each in [0, 0.2]; 0.1 is the default)
vectors=(
    "all-0.1=0.1,0.1,0.1,0.1,0.1"
    "collision-0=0,0.1,0.1,0.1,0.1"
    "collision-0.2=0.2,0.1,0.1,0.1,0.1"
    "progress-0=0.1,0,0.1,0.1,0.1"
    "progress-0.2=0.1,0.2,0.1,0.1,0.1"
    "speed-0=0.1,0.1,0,0.1,0.1"
    "speed-0.2=0.1,0.1,0.2,0.1,0.1"
    "smoothness-0=0.1,0.1,0.1,0,0.1"
    "smoothness-0.2=0.1,0.1,0.1,0.2,0.1"
    "safety-0=0.1,0.1,0.1,0.1,0"
    "safety-0.2=0.1,0.1,0.1,0.1,0.2"
    "collision-safety-0.2=0.2,0.1,0.1,0.1,0.2"
    "collision-speed-safety-0.2=0.2,0.1,0.2,0.1,0.2"
)
for entry in "${vectors[@]}"; do
    name="${entry%%=*}"
    weights="${entry#*=}"
    "$nav_eval" --suite "$suite" --models "$models" --method "$method" \
        --low-level-weights "$weights" --runs 2 --protocol paper --figure-runs 0 \
        --format csv --out "$out/$name" > /dev/null
    tail -n 1 "$out/$name/summary.csv" | sed "s/^/$name: /"
done
