"""The element list of the RV reducer model: which bodies each connection joins
and the affine gap of each, g = a(t) . q + b(t) (docs/model.md, "Elements").

Degrees of freedom (20), small displacements from the theoretical motion in
the fixed frame, counter-clockwise positive:

==========  ============================================================
index       DOF
==========  ============================================================
0, 1        sun centre x_s, y_s (its rotation is prescribed)
2 + 3i ..   crank shaft i = 0, 1, 2: centre x, y, rotation deviation u_pi
11 + 3j ..  disc j = 0, 1: centre x, y, rotation deviation u_dj
17, 18, 19  carrier centre x_ca, y_ca, rotation deviation u_ca (= TE)
==========  ============================================================

u_pi is the deviation of the crank's absolute angle (theta_c + theta_p);
with it the mesh gap needs no carrier term, and the rigid motion of the
mechanism (carrier +1, discs +1, cranks -39, sun +81) changes no gap (a test).

Elements, in this order (97 in all):

* sun support (vector, linear, no clearance)
* 3 sun-planet meshes, drive flank (scalar, linear, compression only)
* 3 sun-planet meshes, back flank, index 4 + i (scalar, linear, compression only;
  open by the backlash j_i at the nominal motion)
* 3 crank-carrier bearings (vector, Palmgren, clearance delta_xi)
* 6 cam-disc-bore bearings, index 10 + 3 j + i (vector, Palmgren, clearance delta_bji)
* 80 disc-pin contacts, index 16 + 40 j + k (scalar, Palmgren, compression only)
* carrier-housing bearing (vector, Palmgren, clearance delta_ca)

A vector element has a 2-vector gap d = A q + b and a circular dead zone:
it carries f(|d| - delta) along d / |d| once |d| > delta.  A scalar element
carries f(g) when g > 0.  Positive gap means penetration (compression).

:func:`element_geometry` evaluates A(t) and b(t) for one carrier angle; it is
compiled with numba because the solvers call it at every step.
"""

from __future__ import annotations

import math

import numpy as np

from rvmodel.numerics.jit import kernel, unsigned_index

__all__ = [
    "N_DOF", "N_ELEMENTS", "N_MESHES", "BACK_FLANK0", "BACKLASH_ROW", "N_ERROR_VECTORS", "ElementTable", "element_table",
    "element_geometry", "element_geometry_and_rates", "element_geometry_lanes",
    "SCALAR", "VECTOR", "LINEAR", "PALMGREN", "PALMGREN_PER_AXIS", "CLEARANCE_SHAPES", "SERIES0", "DOF_NAMES", "ELEMENT_GROUPS",
    "rigid_mechanism_motion", "nominal_acceleration", "scatter_pin_rows", "gather_pin_rows", "N_PIN_CONTACTS", "pin_column",
]

N_DOF = 20
N_CRANKS, N_DISCS, N_PINS = 3, 2, 40
SUN_SUPPORT = 0
MESH0 = 1
#: The back flanks follow the drive flanks: the meshes are elements MESH0 .. MESH0 + N_MESHES - 1.
BACK_FLANK0 = MESH0 + N_CRANKS
N_MESHES = 2 * N_CRANKS
CRANK_BEARING0 = MESH0 + N_MESHES
CAM_BEARING0 = CRANK_BEARING0 + N_CRANKS
PIN0 = CAM_BEARING0 + N_DISCS * N_CRANKS
CARRIER_BEARING = PIN0 + N_DISCS * N_PINS
N_ELEMENTS = CARRIER_BEARING + 1
N_PIN_CONTACTS = N_DISCS * N_PINS
MAX_LOCAL_DOF = 6
#: Rows of the error vectors (:func:`element_geometry`); mesh i's backlash is row BACKLASH_ROW + i.
BACKLASH_ROW = 21
N_ERROR_VECTORS = BACKLASH_ROW + N_CRANKS

SCALAR, VECTOR = 0, 1
#: Force laws: linear; Palmgren (a vector element's dead zone circular); Palmgren with the
#: per-axis (square) dead zone of the source's literal reading (:func:`rvmodel.numerics.assembly.bearing_law`).
LINEAR, PALMGREN, PALMGREN_PER_AXIS = 0, 1, 2
#: Shapes of a bearing's clearance dead zone (``ReducerParameters.clearance_shape``).
CLEARANCE_SHAPES = ("circular", "per_axis")
#: The kernels' constant array (ElementTable.arrays) holds each element's law constant in
#: its first N_ELEMENTS entries and, from SERIES0 on, the stiffness (N/m) of a linear spring
#: in series with the element (the crank shafts' bending at the cams; 0: none).
SERIES0 = N_ELEMENTS

