"""Parameters of the reducer model: contact laws, body inertias, damping,
regularisation, and the operating point.

Kept apart from the geometry (:mod:`rvmodel.reducer.geometry`) and from the element
list (:mod:`rvmodel.reducer.elements`): a parameter set is plain data, and every field
can be overridden from config (:meth:`ReducerParameters.from_dict`).

Units: SI inside.  The source study's stiffness table is given in the source's
units (N/mm, and the Palmgren constant C of k = C P^0.1 with k in N/mm, P in
N); :class:`ContactStiffness` stores those numbers as written and converts
them once, in :meth:`ContactStiffness.si`.
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace, asdict
import math

from rvmodel.reducer.geometry import RVGeometry
from rvmodel.io.validation import choice, mapping, number

__all__ = [
    "ContactStiffness", "BodyInertia", "MassEstimateAssumptions", "estimate_inertia",
    "ReducerParameters", "OperatingPoint", "STEEL_DENSITY", "PALMGREN_READINGS", "OutsideCompliance",
    "COMPLIANCE_SETS",
]

STEEL_DENSITY = 7850.0  # kg/m^3

#: Readings of the source's Palmgren stiffness k = C P^0.1, as the factor they put on C in
#: P = (C delta)^(10/9): the secant (P = k delta, the default) or the slope (dP/ddelta = k).
PALMGREN_READINGS = {"secant": 1.0, "slope": 0.9}

#: Bounds of the operating point a config may ask for: the RV-80E's momentary maximum
#: torque (5 x the rated 784 N m) and an output speed whose input speed (81 x) is far
#: beyond the catalogue's.
MOMENTARY_MAX_TORQUE_N_M = 3920.0
MAX_OUTPUT_SPEED_RPM = 100.0


@dataclass(frozen=True)
class ContactStiffness:
    """Stiffness laws of the elements, in the source's units.

    ``*_n_per_mm`` are linear stiffnesses; ``*_palmgren`` are the constants C of
    the Palmgren secant law k = C P^0.1 (k in N/mm, P in N), i.e.
    P = (C delta)^(10/9) with delta in mm.
    """

    sun_support_n_per_mm: float = 1.23e5
    sun_planet_mesh_n_per_mm: float = 1.58e5
    crank_bearing_palmgren: float = 2.27e5
    cam_bearing_palmgren: float = 1.93e5
    pin_contact_palmgren: float = 1.93e5
    carrier_bearing_palmgren: float = 2.15e5

    def __post_init__(self):
        for f in fields(self):
            if not getattr(self, f.name) > 0:
                raise ValueError(f"stiffness.{f.name}: expected a positive number, got {getattr(self, f.name)!r}")

    def si(self, reading: str = "secant") -> dict[str, float]:
        """Linear stiffnesses in N/m; Palmgren constants in N^0.9/m, so that
        P[N] = (C_si delta[m])^(10/9).

        ``reading`` is how the source's k = C P^0.1 is read (:data:`PALMGREN_READINGS`):
        ``secant``, P = k delta, gives P = (C delta)^(10/9); ``slope``, dP/ddelta = k,
        integrates to P^0.9 / 0.9 = C delta, i.e. the same closed form with 0.9 C.

        >>> ContactStiffness().si("slope")["pin_contact"] / ContactStiffness().si()["pin_contact"]
        0.9
        """
        if reading not in PALMGREN_READINGS:
            raise ValueError(f"parameters.palmgren_reading: expected one of {list(PALMGREN_READINGS)}, "
                             f"got {reading!r}")
        palmgren = PALMGREN_READINGS[reading] * 1e3
        return {
            "sun_support": self.sun_support_n_per_mm * 1e3,
            "sun_planet_mesh": self.sun_planet_mesh_n_per_mm * 1e3,
            "crank_bearing": self.crank_bearing_palmgren * palmgren,
            "cam_bearing": self.cam_bearing_palmgren * palmgren,
            "pin_contact": self.pin_contact_palmgren * palmgren,
            "carrier_bearing": self.carrier_bearing_palmgren * palmgren,
        }


@dataclass(frozen=True)
class BodyInertia:
    """Masses (kg) and polar moments of inertia (kg m^2) of the moving bodies.

    Each body is taken balanced about its reference point (sun and crank axes,
    disc centre, carrier centre), so the mass matrix is diagonal.  The sun's
    rotation is prescribed, so it needs no moment of inertia.
    """

    sun_mass: float
    crank_mass: float
    crank_inertia: float
    disc_mass: float
    disc_inertia: float
    carrier_mass: float
    carrier_inertia: float

    def __post_init__(self):
        for f in fields(self):
            if not getattr(self, f.name) > 0:
                raise ValueError(f"inertia.{f.name}: expected a positive number, got {getattr(self, f.name)!r}")

    @classmethod
    def spec_reference(cls) -> "BodyInertia":
        """An independent estimate of the bodies' masses and inertias, for comparison runs."""
        return cls(sun_mass=0.073, crank_mass=0.297, crank_inertia=5.6e-5, disc_mass=1.10,
                   disc_inertia=3.6e-3, carrier_mass=3.53, carrier_inertia=9.4e-3)


