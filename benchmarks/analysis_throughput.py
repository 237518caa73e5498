"""Throughput of the analyses on this machine (issue 3's targets), printed, never asserted.

* the source's whole local study: 10 error types x 30 magnitudes with the
  five-point stencil (here 7 runs per point: the h and h/2 stencils share
  e +- h, plus the centre for the kink check), target < 60 s on 2 cores for the
  source's 1,200 runs;
* a Sobol design with N = 1024 on the 10 types without second order
  (12,288 runs), target < 5 min on 2 cores;
* runs per second, and the parallel efficiency of 2 workers against 1.

    python benchmarks/analysis_throughput.py [--steps 64] [--quick]
"""

import argparse
import time

from rvmodel.study.design import sample_design
from rvmodel.study.local import local_sensitivity
from rvmodel.study.runner import evaluate_design
from rvmodel.study.scenario import Scenario


def timed(label, runs, function):
    start = time.perf_counter()
    function()
    elapsed = time.perf_counter() - start
    print(f"  {label:52s} {runs:6d} runs {elapsed:8.1f} s  {runs / elapsed:7.1f} runs/s")
    return elapsed, runs / elapsed


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--steps", type=int, default=64, help="steps per crank revolution")
    parser.add_argument("--quick", action="store_true", help="smaller designs (a smoke run)")
    args = parser.parse_args()
    num = 6 if args.quick else 30
    n_base = 128 if args.quick else 1024
    scenario = Scenario.from_yaml("config/scenarios/source_study.yaml").replaced(
        solver={"name": "quasistatic", "steps_per_crank_rev": args.steps},
        local={"magnitudes_um": {"start": 0.5, "stop": 15.0, "num": num}, "nominal": False},
        sobol={"n_base": n_base})
    print(f"source study, quasi-static solver at {args.steps} steps per crank revolution")
    local_runs = 10 * num * 7
    t_local, _ = timed(f"local study, 10 types x {num} magnitudes, 2 workers", local_runs,
                       lambda: local_sensitivity(scenario, n_jobs=2))
    print(f"    the source's 1,200-run study would take {t_local * 1200 / local_runs:.1f} s (target < 60 s)")
    design = sample_design(scenario, "sobol")
    _, rate2 = timed(f"Sobol design N = {n_base}, 2 workers", len(design),
                     lambda: evaluate_design(scenario, design, n_jobs=2))
    print(f"    N = 1024 (12,288 runs) would take {12288 / rate2:.0f} s (target < 300 s)")
    subset = design.head(max(len(design) // 8, 256))
    _, rate1 = timed("Sobol subset, 1 worker", len(subset), lambda: evaluate_design(scenario, subset, n_jobs=1))
    _, rate2s = timed("Sobol subset, 2 workers", len(subset), lambda: evaluate_design(scenario, subset, n_jobs=2))
    print(f"  parallel efficiency of 2 workers against 1: {rate2s / (2 * rate1):.0%} "
          "(the 2-worker figure includes the loky pool start-up)")


if __name__ == "__main__":
    main()
