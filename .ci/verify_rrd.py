#!/usr/bin/env python3
"""Second, independent reader of granrec recordings: the rerun-sdk package.

usage: verify_rrd.py RUN.rrd RUN.json

Checks the file decodes (rerun rrd verify is run separately by .ci/run), then
counts rows per entity with rerun.experimental.RrdReader and compares them
with the counts granrec reported in the run's --metrics-json record. A
`granrec compare` recording (its JSON keyed by method) is checked method by
method, each under its own entity tree (`ca/...`, `cd/...`), and every
method must have logged the same number of particles.
"""
import json
import sys
from collections import Counter

import rerun.experimental as rrx


def main() -> int:
    rrd, meta = sys.argv[1], sys.argv[2]
    info = json.load(open(meta))
    all_rows: Counter = Counter()
    timelines = set()
    entity_timelines: dict = {}
    for chunk in rrx.RrdReader(rrd).stream():
        path = str(chunk.entity_path).lstrip("/")
        all_rows[path] += chunk.num_rows
        timelines.update(chunk.timeline_names)
        entity_timelines.setdefault(path, set()).update(chunk.timeline_names)
    failures = []

    def expect(what, got, want):
        status = "ok" if got == want else "MISMATCH"
        print(f"  {what}: {got} (expected {want}) {status}")
        if got != want:
            failures.append(what)

    print(f"{rrd}: {sum(all_rows.values())} rows in {len(all_rows)} entities; timelines {sorted(timelines)}")
    if "recording" in info:
        check(info, all_rows, timelines, expect)
    else:
        particles = set()
        for method, run in sorted(info.items()):
            prefix = method + "/"
            print(f" {prefix}")
            rows = Counter({k[len(prefix):]: n for k, n in all_rows.items() if k.startswith(prefix)})
            expect(f"{method}: an entity tree", len(rows) > 0, True)
            # The timelines this method's own entities are logged on.
            own = set().union(*(t for k, t in entity_timelines.items() if k.startswith(prefix)))
            check(run, rows, own, expect)
            particles.add(rows["log/release"])
        expect("the same number of particles for every method", len(particles), 1)
    print("PASS" if not failures else f"FAIL: {failures}")
    return 1 if failures else 0


def check(info, rows, timelines, expect):
    """One run's recording (its entities without a prefix) against its record."""
    rec = info["recording"]
    expect("world/bed rows", rows["world/bed"], rec["bed_frames"])
    if rec["level"] != "particles":
        expect("log/release rows (particles released)", rows["log/release"], rec["particles"])
    run_steps = info["ca_steps"] if info["method"] == "ca" else info["cd"]["steps"]
    if rec["level"] == "particles":
        expect("no steps at the particles level", rec["steps"], 0)
    elif info["method"] == "ca-relax":
        # The CA deposition's steps, then the CD relaxation's.
        expect("log/ca + solver/sweeps rows (CA and CD steps)", rows["log/ca"] + rows["solver/sweeps"], rec["steps"])
        expect("steps reported by the run", rec["steps"], info["ca_steps"] + info["cd"]["steps"])
    elif info["method"] == "ca":
        expect("log/ca rows (CA relaxation steps)", rows["log/ca"], rec["steps"])
        expect("steps reported by the run", rec["steps"], run_steps)
    else:
        expect("solver/sweeps rows (CD steps)", rows["solver/sweeps"], rec["steps"])
        expect("steps reported by the run", rec["steps"], info["cd"]["steps"])
        if rec["level"] == "iterations":
            expect("solver/gs_residual rows (sweeps)", rows["solver/gs_residual"], info["cd"]["sweeps"])
            newton = info["cd"].get("newton_iterations", 0)
            expect("solver/newton/residual rows (Newton iterations)", rows["solver/newton/residual"], newton)
            expect("Newton iterations reported by the run", rec.get("newton_iterations", 0), newton)
            if newton:
                expect("timeline newton_iteration present", "newton_iteration" in timelines, True)
    for t in ["particle"] + (["step"] if rec["level"] != "particles" else []):
        expect(f"timeline {t} present", t in timelines, True)
    expect("log_time absent", "log_time" in timelines, False)


if __name__ == "__main__":
    sys.exit(main())
