"""Reference implementation of the quasi-static solve in plain NumPy/SciPy.

The static residual R(q) = F_int(q, theta_c) - F_ext is written here again in
vectorised NumPy (no numba in the residual or its Jacobian): element gaps from
the element table and the A, b arrays of ``model.geometry_at(theta_c)``, the
force laws (linear, Palmgren (C p)^(10/9)), the circular dead zone of the
vector elements, the assembly A^T f and the regularisation springs.  Only the
element geometry (A, b) comes from the model.

It is solved at every output angle with ``scipy.optimize.root`` (MINPACK
'hybr' by default, 'lm' on request) on the same grid as
``rvmodel.solve_quasistatic(model, steps_per_crank_rev=S)``:

* first angle: from the project's bilateral linear start
  (``rvmodel.solvers.quasistatic._bilateral_start``) at a quarter of the load,
  then the load ramped in 4 stages, each solved by scipy;
* next angles: continued from the linear extrapolation of the two previous
  solutions (the previous one at the second angle).

The script checks the residual against ``model.static_residual`` at random q
(1e-10 relative), then prints both wall times (median of repeats), the speed
ratio reference / project (target >= 50x) and the TE metrics side by side
(target: 1e-6 relative agreement).

    python benchmarks/reference_scipy.py [--quick] [--steps S] [--method hybr|lm] [--repeats N]
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import numpy as np
from scipy.optimize import root

from rvmodel import ErrorSet, build_model, solve_quasistatic, te_metrics
from rvmodel.reducer.elements import CARRIER_DOFS
from rvmodel.solvers.quasistatic import DEFAULT_QUASISTATIC_STEPS, output_angles, _bilateral_start

CAM_CASE = {"cam_eccentricity": {"magnitude_um": 5, "phase_deg": [[90, 270, 0], [270, 180, 90]]}}


def pin_case(seed: int = 20240601) -> dict:
    """Random pin deviations (radial, pitch 1 um rms, radius 0.5 um rms), seeded."""
    rng = np.random.default_rng(seed)
    return {"pin_radial": {"deviation_um": rng.normal(0.0, 1.0, 40).tolist()},
            "pin_pitch": {"deviation_um": rng.normal(0.0, 1.0, 40).tolist()},
            "pin_radius": {"deviation_um": rng.normal(0.0, 0.5, 40).tolist()}}


CASES = {"cam eccentricity 5 um": CAM_CASE, "random pin deviations": pin_case()}
METRICS = ("te_max_abs", "te_p2p", "te_mean", "te_rms")
SPEED_RATIO_TARGET = 50.0  # reference time / project time
METRICS_TARGET = 1e-6  # relative agreement of every metric
LINEAR, PALMGREN, SCALAR, VECTOR = 0, 1, 0, 1


class NumpyStatics:
    """F_int(q) and dF_int/dq of the model's element table, vectorised NumPy."""

    def __init__(self, model):
        t = model.table
        self.n = model.load.size
        kind = np.asarray(t.kind)
        law = np.asarray(t.law)
        n_local = np.asarray(t.n_local)
        self.constant = np.asarray(t.constant, float)
        self.clearance = np.asarray(t.clearance, float)
        self.compression_only = np.asarray(t.compression_only, bool)
        self.regularisation = np.asarray(model.regularisation, float)
        self.load = np.asarray(model.load, float)
        self.palmgren = law == PALMGREN
        self.scalar = kind == SCALAR
        self.vector = kind == VECTOR
        # a plain linear spring (always engaged, F = k d) versus the dead-zone law
        self.vec_spring = self.vector & (law == LINEAR) & (self.clearance == 0.0)
        self.vec_contact = self.vector & ~self.vec_spring
        # column mask (local DOFs actually used) and row mask (one row for scalar elements)
        n_el, width = t.dofs.shape
        cols = np.arange(width)[None, :] < n_local[:, None]
        rows = np.ones((n_el, 2), bool)
        rows[self.scalar, 1] = False
        self.mask = rows[:, :, None] & cols[:, None, :]  # (e, 2, 6)
        self.dofs = np.where(cols, t.dofs, 0)  # padding points at DOF 0 with A = 0
        self.flat_dofs = self.dofs.ravel()
        # index pairs for the Jacobian scatter: (e, m, k) -> K[dofs[e, m], dofs[e, k]]
        self.pair_index = (self.dofs[:, :, None] * self.n + self.dofs[:, None, :]).ravel()

    def geometry(self, model, theta):
        A, b = model.geometry_at(theta)
        A = np.where(self.mask, A, 0.0)
        b = np.where(self.mask[:, :, 0], b, 0.0)
        return A, b

    def _law(self, p):
        """f(p), f'(p) for every element at penetration p (used where p > 0 or linear)."""
        k = self.constant
        f = k * p
        fp = k.copy()
        pal = self.palmgren
        pp = np.where(pal, np.maximum(p, 1e-300), 1.0)
        fpal = (k * pp) ** (10.0 / 9.0)
        f = np.where(pal, fpal, f)
        fp = np.where(pal, (10.0 / 9.0) * fpal / pp, fp)
        return f, fp

    def force(self, q, A, b, want_jacobian=False):
        d = np.einsum("erm,em->er", A, q[self.dofs]) + b  # (e, 2) gap vectors; scalar gap in d[:, 0]
        radius = np.hypot(d[:, 0], d[:, 1])
        # penetration per element: scalar gap, or |d| - clearance
        p = np.where(self.scalar, d[:, 0], radius - self.clearance)
        active = np.where(self.scalar, (p > 0.0) | ~self.compression_only, (p > 0.0) & (radius > 0.0))
        active |= self.vec_spring
        f, fp = self._law(p)
        f = np.where(active, f, 0.0)
        fp = np.where(active, fp, 0.0)
        safe_r = np.where(radius > 0.0, radius, 1.0)
        nvec = d / safe_r[:, None]
        # element force vectors (e, 2)
        fvec = np.where(self.scalar[:, None], np.stack([f, np.zeros_like(f)], axis=1), f[:, None] * nvec)
        spring_k = self.constant[:, None]
        fvec = np.where(self.vec_spring[:, None], spring_k * d, fvec)
        generalised = np.einsum("erm,er->em", A, fvec).ravel()
        F = self.regularisation * q + np.bincount(self.flat_dofs, weights=generalised, minlength=self.n)
        if not want_jacobian:
            return F, None
        # dfvec/dd (e, 2, 2)
        J = np.zeros((A.shape[0], 2, 2))
        J[:, 0, 0] = np.where(self.scalar, fp, 0.0)
        nn = nvec[:, :, None] * nvec[:, None, :]
        eye = np.eye(2)[None]
        secant = np.where(active & (radius > 0.0), f / safe_r, 0.0)
        Jc = fp[:, None, None] * nn + secant[:, None, None] * (eye - nn)
        J = np.where(self.vec_contact[:, None, None], Jc, J)
        J = np.where(self.vec_spring[:, None, None], spring_k[:, :, None] * eye, J)
        Ke = np.einsum("erm,ers,esk->emk", A, J, A).ravel()
        K = np.bincount(self.pair_index, weights=Ke, minlength=self.n * self.n).reshape(self.n, self.n)
        K[np.diag_indices(self.n)] += self.regularisation
        return F, K