ELEMENT_GROUPS = {
    "sun_support": slice(SUN_SUPPORT, SUN_SUPPORT + 1),
    "sun_planet_mesh": slice(MESH0, MESH0 + N_CRANKS),
    "sun_planet_back_flank": slice(BACK_FLANK0, BACK_FLANK0 + N_CRANKS),
    "crank_bearing": slice(CRANK_BEARING0, CRANK_BEARING0 + N_CRANKS),
    "cam_bearing": slice(CAM_BEARING0, CAM_BEARING0 + N_DISCS * N_CRANKS),
    "pin_contact": slice(PIN0, PIN0 + N_DISCS * N_PINS),
    "carrier_bearing": slice(CARRIER_BEARING, CARRIER_BEARING + 1),
}


def _dof_names():
    names = ["sun_x", "sun_y"]
    for i in range(N_CRANKS):
        names += [f"crank{i + 1}_x", f"crank{i + 1}_y", f"crank{i + 1}_u"]
    for j in range(N_DISCS):
        names += [f"disc{j + 1}_x", f"disc{j + 1}_y", f"disc{j + 1}_u"]
    return names + ["carrier_x", "carrier_y", "carrier_u"]


DOF_NAMES = tuple(_dof_names())
ROTATION_DOFS = np.array([name.endswith("_u") for name in DOF_NAMES])


def crank_dofs(i):
    return 2 + 3 * i, 3 + 3 * i, 4 + 3 * i


#: Disc j's x, y, u are the DOFs DISC_DOF0 + 3 j, + 1, + 2.
DISC_DOF0 = 11


def disc_dofs(j):
    return DISC_DOF0 + 3 * j, DISC_DOF0 + 1 + 3 * j, DISC_DOF0 + 2 + 3 * j


CARRIER_DOFS = (17, 18, 19)


class ElementTable:
    """The time-independent description of the elements: kind, law, stiffness
    constant, clearance and the DOFs each joins.  Plain arrays, for numba."""

    def __init__(self, kind, law, constant, clearance, compression_only, dofs, n_local, series=None):
        self.series = np.zeros(kind.shape[0]) if series is None else series
        self.kind = kind
        self.law = law
        self.constant = constant
        self.clearance = clearance
        self.compression_only = compression_only
        self.dofs = dofs
        self.n_local = n_local

    def arrays(self) -> tuple:
        """The arrays as the kernels take them: (kind, law, constant, clearance,
        compression_only, dofs, n_local); their constant array is the law constants
        followed by the series stiffnesses (from SERIES0)."""
        return (self.kind, self.law, np.concatenate([self.constant, self.series]), self.clearance,
                self.compression_only, self.dofs, self.n_local)


def element_table(stiffness_si: dict, errors, clearance_shape: str = "circular",
                  cam_series_stiffness: float = 0.0) -> ElementTable:
    """Build the element table from SI stiffnesses (:meth:`ContactStiffness.si`)
    and the clearances of an :class:`~rvmodel.reducer.errors.ErrorSet`; ``clearance_shape``
    ('circular' or 'per_axis', :data:`CLEARANCE_SHAPES`) is the dead zone of every
    bearing with a clearance.  A positive ``cam_series_stiffness`` (N/m) puts a linear
    spring in series with every cam bearing: the crank shaft's bending at the cam."""
    if clearance_shape not in CLEARANCE_SHAPES:
        raise ValueError(f"parameters.clearance_shape: expected one of {list(CLEARANCE_SHAPES)}, "
                         f"got {clearance_shape!r}")
    bearing = PALMGREN if clearance_shape == "circular" else PALMGREN_PER_AXIS
    kind = np.zeros(N_ELEMENTS, np.int64)
    law = np.zeros(N_ELEMENTS, np.int64)
    constant = np.zeros(N_ELEMENTS)
    clearance = np.zeros(N_ELEMENTS)
    compression_only = np.zeros(N_ELEMENTS, np.bool_)
    dofs = np.full((N_ELEMENTS, MAX_LOCAL_DOF), -1, np.int64)
    n_local = np.zeros(N_ELEMENTS, np.int64)
    series = np.zeros(N_ELEMENTS)

    def put(e, k, l, c, dof_list, gap=0.0, compression=False):
        kind[e], law[e], constant[e], clearance[e], compression_only[e] = k, l, c, gap, compression
        dofs[e, :len(dof_list)] = dof_list
        n_local[e] = len(dof_list)

    put(SUN_SUPPORT, VECTOR, LINEAR, stiffness_si["sun_support"], [0, 1])
    for i in range(N_CRANKS):
        put(MESH0 + i, SCALAR, LINEAR, stiffness_si["sun_planet_mesh"], [0, 1, *crank_dofs(i)], compression=True)
        put(BACK_FLANK0 + i, SCALAR, LINEAR, stiffness_si["sun_planet_mesh"], [0, 1, *crank_dofs(i)],
            compression=True)
        put(CRANK_BEARING0 + i, VECTOR, bearing, stiffness_si["crank_bearing"],
            [*crank_dofs(i)[:2], *CARRIER_DOFS], gap=errors.crank_hole_clearance[i])
    for j in range(N_DISCS):
        for i in range(N_CRANKS):
            put(CAM_BEARING0 + 3 * j + i, VECTOR, bearing, stiffness_si["cam_bearing"],
                [*crank_dofs(i), *disc_dofs(j)], gap=errors.cam_bore_clearance[j, i])
            series[CAM_BEARING0 + 3 * j + i] = cam_series_stiffness
        for k in range(N_PINS):
            put(PIN0 + N_PINS * j + k, SCALAR, PALMGREN, stiffness_si["pin_contact"], list(disc_dofs(j)),
                compression=True)
    put(CARRIER_BEARING, VECTOR, bearing, stiffness_si["carrier_bearing"], list(CARRIER_DOFS[:2]),
        gap=errors.carrier_clearance)
    return ElementTable(kind, law, constant, clearance, compression_only, dofs, n_local, series)


