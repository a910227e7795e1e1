#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Cost model of a parallel seistet run, fitted to measured reports, and its predictions.

Fits, from PREFIX.report.json files of one-rank runs (bench/run.py --keep DIR):
  * per-subdomain volume time   t(n) = c n^p          (n tets; least squares in log-log over all
                                                       subdomains; p > 1: TetGen slows per tet
                                                       as subdomains grow), and a + b n for reference
  * rank-0 serial stages        S = sigma * grid nodes (model .. interfaces, and the part of the
                                                       surface stage outside the patch tasks:
                                                       they work on the grid)
  * surface patch tasks         R = their summed seconds, spread over the ranks but never shorter
                                    than the critical path (the slowest patch of each round);
                                    both scale with the fine triangles, grid nodes^(2/3)
  * output                      bytes / second of the write stage
and predicts, for a job of TETS tets cut into 4 blocks per rank (--block-fraction 1/(4P)), the
wall time and parallel efficiency E(P) = T_1(P) / (P T(P)) for P ranks (T_1: the same blocks on
one rank), with
  T(P) = S + max(R / P, critical path) + max(LPT makespan of the blocks over P ranks, rank 0's
  task preparation and shipping) + W(P).
Two scenarios for the grid the job comes from: the grid of the fitted runs (the surfaces keep
their cost), or a grid refined with the mesh (h / spacing as fitted: grid nodes grow with tets).
Usage:
    bench/cost_model.py REPORT.json... [--grid-nodes 25518336] [--tets 1e9]
                        [--fs-bandwidth 5e9] [--link-bandwidth 5e9]
