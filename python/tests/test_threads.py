"""Long computations release the GIL: another Python thread keeps running meanwhile."""

import os
import threading
import time

import numpy as np
import pytest

import metabeam

ROOT = os.path.join(os.path.dirname(__file__), "..", "..")
IDEAL = os.path.join(ROOT, "examples", "ideal_plant.json")
SEED = os.path.join(ROOT, "examples", "seed.toml")


def _ticks_during(call):
    """How often a second thread ticked (every 1 ms) while `call` ran, and how long it ran."""
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    counter.start()
    time.sleep(0.005)  # the counter is running before the call starts
    start = time.perf_counter()
    try:
        call()
    finally:
        stop = time.perf_counter()
        done.set()
        counter.join()
    return len([t for t in ticks if start < t < stop]), stop - start


def _curve():
    plant = metabeam.Plant.load(IDEAL)
    bank = metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=500.0)
    metabeam.transmissibility(plant, bank, np.geomspace(1.0, 2000.0, 100_000))


def _sweep():
    project = metabeam.Project.load(SEED)
    metabeam.sweep(project, np.linspace(0.5, 9.0, 40), [0.1, 0.2, 0.3, 0.4, 0.5], [500.0])


def _design():
    metabeam.design(metabeam.Project.load(SEED), targets_hz=[500.0])


@pytest.mark.parametrize("call", [_curve, _sweep, _design], ids=["curve", "sweep", "design"])
def test_a_second_thread_progresses_during_a_long_call(call):
    during, seconds = _ticks_during(call)
    # With the GIL held for the whole call the counter could not run at all inside it.
    assert seconds > 0.05, "the computation is too short to tell"
    assert during >= 5, f"{during} ticks in {seconds:.3f} s"
