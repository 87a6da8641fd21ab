#!/usr/bin/env bash
# The browser build, tested in a real browser: serves web/dist/ (scripts/web.sh builds it),
# loads the page's test mode in headless chromium on SwiftShader's WebGPU and compares its
# console line with `vibrobed run` of the same scenario, seed and steps on the CPU backend
# (scripts/web_check.py compare states the tolerances): Mixture C of 200 in vacuum after its
# whole settling, and Mixture A with air, in vacuum and the partition cell from the fill (with
# air, GPU and CPU round the gas solve differently, and a whole settling ends a chunk apart).
# Before that: the DevTools client's framing (scripts/web_browser_test.py), every WGSL
# module through the browser's own compiler, and a bed over a limit refused with a message;
# after: every particle's position and velocity against the native run's last snapshot, the
# live page's controls driven over DevTools (scripts/web_controls.py: each control's effect), and
# a screenshot of the live page, each species' pixels against what the particle count predicts
# (within 20 %). About 3 minutes on 2 cores.
# usage: scripts/test-web.sh            (STEPS=2000 SEED=3 by default; VIBROBED=path/to/vibrobed)
set -euo pipefail
cd "$(dirname "$0")/.."
vb=${VIBROBED:-target/release/vibrobed}
steps=${STEPS:-2000}
seed=${SEED:-3}
[ -f web/dist/vibrobed_web_bg.wasm ] || { echo "error: web/dist/ is not built (scripts/web.sh)" >&2; exit 1; }
[ -x "$vb" ] || { echo "error: $vb is not built (cargo build --release)" >&2; exit 1; }
tmp=$(mktemp -d -t vibrobed-web-XXXXXX)
port=$(python3 -c 'import socket; s=socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])')
python3 -m http.server "$port" --bind 127.0.0.1 --directory web/dist > "$tmp/server.log" 2>&1 &
server=$!
trap 'kill $server 2>/dev/null; rm -rf "$tmp"' EXIT
url="http://127.0.0.1:$port/index.html"
# wait for the server (up to 10 s): a first navigation to a port not yet open fails the check
for _ in $(seq 50); do
    python3 -c 'import sys, urllib.request as u; u.urlopen(sys.argv[1], timeout=1)' "$url" 2>/dev/null && break
    sleep 0.2
done
export XDG_RUNTIME_DIR=${XDG_RUNTIME_DIR:-/tmp}
failed=0
# a field of the page's test line: field FILE KEY [KEY ...]
field() {
    python3 -c 'import json, sys
l = [x for x in open(sys.argv[1]) if x.startswith("vibrobed-web ")][0]
v = json.loads(l[len("vibrobed-web "):])
for k in sys.argv[2:]:
    v = v[k]
print(v)' "$@"
}
echo "== the DevTools client's framing"
python3 scripts/web_browser_test.py || { echo "FAIL: web_browser.py's framing"; failed=1; }
echo "== every WGSL module through the browser's own compiler"
python3 scripts/web_browser.py "$url?shaders=1" --wait vibrobed-web-shaders --timeout 120 > "$tmp/shaders.txt" || true
python3 scripts/web_check.py shaders "$tmp/shaders.txt" || { echo "FAIL: the shaders"; failed=1; }
echo "== a bed the adapter cannot hold: a message, not a hang"
python3 scripts/web_browser.py "$url?test=mixture-a&steps=1&buffer_limit=65536" --wait vibrobed-web --timeout 120 > "$tmp/big.txt" || true
python3 scripts/web_check.py refused "$tmp/big.txt" || { echo "FAIL: the large bed"; failed=1; }
# Mixture C of 200 in vacuum settles as the run does; Mixture A with air, Mixture A in vacuum
# and the partition cell start shaking from the fill (settle.max_time = 0 on both sides)
for case in ${WEB_CASES:-mixture-c-200-45hz-g2.25-vacuum:settle mixture-a:fill mixture-a-vacuum:fill partition-cell-45hz-g2.25:fill}; do
    scen=${case%%:*}; how=${case##*:}
    echo "== $scen, seed $seed, $steps steps after $( [ "$how" = settle ] && echo settling || echo "the fill, unsettled")"
    query="test=$scen&steps=$steps&seed=$seed"
    sed "s/^seed = 1\b/seed = $seed/" "scenarios/$scen.toml" > "$tmp/$scen.toml"
    if [ "$how" = fill ]; then
        query="$query&settle=0"
        sed -i "s/^max_time = .*/max_time = 0.0/" "$tmp/$scen.toml"
    fi
    start=$(date +%s)
    if ! python3 scripts/web_browser.py "$url?$query" --wait vibrobed-web --timeout 600 > "$tmp/$scen.web"; then
        cat "$tmp/$scen.web"; echo "FAIL: the page's test mode gave no result"; failed=1; continue
    fi
    echo "browser: $(( $(date +%s) - start )) s"
    dt=$(field "$tmp/$scen.web" dt)
    duration=$(python3 -c "print(($steps - 0.5) * $dt)")
    "$vb" run "$tmp/$scen.toml" --backend cpu --duration "$duration" --out "$tmp/$scen" --quiet > "$tmp/$scen.native" 2>&1 \
        || { cat "$tmp/$scen.native"; echo "FAIL: the native run"; failed=1; continue; }
    # every particle at the page's early step (500): a native run of as many steps
    early=$(field "$tmp/$scen.web" early steps)
    "$vb" run "$tmp/$scen.toml" --backend cpu --duration "$(python3 -c "print(($early - 0.5) * $dt)")" \
        --out "$tmp/$scen-early" --quiet > "$tmp/$scen.native-early" 2>&1 \
        || { cat "$tmp/$scen.native-early"; echo "FAIL: the native run of $early steps"; failed=1; continue; }
    python3 scripts/web_check.py compare "$tmp/$scen.web" "$tmp/$scen" "$tmp/$scen-early" || { echo "FAIL: $scen"; failed=1; }
done
echo "== the live page's controls: Γ and f sliders, pause, air, reset"
python3 scripts/web_controls.py "$url" || { echo "FAIL: the controls"; failed=1; }
echo "== the live page's screenshot (mixture-a)"
if python3 scripts/web_browser.py "$url?scenario=mixture-a&spf=512" --wait vibrobed-web-drawn \
    --screenshot "$tmp/live.png" --after vibrobed-web-drawn --settle 0.2 --timeout 600 > "$tmp/live.txt"; then
    python3 scripts/web_check.py pixels "$tmp/live.txt" "$tmp/live.png" || { echo "FAIL: the screenshot"; failed=1; }
    [ -n "${SHOT:-}" ] && cp "$tmp/live.png" "$SHOT"
else
    cat "$tmp/live.txt"; echo "FAIL: the live page drew nothing"; failed=1
fi
[ $failed = 0 ] && echo "web: every check passed" || { echo "web: some checks FAILED"; exit 1; }
