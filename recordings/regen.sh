#!/usr/bin/env bash
# Regenerates the showcase recordings next to their scene files:
#   bash recordings/regen.sh [LEVEL]     (LEVEL: particles | steps | iterations)
# The .rrd files are build outputs and are not committed.
set -euo pipefail
cd "$(dirname "$0")/.."
level="${1:-steps}"
cargo build --release
bin="${CARGO_TARGET_DIR:-target}/release/granrec"
for scene in recordings/*.toml; do
  name="${scene%.toml}"
  echo "== $scene"
  "$bin" --scene "$scene" --record "$level" --save "$name.rrd" --metrics-json "$name.json"
done
