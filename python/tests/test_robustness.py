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
    for _ in range(500):  # warm up allocators and caches
        metabeam.transmissibility(plant, bank, f)
    before = _rss_kib()
    for _ in range(10_000):
        metabeam.transmissibility(plant, bank, f)
        try:
            metabeam.transmissibility(plant, bank, f, cell=99)
        except ValueError:
            pass
    after = _rss_kib()
    assert after <= 1.05 * before, f"RSS {before} KiB → {after} KiB"
