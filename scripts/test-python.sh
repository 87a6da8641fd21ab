#!/usr/bin/env bash
# The Python package's tests: builds and installs ./python into a fresh virtual environment
# (pip fetches maturin, numpy, pytest, pandas, dask[distributed], nbclient, ipykernel, matplotlib), then runs pytest on python/tests. The tests that
# compare with the command-line tool use target/release/vibrobed (cargo build --release).
# After `cargo build --release`, about a minute to build the extension on 2 cores (its own
# crates, pyo3 and numpy, and itself), then the tests.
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
# the extension is a member of the simulator's workspace: it builds in target/ with the same
# lock file and profile, taking what `cargo build --release` compiled there as it is
say() { echo "test-python: $*"; }
say "a virtual environment in $venv"
python3 -m venv "$venv"
say "installing pytest, pandas, dask[distributed] and the notebook's runner (pip)"
# the tour notebook's runner pinned (docs/notebooks/tour.ipynb runs in python/tests)
"$venv/bin/pip" install --quiet --disable-pip-version-check pytest pandas "dask[distributed]" \
    nbclient==0.11.0 nbformat==5.11.1 ipykernel==7.4.0 matplotlib
say "building the extension with maturin (cargo --release in the workspace's target folder: what cargo build --release compiled there is reused)"
# pip's own output is silent while cargo builds: cargo's lines are shown as they come, the
# whole log only where the install fails
log=$(mktemp -t vibrobed-pip-XXXXXX)
set +e
"$venv/bin/pip" install -v --disable-pip-version-check ./python 2>&1 | tee "$log" |
    { grep --line-buffered -E '^ *(Compiling|Finished|Successfully installed)' || true; }
rc=${PIPESTATUS[0]}
set -e
if [ "$rc" -ne 0 ]; then
    tail -n 60 "$log"
    rm -f "$log"
    say "pip install ./python failed (exit $rc)"
    exit "$rc"
fi
rm -f "$log"
say "running pytest on python/tests"
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
"$venv/bin/python" -m pytest python/tests -q -rs
