"""Parquet tables: schema enforcement, metadata, reproducible bytes, atomic writes."""

import doctest
import hashlib
import importlib.metadata
import json
import os
import time

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq
import pytest

from rvmodel.io import tables
from rvmodel.io.tables import (
    check_unit_suffixes,
    column_unit,
    package_versions,
    read_table,
    scenario_hash,
    write_table,
)

SCHEMA = pa.schema(
    [
        pa.field("scenario", pa.string(), nullable=False),
        pa.field("sample_id", pa.int64(), nullable=False),
        pa.field("magnitude_um", pa.float64()),
        pa.field("te_p2p_arcsec", pa.float64()),
        pa.field("in_spec", pa.bool_()),
    ]
)

CONFIG = {"reducer": "RV-80E", "tolerances": {"e_um": [0.0, 5.0]}, "n_base": 256}


def frame():
    return pd.DataFrame(
        {
            "te_p2p_arcsec": [12.5, 13.25, np.nan],
            "scenario": ["nominal", "ecc", "ecc"],
            "in_spec": [True, False, True],
            "sample_id": [0, 1, 2],
            "magnitude_um": [0.0, 2.5, 5.0],
        }
    )


def metadata():
    return {
        "rvmodel.scenario_hash": scenario_hash(CONFIG),
        "rvmodel.seed": 42,
        "rvmodel.n_base": 256,
        "rvmodel.config": CONFIG,
    }


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(tables)
    assert attempted > 0
    assert failures == 0


def test_round_trip_keeps_values_schema_order_and_nan(tmp_path):
    path = write_table(frame(), tmp_path / "runs.parquet", SCHEMA, metadata())
    df, meta = read_table(path, schema=SCHEMA)
    assert list(df.columns) == SCHEMA.names
    expected = frame()[SCHEMA.names]
    pd.testing.assert_frame_equal(df, expected, check_dtype=False)
    assert df["sample_id"].dtype == np.int64
    assert df["te_p2p_arcsec"].dtype == np.float64
    # NaN is stored as a floating-point NaN, not as a missing value
    stored = pq.read_table(path).column("te_p2p_arcsec")
    assert stored.null_count == 0
    assert np.isnan(stored.to_numpy()[2])
    assert pq.read_schema(path).remove_metadata().equals(SCHEMA)


def test_metadata_round_trip_and_versions(tmp_path):
    extra = {"rvmodel.bounds": np.array([[0.0, 5.0]]), "rvmodel.n_inputs": np.int64(3)}
    path = write_table(frame(), tmp_path / "t.parquet", SCHEMA, {**metadata(), **extra})
    _, meta = read_table(path)
    assert meta["rvmodel.scenario_hash"] == scenario_hash(CONFIG)
    assert meta["rvmodel.seed"] == 42 and meta["rvmodel.n_base"] == 256
    assert meta["rvmodel.config"] == CONFIG
    assert meta["rvmodel.bounds"] == [[0.0, 5.0]] and meta["rvmodel.n_inputs"] == 3
    assert meta["rvmodel.versions"] == package_versions()
    # nothing else sneaks into the file: no pandas block, no timestamps
    keys = set(pq.read_metadata(path).metadata)
    assert keys == {b"ARROW:schema"} | {k.encode() for k in meta}


def test_explicit_versions_are_kept(tmp_path):
    versions = {"rvmodel": "0.1.0", "numpy": "x"}
    path = write_table(frame(), tmp_path / "t.parquet", SCHEMA, {"rvmodel.versions": versions})
    assert read_table(path)[1]["rvmodel.versions"] == versions


def test_same_frame_gives_byte_identical_files(tmp_path):
    first = write_table(frame(), tmp_path / "a.parquet", SCHEMA, metadata())
    time.sleep(1.1)  # a timestamp of one-second resolution would show up
    reordered = frame()[list(reversed(frame().columns))]
    second = write_table(reordered, tmp_path / "b.parquet", SCHEMA, dict(reversed(metadata().items())))
    assert first.read_bytes() == second.read_bytes()
    # and rewriting in place reproduces the file
    before = first.read_bytes()
    write_table(frame(), first, SCHEMA, metadata())
    assert first.read_bytes() == before


