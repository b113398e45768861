#!/usr/bin/python3
"""Reference Welch H1 estimates and coherences by scipy.signal.csd and scipy.signal.welch.

The record: a reference d (seeded Gaussian noise plus two sines) and two outputs, y1 = a
lightly damped resonance of d (scipy.signal.lfilter) plus seeded noise, and y2 = a delayed,
scaled d plus a constant offset and seeded noise. The samples are rounded to 1e-6 before any
estimate, so the file's decimals are exactly the record estimated here.

For each case (segment length L, window) with 50 % overlap and no detrending (metabeam removes
nothing from the records) the one-sided densities are
  S_dd = welch(d), S_yy = welch(y), S_dy = csd(d, y) (scipy conjugates its first argument),
  H1 = S_dy / S_dd, coherence = |S_dy|^2 / (S_dd S_yy).
Writes welch_signals.csv (columns d, y1, y2) and welch.json (f_hz, S_dd, and per output S_yy,
H1, coherence).
"""

import json
import os

import numpy as np
import scipy
import scipy.signal

HERE = os.path.dirname(os.path.abspath(__file__))
FS_HZ = 10000.0
NUM_SAMPLES = 3000
CASES = [(256, "hann"), (200, "hann"), (256, "boxcar")]


def record():
  rng = np.random.default_rng(20261216)
  n = np.arange(NUM_SAMPLES)
  t = n / FS_HZ
  d = rng.standard_normal(NUM_SAMPLES) + 0.8 * np.sin(2 * np.pi * 625.0 * t) \
      + 0.3 * np.cos(2 * np.pi * 1830.0 * t)
  # A resonance at 900 Hz, zeta = 0.05, by the bilinear map (any filter will do here).
  w0, z0 = 2 * np.pi * 900.0, 0.05
  b, a = scipy.signal.bilinear([w0 ** 2], [1.0, 2 * z0 * w0, w0 ** 2], fs=FS_HZ)
  y1 = scipy.signal.lfilter(b, a, d) + 0.2 * rng.standard_normal(NUM_SAMPLES)
  y2 = -0.7 * np.concatenate([np.zeros(3), d[:-3]]) + 0.05 + 0.1 * rng.standard_normal(NUM_SAMPLES)
  return np.round(d, 6), np.round(y1, 6), np.round(y2, 6)


def main():
  d, y1, y2 = record()
  csv_path = os.path.join(HERE, "welch_signals.csv")
  with open(csv_path, "w") as f:
    f.write("d,y1,y2\n")
    for row in zip(d, y1, y2):
      f.write(",".join(f"{v:.6f}" for v in row) + "\n")

  cases = []
  for L, window in CASES:
    kw = dict(fs=FS_HZ, window=window, nperseg=L, noverlap=L // 2, detrend=False,
              return_onesided=True, scaling="density")
    f, s_dd = scipy.signal.welch(d, **kw)
    outputs = []
    for y in (y1, y2):
      _, s_yy = scipy.signal.welch(y, **kw)
      _, s_dy = scipy.signal.csd(d, y, **kw)
      outputs.append({"S_yy": s_yy.tolist(), "H": {"re": (s_dy / s_dd).real.tolist(),
                                                    "im": (s_dy / s_dd).imag.tolist()},
                      "coherence": (np.abs(s_dy) ** 2 / (s_dd * s_yy)).tolist()})
    cases.append({"segment_length": L, "overlap": 0.5,
                  "window": "hann" if window == "hann" else "rectangular",
                  "segments": 1 + (NUM_SAMPLES - L) // (L - L // 2),
                  "f_hz": f.tolist(), "S_dd": s_dd.tolist(), "outputs": outputs})
  out = {"generator": f"tests/reference/welch.py, numpy {np.__version__}, scipy {scipy.__version__}",
         "fs_hz": FS_HZ, "signals": "welch_signals.csv", "cases": cases}
  path = os.path.join(HERE, "welch.json")
  with open(path, "w") as f:
    json.dump(out, f, separators=(",", ":"))
  print(f"wrote {csv_path}: {NUM_SAMPLES} samples of d, y1, y2 at {FS_HZ:g} Hz")
  print(f"wrote {path}: S_dd, S_yy, H1 and coherence for (L, window) = {CASES}, 50 % overlap")


if __name__ == "__main__":
  main()
