"""The one way results tables are written to and read from Parquet.

Every table of the project goes through :func:`write_table` and
:func:`read_table`, so that all of them

* follow an explicit :class:`pyarrow.Schema` (column order and types are the
  schema's, never whatever pandas inferred);
* carry their provenance in the file's key-value metadata: scenario hash,
  seed, sample size, configuration, package versions (keys ``rvmodel.*``),
  each value stored as canonical JSON;
* are reproducible byte for byte: no timestamps, no pandas index, fixed
  compression and format settings, so writing the same frame twice with the
  same library versions gives identical files (and a rerun of the workflow
  can be checked with a checksum);
* are written atomically: a temporary file in the target directory is
  renamed over the target with :func:`os.replace`, so an interrupted run
  leaves either the old table or the new one, never half of one.  A process
  killed outright (SIGKILL) between the two leaves its temporary file; its
  name, ``.<target>.<pid>.<random>.tmp``, says whose it is, and the next
  write of the same target, or :func:`remove_stale_temporaries` over a folder
  (the workflow's start), removes it once that process is gone.

Column names end with their unit (snake_case suffix): ``te_p2p_arcsec``,
``te_max_abs_urad``, ``s_te_p2p_arcsec_per_um``, ``magnitude_um``,
``time_s``, ``output_angle_deg``.  :func:`column_unit` reads the suffix and
:func:`check_unit_suffixes` enforces the convention on a schema's float
columns.

Reference: Apache Parquet format specification, "File metadata"
(key_value_metadata, created_by), https://parquet.apache.org/docs/file-format/.
"""

from __future__ import annotations

import hashlib
import importlib.metadata
import json
import os
import re
import uuid
from collections.abc import Iterable, Mapping
from pathlib import Path

import numpy as np
import pandas as pd
import pyarrow as pa
import pyarrow.parquet as pq

__all__ = [
    "UNITS",
    "atomic_write",
    "VERSIONED_PACKAGES",
    "check_unit_suffixes",
    "column_unit",
    "package_versions",
    "read_table",
    "remove_stale_temporaries",
    "scenario_hash",
    "write_table",
]

#: Recognised unit suffixes of column names, with the unit they denote.
UNITS = {
    "arcsec": "arcsecond",
    "urad": "microradian",
    "rad": "radian",
    "deg": "degree",
    "m": "metre",
    "mm": "millimetre",
    "um": "micrometre",
    "nm": "nanometre",
    "s": "second",
    "n": "newton",
    "n_m": "newton metre",
    "n_m_per_arcmin": "newton metre per arcminute",
    "arcsec_per_um": "arcsecond per micrometre",
    "urad_per_um": "microradian per micrometre",
    "pct": "percent",
    "ppm": "parts per million",
    "rpm": "revolutions per minute",
    "hz": "hertz",
}

#: Packages whose versions are recorded in every table.
VERSIONED_PACKAGES = ("rvmodel", "numpy", "scipy", "SALib", "pyarrow", "pandas")

# Fixed writer settings: every option that could drift with library
# defaults is pinned, so the bytes depend only on the data and the versions.
_PARQUET_OPTIONS = dict(
    version="2.6",
    data_page_version="1.0",
    compression="zstd",
    compression_level=3,
    use_dictionary=True,
    write_statistics=True,
    store_schema=True,
    write_page_index=False,
    write_page_checksum=False,
    row_group_size=1 << 20,
)

# Keys that pyarrow and pandas write themselves.
_RESERVED_KEYS = {"ARROW:schema", "pandas"}


