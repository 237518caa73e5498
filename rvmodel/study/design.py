"""Sample designs of a scenario: the Saltelli (Sobol') design and a plain Monte Carlo draw.

Inputs.  Each error type of the scenario contributes, in scenario order,

* in ``pattern`` mode one input ``<type>_um``, the pattern's magnitude, drawn
  from the type's distribution;
* in ``unit`` mode the inputs of :func:`~rvmodel.study.catalogue.unit_inputs`:
  every ``..._um`` value from the type's distribution, independently, and
  every ``..._phase_deg`` uniform over 0..360 deg.

Every input belongs to the SALib group named by its error type, so a design
has one Saltelli block per error type and the Sobol' indices come out one
per type, however many per-element inputs a type has.

Kinds of design:

``'sobol'``
    SALib's Saltelli design on a scrambled Sobol' sequence, base size
    ``N = scenario.sobol.n_base`` (a power of two), seeded by
    ``scenario.seed_sobol``; ``N (G + 2)`` rows for G error types
    (``N (2G + 2)`` with second order).  Only :func:`~rvmodel.study.globalsa.sobol_indices`
    should read it: its cross rows are not a random sample.
``'montecarlo'``
    ``scenario.n_montecarlo`` independent draws, seeded by
    ``scenario.seed_montecarlo`` (NumPy's PCG64 generator, one column after
    the other): the sample for yield and capability.

Reference: Saltelli et al. (2010), Comput. Phys. Commun. 181, 259-270;
Herman & Usher (2017), J. Open Source Softw. 2(9), 97 (SALib groups).

Example
-------
>>> from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
>>> scenario = Scenario.from_dict({**EXAMPLE_SCENARIO, "montecarlo": {"n_samples": 4}})
>>> design = sample_design(scenario, "montecarlo")
>>> design.shape, list(design.columns[:3])
((4, 49), ['sample_id', 'cam_eccentricity_um', 'cam_bore_clearance_um'])
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import pandas as pd

from rvmodel.reducer.errors import ErrorSet
from rvmodel.methods import sobol
from rvmodel.study.catalogue import combine_errors, pattern_errors, unit_errors, unit_inputs

__all__ = ["KINDS", "design_inputs", "design_problem", "sample_design", "row_error_set"]

KINDS = ("sobol", "montecarlo")
_PHASE_BOUNDS = [0.0, 360.0]


def design_inputs(scenario) -> list[tuple[str, str]]:
    """(input name, error type) of every input, in design column order."""
    inputs = []
    for type_id, variation in scenario.error_types.items():
        names = [f"{type_id}_um"] if variation.mode == "pattern" else unit_inputs(type_id)
        inputs.extend((name, type_id) for name in names)
    return inputs


def _is_phase(name: str) -> bool:
    return name.endswith("_phase_deg")


def design_problem(scenario) -> dict:
    """The SALib problem of :func:`sample_design` (scenario, 'sobol'): names, bounds, dists, groups."""
    if len(scenario.error_types) < 2:
        raise ValueError("scenario.error_types: the Sobol' analysis needs at least two error types "
                         f"(got {list(scenario.error_types)})")
    names, bounds, dists, groups = [], [], [], []
    for name, type_id in design_inputs(scenario):
        distribution = scenario.error_types[type_id].distribution
        names.append(name)
        groups.append(type_id)
        if _is_phase(name):
            bounds.append(list(_PHASE_BOUNDS))
            dists.append("unif")
        else:
            bounds.append([float(b) for b in distribution.salib_bounds])
            dists.append(distribution.salib_dist)
    return sobol.make_problem(names, bounds=bounds, dists=dists, groups=groups)


def sample_design(scenario, kind: str) -> pd.DataFrame:
    """The design of ``kind`` ('sobol' or 'montecarlo'): ``sample_id`` then one column per input."""
    if kind not in KINDS:
        raise ValueError(f"kind: expected one of {list(KINDS)}, got {kind!r}")
    if kind == "sobol":
        problem = design_problem(scenario)
        values = sobol.sample(problem, scenario.sobol.n_base, seed=scenario.seed_sobol,
                              second_order=scenario.sobol.second_order)
        names = problem["names"]
    else:
        rng = np.random.default_rng(scenario.seed_montecarlo)
        n = scenario.n_montecarlo
        names, columns = [], []
        for name, type_id in design_inputs(scenario):
            names.append(name)
            if _is_phase(name):
                columns.append(rng.uniform(*_PHASE_BOUNDS, size=n))
            else:
                columns.append(scenario.error_types[type_id].distribution.scipy().rvs(size=n, random_state=rng))
        values = np.column_stack(columns)
    frame = pd.DataFrame(values, columns=names, dtype=float)
    frame.insert(0, "sample_id", np.arange(len(frame), dtype=np.int64))
    return frame


def row_error_set(scenario, row: Mapping[str, float]) -> ErrorSet:
    """The error set of one design row (a mapping of input name to value; extra keys ignored)."""
    parts = []
    for type_id, variation in scenario.error_types.items():
        if variation.mode == "pattern":
            key = f"{type_id}_um"
            if key not in row:
                raise ValueError(f"row: missing input {key!r}")
            parts.append(pattern_errors(type_id, float(row[key]), scenario.cam_phases_deg))
        else:
            parts.append(unit_errors(type_id, row))
    return combine_errors(*parts)
