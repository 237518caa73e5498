"""Deciding tolerances for a scenario: surrogates, yield at ppm on the true model, allocation.

The reducer-specific glue of three model-agnostic methods
(:mod:`~rvmodel.methods.surrogate`, :mod:`~rvmodel.methods.rare_event`,
:mod:`~rvmodel.methods.allocation`); docs/analyses.md says how to read
their tables.

Surrogate (:func:`fit_surrogates`, :func:`surrogate_tables`).  Per metric (the
two TE metrics and every limited column), a polynomial chaos in the
scenario's design inputs (one per pattern-mode type, the per-element values
and phases of unit-mode types), fitted on the Saltelli design's runs (every
row of it is a draw of the inputs' joint distribution, so they serve as a
regression design at no extra cost) and validated on the Monte Carlo runs,
which it did not see.  Its Sobol' indices per error type (grouped over a
type's inputs) sit beside SALib's, each with its interval; ``disagree`` where
the two intervals of ST do not overlap (and the two differ by more than 0.01).

Yield at ppm (:func:`rare_event_yield`).  For each limit, FORM on the
surrogate finds the design point in standard space; the true model is then
run on an importance sample around the design points (one sample for all
limits, so the joint probability comes with them) and each probability is
given with its coefficient of variation, interval, ppm and the equivalent
Cpk; beside it, the crude estimate of the scenario's Monte Carlo runs with
its exact interval.  A run that fails to converge counts as out of spec
(conservative) and is counted in ``n_failed_runs``.

Allocation (:func:`allocate_tolerances`).  Each error type's distribution is
scaled about zero by a factor ``s`` (its width times ``s``).  A surrogate
valid over the whole range of scales is fitted on a new design in which each
row draws its own scale per type, log-uniform in
``[min_scale, max_scale]``, and values from the type's distribution times
that scale (the Sobol' design only covers ``s = 1``); its measure is the
widest distribution.  The least-cost scales meeting the target are found on
it (:func:`rvmodel.methods.allocation.allocate`, failure probability of a
fixed-seed sample), then verified on the true model by importance sampling
at the allocated widths.  Where the verified probability exceeds the target
(the surrogate optimistic in the tail), the surrogate's target is lowered by
the ratio of predicted to verified probability and the answer verified again,
at most ``max_corrections`` times
(:func:`rvmodel.methods.allocation.allocate_verified`; ``surrogate_target_yield``
and ``rounds`` in the summary).

Example
-------
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> scenario = Scenario.from_dict(EXAMPLE_SCENARIO)
>>> [round(w, 3) for w in current_widths_um(scenario)]
[10.0, 10.0, 10.0, 9.0]
>>> scaled_scenario(scenario, [2.0, 1.0, 1.0, 1.0]).error_types["cam_eccentricity"].distribution.high
20.0
"""

from __future__ import annotations

import math
import warnings

import numpy as np
import pandas as pd
from scipy import stats

from rvmodel.methods import surrogate as pce
from rvmodel.methods.allocation import allocate_verified, meets_target, smoothed_probability
from rvmodel.study.catalogue import ERROR_TYPES
from rvmodel.study.design import design_inputs
from rvmodel.study.montecarlo import JOINT, conforming
from rvmodel.methods.rare_event import equivalent_cpk, form, importance_sampling, probability_interval, to_physical
from rvmodel.methods.tolerance import binomial_interval

__all__ = ["SURROGATE_COLUMNS", "SURROGATE_SOBOL_COLUMNS", "RARE_EVENT_COLUMNS", "ALLOCATION_COLUMNS",
           "ALLOCATION_PATH_COLUMNS", "surrogate_metrics", "input_marginals", "fit_surrogates", "surrogate_tables",
           "limit_margins", "rare_event_yield", "surrogate_training_runs", "current_widths_um", "scaled_scenario",
           "allocation_design",
           "allocate_tolerances", "settings"]

SURROGATE_COLUMNS = ["metric", "degree", "q_norm", "n_terms", "n_train", "n_test", "loo_q2", "q2", "rmse",
                     "max_abs_error"]
SURROGATE_SOBOL_COLUMNS = ["error_type", "label", "metric", "s1", "s1_low", "s1_high", "st", "st_low", "st_high",
                           "s1_corrected", "s1_corrected_low", "s1_corrected_high", "st_corrected",
                           "st_corrected_low", "st_corrected_high",
                           "salib_s1", "salib_s1_conf", "salib_st", "salib_st_conf", "screened", "disagree"]
RARE_EVENT_COLUMNS = ["metric", "lower_limit", "upper_limit", "beta_form", "n_runs", "n_failed_runs", "n_out_of_spec",
                      "probability", "cov", "probability_low", "probability_high", "out_of_spec_ppm",
                      "out_of_spec_low_ppm", "out_of_spec_high_ppm", "cpk_equivalent", "cpk_equivalent_low",
                      "cpk_equivalent_high", "crude_n_runs", "crude_out_of_spec_ppm", "crude_low_ppm",
                      "crude_high_ppm", "consistent"]