def test_different_data_or_metadata_changes_the_bytes(tmp_path):
    base = write_table(frame(), tmp_path / "a.parquet", SCHEMA, metadata()).read_bytes()
    changed = frame()
    changed.loc[1, "te_p2p_arcsec"] = 13.0
    other_data = write_table(changed, tmp_path / "b.parquet", SCHEMA, metadata()).read_bytes()
    other_seed = write_table(frame(), tmp_path / "c.parquet", SCHEMA, {**metadata(), "rvmodel.seed": 43})
    assert base != other_data
    assert base != other_seed.read_bytes()


@pytest.mark.parametrize(
    "mutate, message",
    [
        (lambda df: df.drop(columns="magnitude_um"), r"missing \['magnitude_um'\]"),
        (lambda df: df.assign(extra_s=1.0), r"extra \['extra_s'\]"),
        (lambda df: df.assign(te_p2p_arcsec=["a", "b", "c"]), "'te_p2p_arcsec' has type"),
        (lambda df: df.assign(sample_id=[0.0, 1.0, 2.0]), "'sample_id' has type"),
        (lambda df: df.assign(in_spec=[1, 0, 1]), "'in_spec' has type"),
        (lambda df: df.assign(scenario=["a", None, "c"]), "'scenario' has 1 missing"),
        (lambda df: df.assign(te_p2p_arcsec=[1.0, "x", 2.0]), "'te_p2p_arcsec' cannot be stored"),
        (lambda df: df.set_index("scenario", drop=False), "named index"),
    ],
)
def test_schema_is_enforced_naming_the_column(tmp_path, mutate, message):
    with pytest.raises(ValueError, match=message):
        write_table(mutate(frame()), tmp_path / "t.parquet", SCHEMA, metadata())
    assert not any(tmp_path.iterdir())


def test_integer_width_is_checked(tmp_path):
    schema = pa.schema([("count", pa.int8())])
    write_table(pd.DataFrame({"count": [1, 127]}), tmp_path / "ok.parquet", schema, {})
    assert pq.read_schema(tmp_path / "ok.parquet").field("count").type == pa.int8()
    with pytest.raises(ValueError, match="'count' does not fit int8"):
        write_table(pd.DataFrame({"count": [1, 300]}), tmp_path / "t.parquet", schema, {})


def test_index_is_not_written(tmp_path):
    df = frame().iloc[[2, 0]]  # unnamed, non-default index
    path = write_table(df, tmp_path / "t.parquet", SCHEMA, {})
    back, _ = read_table(path)
    assert list(back.index) == [0, 1]
    assert back["sample_id"].tolist() == [2, 0]


@pytest.mark.parametrize(
    "bad, message",
    [
        ({1: "x"}, "metadata keys"),
        ({"rvmodel.x": object()}, r"metadata\['rvmodel.x'\]"),
        ({"rvmodel.x": float("nan")}, r"metadata\['rvmodel.x'\]"),
        ({"pandas": "{}"}, "reserved"),
    ],
)
def test_bad_metadata_is_rejected(tmp_path, bad, message):
    with pytest.raises(ValueError, match=message):
        write_table(frame(), tmp_path / "t.parquet", SCHEMA, bad)


def test_bad_arguments_are_rejected(tmp_path):
    with pytest.raises(ValueError, match="df must be"):
        write_table(frame().to_dict(), tmp_path / "t.parquet", SCHEMA, {})
    with pytest.raises(ValueError, match="schema must be"):
        write_table(frame(), tmp_path / "t.parquet", SCHEMA.names, {})
    with pytest.raises(ValueError, match="metadata must be"):
        write_table(frame(), tmp_path / "t.parquet", SCHEMA, [("a", 1)])


@pytest.mark.parametrize("interruption", [RuntimeError("disk full"), KeyboardInterrupt()])
def test_interrupted_write_leaves_the_old_table(tmp_path, monkeypatch, interruption):
    path = write_table(frame(), tmp_path / "t.parquet", SCHEMA, metadata())
    before = path.read_bytes()

    def write_half_then_fail(table, where, **options):
        where.write(b"PAR1 half a table")
        raise interruption

    monkeypatch.setattr(tables.pq, "write_table", write_half_then_fail)
    changed = frame().assign(magnitude_um=[9.0, 9.0, 9.0])
    with pytest.raises(type(interruption)):
        write_table(changed, path, SCHEMA, metadata())
    assert path.read_bytes() == before
    assert [p.name for p in tmp_path.iterdir()] == ["t.parquet"]  # no temporary left


