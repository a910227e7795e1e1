#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""End-to-end benchmark of seistet on the built-in seed model, on one or more MPI ranks.

Runs each case REPEATS times in one session, interleaved (side by side, so machine noise hits all
cases alike), and prints the median per-stage seconds, the peak memory, tets per second and, for
cases with more ranks, the speed-up over the one-rank case of the same --fmax, next to what the
machine's cores delivered in the same session (a small mesh alone, then two copies at once, in
every round: on a shared machine the second core is often much less than a core). A case is FMAX,
FMAX:RANKS or FMAX:RANKS:THREADS (threads of rank 0, default --threads). Usage:
    bench/run.py [--binary build/src/cli/seistet] [--repeats 3] [--cases 5,8] [--threads 2]
    bench/run.py --cases 8:1,8:2          # one rank against two, at ~5 M tets
    bench/run.py --cases 8:1:1,8:2:2      # one core against two
"""
import argparse
import glob
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time


def parse_case(text, threads):
    fields = text.split(":")
    return (float(fields[0]), int(fields[1]) if len(fields) > 1 else 1,
            int(fields[2]) if len(fields) > 2 else threads)


def run_case(binary, case, workdir, index, keep):
    fmax, ranks, threads = case
    prefix = os.path.join(workdir, f"seed-f{fmax:g}-n{ranks}-t{threads}-{index}")
    cmd = [binary, "mesh", "builtin:seed", "-o", prefix, "--fmax", str(fmax), "--epw", "4",
           "--threads", str(threads)]
    if ranks > 1:
        mpiexec = shutil.which("mpiexec") or "mpiexec"
        # No core binding: rank 0 runs the surface stage on --threads threads.
        cmd = [mpiexec, "--oversubscribe", "--bind-to", "none", "-n", str(ranks)] + cmd
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    with open(prefix + ".report.json") as f:
        report = json.load(f)
    if keep:
        os.makedirs(keep, exist_ok=True)
        shutil.copy(prefix + ".report.json", keep)
    for path in glob.glob(prefix + ".*"):
        os.remove(path)
    return report


def core_capacity(binary, workdir):
    """Cores' worth two concurrent one-thread runs deliver: 2 * t(alone) / t(two at once)."""
    command = lambda k: [binary, "mesh", "builtin:seed-small", "--fmax", "3", "--threads", "1",
                         "-o", os.path.join(workdir, f"calibration{k}")]
    def timed(copies):
        start = time.monotonic()
        running = [subprocess.Popen(command(k), stdout=subprocess.DEVNULL,
                                    stderr=subprocess.DEVNULL) for k in range(copies)]
        if any(p.wait() != 0 for p in running):
            sys.exit("the calibration run failed")
        return time.monotonic() - start
    return 2 * timed(1) / timed(2)


def stage_seconds(report, name):
    return sum(s["seconds"] for s in report["stages"] if s["stage"] == name)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--binary", default="build/src/cli/seistet")
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--cases", default="5,8", help="comma-separated FMAX or FMAX:RANKS")
    parser.add_argument("--threads", type=int, default=2, help="threads of rank 0 (surfaces)")
    parser.add_argument("--keep", metavar="DIR", help="copy every run's report.json into DIR")
    args = parser.parse_args()
    cases = [parse_case(c, args.threads) for c in args.cases.split(",")]
    reports = {c: [] for c in cases}
    capacity = []
    with tempfile.TemporaryDirectory() as workdir:
        for i in range(args.repeats):  # interleaved: case A, case B, case A, ...
            capacity.append(core_capacity(args.binary, workdir))
            for c in cases:
                reports[c].append(run_case(args.binary, c, workdir, i, args.keep))
    medians = {}
    for c in cases:
        runs = reports[c]
        fmax, ranks, threads = c
        tets = runs[0]["quality"]["tets"]
        print(f"\nseed --fmax {fmax:g} --epw 4 --threads {threads} on {ranks} rank(s): "
              f"{tets} tets, {len(runs[0]['subdomains'])} subdomains, median of {len(runs)} runs")
        stages = [s["stage"] for s in runs[0]["stages"]]
        for name in stages:
            secs = statistics.median(stage_seconds(r, name) for r in runs)
            peak = max(s["peak_rss_mib"] for r in runs for s in r["stages"] if s["stage"] == name)
            print(f"  {name:<14}{secs:8.2f} s   peak {peak:7.0f} MiB (rank 0)")
        total = statistics.median(r["total_seconds"] for r in runs)
        volume = statistics.median(stage_seconds(r, "volume") for r in runs)
        medians[c] = (total, volume)
        q = runs[0]["quality"]
        print(f"  {'total':<14}{total:8.2f} s   {tets / total:10.0f} tets/s")
        for r in runs[0].get("ranks", []):
            print(f"  rank {r['rank']}: {r['subdomains']} subdomains, {r['tets']} tets, "
                  f"{r['seconds']:.1f} s meshing, peak {r['peak_rss_mib']:.0f} MiB")
        print(f"  min dihedral {q['dihedral_deg']['min']:.1f} deg, size ratio p50 "
              f"{q['size_ratio']['p50']:.2f} p99 {q['size_ratio']['p99']:.2f}, "
              f"CFL efficiency {q['cfl_efficiency']:.3f}")
    for c in cases:
        for base in cases:
            if base[0] == c[0] and base[1] == 1 and c[1] > 1:
                print(f"\nfmax {c[0]:g}: {c[1]} ranks x {c[2]} threads over 1 rank x {base[2]} "
                      f"threads: volume x{medians[base][1] / medians[c][1]:.2f}, "
                      f"end to end x{medians[base][0] / medians[c][0]:.2f}")
    print(f"\ntwo cores delivered x{statistics.median(capacity):.2f} of one (seed-small at 3 Hz, "
          f"alone and two at once; rounds: {', '.join(f'{c:.2f}' for c in capacity)})")
    return 0


if __name__ == "__main__":
    sys.exit(main())