ALLOCATION_COLUMNS = ["error_type", "label", "current_width_um", "allocated_width_um", "scale", "cost_weight"]
ALLOCATION_PATH_COLUMNS = ["iteration", "relative_cost", "predicted_yield_pct"]

_PHASE = stats.uniform(0.0, 360.0)
# total indices this close agree whatever their intervals (two estimates of a negligible type)
_NEGLIGIBLE_ST = 0.01
_TE_METRICS = ("te_max_abs_arcsec", "te_p2p_arcsec")


def settings(scenario, name: str) -> dict:
    """A decision section of the scenario, its defaults where the scenario has none."""
    from rvmodel.study.scenario import DECIDE_DEFAULTS
    section = getattr(scenario, name)
    return dict(DECIDE_DEFAULTS[name]) if section is None else section


def surrogate_metrics(scenario) -> list[str]:
    """The metric columns with a surrogate: the two TE metrics, then every limited column."""
    return list(dict.fromkeys([*_TE_METRICS, *scenario.limits]))


def input_marginals(scenario) -> tuple[list, list]:
    """Per design input (design column order): the scipy and the OpenTURNS marginal."""
    import openturns as ot
    scipy_marginals, ot_marginals = [], []
    for name, type_id in design_inputs(scenario):
        if name.endswith("_phase_deg"):
            scipy_marginals.append(_PHASE)
            ot_marginals.append(ot.Uniform(0.0, 360.0))
            continue
        d = scenario.error_types[type_id].distribution
        scipy_marginals.append(d.scipy())
        ot_marginals.append({"uniform": lambda: ot.Uniform(d.low, d.high), "normal": lambda: ot.Normal(d.mean, d.sd),
                             "truncnorm": lambda: ot.TruncatedNormal(d.mean, d.sd, d.low, d.high)}[d.kind]())
    return scipy_marginals, ot_marginals


def _groups(scenario) -> list[list[int]]:
    """Columns of each error type's inputs, in scenario order."""
    types = [t for _, t in design_inputs(scenario)]
    return [[i for i, t in enumerate(types) if t == type_id] for type_id in scenario.error_types]


def _inputs(scenario, design: pd.DataFrame) -> np.ndarray:
    names = [name for name, _ in design_inputs(scenario)]
    missing = [n for n in names if n not in design.columns]
    if missing:
        raise ValueError(f"design: missing input columns {missing[:3]}")
    return design[names].to_numpy(dtype=float)


def _paired(design, results, metric):
    merged = design[["sample_id"]].merge(results, on="sample_id", how="left", validate="one_to_one")
    if metric not in merged.columns:
        raise ValueError(f"results: missing column {metric!r}")
    y = merged[metric].to_numpy(dtype=float)
    return np.isfinite(y), y


def surrogate_training_runs(scenario, design: pd.DataFrame, results: pd.DataFrame):
    """The runs of the Saltelli design the surrogate is fitted on: its first ``surrogate.fit_blocks``
    base points (each a block of types + 2 consecutive rows), or all of them (0).

    A chaos of degree 4 in ten types has 1,001 terms: its least-squares fits on all of a
    paper-scale design (12,288 runs) cost minutes each, and the bootstrap refits it a hundred
    times.  benchmarks/decide_benchmarks.py fits it on 96 blocks (1,152 runs), under a tenth of
    such a design, and compares its indices with SALib's on the whole (docs/analyses.md)."""
    blocks = settings(scenario, "surrogate")["fit_blocks"]
    if blocks == 0:
        return design, results
    design = design.iloc[:blocks * (len(scenario.error_types) + 2)]
    return design, results[results["sample_id"].isin(design["sample_id"])]


def fit_surrogates(scenario, train_design, train_results, test_design, test_results,
                   marginals=None) -> tuple[dict, pd.DataFrame]:
    """Per metric of :func:`surrogate_metrics`: the chaos chosen by leave-one-out on the training
    runs, validated on the test runs.  Returns ``({metric: Chaos}, table)`` with the table's
    columns :data:`SURROGATE_COLUMNS` (``rmse`` and ``max_abs_error`` in the metric's unit).

    Failed runs (NaN) are left out of both sets."""
    options = settings(scenario, "surrogate")
    marginals = input_marginals(scenario)[1] if marginals is None else marginals
    x_train, x_test = _inputs(scenario, train_design), _inputs(scenario, test_design)
    chaoses, rows = {}, []
    for metric in surrogate_metrics(scenario):
        ok_train, y_train = _paired(train_design, train_results, metric)
        ok_test, y_test = _paired(test_design, test_results, metric)
        chaos = pce.select_chaos(x_train[ok_train], y_train[ok_train], marginals, options["max_degree"],
                                 options["q_norm"])
        check = pce.validate(y_test[ok_test], pce.evaluate_chaos(chaos, x_test[ok_test]))
        chaoses[metric] = chaos
        rows.append({"metric": metric, "degree": chaos.degree, "q_norm": chaos.q_norm,
                     "n_terms": len(chaos.coefficients), "n_train": int(ok_train.sum()), "n_test": int(ok_test.sum()),
                     "loo_q2": chaos.loo_q2, **check})
    return chaoses, pd.DataFrame(rows, columns=SURROGATE_COLUMNS)