class ScaledProblem:
    """R(q) in well-scaled variables: x = q * L (rotations times 0.05 m), r = R / L."""

    def __init__(self, statics, model):
        self.statics = statics
        self.scale = np.asarray(model.length_scale, float)

    def solve(self, q_guess, A, b, f_ext, method, tol):
        s = self.scale
        statics = self.statics

        def fun(x):
            return (statics.force(x / s, A, b)[0] - f_ext) / s

        def jac(x):
            return statics.force(x / s, A, b, want_jacobian=True)[1] / s[:, None] / s[None, :]

        options = {"xtol": tol} if method == "hybr" else {"xtol": tol, "ftol": tol, "gtol": 0.0}
        sol = root(fun, q_guess * s, jac=jac, method=method, options=options)
        q = sol.x / s
        residual = np.max(np.abs(fun(sol.x)))
        return q, sol, residual


def reference_quasistatic(model, steps, method="hybr", tol=1e-13, ramp_stages=4):
    """TE sweep over one output revolution with scipy.optimize.root; returns (angles, q, stats)."""
    statics = NumpyStatics(model)
    problem = ScaledProblem(statics, model)
    angles = output_angles(model, steps)
    q_out = np.empty((angles.size, statics.n))
    nfev = njev = 0
    worst = 0.0
    failures = 0
    flagged = 0
    A, b = statics.geometry(model, angles[0])
    q = _bilateral_start(model, *model.geometry_at(angles[0]), model.load / ramp_stages)
    for stage in range(1, ramp_stages + 1):
        q, sol, res = problem.solve(q, A, b, model.load * stage / ramp_stages, method, tol)
        nfev += sol.nfev
        njev += getattr(sol, "njev", 0)
    for step, theta in enumerate(angles):
        if step >= 2:
            guess = 2.0 * q_out[step - 1] - q_out[step - 2]
        elif step == 1:
            guess = q_out[0]
        else:
            guess = q
        A, b = statics.geometry(model, theta)
        q, sol, res = problem.solve(guess, A, b, model.load, method, tol)
        nfev += sol.nfev
        njev += getattr(sol, "njev", 0)
        worst = max(worst, res)
        failures += (not sol.success) and res > 1e-6
        flagged += not sol.success
        q_out[step] = q
    return angles, q_out, {"nfev": nfev, "njev": njev, "worst_residual": worst, "failures": failures,
                           "flagged": flagged}


