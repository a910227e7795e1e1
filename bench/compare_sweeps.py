#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Compares two bench/sweep.py summaries (A = before, B = after) run by run, keyed by (seed,
cells): runs that pass, mesh, fall below the angle floor or below 1 deg, straddle a region,
exceed the size ratio p99; the median minimum dihedral; the runs whose minimum angle got better
or worse by more than 0.1 deg; meshes unchanged (same .h5 md5); mean meshing time; and where both
reports have it, the stable time step over the ideal lattice's (median, and the median and
extremes of the per-run ratio B / A).

    bench/compare_sweeps.py A/sweep.json B/sweep.json [--floor 5]
"""
import argparse
import json
import statistics


def figures(records, floor):
    meshed = [r for r in records if r["min_dihedral"] is not None]
    angles = [r["min_dihedral"] for r in meshed]
    return {
        "runs": len(records),
        "pass": sum(r["ok"] for r in records),
        "meshed": len(meshed),
        f"below {floor:g} deg": sum(a < floor for a in angles),
        "below 1 deg": sum(a < 1 for a in angles),
        "straddling": sum("straddling" in (r["cause"] or "") for r in records),
        "p99 > 1.5": sum(r["size_ratio_p99"] > 1.5 for r in meshed),
        "median min dihedral": round(statistics.median(angles), 3) if angles else None,
        "mean seconds": round(statistics.mean(r["seconds"] for r in records), 3),
        "median dt / ideal": median_of(r.get("dt_ratio") for r in meshed),
        "median work / ideal": median_of(r.get("work_ratio") for r in meshed),
    }


def median_of(values):
    values = [v for v in values if v is not None]
    return round(statistics.median(values), 4) if values else None


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("before")
    ap.add_argument("after")
    ap.add_argument("--floor", type=float, default=5.0)
    args = ap.parse_args()
    a, b = (json.load(open(p))["records"] for p in (args.before, args.after))
    key = lambda r: (r["seed"], r["cells"])  # noqa: E731
    common = sorted(set(map(key, a)) & set(map(key, b)))
    by_a, by_b = {key(r): r for r in a}, {key(r): r for r in b}
    fa = figures([by_a[k] for k in common], args.floor)
    fb = figures([by_b[k] for k in common], args.floor)
    print(f"{len(common)} runs in both")
    for name in fa:
        print(f"  {name:<22} {fa[name]!s:>10} -> {fb[name]!s:<10}")
    better, worse, same_mesh = [], [], 0
    for k in common:
        ra, rb = by_a[k], by_b[k]
        same_mesh += bool(ra.get("h5_md5")) and ra.get("h5_md5") == rb.get("h5_md5")
        if ra["min_dihedral"] is None or rb["min_dihedral"] is None:
            continue
        delta = rb["min_dihedral"] - ra["min_dihedral"]
        if delta > 0.1:
            better.append((k, ra["min_dihedral"], rb["min_dihedral"]))
        elif delta < -0.1:
            worse.append((k, ra["min_dihedral"], rb["min_dihedral"]))
    print(f"  same .h5: {same_mesh}; min dihedral better by > 0.1 deg: {len(better)}, "
          f"worse: {len(worse)}")
    for (seed, cells), x, y in sorted(worse, key=lambda w: w[2] - w[1])[:10]:
        print(f"    worse: seed {seed}@{cells:g} {x:.2f} -> {y:.2f} deg")
    steps = sorted((by_b[k]["dt_ratio"] / by_a[k]["dt_ratio"], k) for k in common
                   if by_a[k].get("dt_ratio") and by_b[k].get("dt_ratio"))
    if steps:
        print(f"  time step B / A per run: median {statistics.median(s for s, _ in steps):.3f}, "
              f"{sum(s > 1.01 for s, _ in steps)} up by > 1 %, "
              f"{sum(s < 0.99 for s, _ in steps)} down by > 1 %; lowest "
              + ", ".join(f"{s:.3f} (seed {k[0]}@{k[1]:g})" for s, k in steps[:3]))


if __name__ == "__main__":
    main()
