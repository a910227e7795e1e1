#!/usr/bin/env python3
# SPDX-License-Identifier: AGPL-3.0-or-later
"""Fuzzes the RSF reader through the command-line program.

Meshes thousands of seeded mutations of a tiny valid model (5 x 4 x 4 nodes at 100 m, two
layers; header bytes flipped, inserted or deleted, fields set to huge, negative or garbage
values, data truncated, extended, byte-flipped or byte-swapped) with `seistet mesh FILE -o OUT
--fmax 1`, and checks that every run exits 0, 2 (bad input) or 3 (meshing failed) within the
timeout: never a signal, another code or a hang. A failing case is kept under --keep with the
command that reproduces it. Each run costs about 0.5 s of MPI start-up, so 2000 cases take about
20 minutes on one job. Usage:
    bench/fuzz_rsf.py build/src/cli/seistet [--cases 2000] [--seed 1] [--jobs 1] [--timeout 60]
"""
import argparse
import concurrent.futures
import os
import random
import shutil
import signal
import struct
import subprocess
import sys
import tempfile

SHAPE = (5, 4, 4)  # n1 (z), n2 (x), n3 (y)
FIELDS = ("seistet fuzz\n\tn1=5 n2=4 n3=4 d1=100 d2=100 d3=100 o1=0 o2=-50 o3=1e3 unit1=m\n"
          "\tesize=4 data_format=native_float label1=\"depth z\"\n")
# Out of the reader's bounds, negative, fractional, not numbers, empty, or paths that are no data
# file. Values a valid header could hold but that ask for a huge mesh (d=1e5) are left out: a
# timeout should mean a hang.
ODD_VALUES = ["0", "-1", "1", "2.5", "1e308", "-1e308", "1e-320", "99999999999", "nan", "inf",
              "-inf", "abc", "", "0x10", "4294967296", "9223372036854775807", "-0", "1e6",
              "\"unterminated", "stdin", "/", "..", "/dev/zero", "xdr_float", "native_float", "km",
              "3900", "150"]
KEYS = ["n1", "n2", "n3", "n4", "d1", "d2", "d3", "o1", "o2", "o3", "esize", "data_format", "in",
        "unit2"]
ODD_VELOCITIES = [1e9, float("-inf"), float("nan"), 0.0, 1e-38, 5.0, 20000.0, 20001.0, 340.0]


def valid_data():
    values = [1500.0 if i % SHAPE[0] < 2 else 2500.0 for i in range(SHAPE[0] * SHAPE[1] * SHAPE[2])]
    return bytearray(struct.pack("<%df" % len(values), *values))


