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

from rvmodel.reducer.geometry import RVGeometry
from rvmodel.reducer.parameters import ReducerParameters, OperatingPoint, ContactStiffness, BodyInertia, estimate_inertia
from rvmodel.reducer.errors import ErrorSet
from rvmodel.reducer.model import build_model, ReducerModel
from rvmodel.solvers import solve_quasistatic, solve_dynamic, SolverResult, ConvergenceError
from rvmodel.metrics import te_metrics, harmonic_amplitudes, ARCSEC_PER_RAD
from rvmodel.simulation import simulate, run_metrics, SimulationConfig, load_simulation_config

try:
    __version__ = _version("rvmodel")
except _NotFound:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
