"""Measured units: the part tables map onto the error set as docs/measured.md says,
the shipped example is what its script makes, and bad tables are named by file, row
and column before any work starts."""

import importlib.util
import math
import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rvmodel.cli import main
from rvmodel.reducer.errors import ErrorSet
from rvmodel.io.measured import (MeasurementError, read_measurements, unit_error_set, unit_part_tables,
                              write_measurements)

REPO = Path(__file__).resolve().parents[1]
EXAMPLE = REPO / "examples" / "measured"


def assert_same_errors(a: ErrorSet, b: ErrorSet, atol=1e-12):
    """Every field equal to ``atol`` (m); a polar error compared as the vector
    magnitude exp(i phase), since a zero magnitude may have any phase."""
    for name in a.__dataclass_fields__:
        if name.endswith("_phase"):
            magnitude = name[: -len("_phase")]
            za = getattr(a, magnitude) * np.exp(1j * getattr(a, name))
            zb = getattr(b, magnitude) * np.exp(1j * getattr(b, name))
            assert np.allclose(za, zb, atol=atol, rtol=0), name
        else:
            assert np.allclose(getattr(a, name), getattr(b, name), atol=atol, rtol=0), name


def edit(directory: Path, name: str, change):
    """Read ``name``.csv as text, apply ``change(frame)``, write it back."""
    path = directory / f"{name}.csv"
    frame = pd.read_csv(path, dtype=str, keep_default_na=False)
    frame = change(frame)
    frame.to_csv(path, index=False)


@pytest.fixture
def hand_made(tmp_path):
    """One unit of ideal parts with a few hand-set measurements."""
    write_measurements(unit_part_tables(ErrorSet(), "U1"), tmp_path)

    def housing(f):
        f.loc[4, ["radial_deviation_um", "pitch_deviation_um", "pin_radius_deviation_um"]] = ["2.5", "-1", "0.5"]
        return f

    def discs(f):
        f.loc[0, ["bore2_x_um", "bore2_y_um"]] = ["3", "4"]      # disc 1, bore 2
        f.loc[1, ["bore1_x_um", "bore1_y_um"]] = ["0", "-2"]     # disc 2, bore 1
        return f

    def teeth(f):
        f.loc[39 + 2, "profile_deviation_um"] = "1.5"           # disc 2, tooth 3
        f.loc[10, "pitch_deviation_um"] = "-0.75"               # disc 1, tooth 11
        return f

    def cranks(f):
        f.loc[2, ["cam2_error_um", "cam2_phase_deg"]] = ["2", "30"]  # crank 3, cam 2
        return f

    def carriers(f):
        f.loc[0, ["hole3_x_um", "hole3_y_um", "offset_x_um", "offset_y_um"]] = ["-1", "0", "1", "1"]
        return f

    def bearings(f):
        f.loc[0, ["cam_bore_clearance_disc2_crank1_um", "crank_hole_clearance_crank3_um",
                  "carrier_clearance_um"]] = ["4", "3", "5"]
        return f

    for name, change in [("housings", housing), ("discs", discs), ("disc_teeth", teeth),
                         ("crank_shafts", cranks), ("carriers", carriers), ("bearings", bearings)]:
        edit(tmp_path, name, change)
    return tmp_path


def test_a_unit_from_tables_equals_the_error_set_from_a_dict(hand_made):
    """Each measured value lands in its field with the documented frame change:
    bore and hole centres (x, y) in the part frame become a magnitude and a phase from
    the bore's own radial direction phi_i = 0, 120, 240 deg."""
    pins = np.zeros(40)
    bore_magnitude = [[0, 5, 0], [2, 0, 0]]
    bore_phase = [[0, math.degrees(math.atan2(4, 3)) - 120, 0], [270 - 0, 0, 0]]
    profile = np.zeros((2, 39))
    profile[1, 2] = 1.5
    pitch = np.zeros((2, 39))
    pitch[0, 10] = -0.75
    expected = ErrorSet.from_dict({
        "pin_radial": {"deviation_um": np.where(np.arange(40) == 4, 2.5, pins).tolist()},
        "pin_pitch": {"deviation_um": np.where(np.arange(40) == 4, -1.0, pins).tolist()},
        "pin_radius": {"deviation_um": np.where(np.arange(40) == 4, 0.5, pins).tolist()},
        "disc_bore": {"magnitude_um": bore_magnitude, "phase_deg": bore_phase},
        "disc_profile_radial": {"tooth_um": profile.tolist()},
        "disc_pitch": {"tooth_um": pitch.tolist()},
        "cam_eccentricity": {"magnitude_um": [[0, 0, 0], [0, 0, 2]], "phase_deg": [[0, 0, 0], [0, 0, 30]]},
        "carrier_hole": {"magnitude_um": [0, 0, 1], "phase_deg": [0, 0, 180 - 240]},
        "carrier_assembly": {"magnitude_um": math.sqrt(2), "phase_deg": 45},
        "cam_bore_clearance": {"clearance_um": [[0, 0, 0], [4, 0, 0]]},
        "crank_hole_clearance": {"clearance_um": [0, 0, 3]},
        "carrier_clearance": {"clearance_um": 5},
    })
    assert_same_errors(unit_error_set(read_measurements(hand_made), "U1"), expected)


