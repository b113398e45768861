"""The closed loop of a collocated plant in plain numpy, written as a careful user would: the
modal sum once, then one batched solve per controller setting.

    G(jω) = C V diag(1/(jω − λ)) V⁻¹ B + D      (A = V Λ V⁻¹, once for all frequencies)
    T = (I + G C)⁻¹ G e_1,  x_k/x_1 = T_k/T_1   (numpy.linalg.solve over the stacked grid)

The peer of metabeam's closed-loop engine in bench/python_bench.py (and of the C++ benchmark
bench/closed_loop_bench.cc). It reads the plant file itself (metabeam.statespace/1 JSON) and
uses nothing of metabeam.
"""

import json

import numpy as np


def load_plant(path):
    """A, B, C, D and the cells' (actuator, sensor) indices of a plant file."""
    with open(path, encoding="utf-8") as f:
        doc = json.load(f)
    A, B, C, D = (np.array(doc[name], dtype=float) for name in ("A", "B", "C", "D"))
    return A, B, C, D, list(doc["actuators"]), list(doc["sensors"])


def loop_response(A, B, C, D, actuators, sensors, f_hz):
    """G(jω) of the loop block (sensors × actuators), complex (F, n, n), by the modal sum."""
    lam, V = np.linalg.eig(A)
    Bm = np.linalg.solve(V, B[:, actuators])  # V⁻¹ B
    Cm = C[sensors, :] @ V                   # C V
    s = 2j * np.pi * np.asarray(f_hz)
    # Σ_r Cm[:, r] Bm[r, :] / (s − λ_r), for every frequency at once.
    G = np.einsum("ir,fr,rj->fij", Cm, 1.0 / (s[:, None] - lam[None, :]), Bm)
    return G + D[np.ix_(sensors, actuators)][None, :, :]


def resonant_low_pass(f_hz, sign, gain, zeta, fc_hz):
    """C_i(jω) = σ_i g_i ω_c² / (ω_c² − ω² + 2j ζ ω_c ω), complex (F, n)."""
    w = 2.0 * np.pi * np.asarray(f_hz)[:, None]
    wc = 2.0 * np.pi * np.asarray(fc_hz, dtype=float)
    return np.asarray(sign) * np.asarray(gain) * wc**2 / (wc**2 - w**2 + 2j * np.asarray(zeta) * wc * w)


def closed_loop_ratio(G, c, excitation=0):
    """x_k/x_j of T = (I + G diag(c))⁻¹ G e_j at every frequency (F, n), by a batched solve."""
    return ClosedLoopPeer(G, excitation).ratio(c)


class ClosedLoopPeer:
    """closed_loop_ratio for many settings on one kept G, with its work arrays allocated once
    (fresh arrays of this size cost numpy more in page faults than the solve itself)."""

    def __init__(self, G, excitation=0):
        self.G = np.ascontiguousarray(G)
        self.j = excitation
        F, n, _ = G.shape
        self.M = np.empty_like(self.G)
        self.rhs = np.ascontiguousarray(self.G[:, :, excitation:excitation + 1])
        self.diag = np.arange(n)

    def ratio(self, c):
        np.multiply(self.G, c[:, None, :], out=self.M)
        self.M[:, self.diag, self.diag] += 1.0
        T = np.linalg.solve(self.M, self.rhs)[:, :, 0]
        T /= T[:, self.j:self.j + 1]
        return T
