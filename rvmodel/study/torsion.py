"""The catalogue's acceptance figures from a torsion test (:mod:`rvmodel.solvers.torsion`).

A reducer catalogue (the RV-E series': Nabtesco, "Precision reduction gear RV, E
series", the section "Rigidity and lost motion") draws the hysteresis curve of
the output twist against an output torque swept 0 -> +T_r -> -T_r -> +T_r with
the input locked, and reads three figures off it:

* lost motion: the twist between the curve's mid-points at +3 % and -3 % of the
  rated torque T_r, the mid-point being halfway between the unloading and the
  loading branch at that torque;
* torsional rigidity: (T_r / 2) / (twist(100 %) - twist(50 %)), the slope of
  the mid-line between half and full rated torque;
* hysteresis loss: the curve's width (unloading less loading branch) at zero
  torque.

The RV-80E's catalogue states a lost motion of at most 1 arcmin and a rigidity
of 196 N m/arcmin.  Without friction the branches coincide (the model's static
problem has one solution per torque), so the mid-line is the curve itself and
the hysteresis loss is zero.

Example
-------
>>> torque = np.array([0.0, 50.0, 100.0, 50.0, 0.0, -50.0, -100.0, -50.0, 0.0, 50.0, 100.0])
>>> twist = 1e-4 * np.sign(torque) + torque * 1e-6  # a free play of 2e-4 rad, then linear
>>> figures = torsion_figures(torque, twist, rated_torque=100.0)
>>> round(figures["hysteresis_loss_arcmin"], 9), round(figures["torsional_rigidity_n_m_per_arcmin"] / 60 * 3600 * 180 / np.pi, 3)
(0.0, 1000000.0)
"""

from __future__ import annotations

from dataclasses import dataclass
import math

import numpy as np

from rvmodel.metrics import ARCMIN_PER_RAD
from rvmodel.io.validation import integer, mapping, number

__all__ = ["LOST_MOTION_FRACTION", "FRICTION_NOTE", "hysteresis_branches", "branch_labels", "mid_line_twist",
           "lost_motion", "torsional_rigidity", "hysteresis_loss", "torsion_figures", "TorsionSettings",
           "FIGURE_NAMES"]

#: The catalogue reads lost motion at +-3 % of the rated torque.
LOST_MOTION_FRACTION = 0.03
#: The three figures, with their units, as the tables name them.
FIGURE_NAMES = ("lost_motion_arcmin", "torsional_rigidity_n_m_per_arcmin", "hysteresis_loss_arcmin")
#: What the model leaves out, said beside every figure it writes.
FRICTION_NOTE = ("no friction in the model: the loading and unloading branches coincide and the hysteresis "
                 "loss is zero; lost motion comes from the clearances and the soft start of the Palmgren law")


def hysteresis_branches(torque, twist) -> list[tuple[int, np.ndarray, np.ndarray]]:
    """The load path cut into its monotone runs: (direction +1 / -1, torque, twist) each,
    every run from the turning point where it starts to the one where it ends."""
    torque, twist = np.asarray(torque, float), np.asarray(twist, float)
    if torque.ndim != 1 or torque.shape != twist.shape or torque.size < 2:
        raise ValueError("torque, twist: expected two 1-D arrays of the same length, at least two points")
    steps = np.sign(np.diff(torque))
    runs, start, current = [], 0, 0
    for k, step in enumerate(steps):  # step k goes from point k to point k + 1
        if step == 0 or step == current:
            continue
        if current != 0:  # a turn at point k
            runs.append((int(current), torque[start:k + 1], twist[start:k + 1]))
            start = k
        current = step
    if current != 0:
        runs.append((int(current), torque[start:], twist[start:]))
    return runs


