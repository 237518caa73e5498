"""Tolerance scenarios: which errors vary, how, and where the reducer runs.

A scenario is read from a mapping (a YAML file) and validated completely
before any model run, so that a typo fails in a second, not after an hour of
Sobol runs.  Every error message names the dotted field, e.g.
``scenario.error_types.cam_eccentricity.distribution.high: expected > low``.

Format (every section but ``error_types`` and a limit has defaults):

.. code-block:: yaml

    name: example
    error_types:                       # ids of rvmodel.study.catalogue
      cam_eccentricity:
        mode: pattern                  # or unit
        distribution: {kind: uniform, low: 0, high: 10}       # um
      pin_radial:
        mode: unit
        distribution: {kind: normal, mean: 0, sd: 1.5}
      carrier_hole:
        mode: unit
        distribution: {kind: truncnorm, low: 0, high: 10, mean: 3, sd: 3}
    operating: {load_torque_n_m: 784, output_speed_rpm: 15}
    solver: {name: quasistatic, steps_per_crank_rev: 64}
    # the dynamic solver also takes numerical_damping, run_in_revolutions,
    # max_refinements and resolution_tolerance_arcsec (rvmodel.solve_dynamic)
    seeds: {sobol: 20240601, montecarlo: 7}
    spec_limit_arcsec: 150             # upper limit of te_max_abs (spec_metric)
    spec_metric: te_max_abs            # or te_p2p
    limits: {lost_motion_arcmin: {max: 1.0}}   # more limits: metric column -> min and/or max
    acceptance: {points_per_quarter: 16, output_angle_deg: 0}   # optional: a torsion test per run
    compliance: contact_only           # or rv80e_estimate (parameters.compliance)
    cam_missing_phase_deg: 0           # the source's missing cam phase
    readings:                          # the source's open readings (docs/model.md)
      cam_phases: disc1_cams_1_and_2   # or disc2_is_disc1_plus_180, or a 2 x 3 table (deg)
      clearance_shape: circular        # or per_axis (+-delta on each axis)
      palmgren_reading: secant         # or slope (C becomes 0.9 C)
    compare_readings: {magnitude_um: 5}   # optional: the local study under every reading
    local: {magnitudes_um: {start: 0.5, stop: 15, num: 30}, rel_step: 0.05, nominal: true}
    sobol: {n_base: 256, second_order: false, n_resamples: 1000, conf_level: 0.95, convergence_min_k: 4}
    montecarlo: {n_samples: 2000}
    # optional decision sections (rvmodel.study.decide; docs/analyses.md):
    surrogate: {max_degree: 4, q_norm: 1.0, n_bootstrap: 100, conf_level: 0.95, seed: 0}
    rare_event: {n_samples: 1000, conf_level: 0.95, seed: 0}
    allocation: {target_yield: 0.9973, cost_weights: {cam_eccentricity: 2.0}}

Limits.  ``spec_metric`` and ``spec_limit_arcsec`` are one upper limit, on the
column ``<spec_metric>_arcsec``; ``limits`` adds others, each on a metric
column the runs produce (:func:`~rvmodel.study.runner.result_metrics`), in
that column's unit.  :attr:`Scenario.limits` holds them all.

Acceptance.  With an ``acceptance`` section (the fields of
:class:`~rvmodel.study.torsion.TorsionSettings`; ``{}`` for its defaults) every
run also takes the catalogue's torsion test, quasi-static, with the input locked,
and the analyses study ``lost_motion_arcmin`` and
``torsional_rigidity_n_m_per_arcmin`` beside the TE metrics
(:func:`~rvmodel.study.runner.analysed_metrics`).  Without it a run costs what a
TE run costs, and a limit on those columns is refused.  ``compliance`` chooses the
parameter set of the parts between the contacts (a name of
:data:`~rvmodel.reducer.parameters.COMPLIANCE_SETS`).

Meaning of a distribution (um).  In ``pattern`` mode it is the distribution
of the pattern's magnitude ``e`` (:func:`~rvmodel.study.catalogue.pattern_error_set`).
In ``unit`` mode it is the distribution of each element's own value, drawn
independently: each pin's deviation, each tooth's profile value, each
eccentricity's magnitude (whose phase is then uniform over 0..360 deg), each
bearing's clearance.  Deviations are signed (e.g. ``normal(0, 1.5)``);
clearances must have a support in ``>= 0`` (uniform or truncnorm with
``low >= 0``).  SALib's distributions ``unif``, ``norm`` and ``truncnorm``
are used (truncnorm's mean and sd are those of the untruncated normal).

For the linear (RSS) views each distribution has a nominal value
(:attr:`Distribution.nominal_um`: its mean), a standard deviation
(:attr:`Distribution.std_um`) and a tolerance half-width about the nominal
(:attr:`Distribution.half_width_um`: the distance to the farther bound, 3 sd
for the unbounded normal).

Example
-------
>>> scenario = Scenario.from_dict(EXAMPLE_SCENARIO)
>>> scenario.name, list(scenario.error_types)[:2]
('example', ['cam_eccentricity', 'cam_bore_clearance'])
>>> Scenario.from_dict({**EXAMPLE_SCENARIO, "sobol": {"n_base": 100}})
Traceback (most recent call last):
...
ValueError: scenario.sobol.n_base: expected a power of two, got 100
"""

