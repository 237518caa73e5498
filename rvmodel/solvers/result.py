"""The result object both solvers return."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from rvmodel.metrics import ARCSEC_PER_RAD
from rvmodel.reducer.elements import N_ELEMENTS, ELEMENT_GROUPS, DOF_NAMES, CARRIER_DOFS

__all__ = ["SolverResult", "ConvergenceError", "NEWTON_STATUS"]

NEWTON_STATUS = {1: "too many Newton iterations", 2: "line search found no decrease of the residual",
                 3: "non-finite residual or singular Newton matrix",
                 4: "the motion left the range of physical deviations (an unstable time integration)",
                 5: "TE(t) did not converge with the time step"}
MOTION_UNSTABLE = 4  # status of the dynamic sweep (after the Newton ones)
RESOLUTION_UNCONVERGED = 5  # status of the dynamic solver's resolution check


class ConvergenceError(RuntimeError):
    """A solve failed: raised instead of returning NaN or an unconverged state.

    ``status`` is a key of NEWTON_STATUS.  For RESOLUTION_UNCONVERGED, ``step`` is the
    finest time steps per crank revolution tried and ``residual`` the TE change (rad)
    the last check found; otherwise ``step`` is the failed step and ``residual`` the
    scaled Newton residual (N) or, for MOTION_UNSTABLE, the deviation (m).
    """

    def __init__(self, solver: str, step: int, output_angle: float, status: int, residual: float):
        self.solver, self.step, self.output_angle, self.status, self.residual = (
            solver, step, output_angle, status, residual)
        where = f"at step {step} (output angle {np.degrees(output_angle):.6f} deg)"
        if status == RESOLUTION_UNCONVERGED:
            found = (f"the resolution check still finds {residual * ARCSEC_PER_RAD:.3g} arcsec (output angle "
                     f"{np.degrees(output_angle):.4f} deg)" if np.isfinite(residual) else
                     "the first run to succeed, which a finer one would have to confirm")
            message = (f"{solver} solver: {NEWTON_STATUS[status]}: at {step} steps per crank revolution, the "
                       f"finest tried, {found}. Allow more refinements (max_refinements), start from more "
                       "steps, or add numerical damping.")
        elif status == MOTION_UNSTABLE:
            message = (f"{solver} solver: {NEWTON_STATUS[status]} {where}: a deviation from the theoretical "
                       f"motion of {residual * 1e3:.4g} mm. "
                       "Try more steps per crank revolution or more numerical damping.")
        else:
            message = (f"{solver} solver: Newton failed {where}: {NEWTON_STATUS.get(status, status)}; scaled "
                       f"residual {residual:.3e} N. Try more steps per crank revolution, or check the error set "
                       "for unphysical magnitudes.")
        super().__init__(message)

    def __reduce__(self):  # picklable, notes included, so that it crosses process boundaries (joblib workers)
        return type(self), (self.solver, self.step, self.output_angle, self.status, self.residual), self.__dict__


@dataclass
class SolverResult:
    """Solution over one steady-state output revolution.

    Attributes
    ----------
    solver : 'quasistatic' or 'dynamic'
    output_angle : carrier (output) angle theta_c of each recorded step (rad)
    time : time of each step (s), theta_c / omega_c
    q : DOF deviations (steps, 20), SI (m, rad); column names in ``dof_names``
    newton_iterations, residual_norm : per step convergence record
    steps_per_crank_rev : resolution
    model : the :class:`~rvmodel.reducer.model.ReducerModel` solved
    """

    solver: str
    output_angle: np.ndarray
    time: np.ndarray
    q: np.ndarray
    newton_iterations: np.ndarray
    residual_norm: np.ndarray
    steps_per_crank_rev: int
    model: object = field(repr=False)
    options: dict = field(default_factory=dict)

    dof_names = DOF_NAMES

    @property
    def te(self) -> np.ndarray:
        """Output transmission error TE(t) (rad), positive ahead of the theoretical output: the
        carrier's u_ca, less the carrier's torsion under the load where the parameters have
        one (:meth:`rvmodel.reducer.model.ReducerModel.output_twist`)."""
        return self.model.output_twist(self.q[:, CARRIER_DOFS[2]])

    def element_forces(self, group: str | None = None) -> np.ndarray:
        """Elastic element forces (N) at every step, shape (steps, elements of ``group``).

        Groups: sun_support, sun_planet_mesh, crank_bearing, cam_bearing, pin_contact, carrier_bearing.
        """
        if group is not None and group not in ELEMENT_GROUPS:
            raise ValueError(f"element_forces: unknown group {group!r}; expected one of {sorted(ELEMENT_GROUPS)}")
        out = np.empty((self.q.shape[0], N_ELEMENTS))
        for n, (angle, q) in enumerate(zip(self.output_angle, self.q)):
            out[n] = self.model.element_forces(q, angle)
        return out if group is None else out[:, ELEMENT_GROUPS[group]]

    def input_torque(self) -> np.ndarray:
        """Torque the input applies to the sun at every step (N m)."""
        return self.element_forces() @ self.model.sun_rotation_coefficient

    @property
    def time_steps_per_crank_rev(self) -> int:
        """The integration's steps per crank revolution: the dynamic solver may refine
        the time step below the recording grid's (``options``); else the grid's."""
        return int(self.options.get("time_steps_per_crank_rev", self.steps_per_crank_rev))

    @property
    def max_newton_iterations(self) -> int:
        return int(self.newton_iterations.max())
