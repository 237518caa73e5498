"""The reducer model as data: what the solvers consume.

:func:`build_model` turns a parameter set, an error set and an operating
point into a :class:`ReducerModel`: flat arrays (geometry constants, element
table, error arrays, mass and load vectors) that the compiled kernels read.
Like a PyBaMM model, it holds no solver state; the solvers in
:mod:`rvmodel.solvers` take a model and return a result.
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from rvmodel.reducer.elements import (PALMGREN_PER_AXIS, N_DOF, N_ELEMENTS, MESH0, BACK_FLANK0, BACKLASH_ROW,
                       N_ERROR_VECTORS, N_CRANKS, ElementTable, element_table, element_geometry,
                       crank_dofs, disc_dofs, CARRIER_DOFS, ROTATION_DOFS, nominal_acceleration,
                       N_PIN_CONTACTS, scatter_pin_rows, gather_pin_rows)
from rvmodel.numerics.assembly import (Elements, Newmark, System, reduced_masses, element_workspace, residual_damped,
                                       residual_undamped)
from rvmodel.reducer.laws import force_law, series_palmgren
from rvmodel.numerics.cache import ensure_kernels_cached
from rvmodel.reducer.errors import ErrorSet
from rvmodel.reducer.parameters import ReducerParameters, OperatingPoint

__all__ = ["ReducerModel", "build_model", "LENGTH_SCALE"]

# Rotations enter convergence tests and residual norms multiplied by this length (m).
LENGTH_SCALE = 0.05


@dataclass
class ReducerModel:
    parameters: ReducerParameters
    errors: ErrorSet
    operating: OperatingPoint
    geo: np.ndarray
    pin_directions: np.ndarray  # (2, 40): rows cos, sin of the pin angles
    planet_directions: np.ndarray
    disc_directions: np.ndarray
    err_vectors: np.ndarray
    err_pins: np.ndarray  # (3, 40): rows radial, tangential, radius error of the pins
    profile: np.ndarray
    profile_orders: np.ndarray
    table: ElementTable
    mass: np.ndarray
    regularisation: np.ndarray
    load: np.ndarray
    length_scale: np.ndarray
    sun_rotation_coefficient: np.ndarray
    #: the carrier's torsional compliance (rad per N m) between the crank holes, where u_ca
    #: is, and the output flange, where the load acts: the flange turns T_L times this less
    #: (0: a rigid carrier; ReducerParameters.compliance)
    output_compliance: float = 0.0

    @property
    def carrier_speed(self) -> float:
        return self.operating.carrier_speed

    def geometry_at(self, theta_c: float) -> tuple[np.ndarray, np.ndarray]:
        """A (97, 2, 6) and b (97, 2) of every element at carrier angle theta_c."""
        A = np.empty((N_ELEMENTS, 2, 6))
        b = np.empty((N_ELEMENTS, 2))
        self.fill_geometry(theta_c, A, b)
        return A, b

    def fill_geometry(self, theta_c, A, b):
        pins = np.empty((4, N_PIN_CONTACTS))
        element_geometry(theta_c, self.geo, self.planet_directions, self.disc_directions, self.pin_directions,
                         self.err_vectors, self.err_pins, self.profile, self.profile_orders, A, b, pins)
        scatter_pin_rows(pins, A, b)

    def gaps(self, q: np.ndarray, theta_c: float) -> np.ndarray:
        """Gap of every element at q: scalar gap g, or |d| - clearance for vector elements (with
        the per-axis dead zone: the length of d less the clearance on each axis, or where d is
        inside the square, its largest component less the clearance)."""
        A, b = self.geometry_at(theta_c)
        t = self.table
        out = np.empty(N_ELEMENTS)
        for e in range(N_ELEMENTS):
            local = q[t.dofs[e, :t.n_local[e]]]
            d = A[e, :, :t.n_local[e]] @ local + b[e]
            if t.kind[e] == 0:
                out[e] = d[0]
            elif t.law[e] == PALMGREN_PER_AXIS:  # the square dead zone: each axis less its clearance
                beyond = np.abs(d) - t.clearance[e]
                out[e] = math.hypot(*np.maximum(beyond, 0.0)) if beyond.max() > 0 else beyond.max()
            else:
                out[e] = math.hypot(d[0], d[1]) - t.clearance[e]
        return out

    def element_forces(self, q: np.ndarray, theta_c: float) -> np.ndarray:
        """Elastic force magnitude (N) of every element at q (no damping)."""
        t = self.table
        forces = np.zeros(N_ELEMENTS)
        for e, penetration in enumerate(self.gaps(q, theta_c)):
            if penetration > 0 and t.series[e] > 0:
                forces[e] = series_palmgren(t.constant[e], t.series[e], penetration, 0.0, 0.0, 1.0, False)[0]
            elif penetration > 0:
                forces[e] = force_law(t.law[e], t.constant[e], penetration)[0]
        return forces

    def output_twist(self, carrier_rotation, load_torque=None):
        """The output flange's rotation (rad) from the carrier's u_ca under ``load_torque``
        (N m; the operating load by default): u_ca less the carrier's torsion."""
        load = self.operating.load_torque if load_torque is None else load_torque
        return carrier_rotation - load * self.output_compliance

    def input_torque(self, q: np.ndarray, theta_c: float) -> float:
        """Torque (N m) the prescribed input applies to the sun: sum of mesh forces x r_bs."""
        forces = self.element_forces(q, theta_c)
        return float(forces @ self.sun_rotation_coefficient)

    def static_residual(self, q: np.ndarray, theta_c: float, load_factor: float = 1.0) -> np.ndarray:
        """F_int(q) - F_ext at carrier angle theta_c (no inertia, no damping)."""
        A, b = self.geometry_at(theta_c)
        F = np.empty(N_DOF)
        K = np.empty((N_DOF, N_DOF))
        self.internal(q, np.zeros(N_DOF), 0.0, A, b, A * 0, b * 0, np.zeros(N_ELEMENTS), False, F, K)
        return F - load_factor * self.load

    def internal(self, q, v, c1, A, b, Adot, bdot, m_eq, damping, F, K, want_tangent=True):
        """Fill F (and K) with the internal force and its tangent; returns the elastic energy.

        The compiled residual with no mass and no load: its R is F, its potential the energy
        (:func:`rvmodel.numerics.assembly.residual`, the solvers' own entry to the assembly, through
        residual_undamped or residual_damped, so that no other variant of it is compiled)."""
        t = self.table
        p = self.parameters
        none = np.zeros(N_DOF)
        system = System(none, none, t.arrays(), self.regularisation, self.length_scale, p.damping_ratio,
                        p.damping_ramp_depth)
        elements = Elements(A, b, Adot, bdot, gather_pin_rows(A, b), gather_pin_rows(Adot, bdot), m_eq)
        # damping as the solvers' literal, so that no variant with a run-time flag is compiled
        kernel = residual_damped if damping else residual_undamped
        _, energy = kernel(q, v, system, Newmark(0.0, none, float(c1), none), elements, bool(want_tangent), F, K,
                           np.empty(N_DOF), np.ones(N_DOF), element_workspace())
        return energy

    def reduced_masses(self, A) -> np.ndarray:
        out = np.empty(N_ELEMENTS)
        t = self.table
        reduced_masses(A, gather_pin_rows(A, np.zeros((N_ELEMENTS, 2))), t.kind, t.dofs, t.n_local, 1.0 / self.mass,
                       out)
        return out

    def nominal_acceleration(self, theta_c: float) -> np.ndarray:
        """Acceleration of every reference point along the theoretical motion (fixed frame)."""
        out = np.empty(N_DOF)
        nominal_acceleration(theta_c, self.geo, self.planet_directions, self.disc_directions, self.carrier_speed, out)
        return out


