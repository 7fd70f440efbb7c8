#!/usr/bin/env bash
# The projection's cycle in an exact-width pocket, and the two rules that
# end it and the chains of unconverged steps behind it (docs/physics.md,
# "What limits it now"; docs/history.md, "Projection variants"): writes one
# metrics file per run into this folder, named <name>-<set>-s<seed>.json,
# for three sets of runs:
#   t0    θc = 0, 200 disks, 8 d wide (the hard case's scene), seeds 1–36
#   nd    the same with the direct phase off (cd.projection_direct = false),
#         seeds 1–12
#   t135  θc = 13.5°, 300 disks, 32 d wide, seeds 1–12
#   w32   θc = 0, 300 disks, 32 d wide, seeds 5–12 (seeds 1–4 are those of
#         docs/bench/ab-projection-rules.md)
# The committed files: `base` by the build of 4fadc3a (granrec 0.2.0,
# before the rules), `aftercap` by 28eb85f (branch try/projection-after-cap:
# the sweeps after a cap alone), `fix` by a build of 8e6ccb4's two rules
# with the second behind an environment switch (the same runs: its seeds
# 1-6 of t0 are those tests/hard_cases.rs prints for 8e6ccb4, digit for
# digit). Runs the old builds did not finish are missing (nd: base 10 and
# aftercap 9 of 12 seeds; t135: fix only; w32: base and fix, by 4fadc3a
# and by 05a92bb, granrec 0.3.0). About 10 CPU-minutes a name
# with the rules, an hour or more without.
# `docs/bench/projection-cycle/run.sh summary` runs nothing and prints, per
# name and set, the mean ρ and z with their standard errors over the seeds,
# the unconverged steps, the steps whose projection reached its cap and the
# largest overlap a run ended with, from the files here.
# Usage: docs/bench/projection-cycle/run.sh [path/to/granrec NAME [t0|nd|t135|w32] | summary]
set -euo pipefail
cd "$(dirname "$0")/../../.."
out=docs/bench/projection-cycle
if [ "${1:-}" = summary ]; then
  exec python3 - "$out" <<'PY'
import glob, json, re, statistics as st, sys
from collections import defaultdict
runs = defaultdict(list)
for f in glob.glob(sys.argv[1] + "/*-*-s*.json"):
    m = re.match(r".*/(\w+)-(t0|nd|t135|w32)-s(\d+)\.json$", f)
    if m:
        runs[(m[2], m[1])].append(json.load(open(f)))
def sem(v):
    return st.stdev(v) / len(v) ** 0.5 if len(v) > 1 else float("nan")
print("| set | name | runs | ρ | z | unconverged steps | most in a run | capped steps | largest final overlap (d) |")
print("|---|---|---|---|---|---|---|---|---|")
for (s, n), rs in sorted(runs.items()):
    rho = [r["rho"] for r in rs]
    z = [r["z"] for r in rs]
    u = sum(r["cd"]["unconverged_steps"] for r in rs)
    steps = sum(r["cd"]["steps"] for r in rs)
    print(f"| {s} | {n} | {len(rs)} | {st.mean(rho):.4f} ± {sem(rho):.4f} | {st.mean(z):.3f} ± {sem(z):.3f} "
          f"| {u} of {steps} ({100 * u / steps:.2f} %) | {max(r['cd']['unconverged_steps'] for r in rs)} "
          f"| {sum(r['cd']['projection_capped_steps'] for r in rs)} "
          f"| {max(r['cd']['final_max_overlap_d'] for r in rs):.1e} |")
PY
fi
bin="${1:?usage: run.sh path/to/granrec NAME [t0|nd|t135|w32] | summary}"
name="${2:?a name for the files}"
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
printf '[cd]\nprojection_direct = false\n' > "$tmp/nd.toml"
run() { # set seed args...
  local set=$1 seed=$2
  shift 2
  "$bin" --method cd --seed "$seed" "$@" -q --metrics-json "$out/$name-$set-s$seed.json"
}
sets="${3:-t0 nd t135 w32}"
for set in $sets; do
  case $set in
    t0) for s in $(seq 1 36); do run t0 "$s" --theta-c 0 --particles 200 --width 8; done ;;
    nd) for s in $(seq 1 12); do run nd "$s" --scene "$tmp/nd.toml" --theta-c 0 --particles 200 --width 8; done ;;
    t135) for s in $(seq 1 12); do run t135 "$s" --theta-c 13.5 --particles 300 --width 32; done ;;
    w32) for s in $(seq 5 12); do run w32 "$s" --theta-c 0 --particles 300 --width 32; done ;;
    *) echo "run.sh: unknown set $set (t0, nd, t135 or w32)" >&2; exit 2 ;;
  esac
done