from __future__ import annotations

import copy
from dataclasses import dataclass, field
import math
from pathlib import Path

import numpy as np

from rvmodel.reducer.errors import error_bound
from rvmodel.reducer.geometry import RVGeometry
from rvmodel.reducer.parameters import COMPLIANCE_SETS, OperatingPoint
from rvmodel.simulation import SOLVERS
from rvmodel.solvers.dynamic import check_dynamic_options
from rvmodel.io.tables import scenario_hash
from rvmodel.io.validation import boolean, choice, integer, mapping, number, read_yaml
from rvmodel.study.catalogue import CLEARANCE_TYPES, DEFAULT_CAM_PHASE_READING, ERROR_TYPES, cam_phase_table
from rvmodel.study.runner import ACCEPTANCE_METRICS, LIMIT_METRICS
from rvmodel.study.torsion import TorsionSettings

#: Options of the dynamic solver a scenario may set (``solver:``), besides its name
#: and steps_per_crank_rev.
SCENARIO_DYNAMIC_OPTIONS = ("numerical_damping", "run_in_revolutions", "max_refinements",
                            "resolution_tolerance_arcsec")

__all__ = ["Distribution", "ErrorVariation", "Limit", "LocalSettings", "SobolSettings", "Scenario", "EXAMPLE_SCENARIO",
           "MODES", "METRICS", "DEFAULT_READINGS", "DECIDE_DEFAULTS"]

MODES = ("pattern", "unit")
METRICS = ("te_max_abs", "te_p2p")
_DISTRIBUTION_FIELDS = {"uniform": ("low", "high"), "normal": ("mean", "sd"),
                        "truncnorm": ("low", "high", "mean", "sd")}
_SALIB_NAMES = {"uniform": "unif", "normal": "norm", "truncnorm": "truncnorm"}

#: The source study's open readings a scenario may choose (docs/model.md, "The source
#: study's open readings"), and the defaults: the cam phase table
#: (:data:`~rvmodel.study.catalogue.CAM_PHASE_READINGS`, or a 2 x 3 table), the
#: bearings' dead zone and the Palmgren stiffness (:class:`~rvmodel.reducer.parameters.ReducerParameters`).
DEFAULT_READINGS = {"cam_phases": DEFAULT_CAM_PHASE_READING, "clearance_shape": "circular",
                    "palmgren_reading": "secant"}

#: A documented example: four error types, two in each mode, at the rated
#: load.  Tests shrink ``solver``, ``local``, ``sobol`` and ``montecarlo``.
EXAMPLE_SCENARIO: dict = {
    "name": "example",
    "error_types": {
        # the source's cam pattern with a magnitude anywhere in a 10 um band
        "cam_eccentricity": {"mode": "pattern", "distribution": {"kind": "uniform", "low": 0.0, "high": 10.0}},
        "cam_bore_clearance": {"mode": "pattern", "distribution": {"kind": "uniform", "low": 0.0, "high": 10.0}},
        # each carrier hole's position error, 3 +- 3 um cut to [0, 10], random direction
        "carrier_hole": {"mode": "unit",
                         "distribution": {"kind": "truncnorm", "low": 0.0, "high": 10.0, "mean": 3.0, "sd": 3.0}},
        # each pin's radial deviation independently, signed
        "pin_radial": {"mode": "unit", "distribution": {"kind": "normal", "mean": 0.0, "sd": 1.5}},
    },
    "operating": {"load_torque_n_m": 784.0, "output_speed_rpm": 15.0},
    # 64 steps per crank revolution, twice the solver's default: the metrics are
    # converged from 16-32 on, but finite-difference sensitivities of a maximum over
    # sampled angles move by up to 2.6 % from 64 to 400 (benchmarks/fd_convergence.py)
    "solver": {"name": "quasistatic", "steps_per_crank_rev": 64},
    "seeds": {"sobol": 20240601, "montecarlo": 7},
    "spec_limit_arcsec": 150.0,
    "spec_metric": "te_max_abs",
    "cam_missing_phase_deg": 0.0,
    "local": {"magnitudes_um": {"start": 0.5, "stop": 15.0, "num": 30}, "rel_step": 0.05, "nominal": True},
    "sobol": {"n_base": 256, "second_order": False, "n_resamples": 1000, "conf_level": 0.95,
              "convergence_min_k": 4},
    "montecarlo": {"n_samples": 2000},
}


#: Bounds of the study's sizes: beyond them a run would not end (or not fit in memory).
MAX_SAMPLES = 10_000_000
MAX_SEED = 2**32 - 1   # numpy's legacy seeding, which SALib uses, takes 32-bit seeds


