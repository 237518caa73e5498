"""Benchmarks of the decision analyses on the source study (config/scenarios/source_study.yaml).

Prints its figures.  The model runs of ``sobol`` (the 12,288 Saltelli runs and the surrogate's
own 1,152 + 76) are kept under ``results/benchmarks/decide/`` (not in git), keyed by the
scenario's hash and the design, so that a second run, or a study of the surrogate on the same
runs, does not pay for them again; ``--fresh`` runs them anew.

``sobol``       the surrogate's ST against SALib's N = 1,024 intervals (12,288 runs), the
                surrogate fitted on its own Saltelli design of 96 blocks (1,152 runs, seeded
                apart from SALib's), which also corrects its indices, and validated on 76 fresh
                runs (a tenth of SALib's in all);
``ppm``         a limit on te_p2p at the surrogate's 1 - 1e-4 quantile (the model's tail is
                lighter: 34-49 ppm on two seeds, CoV 0.16-0.19), its probability by importance
                sampling of the true model (3,000 runs), centred as the workflow's rule centres
                it: CoV and runs;
``allocation``  ten error types to 99.73 %, the verification's rounds and its crude check included:
                the summary and the wall time.

Usage: ``python benchmarks/decide_benchmarks.py [sobol] [ppm] [allocation] [--jobs 2]``
(all three by default; ``sobol`` is the heavy one, about 13,500 runs), at 32 steps per crank
revolution.
"""

from __future__ import annotations

import argparse
import hashlib
import time
from pathlib import Path

import numpy as np
import pandas as pd

from rvmodel.io.tables import atomic_write, scenario_hash
from rvmodel.study import decide
from rvmodel.methods import surrogate as pce
from rvmodel.study.design import sample_design
from rvmodel.study.globalsa import sobol_indices
from rvmodel.study.runner import evaluate_design
from rvmodel.study.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]


STEPS = 32   # the default run's resolution (max |TE| converged to 2e-4 from 16 steps)


def source_study(**changes) -> Scenario:
    """The source study at STEPS steps per crank revolution."""
    scenario = Scenario.from_yaml(ROOT / "config" / "scenarios" / "source_study.yaml")
    return scenario.replaced(solver={"name": "quasistatic", "steps_per_crank_rev": STEPS}, **changes)


CACHE = ROOT / "results" / "benchmarks" / "decide"
FRESH = False   # --fresh: do not read the cache
# the scenario's keys that change a model run
RUN_KEYS = ("error_types", "operating", "solver", "cam_missing_phase_deg", "readings")


def cached_evaluation(scenario, design, name: str, jobs: int) -> pd.DataFrame:
    """``evaluate_design(scenario, design)``, read from CACHE when the same model and design were
    run before (the file's name carries both hashes), written there otherwise.  The model's hash
    leaves out the sections that do not change a run (samplers, decisions: the design has them)."""
    model = {k: v for k, v in scenario.to_dict().items() if k in RUN_KEYS}
    design_hash = hashlib.sha256(pd.util.hash_pandas_object(design, index=False).to_numpy().tobytes()).hexdigest()
    path = CACHE / f"{name}_{scenario_hash(model)[:12]}_{design_hash[:12]}.parquet"
    if path.exists() and not FRESH:
        print(f"{name}: {len(design):,} runs read from {path.relative_to(ROOT)}", flush=True)
        return pd.read_parquet(path)
    start = time.perf_counter()
    results = evaluate_design(scenario, design, n_jobs=jobs)
    print(f"{name}: {len(design):,} runs in {time.perf_counter() - start:.0f} s", flush=True)
    atomic_write(path, lambda handle: results.to_parquet(handle, index=False))
    return results


def surrogate_runs(scenario, jobs, _cache={}):
    """1,228 fresh random runs: 1,000 to fit, 228 to validate (run once per process)."""
    if "runs" not in _cache:
        design = sample_design(scenario.replaced(montecarlo={"n_samples": 1228},
                                                 seeds={"sobol": 1, "montecarlo": 101}), "montecarlo")
        _cache["runs"] = design, cached_evaluation(scenario, design, "surrogate", jobs)
    return _cache["runs"]


def surrogate_fit(scenario, jobs):
    design, results = surrogate_runs(scenario, jobs)
    train, test = design.iloc[:1000], design.iloc[1000:]
    chaoses, table = decide.fit_surrogates(scenario, train, results, test, results)
    return chaoses, table, train, results


#: the surrogate's own Saltelli design for ``sobol``: this many blocks of (types + 2) runs, of a
#: design seeded apart from SALib's; with the first VALIDATION runs of surrogate_runs, a tenth of
#: SALib's 12,288 runs (96 x 12 + 76 = 1,228)
BLOCKS, VALIDATION = 96, 76


