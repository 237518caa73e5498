"""The dynamic solver on loose tolerance sets where a crank rattles in its mesh backlash.

Error sets of the loose scenario's Monte Carlo design (tests/data), on which the solver
used to fail at the default 400 steps per crank revolution:

* ``loose_montecarlo_1``: the third crank's sun-planet mesh opens (it carries no load),
  the crank chatters at the Nyquist frequency of the time step and the mechanism runs
  away (carrier rotations of radians).  Before that, in the run-in, a Newton iteration
  stalled: its line search shortened every chord step, and a shortened chord step
  never refreshed the tangent, so it crept to the iteration limit.
* ``loose_montecarlo_69``: the same run-away at 400 and at 800 steps (1600 resolve it).
* ``loose_montecarlo_84``: a bounded chatter at 400 steps: an unloaded crank's mesh
  contact opens and closes from step to step, its impacts jolt the discs, and TE(t)
  carries one-step spikes (p2p 72 arcsec against the quasi-static 48.2).  The
  resolution check finds the spikes and refines until halving the step changes TE by
  less than its tolerance.
"""

import json
import pickle
from pathlib import Path

import numpy as np
import pytest

from rvmodel import ConvergenceError, ErrorSet, build_model, solve_dynamic, solve_quasistatic
from rvmodel.metrics import ARCSEC_PER_RAD
from rvmodel.solvers.quasistatic import output_angles
from rvmodel.solvers.dynamic import te_spike
from rvmodel.solvers.result import MOTION_UNSTABLE, RESOLUTION_UNCONVERGED

SETS = json.loads((Path(__file__).parent / "data" / "rattling_crank_error_sets.json").read_text())
STEPS = 400  # the dynamic default, at which both sets rattle


# The sets rattle in the mesh's backlash: the drive-flank-only mesh of the source study,
# here a backlash of 10 mm, which no crank closes before the solver's 5 mm limit on any
# deviation (with the default backlash of zero the back flank holds the unloaded crank,
# and nothing rattles).
NO_BACK_FLANK = {"sun_planet_backlash": {"clearance_um": 1e4}}


def _model(name):
    return build_model(None, ErrorSet.from_dict({**SETS[name], **NO_BACK_FLANK}))


@pytest.fixture(scope="module")
def rattling():
    model = _model("loose_montecarlo_1")
    return model, solve_dynamic(model, steps_per_crank_rev=STEPS), solve_quasistatic(model, steps_per_crank_rev=STEPS)


@pytest.mark.slow
def test_a_chattering_run_is_integrated_again_with_a_finer_step(rattling):
    model, dynamic, _ = rattling
    failed = dynamic.options["failed_integrations"]
    assert len(failed) == 1 and failed[0].startswith(f"{STEPS} steps per crank revolution")
    assert "left the range of physical deviations" in failed[0]
    # after a failure no spike test vouches for a run: the next is compared with its halving
    checks = dynamic.options["resolution_checks"]
    assert checks[0]["test"] == "after_failure" and checks[0]["time_steps_per_crank_rev"] == 2 * STEPS
    checks = checks[1:]
    assert [c["test"] for c in checks] == ["halving"] * len(checks)
    assert checks[0]["time_steps_per_crank_rev"] == 4 * STEPS
    assert checks[-1]["te_arcsec"] <= dynamic.options["resolution_tolerance_arcsec"]
    assert all(c["te_arcsec"] > c["limit_arcsec"] for c in checks[:-1])
    assert dynamic.options["time_steps_per_crank_rev"] == checks[-1]["time_steps_per_crank_rev"]
    # recorded on the requested grid all the same
    assert dynamic.steps_per_crank_rev == STEPS
    np.testing.assert_array_equal(dynamic.output_angle, output_angles(model, STEPS))


@pytest.mark.slow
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
    """``loose_montecarlo_69`` runs away at 400 steps; at 800 it runs away too or runs
    with no halving left to confirm it (max_refinements = 1): an error either way, whose
    notes name both integrations."""
    with pytest.raises(ConvergenceError) as caught:
        solve_dynamic(_model("loose_montecarlo_69"), steps_per_crank_rev=STEPS, max_refinements=1)
    assert caught.value.status in (MOTION_UNSTABLE, RESOLUTION_UNCONVERGED)
    if caught.value.status == RESOLUTION_UNCONVERGED:
        assert "a finer one would have to confirm" in str(caught.value)
    notes = "\n".join(getattr(caught.value, "__notes__", []))
    assert notes.index("400 steps per crank revolution") < notes.index("800 steps per crank revolution")


def test_convergence_error_survives_pickling():
    """Worker processes (joblib) send it back to the parent, notes and all."""
    error = ConvergenceError("dynamic", 12, 0.5, MOTION_UNSTABLE, 3e-4)
    error.add_note("Integrations tried: ...")
    copy = pickle.loads(pickle.dumps(error))
    assert (copy.solver, copy.step, copy.output_angle, copy.status, copy.residual) == ("dynamic", 12, 0.5, 4, 3e-4)
    assert str(copy) == str(error)
    assert copy.__notes__ == ["Integrations tried: ..."]


@pytest.fixture(scope="module")
def chattering():
    model = _model("loose_montecarlo_84")
    return model, solve_dynamic(model, steps_per_crank_rev=STEPS), solve_quasistatic(model, steps_per_crank_rev=STEPS)


