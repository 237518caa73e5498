"""Compile a group of kernels into the on-disk cache (run by :func:`rvmodel.numerics.cache.warm_up`
in a subprocess, ``python -m rvmodel.numerics.warmup GROUP``): a tiny case of what a run of that
group calls, so that each kernel is compiled with the argument types of a real run.

* ``quasistatic``: the quasi-static solver and the element forces (the one-set kernels).
* ``dynamic``: the Newmark time loop and its lockstep kernels.  Run after the
  quasi-static group, whose kernels it then loads from the cache.
"""

import sys

from rvmodel import simulate


def quasistatic() -> None:
    simulate(steps_per_crank_rev=4).element_forces()


def dynamic() -> None:
    quasistatic()  # loaded from the cache: the one-set kernels are never compiled here
    simulate(solver="dynamic", steps_per_crank_rev=4, run_in_revolutions=0.01, resolution_tolerance_arcsec=None)


if __name__ == "__main__":
    {"quasistatic": quasistatic, "dynamic": dynamic}[sys.argv[1]]()
