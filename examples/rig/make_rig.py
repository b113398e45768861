#!/usr/bin/env python3
"""Generates the synthetic rig measurement of examples/rig/: open_loop.uff and closed_loop.uff.

Usage: make_rig.py METABEAM [--out DIR] [--verify]

METABEAM is the metabeam binary. The files are written into DIR (default: the folder of this
script). The "rig" is metabeam's own beam model of rig_beam.toml, a beam that differs from the
seed's (examples/rig/README.md says how):

1. `METABEAM model rig_beam.toml --f-hz 0.1:2000:3000 --log --out full.csv --json modes.json`
   gives the response of every channel of the twin (docs/frf-files.md, "CSV") and its
   quasi-static gains G^qs (docs/theory.md §3.5).
2. The 7×7 loop block G (sensors Vs1..Vs7 × actuators Va1..Va7, docs/theory.md §1.3) is kept.
3. The closed loop of the [controller] of rig_beam.toml (the seed's) is computed from the
   noiseless G: u = d − C y, y = (I + G C)⁻¹ G e_j for the disturbance d at actuator
   j = [analysis] excitation (docs/theory.md §4.1), with
   C_i(jω) = σ_i g_i / ((jω)²/ω_c² + 2ζ jω/ω_c + 1) (§4.2), σ_i = −sign(G_ii^qs) for
   sign = "auto" (§4.3) and g_i = gain_fraction / |G_ii^qs| for a gain fraction.
4. Complex Gaussian noise is added to every entry, relative to its magnitude:
   H + NOISE · |H| · (a + i b)/√2 with a, b standard normal, so the noise's RMS is NOISE · |H|.
   numpy's legacy RandomState generator is used because its stream is frozen across numpy
   versions; the open and the closed loop have their own seeds.
5. Each matrix is written as a metabeam FRF CSV with its channel names and converted to UFF58
   by `METABEAM convert` (13 significant digits; the uneven log abscissa in the format's
   E13.5, 6 significant digits).

--verify also checks the noiseless closed loop against metabeam's own: it writes the twin as a
plant file (`METABEAM model rig_beam.toml --out plant.json`), runs `METABEAM transmissibility
--plant plant.json` with the same controllers for every sensor k, and compares x_k/x_j, open and
closed, with y_k/y_j of step 3 computed from the plant file's response (the formula, to
VERIFY_TOLERANCE) and from the twin's (to TWIN_TOLERANCE), and prints the worst relative
differences.

Only numpy and the Python standard library are used.
"""
import argparse
import json
import os
import re
import subprocess
import sys
import tempfile
import tomllib

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
PROJECT = os.path.join(HERE, "rig_beam.toml")

# The measurement grid: 3000 logarithmic points from 0.1 Hz to 2 kHz. It starts below the charge
# amplifier's 0.4 Hz high-pass corner, which has taken the loop down there by a factor 3.8 from
# 1 Hz (to 0.17 at the gain limit), so that the stability test from data (docs/theory.md §4.7)
# decides the gain limit too. It holds every target's window and band of the seed's [analysis]
# (checked below); about 700 points per decade leave 4.8 points per half-power bandwidth of the
# least damped mode (0.8 %).
F_START_HZ, F_STOP_HZ, POINTS = 0.1, 2000.0, 3000
GRID = f"{F_START_HZ:g}:{F_STOP_HZ:g}:{POINTS}"

CELLS = 7
SENSORS = [f"Vs{i}" for i in range(1, CELLS + 1)]
ACTUATORS = [f"Va{i}" for i in range(1, CELLS + 1)]
# UFF ids written into the files: sensors at nodes 101..107, actuators at nodes 1..7, scalar
# direction (0), both in volts.
SENSOR_NODE, ACTUATOR_NODE, DIRECTION, UNIT = 101, 1, 0, "V"

NOISE = 0.005                  # 0.5 % of each entry's magnitude (RMS of the complex noise)
OPEN_SEED, CLOSED_SEED = 58, 59