def test_a_pin_group_sets_every_pin_radius(hand_made):
    (hand_made / "pin_groups.csv").write_text("pin_group_id,pin_radius_deviation_um,sets\nP+2,2.0,1\n")
    edit(hand_made, "assembly", lambda f: f.assign(pin_group_id="P+2"))
    errors = unit_error_set(read_measurements(hand_made), "U1")
    assert np.allclose(errors.pin_radius, 2e-6, rtol=0, atol=1e-15)
    assert errors.pin_radial[4] == pytest.approx(2.5e-6)  # the housing's grooves stay


def test_disc_harmonics_are_read_as_from_dict_reads_them(hand_made):
    (hand_made / "disc_teeth.csv").unlink()
    (hand_made / "disc_harmonics.csv").write_text(
        "disc_id,quantity,order,amplitude_um,phase_deg\nU1-D1,profile,2,3.0,10\nU1-D2,pitch,5,1.0,0\n")
    errors = unit_error_set(read_measurements(hand_made), "U1")
    expected = ErrorSet.from_dict({
        "disc_profile_radial": {"harmonics": [{"order": 2, "amplitude_um": 3.0, "phase_deg": 10.0, "disc": 1}]},
        "disc_pitch": {"harmonics": [{"order": 5, "amplitude_um": 1.0, "phase_deg": 0.0, "disc": 2}]}})
    for name in ("disc_profile_radial_cos", "disc_profile_radial_sin", "disc_pitch_cos", "disc_pitch_sin"):
        assert np.allclose(getattr(errors, name), getattr(expected, name), rtol=0, atol=1e-18), name


def test_the_shipped_example_is_what_its_script_makes_and_reads_back_its_error_sets(tmp_path):
    spec = importlib.util.spec_from_file_location("make_measured", REPO / "examples" / "make_measured.py")
    script = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(script)
    assert script.main(["--out", str(tmp_path)]) == 0
    for path in sorted(EXAMPLE.glob("*.csv")):
        assert (tmp_path / path.name).read_bytes() == path.read_bytes(), path.name
    # the tables hold the scenario's error sets to their 1e-4 um rounding
    from rvmodel.study.design import row_error_set, sample_design
    from rvmodel.study.scenario import Scenario
    scenario = Scenario.from_yaml(REPO / "examples" / "measured_scenario.yaml").replaced(montecarlo={"n_samples": 8})
    design = sample_design(scenario, "montecarlo")
    measurements = read_measurements(EXAMPLE)
    for k in (0, 5):
        row = design.drop(columns="sample_id").iloc[k].to_dict()
        assert_same_errors(unit_error_set(measurements, f"U{k + 1:03d}"), row_error_set(scenario, row), atol=1e-10)


# -- bad input: file, row and column named, nothing written ------------------------------

@pytest.fixture
def example(tmp_path):
    directory = tmp_path / "measured"
    shutil.copytree(EXAMPLE, directory)
    return directory


def _drop_row(frame, index):
    return frame.drop(index=index).reset_index(drop=True)


