"""The seed study from Python: the plant, a band opened at 500 Hz, a gain sweep, two designs.

Run after installing the package (README): .venv/bin/python examples/python/seed_study.py [OUT]
Writes PNG figures into OUT (default: out/python_seed_study).
"""

import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

import metabeam  # noqa: E402

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")


def main(out):
    os.makedirs(out, exist_ok=True)
    project = metabeam.Project.load(os.path.join(ROOT, "examples", "seed.toml"))
    plant = project.plant()
    twin = metabeam.Twin(project)
    print(f"{plant.num_cells} cells, {twin.frequencies_hz.size} modes, "
          f"first {twin.frequencies_hz[0]:.2f} Hz")

    f = np.geomspace(5.0, 2000.0, 2000)
    bank = metabeam.ResonantBank(zeta=0.1, fc_hz=500.0, gain_fraction=0.5)
    t = metabeam.transmissibility(plant, bank, f)
    verdict = metabeam.stability(plant, bank)
    print(f"stable: {verdict['stable']}; gain limit {verdict['gain_limit']['scale']:.3f}× the gains")

    fig, ax = plt.subplots(figsize=(8, 4.5))
    ax.semilogx(f, 20 * np.log10(np.abs(t.open[:, -1])), color="0.3", label="open loop")
    ax.semilogx(f, t.db(), color="C3", label="closed, f_c = 500 Hz")
    ax.set_xlabel("frequency (Hz)")
    ax.set_ylabel("|x7/x1| (dB)")
    ax.legend()
    fig.savefig(os.path.join(out, "bandgap.png"), dpi=120)

    gains = np.linspace(1.0, 9.0, 17)
    s = metabeam.sweep(project, gains, [0.1, 0.25], [500.0])
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for zeta in (0.1, 0.25):
        pick = s["zeta"] == zeta
        ax.plot(s["gain"][pick], s["mean_db"][pick], "o-", label=f"ζ = {zeta}")
    ax.set_xlabel("gain g (V/V)")
    ax.set_ylabel("mean attenuation in the 6 dB band (dB)")
    ax.legend()
    fig.savefig(os.path.join(out, "gain_sweep.png"), dpi=120)

    for d in metabeam.design(project, targets_hz=[500.0, 250.0]):
        print(f"design at {d['fc_hz']:g} Hz: ζ {d['zeta']:.3g}, g {d['gain']:.4g} V/V, "
              f"mean {d['objective_mean_db']:.2f} dB, spillover {d['spillover_db']:+.2f} dB")
    print(f"figures in {out}")


if __name__ == "__main__":
    main(sys.argv[1] if len(sys.argv) > 1 else os.path.join("out", "python_seed_study"))
