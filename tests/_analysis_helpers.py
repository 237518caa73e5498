"""Small, coarse scenarios shared by the analysis tests (S = 8 steps per crank revolution)."""

import copy

from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario

COARSE_STEPS = 8


def small_scenario(**changes) -> Scenario:
    """The example scenario at a coarse resolution and tiny sizes, with top-level sections replaced."""
    data = copy.deepcopy(EXAMPLE_SCENARIO)
    data.update({
        "solver": {"name": "quasistatic", "steps_per_crank_rev": COARSE_STEPS},
        "local": {"magnitudes_um": [2.0, 6.0], "rel_step": 0.05, "nominal": True},
        "sobol": {"n_base": 16, "second_order": False, "n_resamples": 50, "conf_level": 0.95},
        "montecarlo": {"n_samples": 24},
    })
    data.update(changes)
    return Scenario.from_dict(data)


PATTERN_TYPES = {
    "cam_eccentricity": {"mode": "pattern", "distribution": {"kind": "uniform", "low": 0.0, "high": 10.0}},
    "cam_bore_clearance": {"mode": "pattern", "distribution": {"kind": "uniform", "low": 0.0, "high": 10.0}},
    "carrier_hole": {"mode": "pattern", "distribution": {"kind": "uniform", "low": 0.0, "high": 10.0}},
}
