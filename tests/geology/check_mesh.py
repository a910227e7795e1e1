# SPDX-License-Identifier: AGPL-3.0-or-later
"""Checks a seistet mesh (PREFIX.h5 in SeisSol's PUML layout + PREFIX.report.json) against the
random-geology model it was made from (numpy + h5py).

    result = check_mesh(prefix, model)          # model = random_geology.make_model(...)
    result["ok"], result["problems"]

The result dict:
  valid          every tet positively oriented, every interior face shared by exactly two tets
                 (none by three), hull faces tagged non-zero and interior faces 0, no duplicate
                 or unused vertices, mesh volume = domain volume (box minus air) within tolerance
  conformity     report.json's own conformity verdict (--check) and straddling count
  straddling     tets whose centroid lies more than 1.5 grid spacings (per axis) from every node
                 of another label, yet whose region (/group) maps to a different label (a region
                 maps to the label most of its tets' centroids are nearest to) -- must be 0
  labels_merged_for_size  materials without a region whose volume is below the report's
                 small_regions.min_volume_m3 (merged by --min-region, as the report lists): accepted
  straddling_in_merged_parts  straddling tets inside the node box of a part the report's
                 small_regions lists as merged into the tet's region: accepted
  size_ratio_p99 edge/target p99 from report.json
  min_dihedral   report.json's minimum dihedral angle, and recomputed from the mesh
"""
import json
import os
import sys

import h5py
import numpy as np

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
from check_puml import FACES, face_keys, multiplicities, signed_volumes  # noqa: E402

WINDOW = 1.5  # grid spacings (per axis) that make a centroid "deep" inside one label


def dihedral_angles(geom, conn):
    """The 6 interior dihedral angles (degrees) of every tet, shape (n, 6)."""
    p = geom[conn]  # (n, 4, 3)
    # Outward normal of the face opposite vertex k.
    normals = []
    for k in range(4):
        a, b, c = (p[:, i] for i in range(4) if i != k)
        nrm = np.cross(b - a, c - a)
        inward = np.einsum("ij,ij->i", nrm, p[:, k] - a) > 0
        nrm[inward] *= -1
        normals.append(nrm / np.linalg.norm(nrm, axis=1, keepdims=True))
    out = []
    for i in range(4):
        for j in range(i + 1, 4):
            cos = np.clip(np.einsum("ij,ij->i", normals[i], normals[j]), -1.0, 1.0)
            out.append(180.0 - np.degrees(np.arccos(cos)))
    return np.stack(out, axis=1)


def node_coordinates(points, d, o, shape):
    """Fractional grid indices (i3, i2, i1) of points (x, y, z)."""
    return np.stack(((points[:, 1] - o[2]) / d[2], (points[:, 0] - o[1]) / d[1],
                     (points[:, 2] - o[0]) / d[0]), axis=1)


def nearest_labels(labels, u):
    idx = np.rint(u).astype(np.int64)
    for a in range(3):
        np.clip(idx[:, a], 0, labels.shape[a] - 1, out=idx[:, a])
    return labels[idx[:, 0], idx[:, 1], idx[:, 2]]


def deep_labels(labels, u):
    """Per point: the label if every node within WINDOW spacings (per axis) has it, else -2."""
    n = len(u)
    lo = np.ceil(u - WINDOW).astype(np.int64)
    result = np.full(n, -3, dtype=np.int64)  # -3: not set yet
    mixed = np.zeros(n, bool)
    for a in range(4):
        for b in range(4):
            for c in range(4):
                i = lo + np.array([a, b, c])
                inside = np.all(i <= u + WINDOW, axis=1)
                for ax in range(3):
                    inside &= (i[:, ax] >= 0) & (i[:, ax] < labels.shape[ax])
                if not inside.any():
                    continue
                w = np.flatnonzero(inside)
                lab = labels[i[w, 0], i[w, 1], i[w, 2]].astype(np.int64)
                unset = result[w] == -3
                result[w[unset]] = lab[unset]
                mixed[w[~unset & (result[w] != lab)]] = True
    result[mixed] = -2
    return result


