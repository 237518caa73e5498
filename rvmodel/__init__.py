"""rvmodel: a nonlinear lumped-parameter transmission-error model of the RV reducer.

Geometry and parameters (:mod:`rvmodel.geometry`, :mod:`rvmodel.parameters`),
errors (:mod:`rvmodel.errors`), the element list (:mod:`rvmodel.elements`),
the model data (:mod:`rvmodel.model`), the solvers (:mod:`rvmodel.solvers`),
the metrics (:mod:`rvmodel.metrics`) and the analyses (:mod:`rvmodel.analysis`)
are separate modules.
"""

from importlib.metadata import version as _version, PackageNotFoundError as _NotFound

from ._jit_cache import install_cache_locator as _install_cache_locator

# before any kernel module is imported: a kernel finds its cache when it is decorated
NUMBA_CACHE = _install_cache_locator()

from .geometry import RVGeometry
from .parameters import ReducerParameters, OperatingPoint, ContactStiffness, BodyInertia, estimate_inertia
from .errors import ErrorSet
from .model import build_model, ReducerModel
from .solvers import solve_quasistatic, solve_dynamic, SolverResult, ConvergenceError
from .metrics import te_metrics, harmonic_amplitudes, ARCSEC_PER_RAD
from .simulation import simulate, run_metrics, SimulationConfig, load_simulation_config

try:
    __version__ = _version("rvmodel")
except _NotFound:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"
