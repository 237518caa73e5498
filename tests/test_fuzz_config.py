"""Malformed configs, generated from valid ones, are each refused with a clean error.

Every leaf of a valid ``rvmodel simulate`` config and of a valid tolerance
scenario is replaced in turn by values of the wrong type, of the wrong shape,
NaN and infinities, negative and huge numbers; every mapping gets an unknown
key; every error type gets a magnitude beyond the geometry's bound; and a few
YAML texts are broken.  Each case must raise ValueError whose message starts
with the dotted path of the mutated field (or of the field that holds it),
never any other exception.  The mutations are generated in a fixed order with
a seeded generator, so the cases are the same on every run.
"""

from __future__ import annotations

import copy
import math
import random
import re

import pytest
import yaml

from rvmodel.study.scenario import EXAMPLE_SCENARIO, Scenario
from rvmodel.cli import main, validate_config
from rvmodel.reducer.errors import ERROR_FIELDS, error_bound
from rvmodel.reducer.geometry import RVGeometry
from rvmodel.io.validation import read_yaml

SEED = 20250125

VALID_CONFIG = {
    "operating": {"load_torque_n_m": 784, "output_speed_rpm": 15, "load_inertia_kg_m2": 0},
    "solver": {"name": "quasistatic", "steps_per_crank_rev": 64, "max_iter": 60},
    "parameters": {"damping_ratio": 0.05, "inertia": {"disc_mass": 1.1}, "palmgren_reading": "slope",
                   "clearance_shape": "per_axis",
                   "geometry": {"eccentricity_mm": 1.5, "pin_radius_mm": 3, "sun_teeth": 16,
                                "equidistant_modification_um": 5},
                   "stiffness": {"pin_contact_palmgren": 1.93e5}},
    "errors": {
        "cam_eccentricity": {"magnitude_um": 5, "phase_deg": [[90, 270, 0], [270, 180, 90]]},
        "cam_bore_clearance": {"clearance_um": [[5, 5, 0], [5, 0, 5]]},
        "pin_radial": {"deviation_um": 0.5},
        "pin_radius": {"deviation_um": [1.0] * 3 + [0.0] * 37},
        "disc_profile_radial": {"harmonics": [{"order": 2, "amplitude_um": 3, "phase_deg": 0, "disc": 1}]},
        "sun_eccentricity": {"magnitude_um": 2, "phase_deg": 30},
    },
}

# Leaves where a negative value is valid (signed deviations, phases, a mirrored pattern),
# where a huge finite one is (angles), and where None means "the default".
SIGNED = {"phase_deg", "deviation_um", "amplitude_um", "load_torque_n_m", "output_speed_rpm", "equidistant_modification_um",
          "low", "mean", "cam_missing_phase_deg", "cam_phases"}
UNBOUNDED = {"phase_deg", "cam_missing_phase_deg", "spec_limit_arcsec", "cam_phases"}
NULLABLE = ("inertia", "convergence_min_k", "disc", "local.steps_per_crank_rev")  # path endings
# Booleans that are options of their own: swapping true and false is valid.
BOOLEANS = {"nominal", "second_order"}


def _leaves(node, path):
    """(path, key, value) of every scalar in a nested config; path as the messages write it."""
    if isinstance(node, dict):
        for key, value in node.items():
            yield from _leaves(value, f"{path}.{key}")
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _leaves(value, f"{path}[{index}]")
    else:
        yield path, re.sub(r"\[\d+\]", "", path).rsplit(".", 1)[-1], node


def _mappings(node, path):
    if isinstance(node, dict):
        yield path
        for key, value in node.items():
            yield from _mappings(value, f"{path}.{key}")
    elif isinstance(node, list):
        for index, value in enumerate(node):
            yield from _mappings(value, f"{path}[{index}]")


def _steps(path):
    return [int(p) if p.isdigit() else p for p in re.findall(r"[^.\[\]]+", path)[1:]]


def _set(data, path, value):
    data = copy.deepcopy(data)
    *parents, last = _steps(path)
    node = data
    for step in parents:
        node = node[step]
    node[last] = value
    return data


def _get(data, path):
    node = data
    for step in _steps(path):
        node = node[step]
    return node