@dataclass(frozen=True)
class MassEstimateAssumptions:
    """Dimensions the source does not give, assumed for the mass estimate (metres).

    They describe plausible RV-80E parts: a sun gear blank with an integral input
    shaft; a crank shaft carrying the planet blank, two cams and two journals; a
    disc with three crank bores, three pillar holes and a centre hole; a carrier
    of two end plates joined by three pillars.
    """

    sun_shaft_radius: float = 6e-3
    sun_shaft_length: float = 60e-3
    cam_radius: float = 11e-3
    crank_journal_radius: float = 8e-3
    crank_journal_length: float = 23e-3          # each of two
    disc_crank_bore_radius: float = 14e-3        # cam + needle rollers
    disc_pillar_hole_radius: float = 13e-3
    disc_centre_hole_radius: float = 22e-3
    carrier_plate_outer_radius: float = 62e-3
    carrier_plate_inner_radius: float = 25e-3
    carrier_plate_thickness: float = 22e-3       # each of two
    carrier_crank_hole_radius: float = 12e-3
    carrier_pillar_radius: float = 12e-3
    carrier_pillar_length: float = 26e-3
    density: float = STEEL_DENSITY


def _solid_cylinder(radius: float, length: float, density: float) -> tuple[float, float]:
    mass = density * math.pi * radius**2 * length
    return mass, 0.5 * mass * radius**2


def _offset(mass_inertia: tuple[float, float], distance: float) -> tuple[float, float]:
    """Parallel-axis theorem: the same body moved ``distance`` off the axis."""
    mass, inertia = mass_inertia
    return mass, inertia + mass * distance**2


