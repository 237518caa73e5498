"""Compile every kernel into the on-disk cache (run by :func:`rvmodel._jit_cache.warm_up`
in a subprocess): both solvers and the element forces on a tiny case, which calls each
kernel with the argument types of a real run."""

from rvmodel import simulate

if __name__ == "__main__":
    simulate(steps_per_crank_rev=4).element_forces()
    simulate(solver="dynamic", steps_per_crank_rev=4, run_in_revolutions=0.01, resolution_tolerance_arcsec=None)
