"""metabeam: digitally controlled mechatronic metamaterials, from Python.

The compiled core (`metabeam._metabeam`) does the work; this package names it. Frequencies are
in Hz, responses are complex numpy arrays shaped (frequencies, outputs, inputs). Bad input
raises ValueError with the library's message; a computation that fails raises
metabeam.ComputationError (a RuntimeError).
"""

import json
import os
import tomllib
from dataclasses import dataclass

import numpy as np

from ._metabeam import (ClosedLoop, ComputationError, ControllerBank, Plant, Project,
                        ResonantBank, Twin, read_frf, write_frf)
from . import _metabeam as _core
from ._metabeam import (_DEFAULT_MAX_ORDER, _cells, _design, _identify, _simulate, _stability,
                        _sweep, _transmissibility)

# The C++ library's version (CMakeLists.txt), which the installed package's metadata repeats.
__version__ = _core.__version__


def _project_run(self, out=None, experiment=True):
    """Runs the whole study (what `metabeam run` does) and returns summary.json as a dict.

    out: a folder for the report (report.html, the CSV files, data.mat, ...), written as
    `metabeam run --out` writes it; None computes the summary without writing anything.
    experiment: False skips the sampled-data experiment (as `metabeam run --no-experiment`).
    Raises ValueError for a bad project or an unusable folder (e.g. one holding the project).
    """
    return json.loads(self._run("" if out is None else os.fspath(out), bool(experiment)))


def _project_from_dict(d, name="<dict>"):
    """A project from a dict shaped as the project file (tables as nested dicts), e.g.
    ``tomllib.load`` of a project file, edited. `name` stands for the file in messages and
    places relative paths (plant files, FRF files) like a file in the current folder.

    Raises ValueError naming the key and value (as the file's reader does) or a value that
    TOML cannot hold.
    """
    if not isinstance(d, dict):
        raise ValueError(f"Project.from_dict needs a dict; got {type(d).__name__}.")
    return Project._from_toml_of(d, str(name))


def _project_to_dict(self):
    """The project as a dict (every key, defaults included), for Project.from_dict."""
    return tomllib.loads(self.text())


Project.run = _project_run
Project.from_dict = staticmethod(_project_from_dict)
Project.to_dict = _project_to_dict


def _from_statespace(sys, *, actuators, sensors, **kwargs):
    """A plant from any object with A, B, C, D attributes (e.g. python-control's StateSpace).

    actuators, sensors: 0-based input and output indices, cell i = (actuators[i], sensors[i]).
    """
    return Plant(np.asarray(sys.A, dtype=float), np.asarray(sys.B, dtype=float),
                 np.asarray(sys.C, dtype=float), np.asarray(sys.D, dtype=float),
                 actuators=list(actuators), sensors=list(sensors), **kwargs)


def _from_frf(f_hz, H, *, outputs=None, inputs=None, model="none", unstable_poles=0,
              source="measured FRF"):
    """A plant from a measured loop response, as a project's [plant] frf gives one.

    f_hz: (F,) increasing frequencies in Hz; H: complex (F, n, n), sensors × actuators in cell
    order. model "none": the measured response itself (analysed on its own grid; stability by
    the generalized Nyquist criterion, assuming `unstable_poles` open-loop unstable poles);
    "fit": a state-space model fitted by vector fitting (automatic order, weights 1/|H_ij|,
    symmetric residues). G^qs is read on the measured low-frequency plateau.
    Raises ValueError for a loop that is not square, values that are not finite, a grid that
    does not increase, or no plateau; the message names `source`.
    """
    return Plant._from_frf(f_hz, H, [] if outputs is None else list(outputs),
                           [] if inputs is None else list(inputs), str(model), unstable_poles,
                           str(source))


def _plant_repr(self):
    if self.has_state_space:
        return f"<metabeam.Plant: {self.num_cells} cells, {self.A.shape[0]} states>"
    f = self.f_hz
    return (f"<metabeam.Plant: measured, {self.num_cells} cells, {f.size} points "
            f"({f[0]:.4g}–{f[-1]:.4g} Hz), from {self.source}>")


def _bank_repr(self):
    return (f"<metabeam.ControllerBank: {self.num_cells} cells, gains {np.round(self.gains, 6)}, "
            f"ζ {np.round(self.zetas, 6)}, f_c {np.round(self.fcs_hz, 6)} Hz>")


