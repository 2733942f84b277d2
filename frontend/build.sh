#!/usr/bin/env bash
# Builds the web app into frontend/dist/ (index.html, worker.js, the JS glue
# and the .wasm), which `brickplan serve` serves at /.
#
#   frontend/build.sh           release build (what users get: the `web`
#                               profile, optimised for size with LTO)
#   frontend/build.sh --dev     the dev profile's build (what check.sh has
#                               already compiled; used by the browser test)
#
# Installs what it needs: the wasm32 target and wasm-bindgen-cli at the
# version Cargo.lock pins for the wasm-bindgen crate.
set -euo pipefail
cd "$(dirname "$0")/.."

profile=web
flag=(--profile web)
bindgen=(--remove-name-section)
if [[ "${1:-}" == "--dev" ]]; then
    profile=debug
    flag=()
    bindgen=()
fi

if command -v rustup >/dev/null 2>&1; then
    rustup target list --installed | grep -qx wasm32-unknown-unknown \
        || rustup target add wasm32-unknown-unknown
fi

want=$(awk '/^name = "wasm-bindgen"$/ { getline; gsub(/version = |"/, ""); print; exit }' Cargo.lock)
have=$(wasm-bindgen --version 2>/dev/null | awk '{print $2}' || true)
if [[ "$have" != "$want" ]]; then
    echo "installing wasm-bindgen-cli $want (found: ${have:-none})"
    # Without --locked: its lock file asks for crates this registry lacks.
    # --force: cargo may still list a binary that is gone or another version.
    cargo install --force wasm-bindgen-cli --version "=$want"
fi

cargo build -p brickplan-frontend --lib --target wasm32-unknown-unknown "${flag[@]}"

out=frontend/dist
rm -rf "$out"
mkdir -p "$out"
wasm-bindgen --target web --no-typescript "${bindgen[@]}" --out-dir "$out" \
    "target/wasm32-unknown-unknown/$profile/brickplan_frontend.wasm"
cp frontend/index.html frontend/worker.js "$out/"

wasm="$out/brickplan_frontend_bg.wasm"
raw=$(wc -c <"$wasm")
gz=$(gzip -9 -c "$wasm" | wc -c)
echo "built $out ($profile): wasm $((raw / 1024)) KiB raw, $((gz / 1024)) KiB gzip"
