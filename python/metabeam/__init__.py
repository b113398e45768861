"""metabeam: digitally controlled mechatronic metamaterials, from Python.

The compiled core (`metabeam._metabeam`) does the work; this package names it. Frequencies are
in Hz, responses are complex numpy arrays shaped (frequencies, outputs, inputs). Bad input
raises ValueError with the library's message; a computation that fails raises
metabeam.ComputationError (a RuntimeError).
"""

import json
from dataclasses import dataclass
from importlib.metadata import PackageNotFoundError, version as _version

import numpy as np

from ._metabeam import (ComputationError, ControllerBank, Plant, Project, ResonantBank, Twin,
                        read_frf, write_frf)
from ._metabeam import _cells, _design, _simulate, _stability, _sweep, _transmissibility


def _project_run(self, out=None, experiment=True):
    """Runs the whole study (what `metabeam run` does) and returns summary.json as a dict.

    out: a folder for the report (report.html, the CSV files, data.mat, ...), written as
    `metabeam run --out` writes it; None computes the summary without writing anything.
    """
    return json.loads(self._run("" if out is None else str(out), bool(experiment)))


Project.run = _project_run


def _from_statespace(sys, *, actuators, sensors, **kwargs):
    """A plant from any object with A, B, C, D attributes (e.g. python-control's StateSpace)."""
    return Plant(np.asarray(sys.A, dtype=float), np.asarray(sys.B, dtype=float),
                 np.asarray(sys.C, dtype=float), np.asarray(sys.D, dtype=float),
                 actuators=list(actuators), sensors=list(sensors), **kwargs)


Plant.from_statespace = staticmethod(_from_statespace)

try:
    __version__ = _version("metabeam")
except PackageNotFoundError:  # imported from a build tree, not installed
    __version__ = "build tree"

__all__ = [
    "ComputationError",
    "ControllerBank",
    "Plant",
    "Project",
    "ResonantBank",
    "Transmissibility",
    "Twin",
    "cells",
    "design",
    "simulate",
    "sweep",
    "read_frf",
    "write_frf",
    "stability",
    "transmissibility",
]


@dataclass(frozen=True)
class Transmissibility:
    """x_k/x_cell without (`open`) and with (`closed`) control, complex arrays (F, n)."""

    f_hz: np.ndarray
    cell: int
    open: np.ndarray
    closed: np.ndarray

    def db(self, k=None):
        """20 log10 |x_k/x_cell| (closed loop) of sensor k (1-based; default the last), in dB."""
        column = self.closed.shape[1] - 1 if k is None else k - 1
        return 20.0 * np.log10(np.abs(self.closed[:, column]))


def transmissibility(plant, bank, f_hz, cell=1):
    """The sensors' ratios x_k/x_cell with the excitation at actuator `cell` (1-based).

    plant: metabeam.Plant; bank: metabeam.ResonantBank or ControllerBank; f_hz: 1-D array (Hz).
    Returns a Transmissibility with complex arrays shaped (len(f_hz), n).
    Raises ValueError for bad input, ComputationError if the closed loop is singular on the grid.
    """
    f = np.ascontiguousarray(f_hz, dtype=float)
    open_, closed = _transmissibility(plant, bank, f, int(cell))
    return Transmissibility(f, int(cell), open_, closed)


def stability(plant, bank):
    """The closed loop's verdict, poles and gain limit, as a dict.

    Keys: stable (bool), poles (complex array), message (str), gain_limit (dict: scale, the
    multiplier of the given gains at the limit; gains, per cell; status).
    """
    return _stability(plant, bank)



def design(project, targets_hz=None, band_hz=None):
    """The design at each target (what `metabeam design --json` gives), a list of dicts.

    targets_hz: sequence of f_c in Hz (default: the project's [analysis] targets_hz);
    band_hz: (lo, hi) objective band in Hz for every target (default: [analysis] band × f_c).
    """
    targets = [] if targets_hz is None else [float(f) for f in targets_hz]
    band = None if band_hz is None else (float(band_hz[0]), float(band_hz[1]))
    return json.loads(_design(project, targets, band))


def sweep(project, gains, zetas, fcs_hz=None):
    """Every (gain, ζ, f_c) point with its stability and metrics, as a dict of numpy arrays.

    Points run gain fastest, then ζ, then f_c (default f_c: the project's targets). Keys: gain,
    zeta, fc_hz, gain_limit, margin, stable, depth_db, mean_db, spillover_db (NaN where
    unstable or without a band), and seconds (the sweep's wall time).
    """
    fcs = [] if fcs_hz is None else [float(f) for f in fcs_hz]
    return _sweep(project, [float(g) for g in gains], [float(z) for z in zetas], fcs)


def cells(project, fc_hz, metric="ratio"):
    """Each cell's importance at f_c (what `metabeam cells --json` gives), ranked by `metric`
    (ratio, response, tip or rms)."""
    return json.loads(_cells(project, float(fc_hz), str(metric)))


def simulate(project, duration_s=None, amplitude=None, excitation=None, time_series=False):
    """The sampled-data experiment (what `metabeam simulate` runs), as a dict.

    excitation: a kind as in [excitation] (e.g. "log_chirp", "base_chirp"); amplitude in V at an
    actuator, m/s² at the base. Keys: summary (what `simulate --json` writes); where the digital
    loop is stable also f_hz and the estimated, digital and continuous x_k/x_e (F, n) with their
    coherence, tip_* with the base excited, and with time_series fs_hz, injected (K,), sensors
    and commands (K, n).
    """
    out = _simulate(project, None if duration_s is None else float(duration_s),
                    None if amplitude is None else float(amplitude), excitation,
                    bool(time_series))
    out["summary"] = json.loads(out["summary"])
    return out
