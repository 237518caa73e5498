"""Selective assembly as an assignment problem over an additive response model.

A product (here: a reducer) is put together from parts drawn from lots.  Each
unit has fixed parts and a number of *slots* (e.g. disc position 1, crank
position 2); every slot kind draws from one lot, several slot kinds may share
a lot (the three crank positions), and a part is used at most once.  The
response of a unit (a waveform over T samples) is modelled as additive:

    r_u = base_u + sum over slots s of c_s[part in s of unit u]

with ``c_s[p]`` the response change that part p brings in slot kind s (its
row of ``contributions[s]``).  A metric maps a response to a number (e.g.
the peak-to-peak of a waveform), and the objective is either

``'yield'``  fewest units whose metric exceeds ``limit``, then the least sum
             of the metrics;
``'worst'``  the least worst metric, then the least sum.

:func:`assign` solves one slot kind for all units at once, the others held:
an exact linear (or bottleneck) assignment, scipy's
``linear_sum_assignment`` on an (units x candidates) cost matrix.  Every slot
kind covers every unit, so the objective of the whole assembly never gets
worse from one such step: :func:`block_assignment` repeats them over the slot
kinds until a sweep changes nothing (block coordinate descent), from the given
start and from random ones, and then kicks the best assembly out of its local
optimum (two slot kinds reshuffled) and descends again (iterated local search).
Each step is exact; the whole is a local search, which
:func:`brute_force_assignment` checks on tiny lots.

Reference: Burkard, Dell'Amico & Martello (2012), *Assignment Problems*,
SIAM, ch. 4 (linear sum) and 6.2 (bottleneck assignment); Crouse (2016),
IEEE Trans. Aerosp. Electron. Syst. 52(4), 1679-1696 (the algorithm of
``linear_sum_assignment``).

Example
-------
>>> base = np.zeros((2, 3))
>>> c = np.array([[1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])         # two parts, one slot kind
>>> p2p = lambda r: r.max(axis=-1) - r.min(axis=-1)
>>> result = block_assignment(base + [[0, 0, 1], [0, 0, 0]], [("lot", c)], p2p, "worst")
>>> result.parts[0].tolist(), result.metrics.tolist()           # unit 1 gets the part that cancels
([1, 0], [0.0, 1.0])
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import permutations, product

import numpy as np
from scipy.optimize import linear_sum_assignment

__all__ = ["OBJECTIVES", "assign", "objective_key", "AssignmentResult", "block_assignment", "milp_assignment",
           "brute_force_assignment", "random_assignment", "unit_metrics"]

OBJECTIVES = ("yield", "worst")


def _check_objective(objective, limit):
    if objective not in OBJECTIVES:
        raise ValueError(f"objective: expected one of {list(OBJECTIVES)}, got {objective!r}")
    if objective == "yield" and (limit is None or not np.isfinite(limit)):
        raise ValueError("limit: the 'yield' objective needs a finite spec limit")


def assign(cost: np.ndarray, objective: str = "yield", limit: float | None = None) -> np.ndarray:
    """The candidate (column) of each unit (row), all distinct, that is best for ``objective``.

    ``cost`` is (units, candidates) with candidates >= units, the metric each unit
    would have with each candidate.  'yield': least count over ``limit``, then least
    sum (a big-M linear assignment: the count term outweighs any sum).  'worst': the
    bottleneck assignment (least maximum, by bisection over the sorted costs, each
    step a feasibility check by linear assignment), then the least sum among those.

    >>> assign(np.array([[1.0, 5.0], [2.0, 9.0]]), "worst").tolist()
    [1, 0]
    """
    cost = np.asarray(cost, dtype=float)
    n, m = cost.shape
    if m < n:
        raise ValueError(f"cost: {n} units but only {m} candidates")
    if objective == "sum":
        return linear_sum_assignment(cost)[1]
    _check_objective(objective, limit)
    if objective == "yield":
        big = n * (np.abs(cost).max() + 1.0)
        _, columns = linear_sum_assignment(cost + big * (cost > limit))
        return columns
    values = np.unique(cost)
    low, high = 0, values.size - 1  # the least feasible threshold index
    while low < high:
        middle = (low + high) // 2
        rows, columns = linear_sum_assignment((cost > values[middle]).astype(float))
        if (cost[rows, columns] > values[middle]).any():
            low = middle + 1
        else:
            high = middle
    threshold = values[low]
    big = n * (np.abs(cost).max() + 1.0)
    _, columns = linear_sum_assignment(np.where(cost > threshold, cost + big, cost))
    return columns


def objective_key(metrics: np.ndarray, objective: str, limit: float | None = None) -> tuple:
    """What ``objective`` minimises, lexicographically: (count over limit, sum) or (max, sum).
    The numbers are rounded to 12 significant digits, so that the same units summed in
    another order compare equal and the tie-break decides."""
    metrics = np.asarray(metrics, dtype=float)
    if objective == "sum":
        return (_rounded(metrics.sum()),)
    if objective == "yield":
        return int(np.sum(metrics > limit)), _rounded(metrics.sum())
    return _rounded(metrics.max()), _rounded(metrics.sum())


def _rounded(value) -> float:
    return float(f"{float(value):.12g}")


@dataclass
class AssignmentResult:
    """``parts[s]`` the part of slot kind s in each unit (indices into its lot), each unit's
    metric under the additive model, and the objective's key."""

    parts: list
    metrics: np.ndarray
    key: tuple
    sweeps: int = 0