def write_table(df: pd.DataFrame, path, schema: pa.Schema, metadata: Mapping) -> Path:
    """Write ``df`` to Parquet at ``path`` with an enforced schema and metadata.

    Parameters
    ----------
    df : DataFrame
        Exactly the columns of ``schema`` (any order; they are written in the
        schema's order).  The index is not written; a named index or a
        MultiIndex is refused, since it would be data silently lost, so
        ``reset_index()`` first.
    path : str or Path
        Target file; its directory is created if needed.
    schema : pyarrow.Schema
        Column names, order, types and nullability.  A column must have the
        schema's kind of type (floating, integer, string, boolean, ...); the
        width may be narrowed or widened when the values allow it.
    metadata : mapping of str to JSON-serialisable values
        Stored in the file's key-value metadata, each value as canonical JSON
        (NumPy scalars and arrays are converted).  Use keys such as
        ``rvmodel.scenario_hash``, ``rvmodel.seed``, ``rvmodel.n_base``,
        ``rvmodel.config``.  ``rvmodel.versions`` is filled with
        :func:`package_versions` unless given.

    Returns
    -------
    Path
        The path written.

    Reference: Apache Parquet format, "File metadata" (key_value_metadata).

    Examples
    --------
    >>> import tempfile
    >>> schema = pa.schema([("input", pa.string()), ("st", pa.float64())])
    >>> frame = pd.DataFrame({"st": [0.6, 0.4], "input": ["e_um", "r_um"]})
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     written = write_table(frame, Path(tmp) / "st.parquet", schema, {"rvmodel.seed": 1})
    ...     back, meta = read_table(written)
    >>> list(back.columns), meta["rvmodel.seed"]
    (['input', 'st'], 1)
    """
    if not isinstance(df, pd.DataFrame):
        raise ValueError(f"df must be a pandas DataFrame, got {type(df).__name__}")
    if not isinstance(schema, pa.Schema):
        raise ValueError(f"schema must be a pyarrow.Schema, got {type(schema).__name__}")
    if not isinstance(metadata, Mapping):
        raise ValueError(f"metadata must be a mapping of str to JSON values, got {type(metadata).__name__}")
    _check_columns(df, schema)
    if isinstance(df.index, pd.MultiIndex) or any(name is not None for name in df.index.names):
        raise ValueError("df has a named index or a MultiIndex, which would not be written; reset_index() first")

    arrays = [_column_array(df[field.name], field) for field in schema]
    file_metadata = dict(schema.metadata or {})
    file_metadata.update(_encode_metadata(metadata))
    table = pa.Table.from_arrays(arrays, schema=schema.with_metadata(file_metadata))

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _write_atomically(table, path)
    return path


def read_table(path, schema: pa.Schema | None = None) -> tuple[pd.DataFrame, dict]:
    """Read a table written by :func:`write_table`.

    Parameters
    ----------
    path : str or Path
        The Parquet file.
    schema : pyarrow.Schema, optional
        If given, the file's columns, order and types must match it.

    Returns
    -------
    df : DataFrame
        With a default RangeIndex.
    metadata : dict
        The key-value metadata, values decoded from JSON (a value that is
        not JSON, from a file written elsewhere, is returned as a string).

    Reference: Apache Parquet format, "File metadata" (key_value_metadata).

    Examples
    --------
    See :func:`write_table`.
    """
    table = pq.read_table(Path(path))
    if schema is not None:
        if not isinstance(schema, pa.Schema):
            raise ValueError(f"schema must be a pyarrow.Schema, got {type(schema).__name__}")
        if not table.schema.remove_metadata().equals(schema.remove_metadata()):
            raise ValueError(f"{path}: schema differs from the expected one:\n{table.schema}\nexpected:\n{schema}")
    metadata = {}
    for key, value in (table.schema.metadata or {}).items():
        key, value = key.decode("utf-8"), value.decode("utf-8")
        try:
            metadata[key] = json.loads(value)
        except json.JSONDecodeError:
            metadata[key] = value
    return table.replace_schema_metadata(None).to_pandas(), metadata


