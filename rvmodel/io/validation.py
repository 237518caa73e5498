"""Checks of configuration values: the one place every config reader calls.

Each check takes the value and ``where``, the dotted path of the field
(``config.errors.cam_eccentricity.magnitude_um``), and either returns the
value normalised (a float for a number, an int for an integer, a float array
of the expected shape) or raises :class:`ValueError` whose message starts
with that path and says what was expected, including the bound and its reason
when a value is beyond what the reducer can take.  So a bad input is refused
before any work starts, with the field named, and never as a traceback from
deep inside the model.

Rules common to every field:

* a boolean is not a number (YAML reads ``yes``/``true`` as booleans);
* NaN and infinities are refused (YAML reads ``.nan`` and ``.inf``);
* an integer is accepted wherever a float is expected and returned as a float,
  so ``784`` and ``784.0`` give the same tables and the same scenario hash;
* an integral float (``64.0``) is accepted where an integer is expected;
* unknown keys are refused, naming the path and the keys that are allowed.

YAML files are read by :func:`read_yaml`, which names the file, line and
column of a syntax error and refuses a key given twice in one mapping (PyYAML
would silently keep the last).

Example
-------
>>> number(784, "config.operating.load_torque_n_m", at_least=0.0)
784.0
>>> number(True, "config.operating.load_torque_n_m")
Traceback (most recent call last):
...
ValueError: config.operating.load_torque_n_m: expected a number, got True
>>> number(2000.0, "config.errors.cam_eccentricity.magnitude_um", below=1500.0, unit="um",
...        why="the cam's own eccentricity")
Traceback (most recent call last):
...
ValueError: config.errors.cam_eccentricity.magnitude_um: expected < 1500 um (the cam's own eccentricity), got 2000
"""

from __future__ import annotations

import math
import numbers
from pathlib import Path

import numpy as np
import yaml

__all__ = ["mapping", "number", "integer", "boolean", "choice", "number_array", "read_yaml"]


def mapping(value, where: str, allowed, required=()) -> dict:
    """``value`` if it is a mapping whose keys are all in ``allowed`` and include
    ``required``; ``None`` is the empty mapping.

    >>> mapping({"solver": {}}, "config", {"solver", "errors"})
    {'solver': {}}
    >>> mapping({"slover": {}}, "config", {"solver", "errors"})
    Traceback (most recent call last):
    ...
    ValueError: config.slover: unknown key; expected one of ['errors', 'solver']
    """
    if value is None:
        value = {}
    if not isinstance(value, dict):
        raise ValueError(f"{where}: expected a mapping, got {_shown(value)}")
    allowed = set(allowed)
    unknown = sorted((str(key) for key in value if key not in allowed))
    if unknown:
        which = f"{where}.{unknown[0]}: unknown key" if len(unknown) == 1 else f"{where}: unknown keys {unknown}"
        raise ValueError(f"{which}; expected one of {sorted(allowed)}")
    missing = sorted(set(required) - set(value))
    if missing:
        raise ValueError(f"{where}.{missing[0]}: required field is missing")
    return value


def _shown(value) -> str:
    text = repr(value)
    return text if len(text) <= 80 else text[:77] + "..."


def _bound_text(value: float) -> str:
    return f"{value:g}"


def number(value, where: str, *, above=None, at_least=None, below=None, at_most=None,
           unit: str = "", why: str = "") -> float:
    """``value`` as a float, if it is a finite real number (not a boolean) within the bounds.

    ``above``/``below`` are strict bounds, ``at_least``/``at_most`` inclusive ones;
    ``unit`` and ``why`` (the reason of the bound) go into the message.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{where}: expected a number, got {_shown(value)}")
    value = float(value)
    if not math.isfinite(value):
        raise ValueError(f"{where}: expected a finite number, got {value!r}")
    _check_bounds(value, where, above, at_least, below, at_most, unit, why)
    return value


def _check_bounds(value, where, above, at_least, below, at_most, unit, why, index="", given=None):
    unit = f" {unit}" if unit else ""
    reason = f" ({why})" if why else ""
    what = "" if given is None else "a magnitude "  # bounds on |value|
    for bound, fails, sign in ((above, lambda b: not value > b, ">"), (at_least, lambda b: not value >= b, ">="),
                               (below, lambda b: not value < b, "<"), (at_most, lambda b: not value <= b, "<=")):
        if bound is not None and fails(bound):
            # a sign (> 0, >= 0) explains itself; ``why`` is the reason of the other bounds
            reason = "" if sign in (">", ">=") and bound == 0 else reason
            raise ValueError(f"{where}{index}: expected {what}{sign} {_bound_text(bound)}{unit}{reason}, "
                             f"got {_bound_text(value if given is None else given)}")


def integer(value, where: str, *, at_least=None, at_most=None, why: str = "") -> int:
    """``value`` as an int, if it is an integer (or an integral float, not a boolean) within the bounds."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise ValueError(f"{where}: expected an integer, got {_shown(value)}")
    if not isinstance(value, numbers.Integral):
        if not (math.isfinite(value) and float(value).is_integer()):
            raise ValueError(f"{where}: expected an integer, got {value!r}")
    value = int(value)
    _check_bounds(value, where, None, at_least, None, at_most, "", why)
    return value


def boolean(value, where: str) -> bool:
    """``value`` if it is true or false."""
    if not isinstance(value, bool):
        raise ValueError(f"{where}: expected true or false, got {_shown(value)}")
    return value