def _directions(angles) -> np.ndarray:
    """(cos, sin) of each angle, one row per angle."""
    angles = np.asarray(angles, float)
    return np.ascontiguousarray(np.column_stack([np.cos(angles), np.sin(angles)]))


def build_model(parameters: ReducerParameters | None = None, errors: ErrorSet | None = None,
                operating: OperatingPoint | None = None) -> ReducerModel:
    """Assemble the model data.

    >>> model = build_model()
    >>> model.load[19]
    -784.0
    """
    ensure_kernels_cached(("quasistatic",))  # before any kernel runs in this process
    parameters = parameters or ReducerParameters()
    errors = errors or ErrorSet()
    operating = operating or OperatingPoint()
    g = parameters.geometry
    compliance = parameters.compliance
    geo = np.array([g.crank_axis_radius, g.eccentricity, g.sun_base_radius, g.planet_base_radius,
                    g.operating_pressure_angle, g.pin_circle_radius, g.pin_radius, float(g.pin_count),
                    float(g.disc_teeth), g.ratio, g.eccentric_ratio, g.equidistant_modification,
                    g.radial_shift_modification])
    err_polar = np.zeros((N_ERROR_VECTORS, 2))
    err_polar[0] = errors.sun_eccentricity, errors.sun_eccentricity_phase
    err_polar[1] = errors.sun_assembly, errors.sun_assembly_phase
    err_polar[2:5, 0] = errors.planet_eccentricity
    err_polar[2:5, 1] = errors.planet_eccentricity_phase
    err_polar[5:11, 0] = errors.cam_eccentricity.ravel()
    err_polar[5:11, 1] = errors.cam_eccentricity_phase.ravel()
    err_polar[11:17, 0] = errors.disc_bore.ravel()
    err_polar[11:17, 1] = errors.disc_bore_phase.ravel()
    err_polar[17:20, 0] = errors.carrier_hole
    err_polar[17:20, 1] = errors.carrier_hole_phase
    err_polar[20] = errors.carrier_assembly, errors.carrier_assembly_phase
    err_polar[BACKLASH_ROW:BACKLASH_ROW + N_CRANKS, 0] = errors.sun_planet_backlash  # phase 0: (j_i, 0)
    # rows over the pins (3, 40) for the geometry's loops over the pins, as pin_directions
    err_pins = np.ascontiguousarray(np.vstack([errors.pin_radial, errors.pin_pitch, errors.pin_radius]))
    profile = np.stack([np.stack([errors.disc_profile_radial_cos[j], errors.disc_profile_radial_sin[j],
                                  errors.disc_pitch_cos[j], errors.disc_pitch_sin[j]]) for j in range(2)])
    nonzero = np.any(profile != 0.0, axis=1)  # (disc, order)
    profile_orders = np.array([(np.nonzero(nonzero[j])[0].max() + 1) if nonzero[j].any() else 0
                               for j in range(2)], dtype=np.int64)

    inertia = parameters.inertia
    mass = np.empty(N_DOF)
    mass[0:2] = inertia.sun_mass
    for i in range(N_CRANKS):
        x, y, u = crank_dofs(i)
        mass[x] = mass[y] = inertia.crank_mass
        mass[u] = inertia.crank_inertia
    for j in range(2):
        x, y, u = disc_dofs(j)
        mass[x] = mass[y] = inertia.disc_mass
        mass[u] = inertia.disc_inertia
    mass[17:19] = inertia.carrier_mass
    mass[19] = inertia.carrier_inertia + operating.load_inertia

    regularisation = np.where(ROTATION_DOFS, parameters.regularisation_rotation,
                              parameters.regularisation_translation)
    load = np.zeros(N_DOF)
    load[CARRIER_DOFS[2]] = -operating.load_torque  # resists the counter-clockwise motion
    length_scale = np.where(ROTATION_DOFS, LENGTH_SCALE, 1.0)
    sun_rotation_coefficient = np.zeros(N_ELEMENTS)
    sun_rotation_coefficient[MESH0:MESH0 + N_CRANKS] = g.sun_base_radius
    # the back flank touches the other side of the sun's base circle: its force turns the sun the other way
    sun_rotation_coefficient[BACK_FLANK0:BACK_FLANK0 + N_CRANKS] = -g.sun_base_radius

    return ReducerModel(
        parameters=parameters, errors=errors, operating=operating, geo=geo,
        pin_directions=np.ascontiguousarray(_directions(g.pin_angles).T),
        planet_directions=_directions(g.planet_angles), disc_directions=_directions(g.disc_phases),
        err_vectors=err_polar[:, :1] * _directions(err_polar[:, 1]), err_pins=err_pins,
        profile=np.ascontiguousarray(profile), profile_orders=profile_orders,
        table=element_table(parameters.stiffness.si(parameters.palmgren_reading), errors,
                            parameters.clearance_shape,
                            compliance.crank_bending_si if compliance is not None else 0.0),
        mass=mass, regularisation=regularisation, load=load, length_scale=length_scale,
        sun_rotation_coefficient=sun_rotation_coefficient,
        output_compliance=compliance.carrier_torsion_compliance_si if compliance is not None else 0.0)
