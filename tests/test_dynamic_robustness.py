"""The dynamic solver on loose tolerance sets where a crank rattles in its mesh backlash.

Error sets of the loose scenario's Monte Carlo design (tests/data), on which the solver
used to fail at the default 400 steps per crank revolution:

* ``loose_montecarlo_1``: the third crank's sun-planet mesh opens (it carries no load),
  the crank chatters at the Nyquist frequency of the time step and the mechanism runs
  away (carrier rotations of radians).  Before that, in the run-in, a Newton iteration
  stalled: its line search shortened every chord step, and a shortened chord step
  never refreshed the tangent, so it crept to the iteration limit.
* ``loose_montecarlo_69``: the same run-away at 400 and at 800 steps (1600 resolve it).
* ``loose_montecarlo_84``: a bounded chatter at 400 steps, which is not detected yet
  (docs/model.md); kept for the next detector.
"""

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from rvmodel import ConvergenceError, ErrorSet, build_model, solve_dynamic, solve_quasistatic
from rvmodel.metrics import ARCSEC_PER_RAD
from rvmodel.solvers.quasistatic import output_angles
from rvmodel.solvers.result import MOTION_UNSTABLE

SETS = json.loads((Path(__file__).parent / "data" / "rattling_crank_error_sets.json").read_text())
STEPS = 400  # the dynamic default, at which both sets rattle


def _model(name):
    return build_model(None, ErrorSet.from_dict(SETS[name]))


@pytest.fixture(scope="module")
def rattling():
    model = _model("loose_montecarlo_1")
    return model, solve_dynamic(model, steps_per_crank_rev=STEPS), solve_quasistatic(model, steps_per_crank_rev=STEPS)


def test_a_chattering_run_is_integrated_again_with_a_finer_step(rattling):
    model, dynamic, _ = rattling
    assert dynamic.options["time_steps_per_crank_rev"] == 2 * STEPS
    assert len(dynamic.options["failed_integrations"]) == 1
    assert "left the range of physical deviations" in dynamic.options["failed_integrations"][0]
    # recorded on the requested grid all the same
    assert dynamic.steps_per_crank_rev == STEPS
    np.testing.assert_array_equal(dynamic.output_angle, output_angles(model, STEPS))


def test_the_refined_run_agrees_with_the_quasistatic_limit(rattling):
    """At rated speed the dynamic and quasi-static TE differ by well under 1 arcsec (spec 4)."""
    _, dynamic, quasistatic = rattling
    p2p = [np.ptp(r.te) * ARCSEC_PER_RAD for r in (dynamic, quasistatic)]
    assert abs(p2p[0] - p2p[1]) < 0.1, p2p
    assert np.max(np.abs(dynamic.te - quasistatic.te)) * ARCSEC_PER_RAD < 1.0


def test_without_refinement_the_run_away_is_an_error_not_a_result():
    """The run-in Newton solve that stalled now converges: what stops the coarse run is
    the run-away, found by the deviation check, not the iteration limit (nor a "converged"
    TE of 1e6 arcsec)."""
    with pytest.raises(ConvergenceError) as caught:
        solve_dynamic(_model("loose_montecarlo_1"), steps_per_crank_rev=STEPS, max_refinements=0)
    assert caught.value.status == MOTION_UNSTABLE
    assert "Try more steps per crank revolution" in str(caught.value)


def test_the_error_names_every_integration_tried():
    """``loose_montecarlo_69`` rattles at 400 and at 800 steps (it needs 1600)."""
    with pytest.raises(ConvergenceError) as caught:
        solve_dynamic(_model("loose_montecarlo_69"), steps_per_crank_rev=STEPS, max_refinements=1)
    notes = "\n".join(getattr(caught.value, "__notes__", []))
    assert "400 steps per crank revolution" in notes and "800 steps per crank revolution" in notes


def test_convergence_error_survives_pickling():
    """Worker processes (joblib) send it back to the parent."""
    error = ConvergenceError("dynamic", 12, 0.5, MOTION_UNSTABLE, 3e-4)
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.solver, copy.step, copy.output_angle, copy.status, copy.residual) == ("dynamic", 12, 0.5, 4, 3e-4)
    assert str(copy) == str(error)


@pytest.mark.parametrize("value", [-1, 1.5, True])
def test_max_refinements_is_validated(value):
    with pytest.raises(ValueError, match="max_refinements"):
        solve_dynamic(build_model(), steps_per_crank_rev=16, max_refinements=value)