def estimate_inertia(geometry: RVGeometry, assumptions: MassEstimateAssumptions | None = None) -> BodyInertia:
    """Estimate masses and inertias of the bodies from the geometry (steel).

    Gears are taken as solid blanks on their reference circles, discs as blanks
    on the mean profile radius (pin circle radius less pin radius), holes as
    removed cylinders placed by the parallel-axis theorem.

    >>> est = estimate_inertia(RVGeometry())
    >>> 1.0 < est.disc_mass < 1.2
    True
    """
    a = assumptions or MassEstimateAssumptions()
    g = geometry
    rho = a.density
    r_dc = g.crank_axis_radius

    sun = [_solid_cylinder(g.module * g.sun_teeth / 2, g.sun_face_width, rho),
           _solid_cylinder(a.sun_shaft_radius, a.sun_shaft_length, rho)]

    # The two cams sit R_e off the crank axis, 180 deg apart: balanced, each adds m e^2.
    cam = _offset(_solid_cylinder(a.cam_radius, g.disc_face_width, rho), g.eccentricity)
    journal = _solid_cylinder(a.crank_journal_radius, a.crank_journal_length, rho)
    crank = [_solid_cylinder(g.module * g.planet_teeth / 2, g.sun_face_width, rho), cam, cam, journal, journal]

    disc_blank = _solid_cylinder(g.pin_circle_radius - g.pin_radius, g.disc_face_width, rho)
    disc_holes = ([_offset(_solid_cylinder(a.disc_crank_bore_radius, g.disc_face_width, rho), r_dc)] * 3
                  + [_offset(_solid_cylinder(a.disc_pillar_hole_radius, g.disc_face_width, rho), r_dc)] * 3
                  + [_solid_cylinder(a.disc_centre_hole_radius, g.disc_face_width, rho)])

    plate_thickness = 2 * a.carrier_plate_thickness
    carrier_parts = [_solid_cylinder(a.carrier_plate_outer_radius, plate_thickness, rho)]
    carrier_holes = ([_solid_cylinder(a.carrier_plate_inner_radius, plate_thickness, rho)]
                     + [_offset(_solid_cylinder(a.carrier_crank_hole_radius, plate_thickness, rho), r_dc)] * 3)
    carrier_parts += [_offset(_solid_cylinder(a.carrier_pillar_radius, a.carrier_pillar_length, rho), r_dc)] * 3

    def total(parts, holes=()):
        mass = sum(p[0] for p in parts) - sum(h[0] for h in holes)
        inertia = sum(p[1] for p in parts) - sum(h[1] for h in holes)
        return mass, inertia

    sun_m, _ = total(sun)
    crank_m, crank_j = total(crank)
    disc_m, disc_j = total([disc_blank], disc_holes)
    carrier_m, carrier_j = total(carrier_parts, carrier_holes)
    return BodyInertia(sun_mass=sun_m, crank_mass=crank_m, crank_inertia=crank_j, disc_mass=disc_m,
                       disc_inertia=disc_j, carrier_mass=carrier_m, carrier_inertia=carrier_j)


@dataclass(frozen=True)
class OutsideCompliance:
    """Compliance outside the contacts (:mod:`rvmodel.reducer.compliance`): a parameter set of its
    own beside the source study's contact-only stiffnesses.

    crank_bending_n_per_mm
        the crank shaft's bending stiffness at each cam, for both cams loaded alike
        (:func:`rvmodel.reducer.compliance.crank_bending_stiffness`), in series with the cam bearing.
    carrier_torsion_n_m_per_arcmin
        the carrier's torsional stiffness between the crank holes and the output flange
        (:func:`rvmodel.reducer.compliance.carrier_torsional_stiffness`), in series at the output.
    """

    crank_bending_n_per_mm: float
    carrier_torsion_n_m_per_arcmin: float

    def __post_init__(self):
        for f in fields(self):
            if not getattr(self, f.name) > 0:
                raise ValueError(f"parameters.compliance.{f.name}: expected a positive number, "
                                 f"got {getattr(self, f.name)!r}")

    @classmethod
    def rv80e_estimate(cls) -> "OutsideCompliance":
        """The beam-formula estimate from the RV-80E dimensions of
        :class:`rvmodel.reducer.compliance.ComplianceDimensions` (nothing calibrated)."""
        from rvmodel.reducer.compliance import ARCMIN_PER_RAD, carrier_torsional_stiffness, crank_bending_stiffness
        return cls(crank_bending_n_per_mm=crank_bending_stiffness() * 1e-3,
                   carrier_torsion_n_m_per_arcmin=carrier_torsional_stiffness() / ARCMIN_PER_RAD)

    @property
    def crank_bending_si(self) -> float:
        """N/m."""
        return self.crank_bending_n_per_mm * 1e3

    @property
    def carrier_torsion_compliance_si(self) -> float:
        """rad per N m."""
        from rvmodel.reducer.compliance import ARCMIN_PER_RAD
        return 1.0 / (self.carrier_torsion_n_m_per_arcmin * ARCMIN_PER_RAD)


