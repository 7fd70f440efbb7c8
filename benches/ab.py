#!/usr/bin/env python3
"""Two builds of granrec side by side: the same CD runs by two revisions,
interleaved in one session, their CPU times and results in one table. The
solver changes that must solve the same step problem faster are measured
this way (docs/bench/ab-*.md).

    benches/ab.py BASE_REV NEW_REV OUT [--jobs J] [--particles N] [--theta-c A,B,..] [--seeds S]

Each revision is built in a temporary git worktree with the shared cargo
target directory (only granrec itself recompiles; the working tree is not
touched, so it may change while the runs go), and its binary is copied out
of the target directory before the next build. Runs go
in pairs (same case, base then new or new then base, alternating), `J` at a
time; CPU time is the run's own (user + system, from `os.wait4`), so a
shared machine slows both sides alike. OUT.csv holds every run, OUT.md the
table: per case the CPU of both, and per angle the medians and their ratio.
"""

import argparse
import csv
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor


def sh(*args, cwd=None):
    subprocess.run(args, cwd=cwd, check=True)


def build(src, dest, target):
    env = dict(os.environ, CARGO_TARGET_DIR=target)
    subprocess.run(["cargo", "build", "--release", "-q"], cwd=src, env=env, check=True)
    shutil.copy2(os.path.join(target, "release", "granrec"), dest)


