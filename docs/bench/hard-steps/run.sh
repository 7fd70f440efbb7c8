#!/usr/bin/env bash
# Where the Newton solver's hard steps come from at size (docs/physics.md,
# "What limits it now", *The hard steps, at size*): θc = 40°, default
# settings, one metrics file per run into this folder.
#   n<disks>-w<width>-s<seed>.json
# 500 and 1000 disks on 16 d (the bed as tall as 1000 and 2000 disks on
# 32 d, docs/bench/solvers-scaling.md has seed 1 of those), and 2000 disks
# on 32 d, seeds 2 and 3 (about half an hour each).
# `docs/bench/hard-steps/run.sh BIN summary` runs nothing and prints the
# table of the files here.
# Usage: docs/bench/hard-steps/run.sh [path/to/granrec [summary]]
set -euo pipefail
cd "$(dirname "$0")/../../.."
bin="${1:-${CARGO_TARGET_DIR:-target}/release/granrec}"
out=docs/bench/hard-steps
if [ "${2:-}" = summary ]; then
  exec python3 - "$out" <<'PY'
import glob, json, re, sys
print("| disks | width (d) | seed | bed height (d) | steps | split failures | fallbacks | unconverged | friction drops | wall (s) |")
print("|---|---|---|---|---|---|---|---|---|---|")
rows = []
for f in glob.glob(sys.argv[1] + "/n*-w*-s*.json"):
    n, w, s = map(int, re.match(r".*/n(\d+)-w(\d+)-s(\d+)\.json$", f).groups())
    r = json.load(open(f)); c = r["cd"]
    rows.append((n, w, s, r["surface_d"], c["steps"], c["split_failures"], c["fallbacks"],
                 c["unconverged_steps"], c["friction_drops"], r["wall_s"]))
for n, w, s, h, *rest in sorted(rows):
    print(f"| {n} | {w} | {s} | {h:.1f} | " + " | ".join(str(x) for x in rest[:-1]) + f" | {rest[-1]:.1f} |")
PY
fi
run() { # disks width seed
  "$bin" --method cd --theta-c 40 --particles "$1" --width "$2" --seed "$3" \
    --metrics-json "$out/n$1-w$2-s$3.json" -q
}
run 500 16 1
run 1000 16 1
run 2000 32 2
run 2000 32 3
