"""Solvers: each is a function of a model and keyword options, returning a SolverResult."""
from .result import SolverResult, ConvergenceError
from .quasistatic import solve_quasistatic, static_equilibrium, output_angles
from .dynamic import solve_dynamic, solve_dynamic_batch