@kernel()
def element_geometry(theta_c, geo, planet_directions, disc_directions, pin_directions, err_vectors, err_pins,
                     profile, profile_orders, A, b, pins):
    """Fill A (N_ELEMENTS, 2, 6) and b (N_ELEMENTS, 2) at carrier angle theta_c, but for the
    pin contacts, whose gap rows go to ``pins`` (4, 80): n_x, n_y, lever, b of contact
    40 j + k, a structure of arrays for the vectorised pin loop (:func:`scatter_pin_rows`
    copies them into A, b).

    geo = [R_dc, R_e, r_bs, r_bp, alpha_op, R_z, r_pin, z_b, z_c, ratio, eccentric_ratio,
    equidistant modification, radial-shift modification].
    planet_directions (3, 2), disc_directions (2, 2): (cos, sin) of the crank positions
    phi_i and the disc phases psi_j; pin_directions (2, 40): the rows cos, sin of the pin
    angles (rows over the pins, as err_pins, so that the loops over the pins read them
    as vectors).
    err_vectors (24, 2): E (cos beta, sin beta) of every eccentricity-like error, in the
    frame it is measured in; rows 0 sun ecc., 1 sun assembly, 2-4 planet ecc. i,
    5-10 cam ecc. (j, i), 11-16 disc bore (j, i), 17-19 carrier hole i, 20 carrier assembly;
    rows 21-23 (``BACKLASH_ROW`` + i) hold mesh i's backlash j_i as (j_i, 0).
    err_pins (3, 40): the rows radial, tangential, radius error of the pins.
    profile (2 discs, 4, orders): radial cos, radial sin, pitch cos, pitch sin.

    Only the sun, crank and carrier angles call sin and cos; every other direction is
    one of them turned by a constant (angle addition).
    """
    _geometry(theta_c, 0.0, False, geo, planet_directions, disc_directions, pin_directions, _one(err_vectors),
              _one(err_pins), _one(profile), _one(profile_orders), A, _one(b), _one(pins), A, _one(b), _one(pins))


@kernel()
def element_geometry_and_rates(theta_c, omega, geo, planet_directions, disc_directions, pin_directions, err_vectors,
                               err_pins, profile, profile_orders, A, b, pins, Adot, bdot, pin_rates):
    """:func:`element_geometry`, and the time derivatives A'(t), b'(t) (into ``Adot``,
    ``bdot``, ``pin_rates``, laid out as A, b, pins) at carrier speed ``omega``: the
    gaps' rates along the theoretical motion, which the dampers act on.  Differentiated
    by hand, term by term, in the same pass (a test checks them against central
    differences of :func:`element_geometry`)."""
    # the lanes' kernel for one set (a leading axis of 1: the same array types), compiled once for both
    element_geometry_lanes(theta_c, omega, geo, planet_directions, disc_directions, pin_directions, _one(err_vectors),
                           _one(err_pins), _one(profile), _one(profile_orders), A, _one(b), _one(pins), Adot,
                           _one(bdot), _one(pin_rates))