def surrogate_tables(scenario, chaoses: dict, train_design, train_results, salib_indices: pd.DataFrame) -> pd.DataFrame:
    """The surrogate's S1 and ST per error type and TE metric, with bootstrap intervals, beside
    SALib's (columns :data:`SURROGATE_SOBOL_COLUMNS`); ``disagree`` where the ST intervals do
    not overlap and the two ST differ by more than 0.01.

    ``train_design`` is the Saltelli design the chaoses were fitted on: the ``*_corrected``
    columns are the model's indices with the chaos as control variate on it
    (:func:`rvmodel.methods.surrogate.pick_freeze_sobol`), NaN where a run failed (as SALib's).
    ``screened`` where the chaos keeps the type to its main effect (its ST is its S1): read
    ``st_corrected`` there."""
    options = settings(scenario, "surrogate")
    x = _inputs(scenario, train_design)
    groups = _groups(scenario)
    rows = []
    for metric in _TE_METRICS:
        chaos = chaoses[metric]
        ok, y = _paired(train_design, train_results, metric)
        s1, st = pce.chaos_sobol(chaos, groups)
        bands = pce.bootstrap_sobol(chaos, x[ok], y[ok], groups, options["n_bootstrap"], options["seed"],
                                    options["conf_level"])
        # the model's indices, the chaos as control variate; none where a run failed (as SALib)
        corrected = dict.fromkeys(["s1", "s1_low", "s1_high", "st", "st_low", "st_high"], np.full(len(groups), np.nan))
        if ok.all():
            blocks = len(y) // (len(groups) + 2)
            corrected = pce.pick_freeze_sobol(chaos, x, y, groups, n_folds=min(10, blocks),
                                              n_bootstrap=options["n_bootstrap"], seed=options["seed"],
                                              conf_level=options["conf_level"])
        # a type is screened where the chaos has no term joining its inputs to others': its
        # ST is then its S1, and whatever it does through interactions is in the residual
        active = chaos.multi_indices > 0
        screened = [not np.any(active[:, g].any(axis=1) & np.delete(active, g, axis=1).any(axis=1)) for g in groups]
        salib = salib_indices[salib_indices["metric"] == metric.removesuffix("_arcsec")].set_index("error_type")
        for i, type_id in enumerate(scenario.error_types):
            ref = salib.loc[type_id]
            overlap = (bands["st_low"][i] <= ref["st"] + ref["st_conf"]) and (ref["st"] - ref["st_conf"] <= bands["st_high"][i])
            overlap = overlap or abs(st[i] - ref["st"]) <= _NEGLIGIBLE_ST
            rows.append({"error_type": type_id, "label": ERROR_TYPES[type_id].label,
                         "metric": metric.removesuffix("_arcsec"), "s1": s1[i], "s1_low": bands["s1_low"][i],
                         "s1_high": bands["s1_high"][i], "st": st[i], "st_low": bands["st_low"][i],
                         "st_high": bands["st_high"][i],
                         "s1_corrected": corrected["s1"][i], "s1_corrected_low": corrected["s1_low"][i],
                         "s1_corrected_high": corrected["s1_high"][i], "st_corrected": corrected["st"][i],
                         "st_corrected_low": corrected["st_low"][i], "st_corrected_high": corrected["st_high"][i],
                         "salib_s1": ref["s1"], "salib_s1_conf": ref["s1_conf"],
                         "salib_st": ref["st"], "salib_st_conf": ref["st_conf"], "screened": bool(screened[i]),
                         "disagree": not overlap})
    return pd.DataFrame(rows, columns=SURROGATE_SOBOL_COLUMNS)


