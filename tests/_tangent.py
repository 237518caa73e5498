"""The check that the assembled tangent is the derivative of the internal force, shared
by the element tests of every force law."""

import numpy as np

from rvmodel.reducer.elements import N_DOF
from rvmodel.solvers import static_equilibrium


def assert_tangent_is_the_derivative(model, theta: float, damping: bool, seed: int = 1) -> np.ndarray:
    """At the static equilibrium at ``theta``, with random gap rates and a Newmark c1, every
    column of the tangent K matches central differences of F (the damping terms included
    when ``damping``); returns the equilibrium q."""
    q, _ = static_equilibrium(model, theta)
    A, b = model.geometry_at(theta)
    rng = np.random.default_rng(seed)
    Adot = rng.normal(size=A.shape) * 1e-3 * (A != 0)
    bdot = rng.normal(size=b.shape) * 1e-6
    m_eq = model.reduced_masses(A)
    c1 = 3e3  # dq'/dq of a Newmark step
    v0 = rng.normal(size=N_DOF) * 1e-5

    def force(qq):
        F = np.empty(N_DOF)
        K = np.empty((N_DOF, N_DOF))
        model.internal(qq, v0 + c1 * (qq - q), c1, A, b, Adot, bdot, m_eq, damping, F, K)
        return F, K

    _, K0 = force(q)
    for k in range(N_DOF):
        h = 1e-10 if model.length_scale[k] == 1.0 else 1e-10 / 0.05
        dq = np.zeros(N_DOF)
        dq[k] = h
        numeric = (force(q + dq)[0] - force(q - dq)[0]) / (2 * h)
        assert np.allclose(K0[:, k], numeric, rtol=1e-5, atol=1e-6 * np.abs(K0).max()), k
    return q
