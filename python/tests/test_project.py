"""metabeam.Project against `metabeam run` on the seed project."""

import json
import os
import subprocess
import tempfile

import pytest

import metabeam

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
SEED = os.path.join(ROOT, "examples", "seed.toml")
CLI = os.environ.get("METABEAM_CLI", os.path.join(ROOT, "build", "release", "metabeam"))


@pytest.mark.skipif(not os.path.exists(CLI), reason="the metabeam command is not built")
def test_run_returns_the_command_lines_summary():
    project = metabeam.Project.load(SEED)
    summary = project.run(experiment=False)
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([CLI, "run", SEED, "--no-experiment", "--out", os.path.join(d, "r")],
                       capture_output=True, check=True)
        with open(os.path.join(d, "r", "summary.json"), encoding="utf-8") as f:
            cli = json.load(f)
    # The same computation: everything but the wall times is equal.
    for key in ("stable", "mean_db", "gain_scale_limit", "targets", "tip", "frequencies_hz"):
        assert summary[key] == cli[key], key


def test_plant_and_errors():
    project = metabeam.Project.load(SEED)
    plant = project.plant()
    assert plant.num_cells == 7
    with pytest.raises(ValueError, match="controller.zeta"):
        metabeam.Project.from_text('[plant]\nfile = "x.json"\n[controller]\nzeta = -1.0\n')


@pytest.mark.skipif(not os.path.exists(CLI), reason="the metabeam command is not built")
def test_the_version_is_the_command_lines():
    r = subprocess.run([CLI, "--version"], capture_output=True, text=True, check=True)
    assert r.stdout.strip() == f"metabeam {metabeam.__version__}"
    from importlib.metadata import PackageNotFoundError, version
    try:
        assert version("metabeam") == metabeam.__version__  # installed: the same metadata
    except PackageNotFoundError:
        pass  # imported from the build tree