#: The named compliance sets of ``parameters: {compliance: NAME}``: the source study's
#: rigid parts (None, the default) and the RV-80E beam estimate.
COMPLIANCE_SETS = {"contact_only": None, "rv80e_estimate": OutsideCompliance.rv80e_estimate}


@dataclass(frozen=True)
class ReducerParameters:
    """Everything about the machine that is not an error or an operating condition.

    damping_ratio
        zeta of every element's contact damper, c = 2 zeta sqrt(k_t m_eq).
    compliance
        compliance outside the contacts (:class:`OutsideCompliance`), or None: every
        part between the contacts rigid, as in the source study (the default).
    damping_ramp_depth
        penetration (m) over which the damper is ramped in (smoothstep), so
        that damping does not jump at first contact, where the Palmgren tangent
        is zero.
    regularisation_translation, regularisation_rotation
        springs from every translational (N/m) and rotational (N m/rad) DOF to
        ground.  They only keep the Newton matrix regular where every contact
        is at zero penetration; they are orders of magnitude below the contact
        stiffnesses and their effect on TE is checked in the tests.
    clearance_shape
        the dead zone of every bearing with a clearance: ``circular`` (default,
        the physics) or ``per_axis`` (+-delta on each fixed axis, the source's
        literal form).
    palmgren_reading
        how the source's k = C P^0.1 is read: ``secant`` (default) or ``slope``
        (:meth:`ContactStiffness.si`).
    """

    geometry: RVGeometry = field(default_factory=RVGeometry)
    stiffness: ContactStiffness = field(default_factory=ContactStiffness)
    inertia: BodyInertia | None = None
    compliance: OutsideCompliance | None = None
    damping_ratio: float = 0.05
    damping_ramp_depth: float = 0.1e-6
    regularisation_translation: float = 0.1
    regularisation_rotation: float = 1e-4
    clearance_shape: str = "circular"
    palmgren_reading: str = "secant"

    def __post_init__(self):
        from rvmodel.reducer.elements import CLEARANCE_SHAPES
        if self.clearance_shape not in CLEARANCE_SHAPES:
            raise ValueError(f"parameters.clearance_shape: expected one of {list(CLEARANCE_SHAPES)}, "
                             f"got {self.clearance_shape!r}")
        if self.palmgren_reading not in PALMGREN_READINGS:
            raise ValueError(f"parameters.palmgren_reading: expected one of {list(PALMGREN_READINGS)}, "
                             f"got {self.palmgren_reading!r}")
        if self.inertia is None:
            object.__setattr__(self, "inertia", estimate_inertia(self.geometry))
        if not self.damping_ratio >= 0:
            raise ValueError(f"parameters.damping_ratio: expected >= 0, got {self.damping_ratio!r}")
        for name in ("damping_ramp_depth", "regularisation_translation", "regularisation_rotation"):
            if not getattr(self, name) > 0:
                raise ValueError(f"parameters.{name}: expected a positive number, got {getattr(self, name)!r}")

    @classmethod
    def rv80e(cls) -> "ReducerParameters":
        """The reference machine with masses estimated from its geometry."""
        return cls()

    @classmethod
    def from_dict(cls, values: dict | None, where: str = "parameters") -> "ReducerParameters":
        """Build from a config mapping with optional sections ``geometry`` (mm, deg;
        :meth:`RVGeometry.from_config`), ``stiffness`` (source units), ``inertia``
        (kg, kg m^2, or the string ``spec_reference``), ``compliance`` (a set's name,
        ``contact_only`` or ``rv80e_estimate``, or a mapping of :class:`OutsideCompliance`'s
        fields, each defaulting to the estimate) and the scalar fields, every
        value checked; ``where`` is the mapping's dotted path, for the messages.

        >>> ReducerParameters.from_dict({"damping_ratio": 0.02}).damping_ratio
        0.02
        >>> ReducerParameters.from_dict({"damping_ratio": True})
        Traceback (most recent call last):
        ...
        ValueError: parameters.damping_ratio: expected a number, got True
        """
        values = mapping(values, where, {f.name for f in fields(cls)})
        geometry = RVGeometry.from_config(values.get("geometry"), f"{where}.geometry")
        stiffness_values = mapping(values.get("stiffness"), f"{where}.stiffness",
                                   {f.name for f in fields(ContactStiffness)})
        stiffness = ContactStiffness(**{
            name: number(value, f"{where}.stiffness.{name}", above=0.0, below=1e9,
                         why="over a thousand times the source's stiffest element")
            for name, value in stiffness_values.items()})
        inertia_values = values.get("inertia")
        if inertia_values is None:
            inertia = estimate_inertia(geometry)
        elif inertia_values == "spec_reference":
            inertia = BodyInertia.spec_reference()
        elif isinstance(inertia_values, dict):
            inertia_values = mapping(inertia_values, f"{where}.inertia", {f.name for f in fields(BodyInertia)})
            inertia = replace(estimate_inertia(geometry), **{
                name: number(value, f"{where}.inertia.{name}", above=0.0, at_most=100.0,
                             why="kg or kg m^2; the whole RV-80E weighs about 20 kg")
                for name, value in inertia_values.items()})
        else:
            raise ValueError(f"{where}.inertia: expected a mapping of masses and inertias or 'spec_reference', "
                             f"got {inertia_values!r}")
        scalars = {}
        if "damping_ratio" in values:
            scalars["damping_ratio"] = number(values["damping_ratio"], f"{where}.damping_ratio", at_least=0.0,
                                              at_most=1.0, why="critical damping")
        if "damping_ramp_depth" in values:
            scalars["damping_ramp_depth"] = number(
                values["damping_ramp_depth"], f"{where}.damping_ramp_depth", above=0.0, at_most=1e-5, unit="m",
                why="10 um, more than any contact's deflection at the rated load")
        # the regularisation springs must stay orders of magnitude below the contacts
        linear = stiffness.sun_support_n_per_mm * 1e3
        for name, bound, unit in (("regularisation_translation", 1e-3 * linear, "N/m"),
                                  ("regularisation_rotation", 1e-3 * linear * geometry.pin_circle_radius ** 2,
                                   "N m/rad")):
            if name in values:
                scalars[name] = number(values[name], f"{where}.{name}", above=0.0, below=bound, unit=unit,
                                       why="1e-3 of the sun support's stiffness, at the pin circle for a rotation")
        from rvmodel.reducer.elements import CLEARANCE_SHAPES
        for name, allowed in (("clearance_shape", CLEARANCE_SHAPES), ("palmgren_reading", PALMGREN_READINGS)):
            if name in values:
                scalars[name] = choice(values[name], f"{where}.{name}", allowed)
        compliance = _compliance(values.get("compliance"), f"{where}.compliance")
        return cls(geometry=geometry, stiffness=stiffness, inertia=inertia, compliance=compliance, **scalars)

    def to_dict(self) -> dict:
        return asdict(self)