def branch_labels(torque) -> list[str]:
    """A label per point of the path: 'initial' for the first run (from the unloaded
    reducer), then 'unloading' (torque falling) and 'loading' (torque rising); a turning
    point belongs to the run it ends."""
    torque = np.asarray(torque, float)
    labels = ["initial"] * torque.size
    runs = hysteresis_branches(torque, np.zeros_like(torque))
    k = runs[0][1].size - 1 if runs else torque.size - 1
    for direction, values, _ in runs[1:]:
        for _ in range(values.size - 1):
            k += 1
            labels[k] = "unloading" if direction < 0 else "loading"
    return labels


def _on_run(direction, run_torque, run_twist, at):
    order = slice(None) if direction > 0 else slice(None, None, -1)
    return np.interp(at, run_torque[order], run_twist[order])


def mid_line_twist(torque, twist, at) -> np.ndarray:
    """The twist of the curve's mid-line at torque(s) ``at``: halfway between the last
    unloading run and the last loading run after the first turn that reach ``at``.

    A path that never turns (a plain load sweep) is its own mid-line."""
    at = np.atleast_1d(np.asarray(at, float))
    runs = hysteresis_branches(torque, twist)
    if not runs:
        raise ValueError("torque: the load path does not move")
    if len(runs) == 1:
        direction, t, w = runs[0]
        _check_reach(t, at)
        return _on_run(direction, t, w, at)
    values = []
    for wanted in (-1, 1):
        later = [run for run in runs[1:] if run[0] == wanted]
        if not later:
            raise ValueError("torque: the load path needs an unloading and a loading run after the first turn")
        direction, t, w = later[-1]
        _check_reach(t, at)
        values.append(_on_run(direction, t, w, at))
    return 0.5 * (values[0] + values[1])


def _check_reach(run_torque, at):
    low, high = run_torque.min(), run_torque.max()
    slack = 1e-9 * max(abs(low), abs(high))
    if np.any(at < low - slack) or np.any(at > high + slack):
        raise ValueError(f"torque: the load path runs from {low:g} to {high:g} N m and does not reach "
                         f"{at.min():g} .. {at.max():g} N m, where the figure is read")


def lost_motion(torque, twist, rated_torque) -> float:
    """Twist (the unit of ``twist``) between the mid-line at +3 % and at -3 % of the rated torque."""
    plus, minus = mid_line_twist(torque, twist, [LOST_MOTION_FRACTION * rated_torque,
                                                 -LOST_MOTION_FRACTION * rated_torque])
    return float(plus - minus)


def torsional_rigidity(torque, twist, rated_torque) -> float:
    """(T_r / 2) / (twist(T_r) - twist(T_r / 2)) on the mid-line (N m per unit of ``twist``)."""
    full, half = mid_line_twist(torque, twist, [rated_torque, 0.5 * rated_torque])
    return float(0.5 * rated_torque / (full - half))


def hysteresis_loss(torque, twist) -> float:
    """Width of the curve at zero torque: the last unloading run's twist less the last
    loading run's (0 for a path that does not turn)."""
    runs = hysteresis_branches(torque, twist)
    later = {direction: (t, w) for direction, t, w in runs[1:]}
    if -1 not in later or 1 not in later:
        return 0.0
    falling = _on_run(-1, *later[-1], 0.0)
    rising = _on_run(1, *later[1], 0.0)
    return float(falling - rising)


def torsion_figures(torque, twist_rad, rated_torque) -> dict[str, float]:
    """The three catalogue figures of one curve (twist in rad): ``lost_motion_arcmin``,
    ``torsional_rigidity_n_m_per_arcmin``, ``hysteresis_loss_arcmin``."""
    rated_torque = float(rated_torque)
    if not (math.isfinite(rated_torque) and rated_torque > 0):
        raise ValueError(f"rated_torque: expected a positive torque (N m), got {rated_torque!r}")
    return {"lost_motion_arcmin": lost_motion(torque, twist_rad, rated_torque) * ARCMIN_PER_RAD,
            "torsional_rigidity_n_m_per_arcmin": torsional_rigidity(torque, twist_rad, rated_torque)
            / ARCMIN_PER_RAD,
            "hysteresis_loss_arcmin": hysteresis_loss(torque, twist_rad) * ARCMIN_PER_RAD}


