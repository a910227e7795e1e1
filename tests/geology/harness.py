# SPDX-License-Identifier: AGPL-3.0-or-later
"""Meshes one random-geology model with the seistet binary and judges the result; shared by
tests/test_random_geology.py and bench/sweep.py."""
import glob
import hashlib
import json
import os
import shutil
import subprocess
import time

import check_mesh
import random_geology

MAX_SIZE_RATIO_P99 = 1.5
MIN_DIHEDRAL_DEG = 5.0
MPI_ENV = {"OMPI_ALLOW_RUN_AS_ROOT": "1", "OMPI_ALLOW_RUN_AS_ROOT_CONFIRM": "1"}


def last_line(text):
    lines = [l.strip() for l in text.splitlines() if l.strip()]
    return lines[-1] if lines else ""


def command(binary, model_path, prefix, fmax, ranks=1, mpiexec="mpiexec", extra=()):
    cmd = [binary, "mesh", model_path, "-o", prefix, "--fmax", f"{fmax:.6g}", "--epw",
           str(random_geology.EPW), "--threads", "1", "--check"] + list(extra)
    if ranks > 1:
        cmd = [mpiexec, "--oversubscribe", "--bind-to", "none", "-n", str(ranks)] + cmd
    return cmd


def md5(path):
    h = hashlib.md5()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def opening_problems(prefix, rec):
    """Openings of a region at a curve that the remeshing closed are repaired (RemeshOptions::
    min_wedge_deg): unless the report says some were left, no sized opening is below both the
    floor and a degree under the smallest fine one."""
    try:
        s = json.load(open(prefix + ".report.json"))["surfaces"]
        rec["closed_wedges_repaired"] = s["closed_wedges_repaired"]
        rec["min_sized_opening_deg"] = s["min_sized_opening_deg"]
        bound = min(s["min_wedge_deg"], s["min_fine_opening_deg"] - 1)
        if s["closed_wedges_left"] == 0 and s["min_sized_opening_deg"] < bound - 1e-9:
            return [f"a sized opening of {s['min_sized_opening_deg']:.2f} deg (fine "
                    f"{s['min_fine_opening_deg']:.2f}, floor {s['min_wedge_deg']})"]
    except (OSError, KeyError, ValueError) as error:
        return [f"no openings in the report: {error!r}"]
    return []


def run_model(binary, seed, cells, workdir, size="small", ranks=1, mpiexec="mpiexec",
              extra=(), timeout=300, keep=False, name=None, min_dihedral=MIN_DIHEDRAL_DEG,
              regions_must_follow=True):
    """Makes model `seed`, meshes it so elements span `cells` cells, checks it against the
    angle floor `min_dihedral` and, with `regions_must_follow`, the generator's materials
    (otherwise those findings are reported in `region_cause` only). A dict with
    seed, features, grid, fmax, cells, ok, cause (why it failed), tets, min_dihedral,
    size_ratio_p99, seconds, the check result, and the command."""
    model = random_geology.make_model(seed, size)
    return run_given_model(binary, model, name or f"rg{seed}-c{cells:g}", cells, workdir, ranks,
                           mpiexec, extra, timeout, keep, min_dihedral, regions_must_follow)


