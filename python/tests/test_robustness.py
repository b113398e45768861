"""Shapes and dtypes refused with a clear message; no memory growth over many calls."""

import os

import numpy as np
import pytest

import metabeam

IDEAL = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "ideal_plant.json")
SEED = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "seed.toml")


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


def test_hostile_input_is_refused_with_a_value_error():
    plant = metabeam.Plant.load(IDEAL)
    bank = metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=500.0)
    f = np.geomspace(10.0, 2000.0, 20)
    bad = [
        # complex where real values belong would lose the imaginary part
        (lambda: plant.frequency_response(f + 1j), "complex values"),
        (lambda: metabeam.Plant(plant.A + 1j, plant.B, plant.C, plant.D,
                                actuators=plant.actuators, sensors=plant.sensors), "complex"),
        (lambda: plant.frequency_response(np.array([])), "at least one frequency"),
        (lambda: plant.frequency_response(np.array([-1.0])), r"f_hz\[0\] must be .*>= 0 Hz"),
        (lambda: plant.frequency_response(np.array([100.0, np.inf])), r"f_hz\[1\]"),
        (lambda: metabeam.transmissibility(plant, bank, f, cell=2**40), "cell must be an integer"),
        (lambda: metabeam.transmissibility(plant, bank, f, cell=1.5), "cell must be an integer"),
        (lambda: metabeam.transmissibility(plant, bank, f, cell=True), "cell must be an integer"),
        (lambda: metabeam.Plant(plant.A, plant.B, plant.C, plant.D, actuators=[2**40],
                                sensors=[0]), r"actuators\[0\]"),
        (lambda: metabeam.Plant.from_frf(f, np.ones((20, 1, 1)), unstable_poles=2**40),
         "unstable_poles"),
        (lambda: metabeam.identify(f, np.ones((20, 1, 1)), order=2**40), "order"),
        (lambda: metabeam.write_frf("x.uff", f, np.zeros((20, 0, 1))), "outputs and inputs"),
        (lambda: metabeam.Project.from_dict({"controller": {"zeta": 2**70}}), "64 bits"),
        (lambda: metabeam.design(metabeam.Project.load(SEED), targets_hz=[]), "targets_hz"),
        (lambda: metabeam.sweep(metabeam.Project.load(SEED), np.linspace(1, 2, 100_000),
                                np.linspace(0.1, 0.2, 100_000)), "more than the budget"),
    ]
    for call, message in bad:
        with pytest.raises(ValueError, match=message):
            call()
    # A value that contains itself, or nests deeper than any project, ends with an error.
    x = []
    x.append(x)
    with pytest.raises(ValueError, match="nested deeper"):
        metabeam.Project.from_dict({"controller": {"zeta": x}})
    d = {}
    d["a"] = d
    with pytest.raises(ValueError, match="nested deeper"):
        metabeam.Project.from_dict(d)


def test_numpy_scalars_paths_and_per_cell_values_are_taken_as_given():
    import pathlib
    b = metabeam.ResonantBank(gain=np.float32(4.0), zeta=np.float64(0.1), fc_hz=np.int64(500))
    assert (b.gain, b.zeta, b.fc_hz, b.sign) == (4.0, 0.1, 500.0, "auto")
    per = metabeam.ResonantBank(zeta=[0.3] * 7, fc_hz=np.full(7, 100.0))
    assert per.zeta == [0.3] * 7 and per.fc_hz == [100.0] * 7 and per.gain is None
    plant = metabeam.Plant.load(pathlib.Path(IDEAL))
    assert plant.num_cells == 7
    project = metabeam.Project.from_dict({"plant": {"file": np.str_(IDEAL)},
                                          "controller": {"zeta": np.float64(0.2),
                                                         "fc_hz": np.array(400.0)}})
    assert project.to_dict()["controller"]["zeta"] == 0.2
    assert project.to_dict()["controller"]["fc_hz"] == 400.0
    with pytest.raises(TypeError):
        metabeam.Project.load(SEED).bank(plant=5)


def test_a_bank_of_explicit_values_has_its_own_response():
    f = np.geomspace(10.0, 2000.0, 50)
    b = metabeam.ResonantBank(gain=[1.0, 2.0], zeta=0.1, fc_hz=500.0, sign=-1.0)
    c = b.frequency_response(f)
    w, wc = 2 * np.pi * f, 2 * np.pi * 500.0
    law = wc**2 / (wc**2 - w**2 + 2j * 0.1 * wc * w)  # C(jω) = σ g ω_c²/(…), the closed form
    np.testing.assert_allclose(c, -np.outer(law, [1.0, 2.0]), rtol=1e-14)
    plant = metabeam.Plant.load(IDEAL)
    auto = metabeam.ResonantBank(zeta=0.1, fc_hz=500.0)
    np.testing.assert_array_equal(auto.frequency_response(f, plant),
                                  auto.for_plant(plant).frequency_response(f))
    with pytest.raises(ValueError, match="give gain="):
        auto.frequency_response(f)
    with pytest.raises(ValueError, match="same length"):
        metabeam.ResonantBank(gain=[1.0, 2.0], zeta=[0.1] * 3, sign=1.0).frequency_response(f)


def test_the_full_response_holds_every_channel():
    plant = metabeam.Plant.load(IDEAL)
    f = np.geomspace(10.0, 2000.0, 30)
    full = plant.frequency_response(f, full=True)
    assert full.shape == (30, len(plant.outputs), len(plant.inputs))
    loop = plant.frequency_response(f)
    picked = full[:, plant.sensors, :][:, :, plant.actuators]
    np.testing.assert_allclose(picked, loop, rtol=1e-12, atol=0)