def limit_margins(limits, values: dict, derivatives: dict | None = None):
    """Margins (n, k) by which each value exceeds each limit, relative to the limit:
    ``(m - U) / |U|`` above an upper limit, ``(L - m) / |L|`` below a lower one (the larger if
    both); positive where the limit fails.  ``values`` maps metric column to an array.

    With ``derivatives`` (metric column to an (n, p) array of the value's derivatives in p
    parameters), returns ``(margins, gradients)``, the gradients (n, k, p) of the margins."""
    columns, gradients = [], []
    for limit in limits.values():
        m = np.asarray(values[limit.metric], dtype=float)
        dm = None if derivatives is None else np.asarray(derivatives[limit.metric], dtype=float)
        sides = []
        if limit.upper is not None:
            sides.append(((m - limit.upper) / (abs(limit.upper) or 1.0), 1.0 / (abs(limit.upper) or 1.0)))
        if limit.lower is not None:
            sides.append(((limit.lower - m) / (abs(limit.lower) or 1.0), -1.0 / (abs(limit.lower) or 1.0)))
        margins = np.array([margin for margin, _ in sides])
        columns.append(margins.max(axis=0))
        if dm is not None:
            factor = np.array([f for _, f in sides])[margins.argmax(axis=0)]
            gradients.append(factor[:, None] * dm)
    if derivatives is None:
        return np.column_stack(columns)
    return np.column_stack(columns), np.stack(gradients, axis=1)


def _surrogate_margins(chaoses, limits, x) -> np.ndarray:
    return limit_margins(limits, {limit.metric: pce.evaluate_chaos(chaoses[limit.metric], x)
                                  for limit in limits.values()})


#: The largest coefficient of variation of a verified estimate that the allocation corrects on.
ACTIONABLE_COV = 0.5
#: The least smoothing of a unit's pass/fail on the surrogate: 0.5 % of the limit.
LEAST_BANDWIDTH = 0.005
#: The importance sample of the true model is centred at the surrogate's design points, and
#: also at those of each limit lowered by this many of the surrogate's test errors: where
#: the surrogate errs, the units that fail are not all near its own design point.
DOUBT_ERRORS = 2.0


def _error_bandwidths(limits, surrogate_table: pd.DataFrame, surrogate_error: bool) -> np.ndarray:
    """Per limit, the width (relative to the limit) over which a unit's pass/fail is smoothed:
    with ``surrogate_error``, the surrogate's error on its test runs (``rmse``, the metric's
    unit) over the limit, so that a unit's failure probability is Phi(margin / error), that
    of the true value when the surrogate errs by a normal error of that size; at least
    :data:`LEAST_BANDWIDTH`."""
    rmse = dict(zip(surrogate_table["metric"], surrogate_table["rmse"]))
    widths = []
    for limit in limits.values():
        scale = min(abs(b) for b in (limit.upper, limit.lower) if b is not None) or 1.0
        error = rmse[limit.metric] / scale if surrogate_error and np.isfinite(rmse[limit.metric]) else 0.0
        widths.append(max(LEAST_BANDWIDTH, error))
    return np.array(widths)


def _design_points(chaoses, limits, scipy_marginals, seed: int, allowances=None) -> list:
    """FORM on the surrogate for each limit: (u_star or None, beta); with ``allowances`` (per
    limit, relative to it), for each limit lowered by its allowance (margin + allowance)."""
    rng = np.random.default_rng(seed)
    candidates = 1.5 * rng.standard_normal((4000, len(scipy_marginals)))
    allowances = np.zeros(len(limits)) if allowances is None else np.asarray(allowances, dtype=float)
    points = []
    for key, allowance in zip(limits, allowances):
        one = {key: limits[key]}

        def g(u, one=one, allowance=allowance):
            return _surrogate_margins(chaoses, one, to_physical(u, scipy_marginals))[:, 0] + allowance

        margins = g(candidates)
        failing = np.flatnonzero(margins > 0)
        order = failing[np.argsort(np.linalg.norm(candidates[failing], axis=1))][:3] if failing.size \
            else np.argsort(-margins)[:3]
        best = (None, math.inf)
        for start in candidates[order]:
            u_star, beta = form(g, start)
            if beta < best[1]:
                best = (u_star, beta)
        points.append(best)
    return points


def _run_true_model(scenario, x: np.ndarray, n_jobs: int) -> pd.DataFrame:
    from rvmodel.study.runner import evaluate_design
    names = [name for name, _ in design_inputs(scenario)]
    design = pd.DataFrame(x, columns=names)
    design.insert(0, "sample_id", np.arange(len(design), dtype=np.int64))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)   # failed runs are counted below
        return evaluate_design(scenario, design, n_jobs=n_jobs)


def _true_margins(scenario, limits, results) -> tuple[np.ndarray, int]:
    margins = limit_margins(limits, {limit.metric: results[limit.metric].to_numpy(dtype=float)
                                     for limit in limits.values()})
    failed = ~np.isfinite(margins)
    return np.where(failed, np.inf, margins), int(failed.any(axis=1).sum())


