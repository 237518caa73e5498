"""Solvers: each is a function of a model and keyword options, returning a SolverResult."""
from rvmodel.solvers.result import SolverResult, ConvergenceError
from rvmodel.solvers.quasistatic import solve_quasistatic, static_equilibrium, output_angles
from rvmodel.solvers.dynamic import solve_dynamic, solve_dynamic_batch