def _lots(slot_kinds):
    lots: dict = {}
    for s, (lot, contributions) in enumerate(slot_kinds):
        size = np.asarray(contributions).shape[0]
        if lots.setdefault(lot, size) != size:
            raise ValueError(f"slot_kinds[{s}]: lot {lot!r} has {lots[lot]} parts in another slot kind, {size} here")
    return lots


def unit_metrics(base, slot_kinds, parts, metric) -> np.ndarray:
    """Each unit's metric under the additive model for an assignment ``parts``."""
    response = np.array(base, dtype=float)
    for (_, contributions), chosen in zip(slot_kinds, parts):
        response = response + np.asarray(contributions)[np.asarray(chosen)]
    return metric(response)


def random_assignment(n_units: int, slot_kinds, rng) -> list:
    """A uniformly random assembly: each lot's parts shuffled into its slots."""
    lots = _lots(slot_kinds)
    order = {lot: rng.permutation(size) for lot, size in lots.items()}
    taken = {lot: 0 for lot in lots}
    parts = []
    for lot, _ in slot_kinds:
        parts.append(order[lot][taken[lot]:taken[lot] + n_units])
        taken[lot] += n_units
    return parts


def _check(base, slot_kinds):
    base = np.asarray(base, dtype=float)
    n_units = base.shape[0]
    lots = _lots(slot_kinds)
    for lot, size in lots.items():
        need = n_units * sum(1 for name, _ in slot_kinds if name == lot)
        if size < need:
            raise ValueError(f"lot {lot!r}: {size} parts for {need} slots ({n_units} units)")
    return base, n_units


def block_assignment(base, slot_kinds, metric, objective="yield", limit=None, start=None,
                     n_starts: int = 8, n_kicks: int = 100, seed: int = 0, max_sweeps: int = 50) -> AssignmentResult:
    """The best assembly found by block coordinate descent over the slot kinds, restarted.

    Parameters
    ----------
    base : (units, T) array, the response of each unit's fixed parts.
    slot_kinds : list of (lot name, (parts, T) array of contributions).
    metric : callable mapping responses (..., T) to metrics (...).
    objective, limit : see the module docstring.
    start : an assignment (list of index arrays, one per slot kind) to start from, e.g.
        the as-built assembly; ``n_starts`` random starts (seeded) are tried too.
    n_kicks : then, as an iterated local search, this many times: the best assembly so
        far with two slot kinds dealt anew (each with another slot kind of its lot, so that
        parts move between crank positions), descended again, kept if better.

    Returns the best :class:`AssignmentResult` found.
    """
    _check_objective(objective, limit)
    base, n_units = _check(base, slot_kinds)
    rng = np.random.default_rng(seed)
    starts = ([list(map(np.asarray, start))] if start is not None else [])
    starts += [random_assignment(n_units, slot_kinds, rng) for _ in range(n_starts)]
    best = None
    for parts in starts:
        result = _descend(base, slot_kinds, [p.copy() for p in parts], metric, objective, limit, max_sweeps)
        if best is None or result.key < best.key:
            best = result
    for _ in range(n_kicks):
        parts = _kicked(best.parts, slot_kinds, rng)
        result = _descend(base, slot_kinds, parts, metric, objective, limit, max_sweeps)
        if result.key < best.key:
            best = result
    return best


