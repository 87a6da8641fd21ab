#!/usr/bin/env bash
# Regenerates the pictures in docs/ with the commands README.md and docs/commands.md name:
#   docs/mixture-a-frame.png, docs/mixture-a-series.png and .svg, docs/mixture-a-average.png
#     and .svg
#     from `vibrobed run scenarios/mixture-a.toml --duration 0.25 --frames` (CPU backend);
#   docs/sweep/ (sweep.csv, phase-diagram.png and .svg) from the Mixture C sweep
#     (15–45 Hz × Γ 1.5–3.5, 2 replicas of 2 s).
# About two minutes on 2 cores. usage: scripts/docs-pictures.sh [BINARY]
# BINARY defaults to target/release/vibrobed (built if missing).
set -euo pipefail
cd "$(dirname "$0")/.."
bin=${1:-target/release/vibrobed}
[ -x "$bin" ] || cargo build --release --quiet
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
"$bin" run scenarios/mixture-a.toml --duration 0.25 --frames --backend cpu --quiet --out "$work/a"
cp "$(ls "$work"/a/frames/frame-*.png | sort | tail -1)" docs/mixture-a-frame.png
cp "$work/a/series.png" docs/mixture-a-series.png
cp "$work/a/series.svg" docs/mixture-a-series.svg
last=$(ls "$work"/a/averaged/average-*.png | sort | tail -1)
cp "$last" docs/mixture-a-average.png
cp "${last%.png}.svg" docs/mixture-a-average.svg
"$bin" sweep scenarios/mixture-c-200-45hz-g2.25.toml --frequency 15:45:15 --gamma 1.5:3.5:1 \
  --replicas 2 --duration 2 --backend cpu --quiet --out "$work/sweep"
mkdir -p docs/sweep
cp "$work/sweep/sweep.csv" "$work/sweep/phase-diagram.png" "$work/sweep/phase-diagram.svg" docs/sweep/
echo "docs/: mixture-a-frame.png, mixture-a-series.png/.svg, mixture-a-average.png/.svg, sweep/ written"
