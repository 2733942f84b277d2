#!/usr/bin/env bash
# Set up and run brickplan on its embedded defaults: builds the `brickplan`
# tool, checks it on the example shape (plans assets/shapes/stairs.json with
# the full mask and checks the plan), builds the web app into frontend/dist
# (installing the wasm32 target and wasm-bindgen-cli when missing), then
# starts the server with the REST API and the web app and prints its URL.
# Data goes to ./brickplan-data. Environment: BRICKPLAN_ADDR (default
# 127.0.0.1:8080), BRICKPLAN_DATA; BRICKPLAN_NO_WEB=1 skips the web build.
# Ctrl+C stops it.
set -euo pipefail
cd "$(dirname "$0")"
cargo build --release -p brickplan-backend
./target/release/brickplan plan assets/shapes/stairs.json -o target/plan.json
./target/release/brickplan check assets/shapes/stairs.json target/plan.json
if [[ "${BRICKPLAN_NO_WEB:-}" != 1 ]]; then
    frontend/build.sh
fi
exec ./target/release/brickplan serve \
    --addr "${BRICKPLAN_ADDR:-127.0.0.1:8080}" \
    --data "${BRICKPLAN_DATA:-brickplan-data}" \
    --web frontend/dist
