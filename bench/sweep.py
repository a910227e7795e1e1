#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Sweep seistet over many seeded random-geology models (tests/geology/random_geology.py).

Meshes models START .. START+N-1 at each cells-per-element value (--fmax chosen so the target
edge at the model's median velocity spans that many of the smallest grid spacing, --epw 4),
with --threads 1 --check, and judges each mesh as tests/test_random_geology.py does (exit 0,
valid, conforming, no straddling tet, size ratio p99 <= 1.5, min dihedral >= 5 deg). Prints
one line per run, then the failures grouped by cause with the features of their models, the
worst min dihedral and size ratio, time per model and in total; writes a JSON summary.

    bench/sweep.py [--models 300] [--start-seed 1] [--cells 2,4,8] [--size small]
                   [--binary build/src/cli/seistet] [--jobs 1] [--ranks 1]
                   [--min-thickness M] [--arg=--min-region=0 ...] [--workdir DIR] [--json FILE]
    bench/sweep.py --compare-ranks [1,3] --models 5    # .h5 byte-identical on 1 and 3 ranks?
Needs /usr/bin/python3 (numpy, h5py).
"""
import argparse
import collections
import concurrent.futures
import json
import os
import re
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(ROOT, "tests", "geology"))
import harness  # noqa: E402


def cause_class(cause):
    """A failure cause without its numbers and places, to group failures."""
    c = re.sub(r"\(([-\d.e+]+, ){2}[-\d.e+]+\)", "(…)", cause)
    c = re.sub(r"edge \d+->\d+", "edge …", c)
    c = re.sub(r"region \d+", "region …", c)
    c = re.sub(r"patch \d+", "patch …", c)
    c = re.sub(r"-?\d+\|-?\d+", "a|b", c)
    c = re.sub(r"\d+(\.\d+)?", "N", c)
    c = re.sub(r"labels \[[^\]]*\] \(nodes \{[^}]*\}\)", "labels […]", c)
    c = re.sub(r"\{[^}]*\}", "{…}", c)
    c = re.sub(r"e\.g\. .*", "", c)
    return "; ".join(sorted(set(part.strip() for part in c.split(";"))))


def summarize(records, seconds):
    failed = [r for r in records if not r["ok"]]
    print(f"\n{len(records) - len(failed)}/{len(records)} runs passed, {len(failed)} failed; "
          f"{seconds:.1f} s in total, {seconds / max(1, len(records)):.2f} s per run "
          f"(mean meshing {sum(r['seconds'] for r in records) / max(1, len(records)):.2f} s)")
    meshed = [r for r in records if r["min_dihedral"] is not None]
    if meshed:
        w = min(meshed, key=lambda r: r["min_dihedral"])
        s = max(meshed, key=lambda r: r["size_ratio_p99"])
        print(f"worst min dihedral {w['min_dihedral']:.3f} deg (seed {w['seed']}, cells "
              f"{w['cells']:g}); worst size ratio p99 {s['size_ratio_p99']:.3f} (seed {s['seed']}, "
              f"cells {s['cells']:g})")
        # The thin-part rule (by default --min-face-thickness auto: one-node layers against
        # the top and bottom of the grid) should move at most 0.5 % of the volume.
        m = max(meshed, key=lambda r: r.get("moved_fraction", 0))
        over = [r for r in meshed if r.get("moved_fraction", 0) > 0.005]
        print(f"most volume moved by the thin-part rule {100 * m.get('moved_fraction', 0):.3f} % "
              f"(seed {m['seed']}, cells {m['cells']:g}); {len(over)} runs above 0.5 %"
              + (": " + " ".join(f"{r['seed']}@{r['cells']:g}" for r in over[:12]) if over else ""))
    # Runs whose record lacks either ratio are left out.
    stepped = sorted((r for r in records
                      if r.get("dt_ratio") is not None and r.get("work_ratio") is not None),
                     key=lambda r: r["dt_ratio"])
    if stepped:
        middle = lambda values: values[len(values) // 2]
        works = sorted(r["work_ratio"] for r in stepped)
        sites = collections.Counter(r["mode_site"] for r in stepped)
        print(f"time step / ideal lattice: median {middle(stepped)['dt_ratio']:.3f}, worst "
              f"{stepped[0]['dt_ratio']:.3f} (seed {stepped[0]['seed']}); solver work / ideal: "
              f"median {middle(works):.2f}, worst {works[-1]:.2f}; fastest mode at: " +
              ", ".join(f"{k} {v}" for k, v in sites.most_common()))
    groups = collections.defaultdict(list)
    everywhere = collections.Counter(f.split(":")[0] for r in records for f in r["features"].split())
    for r in failed:
        groups[cause_class(r["cause"])].append(r)
    if groups:
        print("\nfailures by cause:")
    for cause, rs in sorted(groups.items(), key=lambda kv: -len(kv[1])):
        features = collections.Counter(f.split(":")[0] for r in rs for f in r["features"].split())
        print(f"  {len(rs):3d} x {cause}")
        print("        seeds: " + " ".join(f"{r['seed']}@{r['cells']:g}" for r in rs))
        print("        features (these failures / all runs): " + ", ".join(
            f"{k} {v}/{everywhere[k]}" for k, v in features.most_common()))
    if failed:
        failing = collections.Counter(f.split(":")[0] for r in failed for f in r["features"].split())
        print("\nfailure rate by feature: " + ", ".join(
            f"{k} {failing[k]}/{n}" for k, n in everywhere.most_common()))
    for r in failed:
        print(f"  seed {r['seed']} cells {r['cells']:g}: {r['cause']}")
    return failed, groups


def compare_ranks(args, binary, workdir, extra):
    ranks = [int(n) for n in args.compare_ranks.split(",")]
    mpiexec = harness.find_mpiexec()
    problems = 0
    for k in range(args.models):
        seed = args.start_seed + k
        for cells in args.cells:
            md5s = {}
            for n in ranks:
                rec = harness.run_model(binary, seed, cells, workdir, args.size, n, mpiexec,
                                        extra, args.timeout, keep=True,
                                        name=f"rg{seed}-c{cells:g}-n{n}")
                md5s[n] = rec.get("h5_md5") if rec["exit"] == 0 else f"exit {rec['exit']}"
                print(f"seed {seed} cells {cells:g} ranks {n}: exit {rec['exit']} "
                      f"{md5s[n]} {rec['seconds']:.1f} s" +
                      ("" if rec["exit"] == 0 else f"  ({rec['cause']})"), flush=True)
            same = len(set(md5s.values())) == 1 and all(
                m and not m.startswith("exit") for m in md5s.values())
            print(f"seed {seed} cells {cells:g}: " + ("identical" if same else "DIFFER"),
                  flush=True)
            problems += not same
    print(f"{problems} models differ between ranks {ranks}" if problems else
          f"all identical on ranks {ranks}")
    return 1 if problems else 0


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--models", type=int, default=300)
    parser.add_argument("--start-seed", type=int, default=1)
    parser.add_argument("--cells", default="2,3,4,5,6,8",
                        help="cells per element, comma-separated (default 2,3,4,5,6,8)")
    parser.add_argument("--size", default="small", choices=("small", "medium"))
    parser.add_argument("--binary", default=os.path.join(ROOT, "build", "src", "cli", "seistet"))
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (default 1)")
    parser.add_argument("--ranks", type=int, default=1, help="MPI ranks per run (mpiexec)")
    parser.add_argument("--min-thickness", help="passed through as --min-thickness VALUE")
    parser.add_argument("--arg", action="append", default=[],
                        help="one more seistet argument (repeat), e.g. --arg=--min-region=0")
    parser.add_argument("--timeout", type=float, default=300, help="seconds per run")
    parser.add_argument("--workdir", help="where models and meshes go (default: a temp dir)")
    parser.add_argument("--keep", action="store_true", help="keep the meshes of passing runs")
    parser.add_argument("--json", help="summary file (default WORKDIR/sweep.json)")
    parser.add_argument("--compare-ranks", nargs="?", const="1,3", metavar="R1,R2",
                        help="instead: mesh each model on these rank counts (default 1,3) and "
                             "check the .h5 files are byte-identical (md5)")
    args = parser.parse_args()
    args.cells = [float(c) if "." in c else int(c) for c in args.cells.split(",")]
    binary = os.path.abspath(args.binary)
    workdir = args.workdir or tempfile.mkdtemp(prefix="seistet-sweep-")
    os.makedirs(workdir, exist_ok=True)
    extra = []
    for a in args.arg:
        extra += a.split("=", 1) if a.startswith("--") and "=" in a else [a]
    if args.min_thickness is not None:
        extra += ["--min-thickness", args.min_thickness]
    print(f"sweep: {args.models} models from seed {args.start_seed}, cells {args.cells}, "
          f"{args.ranks} rank(s), {args.jobs} job(s), workdir {workdir}"
          + (f", extra {' '.join(extra)}" if extra else ""), flush=True)
    if args.compare_ranks:
        return compare_ranks(args, binary, workdir, extra)

    mpiexec = harness.find_mpiexec()
    runs = [(args.start_seed + k, c) for k in range(args.models) for c in args.cells]
    start = time.monotonic()

    def one(run):
        seed, cells = run
        return harness.run_model(binary, seed, cells, workdir, args.size, args.ranks, mpiexec,
                                 extra, args.timeout, args.keep)

    records = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        for rec in pool.map(one, runs):
            records.append(rec)
            print(harness.format_line(rec), flush=True)
    total = time.monotonic() - start
    failed, groups = summarize(records, total)
    out = args.json or os.path.join(workdir, "sweep.json")
    meshed = [r for r in records if r["min_dihedral"] is not None]
    with open(out, "w") as f:
        json.dump({"models": args.models, "start_seed": args.start_seed, "cells": args.cells,
                   "ranks": args.ranks, "extra_args": extra, "binary": binary,
                   "runs": len(records), "failed": len(failed), "seconds": round(total, 1),
                   "worst_min_dihedral": min((r["min_dihedral"] for r in meshed), default=None),
                   "worst_size_ratio_p99": max((r["size_ratio_p99"] for r in meshed),
                                               default=None),
                   "causes": {c: [f"{r['seed']}@{r['cells']:g}" for r in rs]
                              for c, rs in groups.items()},
                   "records": records}, f, indent=1)
    print(f"summary: {out}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
