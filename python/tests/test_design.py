"""metabeam.design, sweep and cells against the command line's output for the seed."""

import csv
import json
import os
import subprocess
import tempfile

import numpy as np
import pytest

import metabeam

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SEED = os.path.join(ROOT, "examples", "seed.toml")
CLI = os.environ.get("METABEAM_CLI", os.path.join(ROOT, "build", "release", "metabeam"))
needs_cli = pytest.mark.skipif(not os.path.exists(CLI), reason="the metabeam command is not built")


def _cli_json(args):
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "out.json")
        subprocess.run([CLI, *args, "--json", out], capture_output=True, check=True)
        with open(out, encoding="utf-8") as f:
            return json.load(f)


@needs_cli
def test_design_equals_the_command_lines():
    cli = _cli_json(["design", SEED, "--fc-hz", "500"])
    mine = metabeam.design(metabeam.Project.load(SEED), targets_hz=[500])
    assert len(mine) == 1
    for key in ("gain", "zeta", "objective_mean_db", "margin", "spillover_db", "band_hz", "strain"):
        assert mine[0][key] == cli[key], key


@needs_cli
def test_cells_equals_the_command_lines():
    cli = _cli_json(["cells", SEED, "--fc-hz", "40", "--metric", "rms"])
    mine = metabeam.cells(metabeam.Project.load(SEED), 40, metric="rms")
    assert mine["ranking"] == cli["ranking"]
    assert mine["cells"] == cli["cells"]
    assert mine["metric_mean_db"] == cli["metric_mean_db"]


@needs_cli
def test_sweep_equals_the_command_lines_table():
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([CLI, "sweep", SEED, "--gain", "2,4,6", "--zeta", "0.1,0.2", "--fc-hz",
                        "500", "--out", os.path.join(d, "sw")], capture_output=True, check=True)
        with open(os.path.join(d, "sw", "sweep.csv"), encoding="utf-8") as f:
            rows = list(csv.DictReader(f))
    s = metabeam.sweep(metabeam.Project.load(SEED), [2, 4, 6], [0.1, 0.2], [500])
    assert s["gain"].shape == (6,)
    np.testing.assert_array_equal(s["gain"], [float(r["gain"]) for r in rows])
    np.testing.assert_array_equal(s["stable"], [r["stable"] == "1" for r in rows])
    # The table prints 10 significant digits.
    np.testing.assert_allclose(s["depth_db"], [float(r["depth_db"]) for r in rows], rtol=1e-9)
    np.testing.assert_allclose(s["gain_limit"], [float(r["gain_limit"]) for r in rows], rtol=1e-9)
    np.testing.assert_allclose(s["mean_db"], [float(r["mean_db_6"]) for r in rows], rtol=1e-9)


def test_bad_values_name_the_field():
    project = metabeam.Project.load(SEED)
    with pytest.raises(ValueError, match="metric"):
        metabeam.cells(project, 40, metric="loudness")
    with pytest.raises(ValueError):
        metabeam.design(project, targets_hz=[-5])