# --verify: the closed loop computed here against `metabeam transmissibility`. From the same
# response (the plant file's) the two differ by the round-off of a 7×7 solve; the twin's own
# response differs from its plant file's by round-off, about 1e-11 of the largest entry at each
# frequency; in the smallest cross-couplings (x_7/x_1 is 7e-7 at 0.1 Hz, where the modal sum
# nearly cancels its static correction) that is up to about 1e-5 of the entry, and x_k/x_j
# inherits up to 2.5e-6 of it.
VERIFY_TOLERANCE = 1e-10
TWIN_TOLERANCE = 2e-5


def run(metabeam, *args, cwd):
    done = subprocess.run([metabeam, *args], cwd=cwd, capture_output=True, text=True)
    if done.returncode != 0:
        sys.exit(f"make_rig.py: `metabeam {' '.join(args)}` failed ({done.returncode}):\n"
                 f"{done.stderr}{done.stdout}")
    return done.stdout


def read_response(path):
    """The frequencies and the p×m response of a metabeam FRF CSV without a comment header."""
    with open(path) as f:
        header = f.readline().strip().split(",")
    if header[0] != "f_hz":
        sys.exit(f"make_rig.py: {path}: the first column is '{header[0]}', expected f_hz")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    outputs, inputs, entry = [], [], {}
    for column, name in enumerate(header[1:], start=1):
        match = re.fullmatch(r"(re|im)\(([^/]+)/([^/]+)\)", name)
        if not match:
            sys.exit(f"make_rig.py: {path}: column '{name}' is not re(OUT/IN) or im(OUT/IN)")
        part, out, inp = match.groups()
        if out not in outputs:
            outputs.append(out)
        if inp not in inputs:
            inputs.append(inp)
        entry.setdefault((out, inp), [None, None])[part == "im"] = column
    for names, wanted in ((SENSORS, outputs), (ACTUATORS, inputs)):
        missing = [n for n in names if n not in wanted]
        if missing:
            sys.exit(f"make_rig.py: {path} has no channel {', '.join(missing)} "
                     f"(it has {', '.join(wanted)})")
    G = np.empty((data.shape[0], len(SENSORS), len(ACTUATORS)), dtype=complex)
    for i, s in enumerate(SENSORS):
        for j, a in enumerate(ACTUATORS):
            re_col, im_col = entry[(s, a)]
            G[:, i, j] = data[:, re_col] + 1j * data[:, im_col]
    return data[:, 0], G


def controller(project, qs):
    """Signs σ_i, gains g_i, ζ and f_c of the project's [controller] (docs/project-file.md)."""
    c = project.get("controller", {})
    law = c.get("law", "resonant_low_pass")
    if law != "resonant_low_pass":
        sys.exit(f"make_rig.py: controller.law '{law}' is not resonant_low_pass")
    fc_hz, zeta = float(c.get("fc_hz", 500.0)), float(c.get("zeta", 0.1))
    diag = np.diag(qs)
    if "gains" in c:
        gains = np.array(c["gains"], dtype=float)
    elif "gain" in c:
        gains = np.full(CELLS, float(c["gain"]))
    else:
        gains = float(c.get("gain_fraction", 0.5)) / np.abs(diag)
    sign = c.get("sign", "auto")
    if sign == "auto":
        signs = -np.sign(diag)
    else:
        signs = np.array(sign if isinstance(sign, list) else [sign] * CELLS, dtype=float)
    if gains.size != CELLS or signs.size != CELLS or not np.all(np.abs(signs) == 1):
        sys.exit("make_rig.py: controller gains and signs must give one value per cell")
    return signs, gains, zeta, fc_hz


def controller_response(f_hz, signs, gains, zeta, fc_hz):
    """C_i(jω) = σ_i g_i / ((jω)²/ω_c² + 2ζ jω/ω_c + 1) (docs/theory.md §4.2), F×n."""
    s = 1j * f_hz[:, None] / fc_hz          # jω/ω_c
    return signs * gains / (s * s + 2.0 * zeta * s + 1.0)