def run(binary, n, theta, seed, width, tmp):
    out = os.path.join(tmp, f"{os.path.basename(binary)}-{n}-{theta}-{seed}.json")
    args = [binary, "--method", "cd", "--theta-c", str(theta), "--particles", str(n),
            "--width", str(width), "--seed", str(seed), "--metrics-json", out, "-q"]
    t0 = time.monotonic()
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL)
    _, status, ru = os.wait4(p.pid, 0)
    wall = time.monotonic() - t0
    if os.waitstatus_to_exitcode(status) != 0:
        sys.exit(f"ab: {' '.join(args)} failed")
    m = json.load(open(out))
    cd = m.get("cd", {})
    return {
        "cpu_s": ru.ru_utime + ru.ru_stime,
        "wall_s": wall,
        "rho": m.get("rho"),
        "steps": cd.get("steps"),
        "factorizations": cd.get("factorizations"),
        "factor_solves": cd.get("factor_solves"),
        "fallbacks": cd.get("fallbacks"),
        "unconverged": cd.get("unconverged_steps"),
        "max_law_residual": cd.get("max_law_residual"),
        "projection_sweeps": cd.get("projection_sweeps"),
        "projection_capped": cd.get("projection_capped_steps"),
        "final_max_overlap_d": cd.get("final_max_overlap_d"),
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("base")
    ap.add_argument("new")
    ap.add_argument("out")
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--particles", type=int, default=400)
    ap.add_argument("--width", type=float, default=32)
    ap.add_argument("--theta-c", default="9,13.5,40")
    ap.add_argument("--seeds", type=int, default=3)
    a = ap.parse_args()
    repo = subprocess.run(["git", "rev-parse", "--show-toplevel"], capture_output=True,
                          text=True, check=True).stdout.strip()
    target = os.environ.get("CARGO_TARGET_DIR",
                            os.path.join(os.path.expanduser("~"), ".cache", "granrec-target"))
    rev = lambda r: subprocess.run(["git", "rev-parse", "--short", r], cwd=repo,
                                   capture_output=True, text=True, check=True).stdout.strip()
    base_rev, head = rev(a.base), rev(a.new)
    tmp = tempfile.mkdtemp(prefix="granrec-ab-")
    for side, r in (("base", base_rev), ("new", head)):
        wt = os.path.join(tmp, side)
        sh("git", "worktree", "add", "-q", "--detach", wt, r, cwd=repo)
        try:
            build(wt, os.path.join(tmp, side + "-bin"), target)
        finally:
            sh("git", "worktree", "remove", "--force", wt, cwd=repo)
    bins = {"base": os.path.join(tmp, "base-bin"), "new": os.path.join(tmp, "new-bin")}
    same = open(bins["base"], "rb").read() == open(bins["new"], "rb").read()
    if same and base_rev != head:
        # Cargo leaves target/release/granrec alone when nothing recompiles.
        sys.exit("ab: the two builds are the same file; nothing was compiled for one of them")
    thetas = [float(t) for t in a.theta_c.split(",")]
    jobs = []
    for i, (theta, seed) in enumerate((t, s) for t in thetas for s in range(1, a.seeds + 1)):
        order = ["base", "new"] if i % 2 == 0 else ["new", "base"]
        jobs += [(side, theta, seed) for side in order]

    def one(job):
        side, theta, seed = job
        r = run(bins[side], a.particles, theta, seed, a.width, tmp)
        print(f"ab: {side} θc={theta:g} seed={seed}: {r['cpu_s']:.2f} s", file=sys.stderr)
        return dict(side=side, theta_c=theta, seed=seed, **r)

    with ThreadPoolExecutor(a.jobs) as ex:
        rows = list(ex.map(one, jobs))
    rows.sort(key=lambda r: (r["theta_c"], r["seed"], r["side"]))
    os.makedirs(os.path.dirname(os.path.abspath(a.out)), exist_ok=True)
    with open(a.out + ".csv.tmp", "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0].keys()))
        w.writeheader()
        w.writerows(rows)
    md = [
        f"# Side by side: {base_rev} (base) against {head} (new)",
        "",
        f"<!-- generated by `benches/ab.py {a.base} {a.new} {a.out}"
        f" --jobs {a.jobs} --particles {a.particles} --theta-c {a.theta_c}"
        f" --seeds {a.seeds}`; do not edit by hand -->",
        "",
        f"CD deposition (the default Newton solver), {a.particles} disks, {a.width:g} d wide,"
        f" row substrate, seeds 1–{a.seeds}; both builds in one session, runs interleaved,"
        f" {a.jobs} at a time on this machine. CPU: the run's user + system seconds."
        " A deposition is chaotic: a last-bit difference changes which disk lands where, so"
        " seed by seed the two builds make two different packings and only the medians"
        " compare. Capped: steps whose gap projection reached its sweep cap.",
        "",
        "| θc | seed | CPU base (s) | CPU new (s) | ρ base | ρ new | factorizations base | new"
        " | Gauss–Seidel fallbacks base | new | capped base | new |",
        "|---|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    by = {(r["theta_c"], r["seed"], r["side"]): r for r in rows}
    fmt = lambda x: "—" if x is None else f"{x:.4f}"
    for theta in thetas:
        for seed in range(1, a.seeds + 1):
            b, n = by[(theta, seed, "base")], by[(theta, seed, "new")]
            md.append(f"| {theta:g} | {seed} | {b['cpu_s']:.2f} | {n['cpu_s']:.2f} | {fmt(b['rho'])}"
                      f" | {fmt(n['rho'])} | {b['factorizations']} | {n['factorizations']}"
                      f" | {b['fallbacks']} | {n['fallbacks']}"
                      f" | {b['projection_capped']} | {n['projection_capped']} |")
    md += ["", "| θc | median CPU base (s) | median CPU new (s) | base / new | median ρ base | new |",
           "|---|---|---|---|---|---|"]
    tb, tn = [], []
    for theta in thetas:
        cb = [by[(theta, s, "base")]["cpu_s"] for s in range(1, a.seeds + 1)]
        cn = [by[(theta, s, "new")]["cpu_s"] for s in range(1, a.seeds + 1)]
        tb += cb
        tn += cn
        mb, mn = statistics.median(cb), statistics.median(cn)
        rb, rn = (statistics.median(by[(theta, s, side)]["rho"] for s in range(1, a.seeds + 1))
                  for side in ("base", "new"))
        md.append(f"| {theta:g} | {mb:.2f} | {mn:.2f} | {mb / mn:.2f}× | {rb:.4f} | {rn:.4f} |")
    md.append(f"| all | {statistics.median(tb):.2f} | {statistics.median(tn):.2f} |"
              f" {statistics.median(tb) / statistics.median(tn):.2f}× | | |")
    md.append(f"| total | {sum(tb):.1f} | {sum(tn):.1f} | {sum(tb) / sum(tn):.2f}× | | |")
    tot = lambda key, side: sum(r[key] or 0 for r in rows if r["side"] == side)
    md += ["", "| in all runs | base | new |", "|---|---|---|"]
    for key, label in (("fallbacks", "Gauss–Seidel fallbacks"), ("factorizations", "factorizations"),
                       ("projection_capped", "capped steps"), ("projection_sweeps", "projection sweeps")):
        md.append(f"| {label} | {tot(key, 'base')} | {tot(key, 'new')} |")
    worst = lambda side: max(r["final_max_overlap_d"] or 0.0 for r in rows if r["side"] == side)
    md.append(f"| largest final overlap (d) | {worst('base'):.2e} | {worst('new'):.2e} |")
    with open(a.out + ".md.tmp", "w") as f:
        f.write("\n".join(md) + "\n")
    os.replace(a.out + ".csv.tmp", a.out + ".csv")
    os.replace(a.out + ".md.tmp", a.out + ".md")
    shutil.rmtree(tmp)


if __name__ == "__main__":
    main()
