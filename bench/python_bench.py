"""metabeam from Python against the pure-numpy peer and the C++ core, measured in one run.

    python3 bench/python_bench.py [--repeat N] [--build build/release]

1. Closed-loop curves of the ideal 7-cell plant (examples/ideal_plant.json) at 2000
   log-spaced frequencies, 1–2000 Hz, on a kept plant response: metabeam's ClosedLoop.curve
   (one curve, x7/x1) and ClosedLoop.evaluate (all seven x_k/x1), for identical controllers,
   per-cell gains with one law (the common-law route) and per-cell gains and ζ (the per-cell
   route); numpy's batched solve with its work arrays kept (bench/peers/numpy_closed_loop.py,
   which gives all seven); and the C++ benchmark bench/closed_loop_bench for the same work
   (BM_Engine{Identical,CommonLaw}{OneRatio,}, BM_EnginePerCell). Then the same for the seed
   project's own plant and bank (examples/seed.toml: the twin, gains from gain_fraction).
2. A 1000-point gain × damping sweep of the seed project (40 gains × 25 ζ at 500 Hz):
   metabeam.sweep against `metabeam sweep` on the command line, each end to end (the project
   read, the plant built, the sweep).

Prints each time with its ratio to its baseline. A script, not a test: nothing fails on speed.
Run it with the package importable (PYTHONPATH=<build>/python or the README's .venv).
"""

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

import numpy as np

ROOT = os.path.normpath(os.path.join(os.path.dirname(os.path.abspath(__file__)), ".."))
sys.path.insert(0, os.path.join(ROOT, "bench", "peers"))
import numpy_closed_loop as peer  # noqa: E402

import metabeam  # noqa: E402

PLANT = os.path.join(ROOT, "examples", "ideal_plant.json")
SEED = os.path.join(ROOT, "examples", "seed.toml")
FREQUENCIES = 2000
FC_HZ = 500.0


def best_time(fn, repeat, number):
    """The median over `repeat` runs of the mean time of `number` calls (s)."""
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        for _ in range(number):
            fn()
        times.append((time.perf_counter() - start) / number)
    return statistics.median(times)


def cpp_times(build):
    """The C++ benchmark's per-curve times (s) for the same work, or {} without it."""
    exe = os.path.join(build, "bench", "closed_loop_bench")
    if not os.path.exists(exe):
        return {}
    with tempfile.TemporaryDirectory() as d:
        path = os.path.join(d, "closed_loop.json")
        subprocess.run([exe, "--benchmark_filter=BM_Engine(Identical|CommonLaw)(OneRatio)?$|"
                        "BM_EnginePerCell$",
                        f"--benchmark_out={path}", "--benchmark_out_format=json",
                        "--benchmark_repetitions=5", "--benchmark_report_aggregates_only=true",
                        "--peer-settings=0"], capture_output=True, text=True, check=True)
        with open(path, encoding="utf-8") as f:
            doc = json.load(f)
    out = {}
    for b in doc["benchmarks"]:
        if b.get("aggregate_name") == "median":
            scale = {"ns": 1e-9, "us": 1e-6, "ms": 1e-3, "s": 1.0}[b["time_unit"]]
            out[b["run_name"]] = b["real_time"] * scale
    return out


def compare(loop, plant, banks, G, cpp, repeat, f):
    """Times one curve and all ratios of each bank against numpy's kept solve and the C++ run."""
    kept = peer.ClosedLoopPeer(G)
    print(f"   {'controllers, what':<28} {'metabeam':>12} {'numpy':>12} {'numpy/mb':>9} "
          f"{'C++':>12} {'mb/C++':>7}")
    for name, (spec, keys) in banks.items():
        bank = spec.for_plant(plant) if hasattr(spec, "for_plant") else spec
        c = bank.frequency_response(f)
        # The same numbers: numpy's solve and metabeam's engine agree to round-off, before and
        # after the common-law route's eigen-structure is built (on a direction's 64th use).
        theirs = kept.ratio(c)
        scale = np.abs(theirs).max(axis=1, keepdims=True)
        for _ in range(70):
            assert np.max(np.abs(loop.curve(bank) - theirs[:, -1]) / scale[:, 0]) < 1e-9
        assert np.max(np.abs(loop.evaluate(bank).closed - theirs) / scale) < 1e-9
        t_np = best_time(lambda: kept.ratio(c), repeat, 10)
        rows = [("one curve x7/x1", lambda: loop.curve(bank), keys[0]),
                ("all x_k/x1", lambda: loop.evaluate(bank), keys[1])]
        for what, call, key in rows:
            t_mb = best_time(call, repeat, 200)
            t_cpp = cpp.get(key) if key else None
            cpp_text = (f"{t_cpp * 1e6:>9.1f} µs {t_mb / t_cpp:>6.2f}×" if t_cpp
                        else f"{'(not built)' if key else '(no peer)':>12} {'':>7}")
            print(f"   {name + ', ' + what:<28} {t_mb * 1e6:>9.1f} µs {t_np * 1e6:>9.1f} µs "
                  f"{t_np / t_mb:>8.1f}× {cpp_text}")