@kernel()
def element_geometry_lanes(theta_c, omega, geo, planet_directions, disc_directions, pin_directions, err_vectors,
                           err_pins, profile, profile_orders, A, b, pins, Adot, bdot, pin_rates):
    """:func:`element_geometry_and_rates` for several error sets at one angle (the lanes
    of :mod:`rvmodel.numerics.lanes`): the errors, b, bdot, pins and pin_rates have a leading axis,
    one error set each; the gap rows A, A' are the same for all (errors move the gaps'
    offsets only) and are computed once, as is every trigonometric function.  The pin
    contacts' rows go to pins[0], pin_rates[0] only; every set's offsets to its row 3."""
    _geometry(theta_c, omega, True, geo, planet_directions, disc_directions, pin_directions, err_vectors, err_pins,
              profile, profile_orders, A, b, pins, Adot, bdot, pin_rates)


@kernel(inline="always")
def pin_column(j, k):
    """The column of disc j's pin k in the arrays over the 80 pin contacts, as an unsigned
    index (:func:`rvmodel.numerics.jit.unsigned_index`: the loops over the pins then vectorise)."""
    return unsigned_index(N_PINS * j + k)


@kernel(inline="always")
def _one(x):
    """x as the only error set of a batch (a leading axis of 1; a view)."""
    return x[np.newaxis]