def node_volumes(shape, d):
    """Per node of a (n3, n2, n1) grid: its cell clipped to the node box (half at the ends)."""
    w = [np.full(n, dd) for n, dd in zip(shape, (d[2], d[1], d[0]))]
    for a in w:
        a[0] = a[-1] = a[0] / 2
    return w[0][:, None, None] * w[1][None, :, None] * w[2][None, None, :]


def check_validity(geom, conn, bnd, labels, d, o):
    problems, info = [], {}
    nt, nv = len(conn), len(geom)
    if nt == 0 or int(conn.max()) >= nv:
        return ["/connect is empty or indexes past /geometry"], info
    vol = signed_volumes(geom, conn)
    info["non_positive_tets"] = int((vol <= 0).sum())
    if info["non_positive_tets"]:
        problems.append(f"{info['non_positive_tets']} tets not positively oriented")
    used = np.zeros(nv, bool)
    used[conn.ravel()] = True
    if not used.all():
        problems.append(f"{int((~used).sum())} unused vertices")
    info["duplicate_vertices"] = nv - len(np.unique(geom, axis=0))
    if info["duplicate_vertices"]:
        problems.append(f"{info['duplicate_vertices']} duplicate vertices")
    mult = multiplicities(face_keys(conn, nv))
    field = bnd.view(np.uint32)
    tags = np.concatenate([(field >> np.uint32(8 * k)).astype(np.uint8) for k in range(4)])
    info["overshared_faces"] = int((mult > 2).sum())
    if info["overshared_faces"]:
        problems.append(f"{info['overshared_faces']} tet sides share a face with two others")
    hull = mult == 1
    info["hull_faces"] = int(hull.sum())
    info["untagged_hull_faces"] = int((hull & (tags == 0)).sum())
    info["tagged_interior_faces"] = int(((mult == 2) & (tags != 0)).sum())
    if info["untagged_hull_faces"]:
        problems.append(f"{info['untagged_hull_faces']} hull faces with boundary tag 0")
    if info["tagged_interior_faces"]:
        problems.append(f"{info['tagged_interior_faces']} interior face sides tagged non-zero")
    # Domain volume: the box, minus air. With air the ground lies between nodes, so compare
    # with the nodes' dual cells and allow one vertical spacing over the footprint.
    n3, n2, n1 = labels.shape
    extent = np.array([(n1 - 1) * d[0], (n2 - 1) * d[1], (n3 - 1) * d[2]])
    box = float(np.prod(extent))
    total = float(vol.sum())
    info["volume_m3"] = total
    if (labels < 0).any():
        expected = float(node_volumes(labels.shape, d)[labels >= 0].sum())
        tolerance = extent[1] * extent[2] * d[0]
    else:
        expected, tolerance = box, 1e-9 * box
    info["domain_volume_m3"] = expected
    if abs(total - expected) > tolerance:
        problems.append(f"mesh volume {total:.6g} m3, domain {expected:.6g} m3")
    return problems, info


