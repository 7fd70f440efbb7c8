#!/usr/bin/env bash
# The gap projection's direct phase (cd.projection_direct = true) against
# the sweeps alone (false, the default), with the Newton solver
# (docs/physics.md, "The projection's direct phase" and "What limits it
# now"): writes one metrics file per run into this folder, named
# <variant>-t<θc>-n<disks>-s<seed>.json, variant `direct` or `sweeps`, and
# the 1600-disk θc = 0 hard case with the direct phase
# (hard-case-theta0-1600-direct.json). About two CPU-hours in all (the
# sweeps alone at θc = 0 take minutes a run, the hard case 15 minutes).
# The 150-disk runs alone: `docs/bench/projection/run.sh BIN small`.
# Usage: docs/bench/projection/run.sh [path/to/granrec [small]]
set -euo pipefail
cd "$(dirname "$0")/../../.."
bin="${1:-${CARGO_TARGET_DIR:-target}/release/granrec}"
out=docs/bench/projection
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
for v in direct sweeps; do
  cat recordings/cd-newton-theta90.toml > "$tmp/$v.toml"   # [cd] is its last table
done
echo "projection_direct = true" >> "$tmp/direct.toml"
echo "projection_direct = false" >> "$tmp/sweeps.toml"
run() { # variant theta seed particles width
  "$bin" --scene "$tmp/$1.toml" --theta-c "$2" --seed "$3" --particles "$4" --width "$5" \
    --metrics-json "$out/$1-t$2-n$4-s$3.json" -q
}
if [ "${2:-}" = small ]; then
  for v in direct sweeps; do
    for t in 10 30 50 70; do
      for s in 1 2 3 4 5 6 7 8; do run $v $t $s 150 16; done
    done
  done
  exit 0
fi
for v in direct sweeps; do
  run $v 0 0 150 16
  for t in 10 30 50 70; do
    for s in 1 2 3 4 5 6 7 8; do run $v $t $s 150 16; done
  done
  for s in 4 5 6 7 8 9 10 11; do run $v 40 $s 1000 32; done
done
for s in 4 5 6 7; do run direct 0 $s 150 16; done
"$bin" --scene "$tmp/direct.toml" --theta-c 0 --particles 1600 --width 8 \
  --metrics-json "$out/hard-case-theta0-1600-direct.json" -q
