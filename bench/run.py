#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""End-to-end benchmark of the serial mesher on the built-in seed model.

Runs each case REPEATS times in one session (side by side, so machine noise hits all cases alike)
and prints the median per-stage seconds, the peak memory and tets per second, from the
PREFIX.report.json files the runs write. Usage:
    bench/run.py [--binary build/src/cli/seistet] [--repeats 3] [--cases 5,8] [--threads 2]
"""
import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile


def run_case(binary, fmax, threads, workdir, index):
    prefix = os.path.join(workdir, f"seed-f{fmax}-{index}")
    cmd = [binary, "mesh", "builtin:seed", "-o", prefix, "--fmax", str(fmax), "--epw", "4",
           "--threads", str(threads)]
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    with open(prefix + ".report.json") as f:
        report = json.load(f)
    for suffix in (".vtu", ".report.json"):
        os.remove(prefix + suffix)
    return report


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", default="build/src/cli/seistet")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cases", default="5,8", help="comma-separated --fmax values")
    parser.add_argument("--threads", type=int, default=2)
    args = parser.parse_args()
    cases = [float(c) for c in args.cases.split(",")]
    reports = {c: [] for c in cases}
    with tempfile.TemporaryDirectory() as workdir:
        for i in range(args.repeats):  # interleaved: case A, case B, case A, ...
            for c in cases:
                reports[c].append(run_case(args.binary, c, args.threads, workdir, i))
    for c in cases:
        runs = reports[c]
        tets = runs[0]["quality"]["tets"]
        print(f"\nseed --fmax {c:g} --epw 4 --threads {args.threads}: {tets} tets, "
              f"median of {len(runs)} runs")
        stages = [s["stage"] for s in runs[0]["stages"]]
        for k, name in enumerate(stages):
            secs = statistics.median(r["stages"][k]["seconds"] for r in runs)
            peak = max(r["stages"][k]["peak_rss_mib"] for r in runs)
            print(f"  {name:<14}{secs:8.2f} s   peak {peak:7.0f} MiB")
        total = statistics.median(r["total_seconds"] for r in runs)
        q = runs[0]["quality"]
        print(f"  {'total':<14}{total:8.2f} s   {tets / total:10.0f} tets/s")
        print(f"  min dihedral {q['dihedral_deg']['min']:.1f} deg, size ratio p50 "
              f"{q['size_ratio']['p50']:.2f} p99 {q['size_ratio']['p99']:.2f}, "
              f"CFL efficiency {q['cfl_efficiency']:.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
