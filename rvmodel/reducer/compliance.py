"""Compliance outside the contacts: the crank shafts' bending and the carrier's torsion,
estimated from plausible RV-80E dimensions by beam formulas.

The source study's stiffnesses are all contact stiffnesses.  Its torsional rigidity
(about 453 N m/arcmin by the catalogue's 50-100 % slope) is 2.3 times the RV-80E
catalogue's 196 N m/arcmin, and real units measured 117-132.  Two parts
of the load path that the contacts leave rigid bend or twist noticeably:

* **crank shaft bending.**  Each crank shaft turns in two tapered roller bearings,
  one in each carrier plate, and carries its two cams between them.  The torque
  loads both cams alike, and each cam's centre then deflects, relative to the
  bearings' axis, by the shaft's bending.  The bearings give little moment
  restraint, so the shaft is a simply supported, stepped beam: journals of
  radius r_j between each bearing centre and the cams, then the two cams,
  each of radius r_cam, side by side.  :func:`crank_bending_compliance` gives the
  deflection at a cam per unit load from Mohr's integral,
  delta_i = sum_k int M_k(x) m_i(x) / (E I(x)) dx, with M_k the moment of a unit
  load at cam k.  The bending acts in series with the cam bearings (cam_bearing
  elements), inside the bearing's law (:func:`series_palmgren`).
* **carrier torsion.**  The carrier is two plates joined by three pillars, which
  pass through the discs.  The cranks bear on both plates, and the output is
  taken from one of them.  The share of the torque that enters the far plate
  (half, by symmetry) reaches the output through the pillars, each bent as a
  beam fixed in both plates and sheared.  That gives
  k_t = 2 * 3 k_pillar R_pillar^2 between the crank holes and the output flange
  (:func:`carrier_torsional_stiffness`).  The carrier plates themselves are far
  stiffer and are taken as rigid.  The twist is in series with the whole reducer
  at the output, so it needs no degree of freedom: the flange, taken massless,
  turns by the carrier's twist T / k_t more than the crank holes do.
* **pin bending** does not matter: each pin lies in a groove of the housing along
  its whole face width, and the discs load it right over that support.

Dimensions (metres) are estimates of the RV-80E's parts: :class:`ComplianceDimensions`,
each with its reasoning.  They are the same family of estimates as the mass estimate's
(:class:`rvmodel.reducer.parameters.MassEstimateAssumptions`), whose journal, cam and pillar
radii they share.  Nothing here is fitted to a rigidity.

Example
-------
>>> c11, c12 = crank_bending_compliance(ComplianceDimensions())
>>> 1e7 < 1 / (c11 + c12) < 1e9   # N/m per cam, both cams loaded alike
True
"""

from __future__ import annotations

from dataclasses import dataclass, fields
import math

import numpy as np

from rvmodel.metrics import ARCMIN_PER_RAD

__all__ = ["ARCMIN_PER_RAD", "ComplianceDimensions", "crank_bending_compliance", "crank_bending_stiffness",
           "carrier_torsional_stiffness", "STEEL_E", "STEEL_G"]

STEEL_E = 2.1e11  # Pa, Young's modulus of bearing / case-hardened steel
STEEL_G = 8.1e10  # Pa, shear modulus


