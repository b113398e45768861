"""Measured plants (Plant.from_frf), identify, Project.from_dict/to_dict, ClosedLoop and the
transmissibility's options, against the command line and the library's reference routes."""

import json
import os
import subprocess
import tempfile
import tomllib

import numpy as np
import pytest

import metabeam

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SEED = os.path.join(ROOT, "examples", "seed.toml")
RIG = os.path.join(ROOT, "examples", "rig.toml")
RIG_FRF = os.path.join(ROOT, "examples", "rig", "open_loop.uff")
IDEAL = os.path.join(ROOT, "examples", "ideal_plant.json")
NOISELESS = os.path.join(ROOT, "tests", "data", "identify", "rig_noiseless.uff")
CLI = os.environ.get("METABEAM_CLI", os.path.join(ROOT, "build", "release", "metabeam"))
needs_cli = pytest.mark.skipif(not os.path.exists(CLI), reason="the metabeam command is not built")


def _cli_json(args):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "out.json")
        subprocess.run([CLI, *args, "--json", out], capture_output=True, text=True, check=True)
        with open(out, encoding="utf-8") as f:
            return json.load(f)


def test_a_measured_plant_from_arrays_is_the_projects():
    project_plant = metabeam.Project.load(RIG).plant()
    assert not project_plant.has_state_space
    data = metabeam.read_frf(RIG_FRF)
    plant = metabeam.Plant.from_frf(data["f_hz"], data["H"], source=RIG_FRF)
    assert not plant.has_state_space and plant.num_cells == 7
    np.testing.assert_array_equal(plant.f_hz, project_plant.f_hz)
    np.testing.assert_array_equal(plant.frequency_response(), project_plant.frequency_response())
    np.testing.assert_array_equal(plant.qs_loop_gain, project_plant.qs_loop_gain)
    with pytest.raises(ValueError, match="needs a model|model"):
        plant.poles()
    with pytest.raises(ValueError, match="grid"):
        plant.frequency_response(np.array([100.0, 200.0]))
    with pytest.raises(ValueError, match="one sensor per actuator"):
        metabeam.Plant.from_frf(data["f_hz"], data["H"][:, :3, :], source="three.uff")
    with pytest.raises(ValueError, match="model must be"):
        metabeam.Plant.from_frf(data["f_hz"], data["H"], model="spline")
    with pytest.raises(ValueError, match="H must be a complex array"):
        metabeam.Plant.from_frf(data["f_hz"][:-1], data["H"])


@needs_cli
def test_a_measured_plants_stability_equals_the_command_lines():
    plant = metabeam.Plant.from_frf(*(lambda d: (d["f_hz"], d["H"]))(metabeam.read_frf(RIG_FRF)),
                                    source=RIG_FRF)
    bank = metabeam.ResonantBank(gain=2.0, zeta=0.1, fc_hz=300.0)
    s = metabeam.stability(plant, bank)
    cli = _cli_json(["stability", "--frf", RIG_FRF, "--gain", "2", "--zeta", "0.1",
                     "--fc-hz", "300"])
    assert s["summary"] == cli
    assert s["summary"]["method"] == "nyquist" and s["poles"].size == 0
    assert s["stable"] == cli["stable"]
    # On its own grid the measured curve is the command line's.
    t = metabeam.transmissibility(plant, bank)
    assert t.f_hz.shape == plant.f_hz.shape and t.closed.shape == (plant.f_hz.size, 7)


def test_the_fitted_measured_plant_follows_the_data():
    data = metabeam.read_frf(NOISELESS)
    fitted = metabeam.Plant.from_frf(data["f_hz"], data["H"], model="fit")
    assert fitted.has_state_space
    G = fitted.frequency_response(data["f_hz"])
    err = np.linalg.norm(G - data["H"], axis=0) / np.linalg.norm(data["H"], axis=0)
    assert err.max() < 1e-3  # noiseless data: the fit is near exact


@needs_cli
def test_identify_equals_the_command_line():
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "plant.json")
        report = os.path.join(d, "fit.json")
        subprocess.run([CLI, "identify", NOISELESS, "--order", "24", "--out", out,
                        "--json", report], capture_output=True, text=True, check=True)
        cli_plant = metabeam.Plant.load(out)
        with open(report, encoding="utf-8") as f:
            cli_report = json.load(f)
    r = metabeam.identify(NOISELESS, order=24)
    # The same fit: the same code path on the same data, to the last bit the file keeps.
    assert r["report"] == cli_report
    np.testing.assert_array_equal(r["plant"].A, cli_plant.A)
    np.testing.assert_array_equal(r["plant"].C, cli_plant.C)
    assert all(f > 0 and 0 < z < 1 for f, z in r["poles_in_band"])
    # From arrays, the same fit again.
    data = metabeam.read_frf(NOISELESS)
    again = metabeam.identify(data["f_hz"], data["H"], order=24)
    assert again["report"]["worst_rms_rel_error"] == r["report"]["worst_rms_rel_error"]
    with pytest.raises(ValueError, match="order must be"):
        metabeam.identify(NOISELESS, order=2.5)
    with pytest.raises(ValueError, match="weight"):
        metabeam.identify(NOISELESS, weight="user")


