#!/usr/bin/env bash
# What the Newton solver's iteration cap (`cd.newton_max_iterations`,
# linear solves per round; default 40) trades. Small beds at small critical
# angles, where the steps it does not solve take most of a run's time
# (docs/bench/step-cost.md): 300 disks on 32 d, seeds 1 and 2, at 1°,
# 2.25° and 4.5°, caps 10, 20, 40 and 120. The paper's size: 1000 disks on
# 32 d, seed 0, at 9°, 45° and 6.75°, caps 40 and 120 (files n1000-…).
# Each cap N holds in every round (`newton_first_round = N`), as in granrec
# 0.3. Then first rounds of 120, 240 and 480 with
# 40 in the rounds after it (files first<N>-…), at 1000 disks (9°, 45°;
# 0° at 240) and on the 300-disk beds at 1°. (Those were made by the
# solver of 0.3.1 before its version number changed: their
# granrec_version reads 0.3.0, and the first120 files' scenes leave the
# key out, 120 being the default of that build.)
# One metrics file per run, [first120-][n1000-]cap<N>-t<θc>-s<seed>.json, with the
# run's user CPU time (s) beside it in the .cpu file of the same name.
# The runs are made one at a time, in the order of the loops; a file
# already there is not made again. About 25 CPU-minutes for the small beds
# at caps 10–40; more than an hour in all.
# `run.sh summary` runs nothing and prints the table from the files here.
# Usage: docs/bench/newton-iterations/run.sh [path/to/granrec | summary]
set -euo pipefail
cd "$(dirname "$0")/../../.."
out=docs/bench/newton-iterations
if [ "${1:-}" = summary ]; then
  exec python3 - "$out" <<'PY'
import glob, json, re, sys
from collections import defaultdict
rows = defaultdict(list)
for f in sorted(glob.glob(sys.argv[1] + "/*cap*-t*-s*.json")):
    m = re.match(r".*/(first(\d+)-)?(n1000-)?cap(\d+)-t([\d.]+)-s(\d+)\.json$", f)
    r = json.load(open(f))
    cpu = float(open(f[:-5] + ".cpu").read())
    cap = int(m[4])
    rows[(r["particles"], float(m[5]), cap, int(m[2] or cap))].append((cpu, r))
print("| disks | θc | cap | first round | runs | CPU (s), sum | unconverged steps | fallbacks | Newton iterations | ρ per seed |")
print("|---|---|---|---|---|---|---|---|---|---|")
for (n, t, cap, first) in sorted(rows):
    v = rows[(n, t, cap, first)]
    cd = [r["cd"] for _, r in v]
    print(f"| {n} | {t:g} | {cap} | {first} | {len(v)} | {sum(c for c, _ in v):.1f} | "
          f"{sum(c['unconverged_steps'] for c in cd)} | {sum(c['fallbacks'] for c in cd)} | "
          f"{sum(c['newton_iterations'] for c in cd)} | "
          + ", ".join(f"{r['rho']:.4f}" for _, r in v) + " |")
PY
fi
bin="${1:-${CARGO_TARGET_DIR:-target}/release/granrec}"
scene=$(mktemp --suffix=.toml)
trap 'rm -f "$scene"' EXIT
for cap in 10 20 40 120; do
  printf '[cd]\nnewton_max_iterations = %s\nnewton_first_round = %s\n' "$cap" "$cap" > "$scene"
  for t in 1 2.25 4.5; do
    for s in 1 2; do
      name="$out/cap$cap-t$t-s$s"
      [ -f "$name.json" ] && continue
      /usr/bin/time -f %U -o "$name.cpu.tmp" "$bin" --scene "$scene" --method cd \
        --theta-c "$t" --particles 300 --width 32 --seed "$s" -q --metrics-json "$name.json.tmp"
      mv "$name.cpu.tmp" "$name.cpu"
      mv "$name.json.tmp" "$name.json"
    done
  done
done
for t in 9 45 6.75; do
  for cap in 40 120; do
    printf '[cd]\nnewton_max_iterations = %s\nnewton_first_round = %s\n' "$cap" "$cap" > "$scene"
    name="$out/n1000-cap$cap-t$t-s0"
    [ -f "$name.json" ] && continue
    /usr/bin/time -f %U -o "$name.cpu.tmp" "$bin" --scene "$scene" --method cd \
      --theta-c "$t" --particles 1000 --width 32 --seed 0 -q --metrics-json "$name.json.tmp"
    mv "$name.cpu.tmp" "$name.cpu"
    mv "$name.json.tmp" "$name.json"
  done
done
# A first round of its own (`newton_first_round`), the later rounds at 40:
# 120, 240 and 480.
run() { # name, θc, disks, seed
  [ -f "$1.json" ] && return
  /usr/bin/time -f %U -o "$1.cpu.tmp" "$bin" --scene "$scene" --method cd \
    --theta-c "$2" --particles "$3" --width 32 --seed "$4" -q --metrics-json "$1.json.tmp"
  mv "$1.cpu.tmp" "$1.cpu"
  mv "$1.json.tmp" "$1.json"
}
for first in 120 240 480; do
  printf '[cd]\nnewton_max_iterations = 40\nnewton_first_round = %s\n' "$first" > "$scene"
  for t in 9 45; do run "$out/first$first-n1000-cap40-t$t-s0" "$t" 1000 0; done
  case $first in
    120) for s in 1 2; do run "$out/first120-cap40-t1-s$s" 1 300 "$s"; done ;;
    240) run "$out/first240-cap40-t1-s1" 1 300 1
         run "$out/first240-n1000-cap40-t0-s0" 0 1000 0 ;;
  esac
done