def _kicked(parts, slot_kinds, rng) -> list:
    """``parts`` with two random slot kinds (one if there is one) dealt anew: each with a
    partner slot kind of its lot, if the lot has another (the crank positions), so that
    parts also move between positions, which no single step can do; the kind, its partner
    and the lot's spares are pooled and dealt in random order."""
    parts = [p.copy() for p in parts]
    for s in rng.choice(len(slot_kinds), size=min(2, len(slot_kinds)), replace=False):
        lot = slot_kinds[s][0]
        partners = [t for t, (other, _) in enumerate(slot_kinds) if other == lot and t != s]
        group = [int(s)] + ([int(rng.choice(partners))] if partners else [])
        held = {int(p) for t, (other, _) in enumerate(slot_kinds) if other == lot and t not in group
                for p in parts[t]}
        pool = rng.permutation([p for p in range(np.asarray(slot_kinds[s][1]).shape[0]) if p not in held])
        for k, t in enumerate(group):
            parts[t] = pool[k * parts[t].size:(k + 1) * parts[t].size]
    return parts


_POWER = 8  # the exponent of the smoothed worst case: sum of (m / m_ref)^8 weighs the worst units most


def _descend(base, slot_kinds, parts, metric, objective, limit, max_sweeps) -> AssignmentResult:
    """Block coordinate descent from ``parts``.  For 'worst' a descent on the smoothed worst
    case sum_u (m_u / m_ref)^8 (a separable cost, so each block step is an exact linear
    assignment that sees every unit, not only the bottleneck) comes first, then the
    bottleneck descent from where it ends."""
    if objective == "worst":
        contributions = [np.asarray(c, dtype=float) for _, c in slot_kinds]
        reference = metric(base + sum(c[p] for c, p in zip(contributions, parts))).max()
        smooth = _block_descent(base, slot_kinds, parts, lambda r: (metric(r) / reference) ** _POWER, "sum",
                                None, max_sweeps)
        parts = smooth.parts
    return _block_descent(base, slot_kinds, parts, metric, objective, limit, max_sweeps)


def _block_descent(base, slot_kinds, parts, metric, objective, limit, max_sweeps) -> AssignmentResult:
    contributions = [np.asarray(c, dtype=float) for _, c in slot_kinds]
    total = base + sum(c[p] for c, p in zip(contributions, parts))
    key = objective_key(metric(total), objective, limit)
    for sweep in range(1, max_sweeps + 1):
        improved = False
        for s, (lot, _) in enumerate(slot_kinds):
            used = set()
            for t, (other, _) in enumerate(slot_kinds):
                if t != s and other == lot:
                    used.update(parts[t].tolist())
            candidates = np.array([p for p in range(contributions[s].shape[0]) if p not in used])
            rest = total - contributions[s][parts[s]]
            cost = metric(rest[:, None, :] + contributions[s][candidates][None, :, :])
            chosen = candidates[assign(cost, objective, limit)]
            new_total = rest + contributions[s][chosen]
            new_key = objective_key(metric(new_total), objective, limit)
            if new_key < key:
                parts[s], total, key, improved = chosen, new_total, new_key, True
        if not improved:
            return AssignmentResult(parts, metric(total), key, sweep)
    return AssignmentResult(parts, metric(total), key, max_sweeps)