Plant.__repr__ = _plant_repr
ControllerBank.__repr__ = _bank_repr
Project.__repr__ = lambda self: f"<metabeam.Project {self.path!r}>"
ClosedLoop.__repr__ = lambda self: (f"<metabeam.ClosedLoop: {self.num_cells} cells, "
                                    f"{self.f_hz.size} frequencies, excitation at cell {self.cell}>")
Plant.from_statespace = staticmethod(_from_statespace)
Plant.from_frf = staticmethod(_from_frf)


@dataclass(frozen=True)
class Transmissibility:
    """The sensors' ratios x_k/x_cell on a grid, without (`open`) and with (`closed`) control.

    f_hz: (F,) Hz; open, closed: complex (F, n), column k-1 = sensor k (column cell-1 is 1);
    cell: the excited cell (1-based); ratio: the sensor k of x_k/x_cell that db() shows by
    default (1-based; the last cell unless asked).
    """

    f_hz: np.ndarray
    cell: int
    open: np.ndarray
    closed: np.ndarray
    ratio: int

    def db(self, k=None):
        """20 log10 |x_k/x_cell| with control, in dB, shape (F,); k 1-based (default: ratio)."""
        return 20.0 * np.log10(np.abs(self.closed[:, self._column(k)]))

    def open_db(self, k=None):
        """20 log10 |x_k/x_cell| without control, in dB, shape (F,)."""
        return 20.0 * np.log10(np.abs(self.open[:, self._column(k)]))

    def _column(self, k):
        k = self.ratio if k is None else int(k)
        if not 1 <= k <= self.closed.shape[1]:
            raise ValueError(f"k must be a cell in 1…{self.closed.shape[1]}; got {k}.")
        return k - 1


def _ratio_of(ratio, n):
    if ratio is None:
        return n
    if isinstance(ratio, bool) or not hasattr(ratio, "__index__") or not 1 <= int(ratio) <= n:
        raise ValueError(f"ratio must be a cell in 1…{n}; got {ratio!r}.")
    return int(ratio)


def transmissibility(plant, bank, f_hz=None, cell=1, ratio=None, method="auto",
                     check_stability=True):
    """The sensors' ratios x_k/x_cell with the excitation at actuator `cell` (1-based), open
    and closed loop: what `metabeam transmissibility` computes.

    plant: metabeam.Plant (a model, or a measured plant on its own grid);
    bank: metabeam.ResonantBank (resolved for the plant) or a ControllerBank;
    f_hz: 1-D array of frequencies in Hz (float64; default only for a measured plant: its grid);
    ratio: the sensor k that Transmissibility.db() shows (default: the last cell, x_n/x_cell);
    method: "auto" (= "full"), "full" (LU solve per frequency, the reference) or "block"
    (block elimination, the paper's form);
    check_stability: True (default) refuses an unstable loop, as the command does, since it
    has no steady-state response; False returns the formal ratio regardless.

    Returns a Transmissibility with complex arrays shaped (len(f_hz), n).
    Raises ValueError for bad input (the message names the argument and value),
    ComputationError for an unstable loop (with check_stability) or a singular closed loop.
    For many settings on one grid, ClosedLoop is much faster.
    """
    f, open_, closed = _transmissibility(plant, bank, f_hz, cell, str(method),
                                         bool(check_stability))
    return Transmissibility(f, int(cell), open_, closed, _ratio_of(ratio, closed.shape[1]))


def _closed_loop_evaluate(self, bank, ratio=None):
    """The closed loop of `bank` on the kept grid, a Transmissibility (no stability check).

    The route follows the bank: identical controllers by the cached eigen-structure, per-cell
    gains with one ζ and f_c by the eigen-structure of their direction (built on its 64th use),
    per-cell laws by a vectorized elimination; all agree with the full solve to 1e-11 of each
    frequency's largest ratio.
    """
    closed = self._evaluate(bank)
    return Transmissibility(self.f_hz, self.cell, self.open, closed,
                            _ratio_of(ratio, closed.shape[1]))


ClosedLoop.evaluate = _closed_loop_evaluate