def curve(args):
    plant = metabeam.Plant.load(PLANT)
    f = np.geomspace(1.0, 2000.0, FREQUENCIES)
    loop = metabeam.ClosedLoop(plant, f)
    n = plant.num_cells
    shape = [1 + 0.02 * i for i in range(n)]
    banks = {
        "identical": (metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=FC_HZ, sign=-1.0),
                      ("BM_EngineIdenticalOneRatio", "BM_EngineIdentical")),
        "common law": (metabeam.ResonantBank(gain=[4.0 * s for s in shape], zeta=0.1,
                                             fc_hz=FC_HZ, sign=-1.0),
                       ("BM_EngineCommonLawOneRatio", "BM_EngineCommonLaw")),
        "per-cell law": (metabeam.ResonantBank(gain=[4.0 * s for s in shape],
                                               zeta=[0.1 * s for s in shape], fc_hz=FC_HZ,
                                               sign=-1.0),
                         ("BM_EnginePerCell", "BM_EnginePerCell")),
    }
    A, B, C, D, act, sen = peer.load_plant(PLANT)
    G = peer.loop_response(A, B, C, D, act, sen, f)
    cpp = cpp_times(args.build)
    print(f"1. closed-loop curves: {n} cells, {FREQUENCIES} frequencies, response kept "
          f"(median of {args.repeat})")
    compare(loop, plant, banks, G, cpp, args.repeat, f)
    c = banks["identical"][0].for_plant(plant).frequency_response(f)
    t_alloc = best_time(lambda: peer.closed_loop_ratio(G, c), args.repeat, 10)
    print(f"   numpy with fresh work arrays per call (closed_loop_ratio): {t_alloc * 1e6:.1f} µs")
    # The peer's response is computed once above; for the record, what that costs.
    t_g = best_time(lambda: peer.loop_response(A, B, C, D, act, sen, f), args.repeat, 3)
    t_gm = best_time(lambda: metabeam.ClosedLoop(plant, f), args.repeat, 3)
    print(f"   kept response: numpy modal sum {t_g * 1e3:.2f} ms; metabeam.ClosedLoop "
          f"(response and eigen-structure) {t_gm * 1e3:.2f} ms")

    project = metabeam.Project.load(SEED)
    seed = project.plant()
    own = project.bank()
    seed_loop = metabeam.ClosedLoop(seed, f)
    G_seed = peer.loop_response(seed.A, seed.B, seed.C, seed.D, list(seed.actuators),
                                list(seed.sensors), f)
    spread = own.gains.max() / own.gains.min() - 1.0
    print(f"   the seed project's twin and bank ({own.gains.mean():.6g} V/V, gains differing by "
          f"{spread:.1e} relative, one law):")
    compare(seed_loop, seed, {"seed bank": (own, (None, None))}, G_seed, cpp, args.repeat, f)


def sweep(args):
    gains = np.linspace(0.5, 9.0, 40)
    zetas = np.linspace(0.05, 0.5, 25)

    inner = []

    def py():
        r = metabeam.sweep(metabeam.Project.load(SEED), gains, zetas, [FC_HZ])
        inner.append(r["seconds"])
        return r

    cli = os.environ.get("METABEAM_CLI", os.path.join(args.build, "metabeam"))
    cmd = [cli, "sweep", SEED, "--gain", ",".join(f"{g:.17g}" for g in gains),
           "--zeta", ",".join(f"{z:.17g}" for z in zetas), "--fc-hz", f"{FC_HZ:g}"]
    s = py()
    assert s["gain"].size == 1000
    with tempfile.TemporaryDirectory() as d:
        out = os.path.join(d, "sweep.json")
        subprocess.run(cmd + ["--json", out], capture_output=True, check=True)
        with open(out, encoding="utf-8") as f:
            doc = json.load(f)
    inner.clear()
    t_py = best_time(py, args.repeat, 1)
    t_cli = best_time(lambda: subprocess.run(cmd, capture_output=True, check=True),
                      args.repeat, 1)
    print(f"2. a 1000-point gain × damping sweep of the seed at {FC_HZ:g} Hz, end to end "
          f"(median of {args.repeat})")
    print(f"   metabeam.sweep {t_py * 1e3:.1f} ms (of which the sweep {statistics.median(inner) * 1e3:.1f} ms), "
          f"metabeam sweep (CLI) {t_cli * 1e3:.1f} ms: Python/CLI {t_py / t_cli:.2f}×")
    points = doc["points"] if isinstance(doc, dict) and "points" in doc else doc
    print(f"   {int(s['stable'].sum())} of 1000 points stable; the CLI's JSON has "
          f"{len(points)} points")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=7)
    ap.add_argument("--build", default=os.path.join(ROOT, "build", "release"))
    args = ap.parse_args()
    print(f"metabeam {metabeam.__version__}, numpy {np.__version__}, {os.cpu_count()} cores")
    curve(args)
    sweep(args)


if __name__ == "__main__":
    main()
