#!/usr/bin/env bash
# The evaluations of the crowd models (models/crowds) against the route models
# (models/route) among crowds that do not step aside, and among the yielding crowds.
# Usage: scripts/crowd-eval.sh [OUT]   (default out/crowds; one nav-eval folder per part)
# The ETH replays run when data/eth/biwi_eth.txt and biwi_hotel.txt are present. With
# EVAL_CONFIG=FILE every evaluation is tuned by that evaluation config (nav-eval --config),
# e.g. configs/eval/crowd-shield.toml.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-out/crowds}"
nav_eval="${NAV_EVAL:-target/release/nav-eval}"
if [ -n "${EVAL_CONFIG:-}" ]; then
    nav_eval() { "${NAV_EVAL:-target/release/nav-eval}" --config "$EVAL_CONFIG" "$@"; }
    nav_eval=nav_eval
fi
crowd_methods=dwa-route,low-level-route,hrl-route,ec-hrl-route,ec-hrl-t-route,low-level-memory,ec-hrl-t-memory
route_methods=low-level-route,ec-hrl-route,low-level-memory
# Pedestrians that ignore the robot in the paper's scenarios: strict protocol, 20 paired runs.
"$nav_eval" --scenario corridor-nonreactive,mall-nonreactive --models models/crowds \
    --method "$crowd_methods" --runs 20 --protocol strict --figure-runs 2 --out "$out/nonreactive"
"$nav_eval" --scenario corridor-nonreactive,mall-nonreactive --models models/route \
    --method "$route_methods" --runs 20 --protocol strict --figure-runs 0 --out "$out/nonreactive-route"
# The held-out crowd suite: 66 layouts x 2 runs, both protocols.
"$nav_eval" --suite configs/suites/test-crowd.toml --models models/crowds \
    --method "$crowd_methods" --runs 2 --protocol both --figure-runs 0 --out "$out/test-crowd"
"$nav_eval" --suite configs/suites/test-crowd.toml --models models/route \
    --method "$route_methods" --runs 2 --protocol both --figure-runs 0 --out "$out/test-crowd-route"
# Yielding crowds: the test suite and the paper's scenarios, both protocols.
"$nav_eval" --suite configs/suites/test.toml --models models/crowds \
    --method low-level-route,ec-hrl-t-route,ec-hrl-route,hrl-route --runs 2 --protocol both \
    --figure-runs 0 --out "$out/test-yielding"
"$nav_eval" --scenario corridor,mall --models models/crowds \
    --method low-level-route,ec-hrl-t-route,ec-hrl-route,hrl-route --runs 20 --protocol both \
    --figure-runs 0 --out "$out/yielding"
# Recorded human crowds (ETH), the robot crossing the main flow: strict protocol, 20 runs.
if [ -f data/eth/biwi_eth.txt ] && [ -f data/eth/biwi_hotel.txt ]; then
    "$nav_eval" --scenario configs/replays/eth-crossing.toml,configs/replays/hotel-crossing.toml \
        --models models/crowds --method "$crowd_methods" --runs 20 --protocol strict \
        --figure-runs 2 --out "$out/eth"
    "$nav_eval" --scenario configs/replays/eth-crossing.toml,configs/replays/hotel-crossing.toml \
        --models models/route --method "$route_methods" --runs 20 --protocol strict \
        --figure-runs 0 --out "$out/eth-route"
else
    echo "crowd-eval: data/eth/biwi_eth.txt or biwi_hotel.txt missing: the ETH replays are skipped" >&2
fi
