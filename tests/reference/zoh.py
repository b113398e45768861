#!/usr/bin/python3
"""Reference zero-order-hold discretizations by scipy.signal.cont2discrete(method='zoh').

Writes zoh.json with, at f_s = 10 kHz:
  "modal": a two-mode model in the realization metabeam uses for modal plants (states (q_r,
           dq_r/dt) per mode, A_r = [0 1; -w_r^2 -2 zeta_r w_r], B_r = [0; b_r^T],
           C_r = [c_r v_r]) given by its modal parameters, and its Phi, Gamma;
  "single_mode": one 2x2 block (a mode at 1.2 kHz, zeta = 0.02) with one input and output;
  "general": a general 4-state, 2-input, 2-output model (a real pole, a complex pair with
           coupling, a fast pole) and its Phi, Gamma.
"""

import json
import os
import sys

import numpy as np
import scipy
import scipy.signal

sys.dont_write_bytecode = True  # no __pycache__ beside the data
from reference_plant import modal_realization  # noqa: E402

HERE = os.path.dirname(os.path.abspath(__file__))
FS_HZ = 10000.0


def zoh(A, B, C, D):
  Phi, Gamma, Cd, Dd, _ = scipy.signal.cont2discrete((A, B, C, D), 1.0 / FS_HZ, method="zoh")
  return {"A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "D": D.tolist(),
          "Phi": Phi.tolist(), "Gamma": Gamma.tolist(), "Cd": Cd.tolist(), "Dd": Dd.tolist()}


def main():
  out = {"generator": f"tests/reference/zoh.py, numpy {np.__version__}, scipy {scipy.__version__}",
         "fs_hz": FS_HZ}

  modal_sets = {
      "single_mode": dict(omega=np.array([2 * np.pi * 1200.0]), zeta=np.array([0.02]),
                          b=np.array([[3.0e3]]), c=np.array([[0.5]]), v=np.array([[0.0]]),
                          D=np.array([[0.01]])),
      "modal": dict(omega=2 * np.pi * np.array([85.0, 2400.0]), zeta=np.array([0.01, 0.05]),
                    b=np.array([[40.0, -900.0], [25.0, 1500.0]]),
                    c=np.array([[1.2, 0.3], [-0.4, 0.8], [0.7, -1.1]]),
                    v=np.array([[0.0, 1e-4], [2e-3, 0.0], [0.0, 0.0]]),
                    D=np.array([[0.1, 0.0], [0.0, -0.2], [0.05, 0.05]])),
  }
  for name, m in modal_sets.items():
    A, B, C = modal_realization(m["omega"], m["zeta"], m["b"], m["c"], m["v"])
    entry = zoh(A, B, C, m["D"])
    entry.update({"omega_rad_s": m["omega"].tolist(), "zeta": m["zeta"].tolist(),
                  "b": m["b"].tolist(), "c": m["c"].tolist(), "v": m["v"].tolist()})
    out[name] = entry

  A = np.array([[-150.0, 0.0, 0.0, 0.0],
                [0.0, -40.0, 3000.0, 0.0],
                [0.0, -3000.0, -40.0, 200.0],
                [10.0, 0.0, 0.0, -8000.0]])
  B = np.array([[1.0, 0.0], [0.0, 2.0], [-1.0, 0.5], [300.0, 0.0]])
  C = np.array([[1.0, 0.5, 0.0, 0.01], [0.0, -0.2, 1.0, 0.0]])
  D = np.array([[0.0, 0.1], [0.0, 0.0]])
  out["general"] = zoh(A, B, C, D)

  path = os.path.join(HERE, "zoh.json")
  with open(path, "w") as f:
    json.dump(out, f, separators=(",", ":"))
  print(f"wrote {path}: ZOH at {FS_HZ:g} Hz of a single mode, a two-mode model (3 outputs, "
        f"2 inputs, velocity residues) and a general 4-state model")


if __name__ == "__main__":
  main()