def brute_force_assignment(base, slot_kinds, metric, objective="yield", limit=None) -> AssignmentResult:
    """The optimum by enumerating every assembly (tiny lots only: the count is the product
    over lots of parts! / (parts - slots)!)."""
    _check_objective(objective, limit)
    base, n_units = _check(base, slot_kinds)
    lots = _lots(slot_kinds)
    kinds_of = {lot: [s for s, (name, _) in enumerate(slot_kinds) if name == lot] for lot in lots}
    best = None
    for choice in product(*[permutations(range(lots[lot]), n_units * len(kinds_of[lot])) for lot in lots]):
        parts = [None] * len(slot_kinds)
        for lot, picked in zip(lots, choice):
            for k, s in enumerate(kinds_of[lot]):
                parts[s] = np.array(picked[k * n_units:(k + 1) * n_units])
        metrics = unit_metrics(base, slot_kinds, parts, metric)
        key = objective_key(metrics, objective, limit)
        if best is None or key < best.key:
            best = AssignmentResult(parts, metrics, key)
    return best


def milp_assignment(base, slot_kinds, metric: str = "p2p", objective: str = "yield", limit=None,
                    time_limit: float = 60.0, max_rounds: int = 50) -> AssignmentResult:
    """The exact optimum of the additive model, by mixed-integer linear programming
    (``scipy.optimize.milp``, HiGHS), for ``metric`` 'p2p' (max - min of the response)
    or 'max_abs'.

    Binary x[s, u, p] puts part p in slot kind s of unit u; each unit's response is
    linear in x, and its metric is bounded by hi_u >= r_u(t), lo_u <= r_u(t) (p2p:
    hi_u - lo_u; max_abs: hi_u >= -r_u(t)).  'worst' minimises the largest bound,
    then (the largest fixed) the sum; 'yield' maximises the units whose bound is within
    ``limit`` (big-M), then (their count fixed) minimises the sum.  Only some samples t
    enter (constraint generation): the solution's own worst samples are added until
    its metrics on every sample equal the bounds, so the result is exact; it raises
    RuntimeError if the solver does not prove optimality within ``time_limit`` seconds.
    """
    from scipy.optimize import Bounds, LinearConstraint, milp
    from scipy.sparse import coo_matrix
    _check_objective(objective, limit)
    if metric not in ("p2p", "max_abs"):
        raise ValueError(f"metric: expected 'p2p' or 'max_abs', got {metric!r}")
    base, n_units = _check(base, slot_kinds)
    evaluate = (lambda r: r.max(axis=-1) - r.min(axis=-1)) if metric == "p2p" else (lambda r: np.abs(r).max(axis=-1))
    contributions = [np.asarray(c, dtype=float) for _, c in slot_kinds]
    offsets = np.cumsum([0] + [n_units * c.shape[0] for c in contributions])
    n_x, lots = int(offsets[-1]), _lots(slot_kinds)
    hi, lo = n_x + np.arange(n_units), n_x + n_units + np.arange(n_units)
    extra = n_x + 2 * n_units  # z ('worst') or y_u ('yield')
    n_vars = extra + (1 if objective == "worst" else n_units)
    spread = (evaluate(base) + sum(evaluate(c).max() for c in contributions)).max() + 1.0  # a bound of any metric

    def x_index(s, u, p):
        return offsets[s] + u * contributions[s].shape[0] + p

    rows, cols, vals, low, high = [], [], [], [], []

    def add(entries, lower, upper):
        r = len(low)
        for c, v in entries:
            rows.append(r)
            cols.append(c)
            vals.append(v)
        low.append(lower)
        high.append(upper)

    for s, c in enumerate(contributions):      # each slot filled once
        for u in range(n_units):
            add([(x_index(s, u, p), 1.0) for p in range(c.shape[0])], 1.0, 1.0)
    for lot, size in lots.items():             # each part used at most once
        kinds = [s for s, (name, _) in enumerate(slot_kinds) if name == lot]
        for p in range(size):
            add([(x_index(s, u, p), 1.0) for s in kinds for u in range(n_units)], -np.inf, 1.0)
    for u in range(n_units):                   # metric bound of unit u: hi_u - lo_u or hi_u
        bound = [(hi[u], 1.0)] + ([(lo[u], -1.0)] if metric == "p2p" else [])
        if objective == "worst":
            add(bound + [(extra, -1.0)], -np.inf, 0.0)
        else:
            add(bound + [(extra + u, spread)], -np.inf, limit + spread)
    structural = len(low)

    def sample_rows(u, t):
        terms = [(x_index(s, u, p), -c[p, t]) for s, c in enumerate(contributions) for p in range(c.shape[0])]
        add([(hi[u], 1.0)] + terms, base[u, t], np.inf)                   # hi_u >= r_u(t)
        if metric == "p2p":
            add([(lo[u], 1.0)] + terms, -np.inf, base[u, t])              # lo_u <= r_u(t)
        else:
            add([(hi[u], 1.0)] + [(i, -v) for i, v in terms], -base[u, t], np.inf)  # hi_u >= -r_u(t)

    samples = [set() for _ in range(n_units)]
    for u in range(n_units):
        for t in range(0, base.shape[1], max(1, base.shape[1] // 16)):
            samples[u].add(t)
            sample_rows(u, t)

    integrality = np.zeros(n_vars)
    integrality[:n_x] = 1
    integrality[extra:] = 1 if objective == "yield" else 0
    upper = np.full(n_vars, np.inf)
    upper[:n_x] = 1
    lower = np.full(n_vars, -np.inf)
    lower[:n_x] = 0
    if objective == "yield":
        lower[extra:], upper[extra:] = 0, 1
    sums = np.zeros(n_vars)
    sums[hi] = 1.0
    if metric == "p2p":
        sums[lo] = -1.0
    first = np.zeros(n_vars)
    if objective == "worst":
        first[extra] = 1.0
    else:
        first[extra:] = -1.0

    def solve(cost, fixed):
        for _ in range(max_rounds):
            matrix = coo_matrix((vals, (rows, cols)), shape=(len(low), n_vars)).tocsr()
            constraints = [LinearConstraint(matrix, low, high)] + fixed
            result = milp(cost, integrality=integrality, bounds=Bounds(lower, upper), constraints=constraints,
                          options={"time_limit": time_limit, "mip_rel_gap": 0.0})
            if result.status != 0:
                raise RuntimeError(f"milp_assignment: the solver stopped without a proven optimum: {result.message}")
            x = np.round(result.x[:n_x]).astype(int)
            parts = [np.array([int(np.flatnonzero(x[offsets[s] + u * c.shape[0]:offsets[s] + (u + 1) * c.shape[0]])[0])
                               for u in range(n_units)]) for s, c in enumerate(contributions)]
            response = base + sum(c[p] for c, p in zip(contributions, parts))
            bounds = result.x[hi] - (result.x[lo] if metric == "p2p" else 0.0)
            true = evaluate(response)
            # the bounds see only some samples: add each unit's worst ones until they see all
            short = np.flatnonzero(true > bounds + 1e-9 * (1.0 + np.abs(true)))
            if short.size == 0:
                return parts, result
            for u in short:
                for t in (int(response[u].argmax()), int(response[u].argmin()) if metric == "p2p"
                          else int(np.abs(response[u]).argmax())):
                    if t not in samples[u]:
                        samples[u].add(t)
                        sample_rows(u, t)
        raise RuntimeError(f"milp_assignment: no exact optimum after {max_rounds} rounds of samples")

    parts, result = solve(first, [])
    best = objective_key(unit_metrics(base, slot_kinds, parts, evaluate), objective, limit)
    if objective == "worst":
        fix = np.zeros(n_vars)
        fix[extra] = 1.0
        fixed = [LinearConstraint(fix[None, :], -np.inf, best[0] * (1 + 1e-12) + 1e-12)]
    else:
        fix = np.zeros(n_vars)
        fix[extra:] = 1.0
        fixed = [LinearConstraint(fix[None, :], n_units - best[0], np.inf)]
    parts, _ = solve(sums, fixed)
    metrics = unit_metrics(base, slot_kinds, parts, evaluate)
    return AssignmentResult(parts, metrics, objective_key(metrics, objective, limit))
