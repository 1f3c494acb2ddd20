#!/usr/bin/env bash
# The Python tests: a fresh virtual environment outside the checkout, the test requirements,
# the portable wheel built (scripts/build-wheel.sh) and installed, mypy --strict on the
# package and its examples, then pytest. Usage: scripts/test-python.sh [PYTEST ARGS]
# VENV=DIR reuses (or creates) that environment; PYTHON picks the interpreter (default python3).
set -euo pipefail
cd "$(dirname "$0")/.."
root="$(pwd)"
venv="${VENV:-${TMPDIR:-/tmp}/ec-hrl-nav-test-venv}"
python="${PYTHON:-python3}"
if [ ! -x "$venv/bin/python" ]; then
    "$python" -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet -r python/requirements-test.txt
wheels="$(mktemp -d)"
trap 'rm -rf "$wheels"' EXIT
# The portable wheel, as users get it (manylinux2014, abi3, linked with zig).
VENV="$venv" scripts/build-wheel.sh "$wheels"
"$venv/bin/python" -m pip install --quiet --force-reinstall --no-deps "$wheels"/*.whl
# Type hints: mypy --strict on the package, its examples and its build backend (pyproject.toml).
(cd python && "$venv/bin/mypy" --no-incremental --cache-dir=/dev/null)
# test_package.py installs this wheel into a fresh environment without a Rust toolchain.
EC_HRL_NAV_WHEEL="$(ls "$wheels"/*.whl)"
export EC_HRL_NAV_WHEEL
export RAY_USAGE_STATS_ENABLED=0
# Run from outside the source folder so that the installed package, not python/ec_hrl_nav,
# is what the tests import.
cd "$wheels"
"$venv/bin/python" -m pytest -q -p no:cacheprovider "$root/python/tests" "$@"
