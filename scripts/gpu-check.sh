#!/usr/bin/env bash
# One command that proves a GPU: the GPU tests with long dispatches (the fused step equal to
# the passes at every workgroup size, every dispatch proving it finished), then the bench
# figures beside the targets (one 1000-particle bed, ensembles of 64, 256 and 1024 beds, beds
# of 10^4 to 10^6 particles), one simulated second of Mixture A with air, and a 4000-particle
# bed with air run by both executors (series.csv byte-identical), and the completion check
# forced on the adapter (VIBROBED_TEST_FUSED_CUT). Writes gpu-check.md.
#
#   scripts/gpu-check.sh [--quick] [--skip-tests] [--adapter NAME] [--out FILE]
#
# Without --adapter it takes the first hardware adapter `vibrobed adapters` lists (with
# --quick, the first adapter of any kind: lavapipe where there is no GPU). --quick runs the
# same steps scaled down (about 3 minutes on lavapipe on 2 cores; CI runs it); the full check
# takes about 8 minutes on a current datacenter GPU. --skip-tests leaves out step 1 (CI, whose
# `cargo test --release` has just run the tests --quick would run).
set -euo pipefail
cd "$(dirname "$0")/.."
quick=0 skip_tests=0 adapter="" out=gpu-check.md
while [ $# -gt 0 ]; do
    case $1 in
        --quick) quick=1 ;;
        --skip-tests) skip_tests=1 ;;
        --adapter) adapter=${2:?--adapter needs a name}; shift ;;
        --out) out=${2:?--out needs a file}; shift ;;
        -h|--help) sed -n '2,14p' "$0" | sed 's/^# \{0,1\}//'; exit 0 ;;
        *) echo "gpu-check: unknown argument $1 (see --help)" >&2; exit 2 ;;
    esac
    shift
done
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp} VIBROBED_REQUIRE_GPU=1 CARGO_TERM_COLOR=never
cargo build --release --quiet
bin=target/release/vibrobed
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# the adapter: named, else the first hardware one (any with --quick)
"$bin" adapters > "$work/adapters" 2>&1 || { cat "$work/adapters" >&2; exit 1; }
if [ -n "$adapter" ]; then
    line=$(grep -i -m1 -F -- "$adapter" "$work/adapters" || true)
elif [ $quick = 1 ]; then
    line=$(head -n1 "$work/adapters")
else
    line=$(grep -v -m1 ', Cpu, ' "$work/adapters" || true)
fi
if [ -z "$line" ]; then
    echo "gpu-check: no ${adapter:-hardware} adapter among:" >&2
    cat "$work/adapters" >&2
    exit 1
fi
name=${line%% (*}
export WGPU_ADAPTER_NAME=$name
echo "gpu-check: $line"
mode=full
[ $quick = 1 ] && mode=quick

section() { echo; echo "== $*"; }
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }
results=$work/results.md
: > "$results"
row() { echo "| $1 | $2 | $3 | $4 |" >> "$results"; }
# a figure against its target: "yes" when it meets it (ge: at least, le: at most)
meets() {
    awk -v x="$1" -v t="$3" -v how="$2" 'BEGIN {
        if (x == "" || x == "-") { print "not measured"; exit }
        ok = (how == "ge") ? (x + 0 >= t + 0) : (x + 0 <= t + 0); print ok ? "yes" : "no" }'
}

# 1. the GPU tests, with dispatches as long as the executor takes (the cut on a software
#    adapter, up to 256 steps on hardware)
section "tests"
t0=$(date +%s.%N)
if [ $quick = 1 ]; then
    tests=(--test fused -- a_4000 without_the_budget a_gas_solve a_bed_too_large)
else
    tests=(--test fused --test gpu -- --include-ignored)
fi
if [ $skip_tests = 1 ]; then
    echo "skipped (--skip-tests)"
    row "GPU tests (${tests[*]})" "skipped (--skip-tests)" "all pass" ""
else
    if cargo test --release "${tests[@]}" 2>&1 | tee "$work/tests.log" | grep -E '^test |test result'; then
        verdict=passed
    else
        verdict=FAILED
    fi
    passed=$(awk '/^test result/ { p += $4; f += $6 } END { printf "%d passed, %d failed", p, f }' "$work/tests.log")
    row "GPU tests (${tests[*]})" "$verdict: $passed in $(elapsed "$t0") s" "all pass" "$([ $verdict = passed ] && echo yes || echo no)"
fi

# 2. one 1000-particle bed: both executors side by side, with their dispatches per step
section "one bed of 1000 particles"
budget=2e7; [ $quick = 1 ] && budget=2e5
"$bin" bench --backend gpu --adapter "$name" --gpu-only --no-air --sizes 1000 --budget $budget \
    | tee "$work/bench1.log"
one=$(awk '/^gpu fused .* shaken/ { print $(NF-3) }' "$work/bench1.log" | head -n1)
passes1=$(awk '/^gpu passes .* shaken/ { print $(NF-3) }' "$work/bench1.log" | head -n1)
row "one 1000-particle bed, shaken, fused (particle-steps/s)" "${one:--}" "≥ 3e8" "$(meets "$one" ge 3e8)"
row "the same, passes" "${passes1:--}" "" ""

