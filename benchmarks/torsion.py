"""Cost of one torsion test against one quasi-static output revolution.

The torsion test (rvmodel torsion) solves one static equilibrium per torque point
of its load path, continued from the point before; a quasi-static revolution solves
one per output angle (40 x 32 = 1280 at the default resolution), continued from the
angles before.  Prints the time of each (best of three, after a warm-up run), for the
contact-only parameters and the RV-80E compliance estimate, with and without a
clearance.

    python benchmarks/torsion.py [--points-per-quarter 16]
"""

import argparse
import time

from rvmodel import ErrorSet, ReducerParameters, build_model, solve_quasistatic
from rvmodel.solvers.torsion import solve_torsion, torsion_load_path

CASES = {
    "contact only, no errors": ({}, {}),
    "contact only, crank-hole clearance 3 um": ({}, {"crank_hole_clearance": {"clearance_um": 3}}),
    "rv80e_estimate, no errors": ({"compliance": "rv80e_estimate"}, {}),
}


def best_of(function, repeats=3):
    function()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        function()
        times.append(time.perf_counter() - start)
    return min(times)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--points-per-quarter", type=int, default=16)
    args = parser.parse_args()
    torques = torsion_load_path(784.0, args.points_per_quarter)
    print(f"torsion test: {torques.size} torque points; quasi-static revolution: default resolution")
    print(f"{'case':42s} {'torsion s':>10s} {'revolution s':>13s} {'ratio':>6s}")
    for name, (parameters, errors) in CASES.items():
        model = build_model(ReducerParameters.from_dict(parameters), ErrorSet.from_dict(errors))
        torsion = best_of(lambda: solve_torsion(model, torques, [0.0]))
        revolution = best_of(lambda: solve_quasistatic(model))
        print(f"{name:42s} {torsion:10.4f} {revolution:13.4f} {torsion / revolution:6.3f}")


if __name__ == "__main__":
    main()
