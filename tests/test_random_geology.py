#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Property test: seistet meshes seeded random geology (tests/geology/random_geology.py) --
folds, overturned folds, faults, pinch-outs, lenses, salt, water, topography, anisotropic
spacing -- validly, conformingly, without a tet straddling two materials, with size ratio
p99 <= 1.5 and minimum dihedral angle >= 5 degrees.

  test_random_geology.py SEISTET WORKDIR [--models 30] [--start-seed 1] [--keep]

Elements span 2-8 grid cells (cycling over the models). Then the sweep models that once failed
(REGRESSIONS), those that once had flat surface triangles (CAP_REGRESSIONS, angle floor 1 deg
whatever --min-dihedral says), and a fixed model: salt whose contrast
with the graded sediment around it is below --jump (random_geology.sharp_contrast_model) must
keep its own region, whatever --regions-report-only says. Prints one line per model and a
summary; exit 1 when any model fails (listing them). A failing model leaves its RSF, mesh and
stderr in WORKDIR: `seistet mesh WORKDIR/rgSEED.rsf ...` (the command is in summary.json).
"""
import argparse
import json
import os
import shutil
import sys
import time

sys.dont_write_bytecode = True  # no __pycache__ in the source tree
sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "geology"))
import harness  # noqa: E402
import random_geology  # noqa: E402

CELLS = (2, 3, 4, 5, 6, 8)
# Models of the bench/ sweep that once failed, at the size they failed at: (seed, cells).
# 3008 at 8 cells: a salt stem one h across, where a split across it was refused and a chord
# stayed 2.4 grid spacings inside the salt (3 straddling tets).
# 4108 at 2 cells (a 4:1 grid): a box-face vertex 1.6 m from a box edge whose full smoothing
# move would turn a triangle over, a 0.78 deg triangle and a 1.85 deg tet on it.
REGRESSIONS = ((1119, 4), (1128, 2), (3008, 8), (4108, 2))
# Sweep models whose sized surfaces once forced a flat tet, and the angle floor (deg) their
# meshes must reach since: ((seed, cells), ...), floor.
FLOORED_REGRESSIONS = (
    # A cap (a triangle of 0.02-0.03 deg, its apex on a ridge of the fine surface): a flat tet
    # on each side.
    (((1293, 4), (1076, 4)), 1.0),
    # The tip of a three-triangle cone (1022, 0.76 deg), the sized tip of a layer one node
    # thick closed to a fold (1053 and 1280, 1.42 and 2.23 deg), and a flat tet on a surface
    # bent by 8 deg (1123, 4.33 deg) that its one relief point (along its largest face's
    # normal) could not replace by better tets no stiffer: several are tried, also along its
    # boundary face's normal, each cavity made star-shaped from its point.
    (((1022, 4), (1053, 4), (1280, 4), (1123, 4)), 5.0),
    # Flat tets of four surface vertices where two surfaces come within a small fraction of h
    # (a layer one node thick that the surface nets' smoothing thinned, 1131 3.69 deg and 1079
    # 3.56 deg) or a split folded an interface (1010, 0.18 deg): the sizes are halved around
    # them and the surfaces and volume made again (RetryOptions).
    (((1010, 4), (1131, 4), (1079, 4)), 5.0),
    # At 6 cells a 4.6 km/s lens of 2.96e6 m^3 lies below --min-region auto (3.22e6 m^3): it is
    # merged, and the report's small_regions must say so for the check to accept the loss.
    (((2103, 6),), 5.0),
)


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("seistet")
    parser.add_argument("workdir")
    parser.add_argument("--models", type=int, default=30)
    parser.add_argument("--start-seed", type=int, default=1)
    parser.add_argument("--timeout", type=float, default=60, help="seconds per model")
    parser.add_argument("--keep", action="store_true", help="keep the meshes of passing models")
    parser.add_argument("--min-dihedral", type=float, default=harness.MIN_DIHEDRAL_DEG,
                        help="angle floor (deg) every mesh must reach")
    parser.add_argument("--regions-report-only", action="store_true",
                        help="report tets that do not follow the generator's materials instead "
                             "of failing on them")
    args = parser.parse_args()
    shutil.rmtree(args.workdir, ignore_errors=True)
    os.makedirs(args.workdir)
    records, start = [], time.monotonic()
    for k in range(args.models):
        seed = args.start_seed + k
        rec = harness.run_model(args.seistet, seed, CELLS[k % len(CELLS)], args.workdir,
                                timeout=args.timeout, keep=args.keep,
                                min_dihedral=args.min_dihedral,
                                regions_must_follow=not args.regions_report_only)
        records.append(rec)
        print(harness.format_line(rec), flush=True)
    for seed, cells in REGRESSIONS:
        rec = harness.run_model(args.seistet, seed, cells, args.workdir, timeout=args.timeout,
                                keep=args.keep, min_dihedral=args.min_dihedral,
                                regions_must_follow=not args.regions_report_only)
        records.append(rec)
        print(harness.format_line(rec), flush=True)
    for models, floor in FLOORED_REGRESSIONS:
        for seed, cells in models:
            rec = harness.run_model(args.seistet, seed, cells, args.workdir,
                                    timeout=args.timeout, keep=args.keep,
                                    min_dihedral=max(args.min_dihedral, floor),
                                    regions_must_follow=not args.regions_report_only)
            records.append(rec)
            print(harness.format_line(rec), flush=True)
    sharp = harness.run_given_model(args.seistet, random_geology.sharp_contrast_model(),
                                    "sharp-contrast", 4, args.workdir, timeout=args.timeout,
                                    keep=args.keep, min_dihedral=args.min_dihedral)
    records.append(sharp)
    print(harness.format_line(sharp), flush=True)
    total = time.monotonic() - start
    failed = [r for r in records if not r["ok"]]
    with open(os.path.join(args.workdir, "summary.json"), "w") as f:
        json.dump({"models": len(records), "failed": len(failed), "seconds": round(total, 1),
                   "records": records}, f, indent=1)
    ok = [r for r in records if r["min_dihedral"] is not None]
    print(f"{len(records) - len(failed)}/{len(records)} models passed in {total:.1f} s"
          + (f"; worst min dihedral {min(r['min_dihedral'] for r in ok):.2f} deg, worst size "
             f"ratio p99 {max(r['size_ratio_p99'] for r in ok):.3f}" if ok else ""))
    below = [r for r in records if r.get("below_5_deg")]
    astray = [r for r in records if r.get("region_cause")]
    print(f"{len(below)} meshes below 5 deg: " + " ".join(str(r["seed"]) for r in below))
    print(f"{len(astray)} meshes that do not follow every material: "
          + " ".join(str(r["seed"]) for r in astray))
    if failed:
        print("FAILED seeds: " + " ".join(str(r["seed"]) for r in failed))
        for r in failed:
            print(f"  seed {r['seed']} [{r['features']}]: {r['cause']}")
        return 1
    print("OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())
