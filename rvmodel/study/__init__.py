"""The tolerance study of the reducer: scenarios, their designs and runs, and
the analyses built from the methods of :mod:`rvmodel.methods`.

``catalogue``
    The error types and their patterns (one magnitude to a full error set).
``scenario``
    A validated tolerance scenario (which errors vary, how, where the reducer runs).
``design``, ``runner``
    The sampled error sets of a scenario, and their model runs in parallel.
``local``, ``globalsa``, ``montecarlo``
    Local five-point sensitivities, Sobol indices, Monte Carlo yield.
``stiffness``, ``readings``, ``report``
    The load sweep's torsional stiffness, the source study under each of its
    open readings, and the one-page report.

Each workflow rule calls one plain function here.
"""
