"""The lockstep dynamic solver (rvmodel.numerics.lanes): each error set takes the Newton steps
newton_solve would take, and its numbers never depend on the sets beside it."""

import numpy as np
import pytest
from numba import njit

from rvmodel import ErrorSet, build_model
from rvmodel.numerics.assembly import Elements, Newmark, System, reduced_masses
from rvmodel.reducer.elements import N_DOF, N_ELEMENTS, N_PIN_CONTACTS, element_geometry_lanes
from rvmodel.numerics.lanes import LANES, LaneOffsets, PinWindows, lanes_workspace, newton_solve_lanes, residual_lanes
from rvmodel.numerics.newton import NewtonControls, newton_solve, newton_workspace
from rvmodel.solvers import solve_dynamic, solve_dynamic_batch, solve_quasistatic
from rvmodel.solvers.dynamic import DYNAMIC_CHORD_STEP, newmark_coefficients

FAST = dict(steps_per_crank_rev=16, run_in_revolutions=0.02, resolution_tolerance_arcsec=None, max_refinements=0)


# The kernels below are called as the solvers call them, with the literal flags that pick a
# variant, through these wrappers: called from Python with True, each would be compiled
# again as a variant with a run-time flag, which no solver runs (about two minutes of CPU
# with a cold cache; the wrappers themselves compile in a few seconds).
@njit
def _newton_solve_damped(q, system, newmark, elements, controls, workspace):
    """newton_solve as the dynamic solvers call it, with the dampers as a literal True."""
    return newton_solve(q, system, newmark, elements, True, controls, workspace)


@njit
def _residual_lanes_with_tangent(live, q, v, system, newmark, elements, clearance, window_state, F, K, R,
                                 inverse_scale, work, G, norm):
    """residual_lanes as newton_solve_lanes calls it for a tangent: a literal True, the lanes
    that need it as integers."""
    residual_lanes(live, q, v, system, newmark, elements, clearance, window_state, True, F, K, R, inverse_scale, work,
                   G, norm)


def _cam(e):
    return build_model(None, ErrorSet.from_dict({
        "cam_eccentricity": {"magnitude_um": [[e, 0, 0], [0, e, 0]], "phase_deg": [[90, 0, 0], [0, 180, 0]]},
        "cam_bore_clearance": {"clearance_um": [[2.0, 2.0, 0.0], [2.0, 0.0, 2.0]]}}))


def test_a_set_gives_the_same_numbers_whatever_the_sets_beside_it():
    a, b, c = _cam(3.0), _cam(8.0), build_model(None, ErrorSet.from_dict({"carrier_hole": {"magnitude_um": [4.0, 0.0, 2.0]}}))
    alone = solve_dynamic(a, **FAST)
    first, *_ = solve_dynamic_batch([a, b, c], **FAST)
    *_, last = solve_dynamic_batch([c, b] * 3 + [b, a], **FAST)  # a in the last lane of a full batch
    assert np.array_equal(first.q, alone.q)
    assert np.array_equal(last.q, alone.q)
    assert np.array_equal(last.newton_iterations, alone.newton_iterations)


def _profile(order, amplitude_um):
    return build_model(None, ErrorSet.from_dict({
        "disc_profile_radial": {"harmonics": [{"order": order, "amplitude_um": amplitude_um, "disc": 1}]},
        "disc_pitch": {"harmonics": [{"order": order - 1, "amplitude_um": 0.5 * amplitude_um, "phase_deg": 30,
                                      "disc": 2}]}}))


def test_a_set_with_profile_errors_gives_the_same_numbers_beside_sets_of_other_orders():
    """The disc-profile terms of a step are computed once for the batch, up to its highest
    order (rvmodel.reducer.elements._profile_basis): a set's numbers must not depend on that."""
    low = _profile(2, 3.0)
    alone = solve_dynamic(low, **FAST)
    *_, beside = solve_dynamic_batch([_profile(5, 1.0), _cam(3.0), low], **FAST)
    assert np.array_equal(beside.q, alone.q)
    assert np.array_equal(beside.newton_iterations, alone.newton_iterations)


def test_more_sets_than_lanes_and_different_operating_points_are_grouped():
    fast = build_model(None, ErrorSet(), _operating(3000.0))
    models = [_cam(float(e)) for e in range(LANES + 2)] + [fast]
    results = solve_dynamic_batch(models, **FAST)
    assert [r.model for r in results] == models
    assert np.array_equal(results[-1].q, solve_dynamic(fast, **FAST).q)
    assert np.array_equal(results[LANES + 1].q, solve_dynamic(models[LANES + 1], **FAST).q)


def _operating(rpm):
    from rvmodel.reducer.parameters import OperatingPoint
    return OperatingPoint(output_speed_rpm=rpm / 81.0)


def _system(model):
    """The dynamic solver's System of the model (dampers on)."""
    p = model.parameters
    return System(model.mass, model.load, model.table.arrays(), model.regularisation, model.length_scale,
                  p.damping_ratio, p.damping_ramp_depth)


