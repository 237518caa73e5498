"""The torsion test and the catalogue's figures read off it (rvmodel.study.torsion)."""

import doctest
import json

import numpy as np
import pandas as pd
import pyarrow.parquet as pq
import pytest

from rvmodel import ErrorSet, OperatingPoint, RVGeometry, build_model
from rvmodel.study import torsion as torsion_module
from rvmodel.cli import main
from rvmodel.metrics import ARCSEC_PER_RAD
from rvmodel.solvers import torsion as torsion_solver
from rvmodel.solvers.torsion import solve_torsion, torsion_load_path
from rvmodel.study.stiffness import catalogue_stiffness, load_sweep
from rvmodel.study.torsion import (TorsionSettings, branch_labels, hysteresis_loss, lost_motion, mid_line_twist,
                             torsion_figures)

RATED = 784.0
ARCMIN = ARCSEC_PER_RAD / 60


def test_docstring_examples_run():
    for module in (torsion_module, torsion_solver):
        failures, attempted = doctest.testmod(module)
        assert attempted > 0 and failures == 0


def test_figures_of_a_curve_with_a_known_free_play_and_hysteresis():
    """A synthetic curve: free play 2 a, a linear spring k, and a friction-like offset that
    puts the unloading branch h above the loading one at zero torque (fading out by 50 N m)."""
    torque = torsion_load_path(100.0, 100)  # steps of 1 N m: +-3, 50 and 100 N m are points
    labels = np.array(branch_labels(torque))
    a, k, h = 1e-4, 1e6, 2e-5
    twist = a * np.tanh(torque / 0.5) + torque / k
    offset = h / 2 * np.exp(-(torque / 10) ** 2)
    twist = twist + np.where(labels == "unloading", offset, 0.0) - np.where(labels == "loading", offset, 0.0)
    figures = torsion_figures(torque, twist, 100.0)
    assert figures["hysteresis_loss_arcmin"] == pytest.approx(h * ARCMIN, rel=1e-9)
    expected_lost = 2 * a * np.tanh(3 / 0.5) + 6 / k  # the mid-line at +-3 N m
    assert figures["lost_motion_arcmin"] == pytest.approx(expected_lost * ARCMIN, rel=1e-9)
    assert figures["torsional_rigidity_n_m_per_arcmin"] == pytest.approx(k / ARCMIN, rel=1e-6)
    assert labels[0] == "initial" and labels[100] == "initial" and labels[101] == "unloading"
    assert labels[300] == "unloading" and labels[301] == "loading" and labels[-1] == "loading"


def test_a_path_that_misses_the_figures_points_is_an_error_naming_it():
    torque = np.linspace(0, 100, 11)  # a plain load sweep: no -3 %
    with pytest.raises(ValueError, match="does not reach"):
        lost_motion(torque, torque * 1e-6, 100.0)
    assert hysteresis_loss(torque, torque * 1e-6) == 0.0
    assert mid_line_twist(torque, torque * 1e-6, 50.0)[0] == pytest.approx(5e-5)


@pytest.mark.parametrize("bad, field", [
    ({"points_per_quarter": 0}, "torsion.points_per_quarter"),
    ({"output_angle_deg": []}, "torsion.output_angle_deg"),
    ({"rated_torque_n_m": -5}, "torsion.rated_torque_n_m"),
    ({"angles_per_revolution": 0}, "torsion.angles_per_revolution"),
    ({"sweep": 3}, "torsion.sweep"),
])
def test_bad_torsion_settings_name_the_field(bad, field):
    with pytest.raises(ValueError, match=field):
        TorsionSettings.from_dict(bad)


def test_a_sweep_with_no_points_names_the_field():
    with pytest.raises(ValueError, match="torques"):
        solve_torsion(build_model(), [], [0.0])
    with pytest.raises(ValueError, match="points_per_quarter"):
        torsion_load_path(RATED, 0)


def _lost_motion(errors=None, points=8, angle=0.0):
    model = build_model(errors=errors)
    result = solve_torsion(model, torsion_load_path(RATED, points), [angle])
    return torsion_figures(result.torque, result.twist[0], RATED)


