"""Throughput of the quasi-static and dynamic solvers at their default resolutions.

For each case (a cam-eccentricity error set, random pin deviations, and the
first LANES Monte Carlo sets of the tight scenario, a tolerance study's batch:
eight different sets, with disc-profile errors and clearances) and each
solver (quasi-static at DEFAULT_QUASISTATIC_STEPS, dynamic at
DEFAULT_DYNAMIC_STEPS) it prints

* the median time per output revolution on one core (in this process, one
  run = build_model + solve, one recorded output revolution; the dynamic run
  also integrates its run-in of 1/8 revolution).  The dynamic solver integrates
  LANES error sets at once (rvmodel.numerics.lanes), as the analyses run it: its runs
  go in lockstep batches of LANES copies of a one-set case, or of the LANES
  sets of the Monte Carlo case, and a revolution costs a batch / LANES; a
  model solved on its own (idle lanes) is printed beside it,
* the throughput (output revolutions per second) with joblib/loky on 1 worker
  and on 2 workers, each worker running a batch of runs after the numba cache
  has been loaded in it (a warm-up run per worker),
* the parallel efficiency: 2-worker throughput / (2 x 1-worker throughput),
* peak memory (ru_maxrss of this process, of each worker, and of the reaped children),
* the plain NumPy/SciPy reference of the quasi-static solve on the same cases
  (``reference_scipy.py``, scipy.optimize.root per angle): the speed ratio and
  the agreement of the metrics,

with the targets beside the figures (>= 100 quasi-static and >= 30 dynamic
revolutions per second on 2 cores, reference / project >= 50x, metrics equal
to 1e-6).  It never asserts on time: it only prints.

    python benchmarks/throughput.py [--quick] [--solver quasistatic|dynamic] [--quasistatic-steps S]
                                    [--dynamic-steps S] [--no-reference]
"""

from __future__ import annotations

import os

# one thread per process, set before numpy / numba are imported (inherited by the workers)
THREAD_VARS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMEXPR_NUM_THREADS",
               "VECLIB_MAXIMUM_THREADS", "BLIS_NUM_THREADS", "NUMBA_NUM_THREADS")
for _var in THREAD_VARS:
    os.environ[_var] = "1"

import argparse  # noqa: E402
import platform  # noqa: E402
import resource  # noqa: E402
import statistics  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

from joblib import Parallel, delayed  # noqa: E402

import rvmodel  # noqa: E402
from rvmodel import ErrorSet, build_model, solve_dynamic, solve_quasistatic, te_metrics  # noqa: E402
from rvmodel.numerics.lanes import LANES  # noqa: E402
from rvmodel.study.design import row_error_set, sample_design  # noqa: E402
from rvmodel.study.scenario import Scenario  # noqa: E402
from rvmodel.solvers import solve_dynamic_batch  # noqa: E402
from rvmodel.solvers.dynamic import DEFAULT_DYNAMIC_STEPS  # noqa: E402
from rvmodel.solvers.quasistatic import DEFAULT_QUASISTATIC_STEPS  # noqa: E402

from reference_scipy import CASES as REFERENCE_CASES, run_case as reference_case, verdict_line  # noqa: E402  (benchmarks/ is on sys.path)

TARGETS = {"quasistatic": 100.0, "dynamic": 30.0}  # output revolutions per second on 2 cores
STEPS = {"quasistatic": DEFAULT_QUASISTATIC_STEPS, "dynamic": DEFAULT_DYNAMIC_STEPS}
SOLVE = {"quasistatic": solve_quasistatic, "dynamic": solve_dynamic}
N_CPUS = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else os.cpu_count()
MONTE_CARLO_SCENARIO = Path(__file__).resolve().parent.parent / "config" / "scenarios" / "tight.yaml"


def monte_carlo_sets(path: Path = MONTE_CARLO_SCENARIO, count: int = LANES) -> list[dict]:
    """The first ``count`` error sets of a scenario's Monte Carlo design, as dicts."""
    scenario = Scenario.from_yaml(path)
    design = sample_design(scenario, "montecarlo").head(count)
    return [row_error_set(scenario, row).to_dict() for _, row in design.iterrows()]


def benchmark_cases() -> dict[str, list[dict]]:
    """Each case's error sets: the reference's one-set cases, and a Monte Carlo batch."""
    cases = {name: [errors] for name, errors in REFERENCE_CASES.items()}
    cases[f"tight Monte Carlo x{LANES}"] = monte_carlo_sets()
    return cases


def one_run(errors: ErrorSet, solver: str, steps: int | None = None):
    """One output revolution: build the model and solve it (default: the solver's default resolution)."""
    return SOLVE[solver](build_model(None, errors), steps_per_crank_rev=steps or STEPS[solver])