def _lane_elements(s):
    """The lanes' Elements of _newmark_step_inputs, offsets lanes last."""
    return Elements(s["A"], np.ascontiguousarray(s["lane_b"].transpose(1, 2, 0)), s["Adot"],
                    np.ascontiguousarray(s["lane_bdot"].transpose(1, 2, 0)), s["pins"], s["pin_rates"], s["m_eq"])


def _newmark_step_inputs(model, theta, start_offsets):
    """The equations of one dynamic time step at carrier angle theta (400 steps per crank
    revolution), in every lane, about the quasi-static state there; Newton starts from that
    state plus each lane's offset (m, on every DOF)."""
    gamma, beta = newmark_coefficients(0.05)
    dt = 2 * np.pi / 16384 / model.carrier_speed
    c0, c1 = 1.0 / (beta * dt * dt), gamma / (beta * dt)
    q_static = solve_quasistatic(model, steps_per_crank_rev=4).q[0]
    A, Adot = np.empty((N_ELEMENTS, 2, 6)), np.empty((N_ELEMENTS, 2, 6))
    lane_b, lane_bdot = np.zeros((LANES, N_ELEMENTS, 2)), np.zeros((LANES, N_ELEMENTS, 2))
    pins, pin_rates = np.zeros((LANES, 4, N_PIN_CONTACTS)), np.zeros((LANES, 4, N_PIN_CONTACTS))
    stack = lambda x: np.ascontiguousarray(np.stack([x] * LANES))  # noqa: E731
    element_geometry_lanes(theta, model.carrier_speed, model.geo, model.planet_directions, model.disc_directions,
                           model.pin_directions, stack(model.err_vectors), stack(model.err_pins),
                           stack(model.profile), stack(model.profile_orders), A, lane_b, pins, Adot, lane_bdot,
                           pin_rates)
    t = model.table
    m_eq = np.empty(N_ELEMENTS)
    reduced_masses(A, pins[0], t.kind, t.dofs, t.n_local, 1.0 / model.mass, m_eq)
    q0 = np.ascontiguousarray(np.stack([q_static + offset / model.length_scale for offset in start_offsets], 1))
    return dict(q0=q0, q_static=q_static, c0=c0, c1=c1, A=A, Adot=Adot, lane_b=lane_b, lane_bdot=lane_bdot, pins=pins,
                pin_rates=pin_rates, m_eq=m_eq)


@pytest.mark.parametrize("max_iter", [60, 8])
def test_lockstep_newton_takes_the_steps_newton_solve_takes_in_each_lane(max_iter):
    """Starts at the predictor's usual distance and beyond the chord step (fresh tangents,
    in lockstep), and one 0.3 mm away that needs 9 steps: with max_iter = 8 it leaves the
    lockstep and newton_solve, alone, gives its verdict (too many iterations)."""
    model = _cam(5.0)
    offsets = [2e-8, 1e-9, 5 * DYNAMIC_CHORD_STEP, 3e-4, 0.0, 4e-8, 1e-6, 0.0]
    live = np.array([True] * 7 + [False])
    s = _newmark_step_inputs(model, 0.3, offsets)
    c0, c1 = s["c0"], s["c1"]
    acc_const = np.ascontiguousarray(np.repeat((-c0 * s["q_static"])[:, None], LANES, 1))
    vel_const = np.ascontiguousarray(np.repeat((-c1 * s["q_static"])[:, None], LANES, 1))
    t, p = model.table, model.parameters
    lane_clearance = np.ascontiguousarray(np.stack([t.clearance] * LANES))
    q = s["q0"].copy()
    status, iterations = np.zeros(LANES, np.int64), np.zeros(LANES, np.int64)
    norms, alone = np.zeros(LANES), np.zeros(LANES, np.bool_)
    system = _system(model)
    controls = NewtonControls(1e-14, 1e-8, max_iter, DYNAMIC_CHORD_STEP)
    newton_solve_lanes(live, q, system, Newmark(c0, acc_const, c1, vel_const), _lane_elements(s),
                       np.ascontiguousarray(lane_clearance.T),
                       LaneOffsets(s["lane_b"], s["lane_bdot"], lane_clearance), controls, lanes_workspace(N_DOF),
                       newton_workspace(N_DOF), (status, iterations, norms, alone))
    pins = s["pins"][0].copy()
    rates = s["pin_rates"][0].copy()
    for lane in np.flatnonzero(live):
        q_alone = s["q0"][:, lane].copy()
        result = _newton_solve_damped(q_alone, system,
                                      Newmark(c0, acc_const[:, lane].copy(), c1, vel_const[:, lane].copy()),
                                      Elements(s["A"], s["lane_b"][lane], s["Adot"], s["lane_bdot"][lane], pins, rates,
                                               s["m_eq"]), controls, newton_workspace(N_DOF))
        assert (status[lane], iterations[lane]) == result[:2], lane
        assert np.max(np.abs(q[:, lane] - q_alone) * model.length_scale) < 1e-13, lane
    assert alone.tolist() == [False, False, False, max_iter < 9, False, False, False, False]
    assert status[3] == (0 if max_iter >= 9 else 1)  # NEWTON_MAX_ITER
    assert np.array_equal(q[:, 7], s["q0"][:, 7])  # an idle lane is left as it is


