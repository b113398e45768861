#!/usr/bin/python3
"""Reference frequency responses of the plant of reference_plant.py, open and closed loop.

Writes closed_loop.json: the plant, the bank, the grid and, at every grid frequency,
  G(jw)                  (p x m, by a dense solve of (jw I - A) X = B),
  Y(jw) = (I + G C)^-1 G (the closed loop from every injected d_j to every sensor),
  ratio = Y[:, 0] / Y[0, 0] (x_k/x_1 with excitation at cell 1),
for the per-cell bank and for an identical bank (every cell with cell 1's law).
"""

import json
import os
import sys

import numpy as np
import scipy

sys.dont_write_bytecode = True  # no __pycache__ beside the data
import reference_plant as rp  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))


def main():
  A, B, C, D = rp.plant_state_space()
  f_hz = np.geomspace(20.0, 1000.0, 50)
  omega = rp.TWO_PI * f_hz
  n = D.shape[0]

  G = np.empty((len(omega), n, n), dtype=complex)
  cases = {"per_cell": (rp.CTRL_GAIN, rp.CTRL_ZETA),
           "identical": (np.full(n, rp.CTRL_GAIN[0]), np.full(n, rp.CTRL_ZETA[0]))}
  Y = {name: np.empty_like(G) for name in cases}
  for k, w in enumerate(omega):
    s = 1j * w
    G[k] = C @ np.linalg.solve(s * np.eye(A.shape[0]) - A, B) + D
    for name, (gains, zetas) in cases.items():
      Cd = np.diag(rp.controller(s, gains, zetas))
      Y[name][k] = np.linalg.solve(np.eye(n) + G[k] @ Cd, G[k])

  out = rp.plant_json()
  out["generator"] = f"tests/reference/closed_loop.py, numpy {np.__version__}, scipy {scipy.__version__}"
  out["omega_rad_s"] = omega.tolist()
  out["G"] = rp.complex_json(G)
  out["closed_loop"] = {}
  for name, (gains, zetas) in cases.items():
    ratio = Y[name][:, :, 0] / Y[name][:, 0, 0][:, None]  # F x n: x_k/x_1
    out["closed_loop"][name] = {
        "gain": gains.tolist(), "zeta": zetas.tolist(),
        "Y": rp.complex_json(Y[name]), "ratio": rp.complex_json(ratio)}
  path = os.path.join(HERE, "closed_loop.json")
  with open(path, "w") as f:
    json.dump(out, f, separators=(",", ":"))
  print(f"wrote {path}: G and (I + G C)^-1 G of a {n}-cell plant at {len(omega)} frequencies "
        f"({f_hz[0]:g}..{f_hz[-1]:g} Hz), banks: {', '.join(cases)}")


if __name__ == "__main__":
  main()
