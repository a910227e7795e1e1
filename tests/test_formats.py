#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""A real model in every array format meshes as its RSF does: gempy1 (../shared/data/gempy,
anisotropic 100 x 100 x 25 m, origin off zero) written with NumPy as .npy (x, y, z axes, float32)
and with h5py as an HDF5 dataset (z, y, x axes, float64, geometry in its attributes), each
meshed by seistet to the same .h5 bytes as the RSF.

  test_formats.py SEISTET SHARED_DATA_DIR WORKDIR
"""
import hashlib
import os
import subprocess
import sys

import h5py
import numpy as np

MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
FMAX = "0.7"


def header_fields(path):
    fields = {}
    for word in open(path).read().split():
        if "=" in word:
            key, value = word.split("=", 1)
            fields[key] = value.strip('"')
    return fields


def mesh(seistet, model, prefix, extra=()):
    cmd = [seistet, "mesh", model, "-o", prefix, "--fmax", FMAX, *extra]
    run = subprocess.run(cmd, capture_output=True, text=True, env={**os.environ, **MPI_ENV})
    if run.returncode != 0:
        sys.exit(f"FAIL {' '.join(cmd)}: exit {run.returncode}\n{run.stderr}")
    return hashlib.md5(open(prefix + ".h5", "rb").read()).hexdigest()


def main():
    seistet, shared, work = sys.argv[1:4]
    os.makedirs(work, exist_ok=True)
    rsf = os.path.join(shared, "gempy", "gempy1.rsf")
    if not os.path.exists(rsf):
        print(f"skipped: {rsf} is not there")
        sys.exit(77)  # ctest's SKIP_RETURN_CODE
    f = header_fields(rsf)
    n = [int(f[f"n{a}"]) for a in (1, 2, 3)]  # z, x, y
    d = [float(f[f"d{a}"]) for a in (1, 2, 3)]
    o = [float(f[f"o{a}"]) for a in (1, 2, 3)]
    # RSF: axis 1 (z) fastest, then x, then y: as a C array v[iy][ix][iz].
    v = np.fromfile(rsf + "@", dtype="<f4").reshape(n[2], n[1], n[0])
    xyz = np.ascontiguousarray(v.transpose(1, 0, 2))
    npy = os.path.join(work, "gempy1.npy")
    np.save(npy, xyz)
    h5 = os.path.join(work, "gempy1.h5")
    with h5py.File(h5, "w") as out:
        ds = out.create_dataset("model/vp", data=np.ascontiguousarray(xyz.transpose(2, 1, 0)),
                                dtype="f8")
        ds.attrs["spacing"] = [d[1], d[2], d[0]]
        ds.attrs["origin"] = [o[1], o[2], o[0]]
        ds.attrs["axes"] = "zyx"
    reference = mesh(seistet, rsf, os.path.join(work, "rsf"))
    spacing = ["--dx", str(d[1]), "--dy", str(d[2]), "--dz", str(d[0]),
               "--ox", str(o[1]), "--oy", str(o[2]), "--oz", str(o[0])]
    runs = {"npy": mesh(seistet, npy, os.path.join(work, "npy"), spacing),
            "hdf5": mesh(seistet, h5 + ":/model/vp", os.path.join(work, "hdf5"))}
    failed = [name for name, md5 in runs.items() if md5 != reference]
    for name, md5 in runs.items():
        print(f"{name}: {md5} {'same as' if md5 == reference else 'DIFFERS from'} RSF {reference}")
    sys.exit(1 if failed else 0)


if __name__ == "__main__":
    main()