def test_a_project_from_a_dict_is_the_file():
    with open(SEED, "rb") as f:
        d = tomllib.load(f)
    from_file = metabeam.Project.load(SEED)
    from_dict = metabeam.Project.from_dict(d, name=SEED)
    assert from_dict.text() == from_file.text()
    # Every key written back parses to the same project.
    assert metabeam.Project.from_dict(from_file.to_dict(), name=SEED).text() == from_file.text()
    d["controller"]["zeta"] = 0.2
    edited = metabeam.Project.from_dict(d, name=SEED)
    assert edited.to_dict()["controller"]["zeta"] == 0.2
    d["controller"]["zeta"] = -1.0
    with pytest.raises(ValueError) as bad:
        metabeam.Project.from_dict(d, name="edited.toml")
    # The key and value, without a line number of a text the caller never saw.
    assert str(bad.value) == "edited.toml: controller.zeta must be > 0; got -1."
    with pytest.raises(ValueError, match="beam.length_m"):
        metabeam.Project.from_dict({"beam": {"length_m": 1.0}})
    with pytest.raises(ValueError, match=r"controller\.zeta: a project value"):
        metabeam.Project.from_dict({"controller": {"zeta": None}})
    with pytest.raises(ValueError, match="needs a dict"):
        metabeam.Project.from_dict([("beam", {})])


def test_the_projects_bank_is_the_commands():
    project = metabeam.Project.load(SEED)
    plant = project.plant()
    bank = project.bank(plant)
    assert bank.num_cells == 7
    # The seed's cells are alike: one gain fraction of nearly equal limits, equal to 1e-12.
    np.testing.assert_allclose(bank.gains, bank.gains[0], rtol=1e-12)
    np.testing.assert_array_equal(bank.gains, project.bank().gains)
    spec = project.to_dict()["controller"]
    np.testing.assert_allclose(bank.fcs_hz, spec["fc_hz"], rtol=1e-15)
    np.testing.assert_array_equal(bank.zetas, np.full(7, spec["zeta"]))


def test_the_closed_loop_engine_equals_the_full_solve():
    plant = metabeam.Project.load(SEED).plant()
    f = np.geomspace(10.0, 2000.0, 2000)
    loop = metabeam.ClosedLoop(plant, f, cell=1)
    for bank in (metabeam.ResonantBank(zeta=0.1, fc_hz=500.0),
                 metabeam.ResonantBank(gain=[1, 2, 3, 4, 5, 6, 7], zeta=0.2, fc_hz=250.0),
                 metabeam.ResonantBank(zeta=[0.1, 0.2, 0.1, 0.2, 0.1, 0.2, 0.1], fc_hz=300.0)):
        fast = loop.evaluate(bank)
        ref = metabeam.transmissibility(plant, bank, f, method="full")
        # One ratio alone (two rows of the eigen-structure for identical controllers) is the
        # same column to round-off.
        for k in (1, 4, 7):
            one = loop.curve(bank, k)
            assert one.shape == (f.size,)
            np.testing.assert_allclose(one, fast.closed[:, k - 1], rtol=1e-13, atol=0)
        np.testing.assert_array_equal(loop.curve(bank), loop.curve(bank, 7))
        np.testing.assert_array_equal(fast.open, ref.open)
        scale = np.abs(ref.closed).max(axis=1, keepdims=True)
        assert (np.abs(fast.closed - ref.closed) / scale).max() < 1e-11
    # Per-cell gains with one law take the eigen route of their direction from its 64th use
    # (the earlier ones the per-cell route): the same answer on both.
    bank = metabeam.ResonantBank(gain=[1, 2, 3, 4, 5, 6, 7], zeta=0.2, fc_hz=250.0)
    resolved = bank.for_plant(plant)
    assert resolved.common_law and not resolved.identical
    ref = metabeam.transmissibility(plant, bank, f, method="full").closed
    scale = np.abs(ref).max(axis=1)
    for _ in range(70):
        assert (np.abs(loop.curve(bank) - ref[:, -1]) / scale).max() < 1e-11
    assert (np.abs(loop.evaluate(bank).closed - ref) / scale[:, None]).max() < 1e-11
    with pytest.raises(ValueError, match="cell must be"):
        metabeam.ClosedLoop(plant, f, cell=8)
    with pytest.raises(ValueError, match="k must be"):
        loop.curve(metabeam.ResonantBank(zeta=0.1, fc_hz=500.0), 0)
    with pytest.raises(ValueError, match="f_hz is needed"):
        metabeam.ClosedLoop(plant)


def test_transmissibility_options():
    plant = metabeam.Plant.load(IDEAL)
    f = np.geomspace(10.0, 2000.0, 300)
    bank = metabeam.ResonantBank(gain=5.0, zeta=0.1, fc_hz=500.0)
    full = metabeam.transmissibility(plant, bank, f, method="full", ratio=3)
    block = metabeam.transmissibility(plant, bank, f, method="block")
    np.testing.assert_allclose(block.closed, full.closed, rtol=1e-10, atol=0)
    np.testing.assert_array_equal(full.db(), full.db(3))
    np.testing.assert_array_equal(full.db(), 20 * np.log10(np.abs(full.closed[:, 2])))
    assert block.ratio == plant.num_cells
    with pytest.raises(ValueError, match="ratio must be a cell"):
        metabeam.transmissibility(plant, bank, f, ratio=0)
    with pytest.raises(ValueError, match="full|block"):
        metabeam.transmissibility(plant, bank, f, method="cholesky")
    # Far past the limit the loop is unstable: refused, unless the formal ratio is asked for.
    limit = metabeam.stability(plant, bank)["gain_limit"]["scale"]
    unstable = metabeam.ResonantBank(gain=5.0 * limit * 2, zeta=0.1, fc_hz=500.0)
    assert not metabeam.stability(plant, unstable)["stable"]
    with pytest.raises(metabeam.ComputationError, match="unstable"):
        metabeam.transmissibility(plant, unstable, f)
    formal = metabeam.transmissibility(plant, unstable, f, check_stability=False)
    assert np.all(np.isfinite(formal.closed))
