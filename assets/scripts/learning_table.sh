#!/usr/bin/env bash
# The learning rows of the success table: generalist policies trained on
# generated shapes (seed 4242: none of them is in an evaluation set) and
# evaluated on the four benchmark sets, beside the training-free search.
#
#   assets/scripts/learning_table.sh OUT_DIR [STEPS [VANILLA_STEPS]]
#
# Needs the release binary (cargo build --release -p brickplan-backend).
# Rows: vanilla RL (no mask, PPO only), PPO + full mask without a warm start,
# and for each mask a warm start imitating the search planner under that mask
# (30 epochs) followed by PPO with the mask. Vanilla RL's candidates are every
# placement of the workspace (thousands per step, so its PPO update costs about
# 12 s against 0.1 s with a mask): it trains for VANILLA_STEPS (default 4096,
# some 3,500 episodes, nearly all ending at their first step). On 2 cores the
# whole script takes about 15 min.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${BRICKPLAN:-$here/../../target/release/brickplan}"
out="${1:?usage: learning_table.sh OUT_DIR [STEPS]}"
steps="${2:-20000}"
vanilla_steps="${3:-4096}"
mkdir -p "$out"
train="$out/trainset"
rm -rf "$train"
"$bin" generate --count 200 --max-steps 30 --seed 4242 --prefix train -o "$train" >/dev/null
run() {
    local name="$1" n="$2"
    shift 2
    echo "== $name"
    "$bin" train "$train" --network generalist --steps "$n" --no-early-stop \
        -o "$out/$name.json" --curve "$out/$name.csv" "$@"
}
run vanilla "$vanilla_steps" --mask none
run ppo-full "$steps" --mask full
for m in intuitive operable heuristic full; do
    run "warm-$m" "$steps" --mask "$m" --warm-start 30
done
b="$here/../benchmarks"
policies=()
for p in vanilla ppo-full warm-intuitive warm-operable warm-heuristic warm-full; do
    policies+=(--policy "$out/$p.json")
done
"$bin" eval "$b/handmade" "$b/hard" "$b/selfsup" "$b/stablelego" --planner search --mask full \
    "${policies[@]}" --out "$out/eval" | sed -n '/## Success/,/## Failures/p'