def _compliance(value, where: str) -> OutsideCompliance | None:
    """The ``compliance`` entry: None, a set's name (:data:`COMPLIANCE_SETS`) or a mapping of
    :class:`OutsideCompliance`'s fields over the estimate."""
    if value is None:
        return None
    if isinstance(value, str):
        make = COMPLIANCE_SETS[choice(value, where, sorted(COMPLIANCE_SETS))]
        return None if make is None else make()
    if isinstance(value, dict):
        value = mapping(value, where, {f.name for f in fields(OutsideCompliance)})
        return replace(OutsideCompliance.rv80e_estimate(), **{
            name: number(v, f"{where}.{name}", above=0.0) for name, v in value.items()})
    raise ValueError(f"{where}: expected a set's name ({', '.join(sorted(COMPLIANCE_SETS))}) or a mapping of "
                     f"crank_bending_n_per_mm, carrier_torsion_n_m_per_arcmin, got {value!r}")


@dataclass(frozen=True)
class OperatingPoint:
    """Load and speed.

    load_torque
        T_L (N m) on the carrier, clockwise: it resists a counter-clockwise motion and
        loads the sun-planet meshes' drive flanks.  Negative: counter-clockwise, carried
        by the back flanks (and the other half of the pins).  Default 784 N m, the rated
        torque of the RV-80E.
    output_speed_rpm
        carrier speed, counter-clockwise positive; the input (sun) turns ``ratio`` times
        faster the same way.  Negative: the input turns clockwise.  Default 15 rpm.
    load_inertia
        extra polar inertia (kg m^2) rigidly attached to the carrier (default 0).
    """

    load_torque: float = 784.0
    output_speed_rpm: float = 15.0
    load_inertia: float = 0.0

    def __post_init__(self):
        for name in ("load_torque", "output_speed_rpm", "load_inertia"):  # 784 and 784.0 are one load
            object.__setattr__(self, name, float(getattr(self, name)))
        if not math.isfinite(self.load_torque):
            raise ValueError(f"operating.load_torque: expected a finite torque (N m, either sign), "
                             f"got {self.load_torque!r}")
        if not (math.isfinite(self.output_speed_rpm) and self.output_speed_rpm != 0):
            raise ValueError(f"operating.output_speed_rpm: expected a finite non-zero speed (rpm, either sign), "
                             f"got {self.output_speed_rpm!r}")
        if not self.load_inertia >= 0:
            raise ValueError(f"operating.load_inertia: expected >= 0 kg m^2, got {self.load_inertia!r}")

    @property
    def carrier_speed(self) -> float:
        """omega_c in rad/s (signed: counter-clockwise positive)."""
        return self.output_speed_rpm * 2 * math.pi / 60

    @classmethod
    def from_dict(cls, values: dict | None, where: str = "operating") -> "OperatingPoint":
        """Build from a config mapping (``load_torque_n_m``, ``output_speed_rpm``,
        ``load_inertia_kg_m2``), every value checked and made a float.

        >>> OperatingPoint.from_dict({"load_torque_n_m": 392}).load_torque
        392.0
        """
        values = mapping(values, where, {"load_torque_n_m", "output_speed_rpm", "load_inertia_kg_m2"})
        checked = {}
        if "load_torque_n_m" in values:
            # either sign: a negative load is carried by the back flanks
            checked["load_torque"] = number(values["load_torque_n_m"], f"{where}.load_torque_n_m",
                                            at_least=-MOMENTARY_MAX_TORQUE_N_M, at_most=MOMENTARY_MAX_TORQUE_N_M,
                                            unit="N m", why="the RV-80E's momentary maximum, 5 x the rated 784 N m")
        if "output_speed_rpm" in values:
            # either sign: a negative speed turns the input the other way
            checked["output_speed_rpm"] = number(values["output_speed_rpm"], f"{where}.output_speed_rpm",
                                                 at_least=-MAX_OUTPUT_SPEED_RPM, at_most=MAX_OUTPUT_SPEED_RPM,
                                                 unit="rpm", why="8100 rpm at the input, beyond the catalogue's range")
            if checked["output_speed_rpm"] == 0:
                raise ValueError(f"{where}.output_speed_rpm: expected a non-zero speed (rpm, either sign), got 0")
        if "load_inertia_kg_m2" in values:
            checked["load_inertia"] = number(values["load_inertia_kg_m2"], f"{where}.load_inertia_kg_m2",
                                             at_least=0.0, at_most=1e4, unit="kg m^2",
                                             why="no load a reducer of this size could turn")
        return cls(**checked)
