#!/usr/bin/env bash
# Runs every fuzz target for SECONDS each (default 20) from the committed
# seed corpus (fuzz/corpus/<target>; what a run finds goes to a scratch
# folder, so the tree is not changed). A crash, a panic, an input that takes
# over 10 s or a run over 2 GB fails it; libFuzzer writes the input that did
# it to fuzz/artifacts/<target>/. Needs the nightly toolchain and cargo-fuzz,
# which it installs when missing.
#   fuzz/run.sh              # the gate's short run
#   fuzz/run.sh 600 planner  # a longer run of one target
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-20}"
shift || true
targets=("$@")
if [ ${#targets[@]} -eq 0 ]; then
    targets=(shape plan library policy documents vox ldraw planner stability instructions)
fi
if ! rustup toolchain list | grep -q '^nightly'; then
    rustup toolchain install nightly --profile minimal
fi
if ! cargo fuzz --version >/dev/null 2>&1; then
    cargo install cargo-fuzz --locked
fi
cargo +nightly fuzz build -O
scratch="$(mktemp -d)"
trap 'rm -rf "$scratch"' EXIT
for t in "${targets[@]}"; do
    mkdir -p "$scratch/$t"
    printf '\n== fuzz %s (%s s)\n' "$t" "$seconds"
    cargo +nightly fuzz run -O "$t" "$scratch/$t" "fuzz/corpus/$t" -- \
        -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -max_len=65536 \
        -print_final_stats=1 2>&1 | grep -E '^(#[0-9]+ *(DONE|INITED)|stat::number_of_executed_units|==[0-9]+==|SUMMARY|thread .* panicked|Test unit written)' || true
    if [ -n "$(ls -A "fuzz/artifacts/$t" 2>/dev/null)" ]; then
        echo "fuzz $t: found a failing input in fuzz/artifacts/$t" >&2
        exit 1
    fi
done
printf '\nfuzz: every target ran %s s without a failure\n' "$seconds"
