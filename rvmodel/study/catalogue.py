"""The catalogue of error types: one magnitude e (um) to a full error set.

Each error type of the sensitivity study is a family of the error sources of
:mod:`rvmodel.reducer.errors`.  It can be varied in two ways:

``pattern`` (the source's convention, docs/model.md, "The sensitivity study")
    One magnitude ``e`` scales a fixed shape: fixed phases per element,
    ``sin(2 phi_k)`` over the pins, ``sin(2 theta)`` over the disc profile.
    :func:`pattern_error_set` builds it.
``unit`` (realistic unit-to-unit variation)
    Every element has its own deviation, and every eccentricity-like error
    its own phase.  :func:`unit_inputs` names these inputs (each name ends in
    its unit, ``_um`` or ``_deg``) and :func:`unit_error_set` builds the
    error set from their values.

Patterns (e in um; phases in degrees, measured as :mod:`rvmodel.reducer.errors`
documents: rotating errors from the element's own nominal direction)

=====================  ==========================================================
``pin_radial``         R_k = e sin(2 phi_k), phi_k = 2 pi (k - 1) / 40
``pin_pitch``          AP_k = e sin(2 phi_k)
``pin_radius``         delta_k = e sin(2 phi_k)  (not in the source's study; the pin
                       deviations' shape, for a consistent family)
``disc_profile_radial`` e sin(2 theta) on both discs, theta the body-frame angle
``disc_pitch``         e sin(2 theta) on both discs
``disc_bore``          E_hji = e, phases disc 1: 60, 210, 180; disc 2: 60, 210, 180
``cam_eccentricity``   E_cji = e, phases of :func:`cam_phase_table`: by default disc 1:
                       90, 270, *missing*; disc 2: 270, 180, 90 (the source gives
                       disc 1 two phases; the missing one, cam 3 in this reading,
                       defaults to 0 deg, ``cam_missing_phase_deg``)
``carrier_hole``       E_cai = e, phases 60, 300, 180
``carrier_assembly``   (A_c, gamma_c) = (e, 0)
``carrier_clearance``  delta_ca = e
``cam_bore_clearance`` disc 1: e, e, 0; disc 2: e, 0, e
``crank_hole_clearance`` delta_xi = e on all three crank holes (our choice)
``sun_eccentricity``   (E_s, beta_s) = (e, 0) (our choice)
``sun_assembly``       (A_s, gamma_s) = (e, 0) (our choice)
``planet_eccentricity`` E_pi = e, beta_pi = 0 on every planet (our choice)
``sun_planet_backlash`` j_i = e on all three sun-planet meshes (our choice; the
                       first-stage backlash, along the line of action)
=====================  ==========================================================

Signs.  Pin and profile patterns are signed amplitudes, so a negative ``e``
is the mirrored shape.  For eccentricity-like (polar) errors a negative
``e`` means magnitude ``|e|`` at the opposite phase (phase + 180 deg), the
continuation of the pattern through zero.  Clearances cannot be negative:
a negative ``e`` is a ValueError.

Reference: the source study's sensitivity section (restated in docs/model.md,
"Error sources", "The sensitivity study" and "The source study's open readings").

Example
-------
>>> errors = pattern_error_set("carrier_hole", 5.0)
>>> (errors.carrier_hole * 1e6).round(9).tolist()
[5.0, 5.0, 5.0]
>>> len(unit_inputs("pin_radial")), unit_inputs("sun_assembly")
(40, ['sun_assembly_um', 'sun_assembly_phase_deg'])
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
import math

import numpy as np

from rvmodel.reducer.errors import ERROR_FIELDS, ErrorSet

__all__ = ["ErrorType", "ERROR_TYPES", "SECTION_6_TYPES", "CLEARANCE_TYPES", "CAM_PHASE_READINGS",
           "DEFAULT_CAM_PHASE_READING", "cam_phase_table", "pattern_error_set",
           "pattern_errors", "unit_inputs", "unit_error_set", "unit_errors", "combine_errors"]

N_CRANKS, N_DISCS, N_PINS, N_DISC_TEETH = 3, 2, 40, 39


@dataclass(frozen=True)
class ErrorType:
    """One error type: its id, a readable label, unit and description."""

    id: str
    label: str
    description: str
    unit: str = "um"

    @property
    def kind(self) -> str:
        """'polar', 'clearance', 'deviation' or 'profile' (see :data:`rvmodel.reducer.errors.ERROR_FIELDS`)."""
        return ERROR_FIELDS[self.id][0]


ERROR_TYPES: dict[str, ErrorType] = {t.id: t for t in [
    ErrorType("pin_radial", "Pin radial deviation", "Pin-centre radial (tooth-space) deviation R_k, fixed."),
    ErrorType("pin_pitch", "Pin pitch deviation", "Pin-centre tangential (cumulative pitch) deviation AP_k, fixed."),
    ErrorType("pin_radius", "Pin radius error", "Pin radius error delta_k."),
    ErrorType("disc_profile_radial", "Disc profile radial deviation",
              "Cycloid-disc profile radial deviation R_dj, disc frame."),
    ErrorType("disc_pitch", "Disc pitch deviation", "Cycloid-disc tooth pitch deviation AP_dj, disc frame."),
    ErrorType("disc_bore", "Disc crank-bore error", "Position error (E_hji, beta_hji) of the disc's crank bores."),
    ErrorType("cam_eccentricity", "Cam eccentricity error",
              "Eccentricity error (E_cji, beta_cji) of the crank shafts' cams, rotating with the crank."),
    ErrorType("carrier_hole", "Carrier crank-hole error",
              "Position error (E_cai, beta_cai) of the carrier's crank holes, rotating with the carrier."),
    ErrorType("carrier_assembly", "Carrier assembly error", "Carrier centre offset (A_c, gamma_c), fixed."),
    ErrorType("carrier_clearance", "Carrier-housing clearance", "Radial clearance delta_ca of the carrier bearing."),
    ErrorType("cam_bore_clearance", "Cam-bore clearance", "Radial clearance delta_bji of the cam needle bearings."),
    ErrorType("crank_hole_clearance", "Crank-hole clearance",
              "Radial clearance delta_xi of the crank-shaft bearings in the carrier."),
    ErrorType("sun_eccentricity", "Sun eccentricity", "Sun base-circle eccentricity (E_s, beta_s), rotating."),
    ErrorType("sun_assembly", "Sun assembly error", "Sun centre offset (A_s, gamma_s), fixed."),
    ErrorType("planet_eccentricity", "Planet eccentricity",
              "Planet base-circle eccentricity (E_pi, beta_pi), rotating with the planet."),
    ErrorType("sun_planet_backlash", "Sun-planet backlash",
              "First-stage backlash j_i of each sun-planet mesh, along the line of action: the back "
              "flank's gap at the nominal motion."),
]}

#: The ten error types of the source's sensitivity study (docs/model.md, "The sensitivity study").
SECTION_6_TYPES = ("pin_radial", "pin_pitch", "disc_profile_radial", "disc_pitch", "disc_bore",
                   "cam_eccentricity", "carrier_hole", "carrier_assembly", "carrier_clearance",
                   "cam_bore_clearance")
#: Types whose values are clearances, which cannot be negative.
CLEARANCE_TYPES = tuple(t for t in ERROR_TYPES if ERROR_TYPES[t].kind == "clearance")

# The source's phase tables (deg), axes [disc j, crank i].
_DISC_BORE_PHASES = [[60.0, 210.0, 180.0], [60.0, 210.0, 180.0]]

#: Readings of the source's cam phase table, which gives disc 1 only two phases (90 and
#: 270 deg) and disc 2 three (270, 180, 90); None is the phase the reading leaves missing,
#: filled by ``cam_missing_phase_deg``.  ``disc1_cams_1_and_2`` (the default) gives disc 1's
#: two phases to cams 1 and 2; ``disc2_is_disc1_plus_180`` reads disc 1 as (90, 0, 270),
#: cam 2 missing instead, which makes every cam of disc 2 its crank's disc-1 cam plus
#: 180 deg, as the two cams of one crank shaft are built.
CAM_PHASE_READINGS = {
    "disc1_cams_1_and_2": ((90.0, 270.0, None), (270.0, 180.0, 90.0)),
    "disc2_is_disc1_plus_180": ((90.0, 0.0, 270.0), (270.0, 180.0, 90.0)),
}
DEFAULT_CAM_PHASE_READING = "disc1_cams_1_and_2"
_CARRIER_HOLE_PHASES = [60.0, 300.0, 180.0]
_CAM_BORE_CLEARANCE_FACTORS = [[1.0, 1.0, 0.0], [1.0, 0.0, 1.0]]

_PIN_ANGLES = 2 * np.pi * np.arange(N_PINS) / N_PINS  # phi_k, k = 1..40


def _check_type(type_id: str) -> ErrorType:
    if type_id not in ERROR_TYPES:
        raise ValueError(f"type_id: unknown error type {type_id!r}; expected one of {sorted(ERROR_TYPES)}")
    return ERROR_TYPES[type_id]


def _polar(magnitude_um, phase_deg) -> dict:
    """A polar entry of ErrorSet.from_dict, a negative magnitude turned into the opposite phase."""
    magnitude = np.asarray(magnitude_um, dtype=float)
    phase = np.asarray(phase_deg, dtype=float) + np.where(magnitude < 0, 180.0, 0.0)
    return {"magnitude_um": np.abs(magnitude).tolist(), "phase_deg": np.mod(phase, 360.0).tolist()}


def cam_phase_table(reading=DEFAULT_CAM_PHASE_READING, missing_phase_deg: float = 0.0,
                    where: str = "cam_phases") -> tuple[tuple[float, ...], ...]:
    """The cam eccentricity pattern's phases (deg), [disc j][crank i]: a named reading of
    :data:`CAM_PHASE_READINGS`, its missing phase filled with ``missing_phase_deg``, or an
    explicit 2 x 3 table of numbers (``where`` names the field in errors).

    >>> cam_phase_table("disc2_is_disc1_plus_180")
    ((90.0, 0.0, 270.0), (270.0, 180.0, 90.0))
    >>> cam_phase_table(missing_phase_deg=45.0)[0]
    (90.0, 270.0, 45.0)
    """
    if isinstance(reading, str):
        if reading not in CAM_PHASE_READINGS:
            raise ValueError(f"{where}: expected one of {list(CAM_PHASE_READINGS)} or a 2 x 3 table of phases "
                             f"(deg), got {reading!r}")
        missing = float(missing_phase_deg)
        return tuple(tuple(missing if p is None else p for p in row) for row in CAM_PHASE_READINGS[reading])
    rows = reading
    if not (isinstance(rows, (list, tuple)) and len(rows) == N_DISCS
            and all(isinstance(row, (list, tuple)) and len(row) == N_CRANKS for row in rows)):
        raise ValueError(f"{where}: expected a reading name or a 2 x 3 table [disc][crank] of phases (deg), "
                         f"got {reading!r}")
    for j, row in enumerate(rows):
        for i, p in enumerate(row):
            if isinstance(p, bool) or not isinstance(p, (int, float)) or not math.isfinite(p):
                raise ValueError(f"{where}[{j}][{i}]: expected a finite phase (deg), got {p!r}")
    return tuple(tuple(float(p) for p in row) for row in rows)


def pattern_errors(type_id: str, magnitude_um: float, cam_phases_deg=None) -> dict:
    """The pattern of ``type_id`` at magnitude ``e``, in the mapping form of
    :meth:`ErrorSet.from_dict` (so that several types can be merged).  ``cam_phases_deg``
    is the cam pattern's phase table (:func:`cam_phase_table`; default its default reading)."""
    _check_type(type_id)
    e = float(magnitude_um)
    if not math.isfinite(e):
        raise ValueError(f"magnitude_um: expected a finite number, got {magnitude_um!r}")
    if type_id in CLEARANCE_TYPES and e < 0:
        raise ValueError(f"magnitude_um: a clearance ({type_id}) must be >= 0, got {e}")
    if type_id in ("pin_radial", "pin_pitch", "pin_radius"):
        return {type_id: {"deviation_um": (e * np.sin(2 * _PIN_ANGLES)).tolist()}}
    if type_id in ("disc_profile_radial", "disc_pitch"):
        # amplitude sin(2 theta + 0) on both discs (disc omitted)
        return {type_id: {"harmonics": [{"order": 2, "amplitude_um": e, "phase_deg": 0.0}]}}
    if type_id == "disc_bore":
        return {type_id: _polar(np.full((N_DISCS, N_CRANKS), e), _DISC_BORE_PHASES)}
    if type_id == "cam_eccentricity":
        phases = cam_phase_table() if cam_phases_deg is None else cam_phases_deg
        return {type_id: _polar(np.full((N_DISCS, N_CRANKS), e), phases)}
    if type_id == "carrier_hole":
        return {type_id: _polar(np.full(N_CRANKS, e), _CARRIER_HOLE_PHASES)}
    if type_id == "planet_eccentricity":
        return {type_id: _polar(np.full(N_CRANKS, e), np.zeros(N_CRANKS))}
    if type_id in ("carrier_assembly", "sun_eccentricity", "sun_assembly"):
        return {type_id: _polar(e, 0.0)}
    if type_id == "cam_bore_clearance":
        return {type_id: {"clearance_um": (e * np.array(_CAM_BORE_CLEARANCE_FACTORS)).tolist()}}
    if type_id in ("crank_hole_clearance", "sun_planet_backlash"):
        return {type_id: {"clearance_um": [e] * N_CRANKS}}
    if type_id == "carrier_clearance":
        return {type_id: {"clearance_um": e}}
    raise AssertionError(f"no pattern for {type_id}")  # every catalogue entry is handled above


