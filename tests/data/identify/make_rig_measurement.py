#!/usr/bin/env python3
"""Writes rig_measurement.uff and rig_noiseless.uff: the 7×7 loop FRF of a synthetic 7-cell
charge-amplified piezo metabeam, with and without 1 % complex noise, as UFF dataset 58 (ASCII).

The model is written here from textbook formulas, independently of metabeam's beam module:

- a uniform Euler-Bernoulli cantilever of length L = 1 (clamped at x = 0), its first 12 bending
  modes, frequencies f_r = f_1 (β_r L / β_1 L)² with β_r L the roots of cos βL cosh βL = −1
  and f_1 = 3.9 Hz, so that the 12 modes lie in the measured band 2-1500 Hz (the 12th at
  1.45 kHz); modal damping ζ_r drawn uniformly in [0.8 %, 1.2 %];
- seven cells of equal length over [0, L], each carrying one collocated piezo pair (sensor and
  actuator on the same span); a pair couples to mode r through the slope difference of the
  mode shape over its span, θ_r,c = φ_r'(x_c+1) − φ_r'(x_c) (mode shapes normalized so that
  ∫ φ_r² dx = L);
- a charge amplifier on every sensor, the first-order high-pass s τ / (1 + s τ) with its
  corner at 0.4 Hz, and one electrical gain g for every pair, set so that the largest
  collocated quasi-static gain Σ_r θ_r,c² / ω_r² times g is 1 V/V;

    G_ij(jω) = g · jωτ/(1 + jωτ) · Σ_r θ_r,i θ_r,j / (ω_r² − ω² + 2j ζ_r ω_r ω),

on 1500 log-spaced frequencies over 2-1500 Hz (rounded to the 6 significant digits that the
UFF E13.5 abscissa keeps, and evaluated there). The measurement adds, per entry and per point,
complex Gaussian noise of RMS 1 % of |G_ij(jω_k)| (numpy default_rng, seed 58).

Outputs are Vs1..Vs7 (response nodes 1-7), inputs Va1..Va7 (reference nodes 1-7), function
type 4 (FRF), ordinate type 5 (complex single precision: 6 significant digits, far below the
noise), uneven abscissa in Hz. Run from this folder with Debian's python3-numpy:

    /usr/bin/python3 make_rig_measurement.py
"""
import numpy as np

NUM_CELLS = 7
NUM_MODES = 12
F1_HZ = 3.9
ZETA_RANGE = (0.008, 0.012)
HIGH_PASS_HZ = 0.4
F_LO_HZ, F_HI_HZ, NUM_POINTS = 2.0, 1500.0, 1500
NOISE = 0.01
SEED = 58


def cantilever_roots(count):
    """β_r L, the roots of cos x cosh x + 1 = 0, written cos x + 1/cosh x = 0 (no overflow)."""
    roots = []
    for r in range(1, count + 1):
        x = (2 * r - 1) * np.pi / 2
        for _ in range(50):
            f = np.cos(x) + 1.0 / np.cosh(x)
            df = -np.sin(x) - np.tanh(x) / np.cosh(x)
            step = f / df
            x -= step
            if abs(step) < 1e-15 * x:
                break
        roots.append(x)
    return np.array(roots)


def slope(beta, x):
    """φ'(x) of the cantilever mode with wavenumber β (L = 1), in a form that stays accurate
    for large βL: φ = cosh βx − cos βx − σ (sinh βx − sin βx), with 1 − σ computed directly."""
    bl = beta * 1.0
    den = np.sinh(bl) + np.sin(bl)
    sigma = (np.cosh(bl) + np.cos(bl)) / den
    one_minus_sigma = (np.sin(bl) - np.cos(bl) - np.exp(-bl)) / den
    bx = beta * x
    # sinh βx − σ cosh βx = e^{βx}(1 − σ)/2 − e^{−βx}(1 + σ)/2
    hyper = 0.5 * np.exp(bx) * one_minus_sigma - 0.5 * np.exp(-bx) * (1.0 + sigma)
    return beta * (hyper + np.sin(bx) + sigma * np.cos(bx))


