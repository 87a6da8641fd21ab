#!/usr/bin/env bash
# Byte-identity of a refactor: runs shipped scenarios for 0.05 s on the CPU backend with 1 and
# 2 threads and on the GPU backend (lavapipe or any adapter) and keeps, per run, the md5 of
# series.csv and of every snapshot and gas grid in order; and a small sweep (sweep.csv) and a
# run stopped and resumed, on each executor.
#   scripts/identity.sh record [BINARY] [EXECUTOR...]   every scenario with each executor
#       (cpu-1 cpu-2 gpu by default) into scripts/identity.md5, before a change
#   scripts/identity.sh check [BINARY] [PATTERN]    runs every (scenario, executor) the file
#       lists (those whose line matches the extended regex PATTERN) and compares, after the
#       change; exit 1 on a difference
# BINARY defaults to target/release/vibrobed (build it first: cargo build --release).
set -euo pipefail
cd "$(dirname "$0")/.."
mode=${1:-check}
bin=$(realpath "${2:-target/release/vibrobed}")
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# one run: prints "SCENARIO EXECUTOR MD5". A name "sweep:SCENARIO" runs a small sweep of it
# (2 x 2 points of 0.02 s) and sums sweep.csv; "resume:SCENARIO" runs it to 0.02 s with
# --stop-at, resumes it to 0.05 s and sums series.csv and the snapshots.
one() {
    local name=$1 exec=$2 backend threads dir sum kind scenario
    case $exec in
        cpu-1) backend=cpu threads=1 ;;
        cpu-2) backend=cpu threads=2 ;;
        gpu) backend=gpu threads=2 ;;
        *) echo "unknown executor $exec" >&2; exit 2 ;;
    esac
    kind=run scenario=$name
    case $name in
        sweep:*) kind=sweep scenario=${name#sweep:} ;;
        resume:*) kind=resume scenario=${name#resume:} ;;
    esac
    dir=$work/${scenario}-$kind-$exec
    fail() { echo "$name $exec failed:" >&2; cat "$work/err" >&2; exit 1; }
    case $kind in
        run)
            RAYON_NUM_THREADS=$threads "$bin" run "scenarios/$scenario.toml" --out "$dir" --duration 0.05 \
                --quiet --backend $backend > /dev/null 2> "$work/err" || fail ;;
        resume)
            RAYON_NUM_THREADS=$threads "$bin" run "scenarios/$scenario.toml" --out "$dir" --duration 0.05 \
                --stop-at 0.02 --quiet --backend $backend > /dev/null 2> "$work/err" || fail
            RAYON_NUM_THREADS=$threads "$bin" resume "$dir" --quiet > /dev/null 2> "$work/err" || fail ;;
        sweep)
            RAYON_NUM_THREADS=$threads "$bin" sweep "scenarios/$scenario.toml" --frequency 30:45:15 \
                --gamma 2:3:1 --duration 0.02 --threads $threads --backend $backend --out "$dir" --quiet \
                > /dev/null 2> "$work/err" || fail ;;
    esac
    if [ $kind = sweep ]; then
        sum=$(md5sum < "$dir/sweep.csv" | cut -d' ' -f1)
    else
        sum=$(cd "$dir" && { echo series.csv; ls snapshots | sort | sed 's|^|snapshots/|'; } \
            | xargs cat | md5sum | cut -d' ' -f1)
    fi
    rm -rf "$dir"
    echo "$name $exec $sum"
}

case $mode in
    record)
        shift $(( $# >= 2 ? 2 : $# ))
        executors=${*:-cpu-1 cpu-2 gpu}
        : > "$work/identity.md5"
        for f in scenarios/*.toml; do
            for exec in $executors; do
                one "$(basename "$f" .toml)" "$exec" | tee -a "$work/identity.md5"
            done
        done
        for extra in sweep:mixture-c-200-45hz-g2.25 resume:mixture-a; do
            for exec in $executors; do
                one "$extra" "$exec" | tee -a "$work/identity.md5"
            done
        done
        cp "$work/identity.md5" scripts/identity.md5
        echo "recorded $(wc -l < scripts/identity.md5) runs in scripts/identity.md5" ;;
    check)
        differ=0 runs=0
        while read -r name exec want; do
            got=$(one "$name" "$exec" | cut -d' ' -f3)
            runs=$((runs + 1))
            if [ "$got" = "$want" ]; then echo "$name $exec identical"; else echo "$name $exec DIFFERS"; differ=1; fi
        done < <(grep -E -- "${3:-.}" scripts/identity.md5)
        # a pattern that matches no line checks nothing: an error, not a pass
        [ $runs -gt 0 ] || { echo "no line of scripts/identity.md5 matches ${3:-.}" >&2; exit 1; }
        [ $differ = 0 ] && echo "all $runs runs byte-identical" || { echo "outputs differ"; exit 1; } ;;
    *) echo "usage: $0 record [BINARY] [EXECUTOR...] | check [BINARY] [PATTERN]"; exit 2 ;;
esac
