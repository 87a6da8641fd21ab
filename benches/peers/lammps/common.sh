# Sourced by compare.sh and ceiling.sh (with $here, $root and $duration set): the vibrobed
# binary, the work folder, and the preparation of a seed both codes start from.

# $vb: $VIBROBED, or target/release/vibrobed, built if missing
vb=${VIBROBED:-$root/target/release/vibrobed}
if [ ! -x "$vb" ]; then
  (cd "$root" && cargo build --release --quiet)
fi
# $work: a temporary folder, removed at the end unless KEEP is set
work=$(mktemp -d)
trap '[ -n "${KEEP:-}" ] || rm -rf "$work"' EXIT
echo "work: $work" >&2

# prepare_seed SEED: scenarios/mixture-a-vacuum.toml with that seed and rolling friction 0
# (sSEED.toml), vibrobed's fill of it alone (fillSEED: its snapshot at t = 0 starts LAMMPS),
# vibrobed's run of $duration s of shaking (vbSEED), and from them LAMMPS's data file and
# variables (peer.py prepare)
prepare_seed() {
  local seed=$1
  sed -e "s/^seed = .*/seed = $seed/" -e "s/^rolling_friction = .*/rolling_friction = 0.0/" \
    "$root/scenarios/mixture-a-vacuum.toml" >"$work/s$seed.toml"
  sed -e 's/^max_time = .*/max_time = 0.0/' "$work/s$seed.toml" >"$work/fill$seed.toml"
  "$vb" run "$work/fill$seed.toml" --duration 1e-5 --backend cpu --out "$work/fill$seed" >/dev/null
  "$vb" run "$work/s$seed.toml" --duration "$duration" --backend cpu --out "$work/vb$seed" >/dev/null
  python3 "$here/peer.py" prepare "$work" "$seed"
}
