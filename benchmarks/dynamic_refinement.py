"""How often, and at what cost, the dynamic solver's resolution check refines.

For the first N units of a scenario's Monte Carlo design (config/scenarios/<name>.yaml,
at its operating point), it runs the quasi-static solver and the dynamic solver at the
same recorded grid (default 400 steps per crank revolution, the dynamic default), and prints

* how many runs the check accepted at each time step, and how many it refused
  (ConvergenceError: the finest time step still failed the check),
* the agreement of the accepted runs with the quasi-static limit: the largest
  |p2p dynamic - p2p quasi-static| and the largest |TE_dyn(t) - TE_qs(t)| (at rated
  speed the spec expects well under 1 arcsec),
* the cost: the mean wall time of a dynamic run against the median of the runs
  accepted at the requested step (one integration each).

It never asserts: it only prints.  About 2 min for 200 loose units on 2 cores.

    python benchmarks/dynamic_refinement.py [--scenario loose] [--units 200] [--steps 400] [--n-jobs 2]
"""

from __future__ import annotations

import argparse
import collections
import statistics
import time
from pathlib import Path

import numpy as np
from joblib import Parallel, delayed

ROOT = Path(__file__).resolve().parents[1]


def run_unit(scenario_path: str, units: int, index: int, steps: int) -> dict:
    from rvmodel import ConvergenceError, build_model, solve_dynamic, solve_quasistatic
    from rvmodel.study.design import row_error_set, sample_design
    from rvmodel.study.scenario import Scenario
    from rvmodel.metrics import ARCSEC_PER_RAD
    scenario = Scenario.from_yaml(scenario_path).replaced(montecarlo={"n_samples": units})
    design = sample_design(scenario, "montecarlo")
    inputs = [c for c in design.columns if c != "sample_id"]
    errors = row_error_set(scenario, dict(zip(inputs, design[inputs].iloc[index])))
    model = build_model(None, errors, scenario.simulation_kwargs()["operating"])
    quasistatic = solve_quasistatic(model, steps_per_crank_rev=steps)
    start = time.perf_counter()
    try:
        dynamic = solve_dynamic(model, steps_per_crank_rev=steps)
    except ConvergenceError as error:
        return dict(index=index, seconds=time.perf_counter() - start, time_steps=None, error=str(error))
    seconds = time.perf_counter() - start
    return dict(index=index, seconds=seconds, time_steps=dynamic.time_steps_per_crank_rev, error=None,
                p2p_change=abs(np.ptp(dynamic.te) - np.ptp(quasistatic.te)) * ARCSEC_PER_RAD,
                te_change=float(np.max(np.abs(dynamic.te - quasistatic.te))) * ARCSEC_PER_RAD)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default="loose", help="a name in config/scenarios (default loose)")
    parser.add_argument("--units", type=int, default=200, help="Monte Carlo units (default 200)")
    parser.add_argument("--steps", type=int, default=400, help="recorded steps per crank revolution (default 400)")
    parser.add_argument("--n-jobs", type=int, default=2)
    args = parser.parse_args()
    path = ROOT / "config" / "scenarios" / f"{args.scenario}.yaml"
    if not path.is_file():
        parser.error(f"--scenario: no such file {path}")
    run_unit(str(path), args.units, 0, 8)  # compile or load the kernels before timing
    begin = time.perf_counter()
    rows = Parallel(n_jobs=args.n_jobs)(delayed(run_unit)(str(path), args.units, i, args.steps)
                                        for i in range(args.units))
    wall = time.perf_counter() - begin
    accepted = [r for r in rows if r["error"] is None]
    counts = collections.Counter(r["time_steps"] for r in accepted)
    print(f"scenario {args.scenario}: {args.units} Monte Carlo units, recorded at {args.steps} steps per crank "
          f"revolution, {wall:.1f} s on {args.n_jobs} workers")
    for steps in sorted(counts):
        print(f"  accepted at {steps:6d} time steps per crank revolution: {counts[steps]:4d}")
    print(f"  refused (the finest time step failed the check):   {len(rows) - len(accepted):4d}")
    for r in rows:
        if r["error"] is not None:
            print(f"    unit {r['index']}: {r['error'][:160]}")
    if accepted:
        print("  accepted runs against the quasi-static limit: max |p2p change| %.3f arcsec, max |TE change| "
              "%.3f arcsec" % (max(r["p2p_change"] for r in accepted), max(r["te_change"] for r in accepted)))
    single = [r["seconds"] for r in accepted if r["time_steps"] == args.steps]
    if single:
        base = statistics.median(single)
        mean = statistics.fmean(r["seconds"] for r in rows)
        print(f"  cost: mean {mean:.3f} s per dynamic run, median of single integrations {base:.3f} s: "
              f"{mean / base:.2f}x")


if __name__ == "__main__":
    main()