def closed_loop(G, c, j):
    """y = (I + G C)⁻¹ G e_j at every frequency (docs/theory.md §4.1), F×n."""
    n = G.shape[1]
    loop = np.eye(n) + G * c[:, None, :]     # G C with C diagonal: column i scaled by C_i
    return np.linalg.solve(loop, G[:, :, j:j + 1])[:, :, 0]


def add_noise(H, seed):
    rng = np.random.RandomState(seed)
    a = rng.standard_normal(H.shape)
    b = rng.standard_normal(H.shape)
    return H + NOISE * np.abs(H) * (a + 1j * b) / np.sqrt(2.0)


def write_frf_csv(path, f_hz, H, outputs, inputs, output_node, input_node):
    """A metabeam FRF CSV with its comment header (docs/frf-files.md), H: F×p×m."""
    lines = ["# metabeam frf csv v1", "# function: frf"]
    for k, name in enumerate(outputs):
        lines.append(f"# output: name={name} node={output_node + k} direction={DIRECTION} "
                     f"unit={UNIT}")
    for k, name in enumerate(inputs):
        lines.append(f"# input: name={name} node={input_node + k} direction={DIRECTION} "
                     f"unit={UNIT}")
    lines.append(",".join(["f_hz"] + [f"{part}({o}/{i})" for o in outputs for i in inputs
                                      for part in ("re", "im")]))
    for k, f in enumerate(f_hz):
        values = [f"{f:.17g}"]
        for v in H[k].reshape(-1):
            values.append(f"{v.real:.17g}")
            values.append(f"{v.imag:.17g}")
        lines.append(",".join(values))
    with open(path, "w") as out:
        out.write("\n".join(lines) + "\n")


def check_grid(analysis):
    """Every target's window and band lie inside the measurement grid."""
    window = analysis.get("window", [0.85, 1.3])
    band = analysis.get("band", [0.9, 1.25])
    for fc in analysis.get("targets_hz", [500.0, 250.0, 120.0, 40.0]):
        for lo, hi in (window, band):
            if fc * lo < F_START_HZ or fc * hi > F_STOP_HZ:
                sys.exit(f"make_rig.py: target {fc:g} Hz needs {fc * lo:g}–{fc * hi:g} Hz, "
                         f"outside the grid {GRID} Hz")