def _check_extent(type_id: str, distribution: "Distribution", where: str) -> None:
    """The values a distribution gives (its bounds, or mean +- 6 sd for a normal) against the
    bound of the error type in the reference geometry (:func:`rvmodel.reducer.errors.error_bound`)."""
    limit, why = error_bound(type_id, RVGeometry())
    limit_um = limit * 1e6
    if distribution.kind == "normal":
        extent = abs(distribution.mean) + 6 * distribution.sd
        name = "mean" if abs(distribution.mean) >= 6 * distribution.sd else "sd"
        shown = f"mean +- 6 sd reaches {extent:g} um"
        if not extent < limit_um:
            raise ValueError(f"{where}.{name}: expected values of magnitude < {limit_um:g} um ({why}); {shown}")
        return
    # truncnorm: its mean and sd too, or the cut normal degenerates to a bound
    for name in ("high", "low", "mean", "sd"):
        value = getattr(distribution, name)
        if value is not None and not abs(value) < limit_um:
            raise ValueError(f"{where}.{name}: expected values of magnitude < {limit_um:g} um ({why}); "
                             f"got {value:g}")


@dataclass(frozen=True)
class Distribution:
    """A distribution of an error value, um: uniform(low, high), normal(mean, sd) or
    truncnorm(low, high, mean, sd) (mean, sd of the untruncated normal, as SALib)."""

    kind: str
    low: float | None = None
    high: float | None = None
    mean: float | None = None
    sd: float | None = None

    @classmethod
    def from_dict(cls, data, where: str) -> "Distribution":
        if not isinstance(data, dict):
            raise ValueError(f"{where}: expected a mapping such as {{kind: uniform, low: 0, high: 10}}, got {data!r}")
        kind = choice(data.get("kind"), f"{where}.kind", sorted(_DISTRIBUTION_FIELDS))
        names = _DISTRIBUTION_FIELDS[kind]
        mapping(data, where, {"kind", *names}, set(names))
        values = {n: number(data[n], f"{where}.{n}") for n in names}
        if "high" in values and not values["high"] > values["low"]:
            raise ValueError(f"{where}.high: expected > low ({values['low']}), got {values['high']}")
        if "sd" in values and not values["sd"] > 0:
            raise ValueError(f"{where}.sd: expected > 0, got {values['sd']}")
        return cls(kind, **values)

    def to_dict(self) -> dict:
        return {"kind": self.kind, **{n: getattr(self, n) for n in _DISTRIBUTION_FIELDS[self.kind]}}

    # SALib's name and bounds
    @property
    def salib_dist(self) -> str:
        return _SALIB_NAMES[self.kind]

    @property
    def salib_bounds(self) -> list[float]:
        return {"uniform": [self.low, self.high], "normal": [self.mean, self.sd],
                "truncnorm": [self.low, self.high, self.mean, self.sd]}[self.kind]

    def scipy(self):
        """The frozen scipy.stats distribution."""
        from scipy import stats  # here, not at the top: scipy.stats costs a second of every job's start-up
        if self.kind == "uniform":
            return stats.uniform(loc=self.low, scale=self.high - self.low)
        if self.kind == "normal":
            return stats.norm(loc=self.mean, scale=self.sd)
        a, b = (self.low - self.mean) / self.sd, (self.high - self.mean) / self.sd
        return stats.truncnorm(a, b, loc=self.mean, scale=self.sd)

    @property
    def lower_bound(self) -> float:
        return -math.inf if self.kind == "normal" else self.low

    @property
    def nominal_um(self) -> float:
        """The mean of the distribution: the nominal value of the linear views."""
        return float(self.scipy().mean())

    @property
    def std_um(self) -> float:
        return float(self.scipy().std())

    @property
    def half_width_um(self) -> float:
        """Tolerance half-width about the nominal: farther bound, or 3 sd for a normal."""
        if self.kind == "normal":
            return 3.0 * self.sd
        return max(self.high - self.nominal_um, self.nominal_um - self.low)


@dataclass(frozen=True)
class ErrorVariation:
    """How one error type varies: ``mode`` 'pattern' or 'unit', and its distribution."""

    mode: str
    distribution: Distribution

    def to_dict(self) -> dict:
        return {"mode": self.mode, "distribution": self.distribution.to_dict()}


@dataclass(frozen=True)
class LocalSettings:
    """The local (five-point) study: magnitude grid (um), relative step, nominal-set study on/off,
    and optionally its own resolution ``steps_per_crank_rev`` (finite differences of a
    maximum over sampled angles converge more slowly than the maximum itself; see
    benchmarks/fd_convergence.py).  None: the scenario's solver resolution."""

    magnitudes_um: tuple[float, ...]
    rel_step: float = 0.05
    nominal: bool = True
    grid: dict | None = None  # the {start, stop, num} form, kept for to_dict
    steps_per_crank_rev: int | None = None

    def to_dict(self) -> dict:
        grid = dict(self.grid) if self.grid is not None else list(self.magnitudes_um)
        out = {"magnitudes_um": grid, "rel_step": self.rel_step, "nominal": self.nominal}
        if self.steps_per_crank_rev is not None:
            out["steps_per_crank_rev"] = self.steps_per_crank_rev
        return out


