#!/usr/bin/env python3
"""Writes realschur_stall_130.eig: the eigenvalues of realschur_stall_130.txt by LAPACK's dgeev
(scipy.linalg.eigvals), one "real imag" per line, sorted by real part then imaginary part.

Run from this folder with Debian's python3-scipy: /usr/bin/python3 make_reference.py
"""
import numpy as np
import scipy.linalg

with open("realschur_stall_130.txt") as f:
    lines = [l for l in f if not l.startswith("#")]
n, nnz = map(int, lines[0].split())
A = np.zeros((n, n))
for line in lines[1 : 1 + nnz]:
    i, j, v = line.split()
    A[int(i), int(j)] = float(v)
w = scipy.linalg.eigvals(A)
w = sorted(w, key=lambda z: (z.real, z.imag))
with open("realschur_stall_130.eig", "w") as f:
    f.write("# eigenvalues of realschur_stall_130.txt by scipy.linalg.eigvals (LAPACK dgeev)\n")
    for z in w:
        f.write("%r %r\n" % (float(z.real), float(z.imag)))