def mutate(header, data, rng):
    """One random change to `header` (bytearray) or `data` (bytearray), in place."""
    kind = rng.randrange(11)
    if kind == 0 and header:  # overwrite a header byte
        header[rng.randrange(len(header))] = rng.randrange(256)
    elif kind == 1:  # insert any byte
        header.insert(rng.randrange(len(header) + 1), rng.randrange(256))
    elif kind == 2:  # insert a byte that shifts the syntax
        header.insert(rng.randrange(len(header) + 1), rng.choice(b" =\"'-.e0123456789\n"))
    elif kind == 3 and header:  # delete a header byte
        del header[rng.randrange(len(header))]
    elif kind == 4:  # set a field's value to an odd one
        starts = [i + 1 for i, c in enumerate(header) if c == ord("=")]
        if starts:
            start = rng.choice(starts)
            end = start
            while end < len(header) and not chr(header[end]).isspace():
                end += 1
            header[start:end] = rng.choice(ODD_VALUES).encode()
    elif kind == 5:  # a later duplicate of a key, which wins
        header += (" %s=%s\n" % (rng.choice(KEYS), rng.choice(ODD_VALUES))).encode()
    elif kind == 6:  # truncate the data
        del data[rng.randrange(len(data) + 1):]
    elif kind == 7:  # extend the data
        data += bytes(rng.randrange(256) for _ in range(rng.randrange(1, 65)))
    elif kind == 8:  # overwrite data bytes
        for _ in range(rng.randrange(1, 9)):
            if data:
                data[rng.randrange(len(data))] = rng.randrange(256)
    elif kind == 9 and len(data) >= 4:  # an odd velocity at one node
        i = 4 * rng.randrange(len(data) // 4)
        data[i:i + 4] = struct.pack("<f", rng.choice(ODD_VELOCITIES))
    elif kind == 10:  # the other byte order
        for i in range(0, len(data) - 3, 4):
            data[i:i + 4] = data[i:i + 4][::-1]


def make_case(seed, index):
    """Header file bytes and data file bytes (None when the data follows the header's marker)."""
    rng = random.Random("%d:%d" % (seed, index))
    in_header = index % 4 == 3
    header = bytearray((FIELDS + ("\tin=stdin\n" if in_header else "\tin=data.bin\n")).encode())
    data = valid_data()
    for _ in range(rng.randrange(1, 4)):
        mutate(header, data, rng)
    if in_header:
        return bytes(header) + b"\014\014\004" + bytes(data), None
    return bytes(header), bytes(data)


def run_case(binary, seed, index, workdir, timeout):
    """(index, problem or None, exit code or None, command, stderr)."""
    case_dir = os.path.join(workdir, "case%d" % index)
    os.makedirs(case_dir)
    header, data = make_case(seed, index)
    with open(os.path.join(case_dir, "model.rsf"), "wb") as f:
        f.write(header)
    if data is not None:
        with open(os.path.join(case_dir, "data.bin"), "wb") as f:
            f.write(data)
    cmd = [binary, "mesh", os.path.join(case_dir, "model.rsf"), "-o",
           os.path.join(case_dir, "out"), "--fmax", "1", "--threads", "1"]
    env = dict(os.environ, OMPI_ALLOW_RUN_AS_ROOT="1", OMPI_ALLOW_RUN_AS_ROOT_CONFIRM="1")
    # A session of its own, so that a timeout also ends whatever the MPI start-up forked.
    p = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, env=env,
                         start_new_session=True)
    try:
        _, stderr = p.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        os.killpg(p.pid, signal.SIGKILL)
        _, stderr = p.communicate()
        return index, "no exit within %g s" % timeout, None, cmd, stderr.decode(errors="replace")
    stderr = stderr.decode(errors="replace")
    problem = None
    if p.returncode < 0:
        problem = "killed by signal %d (%s)" % (-p.returncode, signal.strsignal(-p.returncode))
    elif p.returncode not in (0, 2, 3):
        problem = "exit code %d" % p.returncode
    if problem is None:
        shutil.rmtree(case_dir)
    return index, problem, p.returncode, cmd, stderr


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("binary", help="the seistet program, e.g. build/src/cli/seistet")
    parser.add_argument("--cases", type=int, default=2000)
    parser.add_argument("--seed", type=int, default=1)
    parser.add_argument("--jobs", type=int, default=1, help="runs at once (the machine is shared)")
    parser.add_argument("--timeout", type=float, default=60, help="seconds per run")
    parser.add_argument("--keep", default="fuzz-rsf-failures",
                        help="directory for the failing cases")
    args = parser.parse_args()
    binary = os.path.abspath(args.binary)

    workdir = tempfile.mkdtemp(prefix="fuzz_rsf-")
    codes = {}
    failures = []
    with concurrent.futures.ThreadPoolExecutor(max_workers=args.jobs) as pool:
        futures = [pool.submit(run_case, binary, args.seed, i, workdir, args.timeout)
                   for i in range(args.cases)]
        for done, future in enumerate(concurrent.futures.as_completed(futures), 1):
            index, problem, code, cmd, stderr = future.result()
            codes[code] = codes.get(code, 0) + 1
            if problem:
                failures.append((index, problem, cmd, stderr))
                print("case %d: %s\n  %s\n  %s" % (index, problem, " ".join(cmd),
                                                  stderr.strip()[-500:]), flush=True)
            if done % 100 == 0:
                print("%d/%d cases, %d failures" % (done, args.cases, len(failures)), flush=True)

    if failures:
        os.makedirs(args.keep, exist_ok=True)
        for index, _, _, _ in failures:
            shutil.move(os.path.join(workdir, "case%d" % index), args.keep)
    shutil.rmtree(workdir)
    summary = ", ".join("%s: %d" % ("timeout" if code is None else "exit %d" % code, n)
                        for code, n in sorted(codes.items(), key=lambda kv: (kv[0] is None, kv[0])))
    print("%d cases (seed %d): %s" % (args.cases, args.seed, summary))
    if failures:
        print("%d failures, kept in %s (the command above each reproduces it; paths now under %s)"
              % (len(failures), args.keep, args.keep))
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