@dataclass(frozen=True)
class SobolSettings:
    """Saltelli design size and the analysis options."""

    n_base: int = 256
    second_order: bool = False
    n_resamples: int = 1000
    conf_level: float = 0.95
    convergence_min_k: int | None = None

    @property
    def min_k(self) -> int:
        """Smallest prefix 2**k of the convergence table (default: 4 doublings below n_base, k >= 2)."""
        k_max = self.n_base.bit_length() - 1
        if self.convergence_min_k is not None:
            return self.convergence_min_k
        return max(1, min(k_max, max(2, k_max - 4)))

    def to_dict(self) -> dict:
        return {"n_base": self.n_base, "second_order": self.second_order, "n_resamples": self.n_resamples,
                "conf_level": self.conf_level, "convergence_min_k": self.min_k}


@dataclass(frozen=True)
class Limit:
    """Acceptance limits of one metric column (e.g. ``te_p2p_arcsec``), in that column's unit:
    a unit conforms when ``lower <= value <= upper``; None is no limit on that side."""

    metric: str
    lower: float | None = None
    upper: float | None = None

    def to_dict(self) -> dict:
        return {k: v for k, v in (("min", self.lower), ("max", self.upper)) if v is not None}


#: Fields and defaults of the optional decision sections (rvmodel.study.decide);
#: ``allocation`` also takes target_yield or target_ppm, cost_weights and metrics.
DECIDE_DEFAULTS = {
    "surrogate": {"max_degree": 4, "q_norm": 1.0, "n_bootstrap": 100, "conf_level": 0.95, "seed": 0, "fit_blocks": 0},
    "rare_event": {"n_samples": 1000, "conf_level": 0.95, "seed": 0},
    "allocation": {"min_scale": 0.25, "max_scale": 2.0, "n_train": 400, "n_test": 100, "n_samples": 20000,
                   "n_verify": 1000, "seed": 0, "max_corrections": 2, "surrogate_error": True,
                   "n_crude": 0},
}
_DECIDE_INTEGERS = {"max_degree": 1, "n_bootstrap": 2, "seed": 0, "n_samples": 10, "n_train": 10, "n_test": 2,
                    "n_verify": 10, "fit_blocks": 0, "max_corrections": 0,
                    "n_crude": 0}


def _limits(raw, where: str) -> dict[str, Limit]:
    if not isinstance(raw, dict):
        raise ValueError(f"{where}: expected a mapping of metric column to {{min, max}}, got {raw!r}")
    limits = {}
    for metric, bounds in raw.items():
        at = f"{where}.{metric}"
        if metric not in LIMIT_METRICS:
            raise ValueError(f"{at}: not a metric the runs produce; expected one of {list(LIMIT_METRICS)}")
        bounds = mapping(bounds, at, {"min", "max"})
        if not bounds:
            raise ValueError(f"{at}: expected min and/or max")
        # a TE beyond a full output turn is no limit; every metric but the mean TE is >= 0
        turn = {"arcsec": 1_296_000.0, "urad": 2e6 * math.pi, "arcmin": 21_600.0}.get(metric.rsplit("_", 1)[-1])
        sign = {} if metric.startswith("te_mean_") else {"at_least": 0.0}
        span = {} if turn is None else {"below": turn, "why": "a full output turn"}
        lower = number(bounds["min"], f"{at}.min", **sign, **span) if "min" in bounds else None
        upper = number(bounds["max"], f"{at}.max", **sign, **span) if "max" in bounds else None
        if lower is not None and upper is not None and not upper > lower:
            raise ValueError(f"{at}.max: expected > min ({lower}), got {upper}")
        limits[metric] = Limit(metric, lower, upper)
    return limits


