#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Which vertices hold a mesh's time step down: each vertex's own bound on the stable step of
the mass-lumped P1 acoustic operator, 2 / sqrt(K_ii / m_i) (the Rayleigh quotient of M^-1 K at
the vertex: a lower bound on lambda_max, so the step can be no larger than the smallest of
them), over the ideal lattice's step from the run's report. The report's fastest mode names
one vertex; this lists every vertex below a fraction of the ideal, by where it sits (box
corner, edge or face, interface, interior) and its tet count, to tell what limits the step
after the worst place is mended.

    bench/stiff_vertices.py PREFIX.h5 [--below 0.5] [--show 10]

Reads PREFIX.h5 (SeisSol PUML: connect, geometry, group, velocity) and PREFIX.report.json
(time_step.dt_ideal_s). Needs /usr/bin/python3 (numpy, h5py).
"""
import argparse
import collections
import json
import sys

import h5py
import numpy as np

sys.dont_write_bytecode = True

FACES = [(1, 2, 3), (0, 2, 3), (0, 1, 3), (0, 1, 2)]
BOX_SITES = ["interior", "box face", "box edge", "box corner"]


def vertex_step_bounds(conn, geometry, velocity):
    """Per vertex: 2 / sqrt(K_ii / m_i), K_ii = sum |V| / height^2, m_i = sum |V| / (4 v^2)."""
    p = geometry[conn]
    volume = np.abs(np.einsum("ij,ij->i", p[:, 1] - p[:, 0],
                              np.cross(p[:, 2] - p[:, 0], p[:, 3] - p[:, 0]))) / 6
    stiffness = np.zeros(len(geometry))
    mass = np.zeros(len(geometry))
    for k, (a, b, c) in enumerate(FACES):
        area = np.linalg.norm(np.cross(p[:, b] - p[:, a], p[:, c] - p[:, a]), axis=1) / 2
        height = 3 * volume / area
        np.add.at(stiffness, conn[:, k], volume / height**2)
        np.add.at(mass, conn[:, k], volume / (4 * velocity**2))
    return 2 / np.sqrt(stiffness / mass)


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("mesh", help="PREFIX.h5")
    ap.add_argument("--below", type=float, default=0.5, help="fraction of the ideal step")
    ap.add_argument("--show", type=int, default=10, help="stiffest vertices to list")
    args = ap.parse_args()
    with h5py.File(args.mesh, "r") as f:
        conn = f["/connect"][()].astype(np.int64)
        geometry = f["/geometry"][()]
        group = f["/group"][()]
        velocity = f["/velocity"][()].astype(np.float64)
    prefix = args.mesh[:-3] if args.mesh.endswith(".h5") else args.mesh
    report = json.load(open(prefix + ".report.json"))
    ratio = vertex_step_bounds(conn, geometry, velocity) / report["time_step"]["dt_ideal_s"]

    low, high = geometry.min(0), geometry.max(0)
    box_planes = ((geometry == low) | (geometry == high)).sum(1)
    group_min = np.full(len(geometry), np.iinfo(np.int64).max)
    group_max = np.full(len(geometry), np.iinfo(np.int64).min)
    for k in range(4):
        np.minimum.at(group_min, conn[:, k], group)
        np.maximum.at(group_max, conn[:, k], group)
    on_interface = group_min != group_max
    tets = np.bincount(conn.reshape(-1), minlength=len(geometry))

    def site(v):
        return BOX_SITES[box_planes[v]] + (" + interface" if on_interface[v] else "")

    measured = report["time_step"].get("dt_ratio")
    print(f"{args.mesh}: {len(geometry)} vertices; per-vertex bound over the ideal step: "
          f"median {np.median(ratio):.3f}, smallest {ratio.min():.3f}"
          + (f" (measured step {measured:.3f})" if measured is not None else ""))
    stiff = np.nonzero(ratio < args.below)[0]
    counts = collections.Counter(site(v) for v in stiff)
    print(f"below {args.below:g}: {len(stiff)}" +
          "".join(f", {kind} {n}" for kind, n in sorted(counts.items())))
    for v in np.argsort(ratio)[:args.show]:
        print(f"  {ratio[v]:.3f}  {site(v):<22} {tets[v]:3d} tets  at {geometry[v].round(1).tolist()}")


if __name__ == "__main__":
    main()