def choice(value, where: str, options) -> object:
    """``value`` if it is one of ``options`` (compared as given, so ``1`` is not ``'1'``)."""
    options = list(options)
    if isinstance(value, bool) or not any(value == o and type(value) is type(o) for o in options):
        raise ValueError(f"{where}: expected one of {options}, got {_shown(value)}")
    return value


def number_array(value, where: str, shape: tuple[int, ...], *, above=None, at_least=None, below=None,
                 at_most=None, absolute: bool = False, unit: str = "", why: str = "") -> np.ndarray:
    """A float array of ``shape`` from a scalar (broadcast) or nested lists of that shape.

    Every element must be a finite real number (not a boolean) within the bounds;
    with ``absolute`` the bounds apply to its magnitude.  The message of a bad
    element names its index, e.g. ``...magnitude_um[1][2]``.
    """
    shape = tuple(shape)
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        array = value.astype(float)
    elif isinstance(value, (list, tuple, np.ndarray)) or isinstance(value, numbers.Real):
        if isinstance(value, bool):
            raise ValueError(f"{where}: expected a number or a list of numbers, got {value!r}")
        array = _nested_floats(value, where, shape)
    else:
        raise ValueError(f"{where}: expected a number or a list of numbers, got {_shown(value)}")
    if array.ndim == 0:
        array = np.full(shape, float(array)) if shape else array
    elif array.shape != shape:
        raise ValueError(f"{where}: expected a number or shape {shape}, got shape {array.shape}")
    bad = ~np.isfinite(array)
    if bad.any():
        index = "".join(f"[{i}]" for i in np.argwhere(bad)[0]) if np.ndim(value) else ""
        raise ValueError(f"{where}{index}: expected a finite number, got {float(array[tuple(np.argwhere(bad)[0])])!r}")
    checked = np.abs(array) if absolute else array
    failing = np.zeros(checked.shape, dtype=bool)
    for bound, fails in ((above, checked <= (above if above is not None else 0)),
                         (at_least, checked < (at_least if at_least is not None else 0)),
                         (below, checked >= (below if below is not None else 0)),
                         (at_most, checked > (at_most if at_most is not None else 0))):
        if bound is not None:
            failing |= fails
    if failing.any():
        position = tuple(np.argwhere(failing)[0]) if failing.ndim else ()
        # a scalar broadcast to the shape is named as given, without an index
        index = "".join(f"[{i}]" for i in position) if np.ndim(value) else ""
        _check_bounds(float(checked[position]), where, above, at_least, below, at_most, unit, why, index,
                      float(array[position]) if absolute else None)
    return array


def _nested_floats(value, where: str, shape) -> np.ndarray:
    """Nested lists of real numbers as a float array; booleans, strings, None and ragged
    lists are refused with the index of the first bad element."""
    def walk(item, index):
        if isinstance(item, (list, tuple, np.ndarray)):
            return [walk(x, f"{index}[{i}]") for i, x in enumerate(item)]
        if isinstance(item, bool) or not isinstance(item, numbers.Real):
            raise ValueError(f"{where}{index}: expected a number, got {_shown(item)}")
        return float(item)
    nested = walk(value, "")
    try:
        return np.array(nested, dtype=float)
    except ValueError:
        raise ValueError(f"{where}: expected a number or shape {tuple(shape)}, got a ragged list") from None


class _UniqueKeyLoader(yaml.SafeLoader):
    """PyYAML's safe loader, refusing a key given twice in one mapping."""


def _construct_mapping(loader, node, deep=False):
    seen = {}
    for key_node, _ in node.value:
        key = loader.construct_object(key_node, deep=deep)
        try:
            hash(key)
        except TypeError:
            raise yaml.constructor.ConstructorError(None, None, f"a key must be a plain value, got {key!r}",
                                                    key_node.start_mark) from None
        if key in seen:
            raise yaml.constructor.ConstructorError(
                None, None, f"key {key!r} is given twice in this mapping (first on line {seen[key] + 1})",
                key_node.start_mark)
        seen[key] = key_node.start_mark.line
    return yaml.SafeLoader.construct_mapping(loader, node, deep)


_UniqueKeyLoader.add_constructor(yaml.resolver.BaseResolver.DEFAULT_MAPPING_TAG, _construct_mapping)


def read_yaml(path, what: str = "config") -> dict:
    """The mapping held by the YAML file ``path``; an empty file is the empty mapping.

    Raises ValueError, prefixed by ``what``, for a missing or unreadable file, a YAML
    syntax error (with the file, line and column: ``case.yaml:3:12: ...``), a key
    given twice, or a top level that is not a mapping.
    """
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what}: no such file {str(path)!r}")
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as error:
        raise ValueError(f"{what}: cannot read {path}: {error.strerror or error}") from None
    except UnicodeDecodeError as error:
        raise ValueError(f"{what}: {path} is not UTF-8 text ({error.reason} at byte {error.start})") from None
    try:
        data = yaml.load(text, Loader=_UniqueKeyLoader)
    except yaml.MarkedYAMLError as error:
        mark = error.problem_mark or error.context_mark
        problem = " ".join(filter(None, [error.context, error.problem])) or str(error)
        where = f"{path}:{mark.line + 1}:{mark.column + 1}" if mark is not None else str(path)
        raise ValueError(f"{what}: {where}: not valid YAML: {problem}") from None
    except yaml.YAMLError as error:
        raise ValueError(f"{what}: {path}: not valid YAML: {error}") from None
    if data is None:
        return {}
    if not isinstance(data, dict):
        raise ValueError(f"{what}: {path} must hold a mapping at the top level, got {type(data).__name__}")
    return data