def _sampled_yield(scenario, chaoses, limits, n_samples: int, seed: int, n_jobs: int, conf_level: float,
                   errors=None, defensive: float = 0.1):
    """Importance sampling of the true model around the surrogate's design points: at each
    limit, and, with the surrogate's ``errors`` (per limit, relative to it), at each limit
    lowered by :data:`DOUBT_ERRORS` errors; a share ``defensive`` drawn from the input
    density itself."""
    scipy_marginals, _ = input_marginals(scenario)
    points = _design_points(chaoses, limits, scipy_marginals, seed)
    centres = [u for u, _ in points if u is not None]
    if errors is not None and np.any(np.asarray(errors) > LEAST_BANDWIDTH):
        doubtful = _design_points(chaoses, limits, scipy_marginals, seed, DOUBT_ERRORS * np.asarray(errors))
        centres += [u for u, _ in doubtful if u is not None]
    if not centres:   # the surrogate sees no failure: crude sampling of the true model
        centres = [np.zeros(len(scipy_marginals))]
    n_failed_runs = []

    def true_margins(u):
        margins, failed = _true_margins(scenario, limits, _run_true_model(scenario, to_physical(u, scipy_marginals),
                                                                          n_jobs))
        n_failed_runs.append(failed)
        return margins

    result = importance_sampling(true_margins, centres, n_samples, seed + 1, defensive=defensive)
    low, high = probability_interval(result.probability, result.cov, conf_level)
    return points, result, low, high, n_failed_runs[0]


def rare_event_yield(scenario, chaoses: dict, montecarlo_results: pd.DataFrame | None = None,
                     n_jobs: int = 1, surrogate_table: pd.DataFrame | None = None) -> pd.DataFrame:
    """P(out of spec) of each limit and jointly (row ``all``) by importance sampling of the true
    model (columns :data:`RARE_EVENT_COLUMNS`), beside the crude Monte Carlo estimate.  With the
    chaoses' validation (``surrogate_table``, :func:`fit_surrogates`), the sample is also centred
    where each limit, lowered by :data:`DOUBT_ERRORS` of the surrogate's test errors, is reached."""
    options = settings(scenario, "rare_event")
    limits = scenario.limits
    errors = None if surrogate_table is None else _error_bandwidths(limits, surrogate_table, True)
    points, result, low, high, n_failed = _sampled_yield(scenario, chaoses, limits, options["n_samples"],
                                                         options["seed"], n_jobs, options["conf_level"], errors)
    crude = None
    if montecarlo_results is not None:
        ok = conforming(limits, montecarlo_results)
        crude = np.column_stack([~ok, (~ok).any(axis=1)])
    rows = []
    names = list(limits) + [JOINT]
    for j, name in enumerate(names):
        limit = limits.get(name)
        p, p_low, p_high = result.probability[j], low[j], high[j]
        row = {"metric": name, "lower_limit": math.nan if limit is None or limit.lower is None else limit.lower,
               "upper_limit": math.nan if limit is None or limit.upper is None else limit.upper,
               "beta_form": points[j][1] if limit is not None else min(b for _, b in points),
               "n_runs": options["n_samples"], "n_failed_runs": n_failed, "n_out_of_spec": int(result.n_failed[j]),
               "probability": p, "cov": result.cov[j], "probability_low": p_low, "probability_high": p_high,
               "out_of_spec_ppm": 1e6 * p, "out_of_spec_low_ppm": 1e6 * p_low, "out_of_spec_high_ppm": 1e6 * p_high,
               "cpk_equivalent": float(equivalent_cpk(p)), "cpk_equivalent_low": float(equivalent_cpk(p_high)),
               "cpk_equivalent_high": float(equivalent_cpk(p_low)),
               "crude_n_runs": 0, "crude_out_of_spec_ppm": math.nan, "crude_low_ppm": math.nan,
               "crude_high_ppm": math.nan, "consistent": True}
        if crude is not None:
            k, n = int(crude[:, j].sum()), crude.shape[0]
            c_low, c_high = binomial_interval(k, n, options["conf_level"])
            row.update(crude_n_runs=n, crude_out_of_spec_ppm=1e6 * k / n, crude_low_ppm=1e6 * c_low,
                       crude_high_ppm=1e6 * c_high, consistent=bool(p_low <= c_high and c_low <= p_high))
        rows.append(row)
    table = pd.DataFrame(rows, columns=RARE_EVENT_COLUMNS)
    return table.astype({c: "int64" for c in ("n_runs", "n_failed_runs", "n_out_of_spec", "crude_n_runs")})


# -- allocation ------------------------------------------------------------------------

def current_widths_um(scenario) -> list[float]:
    """Each type's tolerance width: ``high - low`` of a bounded distribution, 6 sd of a normal."""
    widths = []
    for variation in scenario.error_types.values():
        d = variation.distribution
        widths.append(6.0 * d.sd if d.kind == "normal" else d.high - d.low)
    return widths


def scaled_scenario(scenario, scales):
    """The scenario with each type's distribution scaled about zero by its factor."""
    types = {}
    for (type_id, variation), s in zip(scenario.error_types.items(), scales):
        d = variation.distribution.to_dict()
        types[type_id] = {"mode": variation.mode,
                          "distribution": {k: (v * float(s) if k != "kind" else v) for k, v in d.items()}}
    return scenario.replaced(error_types=types)


