#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Where a mesh's slivers sit: classifies every tet below a dihedral angle by how it touches
the surfaces (region interfaces and the box hull), to tell slivers the surface forces from
slivers TetGen leaves inside a region.

    bench/slivers.py PREFIX.h5 [PREFIX.h5 ...] [--below 5] [--show 5]

Per mesh and in total: the count of tets below the angle in each class
  pinned-face   all four vertices on surfaces, at least one face on a surface: the tet sits on
                a surface triangle and TetGen (-Y, no boundary Steiner points) had no interior
                vertex to move or insert
  pinned-span   all four vertices on surfaces, no face on one: spans a thin gap or a fold
  interior      at least one vertex off every surface: TetGen's own sliver
and, for the pinned classes, the smallest angle of their surface triangles and whether their
vertices lie on two or more different surfaces (a junction). Needs /usr/bin/python3 (numpy,
h5py).
"""
import argparse
import collections
import sys

import h5py
import numpy as np

sys.dont_write_bytecode = True


def dihedral_angles(p):
    """Six dihedral angles (degrees) of each tet p[:, 4, 3]."""
    pairs = [(0, 1, 2, 3), (0, 2, 1, 3), (0, 3, 1, 2), (1, 2, 0, 3), (1, 3, 0, 2), (2, 3, 0, 1)]
    out = []
    for a, b, c, d in pairs:
        e = p[:, b] - p[:, a]
        n1 = np.cross(e, p[:, c] - p[:, a])
        n2 = np.cross(e, p[:, d] - p[:, a])
        cos = (n1 * n2).sum(1) / (np.linalg.norm(n1, axis=1) * np.linalg.norm(n2, axis=1) + 1e-300)
        out.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.stack(out, 1)


def triangle_min_angle(p):
    """Smallest angle (degrees) of each triangle p[:, 3, 3]."""
    angles = []
    for k in range(3):
        u = p[:, (k + 1) % 3] - p[:, k]
        v = p[:, (k + 2) % 3] - p[:, k]
        cos = (u * v).sum(1) / (np.linalg.norm(u, axis=1) * np.linalg.norm(v, axis=1) + 1e-300)
        angles.append(np.degrees(np.arccos(np.clip(cos, -1, 1))))
    return np.min(np.stack(angles, 1), 1)


FACES = np.array([[1, 2, 3], [0, 2, 3], [0, 1, 3], [0, 1, 2]])


def classify(path, below):
    with h5py.File(path, "r") as f:
        conn = f["/connect"][()].astype(np.int64)
        geom = f["/geometry"][()]
        group = f["/group"][()].astype(np.int64)
    nt = len(conn)
    faces = np.sort(conn[:, FACES].reshape(-1, 3), 1)
    key, inverse, counts = np.unique(faces, axis=0, return_inverse=True, return_counts=True)
    inverse = inverse.reshape(-1)
    owner_group = group[np.arange(4 * nt) // 4]
    # A face is on a surface when it is on the hull or its two tets are in different groups.
    g_min = np.full(len(key), np.iinfo(np.int64).max)
    g_max = np.full(len(key), np.iinfo(np.int64).min)
    np.minimum.at(g_min, inverse, owner_group)
    np.maximum.at(g_max, inverse, owner_group)
    surface_face = (counts == 1) | (g_min != g_max)
    # Surface id of a face: (lower group, upper group), hull faces (group, -1).
    surface_id = np.where(counts == 1, -1, g_max) * 100003 + g_min
    on_surface = np.zeros(len(geom), bool)
    on_surface[key[surface_face].reshape(-1)] = True
    vertex_surfaces = collections.defaultdict(set)
    for f_index in np.nonzero(surface_face)[0]:
        for v in key[f_index]:
            vertex_surfaces[int(v)].add(int(surface_id[f_index]))

    angles = dihedral_angles(geom[conn]).min(1)
    bad = np.nonzero(angles < below)[0]
    rows = []
    for t in bad:
        vs = conn[t]
        pinned = bool(on_surface[vs].all())
        tet_faces = inverse[4 * t:4 * t + 4]
        surf = [k for k in range(4) if surface_face[tet_faces[k]]]
        if not pinned:
            cls = "interior"
        elif surf:
            cls = "pinned-face"
        else:
            cls = "pinned-span"
        tri_angle = None
        if surf:
            tri_angle = float(triangle_min_angle(geom[conn[t][FACES[surf]]]).min())
        surfaces = set().union(*(vertex_surfaces.get(int(v), set()) for v in vs))
        # A junction: no single surface holds all four vertices.
        junction = pinned and not any(all(s in vertex_surfaces[int(v)] for v in vs)
                                      for s in surfaces)
        rows.append({"tet": int(t), "angle": float(angles[t]), "class": cls,
                     "surface_triangle_min_angle": tri_angle, "junction": junction,
                     "centroid": geom[vs].mean(0).round(1).tolist()})
    return nt, rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("meshes", nargs="+")
    ap.add_argument("--below", type=float, default=5.0, help="dihedral angle in degrees")
    ap.add_argument("--show", type=int, default=3, help="worst tets to list per mesh")
    args = ap.parse_args()
    total = collections.Counter()
    for path in args.meshes:
        nt, rows = classify(path, args.below)
        counts = collections.Counter(r["class"] for r in rows)
        junctions = sum(r["junction"] for r in rows)
        total.update(counts)
        total["junction"] += junctions
        total["meshes with any"] += bool(rows)
        worst = min((r["angle"] for r in rows), default=None)
        print(f"{path}: {nt} tets, {len(rows)} below {args.below:g} deg "
              f"({', '.join(f'{k} {v}' for k, v in sorted(counts.items())) or 'none'}; "
              f"{junctions} at junctions)" + (f", worst {worst:.2f} deg" if rows else ""))
        for r in sorted(rows, key=lambda r: r["angle"])[:args.show]:
            tri = r["surface_triangle_min_angle"]
            print(f"    {r['angle']:6.2f} deg  {r['class']:<11} "
                  f"{'junction' if r['junction'] else 'one surface':<11} surface triangle "
                  f"{'-' if tri is None else f'{tri:5.1f} deg'}  at {r['centroid']}")
    if len(args.meshes) > 1:
        print("total: " + ", ".join(f"{k} {v}" for k, v in sorted(total.items())))


if __name__ == "__main__":
    main()
