#!/usr/bin/env python3
"""Reads a report's data.mat with scipy (an independent MAT reader) and prints, one per line,
each variable's name and shape, then a few values the C++ test compares with the study:
G_open(2, 3, 5) (1-based, MATLAB order), f_hz(end) and mode_hz(1)."""
import sys

import scipy.io

m = scipy.io.loadmat(sys.argv[1])
for name in sorted(k for k in m if not k.startswith("__")):
    print(name, " ".join(str(d) for d in m[name].shape))
g = m["G_open"][1, 2, 4]
print("G_open_2_3_5 %.17g %.17g" % (g.real, g.imag))
print("f_hz_end %.17g" % m["f_hz"][-1, 0])
print("mode_hz_1 %.17g" % m["mode_hz"][0, 0])