def _magnitude_columns(scenario) -> list[np.ndarray]:
    """Per type, the design columns its scale multiplies (magnitudes, not phases)."""
    inputs = design_inputs(scenario)
    return [np.array([i for i, (name, t) in enumerate(inputs) if t == type_id and not name.endswith("_phase_deg")])
            for type_id in scenario.error_types]


def _scaled(x: np.ndarray, columns, scales) -> np.ndarray:
    x = x.copy()
    for cols, s in zip(columns, scales):
        x[:, cols] *= s
    return x


def allocation_design(scenario) -> pd.DataFrame:
    """``n_train + n_test`` rows: per row and type a scale, log-uniform in [min_scale, max_scale],
    times a draw of the type's distribution (seeded by ``allocation.seed``)."""
    options = settings(scenario, "allocation")
    scipy_marginals, _ = input_marginals(scenario)
    n = options["n_train"] + options["n_test"]
    rng = np.random.default_rng(options["seed"])
    x = np.column_stack([m.rvs(size=n, random_state=rng) for m in scipy_marginals])
    log_scales = rng.uniform(np.log(options["min_scale"]), np.log(options["max_scale"]),
                             size=(n, len(scenario.error_types)))
    for cols, column in zip(_magnitude_columns(scenario), np.exp(log_scales).T):
        x[:, cols] *= column[:, None]
    design = pd.DataFrame(x, columns=[name for name, _ in design_inputs(scenario)])
    design.insert(0, "sample_id", np.arange(n, dtype=np.int64))
    return design