def test_write_renames_from_the_same_directory(tmp_path, monkeypatch):
    renames = []
    real_replace = os.replace

    def recording_replace(src, dst):
        renames.append((os.fspath(src), os.fspath(dst)))
        real_replace(src, dst)

    monkeypatch.setattr(tables.os, "replace", recording_replace)
    target = tmp_path / "sub" / "t.parquet"  # the directory is created
    write_table(frame(), target, SCHEMA, {})
    assert len(renames) == 1
    src, dst = renames[0]
    assert os.path.dirname(src) == os.path.dirname(dst) == str(target.parent)
    assert dst == str(target) and src != dst


def test_file_mode_follows_the_umask(tmp_path):
    old = os.umask(0o027)
    try:
        path = write_table(frame(), tmp_path / "t.parquet", SCHEMA, {})
    finally:
        os.umask(old)
    assert path.stat().st_mode & 0o777 == 0o640


def test_read_checks_an_expected_schema(tmp_path):
    path = write_table(frame(), tmp_path / "t.parquet", SCHEMA, {})
    other = SCHEMA.set(2, pa.field("magnitude_um", pa.float32()))
    with pytest.raises(ValueError, match="schema differs"):
        read_table(path, schema=other)


def test_read_decodes_foreign_metadata_as_text(tmp_path):
    table = pa.table({"x_m": [1.0]}).replace_schema_metadata({"origin": "not json {"})
    pq.write_table(table, tmp_path / "foreign.parquet")
    df, meta = read_table(tmp_path / "foreign.parquet")
    assert meta == {"origin": "not json {"}
    assert df["x_m"].tolist() == [1.0]


def test_package_versions_fall_back_to_unknown(monkeypatch):
    versions = package_versions()
    assert list(versions) == ["rvmodel", "numpy", "scipy", "SALib", "pyarrow", "pandas"]
    assert versions["numpy"] == np.__version__
    assert versions["pyarrow"] == pa.__version__
    real_version = importlib.metadata.version

    def without_rvmodel(name):
        if name == "rvmodel":
            raise importlib.metadata.PackageNotFoundError(name)
        return real_version(name)

    monkeypatch.setattr(tables.importlib.metadata, "version", without_rvmodel)
    assert package_versions()["rvmodel"] == "unknown"
    assert package_versions()["scipy"] == versions["scipy"]


def test_scenario_hash_is_the_sha256_of_canonical_json():
    config = {"b": [1, 2.5], "a": {"y": "µ", "x": None}}
    canonical = '{"a":{"x":null,"y":"\\u00b5"},"b":[1,2.5]}'
    assert json.dumps(config, sort_keys=True, separators=(",", ":")) == canonical
    assert scenario_hash(config) == hashlib.sha256(canonical.encode()).hexdigest()[:16]
    reordered = {"a": {"x": None, "y": "µ"}, "b": [1, 2.5]}
    assert scenario_hash(reordered) == scenario_hash(config)
    assert scenario_hash({**config, "b": [1, 2.6]}) != scenario_hash(config)
    assert scenario_hash({"n": np.int64(3)}) == scenario_hash({"n": 3})
    assert all(c in "0123456789abcdef" for c in scenario_hash(config))


@pytest.mark.parametrize("bad", [[1, 2], "a=1", {"x": float("nan")}, {"x": object()}])
def test_scenario_hash_rejects_non_json_configs(bad):
    with pytest.raises(ValueError, match="config"):
        scenario_hash(bad)


@pytest.mark.parametrize(
    "name, unit",
    [
        ("te_p2p_arcsec", "arcsec"),
        ("te_max_abs_urad", "urad"),
        ("te_rad", "rad"),
        ("s_te_p2p_arcsec_per_um", "arcsec_per_um"),
        ("s_te_max_abs_urad_per_um", "urad_per_um"),
        ("magnitude_um", "um"),
        ("flatness_nm", "nm"),
        ("pin_radius_mm", "mm"),
        ("centre_distance_m", "m"),
        ("time_s", "s"),
        ("output_angle_deg", "deg"),
        ("mesh_force_n", "n"),
        ("output_torque_n_m", "n_m"),
        ("torsional_stiffness_n_m_per_arcmin", "n_m_per_arcmin"),
        ("variance_share_pct", "pct"),
        ("out_of_spec_ppm", "ppm"),
        ("input_speed_rpm", "rpm"),
        ("mesh_frequency_hz", "hz"),
        ("S1", None),
        ("n_base", None),
        ("input", None),
        ("um", None),
        ("stiffness_n_per_um", None),  # unknown compound: not "um"
        ("te_urad_per_deg", None),
    ],
)
def test_column_unit_reads_the_suffix(name, unit):
    assert column_unit(name) == unit


