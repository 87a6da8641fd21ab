#!/usr/bin/env bash
# What the machine's cores give vibrobed against LAMMPS on compare.sh's bed (Mixture A in
# vacuum, rolling friction 0, seed 1), in turn, repetition after repetition:
#   1. LAMMPS, pair_style gran/hooke/history, one process (as compare.sh runs it);
#   2. vibrobed on 1 thread;
#   3. vibrobed on 2 threads (the team);
#   4. two copies of vibrobed on 1 thread at once, one pinned to each of CPUs 0 and 1: the
#      serial step on both cores with nothing shared and no barrier, the most two cores give
#      this step (their rates summed).
# Prints each run's particle-steps per second while shaking and its ratio to LAMMPS, then the
# medians. LAMMPS shakes as long as vibrobed (DURATION, default 0.3 s).
#
# usage: benches/peers/lammps/ceiling.sh [REPETITIONS (default 4)]
# needs: lmp (apt-get install lammps), python3, taskset; $VIBROBED names the vibrobed binary
# (default: target/release/vibrobed, built if missing).
set -euo pipefail
reps=${1:-4}
duration=${DURATION:-0.3}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
for tool in lmp python3 taskset; do
  if ! command -v "$tool" >/dev/null 2>&1; then
    echo "$tool is needed (lmp: 'apt-get install lammps')" >&2
    exit 1
  fi
done
if [ "$(nproc)" -lt 2 ]; then
  echo "ceiling.sh pins a copy to each of CPUs 0 and 1: this machine has $(nproc) CPU" >&2
  exit 1
fi
source "$here/common.sh"
# seed 1 prepared as compare.sh prepares it
prepare_seed 1
rate() {
  python3 -c "import json, sys; print(json.load(open(sys.argv[1]))['particle_steps_per_second'])" "$1/run.json"
}
run() { # threads, cpu (or -), out
  local pin=()
  [ "$2" != - ] && pin=(taskset -c "$2")
  RAYON_NUM_THREADS=$1 "${pin[@]}" "$vb" run "$work/s1.toml" --duration "$duration" \
    --backend cpu --quiet --out "$3" --overwrite >/dev/null
}
: >"$work/rates.txt"
for r in $(seq 1 "$reps"); do
  echo "repetition $r of $reps ..." >&2
  (cd "$work" && lmp -in "$here/in.mixture-a-vacuum-hooke" -log lmp.log -screen none \
    $(cat vars1.txt))
  lammps=$(python3 -c "
import re, sys
loop = re.findall(r'Loop time of (\S+) on \d+ procs for (\d+) steps with (\d+) atoms', open(sys.argv[1]).read())[-1]
print(int(loop[1]) * int(loop[2]) / float(loop[0]))" "$work/lmp.log")
  run 1 - "$work/one"
  run 2 - "$work/two"
  run 1 0 "$work/copy0" &
  copy=$!
  run 1 1 "$work/copy1"
  wait "$copy"
  echo "$lammps $(rate "$work/one") $(rate "$work/two") $(rate "$work/copy0") $(rate "$work/copy1")" \
    >>"$work/rates.txt"
done
python3 - "$work/rates.txt" <<'EOF'
import statistics, sys
rows = [[float(x) for x in line.split()] for line in open(sys.argv[1])]
print("particle-steps/s while shaking (ratio to LAMMPS gran/hooke/history, one process)")
print("| repetition | LAMMPS | vibrobed, 1 thread | vibrobed, 2 threads | two 1-thread copies at once, summed | 2 threads / the copies |")
print("|---|---|---|---|---|---|")
cols = []
for k, (l, one, two, c0, c1) in enumerate(rows, 1):
    both = c0 + c1
    cols.append((l, one / l, two / l, both / l, two / both))
    print(f"| {k} | {l:.3e} | {one:.3e} ({one / l:.2f}x) | {two:.3e} ({two / l:.2f}x) "
          f"| {both:.3e} ({both / l:.2f}x) | {two / both:.2f} |")
med = [statistics.median(c[i] for c in cols) for i in range(5)]
print(f"| median | {med[0]:.3e} | {med[1]:.2f}x | {med[2]:.2f}x | {med[3]:.2f}x | {med[4]:.2f} |")
EOF