def check_residual(model, statics, rng, samples=6):
    """max |R_numpy - R_model| / max |R_model| at random q around an equilibrium-like scale."""
    worst_f = worst_k = 0.0
    n = statics.n
    q_scale = np.where(model.length_scale < 1.0, 2e-4, 2e-5)  # rad, m
    for i in range(samples):
        theta = rng.uniform(0, 2 * np.pi)
        A, b = statics.geometry(model, theta)
        q = _bilateral_start(model, *model.geometry_at(theta), model.load) if i % 2 else np.zeros(n)
        q = q + rng.normal(0.0, 1.0, n) * q_scale * (0.05 if i % 2 else 1.0)
        expected = model.static_residual(q, theta)
        F, K = statics.force(q, A, b, want_jacobian=True)
        worst_f = max(worst_f, np.max(np.abs((F - model.load) - expected)) / np.max(np.abs(expected)))
        # the tangent against the project's (used for checking only)
        Fm = np.empty(n)
        Km = np.empty((n, n))
        Ar, br = model.geometry_at(theta)
        model.internal(q, np.zeros(n), 0.0, Ar, br, Ar * 0, br * 0, np.zeros(Ar.shape[0]), False, Fm, Km)
        worst_k = max(worst_k, np.max(np.abs(K - Km)) / np.max(np.abs(Km)))
    return worst_f, worst_k


def timed(fn, repeats):
    times, out = [], None
    for _ in range(repeats):
        start = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times), times, out


def verdict_line(name, ratio, worst) -> str:
    """One case's summary: the speed ratio and the worst metric difference against their targets."""
    return (f"  {name:24s} speed ratio {ratio:7.1f}x ({'PASS' if ratio >= SPEED_RATIO_TARGET else 'BELOW'} vs "
            f"{SPEED_RATIO_TARGET:.0f}x), metrics worst rel diff {worst:.1e} "
            f"({'PASS' if worst <= METRICS_TARGET else 'BELOW'} vs {METRICS_TARGET:g})")


