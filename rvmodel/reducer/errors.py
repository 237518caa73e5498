"""Manufacturing and assembly errors of the reducer (docs/model.md, "Error sources").

An :class:`ErrorSet` holds every error source, each with its magnitude and,
where it has one, its phase, in SI units (metres, radians).  It is built from
a plain mapping in engineering units (um, deg), as config files give it, by
:meth:`ErrorSet.from_dict`, which validates names, shapes and signs before any
work starts.

Conventions (they change results, so they are fixed here and documented in
docs/model.md):

* Eccentricity-like errors are vectors E (cos(dir + beta), sin(dir + beta)).
  Rotating errors measure beta from the element's own nominal direction:
  the sun's and planets' base-circle eccentricities from the body's rotation
  angle (theta_s, theta_c + theta_p); a cam's eccentricity error from its
  cam's eccentric direction chi_j; a disc crank-bore or carrier crank-hole
  error from that bore's radial direction theta_c + phi_i.  Fixed errors
  (assemblies) measure gamma from the fixed x axis.
* Pin errors are per pin k: radial (outward positive) and tangential
  (counter-clockwise positive) pin-centre deviations, and the pin-radius error.
* Disc profile errors are functions of the body-frame angle theta of the
  contact point, stored as Fourier series (orders 0..19 for a 39-tooth disc):
  radial deviation (material outward positive) and pitch deviation (along the
  counter-clockwise tangent).  Per-tooth values are turned into the
  band-limited trigonometric interpolant through them (tooth space m of
  disc j at theta = psi_j + 2 pi m / z_c, psi = 0, 180 deg).
* The first-stage backlash j_i of mesh i is circumferential, measured along the
  line of action: the back flank's gap at the nominal motion (``clearance_um``).
* Array axes: ``[disc j, crank i]`` for per-cam and per-bore errors.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
import math

import numpy as np

from rvmodel.io.validation import choice, integer, mapping, number, number_array

__all__ = ["ErrorSet", "ERROR_FIELDS", "ERROR_BOUNDS", "N_PROFILE_ORDERS", "error_bound"]

UM = 1e-6
N_CRANKS, N_DISCS, N_PINS, N_DISC_TEETH = 3, 2, 40, 39
N_PROFILE_ORDERS = N_DISC_TEETH // 2 + 1  # orders 0..19
# Body angle of tooth space 0 of each disc.  At theta_c = 0 the pin at angle 0 sits
# deepest in a tooth space of disc 1 (eccentric at 0) and the pin at 180 deg in one
# of disc 2 (eccentric at 180 deg); with 39 teeth these are half a pitch apart.
DISC_TOOTH_SPACE_OFFSET = (0.0, math.pi)

# name -> (kind, shape) ; kinds: 'polar' (magnitude, phase), 'clearance', 'deviation', 'profile'
ERROR_FIELDS: dict[str, tuple[str, tuple[int, ...]]] = {
    "sun_eccentricity": ("polar", ()),
    "sun_assembly": ("polar", ()),
    "planet_eccentricity": ("polar", (N_CRANKS,)),
    "cam_eccentricity": ("polar", (N_DISCS, N_CRANKS)),
    "disc_bore": ("polar", (N_DISCS, N_CRANKS)),
    "carrier_hole": ("polar", (N_CRANKS,)),
    "carrier_assembly": ("polar", ()),
    "crank_hole_clearance": ("clearance", (N_CRANKS,)),
    "carrier_clearance": ("clearance", ()),
    "cam_bore_clearance": ("clearance", (N_DISCS, N_CRANKS)),
    "sun_planet_backlash": ("clearance", (N_CRANKS,)),
    "pin_radial": ("deviation", (N_PINS,)),
    "pin_pitch": ("deviation", (N_PINS,)),
    "pin_radius": ("deviation", (N_PINS,)),
    "disc_profile_radial": ("profile", (N_DISCS, N_PROFILE_ORDERS)),
    "disc_pitch": ("profile", (N_DISCS, N_PROFILE_ORDERS)),
}


def _zeros(shape):
    return field(default_factory=lambda: np.zeros(shape))


@dataclass
class ErrorSet:
    """All error sources, SI units.  Every field defaults to zero (the ideal reducer).

    Polar errors have ``<name>`` (magnitude, m) and ``<name>_phase`` (rad);
    profile errors have ``<name>_cos`` and ``<name>_sin`` Fourier coefficients
    (m), shape (2 discs, 20 orders).

    >>> e = ErrorSet.from_dict({"carrier_clearance": {"clearance_um": 5}})
    >>> round(e.carrier_clearance * 1e6, 9)
    5.0
    """

    sun_eccentricity: float = 0.0
    sun_eccentricity_phase: float = 0.0
    sun_assembly: float = 0.0
    sun_assembly_phase: float = 0.0
    planet_eccentricity: np.ndarray = _zeros(N_CRANKS)
    planet_eccentricity_phase: np.ndarray = _zeros(N_CRANKS)
    cam_eccentricity: np.ndarray = _zeros((N_DISCS, N_CRANKS))
    cam_eccentricity_phase: np.ndarray = _zeros((N_DISCS, N_CRANKS))
    disc_bore: np.ndarray = _zeros((N_DISCS, N_CRANKS))
    disc_bore_phase: np.ndarray = _zeros((N_DISCS, N_CRANKS))
    carrier_hole: np.ndarray = _zeros(N_CRANKS)
    carrier_hole_phase: np.ndarray = _zeros(N_CRANKS)
    carrier_assembly: float = 0.0
    carrier_assembly_phase: float = 0.0
    crank_hole_clearance: np.ndarray = _zeros(N_CRANKS)
    carrier_clearance: float = 0.0
    cam_bore_clearance: np.ndarray = _zeros((N_DISCS, N_CRANKS))
    sun_planet_backlash: np.ndarray = _zeros(N_CRANKS)
    pin_radial: np.ndarray = _zeros(N_PINS)
    pin_pitch: np.ndarray = _zeros(N_PINS)
    pin_radius: np.ndarray = _zeros(N_PINS)
    disc_profile_radial_cos: np.ndarray = _zeros((N_DISCS, N_PROFILE_ORDERS))
    disc_profile_radial_sin: np.ndarray = _zeros((N_DISCS, N_PROFILE_ORDERS))
    disc_pitch_cos: np.ndarray = _zeros((N_DISCS, N_PROFILE_ORDERS))
    disc_pitch_sin: np.ndarray = _zeros((N_DISCS, N_PROFILE_ORDERS))

    def __post_init__(self):
        for f in fields(self):
            value = getattr(self, f.name)
            default = f.default_factory() if callable(f.default_factory) else None
            if isinstance(default, np.ndarray):
                array = np.array(value, dtype=float)
                if array.shape != default.shape:
                    raise ValueError(f"errors.{f.name}: expected shape {default.shape}, got {array.shape}")
                value = array
            else:
                value = float(value)
            if not np.all(np.isfinite(value)):
                raise ValueError(f"errors.{f.name}: expected finite numbers, got {value!r}")
            setattr(self, f.name, value)
        for name, (kind, _) in ERROR_FIELDS.items():
            if kind in ("polar", "clearance") and np.any(np.asarray(getattr(self, name)) < 0):
                what = "magnitude (the phase carries the direction)" if kind == "polar" else "clearance"
                raise ValueError(f"errors.{name}: a {what} must be >= 0, got {getattr(self, name)!r}")

    # -- construction from config ------------------------------------------------------
    @classmethod
    def from_dict(cls, values: dict | None, where: str = "errors", geometry=None) -> "ErrorSet":
        """Build from engineering units, every value checked (type, shape, sign).

        Accepted forms per error kind (scalars broadcast to the field's shape):

        * polar (eccentricities, hole/bore positions, assemblies):
          ``{magnitude_um: ..., phase_deg: ...}``
        * clearances: ``{clearance_um: ...}``
        * pin deviations: ``{deviation_um: [40 values] or scalar}``
        * disc profile / pitch: ``{harmonics: [{order, amplitude_um, phase_deg, disc}]}``
          meaning amplitude sin(order theta + phase) on disc 1, 2 or both (disc
          omitted), and/or ``{tooth_um: [[39 values], [39 values]]}``.

        ``where`` is the dotted path of the mapping in its config, for the messages.
        With ``geometry`` (an :class:`~rvmodel.reducer.geometry.RVGeometry`) every magnitude
        is also checked against the dimension of the reducer it would use up
        (:func:`error_bound`), e.g. a cam eccentricity error against the cam's own
        eccentricity.

        >>> from rvmodel.reducer.geometry import RVGeometry
        >>> ErrorSet.from_dict({"cam_eccentricity": {"magnitude_um": 2000}}, "config.errors", RVGeometry())
        Traceback (most recent call last):
        ...
        ValueError: config.errors.cam_eccentricity.magnitude_um: expected < 1500 um (the eccentricity of the cams, 1.5 mm: the cycloid teeth are twice as deep), got 2000
        """
        values = mapping(values, where, ERROR_FIELDS)
        kwargs: dict[str, object] = {}
        for name, spec in values.items():
            kind, shape = ERROR_FIELDS[name]
            if spec is None:
                continue
            here = f"{where}.{name}"
            bound = {}
            if geometry is not None:
                limit, why = error_bound(name, geometry)
                bound = {"below": limit / UM, "absolute": kind == "deviation", "unit": "um", "why": why}
            if kind == "profile":
                spec = mapping(spec, here, {"harmonics", "tooth_um"})
                cos, sin = _profile_coefficients(here, spec)
                if bound:
                    _check_profile(here, cos, sin, bound)
                kwargs[name + "_cos"], kwargs[name + "_sin"] = cos, sin
                continue
            key = {"polar": "magnitude_um", "clearance": "clearance_um", "deviation": "deviation_um"}[kind]
            spec = mapping(spec, here, {key, "phase_deg"} if kind == "polar" else {key})
            sign = {} if kind == "deviation" else {"at_least": 0.0}
            value = number_array(spec.get(key, 0.0), f"{here}.{key}", shape, **sign)
            if bound:
                number_array(value if np.ndim(spec.get(key, 0.0)) else float(value.flat[0]), f"{here}.{key}",
                             shape, **bound)
            kwargs[name] = value * UM
            if kind == "polar":
                kwargs[name + "_phase"] = np.radians(number_array(spec.get("phase_deg", 0.0), f"{here}.phase_deg",
                                                                  shape))
        for key, value in kwargs.items():
            if np.ndim(value) == 0:
                kwargs[key] = float(value)
        return cls(**kwargs)

    def to_dict(self) -> dict:
        """The error set in engineering units, in the form :meth:`from_dict` reads
        (profile errors as harmonics); zero errors are left out."""
        out: dict[str, dict] = {}
        for name, (kind, shape) in ERROR_FIELDS.items():
            if kind == "profile":
                harmonics = []
                for disc in range(N_DISCS):
                    for order in range(N_PROFILE_ORDERS):
                        a = getattr(self, name + "_cos")[disc, order]
                        b = getattr(self, name + "_sin")[disc, order]
                        if a != 0.0 or b != 0.0:
                            # a cos + b sin = A sin(n theta + p), A = hypot(a, b), p = atan2(a, b)
                            harmonics.append({"order": order, "amplitude_um": math.hypot(a, b) / UM,
                                              "phase_deg": math.degrees(math.atan2(a, b)), "disc": disc + 1})
                if harmonics:
                    out[name] = {"harmonics": harmonics}
                continue
            value = np.asarray(getattr(self, name))
            if not np.any(value != 0.0):
                continue
            key = {"polar": "magnitude_um", "clearance": "clearance_um", "deviation": "deviation_um"}[kind]
            entry = {key: (value / UM).tolist()}
            if kind == "polar":
                entry["phase_deg"] = np.degrees(getattr(self, name + "_phase")).tolist()
            out[name] = entry
        return out

    # -- operations ----------------------------------------------------------------------
    def scaled(self, factor: float) -> "ErrorSet":
        """Every magnitude, clearance and deviation multiplied by ``factor`` >= 0; phases kept."""
        if factor < 0:
            raise ValueError(f"scaled: factor must be >= 0, got {factor}")
        changes = {f.name: getattr(self, f.name) * factor for f in fields(self) if not f.name.endswith("_phase")}
        return replace(self, **changes)

    def swap_discs(self) -> "ErrorSet":
        """The same errors with the two discs' labels exchanged (for the relabelling check)."""
        changes = {}
        for f in fields(self):
            value = getattr(self, f.name)
            if isinstance(value, np.ndarray) and value.ndim == 2 and value.shape[0] == N_DISCS:
                changes[f.name] = value[::-1].copy()
        return replace(self, **changes)

    def is_zero(self) -> bool:
        return all(not np.any(np.asarray(getattr(self, f.name)) != 0.0)
                   for f in fields(self) if not f.name.endswith("_phase"))


#: The dimension of the reducer that bounds each error source's magnitude: a deviation
#: that large would take the parts out of mesh or out of their seats.  First-stage
#: errors are bounded by the gears' module (one module of runout takes a tooth out of
#: mesh), the pin radius error by the pin radius, every other error of the cycloid
#: stage by the cams' eccentricity (the cycloid teeth are 2 e deep).  An error type
#: added to ERROR_FIELDS needs its entry here.
ERROR_BOUNDS: dict[str, str] = {
    "sun_eccentricity": "module", "sun_assembly": "module", "planet_eccentricity": "module",
    "sun_planet_backlash": "module", "pin_radius": "pin_radius",
    **{name: "eccentricity" for name in ("cam_eccentricity", "disc_bore", "carrier_hole", "carrier_assembly",
                                         "crank_hole_clearance", "carrier_clearance", "cam_bore_clearance",
                                         "pin_radial", "pin_pitch", "disc_profile_radial", "disc_pitch")},
}

_BOUND_REASONS = {
    "module": "the gears' module, {mm:g} mm: a larger runout takes the teeth out of mesh",
    "pin_radius": "the pin radius, {mm:g} mm",
    "eccentricity": "the eccentricity of the cams, {mm:g} mm: the cycloid teeth are twice as deep",
}


def error_bound(name: str, geometry) -> tuple[float, str]:
    """The bound (m) of error source ``name``'s magnitude in ``geometry``, and its reason.

    >>> from rvmodel.reducer.geometry import RVGeometry
    >>> error_bound("pin_radius", RVGeometry())
    (0.003, 'the pin radius, 3 mm')
    """
    dimension = ERROR_BOUNDS[name]
    value = {"module": geometry.module, "pin_radius": geometry.pin_radius,
             "eccentricity": geometry.eccentricity}[dimension]
    return value, _BOUND_REASONS[dimension].format(mm=value * 1e3)


def _check_profile(where: str, cos: np.ndarray, sin: np.ndarray, bound: dict) -> None:
    """The profile series, evaluated finely over each disc, against its bound (um)."""
    theta = np.linspace(0.0, 2 * np.pi, 16 * N_DISC_TEETH, endpoint=False)
    n = np.arange(N_PROFILE_ORDERS)[:, None]
    basis_cos, basis_sin = np.cos(n * theta), np.sin(n * theta)
    for j in range(N_DISCS):
        profile = np.abs(cos[j] @ basis_cos + sin[j] @ basis_sin) / UM
        k = int(np.argmax(profile))
        if not profile[k] < bound["below"]:
            raise ValueError(f"{where}: the deviation reaches {profile[k]:.6g} um on disc {j + 1} at "
                             f"{np.degrees(theta[k]):.4g} deg; expected < {bound['below']:g} um ({bound['why']})")


def tooth_values_to_fourier(tooth_values: np.ndarray, offset: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """Coefficients (cos, sin) of the trigonometric interpolant through per-tooth values.

    ``tooth_values[m]`` is placed at theta_m = offset + 2 pi m / z_c; z_c odd, so the
    interpolant of orders 0..(z_c - 1)/2 is unique.
    """
    values = np.asarray(tooth_values, dtype=float)
    z = values.size
    spectrum = np.fft.rfft(values) / z
    cos = 2 * spectrum.real
    sin = -2 * spectrum.imag
    cos[0] = spectrum[0].real
    sin[0] = 0.0
    # the series is in (theta - offset): rotate it into theta
    n = np.arange(cos.size)
    c, s = np.cos(n * offset), np.sin(n * offset)
    return cos * c - sin * s, cos * s + sin * c


def _profile_coefficients(name: str, spec: dict) -> tuple[np.ndarray, np.ndarray]:
    cos = np.zeros((N_DISCS, N_PROFILE_ORDERS))
    sin = np.zeros((N_DISCS, N_PROFILE_ORDERS))
    harmonics = spec.get("harmonics") or []
    if not isinstance(harmonics, list):
        raise ValueError(f"{name}.harmonics: expected a list of {{order, amplitude_um, phase_deg, disc}}, "
                         f"got {harmonics!r}")
    for index, harmonic in enumerate(harmonics):
        where = f"{name}.harmonics[{index}]"
        harmonic = mapping(harmonic, where, {"order", "amplitude_um", "phase_deg", "disc"}, {"order"})
        order = integer(harmonic["order"], f"{where}.order", at_least=0, at_most=N_PROFILE_ORDERS - 1,
                        why=f"the orders a {N_DISC_TEETH}-tooth profile has")
        amplitude = number(harmonic.get("amplitude_um", 0.0), f"{where}.amplitude_um") * UM
        phase = math.radians(number(harmonic.get("phase_deg", 0.0), f"{where}.phase_deg"))
        disc = harmonic.get("disc")
        if disc is not None:
            disc = choice(disc, f"{where}.disc", (1, 2))
        discs = range(N_DISCS) if disc is None else [disc - 1]
        for j in discs:
            # A sin(n theta + p) = A sin p cos(n theta) + A cos p sin(n theta)
            cos[j, order] += amplitude * math.sin(phase)
            if order > 0:  # order 0 is the constant offset A sin(p)
                sin[j, order] += amplitude * math.cos(phase)
    if "tooth_um" in spec and spec["tooth_um"] is not None:
        teeth = number_array(spec["tooth_um"], f"{name}.tooth_um", (N_DISCS, N_DISC_TEETH)) * UM
        for j in range(N_DISCS):
            c, s = tooth_values_to_fourier(teeth[j], offset=DISC_TOOTH_SPACE_OFFSET[j])
            cos[j] += c
            sin[j] += s
    return cos, sin