"""
import argparse
import heapq
import json
import statistics
import sys

import numpy as np

SERIAL_STAGES = ("model", "size field", "segmentation", "thickness", "blocks", "interfaces",
                 "surfaces")  # minus the patch tasks, which run on every rank
BYTES_PER_TET = 8 * 4 + 4 + 4 + 4      # /connect, /group, /boundary, /velocity
BYTES_PER_VERTEX = 8 * 3               # /geometry
VERTICES_PER_TET = 1 / 5.9             # measured on seed: 5.28 M tets, 0.90 M vertices
WINDOW_BYTES_PER_NODE = 9 * 1.3        # size, velocity, member; windows overlap by ~30 %


def lpt_makespan(times, ranks):
    """Largest first to whichever rank is free, as the scheduler does."""
    loads = [0.0] * ranks
    heapq.heapify(loads)
    for t in sorted(times, reverse=True):
        heapq.heappush(loads, heapq.heappop(loads) + t)
    return max(loads)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("reports", nargs="+")
    parser.add_argument("--grid-nodes", type=float, default=447 * 223 * 256,
                        help="grid nodes of the fitted runs (default: seed)")
    parser.add_argument("--tets", type=float, default=1e9)
    parser.add_argument("--fs-bandwidth", type=float, default=5e9,
                        help="aggregate parallel file system bandwidth, bytes/s (assumed)")
    parser.add_argument("--link-bandwidth", type=float, default=5e9,
                        help="rank 0's network bandwidth for shipping tasks, bytes/s (assumed)")
    args = parser.parse_args()

    reports = [json.load(open(p)) for p in args.reports]
    # One rank and one thread: the patch seconds are then the surface stage's patch wall time.
    reports = [r for r in reports
               if len(r.get("ranks", [])) <= 1 and r.get("options", {}).get("threads") == 1]
    if not reports:
        sys.exit("no one-rank, one-thread reports given")
    n = np.array([s["tets"] for r in reports for s in r["subdomains"]], float)
    t = np.array([s["seconds"] for r in reports for s in r["subdomains"]], float)
    (a, b), *_ = np.linalg.lstsq(np.vstack([np.ones_like(n), n]).T, t, rcond=None)
    fit = np.vstack([np.ones_like(n), n]).T @ (a, b)
    r2 = 1 - ((t - fit) ** 2).sum() / ((t - t.mean()) ** 2).sum()
    keep = (n > 0) & (t > 0)
    p_exp, log_c = np.polyfit(np.log(n[keep]), np.log(t[keep]), 1)
    c = np.exp(log_c)
    per_task = lambda size: c * size ** p_exp
    stage = lambda r, name: sum(s["seconds"] for s in r["stages"] if s["stage"] == name)
    patches = statistics.median(r["surfaces"]["patch_seconds"] for r in reports)
    critical = statistics.median(r["surfaces"]["patch_critical_seconds"] for r in reports)
    serial = statistics.median(sum(stage(r, s) for s in SERIAL_STAGES) -
                               r["surfaces"]["patch_seconds"] for r in reports)
    sigma = serial / args.grid_nodes
    tets = statistics.median(r["quality"]["tets"] for r in reports)
    write = statistics.median(stage(r, "write") for r in reports)
    # Rank 0's work per task besides meshing (cutting the window, encoding, shipping, decoding):
    # the volume stage minus the subdomains' own seconds; it scales with the window nodes.
    prepare = statistics.median(stage(r, "volume") - sum(s["seconds"] for s in r["subdomains"])
                                for r in reports)
    written = tets * BYTES_PER_TET + tets * VERTICES_PER_TET * BYTES_PER_VERTEX
    print(f"fitted on {len(reports)} one-rank runs, {len(n)} subdomains of "
          f"{n.min():.0f} .. {n.max():.0f} tets ({tets:.0f} tets per run):")
    print(f"  volume   t(n) = {c:.3g} s * n^{p_exp:.3f}   (linear fit: {a:.3f} s + "
          f"{b * 1e6:.3f} us * n, r^2 {r2:.3f}; {1 / b:.0f} tets/s per rank)")
    print(f"  serial   S = {serial:.1f} s on {args.grid_nodes:.3g} grid nodes "
          f"= {sigma * 1e9:.0f} ns per node")
    print(f"  patches  R = {patches:.1f} s of patch tasks, critical path {critical:.1f} s")
    print(f"  tasks    {prepare:.1f} s of rank-0 task preparation and transfer = "
          f"{prepare / args.grid_nodes * 1e9:.0f} ns per grid node")
    print(f"  write    {written / write / 1e6:.0f} MB/s here (the model uses --fs-bandwidth "
          f"{args.fs_bandwidth / 1e9:g} GB/s)")

    for scenario, grid_nodes in (("same grid", args.grid_nodes),
                                 ("grid refined with the mesh",
                                  args.grid_nodes * args.tets / tets)):
        S = sigma * grid_nodes
        surface_growth = (grid_nodes / args.grid_nodes) ** (2 / 3)
        R, critical_path = patches * surface_growth, critical * surface_growth
        W = (args.tets * BYTES_PER_TET + args.tets * VERTICES_PER_TET * BYTES_PER_VERTEX) / \
            args.fs_bandwidth
        ship = max(grid_nodes * WINDOW_BYTES_PER_NODE / args.link_bandwidth,
                   prepare / args.grid_nodes * grid_nodes)
        # One rank meshing the same blocks as P ranks would (the work does not depend on P only
        # through the block size): efficiency compares against the 8-rank blocks done serially.
        print(f"\n{args.tets:.3g} tets, {scenario} ({grid_nodes:.3g} nodes): serial rank-0 "
              f"stages {S:.0f} s, patch tasks {R:.0f} s (critical path {critical_path:.0f} s), "
              f"write {W:.0f} s, rank-0 task preparation and shipping {ship:.0f} s")
        print(f"  {'ranks':>6} {'blocks':>7} {'tets/block':>11} {'volume s':>9} {'total s':>8} "
              f"{'efficiency':>10}")
        for ranks in (8, 16, 32, 64, 128, 256, 512, 1024):
            blocks = 4 * ranks
            per_block = args.tets / blocks
            # Blocks differ from their expected size by a few per cent (measured +-4 %).
            sizes = [per_block * (0.96 + 0.08 * ((k * 37) % 101) / 100) for k in range(blocks)]
            work = sum(per_task(s) for s in sizes)
            volume = max(lpt_makespan([per_task(s) for s in sizes], ranks), ship)
            surfaces = max(R / ranks, critical_path)
            total = S + surfaces + volume + W
            serial_total = S + R + work + W  # the same blocks on one rank
            print(f"  {ranks:>6} {blocks:>7} {per_block:>11.3g} {volume:>9.0f} {total:>8.0f} "
                  f"{serial_total / (ranks * total):>10.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