# 3. ensembles of beds of 1000 particles (fused), as one ensemble against one after another
section "ensembles"
if [ $quick = 1 ]; then sizes_e="4 16"; steps_e=100; big=16; else sizes_e="64 256 1024"; steps_e=2000; big=256; fi
for r in $sizes_e; do
    "$bin" bench --backend gpu --adapter "$name" --gpu-only --gpu-step fused --ensemble "$r" \
        --ensemble-steps $steps_e | tee "$work/ens-$r.log"
    rate=$(sed -n 's/^GPU fused: as one ensemble [0-9.]* s (\([0-9.e+-]*\) particle-steps\/s).*/\1/p' "$work/ens-$r.log")
    if [ "$r" = "$big" ] && [ $quick = 0 ]; then
        row "$r beds of 1000 in one ensemble (particle-steps/s in all)" "${rate:--}" "≥ 1e10" "$(meets "$rate" ge 1e10)"
    else
        row "$r beds of 1000 in one ensemble (particle-steps/s in all)" "${rate:--}" "" ""
    fi
done

# 4. large beds on the passes executor
section "large beds (passes)"
if [ $quick = 1 ]; then sizes_b=2000,4000; budget_b=1e5; else sizes_b=10000,100000,1000000; budget_b=2e7; fi
"$bin" bench --backend gpu --adapter "$name" --gpu-only --no-air --gpu-step passes \
    --sizes $sizes_b --budget $budget_b | tee "$work/big.log"
while read -r n rate; do
    row "bed of $n particles, shaken, passes (particle-steps/s)" "$rate" "" ""
done < <(awk '/^gpu passes .* shaken/ { print $5, $(NF-3) }' "$work/big.log")

# 5. Mixture A with air: one simulated second (--quick: 5 ms after 4 ms of settling)
section "Mixture A with air"
scenario=scenarios/mixture-a.toml duration=1
if [ $quick = 1 ]; then
    scenario=$work/mixture-a-short.toml duration=0.005
    sed 's/^max_time = .*/max_time = 0.004/' scenarios/mixture-a.toml > "$scenario"
fi
t0=$(date +%s.%N)
"$bin" run "$scenario" --backend gpu --adapter "$name" --duration $duration --quiet --out "$work/mixture-a"
wall=$(elapsed "$t0")
json_number() { grep -o "\"$1\": *[0-9.eE+-]*" "$2" | head -n1 | sed 's/.*: *//'; }
steps=$(json_number steps "$work/mixture-a/run.json")
pps=$(json_number particle_steps_per_second "$work/mixture-a/run.json")
shake=$(awk -v s="$steps" -v r="$pps" 'BEGIN { printf "%.2f", s * 1000 / r }')
row "Mixture A with air, $duration s shaken: whole run (s, fill and settling included)" "$wall" "" ""
row "the same, its shaking (s)" "$shake" "≤ $(awk -v d=$duration 'BEGIN { print 2 * d }')" "$(meets "$shake" le "$(awk -v d=$duration 'BEGIN { print 2 * d }')")"

# 6. a 4000-particle bed with air in a 100 mm wide cell, by both executors: the same bytes
#    (--quick: 2 ms of settling and 4 ms of shaking, about 2300 steps, 5 series rows; else 4 and 10 ms)
section "4000 particles with air, fused against passes"
settle4=0.004 shake4=0.01
[ $quick = 1 ] && settle4=0.002 shake4=0.004
sed -e 's/^width = .*/width = 0.1/' -e 's/^count = .*/count = 4000/' -e "s/^max_time = .*/max_time = $settle4/" \
    scenarios/mixture-a.toml > "$work/mixture-a-4000.toml"
for step in fused passes; do
    "$bin" run "$work/mixture-a-4000.toml" --backend gpu --adapter "$name" --gpu-step $step \
        --duration $shake4 --quiet --out "$work/a4000-$step" 2>&1 | grep -v '^note:' || true
done
if cmp -s "$work/a4000-fused/series.csv" "$work/a4000-passes/series.csv" \
    && diff -rq "$work/a4000-fused/snapshots" "$work/a4000-passes/snapshots" > /dev/null; then
    same=identical
else
    same=DIFFER
fi
rows=$(($(wc -l < "$work/a4000-fused/series.csv") - 1))
row "4000 particles with air, $shake4 s: series.csv ($rows rows) and snapshots, fused against passes" "$same" "identical" "$([ $same = identical ] && echo yes || echo no)"

# 7. the completion check on this adapter: VIBROBED_TEST_FUSED_CUT stops each fused dispatch
#    after 5 steps, as a spent loop budget would on a software adapter; the run must stop
#    with the completion error (exit 1), never finish with a silently short bed
section "the completion check, forced by VIBROBED_TEST_FUSED_CUT=5"
code=0
VIBROBED_TEST_FUSED_CUT=5 "$bin" run scenarios/mixture-a-vacuum.toml --backend gpu --adapter "$name" \
    --gpu-step fused --duration 0.002 --quiet --out "$work/cut" > "$work/cut.log" 2>&1 || code=$?
grep -v '^note:' "$work/cut.log" | head -n 3
if [ $code = 1 ] && grep -q 'fused step stopped short' "$work/cut.log"; then stopped=stopped; else stopped="not stopped (exit $code)"; fi
row "a fused dispatch cut short by VIBROBED_TEST_FUSED_CUT=5: the run" "$stopped" "stopped" "$([ "$stopped" = stopped ] && echo yes || echo no)"

# the report
{
    echo "# GPU check ($mode)"
    echo
    echo "- adapter: $line"
    echo "- date: $(date -u +%Y-%m-%d), vibrobed $(git describe --always --dirty 2>/dev/null || echo unknown)"
    echo "- machine: $(nproc) logical CPUs"
    echo
    echo "| what | measured | target | met |"
    echo "|---|---|---|---|"
    cat "$results"
} > "$out"
section "report ($out)"
cat "$out"
# the checks must hold; the speed targets are reported beside their figures
if grep -E '^\| (GPU tests|4000 particles|a fused dispatch cut)' "$out" | grep -q '| no |$'; then
    echo "gpu-check: FAILED" >&2
    exit 1
fi