def stability(plant, bank):
    """The closed loop's verdict, poles and gain limit: what `metabeam stability` computes.

    Returns a dict: stable (bool); poles (complex array, rad/s; empty for a measured plant,
    judged by the Nyquist criterion); message (str); gain_limit (dict: scale, the multiplier
    of the given gains at the limit; gains, per cell, V/V; status: "found", "unbounded", ...);
    summary (what `metabeam stability --json` writes).
    Raises ValueError for a bank that does not fit the plant.
    """
    out = _stability(plant, bank)
    out["summary"] = json.loads(out.pop("json"))
    return out


def identify(measured, H=None, *, outputs=None, inputs=None, order="auto", max_order=None,
             weight="uniform", symmetric=False, fit_d=True, reduce=False):
    """A plant fitted to measured FRFs by vector fitting: what `metabeam identify` computes.

    measured: a path (UFF58 .uff/.unv, MAT, CSV) or the frequencies f_hz (F,) in Hz with H, a
    complex array (F, p, m); outputs, inputs: the channels to fit (by name, in cell order;
    default: all); order: the number of poles or "auto" (up to max_order); weight: "uniform"
    or "inverse_magnitude"; symmetric: reciprocal residues; fit_d: a constant term D;
    reduce: drop residue components that move no entry by more than 5 % of the fit error.

    Returns a dict: plant (metabeam.Plant), report (what `identify --json` writes), poles_in_band
    [(f_hz, zeta)], quasi_static (the declared G^qs's note, or None), notes, seconds.
    Raises ValueError for options that do not fit the data or an unreadable file.
    """
    if isinstance(order, str) and order == "auto":
        n_poles = 0
    elif isinstance(order, bool) or not hasattr(order, "__index__") or int(order) < 1:
        raise ValueError(f"order must be a positive integer or \"auto\"; got {order!r}.")
    else:
        n_poles = order
    if H is None:  # a file
        path, f_hz = os.fspath(measured), None
    else:  # arrays
        path, f_hz = None, measured
    out = _identify(path, f_hz, H, [] if outputs is None else list(outputs),
                    [] if inputs is None else list(inputs), n_poles,
                    _DEFAULT_MAX_ORDER if max_order is None else max_order, str(weight),
                    bool(symmetric), bool(fit_d), bool(reduce))
    out["report"] = json.loads(out["report"])
    return out


__all__ = [
    "ClosedLoop",
    "ComputationError",
    "ControllerBank",
    "Plant",
    "Project",
    "ResonantBank",
    "Transmissibility",
    "Twin",
    "cells",
    "design",
    "identify",
    "simulate",
    "sweep",
    "read_frf",
    "write_frf",
    "stability",
    "transmissibility",
]


def design(project, targets_hz=None, band_hz=None):
    """The design at each target (what `metabeam design --json` gives), a list of dicts.

    targets_hz: sequence of f_c in Hz (default: the project's [analysis] targets_hz);
    band_hz: (lo, hi) objective band in Hz for every target (default: [analysis] band × f_c).
    Each dict has fc_hz, zeta, gain (V/V), objective_mean_db, spillover_db and the rest of the
    command's JSON. Raises ValueError for a bad project or target, ComputationError if the
    plant cannot be built.
    """
    targets = [] if targets_hz is None else [float(f) for f in targets_hz]
    if targets_hz is not None and not targets:
        raise ValueError("targets_hz must hold at least one frequency (None: the project's).")
    band = None if band_hz is None else (float(band_hz[0]), float(band_hz[1]))
    return json.loads(_design(project, targets, band))


def sweep(project, gains, zetas, fcs_hz=None):
    """Every (gain, ζ, f_c) point with its stability and metrics, as a dict of numpy arrays.

    Points run gain fastest, then ζ, then f_c (default f_c: the project's targets). Keys: gain,
    zeta, fc_hz, gain_limit, margin, stable, depth_db, mean_db, spillover_db (NaN where
    unstable or without a band), and seconds (the sweep's wall time); every array has one
    entry per point (len(gains) × len(zetas) × len(fcs_hz)). Raises ValueError for a bad
    project or values (e.g. ζ <= 0), ComputationError if the plant cannot be built.
    """
    fcs = [] if fcs_hz is None else [float(f) for f in fcs_hz]
    return _sweep(project, [float(g) for g in gains], [float(z) for z in zetas], fcs)


def cells(project, fc_hz, metric="ratio"):
    """Each cell's importance at f_c (what `metabeam cells --json` gives), ranked by `metric`
    (ratio, response, tip or rms), as a dict. Raises ValueError for a bad project, f_c or
    metric."""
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