@kernel(inline="always")
def _geometry(theta_c, omega, rates, geo, planet_directions, disc_directions, pin_directions, err_vectors, err_pins,
              profile, profile_orders, A, b, pins, Adot, bdot, pin_rates):
    """The body of :func:`element_geometry`, :func:`element_geometry_and_rates` and
    :func:`element_geometry_lanes` (``rates`` a constant at each call, so the compiler
    drops the other's branches), for the error sets on the leading axis of the errors,
    b, bdot, pins and pin_rates.  A primed quantity x_ is dx/dtheta_c; the rates are
    omega x_."""
    r_dc, r_e, _, r_bp, alpha_op, r_z, r_pin, z_b, z_c, ratio, ecc_ratio = (
        geo[0], geo[1], geo[2], geo[3], geo[4], geo[5], geo[6], geo[7], geo[8], geo[9], geo[10])
    equidistant, radial_shift = geo[11], geo[12]
    lanes = err_vectors.shape[0]
    # the pin rows of A and b are left as they are: the kernels read ``pins``
    A[:PIN0] = 0.0
    A[CARRIER_BEARING] = 0.0
    b[:, :PIN0] = 0.0
    b[:, CARRIER_BEARING] = 0.0
    if rates:
        Adot[:PIN0] = 0.0
        Adot[CARRIER_BEARING] = 0.0
        bdot[:, :PIN0] = 0.0
        bdot[:, CARRIER_BEARING] = 0.0
    w = omega
    cos_c, sin_c = math.cos(theta_c), math.sin(theta_c)
    cos_s, sin_s = math.cos(ratio * theta_c), math.sin(ratio * theta_c)
    # absolute crank angle theta_c + theta_p
    cos_k, sin_k = math.cos(ecc_ratio * theta_c), math.sin(ecc_ratio * theta_c)
    cos_a, sin_a = math.cos(alpha_op), math.sin(alpha_op)

    # sun support: d = d_s - A_s e(gamma_s)
    A[0, 0, 0] = 1.0
    A[0, 1, 1] = 1.0
    for l in range(lanes):
        b[l, 0, 0] = -err_vectors[l, 1, 0]
        b[l, 0, 1] = -err_vectors[l, 1, 1]

    for i in range(3):
        # radial direction of crank i: theta_c + phi_i
        cr = cos_c * planet_directions[i, 0] - sin_c * planet_directions[i, 1]
        sr = sin_c * planet_directions[i, 0] + cos_c * planet_directions[i, 1]
        # sun-planet mesh along the line of action A_i (at radial + pi/2 - alpha_op);
        # t_i is the force direction on planet i.  The back flank's line A'_i is its mirror
        # image about the line of centres (radial - pi/2 + alpha_op): its contact is on the
        # other side of each base circle, so the rotation terms change sign; the nominal
        # motion leaves it open by the backlash j_i.
        for flank in range(2):
            if flank == 0:
                tx = cr * sin_a - sr * cos_a
                ty = sr * sin_a + cr * cos_a
                e = MESH0 + i
                lever = r_bp
            else:
                tx = cr * sin_a + sr * cos_a
                ty = sr * sin_a - cr * cos_a
                e = BACK_FLANK0 + i
                lever = -r_bp
            A[e, 0, 0] = tx
            A[e, 0, 1] = ty
            A[e, 0, 2] = -tx
            A[e, 0, 3] = -ty
            A[e, 0, 4] = lever
            if rates:  # cr_ = -sr, sr_ = cr, so tx_ = -ty, ty_ = tx (either flank)
                Adot[e, 0, 0] = -w * ty
                Adot[e, 0, 1] = w * tx
                Adot[e, 0, 2] = w * ty
                Adot[e, 0, 3] = -w * tx
            for l in range(lanes):
                # the sun's eccentricity, turned with the sun
                sun_x = cos_s * err_vectors[l, 0, 0] - sin_s * err_vectors[l, 0, 1]
                sun_y = sin_s * err_vectors[l, 0, 0] + cos_s * err_vectors[l, 0, 1]
                # E_s cos(theta_s + beta_s - line) - E_p cos(theta_crank + beta_p - line)
                planet_x = cos_k * err_vectors[l, 2 + i, 0] - sin_k * err_vectors[l, 2 + i, 1]
                planet_y = sin_k * err_vectors[l, 2 + i, 0] + cos_k * err_vectors[l, 2 + i, 1]
                b[l, e, 0] = (sun_x - planet_x) * tx + (sun_y - planet_y) * ty
                if flank == 1:
                    b[l, e, 0] -= err_vectors[l, BACKLASH_ROW + i, 0]
                if rates:
                    sun_x_, sun_y_ = -ratio * sun_y, ratio * sun_x
                    planet_x_, planet_y_ = -ecc_ratio * planet_y, ecc_ratio * planet_x
                    bdot[l, e, 0] = w * ((sun_x_ - planet_x_) * tx - (sun_x - planet_x) * ty
                                         + (sun_y_ - planet_y_) * ty + (sun_y - planet_y) * tx)
        # crank bearing: d = d_pi - d_ca - R_dc u_ca e_perp(radial) - E_ca e(radial + beta)
        e = CRANK_BEARING0 + i
        A[e, 0, 0] = 1.0
        A[e, 1, 1] = 1.0
        A[e, 0, 2] = -1.0
        A[e, 1, 3] = -1.0
        A[e, 0, 4] = r_dc * sr
        A[e, 1, 4] = -r_dc * cr
        if rates:
            Adot[e, 0, 4] = w * r_dc * cr
            Adot[e, 1, 4] = w * r_dc * sr
        for l in range(lanes):
            ex, ey = err_vectors[l, 17 + i, 0], err_vectors[l, 17 + i, 1]
            b[l, e, 0] = -(cr * ex - sr * ey)
            b[l, e, 1] = -(sr * ex + cr * ey)
            if rates:
                bdot[l, e, 0] = w * (sr * ex + cr * ey)
                bdot[l, e, 1] = -w * (cr * ex - sr * ey)

    # the disc-profile errors' scratch, for the most orders of any set on either disc
    most_orders = 0
    for l in range(lanes):
        most_orders = max(most_orders, profile_orders[l, 0], profile_orders[l, 1])
    basis = np.empty((8 if rates else 4, most_orders, N_PINS))
    contact = np.empty((_SIN_B + 1, N_PINS))
    for j in range(2):
        # crank angle of disc j: chi = theta_crank + psi_j
        cc = cos_k * disc_directions[j, 0] - sin_k * disc_directions[j, 1]
        sc = sin_k * disc_directions[j, 0] + cos_k * disc_directions[j, 1]
        cc_, sc_ = -ecc_ratio * sc, ecc_ratio * cc
        for i in range(3):
            cr = cos_c * planet_directions[i, 0] - sin_c * planet_directions[i, 1]
            sr = sin_c * planet_directions[i, 0] + cos_c * planet_directions[i, 1]
            # cam bearing: d = [d_pi + R_e u_pi e_perp(chi) + E_c e(chi + beta_c)]
            #                - [d_j + R_dc u_dj e_perp(radial) + E_h e(radial + beta_h)]
            e = CAM_BEARING0 + 3 * j + i
            A[e, 0, 0] = 1.0
            A[e, 1, 1] = 1.0
            A[e, 0, 2] = -r_e * sc
            A[e, 1, 2] = r_e * cc
            A[e, 0, 3] = -1.0
            A[e, 1, 4] = -1.0
            A[e, 0, 5] = r_dc * sr
            A[e, 1, 5] = -r_dc * cr
            if rates:
                Adot[e, 0, 2] = -w * r_e * sc_
                Adot[e, 1, 2] = w * r_e * cc_
                Adot[e, 0, 5] = w * r_dc * cr
                Adot[e, 1, 5] = w * r_dc * sr
            for l in range(lanes):
                cx, cy = err_vectors[l, 5 + 3 * j + i, 0], err_vectors[l, 5 + 3 * j + i, 1]
                hx, hy = err_vectors[l, 11 + 3 * j + i, 0], err_vectors[l, 11 + 3 * j + i, 1]
                b[l, e, 0] = (cc * cx - sc * cy) - (cr * hx - sr * hy)
                b[l, e, 1] = (sc * cx + cc * cy) - (sr * hx + cr * hy)
                if rates:
                    bdot[l, e, 0] = w * ((cc_ * cx - sc_ * cy) + (sr * hx + cr * hy))
                    bdot[l, e, 1] = w * ((sc_ * cx + cc_ * cy) - (cr * hx - sr * hy))

        # disc-pin contacts: normal from the pitch point P_j to the pin centre C_k.  Loops
        # without branches (LLVM runs them on SIMD lanes): the rows, the same for every error
        # set, with the first set's offsets; the other sets' offsets; the disc-profile errors
        px, py = r_e * z_b * cc, r_e * z_b * sc
        px_, py_ = r_e * z_b * cc_, r_e * z_b * sc_
        rows, row_rates = pins[0], pin_rates[0]
        for k in range(N_PINS):
            cp, sp = pin_directions[0, k], pin_directions[1, k]
            nx, ny, nx_, ny_ = _pin_normal(cp, sp, r_z, px, py, px_, py_)
            e = pin_column(j, k)
            rows[0, e] = nx
            rows[1, e] = ny
            rows[2, e] = r_e * z_c * (cc * ny - sc * nx)  # the lever on the disc rotation
            # the first error set's offsets in the same pass (the only one, in the one-set solvers)
            rows[3, e] = _pin_offset(nx, ny, cp, sp, err_pins[0, 0, k], err_pins[0, 1, k], err_pins[0, 2, k],
                                     equidistant, radial_shift)
            if rates:
                row_rates[0, e] = w * nx_
                row_rates[1, e] = w * ny_
                row_rates[2, e] = w * r_e * z_c * (cc_ * ny + cc * ny_ - sc_ * nx - sc * nx_)
                row_rates[3, e] = _pin_offset_rate(w * nx_, w * ny_, cp, sp, err_pins[0, 0, k], err_pins[0, 1, k],
                                                   radial_shift)
        for l in range(1, lanes):
            # another set's offsets: a loop over the disc's pins reading the shared rows
            offsets, offset_rates, errors = pins[l, 3], pin_rates[l, 3], err_pins[l]
            for k in range(N_PINS):
                cp, sp = pin_directions[0, k], pin_directions[1, k]
                e = pin_column(j, k)
                offsets[e] = _pin_offset(rows[0, e], rows[1, e], cp, sp, errors[0, k], errors[1, k],
                                         errors[2, k], equidistant, radial_shift)
                if rates:
                    offset_rates[e] = _pin_offset_rate(row_rates[0, e], row_rates[1, e], cp, sp, errors[0, k],
                                                       errors[1, k], radial_shift)
        n_orders = 0
        for l in range(lanes):
            n_orders = max(n_orders, profile_orders[l, j])
        if n_orders > 0:
            _profile_basis(j, rates, w, r_e, r_z, r_pin, cc, sc, cc_, sc_, cos_c, sin_c, pin_directions, rows,
                           row_rates, n_orders, basis, contact)
            for l in range(lanes):
                _add_profile_offsets(j, rates, profile[l, j], profile_orders[l, j], basis, pins[l, 3],
                                     pin_rates[l, 3])

    # carrier-housing bearing: d = d_ca - A_c e(gamma_c)
    e = CARRIER_BEARING
    A[e, 0, 0] = 1.0
    A[e, 1, 1] = 1.0
    for l in range(lanes):
        b[l, e, 0] = -err_vectors[l, 20, 0]
        b[l, e, 1] = -err_vectors[l, 20, 1]