def test_ideal_reducer_branches_coincide_and_lost_motion_is_the_palmgren_soft_start():
    figures = _lost_motion()
    # zero to the Newton tolerance: xtol 1e-14 m over the 0.05 m length scale is 2e-13 rad
    assert figures["hysteresis_loss_arcmin"] == pytest.approx(0.0, abs=1e-8)
    # no clearance: only the soft start of the Palmgren law, well inside the catalogue's 1 arcmin
    assert 0 < figures["lost_motion_arcmin"] < 1.0


def test_lost_motion_grows_with_each_clearance():
    base = _lost_motion()["lost_motion_arcmin"]
    for errors in ({"cam_bore_clearance": {"clearance_um": 5.0}}, {"crank_hole_clearance": {"clearance_um": 5.0}},
                   {"sun_planet_backlash": {"clearance_um": 5.0}}):
        grown = _lost_motion(ErrorSet.from_dict(errors))["lost_motion_arcmin"]
        assert grown > base + 1e-3, errors


def test_lost_motion_of_the_crank_bearing_clearance_matches_a_hand_estimate():
    """A radial clearance delta in all three crank bearings lets the carrier turn by
    +-delta / R_dc about the cranks before they bear (the crank centres stay where the
    cams and the meshes hold them): lost motion grows by 2 delta / R_dc."""
    delta = 5e-6
    r_dc = RVGeometry().crank_axis_radius
    base = _lost_motion()["lost_motion_arcmin"]
    grown = _lost_motion(ErrorSet.from_dict({"crank_hole_clearance": {"clearance_um": delta * 1e6}}))
    estimate = 2 * delta / r_dc * ARCMIN
    assert grown["lost_motion_arcmin"] - base == pytest.approx(estimate, rel=0.1)


def test_rigidity_of_the_torsion_test_equals_the_stiffness_sweeps():
    """At the same angles (the quasi-static grid at 4 steps per crank revolution) the mean
    twist over the angles is the mean wind-up that `rvmodel stiffness` reads, so the 50-100 %
    slopes agree to the solver's tolerance."""
    model = build_model()
    from rvmodel.solvers import output_angles
    angles = np.degrees(output_angles(model, 4))
    result = solve_torsion(model, torsion_load_path(RATED, 2), angles)
    from_torsion = torsion_figures(result.torque, result.mean_twist, RATED)["torsional_rigidity_n_m_per_arcmin"]
    sweep = load_sweep(fractions=np.array([0.0, 0.5, 1.0]), steps_per_crank_rev=4)
    assert from_torsion == pytest.approx(catalogue_stiffness(sweep, RATED), rel=1e-8)


def test_cli_writes_the_torsion_tables_and_plot(tmp_path):
    config = tmp_path / "c.yaml"
    config.write_text("errors: {crank_hole_clearance: {clearance_um: 3}}\n"
                      "torsion: {points_per_quarter: 4, output_angle_deg: [0, 45]}\n")
    assert main(["torsion", "--config", str(config), "--out", str(tmp_path / "out")]) == 0
    curve = pd.read_parquet(tmp_path / "out" / "torsion.parquet")
    assert list(curve.columns) == ["output_angle_deg", "point", "torque_n_m", "twist_arcsec", "branch"]
    assert len(curve) == 2 * 26 and set(curve["branch"]) == {"initial", "unloading", "loading"}
    row = pd.read_parquet(tmp_path / "out" / "metrics.parquet").iloc[0]
    assert row["hysteresis_loss_arcmin"] == pytest.approx(0.0, abs=1e-8)
    assert row["lost_motion_min_arcmin"] <= row["lost_motion_arcmin"] <= row["lost_motion_max_arcmin"]
    meta = pq.read_schema(tmp_path / "out" / "metrics.parquet").metadata
    assert b"no friction" in meta[b"rvmodel.friction"]
    assert (tmp_path / "out" / "torsion.png").stat().st_size > 10_000
    bad = tmp_path / "bad.yaml"
    bad.write_text("torsion: {points_per_quarter: 0}\n")
    assert main(["torsion", "--config", str(bad), "--out", str(tmp_path / "x")]) == 2