@dataclass(frozen=True)
class ComplianceDimensions:
    """Dimensions of the parts that bend or twist (metres), RV-80E estimates.

    journal_radius
        the crank shaft's radius in its bearings: 8 mm, the mass estimate's journal
        (a tapered roller bearing of about 16 mm bore fits the 12 mm deep planet's
        hub and the carrier plate around it).
    cam_radius
        each cam's radius: 11 mm, the mass estimate's (the disc's crank bore of
        14 mm radius less the needle rollers).
    cam_width
        each cam's width, the disc face width: 12 mm.
    bearing_to_cam
        from a bearing's centre to the face of the nearer cam: 9 mm, half of a
        bearing about 14 mm wide plus a 2 mm shoulder.
    pillar_radius, pillar_length
        the carrier's three pillars: 12 mm radius (the mass estimate's round
        equivalent of the RV's three-sided pillar), 26 mm long: the two discs and
        their clearance between the plates.
    pillar_circle_radius
        the pillars' circle, between the crank holes: 41.94 mm, the crank axis radius.
    """

    journal_radius: float = 8e-3
    cam_radius: float = 11e-3
    cam_width: float = 12e-3
    bearing_to_cam: float = 9e-3
    pillar_radius: float = 12e-3
    pillar_length: float = 26e-3
    pillar_circle_radius: float = 41.94e-3
    young_modulus: float = STEEL_E
    shear_modulus: float = STEEL_G

    def __post_init__(self):
        for f in fields(self):
            if not getattr(self, f.name) > 0:
                raise ValueError(f"compliance.{f.name}: expected a positive number, got {getattr(self, f.name)!r}")


def _second_moment(radius: float) -> float:
    return math.pi * radius**4 / 4


def crank_bending_compliance(d: ComplianceDimensions, samples: int = 4001) -> tuple[float, float]:
    """(c11, c12), m/N: a crank shaft's deflection at cam 1 from a unit load at cam 1 and
    at cam 2, as a simply supported stepped beam (Mohr's integral, trapezoid rule).
    By symmetry c22 = c11 and c21 = c12.  Both cams loaded alike deflect by c11 + c12
    per unit load each; loaded oppositely, by c11 - c12."""
    span = 2 * d.bearing_to_cam + 2 * d.cam_width
    x = np.linspace(0.0, span, samples)
    cams = d.bearing_to_cam + np.array([0.5, 1.5]) * d.cam_width  # the load points, cam centres
    on_journal = (x < d.bearing_to_cam) | (x > span - d.bearing_to_cam)
    stiffness = d.young_modulus * np.where(on_journal, _second_moment(d.journal_radius),
                                           _second_moment(d.cam_radius))

    def moment(at):  # bending moment of a unit load at x = at, simply supported at 0 and span
        return np.where(x <= at, x * (span - at) / span, at * (span - x) / span)

    m1, m2 = moment(cams[0]), moment(cams[1])
    return float(np.trapezoid(m1 * m1 / stiffness, x)), float(np.trapezoid(m1 * m2 / stiffness, x))


def crank_bending_stiffness(d: ComplianceDimensions | None = None) -> float:
    """The series stiffness (N/m) of the shaft's bending at each cam, for the torque's
    load case: both cams loaded alike, 1 / (c11 + c12).

    The torque loads the two cams alike.  Each cam also takes its disc's share of
    the pins' radial resultant, which is opposite on the two discs and bends the
    shaft in its stiffer antisymmetric mode, compliance c11 - c12.  One series
    spring per cam bearing cannot tell the two modes apart.  It is given the
    torque's compliance, c11 + c12, and so overstates the shaft's give under the
    opposite loads."""
    c11, c12 = crank_bending_compliance(d or ComplianceDimensions())
    return 1.0 / (c11 + c12)


def carrier_torsional_stiffness(d: ComplianceDimensions | None = None) -> float:
    """The carrier's torsional stiffness (N m/rad) between the crank holes and the output
    flange: three pillars at radius R, each fixed in both plates, bent (12 E I / L^3) and
    sheared (kappa G A / L, kappa = 0.9 for a round section) in series.  Half the torque
    crosses them, so k_t = 2 * 3 k_pillar R^2."""
    d = d or ComplianceDimensions()
    area = math.pi * d.pillar_radius**2
    bending = 12 * d.young_modulus * _second_moment(d.pillar_radius) / d.pillar_length**3
    shear = 0.9 * d.shear_modulus * area / d.pillar_length
    pillar = 1.0 / (1.0 / bending + 1.0 / shear)
    return 2 * 3 * pillar * d.pillar_circle_radius**2