def allocate_tolerances(scenario, design: pd.DataFrame, results: pd.DataFrame, n_jobs: int = 1):
    """The least-cost widths meeting the scenario's allocation target, on a surrogate fitted
    on :func:`allocation_design`'s runs (``results``), verified on the true model.

    Returns ``(table, path, surrogate_table, summary)``: :data:`ALLOCATION_COLUMNS`,
    :data:`ALLOCATION_PATH_COLUMNS`, :data:`SURROGATE_COLUMNS` (of the widened surrogate)
    and a dict of the predicted and verified yields (for the table's metadata)."""
    options = settings(scenario, "allocation")
    limits = {m: scenario.limits[m] for m in options["metrics"]}
    wide = scaled_scenario(scenario, [options["max_scale"]] * len(scenario.error_types))
    n_train = options["n_train"]
    chaoses, surrogate_table = fit_surrogates(wide, design.iloc[:n_train], results, design.iloc[n_train:], results)
    # a fixed-seed sample at today's widths, scaled per type by the optimiser
    scipy_marginals, _ = input_marginals(scenario)
    rng = np.random.default_rng(options["seed"] + 1)
    base = np.column_stack([m.rvs(size=options["n_samples"], random_state=rng) for m in scipy_marginals])
    columns = _magnitude_columns(scenario)
    # the surrogate's test errors relative to each limit: the smoothing (with surrogate_error)
    # and the verification's second centres
    errors = _error_bandwidths(limits, surrogate_table, True)
    bandwidths = errors if options["surrogate_error"] else _error_bandwidths(limits, surrogate_table, False)

    def predicted(scales, smooth=True):
        margins = _surrogate_margins(chaoses, limits, _scaled(base, columns, scales))
        return smoothed_probability(margins / bandwidths, 1.0) if smooth else float(np.mean(margins.max(axis=1) > 0))

    def predicted_with_gradient(scales):
        """The smoothed probability and its exact gradient in the scales: a unit's value
        x_c s_i moves with s_i at the rate x_c, times the chaos' slope there."""
        x = _scaled(base, columns, scales)
        values, derivatives = {}, {}
        for limit in limits.values():
            chaos = chaoses[limit.metric]
            values[limit.metric] = pce.evaluate_chaos(chaos, x)
            slope = pce.chaos_gradient(chaos, x)
            derivatives[limit.metric] = np.column_stack([(slope[:, cols] * base[:, cols]).sum(axis=1)
                                                         for cols in columns])
        margins, gradients = limit_margins(limits, values, derivatives)
        return smoothed_probability(margins / bandwidths, 1.0, gradients / bandwidths[None, :, None])

    weights = np.array([options["cost_weights"][t] for t in scenario.error_types])
    target = options["target_failure_probability"]
    bounds = (options["min_scale"], options["max_scale"])

    # the verification: n_verify runs around the design points and n_crude from the input
    # density itself, one defensive mixture (at least its usual tenth from the density)
    n_runs = options["n_verify"] + options["n_crude"]
    from_density = max(0.1, options["n_crude"] / n_runs)

    def verify(scales, k):
        """The true model's joint failure probability at ``scales`` (round k's own seed)."""
        points, verified, low, high, n_failed = _sampled_yield(
            scaled_scenario(scenario, scales), chaoses, limits, n_runs, options["seed"] + 2 + k, n_jobs,
            0.95, errors, from_density)
        checks.append((points, verified, n_failed))
        return verified.probability[-1], low[-1], high[-1], verified.cov[-1]

    checks = []
    rounds = allocate_verified(predicted, verify, weights, target, max_corrections=options["max_corrections"],
                               bounds=bounds, gradient=predicted_with_gradient, actionable_cov=ACTIONABLE_COV)
    answer, (points, verified, n_failed) = rounds[-1], checks[-1]
    result, surrogate_target, low, high = answer.result, answer.surrogate_target, answer.low, answer.high
    optimisations = [r.result for r in rounds]
    path = np.vstack([optimisations[0].path] + [o.path[1:] for o in optimisations[1:]])
    widths = np.array(current_widths_um(scenario))
    table = pd.DataFrame({"error_type": list(scenario.error_types),
                          "label": [ERROR_TYPES[t].label for t in scenario.error_types],
                          "current_width_um": widths, "allocated_width_um": widths * result.scales,
                          "scale": result.scales, "cost_weight": weights}, columns=ALLOCATION_COLUMNS)
    path = pd.DataFrame({"iteration": np.arange(len(path), dtype=np.int64),
                         "relative_cost": path[:, 0], "predicted_yield_pct": 100 * (1 - path[:, 1])},
                        columns=ALLOCATION_PATH_COLUMNS)
    summary = {"target_yield": 1 - target, "surrogate_target_yield": 1 - surrogate_target,
               "feasible": bool(result.feasible), "message": result.message,
               # the answer's optimisation met SLSQP's stopping test; iterations of each optimisation
               "converged": bool(result.converged), "iterations": [int(o.iterations) for o in optimisations],
               "relative_cost": result.cost, "predicted_yield": 1 - predicted(result.scales, smooth=False),
               "predicted_yield_smoothed": 1 - result.probability,
               "verified_yield": float(1 - answer.probability), "verified_yield_low": float(1 - high),
               "verified_yield_high": float(1 - low),
               # no out-of-spec run among the verification's: CoV undefined (None; JSON has no inf)
               "verified_cov": float(verified.cov[-1]) if np.isfinite(verified.cov[-1]) else None,
               "verified_runs": int(n_runs), "verified_failed_runs": n_failed,
               # the whole interval at or above the target yield; the interval reaching it
               "verified_meets_target": bool(result.feasible and high <= target),
               "verified_estimate_meets_target": result.feasible and meets_target(answer.probability, target),
               # the estimate misses the target but is too noisy to correct on (allocate_verified stopped)
               "verified_too_noisy_to_correct": bool(result.feasible and not meets_target(answer.probability, target)
                                                     and not answer.cov <= ACTIONABLE_COV),
               "verified_consistent": bool(result.feasible and low <= target),
               # every round: the surrogate's target, its answer's cost and predicted yield, the verified yield
               "rounds": [{"surrogate_target_yield": 1 - r.surrogate_target, "relative_cost": r.result.cost,
                           "predicted_yield_smoothed": 1 - r.result.probability, "verified_yield": 1 - r.probability,
                           "verified_yield_low": 1 - r.high, "verified_yield_high": 1 - r.low,
                           "verified_cov": float(r.cov) if np.isfinite(r.cov) else None} for r in rounds],
               "beta_form": [float(b) for _, b in points]}
    if options["n_crude"]:
        # the verification's runs drawn from the input density, alone: a crude Monte Carlo
        # sample that trusts no surrogate, with its exact interval
        n_crude = int(verified.from_density.sum())
        k = int(verified.failed[verified.from_density, -1].sum())
        c_low, c_high = binomial_interval(k, n_crude, 0.95)
        summary.update(crude_runs=n_crude, crude_out_of_spec=k, crude_yield=1 - k / n_crude,
                       crude_yield_low=1 - c_high, crude_yield_high=1 - c_low,
                       # the whole verification's interval and the crude one overlap
                       crude_consistent=bool(low <= c_high and c_low <= high))
    return table, path, surrogate_table, summary