def runs_per_call(sets: list, solver: str) -> int:
    """Output revolutions one :func:`batch_run` makes."""
    return LANES if solver == "dynamic" else len(sets)


def batch_run(sets: list[ErrorSet], solver: str, steps: int | None = None):
    """Output revolutions of the sets as the analyses run them: the quasi-static solver one
    model at a time, the dynamic one LANES models in lockstep (the sets repeated to fill
    the lanes).  Returns the first result."""
    steps = steps or STEPS[solver]
    if solver == "dynamic":
        models = [build_model(None, sets[k % len(sets)]) for k in range(LANES)]
        return solve_dynamic_batch(models, steps_per_crank_rev=steps)[0]
    return [one_run(errors, solver, steps) for errors in sets][0]


def _maxrss_mb(who=resource.RUSAGE_SELF) -> float:
    return resource.getrusage(who).ru_maxrss / 1024.0  # KiB on Linux


def _busy_seconds() -> float:
    """CPU time (s) all processes of the machine have used so far (/proc/stat), nan if unavailable."""
    try:
        with open("/proc/stat") as handle:
            fields = handle.readline().split()[1:]
        user, nice, system, _idle, _iowait, irq, softirq, steal = (int(x) for x in fields[:8])
        return (user + nice + system + irq + softirq + steal) / os.sysconf("SC_CLK_TCK")
    except (OSError, ValueError):
        return float("nan")


class ForeignLoad:
    """Cores used by processes other than this benchmark's during a measurement:
    (machine busy time - our CPU time) / wall.  The figures are only meaningful near 0."""

    def __enter__(self):
        self.busy0, self.cpu0, self.wall0 = _busy_seconds(), time.process_time(), time.perf_counter()
        self.ours = 0.0  # add the workers' CPU time here
        return self

    def __exit__(self, *exc):
        wall = time.perf_counter() - self.wall0
        ours = self.ours + time.process_time() - self.cpu0
        self.cores = max(0.0, (_busy_seconds() - self.busy0 - ours) / wall)
        return False


# -- worker side ---------------------------------------------------------------------
def worker_warm_up(pause: float) -> int:
    """Load the numba cache in this worker (both solvers, tiny runs), then hold the
    worker for ``pause`` s so that every worker of the pool gets one warm-up task."""
    model = build_model()
    solve_quasistatic(model, steps_per_crank_rev=4)
    solve_dynamic_batch([model] * LANES, steps_per_crank_rev=16, run_in_revolutions=0.01)
    time.sleep(pause)
    return os.getpid()


