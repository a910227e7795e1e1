#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""The real GemPy models of ../shared/data/gempy (see its SOURCES.md), coarse: each meshes with
--check (valid, conforming), without and with --labels; with --labels every lithology is a
region. Tets straddling a region (seistet's own count) fail the run with --strict, else they
are printed: gempy2 with its labels at 0.3 Hz still has one (issue 9).

  test_real_models.py SEISTET DATA_DIR WORKDIR [--strict]
"""
import json
import os
import subprocess
import sys

MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}
# Coarse versions of the runs (gempy1 --fmax 3, gempy2 --fmax 2): gempy2 has beds two
# nodes (100 m) thick, so even at 0.3 Hz the thickness bound asks for 1.6 M tets (30 s).
CASES = (("gempy1", 1.0), ("gempy2", 0.3))
SKIPPED = 77  # ctest's SKIP_RETURN_CODE


def lithologies(labels_path):
    import numpy as np
    values = np.fromfile(labels_path + "@", dtype="<f4")
    return sorted(int(v) for v in np.unique(values) if v >= 0)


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
        for extra in ([], ["--labels", labels]):
            prefix = os.path.join(work, name + ("-labels" if extra else ""))
            cmd = [seistet, "mesh", model, "-o", prefix, "--fmax", str(fmax), "--threads", "2",
                   "--check"] + extra
            p = subprocess.run(cmd, capture_output=True, text=True, timeout=600,
                               env=dict(os.environ, **MPI_ENV))
            what = " ".join(cmd[1:])
            if p.returncode != 0:
                print(f"FAIL: {what}: exit {p.returncode}: {p.stderr.strip().splitlines()[-1:]}")
                failures += 1
                continue
            report = json.load(open(prefix + ".report.json"))
            problems = []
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
