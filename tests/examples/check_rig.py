#!/usr/bin/env python3
"""Checks that the files of examples/rig/ are what examples/rig/make_rig.py generates.

Usage: check_rig.py METABEAM_BINARY. Regenerates open_loop.uff and closed_loop.uff into a
temporary folder with METABEAM_BINARY (`make_rig.py --verify`, which also checks the closed loop
against `metabeam transmissibility`) and compares them with the committed files. Both are read
back through `metabeam convert FILE.uff FILE.csv` (which exercises the reader too): the channel
names, ids and units, the function type and the abscissa (6 significant digits in the file) must
be identical, and every value equal to the precision the file is written with, 13 significant
digits: within TOLERANCE of its magnitude. Only numpy and the Python standard library are used;
without numpy (or tomllib, Python 3.11) it exits 77, which CTest reports as skipped.
"""
import os
import subprocess
import sys
import tempfile

try:
    import tomllib  # noqa: F401 (make_rig.py reads the project with it)

    import numpy as np
except ImportError as missing:
    print(f"check_rig.py: skipped, {missing} (python3-numpy and Python 3.11 are needed)")
    sys.exit(77)  # CTest's SKIP_RETURN_CODE for this test

HERE = os.path.dirname(os.path.abspath(__file__))
RIG = os.path.join(HERE, "..", "..", "examples", "rig")
FILES = ("open_loop.uff", "closed_loop.uff")

# UFF writes re and im as E20.12, 13 significant digits: a regenerated value whose last bits
# differ (another libm) may round to the neighbouring last digit, 1e-12 of the component at
# most, so of the value's magnitude; 3e-12 leaves room for both components and that rounding.
TOLERANCE = 3e-12


def as_csv(metabeam, uff, csv):
    done = subprocess.run([metabeam, "convert", uff, csv], capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"check_rig.py: `metabeam convert {uff}` failed:\n{done.stderr}{done.stdout}")
    with open(csv) as f:
        lines = f.read().splitlines()
    header = [line for line in lines if line.startswith("#") or line.startswith("f_hz")]
    rows = [line for line in lines[len(header):] if line]
    data = np.array([[float(v) for v in line.split(",")] for line in rows])
    return header, data


def compare(metabeam, name, committed, fresh, work):
    head_a, a = as_csv(metabeam, committed, os.path.join(work, "committed_" + name + ".csv"))
    head_b, b = as_csv(metabeam, fresh, os.path.join(work, "fresh_" + name + ".csv"))
    if head_a != head_b:
        return f"{name}: the channels or the function differ from the generator's output"
    if a.shape != b.shape:
        return f"{name}: {a.shape[0]} points × {a.shape[1]} columns, the generator writes " \
               f"{b.shape[0]} × {b.shape[1]}"
    if not np.array_equal(a[:, 0], b[:, 0]):
        return f"{name}: the frequencies differ from the generator's output"
    za = a[:, 1::2] + 1j * a[:, 2::2]
    zb = b[:, 1::2] + 1j * b[:, 2::2]
    worst = np.max(np.abs(za - zb) / np.maximum(np.abs(zb), np.finfo(float).tiny))
    if not worst <= TOLERANCE:
        return f"{name}: values differ from the generator's output by up to {worst:.3g} " \
               f"relative (at most {TOLERANCE:g})"
    return None


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: check_rig.py METABEAM_BINARY")
    metabeam = os.path.abspath(sys.argv[1])
    with tempfile.TemporaryDirectory(prefix="check_rig.") as work:
        fresh = os.path.join(work, "rig")
        done = subprocess.run([sys.executable, os.path.join(RIG, "make_rig.py"), metabeam,
                               "--out", fresh, "--verify"], capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"check_rig.py: make_rig.py failed:\n{done.stderr}{done.stdout}")
        print(done.stdout.splitlines()[0])
        failures = []
        for name in FILES:
            committed = os.path.join(RIG, name)
            with open(committed, "rb") as f1, open(os.path.join(fresh, name), "rb") as f2:
                if f1.read() == f2.read():
                    print(f"{name}: identical to make_rig.py's output")
                    continue
            why = compare(metabeam, name, committed, os.path.join(fresh, name), work)
            if why:
                failures.append(why)
            else:
                print(f"{name}: matches make_rig.py's output to {TOLERANCE:g}")
    if failures:
        sys.exit("\n".join(failures))


if __name__ == "__main__":
    main()
