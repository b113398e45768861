"""The examples run headless: the seed study script and its notebook (matplotlib Agg)."""

import os
import shutil
import subprocess
import sys
import tempfile

import pytest

ROOT = os.path.normpath(os.path.join(os.path.dirname(__file__), "..", ".."))
EXAMPLES = os.path.join(ROOT, "examples", "python")


def _env(notebook=False):
    env = dict(os.environ)
    # The script draws with Agg; the notebook's kernel with its inline backend, which embeds
    # each figure as a PNG in the cell's output.
    if notebook:
        env.pop("MPLBACKEND", None)
    else:
        env["MPLBACKEND"] = "Agg"
    # The package as the tests import it (the build tree or the installed one).
    import metabeam
    package_root = os.path.dirname(os.path.dirname(os.path.abspath(metabeam.__file__)))
    env["PYTHONPATH"] = os.pathsep.join(filter(None, [package_root, env.get("PYTHONPATH")]))
    return env


def test_the_seed_study_script_writes_its_figures():
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run([sys.executable, os.path.join(EXAMPLES, "seed_study.py"), d],
                           capture_output=True, text=True, env=_env(), timeout=300)
        assert r.returncode == 0, r.stderr
        for name in ("bandgap.png", "gain_sweep.png"):
            path = os.path.join(d, name)
            with open(path, "rb") as f:
                assert f.read(8) == b"\x89PNG\r\n\x1a\n", name
        assert "design at 500 Hz" in r.stdout


@pytest.mark.skipif(shutil.which("jupyter-nbconvert") is None,
                    reason="jupyter-nbconvert is not installed (Debian: jupyter-nbconvert)")
def test_the_notebook_executes():
    with tempfile.TemporaryDirectory() as d:
        r = subprocess.run(["jupyter-nbconvert", "--to", "notebook", "--execute",
                            "--ExecutePreprocessor.timeout=300", "--output-dir", d,
                            os.path.join(EXAMPLES, "seed_study.ipynb")],
                           capture_output=True, text=True, env=_env(notebook=True), timeout=600,
                           cwd=ROOT)
        assert r.returncode == 0, r.stderr
        import json
        with open(os.path.join(d, "seed_study.ipynb"), encoding="utf-8") as f:
            nb = json.load(f)
        outputs = [o for c in nb["cells"] if c["cell_type"] == "code" for o in c["outputs"]]
        assert not [o for o in outputs if o["output_type"] == "error"]
        text = "".join("".join(o.get("text", "")) for o in outputs)
        assert "stable: True" in text and "500 Hz: mean" in text
        figures = [o for o in outputs if "image/png" in o.get("data", {})]
        assert len(figures) == 3
