#!/usr/bin/env bash
# The CPU team on a quiet and on a busy machine, this build against a baseline build, side by
# side: a whole run of scenarios/mixture-a.toml (with air; as the baseline commit has it) for --duration 0.3 s, and
# `vibrobed bench --backend cpu --sizes 1000 --no-air` (the shaken bed's particle-steps/s), on
# 1 and 2 threads (RAYON_NUM_THREADS), each N times, the two builds in turn; "busy" is one
# other process spinning at normal priority (`sh -c 'while :; do :; done'`), started before
# and killed after the busy rows. Prints a markdown table of the medians and the ratios.
#
# usage: benches/contention.sh [N (default 3)]
# BASE: the baseline commit (default: the last with the old spinning barrier); built from
# `git archive` into a temporary folder, compiled into target/contention-base (its
# dependencies copied from target/release).
# DURATION: the run's seconds of shaking (default 0.3); BUDGET: the bench's --budget (default
# 2e7 particle-steps). NEW: this build's binary (default
# target/release/vibrobed, built first).
set -euo pipefail
n=${1:-3}
base=${BASE:-7c466ae}
duration=${DURATION:-0.3}
budget=${BUDGET:-2e7}
root=$(cd "$(dirname "$0")/.." && pwd)
export CARGO_BUILD_JOBS=${CARGO_BUILD_JOBS:-1}
if [ -z "${NEW:-}" ]; then
  (cd "$root" && cargo build --release --quiet)
fi
new=${NEW:-$root/target/release/vibrobed}
# the baseline's source outside the repository (cargo would read .cargo/config.toml twice)
src="${TMPDIR:-/tmp}/vibrobed-contention-base"
old="$root/target/contention-base/target/release/vibrobed"
if [ ! -x "$old" ] || [ "$(cat "$root/target/contention-base/rev" 2>/dev/null)" != "$base" ]; then
  echo "building the baseline $base ..." >&2
  rm -rf "$src" && mkdir -p "$src"
  # the dependencies as this build has them compiled, if it has
  if [ ! -d "$root/target/contention-base/target/release" ] && [ -d "$root/target/release/deps" ]; then
    mkdir -p "$root/target/contention-base/target"
    cp -a "$root/target/release" "$root/target/contention-base/target/release"
  fi
  git -C "$root" archive "$base" | tar -x -C "$src"
  (cd "$src" && CARGO_TARGET_DIR="$root/target/contention-base/target" cargo build --release --quiet)
  echo "$base" >"$root/target/contention-base/rev"
fi
work=$(mktemp -d)
busy=""
cleanup() {
  [ -z "$busy" ] || kill "$busy" 2>/dev/null || true
  rm -rf "$work"
}
trap cleanup EXIT
# the scenario as the baseline has it, which both builds read (later builds added fields)
git -C "$root" show "$base:scenarios/mixture-a.toml" >"$work/mixture-a.toml"

# seconds of wall time of one whole run
run_s() {
  local bin=$1 threads=$2
  local t0 t1
  t0=$(date +%s.%N)
  RAYON_NUM_THREADS=$threads "$bin" run "$work/mixture-a.toml" --duration "$duration" \
    --backend cpu --out "$work/run" --overwrite >/dev/null 2>&1
  t1=$(date +%s.%N)
  awk -v a="$t0" -v b="$t1" 'BEGIN { print b - a }'
}
# the bench's shaken 1000-particle bed, particle-steps/s
bench_ps() {
  local bin=$1 threads=$2
  RAYON_NUM_THREADS=$threads "$bin" bench --backend cpu --sizes 1000 --no-air --budget "$budget" 2>&1 |
    awk '/shaken/ { for (i = 1; i <= NF; i++) if ($i ~ /^[0-9.]+e[+-]?[0-9]+$/) { print $i; exit } }'
}
median() { sort -g | awk '{ a[NR] = $1 } END { print (NR % 2) ? a[(NR + 1) / 2] : (a[NR / 2] + a[NR / 2 + 1]) / 2 }'; }

measure() {
  local load=$1
  for threads in 1 2; do
    for k in $(seq 1 "$n"); do
      for build in old new; do
        local bin=$old
        [ "$build" = new ] && bin=$new
        echo "$load, $threads thread(s), $build, repetition $k ..." >&2
        run_s "$bin" "$threads" >>"$work/run-$load-$threads-$build"
        bench_ps "$bin" "$threads" >>"$work/bench-$load-$threads-$build"
      done
    done
  done
}

measure quiet
sh -c 'while :; do :; done' &
busy=$!
measure busy
kill "$busy"
busy=""

cores=$(nproc)
echo "Mixture A with air, $duration s run (wall s) and bench --sizes 1000 --no-air (shaken," \
  "particle-steps/s): medians of $n, $cores cores, the baseline $base against $(git -C "$root" rev-parse --short HEAD)"
echo
echo "| machine | threads | run, old | run, new | new / old | bench, old | bench, new | new / old |"
echo "|---|---|---|---|---|---|---|---|"
for load in quiet busy; do
  for threads in 1 2; do
    ro=$(median <"$work/run-$load-$threads-old")
    rn=$(median <"$work/run-$load-$threads-new")
    bo=$(median <"$work/bench-$load-$threads-old")
    bn=$(median <"$work/bench-$load-$threads-new")
    awk -v l="$load" -v t="$threads" -v ro="$ro" -v rn="$rn" -v bo="$bo" -v bn="$bn" 'BEGIN {
      printf "| %s | %s | %.2f s | %.2f s | %.2f | %.3g | %.3g | %.2f |\n", l, t, ro, rn, rn / ro, bo, bn, bn / bo }'
  done
done
echo
for build in old new; do
  awk -v b="$build" -v q2="$(median <"$work/run-quiet-2-$build")" -v q1="$(median <"$work/run-quiet-1-$build")" \
    -v b2="$(median <"$work/run-busy-2-$build")" -v b1="$(median <"$work/run-busy-1-$build")" \
    'BEGIN { printf "%s build, run time on 2 threads / 1 thread: quiet %.2f, busy %.2f\n", b, q2 / q1, b2 / b1 }'
done
