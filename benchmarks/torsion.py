"""Cost of one torsion test against one quasi-static output revolution.

The torsion test (rvmodel torsion) solves one static equilibrium per torque point
of its load path, continued from the point before; a quasi-static revolution solves
one per output angle (40 x 32 = 1280 at the default resolution), continued from the
angles before.  Prints the time of each (best of three, after a warm-up run), for the
contact-only parameters and the RV-80E compliance estimate, with and without a
clearance.

Then the cost of the Sobol' design of config/scenarios/acceptance.yaml (n_base
``--n-base``, at the default run's 32 steps per crank revolution) on lost motion
(one torsion test per row) against on TE (one revolution per row), one process.

    python benchmarks/torsion.py [--points-per-quarter 16] [--n-base 8]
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
    parser.add_argument("--n-base", type=int, default=8, help="Saltelli base size of the design-cost figure")
    args = parser.parse_args()
    torques = torsion_load_path(784.0, args.points_per_quarter)
    print(f"torsion test: {torques.size} torque points; quasi-static revolution: default resolution")
    print(f"{'case':42s} {'torsion s':>10s} {'revolution s':>13s} {'ratio':>6s}")
    for name, (parameters, errors) in CASES.items():
        model = build_model(ReducerParameters.from_dict(parameters), ErrorSet.from_dict(errors))
        torsion = best_of(lambda: solve_torsion(model, torques, [0.0]))
        revolution = best_of(lambda: solve_quasistatic(model))
        print(f"{name:42s} {torsion:10.4f} {revolution:13.4f} {torsion / revolution:6.3f}")
    sobol_design_cost(args.n_base)


def sobol_design_cost(n_base: int) -> None:
    """Seconds for the Saltelli design's rows: TE revolutions against torsion tests."""
    from rvmodel.simulation import run_metrics, torsion_metrics
    from rvmodel.study.design import row_error_set, sample_design
    from rvmodel.study.scenario import Scenario
    scenario = Scenario.from_yaml("config/scenarios/acceptance.yaml").replaced(
        solver={"name": "quasistatic", "steps_per_crank_rev": 32}, sobol={"n_base": n_base, "n_resamples": 20})
    design = sample_design(scenario, "sobol")
    inputs = [c for c in design.columns if c != "sample_id"]
    sets = [row_error_set(scenario, dict(zip(inputs, row))) for row in design[inputs].itertuples(index=False)]
    kwargs = scenario.simulation_kwargs()
    settings = kwargs.pop("acceptance")
    start = time.perf_counter()
    for errors in sets:
        run_metrics(errors, **kwargs)
    te = time.perf_counter() - start
    start = time.perf_counter()
    for errors in sets:
        torsion_metrics(errors, kwargs["parameters"], kwargs["operating"], settings)
    lost = time.perf_counter() - start
    print(f"Sobol' design of scenario acceptance, {len(sets)} rows: TE {te:.2f} s, lost motion {lost:.2f} s, "
          f"ratio {lost / te:.3f}")


if __name__ == "__main__":
    main()
