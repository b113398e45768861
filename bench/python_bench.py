"""metabeam from Python against the pure-numpy peer and the C++ core, measured in one run.

    python3 bench/python_bench.py [--repeat N] [--build build/release]

1. Closed-loop curves of the ideal 7-cell plant (examples/ideal_plant.json) at 2000
   log-spaced frequencies, 1–2000 Hz, on a kept plant response: metabeam's ClosedLoop.curve
   (one curve, x7/x1) and ClosedLoop.evaluate (all seven x_k/x1), for identical and per-cell
   controllers; numpy's batched solve with its work arrays kept
   (bench/peers/numpy_closed_loop.py, which gives all seven); and the C++ benchmark
   bench/closed_loop_bench for the same work (BM_EngineIdenticalOneRatio, BM_EngineIdentical,
   BM_EnginePerCell).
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
        subprocess.run([exe, "--benchmark_filter=BM_Engine(Identical|IdenticalOneRatio|PerCell)$",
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


def curve(args):
    plant = metabeam.Plant.load(PLANT)
    f = np.geomspace(1.0, 2000.0, FREQUENCIES)
    loop = metabeam.ClosedLoop(plant, f)
    n = plant.num_cells
    banks = {
        "identical": metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=FC_HZ, sign=-1.0),
        "per_cell": metabeam.ResonantBank(gain=[4.0 * (1 + 0.02 * i) for i in range(n)],
                                          zeta=0.1, fc_hz=FC_HZ, sign=-1.0),
    }
    A, B, C, D, act, sen = peer.load_plant(PLANT)
    G = peer.loop_response(A, B, C, D, act, sen, f)
    kept = peer.ClosedLoopPeer(G)
    cpp = cpp_times(args.build)
    print(f"1. closed-loop curves: {n} cells, {FREQUENCIES} frequencies, response kept "
          f"(median of {args.repeat})")
    print(f"   {'controllers, what':<22} {'metabeam':>12} {'numpy':>12} {'numpy/mb':>9} "
          f"{'C++':>12} {'mb/C++':>7}")
    for name, spec in banks.items():
        bank = spec.for_plant(plant)
        c = bank.frequency_response(f)
        # The same numbers: numpy's solve and metabeam's engine agree to round-off.
        theirs = kept.ratio(c)
        mine = loop.evaluate(bank).closed
        scale = np.abs(theirs).max(axis=1, keepdims=True)
        assert np.max(np.abs(mine - theirs) / scale) < 1e-9
        assert np.max(np.abs(loop.curve(bank) - theirs[:, -1]) / scale[:, 0]) < 1e-9
        t_np = best_time(lambda: kept.ratio(c), args.repeat, 10)
        rows = [("one curve x7/x1", lambda: loop.curve(bank),
                 "BM_EngineIdenticalOneRatio" if name == "identical" else "BM_EnginePerCell"),
                ("all x_k/x1", lambda: loop.evaluate(bank),
                 "BM_EngineIdentical" if name == "identical" else "BM_EnginePerCell")]
        for what, call, key in rows:
            t_mb = best_time(call, args.repeat, 200)
            t_cpp = cpp.get(key)
            cpp_text = (f"{t_cpp * 1e6:>9.1f} µs {t_mb / t_cpp:>6.2f}×" if t_cpp
                        else f"{'(not built)':>12} {'':>7}")
            print(f"   {name + ', ' + what:<22} {t_mb * 1e6:>9.1f} µs {t_np * 1e6:>9.1f} µs "
                  f"{t_np / t_mb:>8.1f}× {cpp_text}")
    t_alloc = best_time(lambda: peer.closed_loop_ratio(G, c), args.repeat, 10)
    print(f"   numpy with fresh work arrays per call (closed_loop_ratio): {t_alloc * 1e6:.1f} µs")
    # The peer's response is computed once above; for the record, what that costs.
    t_g = best_time(lambda: peer.loop_response(A, B, C, D, act, sen, f), args.repeat, 3)
    t_gm = best_time(lambda: metabeam.ClosedLoop(plant, f), args.repeat, 3)
    print(f"   kept response: numpy modal sum {t_g * 1e3:.2f} ms; metabeam.ClosedLoop "
          f"(response and eigen-structure) {t_gm * 1e3:.2f} ms")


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
