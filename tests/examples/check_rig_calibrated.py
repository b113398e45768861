#!/usr/bin/env python3
"""Checks that examples/rig_calibrated.toml is what the command in its header makes.

Usage: check_rig_calibrated.py METABEAM_BINARY. Reads the command under "Made with:" in the
header of examples/rig_calibrated.toml, runs it from the project root with --out pointing into a
temporary folder, and compares the two projects key by key (Python's tomllib): every table and
key the same, every string and integer equal, every number within RELATIVE of the committed
one. Then runs `metabeam run` on the committed project and checks that its summary names the
calibration's source. Only the Python standard library is used; without tomllib (Python 3.11)
it exits 77, which CTest reports as skipped.
"""
import json
import os
import shlex
import subprocess
import sys
import tempfile

try:
    import tomllib
except ImportError as missing:
    print(f"check_rig_calibrated.py: skipped, {missing} (Python 3.11 is needed)")
    sys.exit(77)  # CTest's SKIP_RETURN_CODE for this test

ROOT = os.path.abspath(os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", ".."))
PROJECT = os.path.join("examples", "rig_calibrated.toml")

# The fit stops when a step changes the cost by less than Ceres' function tolerance, so a build
# whose last bits differ (another compiler's flags, a sanitizer) may stop one step earlier or
# later; 1e-5 relative is far inside the calibrated values' uncertainty of 1e-4…1e-2 relative
# for the couplings, positions and damping, and about 7 standard uncertainties of the modulus.
RELATIVE = 1e-5


def command_of(text):
    lines = text.splitlines()
    for k, line in enumerate(lines):
        if line.strip() == "# Made with:" and k + 1 < len(lines):
            return lines[k + 1].lstrip("#").strip()
    sys.exit(f"check_rig_calibrated.py: no '# Made with:' line in {PROJECT}")


def compare(a, b, where, failures):
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            failures.append(f"{where}: keys {sorted(set(a) ^ set(b))} in one file only")
        for key in sorted(set(a) & set(b)):
            compare(a[key], b[key], f"{where}.{key}" if where else key, failures)
    elif isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            failures.append(f"{where}: {len(a)} entries against {len(b)}")
        for k, (x, y) in enumerate(zip(a, b)):
            compare(x, y, f"{where}[{k}]", failures)
    elif isinstance(a, float) or isinstance(b, float):
        if not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
            failures.append(f"{where}: {a!r} against {b!r}")
        elif abs(a - b) > RELATIVE * max(abs(a), abs(b)):
            failures.append(f"{where}: {a!r} against {b!r} (relative {abs(a - b) / abs(a):.2e})")
    elif a != b:
        failures.append(f"{where}: {a!r} against {b!r}")


def main():
    if len(sys.argv) != 2:
        sys.exit("usage: check_rig_calibrated.py METABEAM_BINARY")
    metabeam = sys.argv[1]
    with open(os.path.join(ROOT, PROJECT), "rb") as f:
        committed_text = f.read().decode()
    args = shlex.split(command_of(committed_text))
    if args[:2] != ["metabeam", "calibrate"] or "--out" not in args:
        sys.exit(f"check_rig_calibrated.py: the header's command is not a calibration: {args}")
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "rig_calibrated.toml")
        # The same folder depth as examples/, so that the relative paths written come out alike.
        args[args.index("--out") + 1] = out
        done = subprocess.run([metabeam] + args[1:], cwd=ROOT, capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"check_rig_calibrated.py: {' '.join(args)} failed:\n{done.stderr}")
        with open(out, "rb") as f:
            made = tomllib.load(f)
        committed = tomllib.loads(committed_text)
        # Paths inside are relative to each file's folder: compare where they point.
        for project, folder in ((made, tmp), (committed, os.path.join(ROOT, "examples"))):
            project["calibration"]["measured"] = os.path.normpath(
                os.path.join(folder, project["calibration"]["measured"]))
        failures = []
        compare(committed, made, "", failures)
        for failure in failures:
            print(f"FAIL  {failure}")
        if failures:
            sys.exit(f"check_rig_calibrated.py: {PROJECT} differs from what its command makes "
                     f"in {len(failures)} places")
        print(f"PASS  {PROJECT} is what `{' '.join(args)}` makes (numbers within {RELATIVE:g})")

        report = os.path.join(tmp, "report")
        done = subprocess.run([metabeam, "run", PROJECT, "--out", report], cwd=ROOT,
                              capture_output=True, text=True)
        if done.returncode != 0:
            sys.exit(f"check_rig_calibrated.py: metabeam run {PROJECT} failed:\n{done.stderr}")
        with open(os.path.join(report, "summary.json")) as f:
            source = json.load(f).get("calibration") or {}
        if os.path.basename(source.get("measured", "")) != "open_loop.uff":
            sys.exit(f"check_rig_calibrated.py: summary.json calibration is {source!r}")
        with open(os.path.join(report, "report.html"), encoding="utf-8") as f:
            if "calibrated against" not in f.read():
                sys.exit("check_rig_calibrated.py: report.html does not name the calibration")
        print(f"PASS  metabeam run {PROJECT}: the summary and the report name "
              f"{source['measured']}")


if __name__ == "__main__":
    main()
