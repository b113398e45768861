"""metabeam: digitally controlled mechatronic metamaterials, from Python.

The compiled core (`metabeam._metabeam`) does the work; this package names it. Frequencies are
in Hz, responses are complex numpy arrays shaped (frequencies, outputs, inputs). Bad input
raises ValueError with the library's message; a computation that fails raises
metabeam.ComputationError (a RuntimeError).
"""

from ._metabeam import ComputationError, Plant

__all__ = ["ComputationError", "Plant"]