def report_sections(scenario, surrogate_table=None, surrogate_sobol=None, rare_event=None, allocation=None,
                    allocation_summary=None) -> list[str]:
    """The report's Markdown sections of the decision analyses that were run (None: not run)."""
    from rvmodel.study.report import markdown_table
    sections = []
    if surrogate_table is not None:
        text = ["## Surrogate (polynomial chaos)", "",
                "Fitted on the Saltelli design's runs, validated on the Monte Carlo runs it did not see "
                "(`q2`, `max_abs_error` in the metric's unit); `loo_q2` is the leave-one-out Q2 that chose the degree.",
                "", markdown_table(surrogate_table), ""]
        if surrogate_sobol is not None:
            shown = surrogate_sobol[["error_type", "metric", "st", "st_low", "st_high", "st_corrected",
                                     "st_corrected_low", "st_corrected_high", "salib_st", "salib_st_conf", "s1",
                                     "salib_s1", "screened", "disagree"]]
            text += ["Sobol' indices from the chaos coefficients (bootstrap interval `st_low`..`st_high`) beside "
                     "SALib's (`salib_st` -+ `salib_st_conf`); `disagree` where the intervals do not overlap. "
                     "`st_corrected` is the model's ST with the chaos as control variate on the same runs: it "
                     "holds what the chaos misses: the interactions of a type it keeps to its main effect "
                     "(`screened`, its `st` equal to its `s1`), which are the ones to read from `st_corrected`; "
                     "where the chaos' `st` lies outside the corrected interval, the chaos misses part of that "
                     "type.", "",
                     markdown_table(shown), ""]
        sections.append("\n".join(text))
    if rare_event is not None:
        shown = rare_event[["metric", "n_runs", "out_of_spec_ppm", "cov", "out_of_spec_low_ppm",
                            "out_of_spec_high_ppm", "cpk_equivalent", "beta_form", "crude_n_runs",
                            "crude_out_of_spec_ppm", "crude_low_ppm", "crude_high_ppm", "consistent"]]
        sections.append("\n".join([
            "## Yield at ppm (importance sampling of the true model)", "",
            "Around the design points FORM finds on the surrogate, at each limit and at each limit lowered by two "
            "of the surrogate's test errors (where it may err); each probability with its coefficient of "
            "variation and interval, the capability whose normal tail it is (`cpk_equivalent`), and the crude "
            "Monte Carlo estimate with its exact interval (`consistent`: the intervals overlap).", "",
            markdown_table(shown), ""]))
    if allocation is not None:
        a = allocation_summary
        verdict = ("meets the target (its whole interval)" if a["verified_meets_target"] else
                   "meets the target on its estimate (its interval reaches below it)"
                   if a["verified_estimate_meets_target"] else
                   "below the target on its estimate; its interval reaches the target" if a["verified_consistent"]
                   else "falls short of the target" if a["feasible"] else "infeasible")
        corrections = len(a["rounds"]) - 1
        corrected = [f"Verified below the target at first: the surrogate's target was lowered "
                     f"{'once' if corrections == 1 else f'{corrections} times, each time'} by the ratio of "
                     "predicted to verified probability; the answer is the last round. Rounds: " + "; ".join(
                         f"{k}: surrogate target {r['surrogate_target_yield']:.6g}, relative cost "
                         f"{r['relative_cost']:.3g}, verified {r['verified_yield']:.6g} "
                         f"[{r['verified_yield_low']:.6g}, {r['verified_yield_high']:.6g}]"
                         for k, r in enumerate(a["rounds"])) + ".", ""] if corrections else []
        if a["verified_too_noisy_to_correct"]:
            corrected += [f"The verified estimate misses the target, but its CoV "
                          f"({'-' if a['verified_cov'] is None else format(a['verified_cov'], '.2g')}) is "
                          f"above {ACTIONABLE_COV:g}: too noisy to correct the widths on (raise `n_verify`; see the "
                          "crude check).", ""]
        crude_line = [] if "crude_runs" not in a else [
            f"Crude check (the verification's {a['crude_runs']} runs drawn from the inputs' own density, no "
            f"surrogate): yield {a['crude_yield']:.6g} [{a['crude_yield_low']:.6g}, {a['crude_yield_high']:.6g}], "
            + ("consistent with the whole verification." if a["crude_consistent"] else
               "**INCONSISTENT with the whole verification**: the surrogate misjudges where units fail, and the "
               "runs aimed by it are not to be trusted; the crude figure is."), ""]
        sections.append("\n".join([
            "## Tolerance allocation", "",
            f"Target yield {a['target_yield']:.6g} (on the surrogate: {a['surrogate_target_yield']:.6g}); "
            f"{a['message']}; relative cost {a['relative_cost']:.3g} "
            f"(today's widths: 1). Predicted yield (surrogate) {a['predicted_yield']:.6g}; verified on the true "
            f"model {a['verified_yield']:.6g} [{a['verified_yield_low']:.6g}, {a['verified_yield_high']:.6g}] "
            f"(CoV {'-' if a['verified_cov'] is None else format(a['verified_cov'], '.2g')}, "
            f"{a['verified_runs']} runs): {verdict}.", "", *corrected, *crude_line,
            *([] if a.get("converged", True) else [
                f"**The optimiser did not converge** (iterations {a['iterations']}): these widths meet the "
                "target on the surrogate but are not shown to be the least cost. Read them as a feasible "
                "point, not an allocation.", ""]),
            markdown_table(allocation), ""]))
    return sections
