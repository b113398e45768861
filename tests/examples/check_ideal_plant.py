#!/usr/bin/env python3
"""Checks that examples/ideal_plant.json is what examples/make_ideal_plant.py generates.

Usage: check_ideal_plant.py SOURCE_DIR WORK_DIR. Regenerates the plant into WORK_DIR and compares
every matrix entry with the committed file to 1e-12 relative to the largest entry of its matrix
(the generator's arithmetic is deterministic; the margin allows a different libm's last bits).
"""
import json
import os
import subprocess
import sys

TOLERANCE = 1e-12


def main():
    source, work = sys.argv[1], sys.argv[2]
    os.makedirs(work, exist_ok=True)
    fresh = os.path.join(work, "ideal_plant.json")
    subprocess.run([sys.executable, os.path.join(source, "examples", "make_ideal_plant.py"), fresh],
                   check=True, stdout=subprocess.DEVNULL)
    with open(os.path.join(source, "examples", "ideal_plant.json")) as f:
        committed = json.load(f)
    with open(fresh) as f:
        regenerated = json.load(f)
    for key in ("inputs", "outputs", "actuators", "sensors", "format"):
        if committed[key] != regenerated[key]:
            sys.exit(f"ideal_plant.json: field '{key}' differs from the generator's output")
    for key in ("A", "B", "C", "D"):
        a, b = committed[key], regenerated[key]
        scale = max((abs(x) for row in a for x in row), default=0.0) or 1.0
        worst = max((abs(x - y) for ra, rb in zip(a, b) for x, y in zip(ra, rb)), default=0.0)
        if len(a) != len(b) or any(len(ra) != len(rb) for ra, rb in zip(a, b)) or \
                worst > TOLERANCE * scale:
            sys.exit(f"ideal_plant.json: matrix {key} differs from the generator's output "
                     f"(worst {worst / scale:.3g} relative)")
    print("ideal_plant.json matches make_ideal_plant.py")


if __name__ == "__main__":
    main()