# rows of _profile_basis's scratch array, per contact: cos(n b), sin(n b), the gap per unit
# radial and pitch deviation, their rates, the rate of b, cos b, sin b (one array rather than
# nine: fewer run-time alias checks for the vectoriser)
_COS_N, _SIN_N, _RADIAL, _PITCH, _RADIAL_RATE, _PITCH_RATE, _BODY_RATE, _COS_B, _SIN_B = range(9)


@kernel(inline="always")
def _profile_basis(j, rates, w, r_e, r_z, r_pin, cc, sc, cc_, sc_, cos_c, sin_c, pin_directions, rows, row_rates,
                   n_orders, basis, contact):
    """What a unit disc-profile coefficient adds to disc j's pin offsets: basis[r, n, k]
    for the coefficient r (radial cos, radial sin, pitch cos, pitch sin) of order
    n < ``n_orders`` at contact k, and in rows 4-7 its rate (``rates``).  The same for
    every error set (the contact points are the nominal ones), so computed once a step:
    an error set's offsets are then sums of these (:func:`_add_profile_offsets`).  The
    contacts' normals n and their rates omega n' are read from the gap rows (``rows``,
    ``row_rates``); ``contact`` (9, pins) is scratch (rows ``_COS_N`` .. ``_SIN_B``).

    The deviation is radial r(b) and pitch t(b) at the contact's body angle b, the
    direction (ca, sa) of the contact point from the disc centre less the disc rotation;
    it moves the profile by r (ca, sa) + t (-sa, ca), which adds n . that to the gap.
    Both loops run over the pins with no branch on the data, so that the loop vectoriser
    can take them (the first one's roots and divisions are its cost)."""
    ox, oy = r_e * cc, r_e * sc
    wox_, woy_ = w * r_e * cc_, w * r_e * sc_
    for k in range(N_PINS):
        e = pin_column(j, k)
        nx, ny = rows[0, e], rows[1, e]
        # the contact point Q = C_k - r_pin n, seen from the disc centre, fixed frame
        qx, qy = r_z * pin_directions[0, k] - r_pin * nx - ox, r_z * pin_directions[1, k] - r_pin * ny - oy
        inverse = 1.0 / math.sqrt(qx * qx + qy * qy)
        ca, sa = qx * inverse, qy * inverse
        rg, pg = nx * ca + ny * sa, ny * ca - nx * sa  # gap per unit r, t
        contact[_COS_N, k] = 1.0  # cos(n b), sin(n b) at n = 0
        contact[_SIN_N, k] = 0.0
        contact[_RADIAL, k] = rg
        contact[_PITCH, k] = pg
        contact[_COS_B, k] = ca * cos_c + sa * sin_c
        contact[_SIN_B, k] = sa * cos_c - ca * sin_c
        if rates:
            wnx_, wny_ = row_rates[0, e], row_rates[1, e]  # omega n'
            # (ca, sa) turns at (Q' across it) / |Q|, Q' = -(r_pin n' + o'); the body angle at that less 1
            wturn = ((r_pin * wnx_ + wox_) * sa - (r_pin * wny_ + woy_) * ca) * inverse
            contact[_RADIAL_RATE, k] = wnx_ * ca + wny_ * sa + wturn * pg
            contact[_PITCH_RATE, k] = wny_ * ca - wnx_ * sa - wturn * rg
            contact[_BODY_RATE, k] = wturn - w
    for n in range(n_orders):
        for k in range(N_PINS):
            cn, sn = contact[_COS_N, k], contact[_SIN_N, k]
            if n > 0:  # by angle addition
                cb, sb = contact[_COS_B, k], contact[_SIN_B, k]
                cn, sn = cn * cb - sn * sb, sn * cb + cn * sb
                contact[_COS_N, k] = cn
                contact[_SIN_N, k] = sn
            rg, pg = contact[_RADIAL, k], contact[_PITCH, k]
            basis[0, n, k] = cn * rg
            basis[1, n, k] = sn * rg
            basis[2, n, k] = cn * pg
            basis[3, n, k] = sn * pg
            if rates:
                body_rate = contact[_BODY_RATE, k]
                cn_rate, sn_rate = -n * sn * body_rate, n * cn * body_rate  # of cos(n b), sin(n b)
                rg_rate, pg_rate = contact[_RADIAL_RATE, k], contact[_PITCH_RATE, k]
                basis[4, n, k] = cn * rg_rate + cn_rate * rg
                basis[5, n, k] = sn * rg_rate + sn_rate * rg
                basis[6, n, k] = cn * pg_rate + cn_rate * pg
                basis[7, n, k] = sn * pg_rate + sn_rate * pg