def pattern_error_set(type_id: str, magnitude_um: float, cam_phases_deg=None) -> ErrorSet:
    """The error set of one error type at magnitude ``e`` (um), all others zero.

    ``cam_phases_deg`` is the cam pattern's phase table (:func:`cam_phase_table`); it only
    affects ``cam_eccentricity``.

    >>> errors = pattern_error_set("cam_eccentricity", 2.0, cam_phase_table(missing_phase_deg=45.0))
    >>> np.degrees(errors.cam_eccentricity_phase).round(6).tolist()
    [[90.0, 270.0, 45.0], [270.0, 180.0, 90.0]]
    """
    return ErrorSet.from_dict(pattern_errors(type_id, magnitude_um, cam_phases_deg))


# -- unit mode -------------------------------------------------------------------------

def _element_labels(type_id: str) -> list[str]:
    """One label per element of the type ('' for a single element)."""
    kind, shape = ERROR_FIELDS[type_id]
    if kind == "profile":
        return [f"disc{j + 1}_tooth{m + 1:02d}" for j in range(N_DISCS) for m in range(N_DISC_TEETH)]
    if shape == ():
        return [""]
    if shape == (N_PINS,):
        return [f"pin{k + 1:02d}" for k in range(N_PINS)]
    if shape == (N_CRANKS,):
        return [f"crank{i + 1}" for i in range(N_CRANKS)]
    if shape == (N_DISCS, N_CRANKS):
        return [f"disc{j + 1}_crank{i + 1}" for j in range(N_DISCS) for i in range(N_CRANKS)]
    raise AssertionError(f"unexpected shape {shape} of {type_id}")


