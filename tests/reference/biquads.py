#!/usr/bin/python3
"""Reference Tustin-with-prewarp biquads of the resonant low-pass and their filtered output.

C(s) = sigma g / (s^2/omega_c^2 + 2 zeta s/omega_c + 1) is mapped by s = K (z - 1)/(z + 1) with
K = omega_c / tan(omega_c T / 2), which scipy.signal.bilinear does when given fs = K/2 (its map is
s = 2 fs (z - 1)/(z + 1)). Writes biquads.json: for each case (f_c, zeta, sigma, g) at
f_s = 10 kHz the coefficients (b0 b1 b2 a1 a2, a0 = 1), H(e^{jwT}) at a few frequencies by
scipy.signal.freqz, and scipy.signal.lfilter's output for the test signal below.
"""

import json
import os

import numpy as np
import scipy
import scipy.signal

HERE = os.path.dirname(os.path.abspath(__file__))
FS_HZ = 10000.0
# (f_c Hz, zeta, sigma, g)
CASES = [(40.0, 0.1, -1.0, 1.0), (120.0, 0.05, 1.0, 0.5), (500.0, 0.1, -1.0, 2.5),
         (1500.0, 0.3, 1.0, 1.0), (4000.0, 0.7, -1.0, 0.2)]
NUM_SAMPLES = 400


def test_signal():
  """A unit step at n = 10, a 250 Hz sine, a 37-sample square wave and an impulse at n = 200."""
  n = np.arange(NUM_SAMPLES)
  x = (n >= 10).astype(float) + 0.5 * np.sin(2.0 * np.pi * 250.0 * n / FS_HZ)
  x += 0.25 * np.where((n // 37) % 2 == 0, 1.0, -1.0)
  x[200] += 3.0
  return x


def main():
  x = test_signal()
  f_eval_hz = [1.0, 100.0, 500.0, 2000.0, 4500.0]
  cases = []
  for fc, zeta, sign, gain in CASES:
    wc = 2.0 * np.pi * fc
    K = wc / np.tan(wc / (2.0 * FS_HZ))
    num = [sign * gain]
    den = [1.0 / wc ** 2, 2.0 * zeta / wc, 1.0]
    b, a = scipy.signal.bilinear(num, den, fs=K / 2.0)
    b, a = b / a[0], a / a[0]
    _, h = scipy.signal.freqz(b, a, worN=np.array(f_eval_hz), fs=FS_HZ)
    y = scipy.signal.lfilter(b, a, x)
    cases.append({"fc_hz": fc, "zeta": zeta, "sign": sign, "gain": gain,
                  "b": list(b), "a": list(a[1:]),
                  "response": {"re": h.real.tolist(), "im": h.imag.tolist()},
                  "output": y.tolist()})
  out = {"generator": f"tests/reference/biquads.py, numpy {np.__version__}, scipy {scipy.__version__}",
         "fs_hz": FS_HZ, "f_eval_hz": f_eval_hz, "input": [float(v) for v in x], "cases": cases}
  path = os.path.join(HERE, "biquads.json")
  with open(path, "w") as f:
    json.dump(out, f, separators=(",", ":"))
  print(f"wrote {path}: {len(cases)} prewarped Tustin biquads at {FS_HZ:g} Hz, "
        f"responses at {f_eval_hz} Hz, lfilter output of {NUM_SAMPLES} samples")


if __name__ == "__main__":
  main()
