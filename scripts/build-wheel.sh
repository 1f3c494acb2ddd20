#!/usr/bin/env bash
# Builds the portable wheel of the Python package: abi3 (one wheel for CPython >= 3.9),
# manylinux2014 x86_64 (glibc >= 2.17), linked with zig so that the build machine's newer
# glibc does not leak in (maturin checks the symbol versions against the tag and refuses a
# wheel that does not meet it). It installs with pip on a machine without a Rust toolchain.
# Usage: scripts/build-wheel.sh OUT_DIR
# VENV=DIR: the build environment (created if missing, default ${TMPDIR:-/tmp}/ec-hrl-nav-wheel-venv).
set -euo pipefail
cd "$(dirname "$0")/.."
out="$(realpath -m "${1:?usage: scripts/build-wheel.sh OUT_DIR}")"
venv="${VENV:-${TMPDIR:-/tmp}/ec-hrl-nav-wheel-venv}"
if [ ! -x "$venv/bin/python" ]; then
    python3 -m venv "$venv"
fi
"$venv/bin/python" -m pip install --quiet "maturin>=1.9,<2" "ziglang>=0.13"
# The data the wheel carries must match the checkout (scripts/package-data.py).
scripts/package-data.py --check
# maturin finds zig through the ziglang package's python-zig on PATH.
(cd python && PATH="$venv/bin:$PATH" "$venv/bin/maturin" build --release --quiet --zig \
    --compatibility manylinux2014 --out "$out")
ls "$out"/*.whl