def _join(*parts: str) -> str:
    return "_".join(p for p in parts if p)


def unit_inputs(type_id: str) -> list[str]:
    """Names of the per-element inputs of ``type_id`` in unit mode, each ending in its unit.

    * polar errors: a magnitude ``..._um`` and a phase ``..._phase_deg`` per
      element (magnitudes first, then phases), e.g.
      ``cam_eccentricity_disc1_crank3_um``, ``cam_eccentricity_disc1_crank3_phase_deg``;
    * clearances and pin deviations: one ``..._um`` per element
      (``pin_radial_pin01_um`` .. ``pin40``);
    * disc profile and pitch: one value per tooth and disc,
      ``disc_pitch_disc1_tooth01_um`` .. ``disc2_tooth39_um``; tooth ``m`` of
      disc ``j`` sits at the body-frame angle theta = psi_j + 2 pi (m - 1) / 39,
      psi = 0, 180 deg (``ErrorSet.from_dict``'s ``tooth_um`` form).

    >>> unit_inputs("carrier_hole")[:2], len(unit_inputs("cam_eccentricity"))
    (['carrier_hole_crank1_um', 'carrier_hole_crank2_um'], 12)
    """
    error_type = _check_type(type_id)
    labels = _element_labels(type_id)
    magnitudes = [_join(type_id, label, "um") for label in labels]
    if error_type.kind == "polar":
        return magnitudes + [_join(type_id, label, "phase_deg") for label in labels]
    return magnitudes


