"""rvmodel: a nonlinear lumped-parameter transmission-error model of the RV reducer.

The package follows the model's seams:

:mod:`rvmodel.reducer`
    the machine: geometry, parameters, errors, elements, force laws, the model data;
:mod:`rvmodel.numerics`
    how it is solved: assembly, factorisation, Newton, lockstep lanes, compilation;
:mod:`rvmodel.solvers`
    the quasi-static and dynamic solvers and the torsion test, each a function
    of a model returning a result object;
:mod:`rvmodel.metrics`, :mod:`rvmodel.simulation`
    transmission-error metrics; one simulation from a config;
:mod:`rvmodel.methods`
    analysis methods that know nothing of the reducer (stencils, Sobol,
    tolerance statistics, surrogates, rare events, allocation, assignment);
:mod:`rvmodel.study`
    the tolerance study of the reducer built from them;
:mod:`rvmodel.io`
    tables, config validation, measured parts, plots.
"""

from importlib.metadata import version as _version, PackageNotFoundError as _NotFound

from rvmodel.numerics.cache import install_cache_locator as _install_cache_locator

# before any kernel module is imported: a kernel finds its cache when it is decorated
NUMBA_CACHE = _install_cache_locator()

#: The public names, each from the module that defines it.  They are imported on first use
#: (PEP 562), so a job that only reads tables or draws a figure does not pay for the
#: solvers, scipy.optimize and the kernels.
_EXPORTS = {
    "rvmodel.reducer.geometry": ("RVGeometry",),
    "rvmodel.reducer.parameters": ("ReducerParameters", "OperatingPoint", "ContactStiffness", "BodyInertia",
                                   "estimate_inertia"),
    "rvmodel.reducer.errors": ("ErrorSet",),
    "rvmodel.reducer.model": ("build_model", "ReducerModel"),
    "rvmodel.solvers": ("solve_quasistatic", "solve_dynamic", "SolverResult", "ConvergenceError"),
    "rvmodel.metrics": ("te_metrics", "harmonic_amplitudes", "ARCSEC_PER_RAD"),
    "rvmodel.simulation": ("simulate", "run_metrics", "SimulationConfig", "load_simulation_config"),
}
_HOME = {name: module for module, names in _EXPORTS.items() for name in names}
__all__ = sorted(_HOME)


def __getattr__(name):
    if name in _HOME:
        import importlib

        value = getattr(importlib.import_module(_HOME[name]), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'rvmodel' has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | set(_HOME))


try:
    __version__ = _version("rvmodel")
except _NotFound:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