@kernel(inline="always")
def _add_profile_offsets(j, rates, coefficients, n_orders, basis, offsets, offset_rates):
    """Add an error set's disc-profile errors (``coefficients`` (4, orders), the first
    ``n_orders`` used) to disc j's pin offsets and their rates, from the
    :func:`_profile_basis` of this step: a loop over the pins, on SIMD lanes."""
    for n in range(n_orders):
        c0, c1, c2, c3 = coefficients[0, n], coefficients[1, n], coefficients[2, n], coefficients[3, n]
        if c0 == 0.0 and c1 == 0.0 and c2 == 0.0 and c3 == 0.0:
            continue  # an order below the set's highest that it does not have adds nothing
        for k in range(N_PINS):
            e = pin_column(j, k)
            offsets[e] += c0 * basis[0, n, k] + c1 * basis[1, n, k] + c2 * basis[2, n, k] + c3 * basis[3, n, k]
        if rates:
            for k in range(N_PINS):
                e = pin_column(j, k)
                offset_rates[e] += (c0 * basis[4, n, k] + c1 * basis[5, n, k] + c2 * basis[6, n, k]
                                    + c3 * basis[7, n, k])


@kernel(inline="always")
def _pin_offset(nx, ny, cp, sp, radial, tangential, radius, equidistant, radial_shift):
    """Gap offset of a disc-pin contact with normal n at a pin at angle (cp, sp): the pin's
    centre error (radial, tangential) and radius error, less the initial clearance of a
    modified profile."""
    dcx = radial * cp - tangential * sp
    dcy = radial * sp + tangential * cp
    return -(nx * dcx + ny * dcy) + radius - equidistant + radial_shift * (nx * cp + ny * sp)


