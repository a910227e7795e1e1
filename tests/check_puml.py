#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Checks a PUML mesh (PREFIX.h5 + PREFIX.xdmf) as SeisSol reads it, or compares two meshes.

  check_puml.py PREFIX [--box] [--groups N] [--z-up]   checks PREFIX.h5 and PREFIX.xdmf (with
                                              --z-up the top, the free surface, is z-max)
  check_puml.py --same A.h5 B.h5              are the datasets of A and B byte-identical?

Exit code 0 when every check passes, 1 when one fails (each failure is printed).
Needs numpy and h5py (/usr/bin/python3 has both).
"""
import argparse
import os
import sys
import xml.etree.ElementTree as ET

import h5py
import numpy as np

# The local faces of a tetrahedron in PUML order, which is the order of the 8-bit fields of
# /boundary (face i in bits 8i..8i+7): PUML Numbering.h {1,0,2},{0,1,3},{1,2,3},{2,0,3}, the same
# vertex sets as SeisSol's documented s_vert [0,2,1],[0,1,3],[1,2,3],[0,3,2]. SeisSol's internal
# order {0,2,1},{0,1,3},{0,3,2},{1,2,3} differs (faces 2, 3 swapped: PumlFaceToSeisSol={0,1,3,2}).
FACES = np.array([[1, 0, 2], [0, 1, 3], [1, 2, 3], [2, 0, 3]])
# Dataset: (dtype, shape after the first dimension).
DATASETS = {"/connect": ("<u8", (4,)), "/geometry": ("<f8", (3,)), "/group": ("<i4", ()),
            "/boundary": ("<i4", ()), "/velocity": ("<f4", ())}
FREE_SURFACE, ABSORBING = 1, 5


class Checker:
    def __init__(self):
        self.failures = 0

    def check(self, ok, message):
        if not ok:
            self.failures += 1
            print("FAIL:", message)
        return ok


def attr_string(value):
    """An HDF5 string attribute as str, whether h5py gives str, bytes or a one-element array."""
    if isinstance(value, np.ndarray) and value.size == 1:
        value = value.reshape(()).item()
    if isinstance(value, (bytes, np.bytes_)):
        value = bytes(value).rstrip(b"\0").decode()
    return value


def signed_volumes(geom, conn, chunk=1 << 20):
    """(v1-v0)x(v2-v0).(v3-v0)/6 of every tet, in chunks to bound the temporaries."""
    out = np.empty(len(conn))
    for s in range(0, len(conn), chunk):
        c = conn[s:s + chunk]
        p0 = geom[c[:, 0]]
        a, b, d = (geom[c[:, k]] - p0 for k in (1, 2, 3))
        out[s:s + chunk] = np.einsum("ij,ij->i", np.cross(a, b), d) / 6.0
    return out


def face_keys(conn, nv):
    """One key per (face, tet), face-major (index k*n + t): equal keys = the same vertex triple."""
    n, small = len(conn), nv ** 3 < 2 ** 64  # small: the sorted triple fits one uint64
    keys = np.empty(4 * n, np.uint64) if small else np.empty((4 * n, 3), np.uint64)
    for k, (i, j, l) in enumerate(FACES):
        a, b, c = conn[:, i], conn[:, j], conn[:, l]
        lo, hi = np.minimum(np.minimum(a, b), c), np.maximum(np.maximum(a, b), c)
        mid = a + b + c - lo - hi  # uint64 wrap-around cancels out
        if small:
            keys[k * n:(k + 1) * n] = (lo * np.uint64(nv) + mid) * np.uint64(nv) + hi
        else:
            keys[k * n:(k + 1) * n] = np.stack((lo, mid, hi), axis=1)
    return keys if small else keys.view(np.dtype((np.void, 24))).ravel()


def multiplicities(keys):
    """How often each key occurs, per key (uint8, saturating). Sorts keys in place: argsort +
    run lengths needs less memory than np.unique(return_inverse=True, return_counts=True)."""
    order = np.argsort(keys)
    keys.sort()  # the same as keys[order], without a second array
    start = np.flatnonzero(np.r_[True, keys[1:] != keys[:-1]])
    runs = np.diff(np.r_[start, len(keys)])
    mult = np.empty(len(order), np.uint8)
    mult[order] = np.repeat(np.minimum(runs, 255).astype(np.uint8), runs)
    return mult


def check_faces(ck, conn, geom, bnd, z_up=False):
    n = len(conn)
    field = bnd.view(np.uint32)
    tags = np.concatenate([(field >> np.uint32(8 * k)).astype(np.uint8) for k in range(4)])
    mult = multiplicities(face_keys(conn, len(geom)))
    ck.check((mult <= 2).all(), f"{int((mult > 2).sum())} tet sides share a face with 2 others")
    hull, inner = mult == 1, mult == 2
    print(f"faces: {int(hull.sum())} on the hull, {int(inner.sum()) // 2} interior")
    ck.check(not (hull & (tags == 0)).any(),
             f"{int((hull & (tags == 0)).sum())} hull faces have boundary tag 0")
    ck.check(not (inner & (tags != 0)).any(),
             f"{int((inner & (tags != 0)).sum())} interior face sides have a non-zero tag")
    # Classify the hull faces by the box plane they lie on (z is depth: z-min is the top; with
    # z up, z-max).
    h = np.flatnonzero(hull)
    xyz = geom[conn[(h % n)[:, None], FACES[h // n]]]  # (m, 3 vertices, 3 coordinates)
    lo, hi = geom.min(axis=0), geom.max(axis=0)
    tol = 1e-12 * float(np.linalg.norm(hi - lo))

    def on(axis, value):
        return np.all(np.abs(xyz[:, :, axis] - value) <= tol, axis=1)

    top, bottom = (on(2, hi[2]), on(2, lo[2])) if z_up else (on(2, lo[2]), on(2, hi[2]))
    side = (on(0, lo[0]) | on(0, hi[0]) | on(1, lo[1]) | on(1, hi[1]) | bottom) & ~top
    other = ~(top | side)
    ht = tags[h]
    for name, where, want in (("top (z = z-max)" if z_up else "top (z = z-min)", top, FREE_SURFACE),
                              ("box side/bottom", side, ABSORBING),
                              ("off-plane (topography)", other, FREE_SURFACE)):
        values, number = np.unique(ht[where], return_counts=True)
        print(f"  {name}: {int(where.sum())} faces, tags "
              + (", ".join(f"{v}: {c}" for v, c in zip(values, number)) or "-"))
        bad = int((where & (ht != want)).sum())
        ck.check(bad == 0, f"{bad} {name} hull faces are not tagged {want}")


def data_ref(elem):
    """The dataset the DataItem child of elem references: '/connect' for 'm.h5:/connect'."""
    item = elem.find("DataItem") if elem is not None else None
    return None if item is None else (item.text or "").strip().partition(":")[2]


def check_xdmf(ck, xdmf, h5name, f, nt, nv):
    try:
        grid = ET.parse(xdmf).getroot().find(".//Grid")
    except (OSError, ET.ParseError) as error:
        ck.check(False, f"{xdmf}: {error}")
        return
    if not ck.check(grid is not None, f"{xdmf} has no Grid"):
        return
    base = os.path.basename(h5name)
    for item in grid.iter("DataItem"):  # every HDF reference: relative, existing, matching
        name, _, path = (item.text or "").strip().partition(":")
        ck.check(name == base, f"DataItem references {name!r}, expected the relative {base!r}")
        ck.check(os.path.isfile(os.path.join(os.path.dirname(xdmf), name)),
                 f"{name!r} does not exist next to {xdmf}")
        if not ck.check(path in f, f"DataItem references {path!r}, not a dataset of {base}"):
            continue
        dims = tuple(int(d) for d in item.get("Dimensions", "").split() if d.isdigit())
        ck.check(dims == f[path].shape, f"{path}: Dimensions {dims} != shape {f[path].shape}")
        precision = item.get("Precision")
        ck.check(precision is None or int(precision) == f[path].dtype.itemsize,
                 f"{path}: Precision {precision} != {f[path].dtype.itemsize} bytes")
    topo, geo = grid.find("Topology"), grid.find("Geometry")
    ck.check(topo is not None and topo.get("TopologyType") == "Tetrahedron"
             and topo.get("NumberOfElements", "").strip() == str(nt)
             and data_ref(topo) == "/connect",
             f"no Topology TopologyType=Tetrahedron NumberOfElements={nt} on /connect")
    ck.check(geo is not None and geo.get("GeometryType") == "XYZ"
             and geo.get("NumberOfElements", str(nv)).strip() == str(nv)
             and data_ref(geo) == "/geometry", "no Geometry GeometryType=XYZ on /geometry")
    attributes = {a.get("Name"): a for a in grid.findall("Attribute")}
    for name in ("group", "velocity"):
        a = attributes.get(name)
        ck.check(a is not None and a.get("Center") == "Cell" and data_ref(a) == "/" + name,
                 f"no Attribute Name={name} Center=Cell on /{name}")


def check_mesh(prefix, box, groups, z_up=False):
    ck = Checker()
    for ending in (".h5", ".xdmf"):
        prefix = prefix[:-len(ending)] if prefix.endswith(ending) else prefix
    h5name, xdmf = prefix + ".h5", prefix + ".xdmf"
    with h5py.File(h5name, "r") as f:
        for path, (dtype, rest) in DATASETS.items():
            if ck.check(path in f, f"{path} is missing"):
                shape = "(n," + "".join(f" {w}" for w in rest) + ")"
                ck.check(f[path].dtype == np.dtype(dtype) and f[path].shape[1:] == rest,
                         f"{path} is {f[path].dtype} {f[path].shape}, expected {dtype} {shape}")
        if ck.failures:
            return ck.failures
        conn, geom = f["/connect"][()], f["/geometry"][()]
        nt, nv = len(conn), len(geom)
        print(f"{h5name}: {nt} tets, {nv} vertices")
        for path in ("/group", "/boundary", "/velocity"):
            ck.check(f[path].shape == (nt,), f"{path} has shape {f[path].shape}, not ({nt},)")
        if ck.failures:
            return ck.failures
        fmt = attr_string(f.attrs.get("boundary-format"))
        ck.check(fmt == "i32", f"root attribute boundary-format is {fmt!r}, not 'i32'")
        group, bnd, vel = f["/group"][()], f["/boundary"][()], f["/velocity"][()]
        check_xdmf(ck, xdmf, h5name, f, nt, nv)
    if not ck.check(nt > 0 and int(conn.max()) < nv, "/connect indexes past /geometry"):
        return ck.failures
    used = np.zeros(nv, bool)
    used[conn.ravel()] = True
    ck.check(used.all(), f"{int((~used).sum())} vertices are used by no tet")
    vol = signed_volumes(geom, conn)
    ck.check((vol > 0).all(), f"{int((vol <= 0).sum())} tets are not positively oriented "
             f"(smallest signed volume {vol.min():.3g})")
    ck.check(np.isfinite(vel).all(), "/velocity has non-finite values")
    check_faces(ck, conn, geom, bnd, z_up)
    if box:
        extent = geom.max(axis=0) - geom.min(axis=0)
        total, expected = vol.sum(), float(np.prod(extent))
        ck.check(abs(total - expected) <= 1e-9 * expected,
                 f"tet volumes sum to {total!r}, the bounding box is {expected!r}")
    if groups is not None:
        found = np.unique(group)
        ck.check(np.array_equal(found, np.arange(groups)),
                 f"/group values {found[:20].tolist()} are not range({groups})")
    return ck.failures


def check_same(a_name, b_name, rows=1 << 20):
    differ = []
    with h5py.File(a_name, "r") as a, h5py.File(b_name, "r") as b:
        for path in DATASETS:
            if path not in a or path not in b:
                same = path not in a and path not in b
            else:
                x, y = a[path], b[path]
                same = x.dtype == y.dtype and x.shape == y.shape and all(
                    x[s:s + rows].tobytes() == y[s:s + rows].tobytes()
                    for s in range(0, len(x), rows))
            print(f"{path}: {'identical' if same else 'DIFFERS'}")
            if not same:
                differ.append(path)
    if differ:
        print(f"FAIL: {a_name} and {b_name} differ in {' '.join(differ)}")
    return len(differ)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("prefix", nargs="?", help="checks PREFIX.h5 and PREFIX.xdmf")
    parser.add_argument("--same", nargs=2, metavar=("A.h5", "B.h5"),
                        help="compare the datasets of two files byte for byte")
    parser.add_argument("--box", action="store_true",
                        help="the tet volumes must sum to the bounding box volume")
    parser.add_argument("--groups", type=int, metavar="N", help="/group must be range(N)")
    parser.add_argument("--z-up", action="store_true", help="z is up: the top is z-max")
    args = parser.parse_args()
    if (args.prefix is None) == (args.same is None):
        parser.error("give either PREFIX or --same A.h5 B.h5")
    try:
        failures = check_same(*args.same) if args.same else \
            check_mesh(args.prefix, args.box, args.groups, args.z_up)
    except OSError as error:
        print("FAIL:", error)
        return 1
    print("FAILED" if failures else "OK")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
