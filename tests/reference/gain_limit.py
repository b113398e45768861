#!/usr/bin/python3
"""Reference closed-loop poles and gain limit of the plant and bank of reference_plant.py.

The loop is u = d - C(s) y. Each controller is realized by scipy.signal.tf2ss; with plant
(A, B, C, D) and the block-diagonal controller realization (Ac, Bc, Cc, 0) the closed-loop state
matrix (plant states first) is

    A_cl = [[A, -B Cc], [Bc C, Ac - Bc D Cc]].

Writes gain_limit.json: the plant and bank, the eigenvalues of A_cl with every gain scaled by
kappa for a few kappa, and the largest stable scale kappa* (every pole in the open left half
plane for 0 <= kappa < kappa*), found by a fine scan from 0 and bisection to 1e-10 relative.
"""

import json
import os
import sys

import numpy as np
import scipy
import scipy.linalg
import scipy.signal

sys.dont_write_bytecode = True  # no __pycache__ beside the data
import reference_plant as rp  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def closed_loop_matrix(kappa):
  A, B, C, D = rp.plant_state_space()
  blocks = [scipy.signal.tf2ss([rp.CTRL_SIGN[i] * rp.CTRL_GAIN[i] * rp.OMEGA_C ** 2],
                               [1.0, 2.0 * rp.CTRL_ZETA[i] * rp.OMEGA_C, rp.OMEGA_C ** 2])
            for i in range(len(rp.CTRL_GAIN))]
  Ac = scipy.linalg.block_diag(*[b[0] for b in blocks])
  Bc = scipy.linalg.block_diag(*[b[1] for b in blocks])
  Cc = kappa * scipy.linalg.block_diag(*[b[2] for b in blocks])
  return np.block([[A, -B @ Cc], [Bc @ C, Ac - Bc @ D @ Cc]])


def largest_real_part(kappa):
  return np.max(np.linalg.eigvals(closed_loop_matrix(kappa)).real)


def main():
  scales = [0.0, 0.5, 1.0, 2.0, 4.0]
  poles = {}
  for kappa in scales:
    lam = np.linalg.eigvals(closed_loop_matrix(kappa))
    poles[repr(kappa)] = rp.complex_json(lam[np.argsort(-lam.real)])

  # The first unstable scale on a fine grid, then bisection between it and the one before.
  grid = np.linspace(0.0, 100.0, 100001)
  stable = None
  for kappa in grid:
    if largest_real_part(kappa) >= 0.0:
      break
    stable = kappa
  else:
    raise SystemExit("no instability up to kappa = 100")
  lo, hi = stable, kappa
  while hi - lo > 1e-10 * hi:
    mid = 0.5 * (lo + hi)
    if largest_real_part(mid) < 0.0:
      lo = mid
    else:
      hi = mid
  # How fast the critical pole crosses the axis (1/s per unit of kappa), for the tolerances.
  h = 1e-6 * lo
  slope = (largest_real_part(lo + h) - largest_real_part(lo - h)) / (2.0 * h)

  out = rp.plant_json()
  out["generator"] = (f"tests/reference/gain_limit.py, numpy {np.__version__}, "
                      f"scipy {scipy.__version__}")
  out["scales"] = scales
  out["poles"] = poles
  out["scale_limit"] = 0.5 * (lo + hi)
  out["scale_limit_bracket"] = [lo, hi]
  out["crossing_slope"] = slope
  path = os.path.join(HERE, "gain_limit.json")
  with open(path, "w") as f:
    json.dump(out, f, separators=(",", ":"))
  print(f"wrote {path}: closed-loop poles at kappa = {scales}, gain limit kappa* = "
        f"{out['scale_limit']:.12g} (bracket width {hi - lo:.3g}, crossing slope {slope:.4g} 1/s)")


if __name__ == "__main__":
  main()
