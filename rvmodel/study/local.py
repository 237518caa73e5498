"""Local sensitivity of the TE metrics: the source's five-point study (docs/model.md, "The sensitivity study").

For each error type alone (its ``pattern``, all other errors zero) and each
magnitude ``e`` of the scenario's grid, the derivative of ``max |TE|`` and of
the peak-to-peak TE with respect to ``e`` is estimated with the five-point
stencil

    S(e) = (-f(e + 2h) + 8 f(e + h) - 8 f(e - h) + f(e - 2h)) / (12 h),  h = rel_step e,

(:mod:`rvmodel.methods.stencil`), so the stencil spans +-10 % of ``e`` at
the default ``rel_step = 0.05``.  Both metrics are maxima over the peaks of
one revolution and have kinks where the governing peak changes; the stencil
is repeated with ``h/2`` and a point is marked unreliable
(``reliable_te_max_abs`` / ``reliable_te_p2p`` false) where the two disagree by
more than 5 % or a slope jump is seen at ``e``
(:func:`~rvmodel.methods.stencil.derivative_with_kink_check`).  S is given
in arcsec/um and urad/um (the source's unit is ambiguous).

Acceptance metrics.  With the scenario's ``acceptance`` section every run also
takes the torsion test, and the lost motion (arcmin) and the torsional rigidity
(N m/arcmin) are differentiated alike, with their own kink flags
(``reliable_lost_motion``, ``reliable_torsional_rigidity``; columns
:data:`ACCEPTANCE_LOCAL_COLUMNS`): a clearance's slope of lost motion is
about twice the clearance's angle at the output per um.

Nominal set.  The same derivatives are also taken around the scenario's
nominal set: every error type of the scenario present at once, each at its
pattern with the nominal magnitude (the mean of its distribution), and one
type varied at a time.  These rows have ``error_type = 'nominal:<type>'`` and
``magnitude_um`` the nominal magnitude.  Where the nominal magnitude is zero
(a signed deviation centred on zero) the relative step has no width, so the
step is taken relative to the tolerance half-width instead,
``h = rel_step * half_width``.

Resolution.  The finite differences must be taken at a resolution where they
are converged, which for a maximum over sampled angles is finer than where the
maximum itself is: ``local.steps_per_crank_rev`` (default: the scenario's
solver resolution) sets it.  ``benchmarks/fd_convergence.py`` records S against
the resolution for every type at e = 0.5 and 10 um: at 64 and at 128 steps per
crank revolution the sensitivities of the leading types are within 2.6 % of
those at 400, most within 0.5 %; the largest differences are where the peak
that governs the maximum moves between sampled angles (cam eccentricity and
pin pitch at 10 um).  Tests use a coarse resolution only to check the machinery.

Failed runs.  A stencil one of whose runs failed (:mod:`~rvmodel.study.runner`:
NaN metrics, a run record of -1) has no derivative: its sensitivities are NaN,
both ``reliable_*`` false, ``n_failed_runs`` counts its failed runs and
``failure_message`` keeps the first one's message (empty where every run
converged).  The other stencils of the study are unaffected.

All model runs of a study (7 per point: the stencils at ``h`` and ``h/2``
share ``e +- h``, plus the centre) are gathered into one call of
:func:`~rvmodel.study.runner.evaluate_error_sets`, so they run in parallel.

Reference: Fornberg (1988), Math. Comp. 51, 699-706 (stencil); the source
study's sensitivity section (pattern, grid 0.5..15 um, h = 0.05 e).

Example
-------
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "solver": {"steps_per_crank_rev": 8},
...     "local": {"magnitudes_um": [5.0], "nominal": False}})
>>> table = local_sensitivity(scenario)
>>> table["error_type"].tolist()
['cam_eccentricity', 'cam_bore_clearance', 'carrier_hole', 'pin_radial']
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from rvmodel.metrics import ARCMIN_PER_RAD, ARCSEC_PER_RAD, URAD_PER_RAD
from rvmodel.study.catalogue import ERROR_TYPES, combine_errors, pattern_errors
from rvmodel.study.runner import ACCEPTANCE_ANALYSED, FAILURE_MESSAGE, evaluate_error_sets, failed_runs
from rvmodel.methods.stencil import derivative_with_kink_check, five_point_points

__all__ = ["LOCAL_COLUMNS", "LOCAL_FLAGS", "LOCAL_FLOATS", "ACCEPTANCE_LOCAL_COLUMNS", "common_time_step",
           "local_columns", "local_sensitivity", "local_sensitivity_nominal", "NOMINAL_PREFIX"]

NOMINAL_PREFIX = "nominal:"
# Columns differentiated (one model run gives all four).
_DIFFERENTIATED = ("te_max_abs_arcsec", "te_p2p_arcsec", "te_max_abs_urad", "te_p2p_urad")
LOCAL_COLUMNS = ["error_type", "label", "magnitude_um", "step_um", "te_max_abs_arcsec", "te_p2p_arcsec",
                 "s_te_max_abs_arcsec_per_um", "s_te_max_abs_urad_per_um", "s_te_p2p_arcsec_per_um",
                 "s_te_p2p_urad_per_um", "reliable_te_max_abs", "reliable_te_p2p", "n_failed_runs",
                 "failure_message"]
#: The float and the boolean columns of LOCAL_COLUMNS.
LOCAL_FLOATS = LOCAL_COLUMNS[2:10]
LOCAL_FLAGS = ["reliable_te_max_abs", "reliable_te_p2p"]
#: The columns an ``acceptance`` scenario adds after LOCAL_COLUMNS, per acceptance metric
#: (:data:`~rvmodel.study.runner.ACCEPTANCE_ANALYSED`): its value at the point, its slope
#: per um of the error, and its kink flag.
ACCEPTANCE_LOCAL_COLUMNS = ([column for column in ACCEPTANCE_ANALYSED.values()]
                            + [f"s_{column}_per_um" for column in ACCEPTANCE_ANALYSED.values()]
                            + [f"reliable_{name}" for name in ACCEPTANCE_ANALYSED])
# Kink test: the h and h/2 estimates may differ by 5 % (rtol); below 1e-4
# arcsec/um (atol) a derivative is taken as zero: that is about 25 x the
# metric's solver noise (~1e-7 arcsec) over the smallest step (0.025 um).
# The lost motion is an angle too (the same atol, in arcmin/um); the torsion test's
# Newton tolerance (xtol 1e-14 m) puts its noise far below.  The rigidity's: its noise
# is the twist's over the 50-100 % span, ~1e-9 of it (~5e-7 N m/arcmin), so 1e-4
# N m/arcmin per um is, as for TE, far above the noise and far below any real slope.
_RTOL, _ATOL_ARCSEC_PER_UM = 0.05, 1e-4
_URAD_PER_ARCSEC = URAD_PER_RAD / ARCSEC_PER_RAD  # 4.848
_ATOL = _ATOL_ARCSEC_PER_UM * np.array([1.0, 1.0, _URAD_PER_ARCSEC, _URAD_PER_ARCSEC])  # per _DIFFERENTIATED
_ACCEPTANCE_ATOL = np.array([_ATOL_ARCSEC_PER_UM * ARCMIN_PER_RAD / ARCSEC_PER_RAD, 1e-4])  # per ACCEPTANCE_ANALYSED


def local_columns(scenario) -> list[str]:
    """The columns of the scenario's local table: LOCAL_COLUMNS, then
    ACCEPTANCE_LOCAL_COLUMNS when the scenario has an ``acceptance`` section."""
    return LOCAL_COLUMNS + (ACCEPTANCE_LOCAL_COLUMNS if scenario.acceptance is not None else [])


@dataclass(frozen=True)
class _Point:
    """One stencil: a row of the table."""

    error_type: str
    label: str
    magnitude_um: float
    centre: float                         # stencil variable at the point (h = rel_step * centre)
    errors_at: Callable[[float], object]  # stencil variable -> ErrorSet


def _single_points(scenario) -> list[_Point]:
    cam_phases = scenario.cam_phases_deg
    points = []
    for type_id in scenario.error_types:
        for e in scenario.local.magnitudes_um:
            points.append(_Point(type_id, ERROR_TYPES[type_id].label, e, e,
                                 lambda a, t=type_id: combine_errors(pattern_errors(t, a, cam_phases))))
    return points


def _nominal_points(scenario) -> list[_Point]:
    cam_phases = scenario.cam_phases_deg
    nominal = {t: v.distribution.nominal_um for t, v in scenario.error_types.items()}
    points = []
    for type_id, variation in scenario.error_types.items():
        x0 = nominal[type_id]
        # the stencil variable a runs around `centre`; the magnitude is x0 + (a - centre)
        centre = abs(x0) if x0 != 0 else variation.distribution.half_width_um
        others = [pattern_errors(t, x, cam_phases) for t, x in nominal.items() if t != type_id]

        def errors_at(a, t=type_id, x0=x0, centre=centre, others=others):
            return combine_errors(*others, pattern_errors(t, x0 + (a - centre), cam_phases))

        points.append(_Point(NOMINAL_PREFIX + type_id, ERROR_TYPES[type_id].label + " (nominal set)",
                             x0, centre, errors_at))
    return points


def _stencil_table(scenario, points: list[_Point], n_jobs: int, progress: bool) -> pd.DataFrame:
    rel_step = scenario.local.rel_step
    acceptance = scenario.acceptance is not None
    differentiated = list(_DIFFERENTIATED) + (list(ACCEPTANCE_ANALYSED.values()) if acceptance else [])
    atol = np.concatenate([_ATOL, _ACCEPTANCE_ATOL]) if acceptance else _ATOL
    # Pass 1: record the abscissae each stencil asks for (the stencil code decides them).
    requests: list[np.ndarray] = []

    def record(abscissae):
        requests.append(np.array(abscissae, dtype=float))
        return np.zeros((len(abscissae), len(differentiated)))

    for point in points:
        derivative_with_kink_check(record, point.centre, rel_step=rel_step, vectorized=True)

    # One list of runs for the whole study; the centre is among the abscissae (needed
    # for the slope-jump test) and is added explicitly in case it is not.
    runs, index = [], {}
    for p, (point, abscissae) in enumerate(zip(points, requests)):
        for a in [*abscissae, point.centre]:
            if (p, a) not in index:
                index[(p, a)] = len(runs)
                runs.append(point.errors_at(float(a)))
    kwargs = scenario.local_simulation_kwargs()
    results = evaluate_error_sets(runs, scenario, n_jobs=n_jobs, progress=progress, simulation_kwargs=kwargs)
    stencils = [[i for (q, _), i in index.items() if q == p] for p in range(len(points))]
    results = common_time_step(results, stencils, kwargs["steps_per_crank_rev"],
                               lambda ids, fixed: evaluate_error_sets([runs[i] for i in ids], scenario, n_jobs=n_jobs,
                                                                      progress=progress,
                                                                      simulation_kwargs={**kwargs, **fixed}))
    values = results[differentiated].to_numpy()
    failed, messages = failed_runs(results), results[FAILURE_MESSAGE].to_numpy()

    # Pass 2: the same stencils on the computed values (a stencil with a failed run: none).
    rows = []
    for p, point in enumerate(points):
        centre = values[index[(p, point.centre)]]
        broken = [i for i in stencils[p] if failed[i]]
        if broken:
            derivative, reliable = np.full(len(differentiated), np.nan), np.zeros(len(differentiated), bool)
            h = five_point_points(point.centre, rel_step)[1]
        else:
            lookup = lambda abscissae, p=p: values[[index[(p, a)] for a in abscissae]]
            result = derivative_with_kink_check(lookup, point.centre, rel_step=rel_step, rtol=_RTOL,
                                                atol=0.0, vectorized=True)
            allowed = atol + _RTOL * np.maximum(np.abs(result.derivative), np.abs(result.derivative_half))
            reliable = ((np.abs(result.derivative - result.derivative_half) <= allowed)
                        & (np.abs(result.slope_jump) <= allowed))
            derivative, h = result.derivative, result.h
        row = {
            "error_type": point.error_type, "label": point.label, "magnitude_um": float(point.magnitude_um),
            "step_um": float(h),
            "te_max_abs_arcsec": centre[0], "te_p2p_arcsec": centre[1],
            "s_te_max_abs_arcsec_per_um": derivative[0], "s_te_max_abs_urad_per_um": derivative[2],
            "s_te_p2p_arcsec_per_um": derivative[1], "s_te_p2p_urad_per_um": derivative[3],
            "reliable_te_max_abs": bool(reliable[0]), "reliable_te_p2p": bool(reliable[1]),
            "n_failed_runs": len(broken), "failure_message": messages[broken[0]] if broken else "",
        }
        for k, (name, column) in enumerate(ACCEPTANCE_ANALYSED.items() if acceptance else (), start=len(_ATOL)):
            row |= {column: centre[k], f"s_{column}_per_um": derivative[k], f"reliable_{name}": bool(reliable[k])}
        rows.append(row)
    columns = local_columns(scenario)
    table = pd.DataFrame(rows, columns=columns)
    return table.astype({c: "float64" for c in columns if c in LOCAL_FLOATS or c in ACCEPTANCE_LOCAL_COLUMNS}
                        | {c: "bool" for c in columns if c.startswith("reliable_")} | {"n_failed_runs": "int64"})


def common_time_step(results: pd.DataFrame, stencils: list[list[int]], steps_per_crank_rev: int,
                     evaluate: Callable[[list[int], dict], pd.DataFrame]) -> pd.DataFrame:
    """The runs of each stencil at one time step.

    A finite difference between two time steps measures the change of time step, not
    of the error.  Where the dynamic solver's resolution check refined some runs of a
    stencil (``time_steps_per_crank_rev`` of ``results``), the others are run again at
    the finest of them, with the check off: ``evaluate(ids, solver_options)`` returns
    their rows.  Failed runs (-1) are left to the caller's NaN check.

    >>> table = pd.DataFrame({"te_p2p_arcsec": [1.0, 2.0, 3.0], "time_steps_per_crank_rev": [400, 1600, 400]})
    >>> again = lambda ids, fixed: table.iloc[ids].assign(te_p2p_arcsec=9.0, time_steps_per_crank_rev=1600)
    >>> common_time_step(table, [[0, 1], [2]], 400, again)["te_p2p_arcsec"].tolist()
    [9.0, 2.0, 3.0]
    """
    steps = results["time_steps_per_crank_rev"].to_numpy()
    finest_of = {}
    for members in stencils:
        finest = max(steps[members], default=-1)
        finest_of.update({i: finest for i in members if 0 < steps[i] < finest})
    if not finest_of:
        return results
    results = results.copy()
    columns = [c for c in results.columns if c != "sample_id"]
    for finest in sorted(set(finest_of.values())):
        ids = [i for i, s in finest_of.items() if s == finest]
        halvings = int(round(np.log2(finest / steps_per_crank_rev)))
        fixed = dict(min_refinements=halvings, max_refinements=halvings, resolution_tolerance_arcsec=None)
        again = evaluate(ids, fixed)
        for column in columns:
            results.loc[results.index[ids], column] = again[column].to_numpy()
    return results


def local_sensitivity(scenario, n_jobs: int = 1, progress: bool = False) -> pd.DataFrame:
    """The five-point sweep of every error type alone over the magnitude grid, plus the
    nominal-set rows (``'nominal:<type>'``) when ``scenario.local.nominal`` is true.

    One row per (error_type, magnitude_um); columns :data:`LOCAL_COLUMNS`.
    """
    points = _single_points(scenario)
    if scenario.local.nominal:
        points += _nominal_points(scenario)
    return _stencil_table(scenario, points, n_jobs, progress)


def local_sensitivity_nominal(scenario, n_jobs: int = 1, progress: bool = False) -> pd.DataFrame:
    """Only the nominal-set rows: each error type varied around the nominal set with all errors present."""
    return _stencil_table(scenario, _nominal_points(scenario), n_jobs, progress)