def bench_sobol(jobs):
    scenario = source_study(sobol={"n_base": 1024, "n_resamples": 1000})
    types = list(scenario.error_types)
    own = sample_design(scenario.replaced(sobol={"n_base": 128}, seeds={"sobol": 1}), "sobol")
    train = own.iloc[:BLOCKS * (len(types) + 2)]
    train_results = cached_evaluation(scenario, train, "surrogate_saltelli", jobs)
    mc_design, mc_results = surrogate_runs(scenario, jobs)
    test = mc_design.iloc[:VALIDATION]
    chaoses, table = decide.fit_surrogates(scenario, train, train_results, test, mc_results)
    print(table.to_string(index=False))
    saltelli = sample_design(scenario, "sobol")
    indices, _ = sobol_indices(scenario, saltelli, cached_evaluation(scenario, saltelli, "salib", jobs))
    sobol = decide.surrogate_tables(scenario, chaoses, train, train_results, indices)
    low, high = sobol["salib_st"] - sobol["salib_st_conf"], sobol["salib_st"] + sobol["salib_st_conf"]
    sobol["inside"] = (sobol["st"] >= low) & (sobol["st"] <= high)
    sobol["inside_corrected"] = (sobol["st_corrected"] >= low) & (sobol["st_corrected"] <= high)
    sobol["covers"] = (sobol["st_corrected_low"] <= sobol["salib_st"]) & (sobol["salib_st"] <= sobol["st_corrected_high"])
    sobol["overlap_corrected"] = (sobol["st_corrected_low"] <= high) & (low <= sobol["st_corrected_high"])
    # the reading docs/analyses.md gives: the chaos' ST, the corrected one where the chaos screened the type
    read = sobol["st_corrected"].where(sobol["screened"], sobol["st"])
    sobol["inside_read"] = (read >= low) & (read <= high)
    print(sobol[["error_type", "metric", "s1", "st", "st_low", "st_high", "st_corrected", "st_corrected_low",
                 "st_corrected_high", "salib_s1", "salib_st", "salib_st_conf", "screened", "inside",
                 "inside_corrected", "covers"]].to_string(index=False))
    for metric, chaos in chaoses.items():
        if metric in ("te_max_abs_arcsec", "te_p2p_arcsec"):
            interacting = (chaos.multi_indices > 0).sum(axis=1) > 1
            kept = [types[i] for i in np.flatnonzero(chaos.multi_indices[interacting].any(axis=0))]
            print(f"{metric}: degree {chaos.degree}, {len(chaos.coefficients)} terms, interactions among {kept}")

    def names(mask):
        return ", ".join(sobol.loc[mask, "error_type"] + "/" + sobol.loc[mask, "metric"]) or "none"

    runs = len(train) + len(test)
    print(f"runs: {runs} for the surrogate ({len(train)} in {BLOCKS} Saltelli blocks to fit and correct, "
          f"{len(test)} to validate), {len(saltelli)} for SALib")
    for column, what in (("inside", "chaos' ST inside SALib's interval"),
                         ("inside_corrected", "corrected ST inside SALib's interval"),
                         ("inside_read", "chaos' ST (corrected where screened) inside SALib's interval"),
                         ("covers", "corrected interval covering SALib's ST"),
                         ("overlap_corrected", "corrected interval overlapping SALib's")):
        print(f"{what}: {int(sobol[column].sum())} of {len(sobol)} (not: {names(~sobol[column])})")


def bench_ppm(jobs):
    scenario = source_study()
    chaoses, validation, _, _ = surrogate_fit(scenario, jobs)
    print(validation.to_string(index=False))
    runs = 1228   # the surrogate's fit and validation
    scipy_marginals, _ = decide.input_marginals(scenario)
    rng = np.random.default_rng(7)
    x = np.column_stack([m.rvs(size=2_000_000, random_state=rng) for m in scipy_marginals])
    limit = float(np.quantile(pce.evaluate_chaos(chaoses["te_p2p_arcsec"], x), 1 - 1e-4))
    scenario = scenario.replaced(spec_limit_arcsec=round(limit, 2), rare_event={"n_samples": 3000, "seed": 5})
    start = time.perf_counter()
    # as the workflow's rule does: centred also where the surrogate may err (its validation)
    table = decide.rare_event_yield(scenario, chaoses, None, n_jobs=jobs, surrogate_table=validation)
    runs += 3000
    row = table.set_index("metric").loc["te_p2p_arcsec"]
    print(f"limit te_p2p <= {scenario.spec_limit_arcsec:g} arcsec (surrogate's 1 - 1e-4 quantile): "
          f"{row['out_of_spec_ppm']:.3g} ppm [{row['out_of_spec_low_ppm']:.3g}, {row['out_of_spec_high_ppm']:.3g}], "
          f"CoV {row['cov']:.3f}, beta {row['beta_form']:.3f}, {runs} model runs in all "
          f"({time.perf_counter() - start:.0f} s for the 3,000 sampled)")


def bench_allocation(jobs):
    scenario = source_study()
    start = time.perf_counter()
    design = decide.allocation_design(scenario)
    results = evaluate_design(scenario, design, n_jobs=jobs)
    table, path, surrogate_table, summary = decide.allocate_tolerances(scenario, design, results, n_jobs=jobs)
    elapsed = time.perf_counter() - start
    print(surrogate_table.to_string(index=False))
    print(table.to_string(index=False))
    print({k: v for k, v in summary.items()})
    print(f"allocation of {len(table)} error types, {len(design)} + {summary['verified_runs']} runs, "
          f"{len(path)} iterates: {elapsed:.0f} s on {jobs} worker(s)")


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("parts", nargs="*", help="sobol, ppm and/or allocation (default: all three)")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--fresh", action="store_true", help="run the model again rather than read the cache")
    args = parser.parse_args()
    global FRESH
    FRESH = args.fresh
    args.parts = args.parts or ["sobol", "ppm", "allocation"]
    unknown = sorted(set(args.parts) - {"sobol", "ppm", "allocation"})
    if unknown:
        parser.error(f"parts: unknown {unknown}; expected sobol, ppm, allocation")
    # the heavy one last
    if "ppm" in args.parts:
        bench_ppm(args.jobs)
    if "allocation" in args.parts:
        bench_allocation(args.jobs)
    if "sobol" in args.parts:
        bench_sobol(args.jobs)


if __name__ == "__main__":
    pd.set_option("display.width", 200)
    main()
