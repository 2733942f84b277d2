#!/usr/bin/env bash
# Regenerates the benchmark sets that are generated, and the witness plans of
# the designed ones. Run from anywhere; needs the `brickplan` binary built
# (cargo build --release -p brickplan-backend).
#
# - selfsup/: 150 shapes grown by `brickplan generate` (seed 2026, 1-30 steps),
#   each with the growing sequence as its witness.
# - hard/: generated shapes (seed 7) whose C_s is at least 0.6, with witnesses.
# - handmade/, stablelego/: designed by design_benchmarks.py; the witness of each is a
#   plan found by `brickplan plan` (generous time limit) and accepted by
#   `brickplan check`.
# - large/: real-size models designed by design_large.py (500-5,000 voxels; the
#   figure imported from its MagicaVoxel file), witnesses as above with the
#   limits that suit their size (one step per voxel, unlimited bricks).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bin="${BRICKPLAN:-$here/../../target/release/brickplan}"
python3 "$here/design_benchmarks.py"
python3 "$here/design_large.py"
"$bin" import "$here/../benchmarks/large/figure.vox" -o "$here/../benchmarks/large/figure.json" --name figure
cp "$here/../reference/stablelego_object_3.shape.json" "$here/../benchmarks/stablelego/object_3.json"
cp "$here/../reference/stablelego_object_4.shape.json" "$here/../benchmarks/stablelego/object_4.json"
cd "$here/../benchmarks"

rm -rf selfsup && "$bin" generate --count 150 --max-steps 30 --seed 2026 --prefix selfsup -o selfsup

pool="$(mktemp -d)"
"$bin" generate --count 400 --max-steps 30 --seed 7 --prefix hard -o "$pool" >/dev/null
rm -rf hard && mkdir hard
python3 - "$pool" <<'PY'
import json, shutil, sys, glob, os
pool = sys.argv[1]
kept = 0
for f in sorted(glob.glob(os.path.join(pool, "*.shape.json"))):
    v = set(map(tuple, json.load(open(f))["voxels"]))
    unsupported = sum(1 for (x, y, z) in v if any((x, y, w) not in v for w in range(z)))
    if len(v) >= 20 and unsupported / len(v) >= 0.6 and kept < 40:
        shutil.copy(f, "hard/")
        shutil.copy(f.replace(".shape.json", ".plan.json"), "hard/")
        kept += 1
print(f"hard: kept {kept} shapes with C_s >= 0.6")
PY
rm -rf "$pool"

for set in handmade stablelego large; do
  for shape in "$set"/*.json; do
    case "$shape" in *.plan.json) continue ;; esac
    plan="${shape%.json}.plan.json"
    "$bin" plan "$shape" --time-limit 300 -o "$plan"
    "$bin" check "$shape" "$plan"
  done
done