@dataclass(frozen=True)
class TorsionSettings:
    """The ``torsion`` section of a simulation config.

    rated_torque_n_m
        T_r of the load path (N m > 0); None: the magnitude of the operating load.
    points_per_quarter
        torque steps from 0 to T_r (an integer >= 1); the path has 5 n + 1 points.
    output_angle_deg
        the output angle(s) at which the input is locked (a number or a list).
    angles_per_revolution
        instead of ``output_angle_deg``: this many angles evenly over one output
        revolution, from 0.
    """

    rated_torque_n_m: float | None = None
    points_per_quarter: int = 16
    output_angle_deg: tuple = (0.0,)
    angles_per_revolution: int | None = None

    @classmethod
    def from_dict(cls, values: dict | None, where: str = "torsion") -> "TorsionSettings":
        """Validate a config mapping (every field optional); ``where`` is its dotted path.

        >>> TorsionSettings.from_dict({"output_angle_deg": 30, "points_per_quarter": 8}).angles_deg().tolist()
        [30.0]
        """
        values = mapping(values, where, {"rated_torque_n_m", "points_per_quarter", "output_angle_deg",
                                         "angles_per_revolution"})
        rated = values.get("rated_torque_n_m")
        if rated is not None:
            rated = number(rated, f"{where}.rated_torque_n_m", above=0.0, unit="N m")
        points = integer(values.get("points_per_quarter", 16), f"{where}.points_per_quarter", at_least=1,
                         at_most=10_000, why="torque steps from 0 to the rated torque; the sweep needs points")
        per_rev = values.get("angles_per_revolution")
        if per_rev is not None:
            if "output_angle_deg" in values:
                raise ValueError(f"{where}.angles_per_revolution: give it or {where}.output_angle_deg, not both")
            per_rev = integer(per_rev, f"{where}.angles_per_revolution", at_least=1, at_most=100_000)
        angles = values.get("output_angle_deg", 0.0)
        listed = list(angles) if isinstance(angles, (list, tuple)) else [angles]
        if not listed:
            raise ValueError(f"{where}.output_angle_deg: expected at least one output angle (deg)")
        listed = [number(a, f"{where}.output_angle_deg[{k}]" if isinstance(angles, (list, tuple))
                         else f"{where}.output_angle_deg", unit="deg") for k, a in enumerate(listed)]
        return cls(rated_torque_n_m=rated, points_per_quarter=points, output_angle_deg=tuple(listed),
                   angles_per_revolution=per_rev)

    def to_dict(self) -> dict:
        """The mapping :meth:`from_dict` reads back to the same settings.

        >>> TorsionSettings.from_dict({"points_per_quarter": 8}).to_dict()
        {'points_per_quarter': 8, 'output_angle_deg': [0.0]}
        """
        out = {"points_per_quarter": self.points_per_quarter}
        if self.rated_torque_n_m is not None:
            out["rated_torque_n_m"] = self.rated_torque_n_m
        if self.angles_per_revolution is not None:
            out["angles_per_revolution"] = self.angles_per_revolution
        else:
            out["output_angle_deg"] = list(self.output_angle_deg)
        return out

    def angles_deg(self) -> np.ndarray:
        """The output angles (deg) at which the input is locked."""
        if self.angles_per_revolution is not None:
            return 360.0 * np.arange(self.angles_per_revolution) / self.angles_per_revolution
        return np.array(self.output_angle_deg, float)

    def rated_torque(self, operating) -> float:
        """T_r: the configured one, else |operating load| (which must then be non-zero)."""
        rated = self.rated_torque_n_m if self.rated_torque_n_m is not None else abs(operating.load_torque)
        if not rated > 0:
            raise ValueError("torsion.rated_torque_n_m: the operating load is zero; give the rated torque (N m)")
        return rated


