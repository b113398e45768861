#!/usr/bin/env python3
"""Generates examples/ideal_plant.json: an ideal 7-cell collocated metabeam plant.

The plant is built in closed form (no finite elements) from the Euler-Bernoulli modes of a
uniform clamped-free beam with the seed geometry of docs/theory.md §10. It is not the digital
twin, which examples/seed.toml builds from the same geometry by finite elements with the patches
and the whole electrical chain. It is a small (40 states), independent model that needs no
build to regenerate: the plant-file example (ideal_plant_file.toml), the README's
`transmissibility` and `stability` examples and the command-line tests use it, and its closed
forms (static gain, gain limit) are known exactly. It idealizes the beam:

- the patches add neither mass nor stiffness (the beam is bare aluminium);
- each actuator is a moment pair kappa*V at the ends of its ceramic, kappa = e31 b_p z_m
  (docs/theory.md §2.4), and each sensor collects Q = -kappa * (slope difference);
- N_MODES modes with 1 % damping, plus the exact static correction: the static collocated gain
  is -kappa^2 dx/EI and static cross-gains are 0 (a cantilever is statically determinate);
- the electrical chain is its mid-band gain only: charge amplifier -1/C_f, actuator amplifier
  k_a (no high-pass corners).

So G(s) = S [sum_r psi_r psi_r^T / (s^2 + 2 zeta w_r s + w_r^2) + D'], S = k_a kappa^2 / C_f,
with psi_ir the modal slope difference across ceramic i and D' the static correction.
Only the Python standard library is used. Run: python3 examples/make_ideal_plant.py [OUT.json]
(default: ideal_plant.json beside this script).
"""
import json
import math
import os
import sys

# docs/theory.md §10 (paper values and marked assumptions).
E = 69e9            # Pa, aluminium (paper)
RHO = 2700.0        # kg/m^3 (paper)
L = 0.400           # m (assumption)
B = 0.020           # m (assumption)
H = 0.002           # m (assumption)
N_CELLS = 7         # paper
CENTRES = [0.030 + 0.050 * i for i in range(N_CELLS)]   # m (assumption)
CERAMIC_LEN = 0.010  # m, PIC255 10 x 10 x 0.2 mm in a P-876.SP1 (datasheet, recalled)
CERAMIC_WIDTH = 0.010
Z_M = H / 2 + 0.25e-3  # m, ceramic mid-plane above the beam mid-plane (assumption)
D31 = -180e-12       # C/N, PIC255 (datasheet, recalled)
S11E = 16.1e-12      # m^2/N, PIC255 (datasheet, recalled)
ZETA = 0.01          # modal damping (assumption)
C_F = 200e-9         # F, charge-amplifier feedback capacitor (paper)
K_A = 101.0          # V/V, BD300 amplifier (datasheet)
N_MODES = 20

EI = E * B * H ** 3 / 12.0
RHO_A = RHO * B * H
KAPPA = D31 / S11E * CERAMIC_WIDTH * Z_M      # N m / V
SCALE = K_A * KAPPA ** 2 / C_F                # V/V per (slope difference)^2 unit


def root(k):
    """k-th root (1-based) of cos(z) cosh(z) = -1, by bisection of cos z + 1/cosh z."""
    f = lambda z: math.cos(z) + 1.0 / math.cosh(z)
    centre = (2 * k - 1) * math.pi / 2
    lo, hi = (1.5, 2.2) if k == 1 else (centre - 0.5, centre + 0.5)
    assert f(lo) * f(hi) < 0
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    return 0.5 * (lo + hi)


def slope(beta, x):
    """d/dx of the mass-normalized clamped-free mode with wavenumber beta, at x."""
    bl = beta * L
    s = math.sinh(bl) + math.sin(bl)
    sigma = (math.cosh(bl) + math.cos(bl)) / s
    one_minus_sigma = (-math.exp(-bl) + math.sin(bl) - math.cos(bl)) / s
    z = beta * x
    # sinh z - sigma cosh z, written so that the large exponentials cancel exactly.
    hyper = 0.5 * (one_minus_sigma * math.exp(z) - (1.0 + sigma) * math.exp(-z))
    value = hyper + math.sin(z) + sigma * math.cos(z)
    return beta * value / math.sqrt(RHO_A * L)


def main():
    omegas, psi = [], []
    for k in range(1, N_MODES + 1):
        beta = root(k) / L
        omegas.append(beta ** 2 * math.sqrt(EI / RHO_A))
        psi.append([slope(beta, c + CERAMIC_LEN / 2) - slope(beta, c - CERAMIC_LEN / 2)
                    for c in CENTRES])
    root_scale = math.sqrt(SCALE)
    n = 2 * N_MODES
    A = [[0.0] * n for _ in range(n)]
    Bm = [[0.0] * N_CELLS for _ in range(n)]
    C = [[0.0] * n for _ in range(N_CELLS)]
    for r, w in enumerate(omegas):
        A[2 * r][2 * r + 1] = 1.0
        A[2 * r + 1][2 * r] = -w * w
        A[2 * r + 1][2 * r + 1] = -2.0 * ZETA * w
        for i in range(N_CELLS):
            Bm[2 * r + 1][i] = root_scale * psi[r][i]
            C[i][2 * r] = root_scale * psi[r][i]
    D = [[0.0] * N_CELLS for _ in range(N_CELLS)]
    for i in range(N_CELLS):
        for j in range(N_CELLS):
            exact = CERAMIC_LEN / EI if i == j else 0.0
            modal = sum(psi[r][i] * psi[r][j] / omegas[r] ** 2 for r in range(N_MODES))
            D[i][j] = SCALE * (exact - modal)
    plant = {
        "format": "metabeam.statespace/1",
        "description": "Ideal 7-cell collocated cantilever metabeam: closed-form modes of the "
                       "bare beam, mid-band electrical gains, no sensor high-pass; not the seed "
                       "twin of examples/seed.toml (metabeam model writes that one); generated "
                       "by make_ideal_plant.py.",
        "A": A, "B": Bm, "C": C, "D": D,
        "inputs": [f"Va{i + 1}" for i in range(N_CELLS)],
        "outputs": [f"Vs{i + 1}" for i in range(N_CELLS)],
        "actuators": list(range(N_CELLS)),
        "sensors": list(range(N_CELLS)),
    }
    out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(
        os.path.dirname(os.path.abspath(__file__)), "ideal_plant.json")
    with open(out + ".tmp", "w") as f:
        json.dump(plant, f, indent=1)
        f.write("\n")
    os.replace(out + ".tmp", out)
    print(f"wrote {out}")
    print("modes (Hz):", ", ".join(f"{w / (2 * math.pi):.1f}" for w in omegas[:8]), "...")
    print(f"static collocated gain G_ii^qs = {SCALE * CERAMIC_LEN / EI:.6g} V/V "
          f"(gain limit {EI / (SCALE * CERAMIC_LEN):.6g})")


if __name__ == "__main__":
    main()
