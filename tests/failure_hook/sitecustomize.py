"""A test-only hook that makes chosen model runs fail, as a run that does not converge does.

Python imports ``sitecustomize`` at start-up from the path, so with this folder
on ``PYTHONPATH`` every process (the workflow's job scripts and their joblib
workers) gets the hook; nothing of it is in rvmodel.  The runs to fail are
named by :func:`fingerprint` of their error set in ``RVMODEL_TEST_FAIL_RUNS``
(comma-separated); once ``rvmodel.simulation`` is imported, its
``run_metrics_batch`` returns, for those sets, the ConvergenceError the
quasi-static solver gives when Newton runs out of iterations.  In-process
tests call :func:`make_runs_fail` instead.
"""

from __future__ import annotations

import hashlib
import importlib.abc
import importlib.util
import os
import sys

VARIABLE = "RVMODEL_TEST_FAIL_RUNS"


def fingerprint(errors) -> str:
    """A short hash of every field of an ErrorSet (the same in every process)."""
    import dataclasses

    import numpy as np

    digest = hashlib.sha256()
    for field in dataclasses.fields(errors):
        digest.update(field.name.encode())
        digest.update(np.ascontiguousarray(getattr(errors, field.name), dtype=float).tobytes())
    return digest.hexdigest()[:16]


def failing(real, targets):
    """``real`` (run_metrics_batch) with the sets of ``targets`` (fingerprints) failed."""
    from rvmodel.solvers import ConvergenceError

    def run_metrics_batch(error_sets, *args, **kwargs):
        outcomes = real(error_sets, *args, **kwargs)
        # status 1: too many Newton iterations, at step 3, as the quasi-static solver reports it
        return [ConvergenceError("quasistatic", 3, 0.1, 1, 1.0e3) if fingerprint(errors) in targets else outcome
                for errors, outcome in zip(error_sets, outcomes)]

    return run_metrics_batch


def make_runs_fail(monkeypatch, targets) -> None:
    """In-process: the runs of ``targets`` (error sets or fingerprints) fail from now on."""
    import rvmodel.simulation

    targets = {t if isinstance(t, str) else fingerprint(t) for t in targets}
    monkeypatch.setattr(rvmodel.simulation, "run_metrics_batch", failing(rvmodel.simulation.run_metrics_batch, targets))


class _PatchOnImport(importlib.abc.MetaPathFinder):
    """Patches rvmodel.simulation as it is imported (importing it here would slow every process)."""

    def __init__(self, targets):
        self.targets = targets

    def find_spec(self, name, path=None, target=None):
        if name != "rvmodel.simulation":
            return None
        sys.meta_path.remove(self)
        spec = importlib.util.find_spec(name)
        execute = spec.loader.exec_module

        def exec_module(module):
            execute(module)
            module.run_metrics_batch = failing(module.run_metrics_batch, self.targets)

        spec.loader.exec_module = exec_module
        return spec


if os.environ.get(VARIABLE):
    sys.meta_path.insert(0, _PatchOnImport(set(os.environ[VARIABLE].split(","))))
