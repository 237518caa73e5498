"""An independent statement of the error-free RV-80E, written out by hand for the tests.

It shares nothing with :mod:`rvmodel` but the numbers of the machine: the gaps are
derived here from rigid-body kinematics (a point p of a body with translation d and
rotation u moves by d + u e_z x (p - centre)), the force laws are written out again,
and the static equilibrium is the minimum of the potential energy (the problem is
convex), found by scipy.  DOFs are the model's: sun x, y; crank i x, y, u; disc j
x, y, u; carrier x, y, u, translations in the fixed frame, rotations absolute.
"""

import math

import numpy as np
from scipy.optimize import brentq, minimize

# -- the machine (docs/model.md, "The machine (RV-80E)"), SI --------------------------------------
MODULE, Z_SUN, Z_PLANET = 1.75e-3, 16, 32
PRESSURE_ANGLE = math.radians(20.0)
SHIFT_SUN, SHIFT_PLANET = 0.519, -0.555
ECCENTRICITY, Z_PINS, Z_DISC = 1.5e-3, 40, 39
PIN_CIRCLE_RADIUS = 76.5e-3
CRANK_ANGLES = np.radians([0.0, 120.0, 240.0])
DISC_PHASES = np.radians([0.0, 180.0])
PIN_ANGLES = 2 * np.pi * np.arange(Z_PINS) / Z_PINS
# stiffnesses: N/mm and the Palmgren C of k = C P^0.1 (N/mm), both times 1e3 to SI
K_SUN_SUPPORT, K_MESH = 1.23e8, 1.58e8
C_CRANK, C_CAM, C_PIN, C_CARRIER = 2.27e8, 1.93e8, 1.93e8, 2.15e8
# the model's springs to ground (N/m, N m/rad): far below every contact stiffness
REG_TRANSLATION, REG_ROTATION = 0.1, 1e-4


def _involute(a):
    return math.tan(a) - a


# operating pressure angle from inv(a') = inv(a) + 2 tan(a) (x_s + x_p) / (z_s + z_p)
_INV = _involute(PRESSURE_ANGLE) + 2 * math.tan(PRESSURE_ANGLE) * (SHIFT_SUN + SHIFT_PLANET) / (Z_SUN + Z_PLANET)
OPERATING_PRESSURE_ANGLE = brentq(lambda a: _involute(a) - _INV, 0.1, 1.0, xtol=1e-15)
CRANK_AXIS_RADIUS = MODULE * (Z_SUN + Z_PLANET) / 2 * math.cos(PRESSURE_ANGLE) / math.cos(OPERATING_PRESSURE_ANGLE)
PLANET_BASE_RADIUS = MODULE * Z_PLANET / 2 * math.cos(PRESSURE_ANGLE)

N = 20
SUN, CARRIER = 0, 17


def crank(i):
    return 2 + 3 * i


def disc(j):
    return 11 + 3 * j


def unit(angle):
    return np.array([math.cos(angle), math.sin(angle)])


def normal(angle):
    """e_z x e(angle): the direction a point at ``angle`` moves when its body turns."""
    return np.array([-math.sin(angle), math.cos(angle)])


def chi(theta_c, j):
    """The eccentric direction of disc j: crank angle -40 theta_c on a carrier at theta_c."""
    return -39 * theta_c + DISC_PHASES[j]