@kernel(inline="always")
def _pin_offset_rate(wnx, wny, cp, sp, radial, tangential, radial_shift):
    """Rate of :func:`_pin_offset` when the normal turns at (wnx, wny) = omega n'."""
    dcx = radial * cp - tangential * sp
    dcy = radial * sp + tangential * cp
    return -(wnx * dcx + wny * dcy) + radial_shift * (wnx * cp + wny * sp)


@kernel(inline="always")
def _pin_normal(cp, sp, r_z, px, py, px_, py_):
    """Unit normal (nx, ny) of a disc-pin contact, from the pitch point P = (px, py) to the
    pin centre r_z (cp, sp), and its derivative with respect to theta_c from P's (px_, py_)
    (the normal turns by the part of -P_ across it)."""
    vx, vy = r_z * cp - px, r_z * sp - py
    inverse = 1.0 / math.sqrt(vx * vx + vy * vy)
    nx, ny = vx * inverse, vy * inverse
    across = (px_ * ny - py_ * nx) * inverse
    return nx, ny, -ny * across, nx * across


def scatter_pin_rows(pins, A, b):
    """Copy the pin contacts' gap rows (4, 80) into the element arrays A, b."""
    A[PIN0:CARRIER_BEARING] = 0.0
    b[PIN0:CARRIER_BEARING] = 0.0
    A[PIN0:CARRIER_BEARING, 0, :3] = pins[:3].T
    b[PIN0:CARRIER_BEARING, 0] = pins[3]


def gather_pin_rows(A, b):
    """The pin contacts' gap rows (4, 80) of the element arrays A, b."""
    return np.ascontiguousarray(np.vstack([A[PIN0:CARRIER_BEARING, 0, :3].T, b[PIN0:CARRIER_BEARING, 0]]))


@kernel()
def nominal_acceleration(theta_c, geo, planet_directions, disc_directions, omega, out):
    """Fill ``out`` (20) with the acceleration of every reference point along the
    theoretical motion (fixed frame): the crank centres' R_dc w^2 and the discs'
    R_e (39 w)^2, both centripetal; rotations turn at constant speed.
    planet_directions, disc_directions as for :func:`element_geometry`."""
    r_dc, r_e, ecc_ratio = geo[0], geo[1], geo[10]
    out[:] = 0.0
    cos_c, sin_c = math.cos(theta_c), math.sin(theta_c)
    for i in range(3):
        cr = cos_c * planet_directions[i, 0] - sin_c * planet_directions[i, 1]
        sr = sin_c * planet_directions[i, 0] + cos_c * planet_directions[i, 1]
        out[2 + 3 * i] = -r_dc * omega * omega * cr
        out[3 + 3 * i] = -r_dc * omega * omega * sr
    w = ecc_ratio * omega
    cos_k, sin_k = math.cos(ecc_ratio * theta_c), math.sin(ecc_ratio * theta_c)
    for j in range(2):
        cc = cos_k * disc_directions[j, 0] - sin_k * disc_directions[j, 1]
        sc = sin_k * disc_directions[j, 0] + cos_k * disc_directions[j, 1]
        out[11 + 3 * j] = -r_e * w * w * cc
        out[12 + 3 * j] = -r_e * w * w * sc


def rigid_mechanism_motion(geometry, theta_c: float) -> tuple[np.ndarray, float]:
    """The DOF velocity of the theoretical motion per unit carrier rotation, and
    the sun's rotation per unit carrier rotation (the ratio).

    Moving every body along the theoretical motion must change no gap:
    a(t) . v + (d g / d u_s) * ratio = 0 for every element.
    """
    v = np.zeros(N_DOF)
    ecc_ratio = geometry.eccentric_ratio
    for i in range(N_CRANKS):
        radial = theta_c + geometry.planet_angles[i]
        x, y, u = crank_dofs(i)
        v[x] = -geometry.crank_axis_radius * math.sin(radial)
        v[y] = geometry.crank_axis_radius * math.cos(radial)
        v[u] = ecc_ratio
    for j in range(N_DISCS):
        chi = ecc_ratio * theta_c + geometry.disc_phases[j]
        x, y, u = disc_dofs(j)
        v[x] = -geometry.eccentricity * ecc_ratio * math.sin(chi)
        v[y] = geometry.eccentricity * ecc_ratio * math.cos(chi)
        v[u] = 1.0
    v[CARRIER_DOFS[2]] = 1.0
    return v, geometry.ratio