def package_versions() -> dict[str, str]:
    """Installed versions of rvmodel and the numerical stack.

    A package that is not installed (rvmodel itself when run from a source
    tree) is reported as ``'unknown'``.

    Reference: Python documentation, ``importlib.metadata.version``.

    Examples
    --------
    >>> sorted(package_versions())
    ['SALib', 'numpy', 'pandas', 'pyarrow', 'rvmodel', 'scipy']
    """
    versions = {}
    for package in VERSIONED_PACKAGES:
        try:
            versions[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            versions[package] = "unknown"
    return versions


def scenario_hash(config: Mapping) -> str:
    """Short, stable identifier of a configuration.

    The first 16 hex digits of the SHA-256 of the canonical JSON of
    ``config`` (sorted keys, no whitespace, ASCII), so equal configurations
    hash equally whatever their key order.  Types count: ``1`` and ``1.0``
    differ, as they do in the JSON.

    Reference: FIPS 180-4, Secure Hash Standard (SHA-256); RFC 8259 (JSON).

    Examples
    --------
    >>> scenario_hash({"b": 2, "a": 1}) == scenario_hash({"a": 1, "b": 2})
    True
    >>> len(scenario_hash({"a": 1}))
    16
    """
    if not isinstance(config, Mapping):
        raise ValueError(f"config must be a mapping, got {type(config).__name__}")
    try:
        text = _canonical_json(config)
    except (TypeError, ValueError) as error:
        raise ValueError(f"config must be JSON-serialisable: {error}") from None
    return hashlib.sha256(text.encode("utf-8")).hexdigest()[:16]


def column_unit(name: str) -> str | None:
    """Unit of a column from its name's suffix, or None if it has none.

    The longest recognised suffix wins (``..._n_m`` is newton metre, not
    metre).  A name ending in ``_per_<unit>`` whose compound is not in
    :data:`UNITS` (e.g. ``k_n_per_um``) returns None rather than a wrong
    unit.

    Reference: the project's naming convention (module docstring).

    Examples
    --------
    >>> column_unit("s_te_p2p_arcsec_per_um"), column_unit("output_torque_n_m")
    ('arcsec_per_um', 'n_m')
    >>> column_unit("n_base") is None
    True
    """
    if not isinstance(name, str):
        raise ValueError(f"name must be a str, got {name!r}")
    for suffix in sorted(UNITS, key=len, reverse=True):
        stem = name[: -len(suffix) - 1]
        if name.endswith("_" + suffix) and stem:
            return None if stem.endswith("_per") or stem == "per" else suffix
    return None


def check_unit_suffixes(schema: pa.Schema, unitless: Iterable[str] = ()) -> dict[str, str | None]:
    """Check that every floating-point column of ``schema`` names its unit.

    Parameters
    ----------
    schema : pyarrow.Schema
        The table schema.
    unitless : iterable of str
        Float columns that are dimensionless by design (Sobol' indices,
        ratios); listing them is the explicit mark.  Each must be a column of
        the schema.

    Returns
    -------
    dict
        Column name to unit suffix (None for unitless and non-float columns).

    Raises
    ------
    ValueError
        Naming every float column without a recognised unit suffix.

    Reference: the project's naming convention (module docstring).

    Examples
    --------
    >>> schema = pa.schema([("input", pa.string()), ("S1", pa.float64()),
    ...                     ("te_p2p_arcsec", pa.float64())])
    >>> check_unit_suffixes(schema, unitless=["S1"])["te_p2p_arcsec"]
    'arcsec'
    """
    if not isinstance(schema, pa.Schema):
        raise ValueError(f"schema must be a pyarrow.Schema, got {type(schema).__name__}")
    unitless = set([unitless] if isinstance(unitless, str) else unitless)
    unknown = sorted(unitless - set(schema.names))
    if unknown:
        raise ValueError(f"unitless names columns that are not in the schema: {unknown}")
    units, missing = {}, []
    for field in schema:
        unit = None if field.name in unitless else column_unit(field.name)
        if pa.types.is_floating(field.type) and field.name not in unitless and unit is None:
            missing.append(field.name)
        units[field.name] = unit
    if missing:
        raise ValueError(
            f"float columns without a recognised unit suffix: {missing}; end them with one of "
            f"{sorted('_' + u for u in UNITS)} or list them in unitless"
        )
    return units


# --- helpers -------------------------------------------------------------


def _check_columns(df: pd.DataFrame, schema: pa.Schema) -> None:
    columns = list(df.columns)
    repeated = sorted({str(c) for c in columns if columns.count(c) > 1})
    if repeated:
        raise ValueError(f"df has repeated columns: {repeated}")
    missing = [name for name in schema.names if name not in columns]
    extra = [str(c) for c in columns if c not in schema.names]
    if missing or extra:
        raise ValueError(f"df columns do not match the schema: missing {missing}, extra {extra}")


def _kind(data_type: pa.DataType) -> str:
    if pa.types.is_floating(data_type):
        return "floating"
    if pa.types.is_integer(data_type):
        return "integer"
    if pa.types.is_string(data_type) or pa.types.is_large_string(data_type):
        return "string"
    if pa.types.is_boolean(data_type):
        return "boolean"
    if pa.types.is_null(data_type):
        return "null"
    return str(data_type)


def _column_array(column: pd.Series, field: pa.Field) -> pa.Array:
    name = field.name
    try:
        if isinstance(column.dtype, np.dtype) and column.dtype.kind == "f":
            # from_pandas would turn NaN into null; a NaN index is a value.
            array = pa.array(column.to_numpy(), from_pandas=False)
        else:
            array = pa.array(column, from_pandas=True)
    except (pa.ArrowInvalid, pa.ArrowTypeError) as error:
        raise ValueError(f"column {name!r} cannot be stored as {field.type}: {error}") from None
    if _kind(array.type) == "null":
        array = pa.nulls(len(array), type=field.type)
    elif _kind(array.type) != _kind(field.type) and (_kind(array.type), _kind(field.type)) != ("integer", "floating"):
        # integers are exact floats (the safe cast below refuses any beyond 2**53); the reverse is refused
        raise ValueError(f"column {name!r} has type {array.type}, but the schema expects {field.type}")
    try:
        array = array.cast(field.type, safe=True)
    except (pa.ArrowInvalid, pa.ArrowNotImplementedError) as error:
        raise ValueError(f"column {name!r} does not fit {field.type}: {error}") from None
    if not field.nullable and array.null_count:
        raise ValueError(f"column {name!r} has {array.null_count} missing values but is not nullable")
    return array


def _json_default(value):
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    raise TypeError(f"{type(value).__name__} is not JSON-serialisable")


def _canonical_json(value) -> str:
    return json.dumps(value, sort_keys=True, separators=(",", ":"), allow_nan=False, default=_json_default)


def _encode_metadata(metadata: Mapping) -> dict[bytes, bytes]:
    encoded = {}
    metadata = dict(metadata)
    metadata.setdefault("rvmodel.versions", package_versions())
    for key in sorted(metadata, key=str):
        if not isinstance(key, str) or not key:
            raise ValueError(f"metadata keys must be non-empty str, got {key!r}")
        if key in _RESERVED_KEYS:
            raise ValueError(f"metadata key {key!r} is reserved by pyarrow/pandas")
        try:
            encoded[key.encode("utf-8")] = _canonical_json(metadata[key]).encode("utf-8")
        except (TypeError, ValueError) as error:
            raise ValueError(f"metadata[{key!r}] must be JSON-serialisable: {error}") from None
    return encoded


def atomic_write(path, write, mode: str = "wb") -> Path:
    """Write a file so that readers see the old file or the whole new one, never a part:
    ``write(handle)`` fills a temporary file in the same directory, which is synced and
    renamed over ``path`` (the temporary file is removed on failure).  ``mode`` is "wb"
    or "w" (text, UTF-8).

    The temporary file is ``.<name>.<pid>.<random>.tmp``; those of the same target
    that a killed process left behind are removed first
    (:func:`remove_stale_temporaries`).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale(path.parent, path.name)
    # Same directory, so os.replace is a rename within one filesystem;
    # O_EXCL with mode 0o666 gives a fresh file with the usual umask applied.
    temporary = path.with_name(f".{path.name}.{os.getpid()}.{uuid.uuid4().hex}.tmp")
    descriptor = os.open(temporary, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o666)
    try:
        text = {} if "b" in mode else {"encoding": "utf-8", "newline": ""}
        with os.fdopen(descriptor, mode, **text) as sink:
            write(sink)
            sink.flush()
            os.fsync(sink.fileno())
        os.replace(temporary, path)
    except BaseException:
        temporary.unlink(missing_ok=True)
        raise
    _fsync_directory(path.parent)
    return path


# .<target>.<pid>.<32 hex>.tmp; the pid is absent from the names of earlier versions
_TEMPORARY = re.compile(r"^\.(?P<target>.+?)\.(?:(?P<pid>\d+)\.)?[0-9a-f]{32}\.tmp$")


def remove_stale_temporaries(directory) -> list[Path]:
    """Remove the temporary files of :func:`atomic_write` under ``directory`` (recursively)
    whose writer is no longer running, e.g. after a SIGKILL between write and rename;
    return them.  Files of a live process, and every other file, are left alone.

    >>> import tempfile
    >>> with tempfile.TemporaryDirectory() as tmp:
    ...     stale = Path(tmp, ".t.parquet.0123456789abcdef0123456789abcdef.tmp")
    ...     _ = stale.write_bytes(b"PAR1 half a file")
    ...     [p.name for p in remove_stale_temporaries(tmp)], stale.exists()
    (['.t.parquet.0123456789abcdef0123456789abcdef.tmp'], False)
    """
    directory = Path(directory)
    if not directory.is_dir():
        return []
    removed = []
    for folder, _, names in os.walk(directory):
        removed += _remove_stale(Path(folder), None, names)
    return sorted(removed)


def _remove_stale(folder: Path, target: str | None, names=None) -> list[Path]:
    """The stale temporaries in ``folder`` (of ``target`` only, if given), removed."""
    removed = []
    try:
        names = os.listdir(folder) if names is None else names
    except OSError:
        return removed
    for name in names:
        match = _TEMPORARY.match(name)
        if match is None or (target is not None and match["target"] != target):
            continue
        if match["pid"] is not None and _running(int(match["pid"])):
            continue
        try:
            (folder / name).unlink()
        except FileNotFoundError:
            continue
        removed.append(folder / name)
    return removed


def _running(pid: int) -> bool:
    """Whether process ``pid`` exists on this machine (kill with signal 0 only asks)."""
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError):   # gone, or a pid this system cannot have
        return False
    except PermissionError:
        return True   # another user's process
    return True


def _write_atomically(table: pa.Table, path: Path) -> None:
    atomic_write(path, lambda sink: pq.write_table(table, sink, **_PARQUET_OPTIONS))


def _fsync_directory(directory: Path) -> None:
    # Makes the rename itself durable; not possible on every platform.
    try:
        descriptor = os.open(directory, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(descriptor)
    except OSError:
        pass
    finally:
        os.close(descriptor)