def elements(theta_c=0.0):
    """Every element of the ideal reducer at carrier angle theta_c: a list of
    (key, law, rows, constant), key its name and indices (("cam_bearing", i, j): crank i,
    disc j; ("pin_contact", j, k): disc j, pin k), rows (1, 20) for a scalar gap (compression > 0),
    (2, 20) for a bearing's relative displacement (force along it, no clearance)."""
    out = []
    rows = np.zeros((2, N))
    rows[:, SUN:SUN + 2] = np.eye(2)
    out.append((("sun_support",), "linear_vector", rows, K_SUN_SUPPORT))
    for i in range(3):
        radial = theta_c + CRANK_ANGLES[i]
        x = crank(i)
        # mesh: the sun's tooth moves along the line of action t with the sun (held), the
        # planet's by d_p . t - R_bp u_p (the contact is on the far side of its base circle)
        t = unit(radial + math.pi / 2 - OPERATING_PRESSURE_ANGLE)
        row = np.zeros((1, N))
        row[0, SUN:SUN + 2] = t
        row[0, x:x + 2] = -t
        row[0, x + 2] = PLANET_BASE_RADIUS
        out.append((("sun_planet_mesh", i), "linear_compression", row, K_MESH))
        # crank bearing: crank centre less the carrier hole at R_dc e(radial)
        rows = np.zeros((2, N))
        rows[:, x:x + 2] = np.eye(2)
        rows[:, CARRIER:CARRIER + 2] = -np.eye(2)
        rows[:, CARRIER + 2] = -CRANK_AXIS_RADIUS * normal(radial)
        out.append((("crank_bearing", i), "palmgren_vector", rows, C_CRANK))
        for j in range(2):
            # cam centre (R_e along chi from the crank axis) less the disc bore (R_dc along
            # the radial direction from the disc centre; the disc turns with the carrier)
            rows = np.zeros((2, N))
            rows[:, x:x + 2] = np.eye(2)
            rows[:, x + 2] = ECCENTRICITY * normal(chi(theta_c, j))
            y = disc(j)
            rows[:, y:y + 2] = -np.eye(2)
            rows[:, y + 2] = -CRANK_AXIS_RADIUS * normal(radial)
            out.append((("cam_bearing", i, j), "palmgren_vector", rows, C_CAM))
    for j in range(2):
        e_chi = unit(chi(theta_c, j))
        pitch_point = ECCENTRICITY * Z_PINS * e_chi
        centre = ECCENTRICITY * e_chi
        y = disc(j)
        for k in range(Z_PINS):
            pin = PIN_CIRCLE_RADIUS * unit(PIN_ANGLES[k])
            n = (pin - pitch_point) / np.linalg.norm(pin - pitch_point)
            # the disc's point on the normal through the pitch point: its moment arm about the
            # disc centre is (P - centre) x n, the same for every point of that line
            arm = (pitch_point - centre)[0] * n[1] - (pitch_point - centre)[1] * n[0]
            row = np.zeros((1, N))
            row[0, y:y + 2] = n
            row[0, y + 2] = arm
            out.append((("pin_contact", j, k), "palmgren_compression", row, C_PIN))
    rows = np.zeros((2, N))
    rows[:, CARRIER:CARRIER + 2] = np.eye(2)
    out.append((("carrier_bearing",), "palmgren_vector", rows, C_CARRIER))
    return out


ROTATIONS = np.zeros(N, bool)
ROTATIONS[[crank(i) + 2 for i in range(3)] + [disc(j) + 2 for j in range(2)] + [CARRIER + 2]] = True
REGULARISATION = np.where(ROTATIONS, REG_ROTATION, REG_TRANSLATION)


def palmgren(constant, deflection):
    """P = (C delta)^(10/9), its energy and slope (delta > 0)."""
    force = (constant * deflection) ** (10 / 9)
    return force, force * deflection * 9 / 19, force * 10 / 9 / deflection


def element_force(law, rows, constant, q):
    """The force (N) the element carries at q, as the vector of its gap (2-vector for
    bearings, along the relative displacement; 1-vector for scalar gaps)."""
    d = rows @ q
    size = np.linalg.norm(d)
    if size == 0 or (law.endswith("compression") and d[0] <= 0):
        return np.zeros_like(d)
    magnitude = constant * size if law.startswith("linear") else palmgren(constant, size)[0]
    return magnitude * d / size


def potential(q, external, parts):
    """Energy, gradient and Hessian of sum(element energies) + springs to ground - external . q."""
    energy = 0.5 * np.sum(REGULARISATION * q * q) - external @ q
    gradient = REGULARISATION * q - external
    hessian = np.diag(REGULARISATION)
    for _, law, rows, constant in parts:
        d = rows @ q
        size = np.linalg.norm(d)
        if size == 0 or (law.endswith("compression") and d[0] <= 0):
            continue
        if law.startswith("linear"):
            force, work, slope = constant * size, 0.5 * constant * size * size, constant
        else:
            force, work, slope = palmgren(constant, size)
        u = d / size
        local = slope * np.outer(u, u) + force / size * (np.eye(d.size) - np.outer(u, u))
        energy += work
        gradient += rows.T @ (force * u)
        hessian += rows.T @ local @ rows
    return energy, gradient, hessian


def static_state(load_torque=784.0, theta_c=0.0, external=None):
    """The equilibrium q (20) under a load torque on the carrier (resisting its motion),
    plus an optional external force vector (the d'Alembert load -M a_nom)."""
    parts = elements(theta_c)
    f = np.zeros(N) if external is None else np.array(external, float)
    f[CARRIER + 2] -= load_torque
    # unknowns in micrometres (rotations as micrometres at 50 mm): a well-scaled problem
    scale = np.where(ROTATIONS, 1e-6 / 0.05, 1e-6)

    def scaled(x):
        energy, gradient, hessian = potential(x * scale, f, parts)
        return energy, gradient * scale, hessian * np.outer(scale, scale)

    start = np.zeros(N)
    start[CARRIER + 2] = -1.0
    found = minimize(lambda x: scaled(x)[0], start, jac=lambda x: scaled(x)[1], hess=lambda x: scaled(x)[2],
                     method="trust-exact", options={"gtol": 1e-10})
    assert found.success, found.message
    return found.x * scale
