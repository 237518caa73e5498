"""Model-agnostic numerical methods of the tolerance analyses.

Every function here takes and returns plain NumPy arrays (or small
dataclasses / pandas frames of them) and knows nothing about the RV reducer,
so each method is tested on problems with known answers.

``stencil``
    Five-point central differences for local sensitivities, with a check that
    flags stencils straddling a kink of a max-over-peaks metric.
``sobol``
    Variance-based (Sobol') indices through SALib: problem definition, seeded
    Saltelli design, tidy results, convergence over nested designs, and the
    comparison with a linearised (RSS) variance budget.
``tolerance``
    Monte Carlo statistics of a metric against its specification limits
    (yield, ppm, Cpk) and the classical worst-case and RSS tolerance stacks.

The submodules are imported explicitly (``from rvmodel.methods import
sobol``); this package imports nothing heavy on its own.
"""
