"""Geometry of the RV reducer and the quantities derived from it.

The reference machine is the RV-80E (ratio 81): a planetary first stage (sun,
three planets fixed on three crank shafts) and a cycloid-pin second stage (two
cycloid discs driven by the cranks' eccentric cams, meshing with pins in the
housing).  Lengths are stored in metres and angles in radians; the
constructor :meth:`RVGeometry.from_engineering` takes the catalogue's
millimetres and degrees.

Everything that follows from the machine's table (docs/model.md, "The machine (RV-80E)") is computed
here, never typed in: the operating pressure angle of the shifted first-stage
gears, the operating centre distance (which is the radius of the circle of
crank axes), the base radii and the overall ratio.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property
import math

import numpy as np

__all__ = ["RVGeometry", "involute", "inverse_involute"]


def involute(alpha: float) -> float:
    """The involute function inv(alpha) = tan(alpha) - alpha."""
    return math.tan(alpha) - alpha


def inverse_involute(value: float) -> float:
    """The pressure angle whose involute function equals ``value`` (radians)."""
    if value <= 0.0:
        raise ValueError(f"inverse_involute: expected a positive value, got {value!r}")
    from scipy.optimize import brentq  # here: scipy.optimize costs most of a second at import
    return brentq(lambda a: involute(a) - value, 1e-9, 1.5, xtol=1e-15, rtol=1e-15)


@dataclass(frozen=True)
class RVGeometry:
    """Dimensions of an RV reducer (SI units: metres, radians).

    Defaults are those of the RV-80E.  ``planet_angles`` (phi_i) and
    ``disc_phases`` (psi_j) place the three cranks on the carrier and the two
    eccentrics on each crank.

    The disc profile may be modified (default: unmodified, as in the source):
    ``equidistant_modification`` is the generating pin radius less the pin radius
    (positive: thinner teeth, backlash), ``radial_shift_modification`` the
    generating pin-circle radius less the pin-circle radius (negative: backlash).
    To first order in the modifications the initial clearance along the contact
    normal of pin k is c_k = equidistant - radial_shift (e_r(phi_k) . n_k); the
    textbook formula of the modified-profile backlash is this less the rigid disc
    rotation that closes the first contact, which the model solves for itself.
    """

    module: float = 1.75e-3
    sun_teeth: int = 16
    planet_teeth: int = 32
    sun_face_width: float = 7e-3
    pressure_angle: float = math.radians(20.0)
    sun_profile_shift: float = 0.519
    planet_profile_shift: float = -0.555
    planet_angles: tuple[float, ...] = (0.0, 2 * math.pi / 3, 4 * math.pi / 3)
    disc_teeth: int = 39
    disc_face_width: float = 12e-3
    disc_phases: tuple[float, ...] = (0.0, math.pi)
    pin_count: int = 40
    pin_circle_radius: float = 76.5e-3
    pin_radius: float = 3e-3
    pin_face_width: float = 24e-3
    eccentricity: float = 1.5e-3
    equidistant_modification: float = 0.0
    radial_shift_modification: float = 0.0

    def __post_init__(self):
        for name in ("module", "sun_face_width", "disc_face_width", "pin_circle_radius",
                     "pin_radius", "pin_face_width", "eccentricity", "pressure_angle"):
            if not getattr(self, name) > 0:
                raise ValueError(f"geometry.{name}: expected a positive value, got {getattr(self, name)!r}")
        if self.disc_teeth != self.pin_count - 1:
            raise ValueError(
                f"geometry.disc_teeth: a cycloid disc has one tooth fewer than the pin gear has pins "
                f"(expected {self.pin_count - 1}, got {self.disc_teeth})")
        if len(self.planet_angles) != 3:
            raise ValueError("geometry.planet_angles: expected three crank positions")
        if len(self.disc_phases) != 2:
            raise ValueError("geometry.disc_phases: expected two disc phases")
        if self.eccentricity * self.pin_count >= self.pin_circle_radius:
            raise ValueError("geometry.eccentricity: the pitch point R_e z_b must lie inside the pin circle")

    @classmethod
    def from_engineering(cls, **values) -> "RVGeometry":
        """Build from catalogue units: lengths in mm (``*_mm``), angles in deg (``*_deg``).

        >>> RVGeometry.from_engineering(eccentricity_mm=1.5).eccentricity
        0.0015
        """
        converted = {}
        for key, value in values.items():
            if key.endswith("_um"):
                converted[key[:-3]] = value * 1e-6
            elif key.endswith("_mm"):
                converted[key[:-3]] = value * 1e-3
            elif key.endswith("_deg"):
                name = key[:-4]
                converted[name] = (tuple(math.radians(v) for v in value)
                                   if isinstance(value, (list, tuple)) else math.radians(value))
            else:
                converted[key] = value
        unknown = set(converted) - set(cls.__dataclass_fields__)
        if unknown:
            raise ValueError(f"geometry: unknown field(s) {sorted(unknown)}; "
                             f"expected some of {sorted(cls.__dataclass_fields__)}")
        return cls(**converted)

    @classmethod
    def from_config(cls, values: dict | None, where: str = "geometry") -> "RVGeometry":
        """Build from a config mapping in catalogue units, every value checked.

        Lengths take ``_mm`` (the modifications also ``_um``), angles ``_deg``
        (``planet_angles_deg`` three values, ``disc_phases_deg`` two); tooth counts
        and profile shifts are plain numbers.  The element list of the model is
        built for 40 pins and a 39-tooth disc, so those two counts are fixed.

        >>> RVGeometry.from_config({"eccentricity_mm": 1.5}).eccentricity
        0.0015
        >>> RVGeometry.from_config({"pin_radius_mm": 7})
        Traceback (most recent call last):
        ...
        ValueError: geometry.pin_radius_mm: expected < 6.00212 mm (half the pin spacing, or neighbouring pins overlap), got 7
        """
        from rvmodel.io.validation import integer, mapping, number, number_array

        lengths = ("module", "sun_face_width", "disc_face_width", "pin_circle_radius", "pin_radius",
                   "pin_face_width", "eccentricity")
        modifications = ("equidistant_modification", "radial_shift_modification")
        allowed = ({f"{n}_mm" for n in lengths + modifications} | {f"{n}_um" for n in modifications}
                   | {"pressure_angle_deg", "planet_angles_deg", "disc_phases_deg", "sun_teeth", "planet_teeth",
                      "disc_teeth", "pin_count", "sun_profile_shift", "planet_profile_shift"})
        values = mapping(values, where, allowed)
        si: dict[str, object] = {}
        for name in lengths:
            if f"{name}_mm" in values:
                si[name] = number(values[f"{name}_mm"], f"{where}.{name}_mm", above=0.0, at_most=1000.0, unit="mm",
                                  why="a reducer this model describes is well under a metre across") * 1e-3
        for name in ("sun_teeth", "planet_teeth"):
            if name in values:
                si[name] = integer(values[name], f"{where}.{name}", at_least=6, at_most=200,
                                   why="a gear of the first stage")
        for name, fixed in (("pin_count", 40), ("disc_teeth", 39)):
            if name in values:
                si[name] = integer(values[name], f"{where}.{name}", at_least=fixed, at_most=fixed,
                                   why="the model's element list is built for 40 pins and a 39-tooth disc")
        for name in ("sun_profile_shift", "planet_profile_shift"):
            if name in values:
                si[name] = number(values[name], f"{where}.{name}", at_least=-1.0, at_most=1.0,
                                  why="a profile shift coefficient, in modules")
        if "pressure_angle_deg" in values:
            si["pressure_angle"] = math.radians(number(values["pressure_angle_deg"], f"{where}.pressure_angle_deg",
                                                       above=0.0, below=45.0, unit="deg"))
        for name, count in (("planet_angles", 3), ("disc_phases", 2)):
            if f"{name}_deg" in values:
                si[name] = tuple(np.radians(number_array(values[f"{name}_deg"], f"{where}.{name}_deg",
                                                         (count,))).tolist())
        base = cls._checked(si, where)
        for name, limit, why in (("equidistant_modification", base.pin_radius, "the pin radius"),
                                 ("radial_shift_modification", base.eccentricity, "the eccentricity")):
            given = [key for key in (f"{name}_mm", f"{name}_um") if key in values]
            if len(given) > 1:
                raise ValueError(f"{where}.{given[1]}: {name} is already given as {given[0]}")
            for key in given:
                scale = 1e-3 if key.endswith("_mm") else 1e-6
                bound = limit / scale
                si[name] = scale * number(values[key], f"{where}.{key}", above=-bound, below=bound,
                                          unit=key[-2:], why=f"{why}, {limit * 1e3:g} mm")
        spacing = base.pin_circle_radius * math.sin(math.pi / base.pin_count)
        if not base.pin_radius < spacing:
            key = "pin_radius_mm" if "pin_radius_mm" in values else "pin_circle_radius_mm"
            raise ValueError(f"{where}.{key}: expected < {spacing * 1e3:g} mm (half the pin spacing, or "
                             f"neighbouring pins overlap), got {values[key]!r}")
        geometry = cls._checked(si, where)
        # the crank bores must lie inside the disc, within its tooth roots
        root = geometry.pin_circle_radius - geometry.pin_radius - 2 * geometry.eccentricity
        if not geometry.crank_axis_radius < root:
            raise ValueError(f"{where}: the crank axes (radius {geometry.crank_axis_radius * 1e3:g} mm, from "
                             f"module_mm and the tooth counts) must lie inside the disc's root circle "
                             f"({root * 1e3:g} mm)")
        return geometry

    @classmethod
    def _checked(cls, si: dict, where: str) -> "RVGeometry":
        try:
            return cls(**si)
        except ValueError as error:  # the constructor's checks, which involve several fields
            raise ValueError(str(error).replace("geometry.", f"{where}.", 1)) from None

    # -- first stage -----------------------------------------------------------------
    @cached_property
    def operating_pressure_angle(self) -> float:
        """alpha' from inv(alpha') = inv(alpha) + 2 tan(alpha) (x_s + x_p) / (z_s + z_p)."""
        shift_sum = self.sun_profile_shift + self.planet_profile_shift
        inv = involute(self.pressure_angle) + 2 * math.tan(self.pressure_angle) * shift_sum / (
            self.sun_teeth + self.planet_teeth)
        return inverse_involute(inv)

    @cached_property
    def crank_axis_radius(self) -> float:
        """R_dc: the operating centre distance of the sun-planet pair."""
        reference = self.module * (self.sun_teeth + self.planet_teeth) / 2
        return reference * math.cos(self.pressure_angle) / math.cos(self.operating_pressure_angle)

    @cached_property
    def sun_base_radius(self) -> float:
        return self.module * self.sun_teeth / 2 * math.cos(self.pressure_angle)

    @cached_property
    def planet_base_radius(self) -> float:
        return self.module * self.planet_teeth / 2 * math.cos(self.pressure_angle)

    # -- kinematics ------------------------------------------------------------------
    @cached_property
    def ratio(self) -> float:
        """i = 1 + (z_p / z_s) z_b: input (sun) turns per output (carrier) turn."""
        return 1 + self.planet_teeth / self.sun_teeth * self.pin_count

    @cached_property
    def crank_ratio(self) -> float:
        """Crank rotation relative to the carrier per carrier turn: -(z_s/z_p)(i - 1) = -z_b."""
        return -self.sun_teeth / self.planet_teeth * (self.ratio - 1)

    @cached_property
    def eccentric_ratio(self) -> float:
        """Turns of the eccentric direction chi (fixed frame) per carrier turn: 1 + crank_ratio = -z_c."""
        return 1 + self.crank_ratio

    @cached_property
    def pin_angles(self) -> np.ndarray:
        """phi_k = 2 pi (k - 1) / z_b, pin centres on the pin circle."""
        return 2 * np.pi * np.arange(self.pin_count) / self.pin_count

    def summary(self) -> dict[str, float]:
        """Derived quantities in engineering units, for reports and docs."""
        return {
            "operating_pressure_angle_deg": math.degrees(self.operating_pressure_angle),
            "crank_axis_radius_mm": self.crank_axis_radius * 1e3,
            "sun_base_radius_mm": self.sun_base_radius * 1e3,
            "planet_base_radius_mm": self.planet_base_radius * 1e3,
            "ratio": self.ratio,
        }