def unit_errors(type_id: str, values: Mapping[str, float]) -> dict:
    """Per-element values of ``type_id`` in the mapping form of :meth:`ErrorSet.from_dict`.

    ``values`` must hold every name of :func:`unit_inputs` (other keys are
    ignored, so a whole design row may be passed).
    """
    error_type = _check_type(type_id)
    names = unit_inputs(type_id)
    missing = [n for n in names if n not in values]
    if missing:
        raise ValueError(f"values: missing unit input(s) of {type_id}: {missing[:3]}{' ...' if len(missing) > 3 else ''}")
    vector = np.array([float(values[n]) for n in names])
    if not np.all(np.isfinite(vector)):
        raise ValueError(f"values: the unit inputs of {type_id} must be finite")
    kind, shape = ERROR_FIELDS[type_id]
    if kind == "polar":
        count = len(names) // 2
        return {type_id: _polar(vector[:count].reshape(shape), vector[count:].reshape(shape))}
    if kind == "clearance":
        if np.any(vector < 0):
            bad = [n for n, v in zip(names, vector) if v < 0]
            raise ValueError(f"values.{bad[0]}: a clearance must be >= 0, got {values[bad[0]]!r}")
        return {type_id: {"clearance_um": vector.reshape(shape).tolist() if shape else float(vector[0])}}
    if kind == "deviation":
        return {type_id: {"deviation_um": vector.tolist()}}
    if error_type.kind == "profile":
        return {type_id: {"tooth_um": vector.reshape(N_DISCS, N_DISC_TEETH).tolist()}}
    raise AssertionError(kind)


def unit_error_set(type_id: str, values: Mapping[str, float]) -> ErrorSet:
    """The error set of one error type from its per-element values, all others zero.

    >>> names = unit_inputs("sun_eccentricity")
    >>> e = unit_error_set("sun_eccentricity", dict(zip(names, [3.0, 90.0])))
    >>> round(e.sun_eccentricity * 1e6, 9), round(float(np.degrees(e.sun_eccentricity_phase)), 9)
    (3.0, 90.0)
    """
    return ErrorSet.from_dict(unit_errors(type_id, values))


def combine_errors(*parts: Mapping) -> ErrorSet:
    """One error set from several :func:`pattern_errors` / :func:`unit_errors` mappings.

    Each error type touches its own fields, so the mappings are merged; the
    same type twice is a ValueError.
    """
    merged: dict = {}
    for part in parts:
        for key, value in part.items():
            if key in merged:
                raise ValueError(f"errors: error type {key!r} given twice")
            merged[key] = value
    return ErrorSet.from_dict(merged)
