"""The analyses' runner: a failure raised outside the solver's own checks costs the set
that raised it only, not the chunk of sets it was integrated with."""

import math

import numpy as np

import rvmodel.simulation
from rvmodel import ErrorSet
from rvmodel.study.runner import _run_chunk

DYNAMIC = dict(solver="dynamic", steps_per_crank_rev=16, run_in_revolutions=0.02, resolution_tolerance_arcsec=None,
               max_refinements=0)


def test_a_set_that_raises_fails_alone_and_its_chunk_keeps_its_numbers(monkeypatch):
    good = [ErrorSet.from_dict({"carrier_hole": {"magnitude_um": [e, 0.0, 1.0]}}) for e in (1.0, 3.0)]
    poison = ErrorSet.from_dict({"carrier_hole": {"magnitude_um": [2.0, 0.0, 1.0]}})
    alone = [_run_chunk([errors], DYNAMIC)[0] for errors in good]
    real = rvmodel.simulation.run_metrics_batch

    def raising(error_sets, **kwargs):
        if any(errors is poison for errors in error_sets):
            raise FloatingPointError("overflow encountered in a metric")
        return real(error_sets, **kwargs)

    monkeypatch.setattr(rvmodel.simulation, "run_metrics_batch", raising)
    rows = _run_chunk([good[0], poison, good[1]], DYNAMIC)
    assert [message is None for _, message in rows] == [True, False, True]
    assert rows[1][1] == "FloatingPointError: overflow encountered in a metric"
    assert all(math.isnan(x) for x in rows[1][0][:3])
    # the other sets, run again one by one, give the numbers they get in any batch
    assert [row for row, _ in (rows[0], rows[2])] == [row for row, _ in alone]
    assert np.isfinite(rows[0][0][0]) and rows[0][0] != rows[2][0]