def check_mesh(prefix, model):
    """The dict described in the module docstring; result['ok'] is the verdict of every check
    except size ratio and dihedral angle, which callers bound themselves."""
    _, labels, d, o, _ = model
    # problems: the mesh is broken (validity, conformity); region_problems: it does not follow
    # the generator's materials (straddling tets, lost materials).
    result = {"problems": [], "region_problems": []}
    with open(prefix + ".report.json") as f:
        report = json.load(f)
    q = report["quality"]
    result["tets"] = q["tets"]
    result["size_ratio_p99"] = q["size_ratio"]["p99"]
    result["min_dihedral_report"] = q["dihedral_deg"]["min"]
    result["worst_dihedral_at"] = q.get("worst_dihedral_at")
    conformity = report.get("conformity")
    followed = report.get("interfaces_followed")
    result["conformity_ok"] = bool(conformity and conformity.get("ok"))
    result["report_straddling"] = followed.get("straddling_tets") if followed else None
    if not result["conformity_ok"]:
        result["problems"].append(f"report conformity not ok: {conformity}")
    if followed and followed.get("straddling_tets"):
        result["region_problems"].append(
            f"report: {followed['straddling_tets']} straddling tets")

    with h5py.File(prefix + ".h5", "r") as f:
        conn, geom = f["/connect"][()].astype(np.int64), f["/geometry"][()]
        group, bnd = f["/group"][()], f["/boundary"][()]
    problems, info = check_validity(geom, conn, bnd, labels, d, o)
    result["valid"] = not problems
    result["validity"] = info
    result["problems"] += problems

    angles = dihedral_angles(geom, conn)
    result["min_dihedral"] = float(angles.min())

    centroids = geom[conn].mean(axis=1)
    u = node_coordinates(centroids, d, o, labels.shape)
    nearest = nearest_labels(labels, u)
    region_label = {}
    for r in np.unique(group):
        lab = nearest[group == r]
        lab = lab[lab >= 0]
        region_label[int(r)] = int(np.bincount(lab).argmax()) if len(lab) else -1
    result["region_labels"] = region_label
    deep = deep_labels(labels, u)
    mapped = np.vectorize(region_label.get)(group) if len(group) else group
    lost = set(range(int(labels.max()) + 1)) - set(region_label.values())
    result["labels_without_region"] = sorted(lost)
    # A material smaller than the --min-region volume that the report says it merged is the
    # documented outcome (a body under one element), not a lost one.
    small = report.get("small_regions", {})
    if small.get("merged"):
        cells = node_volumes(labels.shape, d)
        merged = {k for k in lost if cells[labels == k].sum() < small["min_volume_m3"]}
    else:
        merged = set()
    result["labels_merged_for_size"] = sorted(merged)
    bad = (deep >= 0) & (deep != mapped)
    # A deep centroid in air (label -1) is a tet outside the domain.
    bad |= deep == -1
    # Tets deep in a label that no region represents: the material was lost (merged into a
    # neighbour, e.g. by --min-region), counted apart from tets across a kept interface.
    in_lost = bad & np.isin(deep, sorted(lost))
    in_merged = bad & np.isin(deep, sorted(merged))
    # Tets in a part of a material that the report says was merged into their region (a part
    # under --min-region, cut off by a fault or a pinch-out): within that part's node box.
    in_merged_part = np.zeros(len(bad), bool)
    for m in small.get("merged", []):
        first, last = m.get("first_node_xyz"), m.get("last_node_xyz")
        if first is None:
            continue
        lo = np.array([first[1], first[0], first[2]]) - 0.5  # (i3, i2, i1) as u
        hi = np.array([last[1], last[0], last[2]]) + 0.5
        inside = np.all((u >= lo) & (u <= hi), axis=1)
        in_merged_part |= bad & inside & (group.ravel() == m["into_region"])
    result["straddling"] = int(bad.sum())
    result["straddling_in_lost_labels"] = int(in_lost.sum())
    result["straddling_in_merged_parts"] = int(in_merged_part.sum())
    in_lost &= ~in_merged_part
    across = bad & ~in_lost & ~in_merged_part
    if across.any():
        worst = centroids[np.flatnonzero(across)[:3]]
        result["region_problems"].append(
            f"{int(across.sum())} tets deep inside one label in a region of another, e.g. "
            + ", ".join("(%.0f, %.0f, %.0f)" % tuple(c) for c in worst))
    if (in_lost & ~in_merged).any():
        sizes = {int(k): int((labels == k).sum()) for k in sorted(lost - merged)}
        result["region_problems"].append(
            f"labels {sorted(lost - merged)} (nodes {sizes}) have no region: "
            f"{int((in_lost & ~in_merged).sum())} tets "
            "deep inside them belong to a neighbour's region")
    result["ok"] = not result["problems"] and not result["region_problems"]
    return result


if __name__ == "__main__":
    import argparse
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import random_geology
    parser = argparse.ArgumentParser(description="check a mesh of a random-geology model")
    parser.add_argument("prefix")
    parser.add_argument("seed", type=int)
    args = parser.parse_args()
    print(json.dumps(check_mesh(args.prefix, random_geology.make_model(args.seed)), indent=1))
