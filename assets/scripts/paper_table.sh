#!/usr/bin/env bash
# The paper's success table, every row, on the four evaluation sets:
#   search + full (ours, training-free),
#   MCTS + each of the paper's four masks, at a stated budget,
#   RL per shape: the paper network trained on each shape under each mask,
#   and vanilla RL (no mask); and RL + full with the dead-end lookahead
#   (ours, beyond the paper: training and deployment also mask out every
#   action after which the target can no longer be completed),
#   the generalist (ours, beyond the paper): one policy for any shape, a warm
#   start imitating the search planner on 200 generated shapes (seed 4242,
#   none in an evaluation set), then PPO with the full mask,
# each plan re-checked with the full mask. Writes OUT/report.md (the rows
# beside the paper's reported figures) and each run's report under OUT/.
#
#   assets/scripts/paper_table.sh OUT [SAMPLE]
#
# SAMPLE (default 30): shapes taken from each of the large sets (selfsup,
# hard; the first SAMPLE by name); handmade and stablelego are used whole.
# Budgets, from the environment:
#   MCTS_ITERATIONS (default 200) rollouts per decision, MCTS_SECONDS (default
#   60) per shape; or MCTS_STEP_SECONDS per decision (the paper's regime:
#   MCTS_STEP_SECONDS=15 MCTS_ITERATIONS=1000000, a shape's limit then 15 s
#   times its step limit: hours per set on 2 cores);
#   RL_STEPS (default 200000) environment steps and RL_SECONDS (default 120)
#   of training per shape, stopping once the policy builds the shape;
#   GENERALIST_STEPS (default 20000) of the generalist's PPO, or GENERALIST
#   the path of a generalist policy to use instead of training one.
# Needs the release binary (cargo build --release -p brickplan-backend).
# Worst case on 2 cores with the defaults: about (shapes × (4 × 60 + 6 × 120)
# / 2) seconds; the training of most shapes stops early.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${BRICKPLAN:-$here/../../target/release/brickplan}"
out="${1:?usage: paper_table.sh OUT [SAMPLE]}"
sample="${2:-30}"
mcts_iterations="${MCTS_ITERATIONS:-200}"
mcts_seconds="${MCTS_SECONDS:-60}"
rl_steps="${RL_STEPS:-200000}"
rl_seconds="${RL_SECONDS:-120}"
generalist_steps="${GENERALIST_STEPS:-20000}"
b="$here/../benchmarks"
mkdir -p "$out/sets"
sets=()
for s in handmade stablelego selfsup hard; do
    dir="$out/sets/$s"
    rm -rf "$dir"
    mkdir -p "$dir"
    case "$s" in
        selfsup | hard) n="$sample" ;;
        *) n=100000 ;;
    esac
    # awk reads to the end (head would close the pipe early: under pipefail
    # sort's SIGPIPE failed the script at random).
    find "$b/$s" -maxdepth 1 -name '*.json' ! -name '*.plan.json' | sort | awk -v n="$n" 'NR <= n' |
        while read -r f; do cp "$f" "$dir/"; done
    sets+=("$dir")
done
started=$(date +%s)
echo "== search + full"
"$bin" eval "${sets[@]}" --planner search --mask full --out "$out/search" >/dev/null
if [ -n "${MCTS_STEP_SECONDS:-}" ]; then
    mcts_budget=(--step-seconds "$MCTS_STEP_SECONDS")
    mcts_said="$mcts_iterations rollouts or $MCTS_STEP_SECONDS s per decision"
else
    mcts_budget=(--time-limit "$mcts_seconds")
    mcts_said="$mcts_iterations rollouts per decision, $mcts_seconds s per shape"
fi
echo "== MCTS + each mask: $mcts_said"
"$bin" eval "${sets[@]}" --planner mcts --mask all --iterations "$mcts_iterations" \
    "${mcts_budget[@]}" --out "$out/mcts" >/dev/null
echo "== RL per shape + each mask, and vanilla RL: $rl_steps steps or $rl_seconds s of training per shape"
"$bin" eval "${sets[@]}" --planner rl --mask all,none --train-steps "$rl_steps" \
    --train-seconds "$rl_seconds" --out "$out/rl" >/dev/null
echo "== RL per shape + full mask and the dead-end lookahead, in training and deployment (ours)"
"$bin" eval "${sets[@]}" --planner rl --mask full --lookahead --train-steps "$rl_steps" \
    --train-seconds "$rl_seconds" --out "$out/rl_lookahead" >/dev/null
if [ -n "${GENERALIST:-}" ]; then
    echo "== the generalist: $GENERALIST"
    generalist="$GENERALIST"
else
    echo "== the generalist: trained on 200 generated shapes, warm start + $generalist_steps PPO steps"
    "$bin" generate --count 200 --max-steps 30 --seed 4242 --prefix train -o "$out/trainset" >/dev/null
    generalist="$out/generalist.json"
    "$bin" train "$out/trainset" --network generalist --mask full --warm-start 30 \
        --steps "$generalist_steps" --no-early-stop -o "$generalist" >/dev/null
fi
"$bin" eval "${sets[@]}" --policy "$generalist" --out "$out/generalist" >/dev/null
took=$(( $(date +%s) - started ))
tries=$(grep -o '"deploy_tries": *[0-9]*' "$out/rl/report.json" | grep -o '[0-9]*$')
{
    echo "# The paper's table, re-run"
    echo
    echo "Machine: $(nproc) cores, $(uname -m); took ${took} s. Sets: handmade and stablelego whole,"
    echo "the first $sample shapes of selfsup and hard. Every plan is re-checked with the full mask."
    echo
    echo "- MCTS: $mcts_said."
    echo "- RL: the paper network trained on each shape (over its bounding box) for at most $rl_steps"
    echo "  steps or $rl_seconds s, stopping once it builds the shape; deployed by maximum likelihood,"
    echo "  then by up to $tries rollouts sampled from the policy. rl_lookahead (ours): the same, with"
    echo "  every action after which the target can no longer be completed (a voxel no brick can"
    echo "  cover, or a region whose last brick could not be pressed) masked out in training and"
    echo "  deployment alike."
    echo "- The generalist: ${GENERALIST:-trained here, warm start + $generalist_steps PPO steps}."
    echo
    echo "The seed paper reports RL + full mask (trained per shape) at 100 % on every set, and MCTS"
    echo "with its masks at 40 / 91.3 / 79 / 60 % with about 15 s per step."
    for run in search mcts rl rl_lookahead generalist; do
        echo
        echo "## $run"
        echo
        sed -n '/^## Success/,/^## Time per shape/p' "$out/$run/report.md" | grep '^|' |
            if [ "$run" = rl_lookahead ]; then
                sed 's/^| rl + full |/| rl + full, lookahead (ours) |/'
            else
                cat
            fi
    done
} >"$out/report.md"
cat "$out/report.md"
