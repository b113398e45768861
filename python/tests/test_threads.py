"""Long computations release the GIL: another Python thread keeps running meanwhile."""

import os
import threading
import time

import numpy as np

import metabeam

IDEAL = os.path.join(os.path.dirname(__file__), "..", "..", "examples", "ideal_plant.json")


def test_a_second_thread_progresses_during_a_long_curve():
    plant = metabeam.Plant.load(IDEAL)
    bank = metabeam.ResonantBank(gain=4.0, zeta=0.1, fc_hz=500.0)
    f = np.geomspace(1.0, 2000.0, 100_000)
    ticks = []
    done = threading.Event()

    def count():
        while not done.is_set():
            ticks.append(time.perf_counter())
            time.sleep(0.001)

    counter = threading.Thread(target=count)
    start = time.perf_counter()
    counter.start()
    try:
        metabeam.transmissibility(plant, bank, f)
    finally:
        stop = time.perf_counter()
        done.set()
        counter.join()
    during = [t for t in ticks if start < t < stop]
    # With the GIL held for the whole call the counter could not run at all inside it.
    assert stop - start > 0.05, "the computation is too short to tell"
    assert len(during) >= 5, f"{len(during)} ticks in {stop - start:.3f} s"