def _vm_hwm_mb() -> float:
    """This process's own peak RSS (VmHWM, reset at exec) in MB; nan where /proc is absent."""
    try:
        with open("/proc/self/status") as handle:
            for line in handle:
                if line.startswith("VmHWM:"):
                    return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def worker_batch(errors_dicts: list[dict], solver: str, runs: int, steps: int) -> dict:
    """Run a batch of about ``runs`` output revolutions in this worker (whole batch_run
    calls, at least one); ``runs`` in the answer says how many."""
    sets = [ErrorSet.from_dict(errors) for errors in errors_dicts]
    calls = max(1, runs // runs_per_call(sets, solver))
    cpu0 = time.process_time()
    start = time.perf_counter()
    for _ in range(calls):
        batch_run(sets, solver, steps)
    wall = time.perf_counter() - start
    return {"pid": os.getpid(), "wall": wall, "cpu": time.process_time() - cpu0, "maxrss_mb": _maxrss_mb(),
            "hwm_mb": _vm_hwm_mb(), "threads": os.environ.get("OMP_NUM_THREADS"),
            "runs": calls * runs_per_call(sets, solver)}


# -- parent side ---------------------------------------------------------------------
def warm_pool(parallel: Parallel, n_workers: int) -> set[int]:
    pids: set[int] = set()
    pause = 0.3
    for _ in range(5):
        pids |= set(parallel(delayed(worker_warm_up)(pause) for _ in range(n_workers)))
        if len(pids) >= n_workers:
            break
        pause *= 2
    return pids


def parallel_throughput(parallel: Parallel, n_tasks: int, errors_dicts: list[dict], solver: str, runs: int,
                        repeats: int) -> dict:
    """Output revolutions per second over the wall clock of the whole Parallel call (dispatch
    included), median over repeats; ``n_tasks`` batches go to as many workers of the pool."""
    rates, hwm, maxrss, pids, cpu_share, foreign = [], [], [], set(), [], []
    for _ in range(repeats):
        with ForeignLoad() as load:
            start = time.perf_counter()
            out = parallel(delayed(worker_batch)(errors_dicts, solver, runs, STEPS[solver]) for _ in range(n_tasks))
            wall = time.perf_counter() - start
            load.ours = sum(o["cpu"] for o in out)
        foreign.append(load.cores)
        rates.append(sum(o["runs"] for o in out) / wall)
        cpu_share.append(min(o["cpu"] / o["wall"] for o in out))
        pids |= {o["pid"] for o in out}
        hwm += [o["hwm_mb"] for o in out]
        maxrss += [o["maxrss_mb"] for o in out]
    return {"rate": statistics.median(rates), "rates": rates, "pids": pids, "hwm_mb": max(hwm),
            "maxrss_mb": max(maxrss), "cpu_share": min(cpu_share), "foreign": max(foreign)}


def one_core(sets: list[ErrorSet], solver: str, repeats: int) -> tuple[float, object, float, float]:
    """Median time per revolution run as the analyses run it (batch_run), the first set's
    result, the foreign load, and the median time of the first set solved on its own
    (one_run)."""
    one_run(sets[0], solver)  # warm-up (numba cache)
    times, alone, result = [], [], None
    with ForeignLoad() as load:
        for _ in range(repeats):
            start = time.perf_counter()
            result = batch_run(sets, solver)
            times.append((time.perf_counter() - start) / runs_per_call(sets, solver))
            start = time.perf_counter()
            one_run(sets[0], solver)
            alone.append(time.perf_counter() - start)
    return statistics.median(times), result, load.cores, statistics.median(alone)


def main():
    parser = argparse.ArgumentParser(description="Solver throughput (prints figures, never asserts).")
    parser.add_argument("--quick", action="store_true", help="fewer repeats and smaller batches")
    parser.add_argument("--quasistatic-steps", type=int, default=DEFAULT_QUASISTATIC_STEPS,
                        help="steps per crank revolution of the quasi-static runs (default: the solver's default)")
    parser.add_argument("--dynamic-steps", type=int, default=DEFAULT_DYNAMIC_STEPS,
                        help="steps per crank revolution of the dynamic runs (default: the solver's default)")
    parser.add_argument("--solver", choices=sorted(SOLVE), default=None,
                        help="measure this solver only (default: both)")
    parser.add_argument("--no-reference", action="store_true",
                        help="skip the NumPy/SciPy reference of the quasi-static solve (reference_scipy.py)")
    args = parser.parse_args()
    STEPS.update(quasistatic=args.quasistatic_steps, dynamic=args.dynamic_steps)
    solvers = [args.solver] if args.solver else list(SOLVE)
    at_defaults = STEPS == {"quasistatic": DEFAULT_QUASISTATIC_STEPS, "dynamic": DEFAULT_DYNAMIC_STEPS}
    if args.quick:
        repeats_1 = {"quasistatic": 5, "dynamic": 2}
        batch = {"quasistatic": 10, "dynamic": LANES}
        par_repeats = 1
    else:
        repeats_1 = {"quasistatic": 15, "dynamic": 5}
        batch = {"quasistatic": 40, "dynamic": 4 * LANES}  # runs per worker task: dispatch stays small
        par_repeats = 3

    t_start = time.perf_counter()
    print(f"rvmodel {rvmodel.__version__}, Python {platform.python_version()}, {platform.machine()}, "
          f"{os.cpu_count()} CPUs visible, affinity {len(os.sched_getaffinity(0))}; "
          f"{', '.join(f'{v}=1' for v in THREAD_VARS[:3])}, ...")
    print(f"resolution: quasi-static {STEPS['quasistatic']} and dynamic {STEPS['dynamic']} steps per crank "
          f"revolution; one run = build_model + solve = one recorded output revolution "
          f"(the dynamic run also integrates 1/8 revolution of run-in)")
    print(f"mode: {'quick' if args.quick else 'full'}; 1-core repeats {repeats_1}, "
          f"runs per worker per batch {batch}, batches per figure {par_repeats}")

    # 1 core, in process
    single = {}
    contention = 0.0  # cores short: foreign load + cores we use - cores of the machine
    print(f"load average before start: {os.getloadavg()[0]:.2f}")
    cases = benchmark_cases()
    for name, errors_dicts in cases.items():
        sets = [ErrorSet.from_dict(errors) for errors in errors_dicts]
        for solver in solvers:
            median, result, foreign, alone = one_core(sets, solver, repeats_1[solver])
            m = te_metrics(result.te)
            single[name, solver] = median
            print(f"  1 core  {name:22s} {solver:11s}: {median * 1e3:8.1f} ms per revolution "
                  f"({1 / median:6.2f} rev/s); {result.te.size} steps recorded, integrated at "
                  f"{result.time_steps_per_crank_rev} per crank revolution, mean Newton iterations "
                  f"{result.newton_iterations.mean():.2f}, TE p2p {m['te_p2p_arcsec']:.4f} arcsec"
                  + (" (first set)" if len(sets) > 1 else "") + f"; foreign load {foreign:.2f} cores"
                  + (f"; in lockstep batches of {LANES} (one model on its own: {alone * 1e3:.1f} ms)"
                     if solver == "dynamic" else ""))
            contention = max(contention, foreign + 1 - N_CPUS)

    # one loky pool of 2 workers: the 1-worker figure sends one batch (the other worker idles),
    # the 2-worker figure one batch to each worker (joblib would run n_jobs=1 in this process)
    parallel_figures = {}
    with Parallel(n_jobs=2, backend="loky") as parallel:
        pids = warm_pool(parallel, 2)
        print(f"  loky pool (n_jobs=2): numba cache loaded in workers {sorted(pids)}")
        for name, errors_dicts in cases.items():
            for solver in solvers:
                for n_tasks in (1, 2):
                    fig = parallel_throughput(parallel, n_tasks, errors_dicts, solver, batch[solver], par_repeats)
                    parallel_figures[n_tasks, name, solver] = fig
                    print(f"  {n_tasks} worker{'s' if n_tasks > 1 else ' '} {name:22s} {solver:11s}: "
                          f"{fig['rate']:7.2f} rev/s (batches: {', '.join(f'{r:.2f}' for r in fig['rates'])}; "
                          f"lowest worker CPU/wall {fig['cpu_share']:.0%}; foreign load {fig['foreign']:.2f} cores; "
                          f"worker VmHWM {fig['hwm_mb']:.0f} MB)")
                    contention = max(contention, fig["foreign"] + n_tasks - N_CPUS)

    # shut the reusable loky executor down so that its workers are reaped (RUSAGE_CHILDREN)
    try:
        from joblib.externals.loky import get_reusable_executor
        get_reusable_executor().shutdown(wait=True)
    except Exception as exc:  # pragma: no cover - informative only
        print(f"  (could not shut the loky executor down: {exc})")

    print("\nsummary (targets are on 2 cores)")
    print(f"{'case':22s} {'solver':11s} {'1 core ms/rev':>13s} {'1 core rev/s':>12s} {'1 worker rev/s':>14s} "
          f"{'2 workers rev/s':>15s} {'efficiency':>10s} {'target rev/s':>12s}  verdict")
    for name in cases:
        for solver in solvers:
            t1 = single[name, solver]
            r1 = parallel_figures[1, name, solver]["rate"]
            r2 = parallel_figures[2, name, solver]["rate"]
            eff = r2 / (2 * r1)
            target = TARGETS[solver]
            print(f"{name:22s} {solver:11s} {t1 * 1e3:13.1f} {1 / t1:12.2f} {r1:14.2f} {r2:15.2f} {eff:10.1%} "
                  f"{target:12.0f}  {'PASS' if r2 >= target else 'BELOW'} ({r2 / target:.2f} x target)"
                  + ("" if at_defaults else f"  [at {STEPS[solver]} steps per crank revolution, not the default]"))
    print("efficiency = 2-worker throughput / (2 x 1-worker throughput), both in the same loky pool; "
          "against the in-process 1-core figure it is "
          + ", ".join(f"{n.split()[0]}/{s[:5]} {parallel_figures[2, n, s]['rate'] / (2 / single[n, s]):.0%}"
                      for n in cases for s in solvers))
    worker_hwm = max(f["hwm_mb"] for f in parallel_figures.values())
    worker_maxrss = max(f["maxrss_mb"] for f in parallel_figures.values())
    print(f"peak memory: this process ru_maxrss {_maxrss_mb():.0f} MB (VmHWM {_vm_hwm_mb():.0f} MB); "
          f"children (reaped loky workers) ru_maxrss {_maxrss_mb(resource.RUSAGE_CHILDREN):.0f} MB; "
          f"largest worker's own VmHWM {worker_hwm:.0f} MB (its ru_maxrss {worker_maxrss:.0f} MB "
          f"carries the parent's high-water mark over fork+exec)")
    if contention > 0.1:
        print(f"WARNING: other processes competed for the cores (up to {contention:.2f} cores short, see "
              f"'foreign load'): the affected figures are too slow and the parallel efficiency may be "
              f"understated; rerun on an idle machine")
    else:
        print(f"no measurement was short of cores (foreign load + our cores <= {N_CPUS} + 0.1)")

    if not args.no_reference:
        # the same cases through the plain NumPy/SciPy residual (benchmarks/reference_scipy.py)
        print("\nreference: the quasi-static solve again with a NumPy residual and scipy.optimize.root per angle")
        verdicts = [(name, *reference_case(name, errors_dict, STEPS["quasistatic"], "hybr",
                                           repeats=1 if args.quick else 3, project_repeats=7))
                    for name, errors_dict in REFERENCE_CASES.items()]
        for name, ratio, worst in verdicts:
            print(verdict_line(name, ratio, worst))
    print(f"total benchmark time {time.perf_counter() - t_start:.0f} s")


if __name__ == "__main__":
    main()
