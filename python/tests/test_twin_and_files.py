"""metabeam.Twin and the FRF readers and writers."""

import os
import tempfile

import numpy as np
import pytest

import metabeam

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SEED = os.path.join(ROOT, "examples", "seed.toml")
UFF = os.path.join(ROOT, "tests", "data", "uff", "Sample_UFF58_ascii.uff")


def test_the_twin_has_the_summarys_modes():
    project = metabeam.Project.load(SEED)
    twin = metabeam.Twin(project)
    summary = project.run(experiment=False)
    assert list(twin.frequencies_hz) == summary["frequencies_hz"]
    assert twin.slope_difference.shape == (twin.frequencies_hz.size, 7)
    assert twin.plant.num_cells == 7
    # Mode shapes along the beam: clamped at x = 0, the first mode without a zero crossing.
    assert twin.mode_shapes.shape == (twin.node_x.size, twin.frequencies_hz.size)
    assert twin.node_x[0] == 0.0 and np.all(np.abs(twin.mode_shapes[0]) == 0.0)
    first = twin.mode_shapes[1:, 0]
    assert np.all(first > 0) or np.all(first < 0)
    with pytest.raises(ValueError, match="no beam model"):
        metabeam.Twin(metabeam.Project.from_text('[plant]\nfile = "x.json"\n'))


def test_frf_files_read_back_through_every_format():
    data = metabeam.read_frf(UFF)
    assert data["H"].ndim == 3 and data["H"].shape[0] == data["f_hz"].size
    with tempfile.TemporaryDirectory() as d:
        for ext in ("csv", "mat", "uff"):
            path = os.path.join(d, "copy." + ext)
            metabeam.write_frf(path, data["f_hz"], data["H"], data["outputs"], data["inputs"])
            back = metabeam.read_frf(path)
            assert back["outputs"] == data["outputs"], ext
            np.testing.assert_array_equal(back["f_hz"], data["f_hz"])
            # CSV and MAT keep doubles; UFF58 ASCII writes E20.12, 13 significant digits
            # (rounding below 5e-13 relative).
            tol = 0 if ext != "uff" else 1e-12
            np.testing.assert_allclose(back["H"], data["H"], rtol=tol, atol=0)
    with pytest.raises(ValueError, match="complex array"):
        metabeam.write_frf(os.path.join(d, "bad.csv"), data["f_hz"], data["H"][0])