def run_case(name, errors, steps, method, repeats, project_repeats):
    model = build_model(None, ErrorSet.from_dict(errors))
    statics = NumpyStatics(model)
    rng = np.random.default_rng(7)
    rel_f, rel_k = check_residual(model, statics, rng)
    print(f"\n=== {name}: S = {steps} steps per crank revolution "
          f"({output_angles(model, steps).size} output angles) ===")
    print(f"residual check vs model.static_residual at 6 random q: max rel diff {rel_f:.2e} "
          f"(required <= 1e-10): {'PASS' if rel_f <= 1e-10 else 'FAIL'}")
    print(f"tangent check vs the project's K (info):               max rel diff {rel_k:.2e}")
    if not rel_f <= 1e-10:
        raise SystemExit("the numpy residual does not match the model's; timings would be meaningless")

    solve_quasistatic(model, steps_per_crank_rev=steps)  # warm-up (numba cache)
    t_proj, proj_times, result = timed(lambda: solve_quasistatic(model, steps_per_crank_rev=steps), project_repeats)
    t_ref, ref_times, (angles, q_ref, stats) = timed(
        lambda: reference_quasistatic(model, steps, method), repeats)
    if not np.allclose(angles, result.output_angle, rtol=0, atol=0):
        raise SystemExit("grids differ")
    ratio = t_ref / t_proj
    print(f"project  solve_quasistatic : median {t_proj * 1e3:9.2f} ms over {project_repeats} repeats, "
          f"{result.newton_iterations.sum()} Newton iterations")
    print(f"reference scipy root({method}): median {t_ref * 1e3:9.2f} ms over {repeats} repeats "
          f"({', '.join(f'{x:.2f}' for x in ref_times)} s)")
    print(f"    {stats['nfev']} residual and {stats['njev']} Jacobian evaluations, worst scaled residual "
          f"{stats['worst_residual']:.1e} N, unconverged angles {stats['failures']}, "
          f"scipy success=False at {stats['flagged']}")
    print(f"speed ratio reference / project: {ratio:8.1f}x   (target >= {SPEED_RATIO_TARGET:.0f}x): "
          f"{'PASS' if ratio >= SPEED_RATIO_TARGET else 'BELOW'}"
          f"   [fastest repeats: {min(ref_times) / min(proj_times):.1f}x, less sensitive to other load]")

    m_proj = te_metrics(result.te)
    m_ref = te_metrics(q_ref[:, CARRIER_DOFS[2]])
    print(f"{'metric':12s} {'project arcsec':>18s} {'reference arcsec':>18s} {'rel diff':>10s}  target {METRICS_TARGET:g}")
    worst = 0.0
    for key in METRICS:
        a, r = m_proj[f"{key}_arcsec"], m_ref[f"{key}_arcsec"]
        rel = abs(r - a) / abs(a) if a != 0 else abs(r - a)
        worst = max(worst, rel)
        print(f"{key:12s} {a:18.10f} {r:18.10f} {rel:10.2e}  {'PASS' if rel <= METRICS_TARGET else 'BELOW'}")
    dq = np.max(np.abs(q_ref - result.q) * model.length_scale)
    print(f"max |q_ref - q_project| (rotations x 0.05 m): {dq:.2e} m; "
          f"max |TE_ref - TE_project| {np.max(np.abs(q_ref[:, 19] - result.te)):.2e} rad")
    print(f"metrics agreement (worst {worst:.2e}): {'PASS' if worst <= METRICS_TARGET else 'BELOW'}")
    return ratio, worst


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="S = 16, one reference run, first case only")
    parser.add_argument("--steps", type=int, default=None, help="steps per crank revolution (default: the "
                        f"solver's default, {DEFAULT_QUASISTATIC_STEPS})")
    parser.add_argument("--method", choices=("hybr", "lm"), default="hybr")
    parser.add_argument("--repeats", type=int, default=None, help="reference repeats (default 3, quick 1)")
    args = parser.parse_args()
    steps = args.steps or (16 if args.quick else DEFAULT_QUASISTATIC_STEPS)
    repeats = args.repeats or (1 if args.quick else 3)
    cases = dict(list(CASES.items())[:1]) if args.quick else CASES
    print(f"reference: numpy residual + analytic numpy Jacobian, scipy.optimize.root(method={args.method!r}), "
          "first angle from _bilateral_start + 4-stage load ramp, continuation by linear extrapolation")
    print(f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs (both solvers run single-threaded, "
          "one after the other, in this process)")
    summary = []
    for name, errors in cases.items():
        summary.append((name, *run_case(name, errors, steps, args.method, repeats, project_repeats=7)))
    print("\nsummary")
    for name, ratio, worst in summary:
        print(verdict_line(name, ratio, worst))


if __name__ == "__main__":
    main()
