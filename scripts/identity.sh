#!/usr/bin/env bash
# Byte-identity of a refactor: runs shipped scenarios for 0.05 s on the CPU backend with 1 and
# 2 threads and on the GPU backend (lavapipe or any adapter) and keeps, per run, the md5 of
# series.csv and of every snapshot and gas grid in order.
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

# one run: prints "SCENARIO EXECUTOR MD5"
one() {
    local name=$1 exec=$2 backend threads dir sum
    case $exec in
        cpu-1) backend=cpu threads=1 ;;
        cpu-2) backend=cpu threads=2 ;;
        gpu) backend=gpu threads=2 ;;
        *) echo "unknown executor $exec" >&2; exit 2 ;;
    esac
    dir=$work/$name-$exec
    RAYON_NUM_THREADS=$threads "$bin" run "scenarios/$name.toml" --out "$dir" --duration 0.05 \
        --quiet --backend $backend > /dev/null 2> "$work/err" \
        || { echo "$name $exec failed:" >&2; cat "$work/err" >&2; exit 1; }
    sum=$(cd "$dir" && { echo series.csv; ls snapshots | sort | sed 's|^|snapshots/|'; } \
        | xargs cat | md5sum | cut -d' ' -f1)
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
        cp "$work/identity.md5" scripts/identity.md5
        echo "recorded $(wc -l < scripts/identity.md5) runs in scripts/identity.md5" ;;
    check)
        differ=0 runs=0
        while read -r name exec want; do
            got=$(one "$name" "$exec" | cut -d' ' -f3)
            runs=$((runs + 1))
            if [ "$got" = "$want" ]; then echo "$name $exec identical"; else echo "$name $exec DIFFERS"; differ=1; fi
        done < <(grep -E -- "${3:-.}" scripts/identity.md5)
        [ $differ = 0 ] && echo "all $runs runs byte-identical" || { echo "outputs differ"; exit 1; } ;;
    *) echo "usage: $0 record [BINARY] [EXECUTOR...] | check [BINARY] [PATTERN]"; exit 2 ;;
esac