def _decide_section(raw, name: str, error_types, limits) -> dict | None:
    """A decision section with its defaults filled in (None if absent)."""
    if raw is None:
        return None
    where = f"scenario.{name}"
    defaults = DECIDE_DEFAULTS[name]
    extra = {"target_yield", "target_ppm", "cost_weights", "metrics"} if name == "allocation" else set()
    raw = mapping(raw, where, set(defaults) | extra)
    out = {}
    for key, default in defaults.items():
        value = raw.get(key, default)
        if isinstance(default, bool):
            out[key] = boolean(value, f"{where}.{key}")
        elif key in _DECIDE_INTEGERS:
            at_most = {"seed": MAX_SEED, "max_degree": 10, "max_corrections": 10}.get(key, MAX_SAMPLES)
            out[key] = integer(value, f"{where}.{key}", at_least=_DECIDE_INTEGERS[key], at_most=at_most)
        else:
            out[key] = number(value, f"{where}.{key}")
            if key in ("q_norm", "conf_level") and not 0 < out[key] <= (1 if key == "q_norm" else 1 - 1e-12):
                raise ValueError(f"{where}.{key}: expected in (0, 1{']' if key == 'q_norm' else ')'}, got {value!r}")
    if name != "allocation":
        return out
    if not 0 < out["min_scale"] <= 1 <= out["max_scale"]:
        raise ValueError(f"{where}.min_scale, max_scale: expected 0 < min_scale <= 1 <= max_scale, got "
                         f"{out['min_scale']}, {out['max_scale']}")
    targets = [k for k in ("target_yield", "target_ppm") if k in raw]
    if len(targets) != 1:
        raise ValueError(f"{where}: expected exactly one of target_yield, target_ppm, got {targets}")
    target = number(raw[targets[0]], f"{where}.{targets[0]}")
    probability = 1.0 - target if targets[0] == "target_yield" else 1e-6 * target
    if not 0 < probability < 1:
        raise ValueError(f"{where}.{targets[0]}: expected a yield in (0, 1) or a ppm in (0, 1e6), got {target!r}")
    out[targets[0]] = target
    out["target_failure_probability"] = probability
    weights = mapping(raw.get("cost_weights", {}), f"{where}.cost_weights", set(error_types))
    out["cost_weights"] = {t: 1.0 for t in error_types}
    for type_id, weight in weights.items():
        out["cost_weights"][type_id] = number(weight, f"{where}.cost_weights.{type_id}")
        if not out["cost_weights"][type_id] > 0:
            raise ValueError(f"{where}.cost_weights.{type_id}: expected > 0, got {weight!r}")
    metrics = raw.get("metrics", list(limits))
    if (not isinstance(metrics, list) or not metrics
            or any(not isinstance(m, str) or m not in limits for m in metrics)):
        raise ValueError(f"{where}.metrics: expected a non-empty list of limited metric columns "
                         f"{list(limits)}, got {metrics!r}")
    out["metrics"] = list(metrics)
    return out


