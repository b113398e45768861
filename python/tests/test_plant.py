"""metabeam.Plant against an independent evaluation of its own state space."""

import json
import os

import numpy as np
import pytest

import metabeam

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
IDEAL = os.path.join(ROOT, "examples", "ideal_plant.json")


def _state_space(path):
    with open(path, encoding="utf-8") as f:
        j = json.load(f)
    A, B, C, D = (np.array(j[k], dtype=float) for k in "ABCD")
    return A, B, C, D, j["actuators"], j["sensors"]


def test_frequency_response_matches_the_state_space():
    plant = metabeam.Plant.load(IDEAL)
    A, B, C, D, act, sen = _state_space(IDEAL)
    f = np.array([5.0, 40.0, 120.0, 500.0, 1700.0])
    G = plant.frequency_response(f)
    assert G.shape == (f.size, plant.num_cells, plant.num_cells)
    assert G.dtype == np.complex128
    n = A.shape[0]
    for k, fk in enumerate(f):
        s = 2j * np.pi * fk
        full = C @ np.linalg.solve(s * np.eye(n) - A, B) + D
        ref = full[np.ix_(sen, act)]
        assert np.max(np.abs(G[k] - ref)) <= 1e-10 * np.max(np.abs(ref))


def test_bad_input_raises_value_error_with_the_message():
    plant = metabeam.Plant.load(IDEAL)
    with pytest.raises(ValueError, match="1-D array of frequencies"):
        plant.frequency_response(np.ones((2, 2)))
    with pytest.raises(ValueError, match="cannot open"):
        metabeam.Plant.load(os.path.join(ROOT, "no-such-plant.json"))


def test_computation_error_is_a_runtime_error():
    assert issubclass(metabeam.ComputationError, RuntimeError)


def test_a_plant_from_arrays_and_from_any_state_space_object():
    A, B, C, D, act, sen = _state_space(IDEAL)
    plant = metabeam.Plant(A, B, C, D, actuators=act, sensors=sen)
    loaded = metabeam.Plant.load(IDEAL)
    f = np.array([30.0, 300.0])
    np.testing.assert_array_equal(plant.frequency_response(f), loaded.frequency_response(f))

    class Sys:  # the attributes python-control's StateSpace has
        pass

    sys = Sys()
    sys.A, sys.B, sys.C, sys.D = A, B, C, D
    other = metabeam.Plant.from_statespace(sys, actuators=act, sensors=sen)
    np.testing.assert_array_equal(other.A, A)
    poles = other.poles()
    np.testing.assert_allclose(np.sort_complex(poles), np.sort_complex(np.linalg.eigvals(A)),
                               rtol=1e-9)
    with pytest.raises(ValueError):
        metabeam.Plant(A, B[:-1], C, D, actuators=act, sensors=sen)
