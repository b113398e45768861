"""metabeam.transmissibility and metabeam.stability against the command line's output."""

import csv
import os
import subprocess
import tempfile

import numpy as np
import pytest

import metabeam

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
IDEAL = os.path.join(ROOT, "examples", "ideal_plant.json")
CLI = os.environ.get("METABEAM_CLI", os.path.join(ROOT, "build", "release", "metabeam"))


def _cli_curve(args):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "t.csv")
        r = subprocess.run([CLI, "transmissibility", "--plant", IDEAL, *args, "--out", out],
                           capture_output=True, text=True, check=True)
        with open(out, encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    f_hz = np.array([float(x["f_hz"]) for x in rows])
    ol = np.array([complex(float(x["ol_re"]), float(x["ol_im"])) for x in rows])
    cl = np.array([complex(float(x["cl_re"]), float(x["cl_im"])) for x in rows])
    return f_hz, ol, cl, r.stdout


@pytest.mark.skipif(not os.path.exists(CLI), reason="the metabeam command is not built")
def test_the_curve_equals_the_command_lines():
    f_hz, ol, cl, _ = _cli_curve(["--gain", "5", "--zeta", "0.1", "--fc-hz", "500",
                                  "--f-hz", "10:2000:50", "--log"])
    plant = metabeam.Plant.load(IDEAL)
    t = metabeam.transmissibility(plant, metabeam.ResonantBank(gain=5.0, zeta=0.1, fc_hz=500.0),
                                  f_hz)
    # The same code path; the CSV keeps 17 significant digits.
    np.testing.assert_allclose(t.open[:, -1], ol, rtol=1e-15, atol=0)
    np.testing.assert_allclose(t.closed[:, -1], cl, rtol=1e-15, atol=0)
    assert t.closed.shape == (f_hz.size, plant.num_cells)
    np.testing.assert_allclose(t.db(), 20 * np.log10(np.abs(cl)), rtol=1e-14)


@pytest.mark.skipif(not os.path.exists(CLI), reason="the metabeam command is not built")
def test_stability_and_the_gain_limit_equal_the_command_lines():
    *_, stdout = _cli_curve(["--gain", "5", "--zeta", "0.1", "--fc-hz", "500",
                             "--f-hz", "10:2000:5"])
    plant = metabeam.Plant.load(IDEAL)
    s = metabeam.stability(plant, metabeam.ResonantBank(gain=5.0, zeta=0.1, fc_hz=500.0))
    assert s["stable"]
    assert s["gain_limit"]["status"] == "found"
    # The command prints the limit to 6 significant digits.
    assert f"{s['gain_limit']['scale']:.6g}× the given gains" in stdout
    assert s["poles"].dtype == np.complex128


def test_per_cell_values_and_bad_input():
    plant = metabeam.Plant.load(IDEAL)
    n = plant.num_cells
    bank = metabeam.ResonantBank(gain=[4.0] * n, zeta=[0.1] * n, fc_hz=500.0)
    same = metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=500.0)
    f = np.geomspace(50, 1500, 30)
    np.testing.assert_array_equal(metabeam.transmissibility(plant, bank, f).closed,
                                  metabeam.transmissibility(plant, same, f).closed)
    with pytest.raises(ValueError, match=r"cell must be an integer in \[1, 7\]; got 0"):
        metabeam.transmissibility(plant, same, f, cell=0)
    with pytest.raises(ValueError, match="zeta"):
        metabeam.ResonantBank(zeta="high")
    with pytest.raises(ValueError):
        metabeam.ResonantBank(gain=[1.0] * (n - 1)).for_plant(plant)