def test_the_block_window_is_the_shortest_run_round_the_disc_that_holds_every_near_block():
    from rvmodel.numerics.lanes import _BLOCKS, _WINDOWS, PIN_BLOCK
    rng = np.random.default_rng(7)
    for mask in [1, 2 ** _BLOCKS - 1, 0b1000000001, 0b0110000110] + list(rng.integers(1, 2 ** _BLOCKS, 60)):
        near = {k for k in range(_BLOCKS) if (mask >> k) & 1}
        first, count = _WINDOWS[mask]
        assert first % PIN_BLOCK == 0 and count % PIN_BLOCK == 0
        held = {(first // PIN_BLOCK + k) % _BLOCKS for k in range(count // PIN_BLOCK)}
        assert near <= held, mask
        shortest = min(length for length in range(1, _BLOCKS + 1) for start in range(_BLOCKS)
                       if near <= {(start + k) % _BLOCKS for k in range(length)})
        assert count == shortest * PIN_BLOCK, mask
    assert tuple(_WINDOWS[0]) == (0, 0)


def _lane_residual(model, s, q, start, windows=None):
    """residual_lanes at q in every lane (F, K), with the pin windows of start (or the
    windows given); the lanes' offsets are those of s (_newmark_step_inputs)."""
    from rvmodel.numerics.lanes import pin_windows
    live = np.ones(LANES, np.bool_)
    row_bounds = np.empty((2, 3))
    computed = np.empty((2, 2, LANES), np.int64)
    pin_windows(live, start, s["pins"], computed, row_bounds)
    windows = computed if windows is None else windows
    t, p = model.table, model.parameters
    workspace = lanes_workspace(N_DOF)
    F, K, R, norm = np.empty((N_DOF, LANES)), np.empty((N_DOF, N_DOF, LANES)), np.empty((N_DOF, LANES)), np.empty(LANES)
    v = np.ascontiguousarray(s["c1"] * (q - s["q_static"][:, None]))
    acc_const = np.ascontiguousarray(np.repeat((-s["c0"] * s["q_static"])[:, None], LANES, 1))
    _residual_lanes_with_tangent(live.astype(np.int64), q, v, _system(model),
                                 Newmark(s["c0"], acc_const, s["c1"], np.zeros_like(acc_const)), _lane_elements(s),
                                 np.ascontiguousarray(np.stack([t.clearance] * LANES).T),
                                 PinWindows(start, windows, row_bounds), F, K, R, 1.0 / model.length_scale,
                                 workspace[4], workspace[5], norm)
    return F, K, computed


@pytest.mark.slow
def test_a_residual_on_the_pin_windows_is_the_residual_on_every_pin():
    """Near the start the windows leave pins out and change nothing but the rounding; a
    point farther than WINDOW_DRIFT from the start, where the start's windows miss pins in
    contact, takes every pin."""
    from rvmodel.reducer.elements import N_PINS, PIN0
    from rvmodel.numerics.lanes import WINDOW_DRIFT
    model = _cam(5.0)
    s = _newmark_step_inputs(model, 0.3, [0.0, 1e-9, -1e-9, 2e-9, 0.0, 3e-9, -2e-9, 0.0])
    every_pin = np.zeros((2, 2, LANES), np.int64)
    every_pin[:, 1] = N_PINS
    scale = model.length_scale[:, None]

    def agree(q, start):
        F, K, windows = _lane_residual(model, s, q, start)
        F_all, K_all, _ = _lane_residual(model, s, q, start, every_pin)
        assert np.max(np.abs(F - F_all)) <= 1e-12 * np.max(np.abs(F_all))
        assert np.max(np.abs(K - K_all)) <= 1e-12 * np.max(np.abs(K_all))
        return windows

    q = s["q0"]
    near = q + 0.2 * WINDOW_DRIFT / scale
    windows = agree(near, q)
    assert 0 < windows[:, 1].max() < N_PINS  # pins were left out
    # a start with the discs turned by 1e-4 rad (5 um at the 0.05 m reference length):
    # one way round, their gaps open
    in_contact = model.gaps(q[:, 0], 0.3)[PIN0:PIN0 + 2 * N_PINS] > 0.0
    turned = []
    for sign in (1.0, -1.0):
        far = q.copy()
        far[[13, 16]] += sign * 5e-6 / model.length_scale[[13, 16], None]
        turned.append((_lane_residual(model, s, q, far)[2], far))
    far_windows, far = min(turned, key=lambda x: x[0][:, 1].sum())
    held = np.zeros(2 * N_PINS, bool)
    for j in range(2):
        first, count = far_windows[j, :, 0]
        held[[N_PINS * j + (first + k) % N_PINS for k in range(count)]] = True
    assert (in_contact & ~held).any()  # the start's windows miss pins in contact at q
    agree(q, far)