@dataclass(frozen=True)
class Scenario:
    """A validated tolerance scenario (see the module docstring for the format)."""

    name: str
    error_types: dict[str, ErrorVariation]
    load_torque_n_m: float = 784.0
    output_speed_rpm: float = 15.0
    solver: str = "quasistatic"
    steps_per_crank_rev: int = 64
    solver_options: dict = field(default_factory=dict)  # the dynamic solver's, as given
    seed_sobol: int = 0
    seed_montecarlo: int = 1
    spec_limit_arcsec: float | None = 120.0
    spec_metric: str = "te_max_abs"
    cam_missing_phase_deg: float = 0.0
    readings: dict = field(default_factory=lambda: dict(DEFAULT_READINGS))  # the source's open readings, as given
    compare_readings_um: float | None = None  # run the local study under every reading at this magnitude
    local: LocalSettings = field(default_factory=lambda: LocalSettings(tuple(np.linspace(0.5, 15.0, 30))))
    sobol: SobolSettings = field(default_factory=SobolSettings)
    n_montecarlo: int = 1000
    extra_limits: dict = field(default_factory=dict)  # the ``limits`` section, metric -> Limit
    surrogate: dict | None = None
    rare_event: dict | None = None
    allocation: dict | None = None
    acceptance: TorsionSettings | None = None  # the torsion test of every run, or None: TE only
    compliance: str = "contact_only"           # the parameter set outside the contacts

    @property
    def limits(self) -> dict[str, Limit]:
        """Every limit: the spec limit (``spec_metric <= spec_limit_arcsec``) first, then ``limits``."""
        spec = {} if self.spec_limit_arcsec is None else {
            f"{self.spec_metric}_arcsec": Limit(f"{self.spec_metric}_arcsec", upper=self.spec_limit_arcsec)}
        return spec | self.extra_limits

    # -- reading ---------------------------------------------------------------------
    @classmethod
    def from_dict(cls, data: dict, name: str | None = None) -> "Scenario":
        """Validate ``data`` completely and build the scenario.

        ``name`` overrides ``data['name']`` (e.g. the file stem)."""
        top = {"name", "error_types", "operating", "solver", "seeds", "spec_limit_arcsec", "spec_metric",
               "cam_missing_phase_deg", "readings", "compare_readings", "local", "sobol", "montecarlo", "limits",
               "acceptance", "compliance", *DECIDE_DEFAULTS}
        # a limit is required: spec_limit_arcsec, or a limits section
        has_limits = isinstance(data, dict) and bool(data.get("limits"))
        data = mapping(data, "scenario", top, {"error_types"} | (set() if has_limits else {"spec_limit_arcsec"}))
        name = name if name is not None else data.get("name", "scenario")
        if not isinstance(name, str) or not name or not all(c.isalnum() or c in "_-." for c in name):
            raise ValueError(f"scenario.name: expected a non-empty name of letters, digits, '_', '-', '.', got {name!r}")

        raw_types = data["error_types"]
        if not isinstance(raw_types, dict) or not raw_types:
            raise ValueError(f"scenario.error_types: expected a non-empty mapping of error types, got {raw_types!r}")
        error_types = {}
        for type_id, entry in raw_types.items():
            where = f"scenario.error_types.{type_id}"
            if type_id not in ERROR_TYPES:
                raise ValueError(f"{where}: unknown error type; expected one of {sorted(ERROR_TYPES)}")
            entry = mapping(entry, where, {"mode", "distribution"}, {"distribution"})
            mode = entry.get("mode", "pattern")
            if mode not in MODES:
                raise ValueError(f"{where}.mode: expected one of {list(MODES)}, got {mode!r}")
            distribution = Distribution.from_dict(entry["distribution"], f"{where}.distribution")
            if type_id in CLEARANCE_TYPES and not distribution.lower_bound >= 0:
                field_name = "kind" if distribution.kind == "normal" else "low"
                raise ValueError(f"{where}.distribution.{field_name}: a clearance cannot be negative; use uniform "
                                 f"or truncnorm with low >= 0")
            _check_extent(type_id, distribution, f"{where}.distribution")
            error_types[type_id] = ErrorVariation(mode, distribution)

        operating = mapping(data.get("operating", {}), "scenario.operating", {"load_torque_n_m", "output_speed_rpm"})
        point = OperatingPoint.from_dict({"load_torque_n_m": 784.0, "output_speed_rpm": 15.0, **operating},
                                         "scenario.operating")
        load, speed = point.load_torque, point.output_speed_rpm

        solver = mapping(data.get("solver", {}), "scenario.solver",
                          {"name", "steps_per_crank_rev", *SCENARIO_DYNAMIC_OPTIONS})
        solver_name = choice(solver.get("name", "quasistatic"), "scenario.solver.name", sorted(SOLVERS))
        steps = integer(solver.get("steps_per_crank_rev", 64), "scenario.solver.steps_per_crank_rev", at_least=4,
                        at_most=100_000)
        solver_options = {k: v for k, v in solver.items() if k in SCENARIO_DYNAMIC_OPTIONS}
        if solver_options and solver_name != "dynamic":
            raise ValueError(f"scenario.solver.{sorted(solver_options)[0]}: an option of the dynamic solver, "
                             f"but scenario.solver.name is {solver_name!r}")
        check_dynamic_options("scenario.solver.", **solver_options)

        seeds = mapping(data.get("seeds", {}), "scenario.seeds", {"sobol", "montecarlo"})
        seed_sobol = integer(seeds.get("sobol", 0), "scenario.seeds.sobol", at_least=0, at_most=MAX_SEED)
        seed_montecarlo = integer(seeds.get("montecarlo", 1), "scenario.seeds.montecarlo", at_least=0,
                                  at_most=MAX_SEED)

        limit = None
        if "spec_limit_arcsec" in data:
            limit = number(data["spec_limit_arcsec"], "scenario.spec_limit_arcsec", above=0.0)
        spec_metric = choice(data.get("spec_metric", "te_max_abs"), "scenario.spec_metric", METRICS)
        extra_limits = _limits(data.get("limits", {}), "scenario.limits")
        acceptance = data.get("acceptance")
        if acceptance is not None:
            acceptance = TorsionSettings.from_dict(acceptance, "scenario.acceptance")
            acceptance.rated_torque(point)  # a zero operating load needs acceptance.rated_torque_n_m
        for metric in extra_limits:
            if metric in ACCEPTANCE_METRICS and acceptance is None:
                raise ValueError(f"scenario.limits.{metric}: the runs compute {metric} only with an acceptance "
                                 "section (the torsion test); add scenario.acceptance, e.g. {}")
        compliance = choice(data.get("compliance", "contact_only"), "scenario.compliance", sorted(COMPLIANCE_SETS))
        if limit is not None and f"{spec_metric}_arcsec" in extra_limits:
            raise ValueError(f"scenario.limits.{spec_metric}_arcsec: also set by spec_metric and "
                             "spec_limit_arcsec; give it once")
        all_limits = ({f"{spec_metric}_arcsec": None} if limit is not None else {}) | extra_limits
        decide = {name: _decide_section(data.get(name), name, error_types, all_limits) for name in DECIDE_DEFAULTS}
        cam_phase = number(data.get("cam_missing_phase_deg", 0.0), "scenario.cam_missing_phase_deg")
        readings = cls._readings(data.get("readings", {}), cam_phase)
        compare = data.get("compare_readings")
        if compare is not None:
            compare = mapping(compare, "scenario.compare_readings", {"magnitude_um"}, {"magnitude_um"})
            compare = number(compare["magnitude_um"], "scenario.compare_readings.magnitude_um", above=0.0, unit="um")

        local = cls._local(data.get("local", {}))
        sobol = cls._sobol(data.get("sobol", {}))
        montecarlo = mapping(data.get("montecarlo", {}), "scenario.montecarlo", {"n_samples"})
        n_montecarlo = integer(montecarlo.get("n_samples", 1000), "scenario.montecarlo.n_samples", at_least=2,
                               at_most=MAX_SAMPLES)
        # the local sweep runs every error type up to its largest stencil point
        reach = max(*local.magnitudes_um, compare or 0.0) * (1 + 2 * local.rel_step)
        for type_id in error_types:
            bound, why = error_bound(type_id, RVGeometry())
            if not reach < bound * 1e6:
                which = "compare_readings.magnitude_um" if compare and compare > max(local.magnitudes_um) \
                    else "local.magnitudes_um"
                raise ValueError(f"scenario.{which}: the stencil reaches {reach:g} um, but "
                                 f"{type_id} must stay below {bound * 1e6:g} um ({why})")

        return cls(name=name, error_types=error_types, load_torque_n_m=load, output_speed_rpm=speed,
                   solver=solver_name, steps_per_crank_rev=steps, solver_options=solver_options,
                   seed_sobol=seed_sobol,
                   seed_montecarlo=seed_montecarlo, spec_limit_arcsec=limit, spec_metric=spec_metric,
                   cam_missing_phase_deg=cam_phase, readings=readings, compare_readings_um=compare,
                   local=local, sobol=sobol, n_montecarlo=n_montecarlo,
                   extra_limits=extra_limits, acceptance=acceptance, compliance=compliance, **decide)

    @staticmethod
    def _readings(data, cam_missing_phase_deg: float) -> dict:
        """The source's open readings (:data:`DEFAULT_READINGS`), validated and defaults filled in."""
        where = "scenario.readings"
        data = {**DEFAULT_READINGS, **mapping(data, where, set(DEFAULT_READINGS))}
        cams = data["cam_phases"]
        cam_phase_table(cams, cam_missing_phase_deg, f"{where}.cam_phases")  # validates
        if cam_missing_phase_deg != 0.0 and cams != DEFAULT_CAM_PHASE_READING:
            raise ValueError(f"scenario.cam_missing_phase_deg: fills the phase the reading "
                             f"{DEFAULT_CAM_PHASE_READING!r} leaves missing, but {where}.cam_phases is {cams!r}")
        from rvmodel.reducer.elements import CLEARANCE_SHAPES
        from rvmodel.reducer.parameters import PALMGREN_READINGS
        for key, allowed in (("clearance_shape", CLEARANCE_SHAPES), ("palmgren_reading", PALMGREN_READINGS)):
            choice(data[key], f"{where}.{key}", allowed)
        if not isinstance(cams, str):
            cams = [[float(p) for p in row] for row in cams]
        return {**data, "cam_phases": cams}

    @property
    def cam_phases_deg(self) -> tuple[tuple[float, ...], ...]:
        """The cam eccentricity pattern's phase table, [disc j][crank i] (deg)."""
        return cam_phase_table(self.readings["cam_phases"], self.cam_missing_phase_deg)

    @staticmethod
    def _local(data) -> LocalSettings:
        where = "scenario.local"
        data = mapping(data, where, {"magnitudes_um", "rel_step", "nominal", "steps_per_crank_rev"})
        raw = data.get("magnitudes_um", {"start": 0.5, "stop": 15.0, "num": 30})
        grid = None
        if isinstance(raw, dict):
            raw = mapping(raw, f"{where}.magnitudes_um", {"start", "stop", "num"}, {"start", "stop", "num"})
            start = number(raw["start"], f"{where}.magnitudes_um.start", above=0.0, why="the step is relative")
            stop = number(raw["stop"], f"{where}.magnitudes_um.stop", above=0.0)
            num = integer(raw["num"], f"{where}.magnitudes_um.num", at_least=1, at_most=10_000)
            if not stop >= start:
                raise ValueError(f"{where}.magnitudes_um.stop: expected >= start ({start}), got {stop}")
            grid = {"start": start, "stop": stop, "num": num}
            magnitudes = tuple(float(x) for x in np.linspace(start, stop, num))
        elif isinstance(raw, (list, tuple)) and raw:
            magnitudes = tuple(number(x, f"{where}.magnitudes_um[{i}]") for i, x in enumerate(raw))
        else:
            raise ValueError(f"{where}.magnitudes_um: expected a non-empty list or {{start, stop, num}}, got {raw!r}")
        # the stencil's step is relative to e, so e = 0 has no stencil
        for i, e in enumerate(magnitudes):
            if not e > 0:
                raise ValueError(f"{where}.magnitudes_um[{i}]: expected > 0 (the step is relative), got {e}")
        if len(set(magnitudes)) != len(magnitudes):
            raise ValueError(f"{where}.magnitudes_um: values must be distinct")
        rel_step = number(data.get("rel_step", 0.05), f"{where}.rel_step")
        # x - 2h must stay positive, or clearances would go negative
        if not 0 < rel_step < 0.5:
            raise ValueError(f"{where}.rel_step: expected 0 < rel_step < 0.5, got {rel_step}")
        nominal = boolean(data.get("nominal", True), f"{where}.nominal")
        steps = data.get("steps_per_crank_rev")
        if steps is not None:
            steps = integer(steps, f"{where}.steps_per_crank_rev", at_least=4, at_most=100_000)
        return LocalSettings(magnitudes, rel_step, nominal, grid, steps)

    @staticmethod
    def _sobol(data) -> SobolSettings:
        where = "scenario.sobol"
        data = mapping(data, where, {"n_base", "second_order", "n_resamples", "conf_level", "convergence_min_k"})
        n_base = integer(data.get("n_base", 256), f"{where}.n_base", at_least=2, at_most=2**20)
        if n_base & (n_base - 1):
            raise ValueError(f"{where}.n_base: expected a power of two, got {n_base}")
        second_order = boolean(data.get("second_order", False), f"{where}.second_order")
        n_resamples = integer(data.get("n_resamples", 1000), f"{where}.n_resamples", at_least=2, at_most=10**6)
        conf_level = number(data.get("conf_level", 0.95), f"{where}.conf_level")
        if not 0 < conf_level < 1:
            raise ValueError(f"{where}.conf_level: expected 0 < conf_level < 1, got {conf_level}")
        min_k = data.get("convergence_min_k")
        if min_k is not None:
            k_max = n_base.bit_length() - 1
            min_k = integer(min_k, f"{where}.convergence_min_k", at_least=1)
            if min_k > k_max:
                raise ValueError(f"{where}.convergence_min_k: expected <= log2(n_base) = {k_max}, got {min_k}")
        return SobolSettings(n_base, second_order, n_resamples, conf_level, min_k)

    @classmethod
    def from_yaml(cls, path) -> "Scenario":
        """Read and validate a YAML scenario; its name defaults to the file's stem."""
        data = read_yaml(path, "scenario")
        return cls.from_dict(data, name=data.get("name", Path(path).stem))

    # -- writing and use -------------------------------------------------------------
    def to_dict(self) -> dict:
        """The complete scenario, defaults filled in; ``from_dict(to_dict())`` is the same scenario."""
        out = {
            "name": self.name,
            "error_types": {t: v.to_dict() for t, v in self.error_types.items()},
            "operating": {"load_torque_n_m": self.load_torque_n_m, "output_speed_rpm": self.output_speed_rpm},
            "solver": {"name": self.solver, "steps_per_crank_rev": self.steps_per_crank_rev,
                       **self.solver_options},
            "seeds": {"sobol": self.seed_sobol, "montecarlo": self.seed_montecarlo},
            "spec_limit_arcsec": self.spec_limit_arcsec,
            "spec_metric": self.spec_metric,
            "cam_missing_phase_deg": self.cam_missing_phase_deg,
            "readings": copy.deepcopy(self.readings),
            **({} if self.compare_readings_um is None else
               {"compare_readings": {"magnitude_um": self.compare_readings_um}}),
            "local": self.local.to_dict(),
            "sobol": self.sobol.to_dict(),
            "montecarlo": {"n_samples": self.n_montecarlo},
        }
        if self.spec_limit_arcsec is None:
            del out["spec_limit_arcsec"]
        if self.extra_limits:
            out["limits"] = {m: limit.to_dict() for m, limit in self.extra_limits.items()}
        # absent when off, so that the scenarios without them keep their hash
        if self.acceptance is not None:
            out["acceptance"] = self.acceptance.to_dict()
        if self.compliance != "contact_only":
            out["compliance"] = self.compliance
        for name in DECIDE_DEFAULTS:   # absent sections stay absent (and out of the hash)
            section = getattr(self, name)
            if section is not None:
                out[name] = {k: v for k, v in section.items() if k != "target_failure_probability"}
        return out

    def hash(self) -> str:
        """Stable identifier of the scenario (:func:`rvmodel.io.tables.scenario_hash` of :meth:`to_dict`)."""
        return scenario_hash(self.to_dict())

    def simulation_kwargs(self) -> dict:
        """Keyword arguments of :func:`rvmodel.run_metrics` (all but ``errors``); ``acceptance``
        only when the scenario has that section."""
        from rvmodel.reducer.parameters import ReducerParameters  # the model's own validation applies
        make = COMPLIANCE_SETS[self.compliance]
        kwargs = {"operating": OperatingPoint(load_torque=self.load_torque_n_m, output_speed_rpm=self.output_speed_rpm),
                  "parameters": ReducerParameters(clearance_shape=self.readings["clearance_shape"],
                                                  palmgren_reading=self.readings["palmgren_reading"],
                                                  compliance=None if make is None else make()),
                  "solver": self.solver, "steps_per_crank_rev": self.steps_per_crank_rev, **self.solver_options}
        if self.acceptance is not None:
            kwargs["acceptance"] = self.acceptance
        return kwargs

    def local_simulation_kwargs(self) -> dict:
        """As :meth:`simulation_kwargs`, at the local study's own resolution if it has one."""
        kwargs = self.simulation_kwargs()
        if self.local.steps_per_crank_rev is not None:
            kwargs["steps_per_crank_rev"] = self.local.steps_per_crank_rev
        return kwargs

    def replaced(self, **changes) -> "Scenario":
        """A copy with top-level sections of the dict form replaced, re-validated
        (e.g. ``replaced(solver={'steps_per_crank_rev': 8})``)."""
        data = copy.deepcopy(self.to_dict())
        data.update(changes)
        return Scenario.from_dict(data)
