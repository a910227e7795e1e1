#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""The real GemPy models of ../shared/data/gempy (see its SOURCES.md), coarse, and the repro
models of ../shared/data/repro (which failed before the surface repair) at the size they failed
at: each meshes with --check (valid, conforming), without and with --labels, in the right place
(the mesh spans the grid's nodes from its origin: x and y fully, z to the bottom); with
--labels every lithology is a region. Tets straddling a region (seistet's own count) fail the run with --strict, else they
are printed: gempy2 with its labels at 0.3 Hz still has one (issue 9).

  test_real_models.py SEISTET SHARED_DATA_DIR WORKDIR [--strict]

SEISTET_REAL_MODELS_ARGS (whitespace-separated) are added to every run: the sanitized suite
passes --retry-rounds 0, since gempy2's retries (0.40 deg -> 5.05 deg in three, 16 s -> 66 s)
take a sanitized run past its timeout; the random-geology and MPI tests cover the retries there.
"""
import json
import os
import subprocess
import sys

MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
# Coarse versions of the runs (gempy1 --fmax 3, gempy2 --fmax 2): gempy2 has beds two
# nodes (100 m) thick, so even at 0.3 Hz the thickness bound asks for 1.6 M tets (30 s).
CASES = (("gempy/gempy1", 1.0), ("gempy/gempy2", 0.3), ("repro/rg2001", 6.32),
         ("repro/rg2005", 3.1), ("repro/rg2008", 1.59), ("repro/rg2010", 2.0))
SKIPPED = 77  # ctest's SKIP_RETURN_CODE
EXTRA_ARGS = os.environ.get("SEISTET_REAL_MODELS_ARGS", "").split()


def lithologies(labels_path):
    import numpy as np
    values = np.fromfile(labels_path + "@", dtype="<f4")
    return sorted(int(v) for v in np.unique(values) if v >= 0)


def header_axes(path):
    """(n, d, o) per RSF axis 1..3 from a header (the last value of a key wins)."""
    fields = {}
    for word in open(path).read().split():
        if "=" in word:
            key, value = word.split("=", 1)
            fields[key] = value.strip('"')
    return [(int(fields[f"n{a}"]), float(fields.get(f"d{a}", 1)), float(fields.get(f"o{a}", 0)))
            for a in (1, 2, 3)]


def placement_problems(prefix, model):
    """The mesh must span x (axis 2) and y (axis 3) from o to o + (n-1) d, and reach the
    bottom of the grid (axis 1): a wrong origin or a lost offset moves it."""
    import h5py
    with h5py.File(prefix + ".h5", "r") as f:
        geometry = f["/geometry"][()]
    lo, hi = geometry.min(axis=0), geometry.max(axis=0)
    (n1, d1, o1), (n2, d2, o2), (n3, d3, o3) = header_axes(model)
    want = {"x min": (lo[0], o2), "x max": (hi[0], o2 + (n2 - 1) * d2),
            "y min": (lo[1], o3), "y max": (hi[1], o3 + (n3 - 1) * d3),
            "z max": (hi[2], o1 + (n1 - 1) * d1)}
    return [f"{k} {got:.6g}, grid {expected:.6g}" for k, (got, expected) in want.items()
            if abs(got - expected) > 1e-6 * max(1.0, abs(expected))]


def main():
    seistet, data, work = sys.argv[1:4]
    strict = "--strict" in sys.argv[4:]
    if not os.path.isdir(data):
        print(f"skipped: {data} is not here")
        return SKIPPED
    os.makedirs(work, exist_ok=True)
    failures = 0
    for name, fmax in CASES:
        model = os.path.join(data, name + ".rsf")
        labels = os.path.join(data, name + ".labels.rsf")
        tag = os.path.basename(name)
        for extra in ([], ["--labels", labels]):
            prefix = os.path.join(work, tag + ("-labels" if extra else ""))
            cmd = [seistet, "mesh", model, "-o", prefix, "--fmax", str(fmax), "--epw", "4",
                   "--threads", "2", "--check"] + extra + EXTRA_ARGS
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                               env=dict(os.environ, **MPI_ENV))
            what = " ".join(cmd[1:])
            if p.returncode != 0:
                print(f"FAIL: {what}: exit {p.returncode}: {p.stderr.strip().splitlines()[-1:]}")
                failures += 1
                continue
            report = json.load(open(prefix + ".report.json"))
            problems = placement_problems(prefix, model)
            if not report["conformity"]["ok"]:
                problems.append(f"not conforming: {report['conformity']}")
            straddling = report["interfaces_followed"]["straddling_tets"]
            if straddling and strict:
                problems.append(f"{straddling} straddling tets")
            if extra:
                found = sorted({r["material"] for r in report["regions"]})
                if found != lithologies(labels):
                    problems.append(f"regions carry materials {found}, the labels hold "
                                    f"{lithologies(labels)}")
            q = report["quality"]
            print(f"{'FAIL' if problems else 'ok  '}: {what}: {q['tets']} tets, "
                  f"{len(report['regions'])} regions, min dihedral {q['dihedral_deg']['min']:.2f}, "
                  f"size ratio p99 {q['size_ratio']['p99']:.2f}, {straddling} straddling tets "
                  f"{'; '.join(problems)}")
            failures += bool(problems)
    print("OK" if failures == 0 else f"{failures} failures")
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
