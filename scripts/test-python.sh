#!/usr/bin/env bash
# The Python package's tests: builds and installs ./python into a fresh virtual environment
# (pip fetches maturin, numpy, pytest and pandas), then runs pytest on python/tests. The tests that
# compare with the command-line tool use target/release/vibrobed (cargo build --release).
# About 3 minutes from a clean checkout on 2 cores (the extension's release build).
# usage: scripts/test-python.sh [VENV]   (default: a temporary folder, removed at the end)
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ge 1 ]; then
    venv=$1
else
    # about 210 MB each run: not left behind
    scratch=$(mktemp -d -t vibrobed-python-XXXXXX)
    trap 'rm -rf "$scratch"' EXIT
    venv=$scratch/venv
fi
# the extension builds in the simulator's target folder: what `cargo build --release` compiled
# beneath it (wgpu, naga, the simulator itself) is taken as it is where python/Cargo.lock
# pins the same versions
export CARGO_TARGET_DIR=${CARGO_TARGET_DIR:-$PWD/target}
python3 -m venv "$venv"
"$venv/bin/pip" install --quiet --disable-pip-version-check ./python pytest pandas
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
"$venv/bin/python" -m pytest python/tests -q -rs
