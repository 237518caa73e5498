"""The command line writes what it promises, with units in every column."""


import numpy as np
import pytest
import yaml

from rvmodel.cli import main
from rvmodel.io.tables import read_table
from rvmodel.io.outputs import TE_SCHEMA, METRICS_SCHEMA


def test_simulate_writes_te_metrics_and_plot(tmp_path, capsys):
    config = tmp_path / "case.yaml"
    config.write_text(yaml.safe_dump({
        "operating": {"load_torque_n_m": 392.0},
        "solver": {"name": "quasistatic", "steps_per_crank_rev": 8},
        "errors": {"carrier_hole": {"magnitude_um": 3, "phase_deg": [60, 300, 180]}},
    }))
    assert main(["simulate", "--config", str(config), "--out", str(tmp_path / "out")]) == 0
    te, meta = read_table(tmp_path / "out" / "te.parquet", TE_SCHEMA)
    metrics, _ = read_table(tmp_path / "out" / "metrics.parquet", METRICS_SCHEMA)
    assert len(te) == 320 and len(metrics) == 1
    assert metrics["te_max_abs_arcsec"].iloc[0] == pytest.approx(np.abs(te["te_arcsec"]).max())
    assert metrics["load_torque_n_m"].iloc[0] == 392.0
    assert np.allclose(te["input_torque_n_m"] * 81, 392.0, rtol=1e-6)
    assert meta["rvmodel.config"]["errors"]["carrier_hole"]["magnitude_um"] == 3
    assert (tmp_path / "out" / "te.png").stat().st_size > 10_000


def test_dynamic_flag_overrides_the_config(tmp_path):
    assert main(["simulate", "--solver", "dynamic", "--steps", "8", "--out", str(tmp_path)]) == 0
    metrics, _ = read_table(tmp_path / "metrics.parquet", METRICS_SCHEMA)
    assert metrics["solver"].iloc[0] == "dynamic"


def test_bad_config_names_the_field(tmp_path, capsys):
    config = tmp_path / "bad.yaml"
    config.write_text(yaml.safe_dump({"errors": {"cam_bore_clearance": {"clearance_um": -2}}}))
    assert main(["simulate", "--config", str(config), "--out", str(tmp_path / "o")]) == 2
    assert "cam_bore_clearance" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()  # fails before any work


def test_stiffness_reports_wind_up_and_catalogue_stiffness(tmp_path, capsys):
    assert main(["stiffness", "--points", "5", "--steps", "4", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "catalogue_stiffness_50_100_pct_n_m_per_arcmin" in out
    table, meta = read_table(tmp_path / "stiffness.parquet")
    assert np.all(np.diff(table["wind_up_arcsec"]) > 0)  # more load, more wind-up
    # a Palmgren-dominated reducer stiffens with load: the secant stiffness rises
    secant = table["secant_stiffness_n_m_per_arcmin"].to_numpy()[1:]
    assert np.all(np.diff(secant) > 0)
    assert meta["rvmodel.catalogue_stiffness_n_m_per_arcmin"] > secant[-1]


def test_a_failed_solve_is_a_message_with_every_attempt_not_a_traceback(tmp_path, capsys):
    """A tolerance no halving meets (1e-9 arcsec) makes the dynamic solver give up:
    the command says so, with the attempts, and exits with 1."""
    config = tmp_path / "case.yaml"
    config.write_text(yaml.safe_dump({"solver": {"name": "dynamic", "steps_per_crank_rev": 16, "max_refinements": 1,
                                                 "run_in_revolutions": 0.01, "resolution_tolerance_arcsec": 1e-9}}))
    assert main(["simulate", "--config", str(config), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert "the solve failed" in err and "did not converge with the time step" in err
    assert "16 steps per crank revolution" in err and "32 steps per crank revolution" in err
    assert not (tmp_path / "out" / "te.parquet").exists()


def test_simulate_reports_the_time_step_it_took(tmp_path, capsys):
    import json
    assert main(["simulate", "--solver", "dynamic", "--steps", "8", "--out", str(tmp_path)]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["steps_per_crank_rev"] == 8 and summary["time_steps_per_crank_rev"] >= 8
    metrics, _ = read_table(tmp_path / "metrics.parquet", METRICS_SCHEMA)
    assert metrics["time_steps_per_crank_rev"].iloc[0] == summary["time_steps_per_crank_rev"]
