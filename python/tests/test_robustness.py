"""Shapes and dtypes refused with a clear message; no memory growth over many calls."""

import os

import numpy as np
import pytest

import metabeam

IDEAL = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "ideal_plant.json")


def _rss_kib():
    with open("/proc/self/status", encoding="ascii") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def test_wrong_shapes_and_values_are_refused():
    plant = metabeam.Plant.load(IDEAL)
    bank = metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=500.0)
    with pytest.raises(ValueError, match="1-D array"):
        metabeam.transmissibility(plant, bank, np.ones((3, 2)))
    with pytest.raises((ValueError, TypeError)):
        metabeam.transmissibility(plant, bank, np.array(["a", "b"]))
    with pytest.raises(ValueError):
        metabeam.transmissibility(plant, bank, np.array([100.0, np.nan]))
    with pytest.raises(ValueError, match="bank must be"):
        metabeam.transmissibility(plant, "a bank", np.array([100.0]))


def test_ten_thousand_calls_keep_the_memory_flat():
    plant = metabeam.Plant.load(IDEAL)
    bank = metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=500.0)
    f = np.geomspace(10.0, 2000.0, 64)
    loop = metabeam.ClosedLoop(plant, f)

    def calls(count):
        for _ in range(count):
            metabeam.transmissibility(plant, bank, f, check_stability=False)
            loop.evaluate(bank)
        # The checked route (verdict and gain limit per call, ~10 ms each) a twentieth as often.
        for _ in range(count // 20):
            metabeam.transmissibility(plant, bank, f)

    calls(500)  # warm up allocators and caches
    before = _rss_kib()
    calls(10_000)
    for _ in range(10_000):
        try:
            metabeam.transmissibility(plant, bank, f, cell=99)
        except ValueError:
            pass
    after = _rss_kib()
    assert after <= 1.05 * before, f"RSS {before} KiB → {after} KiB"


def test_every_public_name_is_documented():
    for name in metabeam.__all__:
        doc = getattr(metabeam, name).__doc__
        assert doc and len(doc.strip()) > 20, name
    doc = metabeam.transmissibility.__doc__
    for word in ("Hz", "(len(f_hz), n)", "ValueError", "ComputationError"):
        assert word in doc, word


def test_large_arrays_come_without_a_copy():
    plant = metabeam.Plant.load(IDEAL)
    f = np.geomspace(10.0, 2000.0, 500)
    G = plant.frequency_response(f)
    # A view of the library's own response (each frequency's block column-major), not a copy.
    assert not G.flags.owndata and G.strides == (49 * 16, 16, 7 * 16)
    np.testing.assert_array_equal(G[123], plant.frequency_response(f[123:124])[0])
    t = metabeam.transmissibility(plant, metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=500.0),
                                  f, check_stability=False)
    assert not t.closed.flags.owndata and t.closed.flags.f_contiguous
    assert repr(plant) == "<metabeam.Plant: 7 cells, 40 states>"
