#!/usr/bin/env bash
# Schemathesis (PyPI) against the real server: starts `brickplan serve` on a
# free port with an empty data folder, runs every phase (coverage, fuzzing,
# stateful, following the document's links) and every check on every
# operation of /api/v1/openapi.json, with the settings in
# tests/schemathesis/schemathesis.toml. Any failure, or a server panic, fails
# it. Installs schemathesis into target/schemathesis-venv when missing.
#   tests/scripts/schemathesis.sh           # the gate's run: 25 cases per operation, seed 1
#   tests/scripts/schemathesis.sh 300 $RANDOM   # a longer run with another seed
# Needs target/debug/brickplan (`cargo build -p brickplan-backend`).
set -euo pipefail
cd "$(dirname "$0")/../.."
examples="${1:-25}"
seed="${2:-1}"
version=4.32.5
venv="target/schemathesis-venv"
if ! "$venv/bin/schemathesis" --version 2>/dev/null | grep -q "$version"; then
    python3 -m venv "$venv"
    "$venv/bin/pip" install -q --disable-pip-version-check "schemathesis==$version"
fi
binary="target/debug/brickplan"
if [ ! -x "$binary" ]; then
    echo "schemathesis: $binary is missing: run cargo build -p brickplan-backend" >&2
    exit 2
fi
scratch="$(mktemp -d)"
server=""
cleanup() {
    if [ -n "$server" ]; then kill "$server" 2>/dev/null || true; wait "$server" 2>/dev/null || true; fi
    rm -rf "$scratch"
}
trap cleanup EXIT
RUST_LOG=warn "$binary" serve --addr 127.0.0.1:0 --data "$scratch/data" --web "$scratch/no-web-app" \
    --workers 2 >"$scratch/stdout" 2>"$scratch/stderr" &
server=$!
url=""
for _ in $(seq 100); do
    url="$(grep -o 'http://[0-9.:]*' "$scratch/stdout" 2>/dev/null | head -1 || true)"
    [ -n "$url" ] && break
    sleep 0.1
done
if [ -z "$url" ]; then
    echo "schemathesis: the server did not start" >&2
    cat "$scratch/stderr" >&2
    exit 1
fi
status=0
"$venv/bin/schemathesis" --config-file tests/schemathesis/schemathesis.toml run \
    "$url/api/v1/openapi.json" --checks all --max-examples "$examples" --seed "$seed" \
    --request-timeout 60 --no-color --generation-database none || status=$?
if grep -q "panicked" "$scratch/stderr"; then
    echo "schemathesis: the server panicked:" >&2
    grep -A5 "panicked" "$scratch/stderr" >&2
    status=1
fi
exit "$status"
