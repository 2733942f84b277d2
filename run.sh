#!/usr/bin/env bash
# Set up and run brickplan on its embedded defaults: builds the `brickplan`
# tool, plans the example shape (assets/shapes/stairs.json) with the full mask,
# prints the plan, and checks it. Pass another shape as the first argument.
set -euo pipefail
cd "$(dirname "$0")"
shape="${1:-assets/shapes/stairs.json}"
cargo build --release -p brickplan-backend
./target/release/brickplan plan "$shape" -o target/plan.json
cat target/plan.json
./target/release/brickplan check "$shape" target/plan.json
