"""The default resolutions are converged: within 1 % of the doubled resolution on max |TE|
(the full study is benchmarks/convergence.py)."""

import pytest

from rvmodel import ErrorSet, OperatingPoint, simulate, te_metrics
from rvmodel.solvers.quasistatic import DEFAULT_QUASISTATIC_STEPS
from rvmodel.solvers.dynamic import DEFAULT_DYNAMIC_STEPS

CAM_ERROR = ErrorSet.from_dict({"cam_eccentricity": {"magnitude_um": 5, "phase_deg": [[90, 270, 0], [270, 180, 90]]}})


@pytest.mark.parametrize("solver, default", [("quasistatic", DEFAULT_QUASISTATIC_STEPS),
                                             ("dynamic", DEFAULT_DYNAMIC_STEPS)])
def test_default_resolution_is_within_one_percent_of_the_doubled(solver, default):
    at_default = te_metrics(simulate(CAM_ERROR, None, OperatingPoint(), solver, steps_per_crank_rev=default).te)
    doubled = te_metrics(simulate(CAM_ERROR, None, OperatingPoint(), solver, steps_per_crank_rev=2 * default).te)
    for metric in ("te_max_abs_arcsec", "te_p2p_arcsec"):
        assert at_default[metric] == pytest.approx(doubled[metric], rel=0.01)
