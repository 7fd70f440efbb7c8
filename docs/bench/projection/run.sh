#!/usr/bin/env bash
# The gap projection's direct phase (cd.projection_direct = true) against
# the sweeps alone (false), with the Newton solver (unset, the default
# takes the phase below θc = 12.5°: cd::projection_direct_by_default)
# (docs/physics.md, "The projection's direct phase"; the measurements that
# set its default, docs/choices.md, "The projection's direct phase: on
# below 12.5 degrees"): writes one metrics file per run into this folder,
# named <variant>-t<θc>-n<disks>-s<seed>.json, variant `direct` or `sweeps`, and
# the 1600-disk θc = 0 hard case with the direct phase
# (hard-case-theta0-1600-direct.json). About two CPU-hours in all (the
# sweeps alone at θc = 0 take minutes a run, the hard case 15 minutes).
# The 150-disk runs alone: `docs/bench/projection/run.sh BIN small`; the
# direct variant alone (every `direct-*` file and the hard case, for a
# change of the direct phase that leaves the sweeps as they were):
# `docs/bench/projection/run.sh BIN direct`.
# `docs/bench/projection/run.sh BIN summary` runs nothing and prints, per
# variant, angle and size, the unconverged steps of each seed, their sum
# and the summed wall time, from the files here.
# Usage: docs/bench/projection/run.sh [path/to/granrec [small|direct|summary]]
set -euo pipefail
cd "$(dirname "$0")/../../.."
bin="${1:-${CARGO_TARGET_DIR:-target}/release/granrec}"
out=docs/bench/projection
if [ "${2:-}" = summary ]; then
  exec python3 - "$out" <<'PY'
import glob, json, re, sys
from collections import defaultdict
runs = defaultdict(list)
for f in glob.glob(sys.argv[1] + "/*-t*-n*-s*.json"):
    v, t, n, s = re.match(r".*/(\w+)-t(\d+)-n(\d+)-s(\d+)\.json$", f).groups()
    r = json.load(open(f))
    runs[(v, int(t), int(n))].append((int(s), r["cd"]["unconverged_steps"], r["wall_s"]))
print("| variant | θc | disks | seeds | unconverged, seed by seed | sum | wall (s) |")
print("|---|---|---|---|---|---|---|")
for (v, t, n), rs in sorted(runs.items(), key=lambda k: (k[0][2], k[0][1], k[0][0])):
    rs.sort()
    print(f"| {v} | {t} | {n} | {' '.join(str(s) for s, _, _ in rs)} | {' '.join(str(u) for _, u, _ in rs)} "
          f"| {sum(u for _, u, _ in rs)} | {sum(w for _, _, w in rs):.1f} |")
PY
fi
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
    for t in 10 15 20 25 30 50 70; do
      for s in 1 2 3 4 5 6 7 8; do run $v $t $s 150 16; done
    done
  done
  exit 0
fi
variants="direct sweeps"
if [ "${2:-}" = direct ]; then
  variants=direct
fi
for v in $variants; do
  run $v 0 0 150 16
  for t in 10 15 20 25 30 50 70; do
    for s in 1 2 3 4 5 6 7 8; do run $v $t $s 150 16; done
  done
  for s in 4 5 6 7 8 9 10 11; do run $v 40 $s 1000 32; done
done
for s in 4 5 6 7; do run direct 0 $s 150 16; done
"$bin" --scene "$tmp/direct.toml" --theta-c 0 --particles 1600 --width 8 \
  --metrics-json "$out/hard-case-theta0-1600-direct.json" -q
