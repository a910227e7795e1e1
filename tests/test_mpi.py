#!/usr/bin/python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""MPI runs of the seistet binary: the same PUML file on 1..4 ranks, a valid PUML layout, one
clear failure when a worker's subdomain fails, and bad input ending every rank.

  test_mpi.py SEISTET MPIEXEC WORKDIR
"""
import filecmp
import json
import os
import shutil
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
CHECK_PUML = os.path.join(HERE, "check_puml.py")
failures = 0


def check(ok, message):
    global failures
    if not ok:
        failures += 1
        print("FAIL:", message, flush=True)
    return ok


def run(command, env_extra=None, timeout=600):
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1",
               OMPI_MCA_rmaps_base_oversubscribe="1")
    env.update(env_extra or {})
    start = time.monotonic()
    p = subprocess.run(command, env=env, capture_output=True, text=True, timeout=timeout)
    return p, time.monotonic() - start


def main():
    seistet, mpiexec, work = sys.argv[1:4]
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(work)
    mpi = lambda n: [mpiexec, "--oversubscribe", "-n", str(n)]
    # layers cut into 2 x 2 x 1 blocks: 12 subdomains, so every rank count shares them out.
    mesh = ["mesh", "builtin:layers", "--blocks", "2,2,1"]

    serial, _ = run([seistet] + mesh + ["-o", os.path.join(work, "serial")])
    check(serial.returncode == 0, "serial run failed: " + serial.stderr)
    for n in (1, 2, 3, 4):
        prefix = os.path.join(work, f"l{n}")
        p, seconds = run(mpi(n) + [seistet] + mesh + ["-o", prefix])
        if not check(p.returncode == 0, f"{n} ranks: exit {p.returncode}: {p.stderr}"):
            continue
        print(f"{n} ranks: {seconds:.1f} s", flush=True)
        check(sorted(os.listdir(work)).count(f"l{n}.h5") == 1, f"{n} ranks: no l{n}.h5")
        check(f"rank {n - 1}:" in p.stderr, f"{n} ranks: the log does not show rank {n - 1}")
        same = subprocess.run(["/usr/bin/python3", CHECK_PUML, "--same",
                               os.path.join(work, "serial.h5"), prefix + ".h5"],
                              capture_output=True, text=True)
        check(same.returncode == 0, f"{n} ranks: datasets differ from the serial run:\n{same.stdout}")
        check(filecmp.cmp(os.path.join(work, "serial.h5"), prefix + ".h5", shallow=False),
              f"{n} ranks: the .h5 file is not byte-identical to the serial run's")
        # The time step, measured over the ranks' own tets, is the serial one (to rounding).
        step = lambda p: json.load(open(p + ".report.json"))["time_step"]
        ours, alone = step(prefix), step(os.path.join(work, "serial"))
        check(abs(ours["dt_stable_s"] - alone["dt_stable_s"]) <= 1e-9 * alone["dt_stable_s"]
              and ours["fastest_mode"] == alone["fastest_mode"] and 0 < ours["dt_ratio"] < 1,
              f"{n} ranks: time step {ours} differs from the serial {alone}")
    # A retry (every subdomain below a floor of 89 deg, once): rank 0 decides, every rank runs
    # the stages again, and the mesh is the serial one.
    retry = mesh + ["--retry-below", "89", "--retry-rounds", "1"]
    alone, _ = run([seistet] + retry + ["-o", os.path.join(work, "retry1")])
    three, _ = run(mpi(3) + [seistet] + retry + ["-o", os.path.join(work, "retry3")])
    if check(alone.returncode == 0 and three.returncode == 0,
             f"retry runs failed: {alone.stderr}\n{three.stderr}"):
        check("surfaces and volume again" in three.stderr, "retry: the stages did not run again")
        spots = lambda p: json.load(open(os.path.join(work, p + ".report.json")))["retries"]
        check(spots("retry1") == spots("retry3"), "retry: 3 ranks chose other places")
        check(filecmp.cmp(os.path.join(work, "retry1.h5"), os.path.join(work, "retry3.h5"),
                          shallow=False), "retry: 3 ranks' .h5 differs from the serial run's")
    puml = subprocess.run(["/usr/bin/python3", CHECK_PUML, os.path.join(work, "l2"), "--box",
                           "--groups", "3"], capture_output=True, text=True)
    check(puml.returncode == 0, "layers PUML check:\n" + puml.stdout)

    # Topography: the free surface follows the ground, tagged 1.
    topo = os.path.join(work, "topo")
    p, _ = run(mpi(2) + [seistet, "mesh", "builtin:topo", "-o", topo])
    if check(p.returncode == 0, "topo on 2 ranks: " + p.stderr):
        puml = subprocess.run(["/usr/bin/python3", CHECK_PUML, topo, "--groups", "2"],
                              capture_output=True, text=True)
        check(puml.returncode == 0, "topo PUML check:\n" + puml.stdout)

    # z up: each rank flips its own pieces; the file is the serial one and passes the checks
    # with the top at z-max.
    up = {}
    for n in (1, 3):
        up[n] = os.path.join(work, f"up{n}")
        p, _ = run(mpi(n) + [seistet] + mesh + ["--z-up", "-o", up[n]])
        check(p.returncode == 0, f"--z-up on {n} ranks: " + p.stderr)
    same = subprocess.run(["/usr/bin/python3", CHECK_PUML, "--same", up[1] + ".h5", up[3] + ".h5"],
                          capture_output=True, text=True)
    check(same.returncode == 0, "--z-up: the .h5 differs on 1 and 3 ranks:\n" + same.stdout)
    puml = subprocess.run(["/usr/bin/python3", CHECK_PUML, up[3], "--z-up", "--box", "--groups",
                           "3"], capture_output=True, text=True)
    check(puml.returncode == 0, "--z-up PUML check:\n" + puml.stdout)

    # --check and VTU gather the mesh on rank 0: conforming, interfaces followed.
    checked = os.path.join(work, "checked")
    p, _ = run(mpi(2) + [seistet] + mesh + ["--check", "--format", "h5,vtu", "-o", checked])
    if check(p.returncode == 0, "--check on 2 ranks: " + p.stderr):
        report = json.load(open(checked + ".report.json"))
        check(report["conformity"]["ok"], f"--check on 2 ranks: {report['conformity']}")
        check(report["interfaces_followed"]["straddling_tets"] == 0, "--check: straddling tets")
        check(os.path.getsize(checked + ".vtu") > 0, "--check: no VTU")
        check(len(report["ranks"]) == 2 and all(r["peak_rss_mib"] > 0 for r in report["ranks"]),
              "the report lacks the peak memory of each rank")

    # A failing subdomain on a worker ends every rank quickly, names rank and subdomain, and
    # leaves no output.
    failed = os.path.join(work, "failed")
    p, seconds = run(mpi(3) + [seistet] + mesh + ["-o", failed],
                     env_extra={"SEISTET_INJECT_FAILURE": "5"}, timeout=120)
    check(p.returncode != 0, "an injected failure exited 0")
    check("subdomain 5" in p.stderr and "rank " in p.stderr and "injected failure" in p.stderr,
          "the failure message does not name the rank and subdomain:\n" + p.stderr)
    check(seconds < 60, f"the failed run took {seconds:.0f} s")
    leftovers = [f for f in os.listdir(work) if f.startswith("failed")]
    check(not leftovers, f"the failed run left {leftovers}")

    # Likewise a failing interface patch in the surface stage, which runs on every rank too:
    # every patch rank 1 takes fails (there are many more patches than ranks).
    failed = os.path.join(work, "failed-patch")
    p, seconds = run(mpi(3) + [seistet] + mesh + ["-o", failed],
                     env_extra={"SEISTET_INJECT_PATCH_FAILURE": "*@1"}, timeout=120)
    check(p.returncode == 3, f"an injected patch failure exited {p.returncode}")
    check("rank 1, interface patch " in p.stderr and "injected failure" in p.stderr,
          "the failure message does not name the rank and patch:\n" + p.stderr)
    check(seconds < 60, f"the failed patch run took {seconds:.0f} s")
    leftovers = [f for f in os.listdir(work) if f.startswith("failed-patch")]
    check(not leftovers, f"the failed patch run left {leftovers}")

    # Rank 0 failing after the patch rounds while the other ranks wait: all exit 3, one message.
    p, seconds = run(mpi(2) + [seistet] + mesh + ["-o", os.path.join(work, "after-rounds")],
                     env_extra={"SEISTET_INJECT_SURFACE_FAILURE": "0"}, timeout=120)
    check(p.returncode == 3, f"a failure after the patch rounds exited {p.returncode}")
    check(p.stderr.count("injected failure") == 1,
          "a failure after the patch rounds: not one message:\n" + p.stderr)
    check(seconds < 60, f"a failure after the patch rounds took {seconds:.0f} s")

    # Block cuts that pass close to the sphere make sized patches cross; the repair gives those
    # places back their fine triangles, the same on any number of ranks.
    cut = {}
    for n in (1, 2):
        prefix = os.path.join(work, f"cut{n}")
        p, _ = run(mpi(n) + [seistet, "mesh", "builtin:sphere", "--blocks", "3,2,2", "-o", prefix],
                   timeout=120)
        check(p.returncode == 0, f"sphere --blocks 3,2,2 on {n} ranks: exit {p.returncode}:\n{p.stderr}")
        cut[n] = prefix + ".h5" if p.returncode == 0 else None
    check(cut[1] is not None and cut[2] is not None and filecmp.cmp(cut[1], cut[2], shallow=False),
          "sphere --blocks 3,2,2: the .h5 differs on 1 and 2 ranks")

    # Bad input: every rank exits 2, one message.
    p, _ = run(mpi(2) + [seistet, "mesh", os.path.join(work, "missing.rsf"), "-o",
                         os.path.join(work, "bad")], timeout=120)
    check(p.returncode == 2, f"missing model: exit {p.returncode}")
    check(p.stderr.count("missing.rsf") == 1, "missing model: not one message naming the file:\n" + p.stderr)
    p, _ = run(mpi(2) + [seistet] + mesh + ["--blocks", "2,x", "-o", os.path.join(work, "bad")],
               timeout=120)
    check(p.returncode == 2 and p.stderr.count("--blocks") == 1,
          f"bad --blocks: exit {p.returncode}:\n{p.stderr}")

    print("OK" if failures == 0 else f"{failures} failures")
    return 0 if failures == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
