"""The plant and controller bank shared by closed_loop.py and gain_limit.py, and the modal
realization they and zoh.py build state-space models with.

A 3-cell plant with three lightly damped modes and a feedthrough,

    G(s) = sum_r c_r b_r^T / (s^2 + 2 zeta_r omega_r s + omega_r^2) + D,

realized with the states (q_r, dq_r/dt) per mode. The input and output residues differ, so G is
not symmetric. The controllers are C_i(s) = sigma_i g_i / (s^2/omega_c^2 + 2 zeta_i s/omega_c + 1).
"""

import numpy as np

TWO_PI = 2.0 * np.pi

# Modes: natural frequencies (Hz) and damping ratios.
MODE_HZ = np.array([80.0, 230.0, 510.0])
MODE_ZETA = np.array([0.01, 0.015, 0.02])
OMEGA = TWO_PI * MODE_HZ

# Residue shapes (cell x mode); the residues are these times omega_r, so every mode contributes
# O(1) to the static gain.
PSI_IN = np.array([[0.80, 0.50, 0.30],
                   [0.60, -0.40, -0.50],
                   [0.30, -0.70, 0.60]])
PSI_OUT = np.array([[0.85, 0.45, 0.25],
                    [0.55, -0.45, -0.55],
                    [0.35, -0.65, 0.65]])
B_RES = PSI_IN * OMEGA  # m x N, column r = b_r
C_RES = PSI_OUT * OMEGA  # p x N, column r = c_r
D = np.array([[0.20, 0.02, -0.01],
              [0.03, 0.25, 0.02],
              [-0.02, 0.01, 0.22]])

# Controllers: common target, per-cell damping, gain and sign.
FC_HZ = 300.0
OMEGA_C = TWO_PI * FC_HZ
CTRL_ZETA = np.array([0.10, 0.15, 0.12])
CTRL_GAIN = np.array([0.30, 0.40, 0.35])
CTRL_SIGN = np.array([-1.0, -1.0, -1.0])


def modal_realization(omega, zeta, b, c, v=None):
  """A, B, C of metabeam's modal realization: states (q_r, dq_r/dt) per mode, A_r = [0 1;
  -omega_r^2 -2 zeta_r omega_r], B_r = [0; b_r^T], C_r = [c_r v_r] (v_r = 0 when v is None)."""
  n_modes = len(omega)
  A = np.zeros((2 * n_modes, 2 * n_modes))
  B = np.zeros((2 * n_modes, b.shape[0]))
  C = np.zeros((c.shape[0], 2 * n_modes))
  for r in range(n_modes):
    A[2 * r, 2 * r + 1] = 1.0
    A[2 * r + 1, 2 * r] = -omega[r] ** 2
    A[2 * r + 1, 2 * r + 1] = -2.0 * zeta[r] * omega[r]
    B[2 * r + 1, :] = b[:, r]
    C[:, 2 * r] = c[:, r]
    if v is not None:
      C[:, 2 * r + 1] = v[:, r]
  return A, B, C


def plant_state_space():
  """A, B, C, D of the modal realization (6 states)."""
  A, B, C = modal_realization(OMEGA, MODE_ZETA, B_RES, C_RES)
  return A, B, C, D.copy()


def controller(s, gains=CTRL_GAIN, zetas=CTRL_ZETA):
  """C_i(s) for every cell, as a vector."""
  return CTRL_SIGN * gains / (s ** 2 / OMEGA_C ** 2 + 2.0 * zetas * s / OMEGA_C + 1.0)


def plant_json():
  """The plant and bank as the JSON files store them."""
  A, B, C, Dm = plant_state_space()
  return {
      "modal": {
          "omega_rad_s": OMEGA.tolist(),
          "zeta": MODE_ZETA.tolist(),
          "b": B_RES.tolist(),
          "c": C_RES.tolist(),
          "D": D.tolist(),
      },
      "state_space": {"A": A.tolist(), "B": B.tolist(), "C": C.tolist(), "D": Dm.tolist()},
      "bank": {
          "omega_c_rad_s": OMEGA_C,
          "sign": CTRL_SIGN.tolist(),
          "gain": CTRL_GAIN.tolist(),
          "zeta": CTRL_ZETA.tolist(),
      },
  }


def complex_json(z):
  z = np.asarray(z)
  return {"re": z.real.tolist(), "im": z.imag.tolist()}