def mutations(valid, root, rng):
    """(description, mutated path, malformed config) for every generated case."""
    cases = []
    for path, key, value in _leaves(valid, root):
        if isinstance(value, bool):
            bad = ["yes", 1, [True], {"value": True}, math.nan]
        elif isinstance(value, str):
            bad = [1.5, True, ["x"], {"name": value}, "no such " + value]
        else:
            bad = ["heavy", True, False, [value, value], {"value": value}, math.nan, math.inf, -math.inf,
                   "1e3", [[value]]]
            if key not in SIGNED:
                bad.append(-abs(value) - rng.choice([1e-3, 1.0, 1e6]))
            if key not in UNBOUNDED:
                bad.append(rng.choice([1e12, 1e30, 1e300]))
        if not path.endswith(NULLABLE):
            bad.append(None)
        cases += [(f"{path} = {b!r}", path, _set(valid, path, b)) for b in bad]
    for path in _mappings(valid, root):
        node = _get(valid, path)
        name = "bogus_key" if not node else rng.choice(sorted(node))[:-1]  # a key with its last letter lost
        bad = copy.deepcopy(valid)
        target = _get(bad, path) if path != root else bad
        name = name if name not in node else name + "x"
        target[name] = 1.0
        cases.append((f"unknown key {name!r} under {path}", f"{path}.{name}", bad))
        if path != root:
            cases.append((f"{path} as a list", path, _set(valid, path, [node])))
    return cases


def _field(message: str) -> str:
    return message.split(": ", 1)[0].split(" ", 1)[0]


def _failure(check, description, path, data):
    """None if ``check(data)`` refuses the case cleanly, else what went wrong."""
    try:
        check(data)
    except ValueError as error:
        field = _field(str(error))
        # named at the mutated field, at one that holds it or one inside it, or at a field
        # of the same mapping (high > low), below the root
        parent = path.rsplit(".", 1)[0]
        if "." in field and (path.startswith(field) or field.startswith(path) or field.rsplit(".", 1)[0] == parent):
            return None
        return f"{description}: message names {field!r}: {error}"
    except Exception as error:  # noqa: BLE001 - any other exception is the failure under test
        return f"{description}: {type(error).__name__} instead of a clean ValueError: {error}"
    return f"{description}: accepted"


def _scenario(data):
    return Scenario.from_dict(data)


def _small_scenario():
    data = copy.deepcopy(EXAMPLE_SCENARIO)
    data["sobol"] = {"n_base": 8, "second_order": False, "n_resamples": 20, "conf_level": 0.95,
                     "convergence_min_k": 2}
    data["local"] = {"magnitudes_um": {"start": 0.5, "stop": 15.0, "num": 3}, "rel_step": 0.05, "nominal": True,
                     "steps_per_crank_rev": 16}
    data["readings"] = {"cam_phases": [[90, 270, 0], [270, 180, 90]], "clearance_shape": "circular",
                        "palmgren_reading": "secant"}
    data["compare_readings"] = {"magnitude_um": 5}
    data["limits"] = {"te_p2p_arcsec": {"max": 150.0}, "te_rms_arcsec": {"min": 0.5, "max": 60.0}}
    data["rare_event"] = {"n_samples": 1000, "conf_level": 0.95, "seed": 0}
    return data


def test_the_valid_configs_pass():
    validate_config(VALID_CONFIG)
    Scenario.from_dict(_small_scenario())


CONFIG_CASES = mutations(VALID_CONFIG, "config", random.Random(SEED))
SCENARIO_CASES = mutations(_small_scenario(), "scenario", random.Random(SEED + 1))


def test_every_malformed_cli_config_is_refused_naming_its_field():
    assert len(CONFIG_CASES) > 300
    failures = [_failure(validate_config, *case) for case in CONFIG_CASES]
    assert [f for f in failures if f] == []


def test_every_malformed_scenario_is_refused_naming_its_field():
    assert len(SCENARIO_CASES) > 200
    failures = [_failure(_scenario, *case) for case in SCENARIO_CASES]
    assert [f for f in failures if f] == []


@pytest.mark.parametrize("name", sorted(ERROR_FIELDS))
def test_a_magnitude_beyond_the_geometry_is_refused_with_its_bound(name):
    bound_um = error_bound(name, RVGeometry())[0] * 1e6
    kind = ERROR_FIELDS[name][0]
    spec = {"polar": {"magnitude_um": 1.01 * bound_um}, "clearance": {"clearance_um": 1.01 * bound_um},
            "deviation": {"deviation_um": -1.01 * bound_um},
            "profile": {"harmonics": [{"order": 3, "amplitude_um": 1.01 * bound_um}]}}[kind]
    with pytest.raises(ValueError, match=rf"^config\.errors\.{name}\b.*< {bound_um:g} um \(") as info:
        validate_config({"errors": {name: spec}})
    assert "mm" in str(info.value)  # the dimension that bounds it, named
    validate_config({"errors": {name: {k: (v if k != "harmonics" else [{"order": 3, "amplitude_um": 0.99 * bound_um}])
                                       if not isinstance(v, float) else v / 1.01 * 0.99 for k, v in spec.items()}}})
    distribution = {"kind": "uniform", "low": 0.0, "high": 1.01 * bound_um}
    with pytest.raises(ValueError, match=rf"^scenario\.error_types\.{name}\.distribution\.high: .*{bound_um:g} um"):
        Scenario.from_dict({**_small_scenario(), "error_types": {name: {"distribution": distribution}}})