def run_given_model(binary, model, name, cells, workdir, ranks=1, mpiexec="mpiexec", extra=(),
                    timeout=300, keep=False, min_dihedral=MIN_DIHEDRAL_DEG,
                    regions_must_follow=True):
    """run_model for a model tuple as make_model gives it, written as NAME.rsf in `workdir`."""
    desc = model[4]
    model_path = random_geology.write_model(os.path.join(workdir, f"rg{desc['seed']}"), model)
    prefix = os.path.join(workdir, name)
    fmax = random_geology.fmax_for(model, cells)
    cmd = command(binary, model_path, prefix, fmax, ranks, mpiexec, extra)
    rec = {"seed": desc["seed"], "cells": cells, "features": " ".join(desc["features"]),
           "grid": "x".join(map(str, desc["grid"])),
           "spacing": "/".join(f"{v:g}" for v in desc["spacing"][:2]), "fmax": round(fmax, 4),
           "ranks": ranks, "ok": False, "cause": "", "tets": None, "min_dihedral": None,
           "size_ratio_p99": None, "command": " ".join(cmd)}
    start = time.monotonic()
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout,
                           env=dict(os.environ, **MPI_ENV))
        rec["exit"] = p.returncode
        stderr = p.stderr
    except subprocess.TimeoutExpired as e:
        rec["exit"] = None
        stderr = (e.stderr.decode(errors="replace") if isinstance(e.stderr, bytes)
                  else e.stderr or "")
        rec["cause"] = f"timeout after {timeout} s"
    rec["seconds"] = round(time.monotonic() - start, 2)
    if rec["exit"] != 0:
        if rec["exit"] is not None:
            rec["cause"] = f"exit {rec['exit']}: {last_line(stderr)}"
        with open(prefix + ".stderr", "w") as f:
            f.write(stderr)
        return rec
    try:
        result = check_mesh.check_mesh(prefix, model)
    except Exception as error:  # a missing or unreadable output is a failure, not a crash
        rec["cause"] = f"check failed: {type(error).__name__}: {error}"
        return rec
    rec["check"] = {k: v for k, v in result.items() if k not in ("problems", "region_problems")}
    rec["tets"] = result["tets"]
    rec["min_dihedral"] = round(result["min_dihedral"], 3)
    rec["size_ratio_p99"] = round(result["size_ratio_p99"], 4)
    rec["h5_md5"] = md5(prefix + ".h5")
    step_problems = []
    try:  # the volume the thin-part rule (--min-thickness, --min-face-thickness) moved
        thin = json.load(open(prefix + ".report.json"))["thin_parts"]
        rec["moved_fraction"] = thin["moved_fraction"]
    except (OSError, KeyError, ValueError) as error:
        step_problems.append(f"no thin_parts in the report: {error!r}")
    try:  # what the solver gets: the stable step and the work against the ideal lattice
        step = json.load(open(prefix + ".report.json"))["time_step"]
        rec["dt_ratio"] = step["dt_ratio"]
        rec["work_ratio"] = step["work_ratio"]
        rec["mode_site"] = step["fastest_mode"]["site"]
        rec["mode_tets"] = step["fastest_mode"]["tets"]
        if (not step["converged"] or not (step["dt_ratio"] or 0) > 0
                or step["fastest_mode"]["tets"] < 1):
            step_problems.append(f"time step not measured: {step}")
    except (OSError, KeyError, ValueError) as error:
        step_problems.append(f"no time step in the report: {error!r}")
    step_problems += opening_problems(prefix, rec)
    causes = list(result["problems"]) + step_problems
    rec["region_cause"] = "; ".join(result["region_problems"])
    if regions_must_follow:
        causes += result["region_problems"]
    rec["below_5_deg"] = result["min_dihedral"] < MIN_DIHEDRAL_DEG
    if result["min_dihedral"] < min_dihedral:
        causes.append(f"min dihedral {result['min_dihedral']:.2f} deg < {min_dihedral}")
    if result["size_ratio_p99"] > MAX_SIZE_RATIO_P99:
        causes.append(f"size ratio p99 {result['size_ratio_p99']:.3f} > {MAX_SIZE_RATIO_P99}")
    rec["ok"] = not causes
    rec["cause"] = "; ".join(causes)
    if rec["ok"] and not keep:
        for path in glob.glob(prefix + ".*"):
            os.remove(path)
    return rec


def format_line(rec):
    result = "ok" if rec["ok"] else "FAIL"
    dih = "-" if rec["min_dihedral"] is None else f"{rec['min_dihedral']:.1f}"
    p99 = "-" if rec["size_ratio_p99"] is None else f"{rec['size_ratio_p99']:.2f}"
    tets = "-" if rec["tets"] is None else str(rec["tets"])
    line = (f"seed {rec['seed']:<5} {rec['grid']:>9} d {rec['spacing']:<7} cells {rec['cells']:<3g}"
            f" fmax {rec['fmax']:<7.3g} {result:4} tets {tets:>7} dih {dih:>5} p99 {p99:>5}"
            f" {rec['seconds']:6.1f} s  [{rec['features']}]")
    if not rec["ok"]:
        line += "\n      cause: " + rec["cause"]
    return line


def find_mpiexec():
    return shutil.which("mpiexec") or "mpiexec"