def model():
    rng = np.random.default_rng(SEED)
    beta = cantilever_roots(NUM_MODES)
    omega_r = 2 * np.pi * F1_HZ * (beta / beta[0]) ** 2
    zeta = rng.uniform(*ZETA_RANGE, size=NUM_MODES)
    edges = np.linspace(0.0, 1.0, NUM_CELLS + 1)
    theta = np.array([[slope(b, edges[c + 1]) - slope(b, edges[c]) for c in range(NUM_CELLS)]
                      for b in beta])  # NUM_MODES × NUM_CELLS
    static = (theta ** 2 / omega_r[:, None] ** 2).sum(axis=0)
    gain = 1.0 / static.max()
    return rng, omega_r, zeta, theta, gain


def response(f_hz, omega_r, zeta, theta, gain):
    """G[k, i, j] on the frequencies f_hz."""
    w = 2 * np.pi * f_hz
    tau = 1.0 / (2 * np.pi * HIGH_PASS_HZ)
    hp = 1j * w * tau / (1.0 + 1j * w * tau)
    modal = 1.0 / (omega_r[None, :] ** 2 - w[:, None] ** 2 + 2j * zeta * omega_r * w[:, None])
    G = np.einsum("kr,ri,rj->kij", modal, theta, theta)
    return gain * hp[:, None, None] * G


def e13(v):
    return "%13.5E" % v


def uff58(G, f_hz, title):
    """ASCII datasets 58, one per entry, inputs outer and outputs inner, fields as the format's
    records 1-12 (uneven abscissa, complex single precision: x, re, im, two points a line)."""
    lines = []
    n = len(f_hz)
    for j in range(NUM_CELLS):
        for i in range(NUM_CELLS):
            out, inp = "Vs%d" % (i + 1), "Va%d" % (j + 1)
            lines += ["    -1", "    58",
                      "FRF %s / %s %s" % (out, inp, title), "NONE", "NONE", out, inp]
            lines.append("%5d%10d%5d%10d %-10s%10d%4d %-10s%10d%4d"
                         % (4, 1, 0, 0, out, i + 1, 0, inp, j + 1, 0))
            lines.append("%10d%10d%10d" % (5, n, 0) + e13(0.0) + e13(0.0) + e13(0.0))
            for kind, label, unit in ((18, "Frequency", "Hz"), (0, out, "V"), (0, inp, "V"),
                                      (0, "NONE", "NONE")):
                lines.append("%10d%5d%5d%5d %-20s %-20s" % (kind, 0, 0, 0, label, unit))
            for k in range(0, n, 2):
                row = ""
                for q in range(k, min(k + 2, n)):
                    row += e13(f_hz[q]) + e13(G[q, i, j].real) + e13(G[q, i, j].imag)
                lines.append(row)
            lines.append("    -1")
    return "\n".join(lines) + "\n"


def main():
    rng, omega_r, zeta, theta, gain = model()
    f_hz = np.array([float(e13(f)) for f in np.geomspace(F_LO_HZ, F_HI_HZ, NUM_POINTS)])
    assert np.all(np.diff(f_hz) > 0.0)
    G = response(f_hz, omega_r, zeta, theta, gain)
    noise = (rng.standard_normal(G.shape) + 1j * rng.standard_normal(G.shape)) / np.sqrt(2.0)
    measured = G + NOISE * np.abs(G) * noise
    with open("rig_noiseless.uff", "w") as out:
        out.write(uff58(G, f_hz, "(synthetic metabeam, noiseless)"))
    with open("rig_measurement.uff", "w") as out:
        out.write(uff58(measured, f_hz, "(synthetic metabeam, 1 % noise)"))
    print("modes (Hz):", " ".join("%.4g" % (w / (2 * np.pi)) for w in omega_r))
    print("damping:", " ".join("%.4f" % z for z in zeta))
    print("gain g = %.6g; |G| from %.3g to %.3g" % (gain, np.abs(G).min(), np.abs(G).max()))


if __name__ == "__main__":
    main()