BAD = {
    "unknown part": ("assembly", lambda f: f.assign(disc1_id=["D001", "D999", *f["disc1_id"][2:]]),
                     "assembly.csv, row 2 (line 3), column disc1_id: 'D999' has no measurement in discs.csv"),
    "missing column": ("housings", lambda f: f.drop(columns="pitch_deviation_um"),
                       "housings.csv, column pitch_deviation_um: missing"),
    "extra column": ("carriers", lambda f: f.assign(operator="x"),
                     "carriers.csv, column operator: not a column of the carriers table"),
    "unit mismatch": ("discs", lambda f: f.rename(columns={"bore1_x_um": "bore1_x_mm"}),
                      "discs.csv, column bore1_x_mm: unit mm (millimetre) where the schema has bore1_x_um"),
    "pin count": ("housings", lambda f: _drop_row(f, 45),
                  "housings.csv, row 41 (line 42), column pin: housing_id 'H002' has 39 pins"),
    "not a number": ("crank_shafts", lambda f: f.assign(cam2_phase_deg=[*f["cam2_phase_deg"][:3], "n/a",
                                                                       *f["cam2_phase_deg"][4:]]),
                     "crank_shafts.csv, row 4 (line 5), column cam2_phase_deg: expected a finite number, got 'n/a'"),
    "negative clearance": ("bearings", lambda f: f.assign(carrier_clearance_um="-1"),
                           "bearings.csv, row 1 (line 2), column carrier_clearance_um: a clearance must be >= 0"),
    "wrong disc position": ("assembly", lambda f: f.assign(disc1_id=["D002", *f["disc1_id"][1:]]),
                            "assembly.csv, row 1 (line 2), column disc1_id: disc 'D002' is made for position 2"),
    "part used twice": ("assembly", lambda f: f.assign(crank_shaft2_id=["C001", *f["crank_shaft2_id"][1:]]),
                        "assembly.csv, row 1 (line 2), column crank_shaft2_id: 'C001' is already used in row 1"),
}


@pytest.mark.parametrize("case", sorted(BAD))
def test_bad_tables_name_file_row_and_column(example, case):
    name, change, message = BAD[case]
    edit(example, name, change)
    with pytest.raises(MeasurementError) as caught:
        read_measurements(example)
    assert message in str(caught.value)


def test_a_bad_table_stops_the_cli_before_any_output(example, tmp_path, capsys):
    edit(example, "housings", lambda f: _drop_row(f, 0))
    out = tmp_path / "out"
    assert main(["simulate", "--measured", str(example), "--unit", "U001", "--out", str(out)]) == 2
    assert "housings.csv, row 1 (line 2), column pin: housing_id 'H001' has 39 pins" in capsys.readouterr().err
    assert not out.exists()


def test_simulate_a_measured_unit_is_the_run_of_its_error_set(tmp_path, capsys):
    """`rvmodel simulate --measured DIR --unit ID` runs exactly the unit's error set and
    records where it came from."""
    import yaml
    from rvmodel.io.measured import unit_errors
    from rvmodel.io.outputs import METRICS_SCHEMA
    from rvmodel.io.tables import read_table
    solver = {"solver": {"name": "quasistatic", "steps_per_crank_rev": 8}}
    (tmp_path / "solver.yaml").write_text(yaml.safe_dump(solver))
    assert main(["simulate", "--measured", str(EXAMPLE), "--unit", "U004", "--config", str(tmp_path / "solver.yaml"),
                 "--out", str(tmp_path / "measured")]) == 0
    errors = unit_errors(read_measurements(EXAMPLE), "U004")
    (tmp_path / "dict.yaml").write_text(yaml.safe_dump({**solver, "errors": errors}))
    assert main(["simulate", "--config", str(tmp_path / "dict.yaml"), "--out", str(tmp_path / "dict")]) == 0
    measured, meta = read_table(tmp_path / "measured" / "metrics.parquet", METRICS_SCHEMA)
    direct, _ = read_table(tmp_path / "dict" / "metrics.parquet", METRICS_SCHEMA)
    assert measured.equals(direct)
    assert meta["rvmodel.config"]["measured"] == {"dir": str(EXAMPLE), "unit": "U004"}
    # and the unit's torsion test, the same as `rvmodel torsion` of its error set
    assert main(["torsion", "--config", str(tmp_path / "dict.yaml"), "--out", str(tmp_path / "dict_torsion")]) == 0
    unit_torsion, _ = read_table(tmp_path / "measured" / "torsion" / "metrics.parquet")
    dict_torsion, _ = read_table(tmp_path / "dict_torsion" / "metrics.parquet")
    assert unit_torsion.equals(dict_torsion)
    assert unit_torsion["lost_motion_arcmin"].iloc[0] > 0
    assert main(["simulate", "--measured", str(EXAMPLE), "--unit", "U999", "--out", str(tmp_path / "x")]) == 2
    assert "no unit 'U999'" in capsys.readouterr().err