def verify(metabeam, work, f_hz, G, y, j, signs, gains, zeta, fc_hz):
    """Our x_k/x_j against `metabeam transmissibility` on the twin written as a plant file.

    Returns the worst relative difference of the closed loop computed from the plant file's own
    response (the formula against metabeam's), of the one computed from the twin's response
    (what the files hold), and of those two responses themselves, relative to each entry.
    """
    run(metabeam, "model", PROJECT, "--out", "plant.json", cwd=work)
    with open(os.path.join(work, "plant_file.toml"), "w") as f:
        f.write('[plant]\nfile = "plant.json"\n')
    run(metabeam, "model", "plant_file.toml", "--f-hz", GRID, "--log", "--out", "plant.csv",
        cwd=work)
    f_file, G_file = read_response(os.path.join(work, "plant.csv"))
    if not np.array_equal(f_file, f_hz):
        sys.exit("make_rig.py: the plant file's response is on another grid")
    c = controller_response(f_hz, signs, gains, zeta, fc_hz)
    y_file = closed_loop(G_file, c, j)
    per_cell = lambda v: ",".join(f"{x:.17g}" for x in v)
    formula = twin = 0.0
    for k in range(CELLS):
        out = f"t{k + 1}.csv"
        run(metabeam, "transmissibility", "--plant", "plant.json", "--f-hz", GRID, "--log",
            "--gain", per_cell(gains), "--zeta", f"{zeta:.17g}", "--fc-hz", f"{fc_hz:.17g}",
            "--sign", per_cell(signs), "--cell", str(j + 1), "--ratio", str(k + 1),
            "--out", out, cwd=work)
        t = np.loadtxt(os.path.join(work, out), delimiter=",", skiprows=1, ndmin=2)
        if not np.array_equal(t[:, 0], f_hz):
            sys.exit("make_rig.py: metabeam transmissibility used another grid")
        ol, cl = t[:, 1] + 1j * t[:, 2], t[:, 3] + 1j * t[:, 4]
        for H, Y, name in ((G_file, y_file, "formula"), (G, y, "twin")):
            worst = max(np.max(np.abs(H[:, k, j] / H[:, j, j] - ol) / np.abs(ol)),
                        np.max(np.abs(Y[:, k] / Y[:, j] - cl) / np.abs(cl)))
            if name == "formula":
                formula = max(formula, worst)
            else:
                twin = max(twin, worst)
    response = np.max(np.abs(G - G_file) / np.abs(G_file))
    return formula, twin, response


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("metabeam", help="the metabeam binary")
    parser.add_argument("--out", default=HERE, help="folder to write into (default: beside this "
                        "script)")
    parser.add_argument("--verify", action="store_true",
                        help="check the closed loop against `metabeam transmissibility`")
    args = parser.parse_args()
    metabeam = os.path.abspath(args.metabeam)
    out_dir = os.path.abspath(args.out)
    os.makedirs(out_dir, exist_ok=True)
    with open(PROJECT, "rb") as f:
        project = tomllib.load(f)
    analysis = project.get("analysis", {})
    check_grid(analysis)
    j = int(analysis.get("excitation", 1)) - 1

    with tempfile.TemporaryDirectory(prefix="make_rig.") as work:
        run(metabeam, "model", PROJECT, "--f-hz", GRID, "--log", "--out", "full.csv",
            "--json", "modes.json", cwd=work)
        f_hz, G = read_response(os.path.join(work, "full.csv"))
        with open(os.path.join(work, "modes.json")) as f:
            qs = np.array(json.load(f)["qs_gain"], dtype=float)
        signs, gains, zeta, fc_hz = controller(project, qs)
        y = closed_loop(G, controller_response(f_hz, signs, gains, zeta, fc_hz), j)

        if args.verify:
            formula, twin, response = verify(metabeam, work, f_hz, G, y, j, signs, gains, zeta,
                                             fc_hz)
            print(f"x_k/x_{j + 1} (k = 1..{CELLS}, open and closed) against metabeam "
                  f"transmissibility: worst relative difference {formula:.3g} from the plant "
                  f"file's response, {twin:.3g} from the twin's (the two responses differ by "
                  f"{response:.3g} of an entry)")
            if not (formula <= VERIFY_TOLERANCE and twin <= TWIN_TOLERANCE):
                sys.exit(f"make_rig.py: the closed loop differs from metabeam's (at most "
                         f"{VERIFY_TOLERANCE:g} and {TWIN_TOLERANCE:g})")

        open_csv = os.path.join(work, "open_loop.csv")
        closed_csv = os.path.join(work, "closed_loop.csv")
        write_frf_csv(open_csv, f_hz, add_noise(G, OPEN_SEED), SENSORS, ACTUATORS,
                      SENSOR_NODE, ACTUATOR_NODE)
        write_frf_csv(closed_csv, f_hz, add_noise(y, CLOSED_SEED)[:, :, None], SENSORS,
                      [ACTUATORS[j]], SENSOR_NODE, ACTUATOR_NODE + j)
        for name, csv in (("open_loop.uff", open_csv), ("closed_loop.uff", closed_csv)):
            run(metabeam, "convert", csv, os.path.join(out_dir, name), cwd=work)
            print(f"wrote {os.path.join(out_dir, name)}")
    print(f"controller: f_c {fc_hz:g} Hz, zeta {zeta:g}, gains "
          f"{' '.join(f'{g:.6g}' for g in gains)}, signs {' '.join(f'{s:+.0f}' for s in signs)}; "
          f"excitation at {ACTUATORS[j]}")


if __name__ == "__main__":
    main()
