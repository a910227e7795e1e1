#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Side-by-side comparison of two seistet binaries (say, main and a change) on the same models:
the runs interleave (A, B, A, B, ...) over --repeats rounds so both see the same machine, and
the medians of wall time, with the min dihedral, size ratio p99, tet count and (where the report
has it) time step and solver work over the ideal lattice's of each, and the time ratio B / A are
printed.

  bench/ab.py A_BINARY B_BINARY [--models builtin:seed:5,builtin:layers:5] [--repeats 3]
              [--threads 2] [--workdir DIR]

A model is SPEC:FMAX (SPEC is a .rsf path or builtin:NAME).
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import time


def run(binary, spec, fmax, threads, prefix):
    cmd = [binary, "mesh", spec, "-o", prefix, "--fmax", fmax, "--threads", str(threads)]
    start = time.monotonic()
    p = subprocess.run(cmd, capture_output=True, text=True)
    seconds = time.monotonic() - start
    if p.returncode != 0:
        return {"seconds": seconds, "failed": p.stderr.strip().splitlines()[-1:]}
    report = json.load(open(prefix + ".report.json"))
    q, step = report["quality"], report.get("time_step", {})
    return {"seconds": seconds, "tets": q["tets"], "min_dihedral": q["dihedral_deg"]["min"],
            "p99": q["size_ratio"]["p99"], "dt_ratio": step.get("dt_ratio"),
            "work_ratio": step.get("work_ratio")}


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("a")
    parser.add_argument("b")
    parser.add_argument("--models", default="builtin:seed:5")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--threads", type=int, default=2)
    parser.add_argument("--workdir", default="/tmp/seistet-ab")
    args = parser.parse_args()
    os.makedirs(args.workdir, exist_ok=True)
    models = [m.rsplit(":", 1) for m in args.models.split(",")]
    runs = {(m, f, side): [] for m, f in models for side in "ab"}
    for _ in range(args.repeats):
        for spec, fmax in models:
            for side, binary in (("a", args.a), ("b", args.b)):
                name = os.path.basename(spec).replace(":", "-") + f"-{fmax}-{side}"
                runs[(spec, fmax, side)].append(
                    run(binary, spec, fmax, args.threads, os.path.join(args.workdir, name)))
    for spec, fmax in models:
        line = [f"{spec} at {fmax} Hz:"]
        medians = {}
        for side in "ab":
            rs = runs[(spec, fmax, side)]
            medians[side] = statistics.median(r["seconds"] for r in rs)
            last = rs[-1]
            if "failed" in last:
                line.append(f"{side.upper()} failed {last['failed']}")
                continue
            line.append(f"{side.upper()} {medians[side]:.2f} s (runs "
                        + " ".join(f"{r['seconds']:.2f}" for r in rs)
                        + f"), {last['tets']} tets, min dihedral {last['min_dihedral']:.2f}, "
                        f"p99 {last['p99']:.3f}" + (
                            f", dt/ideal {last['dt_ratio']:.3f}, work/ideal "
                            f"{last['work_ratio']:.2f}" if last["dt_ratio"] else "") + ";")
        line.append(f"B/A {medians['b'] / medians['a']:.3f}")
        print(" ".join(line), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
