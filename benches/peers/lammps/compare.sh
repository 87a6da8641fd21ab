#!/usr/bin/env bash
# vibrobed against LAMMPS on the seed's Mixture A in vacuum (scenarios/mixture-a-vacuum.toml
# with rolling friction 0): for seeds 1..N both start from vibrobed's fill of that seed,
# settle it with the base at rest for as long as vibrobed's settling rule took, and shake it
# for 1 s. LAMMPS runs twice: with `pair_style granular` (in.mixture-a-vacuum) and with its
# fastest style of the same law, `gran/hooke/history` (in.mixture-a-vacuum-hooke). Prints, per
# seed and as means, the time-averaged kinetic energy and centre height of each species above
# the base over the shaking, the settled segregation index and each run's particle-steps per
# second, and whether the two LAMMPS runs agree within the seed-to-seed spread.
#
# usage: benches/peers/lammps/compare.sh [N_SEEDS (default 3)]
# needs: lmp (LAMMPS with GRANULAR: apt-get install lammps) and python3; $VIBROBED names the
# vibrobed binary (default: target/release/vibrobed, built if missing).
set -euo pipefail
n=${1:-3}
# seconds of shaking (1 for the comparison; shorter to try the script)
duration=${DURATION:-1}
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../../.." && pwd)
if ! command -v lmp >/dev/null 2>&1; then
  echo "lmp (LAMMPS) is not installed: 'apt-get install lammps' gives LAMMPS with the GRANULAR package" >&2
  exit 1
fi
if ! command -v python3 >/dev/null 2>&1; then
  echo "python3 is needed to read both codes' outputs" >&2
  exit 1
fi
source "$here/common.sh"
for seed in $(seq 1 "$n"); do
  echo "seed $seed: vibrobed ..." >&2
  prepare_seed "$seed"
  echo "seed $seed: LAMMPS, pair_style granular ..." >&2
  (cd "$work" && lmp -in "$here/in.mixture-a-vacuum" -log "lmp$seed.log" -screen none \
    $(cat "vars$seed.txt"))
  echo "seed $seed: LAMMPS, pair_style gran/hooke/history ..." >&2
  (cd "$work" && lmp -in "$here/in.mixture-a-vacuum-hooke" -log "lmph$seed.log" -screen none \
    $(cat "vars$seed.txt"))
done
python3 "$here/peer.py" table "$work" "$n"