@pytest.mark.slow
def test_the_bounded_chatter_is_wrong_without_the_resolution_check(chattering):
    """The premise of the check: unchecked, the 400-step run either runs away or is
    accepted with TE spikes that put its p2p some 20 arcsec off the quasi-static one.
    (The rattle is chaotic: which of the two happens can turn on the last bits of the
    compiled kernels, a fresh compile or a cached one.)"""
    model, _, quasistatic = chattering
    try:
        unchecked = solve_dynamic(model, steps_per_crank_rev=STEPS, resolution_tolerance_arcsec=None,
                                  max_refinements=0)
    except ConvergenceError as error:
        assert error.status == MOTION_UNSTABLE
    else:
        assert np.ptp(unchecked.te - quasistatic.te) * ARCSEC_PER_RAD > 10.0
        assert unchecked.options["resolution_checks"] == []


@pytest.mark.slow
def test_the_resolution_check_refines_the_bounded_chatter(chattering):
    _, dynamic, quasistatic = chattering
    checks = dynamic.options["resolution_checks"]
    failed = dynamic.options["failed_integrations"]
    if failed:  # the 400-step run ran away (see above): every run after it is compared with its halving
        assert len(failed) == 1 and failed[0].startswith(f"{STEPS} steps per crank revolution")
        assert checks[0]["test"] == "after_failure" and checks[0]["time_steps_per_crank_rev"] == 2 * STEPS
        checks = checks[1:]
        assert checks[0]["time_steps_per_crank_rev"] == 4 * STEPS
    else:  # the spike test caught the 400-step run
        assert checks[0]["test"] == "spike" and checks[0]["time_steps_per_crank_rev"] == STEPS
        assert checks[0]["te_arcsec"] > checks[0]["limit_arcsec"]
        checks = checks[1:]
    # halving goes on until it changes TE by less than the tolerance
    assert checks and [c["test"] for c in checks] == ["halving"] * len(checks)
    assert checks[-1]["te_arcsec"] <= dynamic.options["resolution_tolerance_arcsec"]
    assert all(c["te_arcsec"] > c["limit_arcsec"] for c in checks[:-1])
    assert dynamic.options["time_steps_per_crank_rev"] == checks[-1]["time_steps_per_crank_rev"]


@pytest.mark.slow
def test_the_refined_chatter_agrees_with_the_quasistatic_limit(chattering):
    _, dynamic, quasistatic = chattering
    assert abs(np.ptp(dynamic.te) - np.ptp(quasistatic.te)) * ARCSEC_PER_RAD < 0.1
    assert np.max(np.abs(dynamic.te - quasistatic.te)) * ARCSEC_PER_RAD < 1.0


def test_a_check_that_never_passes_is_an_error_naming_each_attempt():
    """A tolerance no halving meets (1e-9 arcsec): the nominal machine at 16 steps,
    whose pin passing is aliased (a fourth difference of about 0.2 arcsec)."""
    model = build_model()
    with pytest.raises(ConvergenceError) as caught:
        solve_dynamic(model, steps_per_crank_rev=16, run_in_revolutions=0.01, max_refinements=1,
                      resolution_tolerance_arcsec=1e-9)
    error = pickle.loads(pickle.dumps(caught.value))
    assert error.status == RESOLUTION_UNCONVERGED and error.step == 32
    assert error.residual * ARCSEC_PER_RAD > 1e-9
    assert "did not converge with the time step" in str(error)
    notes = "\n".join(error.__notes__)
    assert "16 steps per crank revolution: a one-step TE spike" in notes
    assert "32 steps per crank revolution: halving the time step changes TE by" in notes


def test_te_spike_reads_a_one_step_spike_and_ignores_a_resolved_signal():
    spike = np.zeros(40)
    spike[17] = 2.0
    assert te_spike(spike) == (12.0, 15)
    # ten steps per period (the pin passing at the default resolution): 0.15 of the amplitude
    resolved = np.cos(2 * np.pi * np.arange(200) / 10)
    assert te_spike(resolved)[0] == pytest.approx((2 * np.sin(np.pi / 10)) ** 4, rel=1e-3)
    assert te_spike(np.ones(3)) == (0.0, 0)


@pytest.mark.parametrize("value", [0.0, -1.0, np.inf, "0.5", True])
def test_resolution_tolerance_is_validated(value):
    with pytest.raises(ValueError, match="resolution_tolerance_arcsec"):
        solve_dynamic(build_model(), steps_per_crank_rev=16, resolution_tolerance_arcsec=value)


@pytest.mark.parametrize("value", [-1, 1.5, True])
def test_max_refinements_is_validated(value):
    with pytest.raises(ValueError, match="max_refinements"):
        solve_dynamic(build_model(), steps_per_crank_rev=16, max_refinements=value)


def test_predictor_is_validated():
    with pytest.raises(ValueError, match=r"predictor: expected one of \['extrapolation', 'newmark'\], got 'taylor'"):
        solve_dynamic(build_model(), steps_per_crank_rev=16, predictor="taylor")


@pytest.mark.slow
def test_min_refinements_fixes_the_time_step(chattering):
    """A run told to take the refined time step from the start (as a finite-difference
    stencil's points must share one) integrates exactly as the refinement did."""
    model, dynamic, _ = chattering
    halvings = int(np.log2(dynamic.options["time_steps_per_crank_rev"] // STEPS))
    fixed = solve_dynamic(model, steps_per_crank_rev=STEPS, min_refinements=halvings, max_refinements=halvings,
                          resolution_tolerance_arcsec=None)
    assert fixed.time_steps_per_crank_rev == dynamic.time_steps_per_crank_rev
    np.testing.assert_array_equal(fixed.q, dynamic.q)
    assert fixed.options["failed_integrations"] == [] and fixed.options["resolution_checks"] == []


@pytest.mark.parametrize("value", [-1, 3, 1.0, True])
def test_min_refinements_is_validated(value):
    with pytest.raises(ValueError, match="min_refinements"):
        solve_dynamic(build_model(), steps_per_crank_rev=16, min_refinements=value, max_refinements=2)
