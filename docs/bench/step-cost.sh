#!/usr/bin/env bash
# Where a CD deposition's time goes, step by step (examples/step_cost.rs):
# 300 disks on 32 d, seed 1, at the angles below, then two runs of the
# paper's protocol (1000 disks on 32 d, seed 0: the scenes of
# docs/figures/paper/cd-0.3.jsonl, whose ρ they reproduce), into
# docs/bench/step-cost.md.
# Wall times are of one run each on a shared machine: read the shares, not
# the seconds. About 15 CPU-minutes.
# Usage: docs/bench/step-cost.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
cargo build --release --example step_cost
# A copy of the build, so that another build into the same target
# directory cannot change the binary between two runs.
bin=$(mktemp)
out=docs/bench/step-cost.md
tmp=$(mktemp "$out.XXXXXX")
trap 'rm -f "$bin" "$tmp"' EXIT
cp "${CARGO_TARGET_DIR:-target}/release/examples/step_cost" "$bin"
chmod +x "$bin"
{
  echo "# Where a CD deposition's time goes, step by step"
  echo
  echo "Written by \`docs/bench/step-cost.sh\` (granrec $(cargo pkgid | sed 's/.*[#@]//'), $(git rev-parse --short HEAD))."
  echo "Each run's steps binned by their Newton iterations, all solves of the step counted"
  echo "(the split's moving part, the whole step, their Gauss–Seidel rounds, the fallback's);"
  echo "\"did not solve\" are the steps that ended in the counted fallback unconverged."
  echo
  for a in 0 1 2.25 4.5 9 22.5 45 85.5; do
    "$bin" 300 "$a" 32 1
  done
  for a in 45 67.5; do
    "$bin" 1000 "$a" 32 0
  done
} > "$tmp"
mv "$tmp" "$out"
