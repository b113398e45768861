"""metabeam.simulate against `metabeam simulate` on the seed."""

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


@pytest.mark.skipif(not os.path.exists(CLI), reason="the metabeam command is not built")
def test_the_experiment_equals_the_command_lines():
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "s.json")
        subprocess.run([CLI, "simulate", SEED, "--duration", "2", "--excitation", "base_chirp",
                        "--json", out], capture_output=True, check=True)
        with open(out, encoding="utf-8") as f:
            cli = json.load(f)
    r = metabeam.simulate(metabeam.Project.load(SEED), duration_s=2, excitation="base_chirp",
                          time_series=True)
    # Deterministic: the same estimate to the last bit; only the wall times differ.
    for key in ("rms_db_error", "max_db_error", "coherent_bins", "tip", "excitation"):
        if key == "tip":
            for k in ("rms_db_error", "coherent_bins", "digital_depth_db"):
                assert r["summary"]["tip"][k] == cli["tip"][k], k
        else:
            assert r["summary"][key] == cli[key], key
    n = 7
    assert r["sensors"].shape == (20000, n)
    assert r["estimated"].shape == (r["f_hz"].size, n)
    assert np.iscomplexobj(r["tip_estimated"])


def test_a_bad_kind_names_the_values():
    with pytest.raises(ValueError, match="base_"):
        metabeam.simulate(metabeam.Project.load(SEED), excitation="sweep")
