#!/usr/bin/env bash
# The browser build: compiles web/ (on the core crate, which has no operating system beneath
# it; on the page's WebGPU) to wasm, binds it with wasm-bindgen and writes the static page to web/dist/.
#   scripts/web.sh          build web/dist/ (needs the wasm32-unknown-unknown target and
#                           wasm-bindgen-cli of the version web/Cargo.toml pins; see web/README.md)
#   scripts/web.sh serve    build, then serve web/dist/ on http://localhost:${PORT:-8080}/
set -euo pipefail
cd "$(dirname "$0")/.."
want=$(sed -n 's/^wasm-bindgen = "=\(.*\)"/\1/p' web/Cargo.toml)
if ! command -v wasm-bindgen >/dev/null; then
    echo "error: wasm-bindgen is not installed; cargo install wasm-bindgen-cli --version $want --no-default-features" >&2
    exit 1
fi
have=$(wasm-bindgen --version | awk '{print $2}')
if [ "$have" != "$want" ]; then
    echo "error: wasm-bindgen $have is installed; web/Cargo.toml pins $want: cargo install wasm-bindgen-cli --version $want --no-default-features" >&2
    exit 1
fi
(cd web && cargo build --release --target wasm32-unknown-unknown)
rm -rf web/dist
mkdir -p web/dist
wasm-bindgen --target web --no-typescript --out-dir web/dist \
    web/target/wasm32-unknown-unknown/release/vibrobed_web.wasm
cp web/www/index.html web/www/main.js web/dist/
echo "web/dist/: $(du -sh web/dist | cut -f1) (index.html, main.js, vibrobed_web.js, vibrobed_web_bg.wasm)"
if [ "${1:-}" = serve ]; then
    port=${PORT:-8080}
    echo "serving web/dist/ on http://localhost:$port/ (Ctrl-C stops)"
    exec python3 -m http.server "$port" --bind 127.0.0.1 --directory web/dist
fi