BROKEN_YAML = {
    "unclosed flow mapping": ("operating: {load_torque_n_m: 784\nsolver: {}\n", 2),
    "bad indentation": ("operating:\n  load_torque_n_m: 784\n output_speed_rpm: 15\n", 3),
    "tab indentation": ("operating:\n\tload_torque_n_m: 784\n", 2),
    "unclosed quote": ("solver: {name: 'quasistatic}\n", 2),
    "duplicate key": ("operating: {load_torque_n_m: 784}\noperating: {output_speed_rpm: 15}\n", 2),
    "list at the top": ("- operating\n- solver\n", None),
    "stray colon": ("errors:\n  pin_radial: {deviation_um: 0.5}: 3\n", 2),
}


@pytest.mark.parametrize("case", sorted(BROKEN_YAML))
def test_a_yaml_error_names_the_file_line_and_column(tmp_path, case):
    text, line = BROKEN_YAML[case]
    path = tmp_path / "case.yaml"
    path.write_text(text)
    with pytest.raises(ValueError) as info:
        read_yaml(path, "--config")
    message = str(info.value)
    assert message.startswith("--config: ") and str(path) in message
    if line is not None:
        assert re.search(rf"{re.escape(str(path))}:{line}:\d+: ", message), message


@pytest.mark.parametrize("text, field", [
    ("operating: {load_torque_n_m: heavy}\n", "config.operating.load_torque_n_m"),
    ("errors: [1, 2]\n", "config.errors"),
    ("operating: {load_torque_n_m: yes}\n", "config.operating.load_torque_n_m"),
    ("errors: {cam_eccentricity: {magnitude_um: 1000000}}\n", "config.errors.cam_eccentricity.magnitude_um"),
    ("operating: {load_torque_nm: 784}\n", "config.operating.load_torque_nm"),
    ("parameters: {geometry: {pin_radius_mm: .nan}}\n", "config.parameters.geometry.pin_radius_mm"),
    ("errors: {pin_radius: {deviation_um: 3500}}\n", "config.errors.pin_radius.deviation_um"),
    ("operating: {load_torque_n_m: 784\n", "case.yaml:2:1"),
])
def test_the_command_line_exits_2_with_a_message_and_no_traceback(tmp_path, capsys, text, field):
    config = tmp_path / "case.yaml"
    config.write_text(text)
    for command in ("simulate", "stiffness"):
        assert main([command, "--config", str(config), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"rvmodel {command}: error: ") and field in err, err
        assert "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "out").exists()  # refused before any work


def test_integers_are_floats_in_the_recorded_config():
    """The README's example, integers and all, is read as the same config as with floats."""
    config, recorded = validate_config({"operating": {"load_torque_n_m": 784, "output_speed_rpm": 15,
                                                      "load_inertia_kg_m2": 0},
                                        "solver": {"steps_per_crank_rev": 64}})
    floats, _ = validate_config({"operating": {"load_torque_n_m": 784.0, "output_speed_rpm": 15.0,
                                               "load_inertia_kg_m2": 0.0}, "solver": {"steps_per_crank_rev": 64}})
    assert config.operating == floats.operating and config.parameters == floats.parameters
    assert type(config.operating.load_torque) is float
    assert recorded["operating"] == {"load_torque_n_m": 784.0, "output_speed_rpm": 15.0, "load_inertia_kg_m2": 0.0}
    assert recorded["solver"]["steps_per_crank_rev"] == 64 and type(recorded["solver"]["steps_per_crank_rev"]) is int


def test_overrides_on_the_command_line_are_checked_too(capsys, tmp_path):
    assert main(["simulate", "--steps", "2", "--out", str(tmp_path / "o")]) == 2
    assert "--steps: expected >= 4" in capsys.readouterr().err
    assert main(["stiffness", "--points", "1", "--out", str(tmp_path / "o")]) == 2
    assert "--points: expected >= 2" in capsys.readouterr().err


def test_the_case_count(capsys):
    """How many malformed inputs this file tries (the number the closing note quotes)."""
    total = len(CONFIG_CASES) + len(SCENARIO_CASES) + 2 * len(ERROR_FIELDS) + len(BROKEN_YAML) + 8 * 2
    assert total > 500
    with capsys.disabled():
        print(f"\n{total} malformed inputs: {len(CONFIG_CASES)} CLI configs, {len(SCENARIO_CASES)} scenarios, "
              f"{2 * len(ERROR_FIELDS)} beyond the geometry, {len(BROKEN_YAML)} broken YAML, 16 through main")
