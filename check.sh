#!/usr/bin/env bash
# The one gate, run by CI (through .ci/run) and by developers before they push:
# formatting, lints, every test, the wasm32 builds of the shared crate and the
# web app, the web app in headless Chromium, and a short run of every fuzz
# target, schemathesis against the real server, a short soak, and the
# scale-out scenario on a private PostgreSQL server. It installs
# what it needs (rustfmt, clippy, the wasm32 target, wasm-bindgen-cli,
# Chromium, schemathesis, PostgreSQL, the nightly toolchain and cargo-fuzz).
set -euo pipefail
cd "$(dirname "$0")"

step() { printf '\n== %s\n' "$*"; }

step "toolchain components"
if command -v rustup >/dev/null 2>&1; then
    rustup component add rustfmt clippy >/dev/null 2>&1 || true
    rustup target list --installed | grep -qx wasm32-unknown-unknown \
        || rustup target add wasm32-unknown-unknown
fi

step "cargo fmt"
cargo fmt --all -- --check

step "cargo clippy (native, all targets)"
cargo clippy --workspace --all-targets -- -D warnings

step "a private PostgreSQL server (the store's tests and the scale-out scenario)"
# BRICKPLAN_TEST_DATABASE=postgres://… uses a server you have instead.
if [ -z "${BRICKPLAN_TEST_DATABASE:-}" ]; then
    pgdir=$(mktemp -d "${TMPDIR:-/tmp}/brickplan-pg.XXXXXX")
    BRICKPLAN_TEST_DATABASE=$(tests/scripts/postgres.sh start "$pgdir/db")
    export BRICKPLAN_TEST_DATABASE
    trap 'tests/scripts/postgres.sh stop "$pgdir/db"; rm -rf "$pgdir"' EXIT
fi
echo "$BRICKPLAN_TEST_DATABASE"

step "cargo test"
cargo test --workspace

step "cargo clippy (wasm32: shared and the web app)"
cargo clippy -p brickplan-shared -p brickplan-frontend --target wasm32-unknown-unknown -- -D warnings

step "web app bundle (wasm32 build, dev profile) and the browser test"
# build.sh installs wasm-bindgen-cli at the locked version when missing; its
# wasm32 build of the web app compiles the shared crate for wasm32 too.
frontend/build.sh --dev
tests/scripts/browser-deps.sh
# --workspace: the same feature set as `cargo test --workspace`, so nothing is
# compiled again but the test itself.
cargo test --workspace --test browser -- --ignored

step "schemathesis against the real server (every phase and check)"
# The OpenAPI document's rules (server/api/rules.rs) against what the server
# does; installs schemathesis (PyPI) into target/schemathesis-venv.
tests/scripts/schemathesis.sh

step "soak: mixed traffic, kill -9 and restart, acknowledged writes checked (1 min)"
# `cargo run -p brickplan-e2e --bin soak -- --minutes 30` for a long run.
cargo run -q -p brickplan-e2e --bin soak -- --minutes 1 --kill-every 10

step "scale-out: 2 servers, 3 workers, kill -9 and restarts on PostgreSQL"
# On the gate's private server (above; tests/scripts/postgres.sh installs
# PostgreSQL when missing). Every job must end exactly once with its result.
cargo build -q -p brickplan-backend --bin brickplan
cargo run -q -p brickplan-e2e --bin scale

step "benchmarks compile"
# Only the shared crate has benchmarks; naming it keeps the server's
# dependencies out of a second (release) build. `reference` adds the previous
# (Clarabel) analysis as the stability benchmark's baseline; Clarabel is a
# dev-dependency anyway, so the feature costs no extra crate.
cargo bench -p brickplan-shared --features reference --no-run

step "fuzz: every reader, the planner and the stability analysis (10 s each)"
# Coverage-guided (cargo fuzz, libFuzzer, nightly) from the committed seed
# corpus; a crash, panic, hang or memory blow-up fails the gate and leaves
# the input in fuzz/artifacts/. `fuzz/run.sh 600 TARGET` runs one longer.
fuzz/run.sh 10

# The target folders' size, so a CI log shows how much disk the gate needs.
du -sh target fuzz/target 2>/dev/null || true
printf '\nall checks passed\n'