def test_check_unit_suffixes():
    schema = pa.schema(
        [
            ("input", pa.string()),
            ("n_base", pa.int64()),
            ("S1", pa.float64()),
            ("ST", pa.float64()),
            ("te_p2p_arcsec", pa.float64()),
            ("magnitude_um", pa.float32()),
        ]
    )
    units = check_unit_suffixes(schema, unitless=("S1", "ST"))
    assert units == {
        "input": None,
        "n_base": None,
        "S1": None,
        "ST": None,
        "te_p2p_arcsec": "arcsec",
        "magnitude_um": "um",
    }
    with pytest.raises(ValueError, match=r"\['ST'\]"):
        check_unit_suffixes(schema, unitless=["S1"])
    with pytest.raises(ValueError, match=r"\['S1', 'ST'\]"):
        check_unit_suffixes(schema)
    with pytest.raises(ValueError, match="not in the schema"):
        check_unit_suffixes(schema, unitless=["S1", "ST", "S2"])
    with pytest.raises(ValueError, match="schema must be"):
        check_unit_suffixes(["te_p2p_arcsec"])


_KILLED_WRITER = """
import os, signal, sys
import pandas as pd, pyarrow as pa
from rvmodel.io import tables
# SIGKILL between the write of the temporary file and its rename
tables.os.replace = lambda src, dst: os.kill(os.getpid(), signal.SIGKILL)
schema = pa.schema([pa.field("te_p2p_arcsec", pa.float64(), nullable=False)])
tables.write_table(pd.DataFrame({"te_p2p_arcsec": [1.5, 2.5]}), sys.argv[1], schema, {"rvmodel.seed": 1})
"""


def test_a_killed_writer_leaves_a_temporary_that_the_next_write_removes(tmp_path):
    """A process SIGKILLed between write and rename leaves its hidden temporary file; the
    next write of the same target removes it and gives the table a clean write gives."""
    import signal
    import subprocess
    import sys

    schema = pa.schema([pa.field("te_p2p_arcsec", pa.float64(), nullable=False)])
    table = pd.DataFrame({"te_p2p_arcsec": [1.5, 2.5]})
    clean = write_table(table, tmp_path / "clean" / "t.parquet", schema, {"rvmodel.seed": 1}).read_bytes()
    target = tmp_path / "t.parquet"
    done = subprocess.run([sys.executable, "-c", _KILLED_WRITER, str(target)], env={**os.environ,
                          "PYTHONPATH": os.pathsep.join(sys.path)}, capture_output=True, text=True)
    assert done.returncode == -signal.SIGKILL, done.stderr
    left = [p.name for p in tmp_path.iterdir() if p.is_file()]
    assert len(left) == 1 and left[0].startswith(".t.parquet.") and left[0].endswith(".tmp"), left
    other = tmp_path / ".other.parquet.0123456789abcdef0123456789abcdef.tmp"   # another target's: kept
    other.write_bytes(b"x")
    write_table(table, target, schema, {"rvmodel.seed": 1})
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_file()) == [other.name, "t.parquet"]
    assert target.read_bytes() == clean


def test_remove_stale_temporaries_keeps_a_live_writers_and_other_files(tmp_path):
    live = tmp_path / f".a.parquet.{os.getpid()}.{'0' * 32}.tmp"        # this process: writing
    dead = tmp_path / "sub" / f".b.parquet.{2 ** 40}.{'1' * 32}.tmp"     # no such process
    legacy = tmp_path / f".c.md.{'2' * 32}.tmp"                          # an earlier version's name
    mine = tmp_path / "notes.tmp"                                        # not an atomic write's
    for path in (live, dead, legacy, mine):
        path.parent.mkdir(exist_ok=True)
        path.write_bytes(b"x")
    assert tables.remove_stale_temporaries(tmp_path) == sorted([dead, legacy])
    assert live.exists() and mine.exists() and not dead.exists() and not legacy.exists()
    assert tables.remove_stale_temporaries(tmp_path / "missing") == []
