"""The plots are written, non-empty, from real (tiny) and hand-made tables."""

import doctest

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel.io import plots
from rvmodel.study.design import sample_design
from rvmodel.study.local import LOCAL_COLUMNS, local_sensitivity
from rvmodel.io.plots import plot_local_ranking, plot_sensitivity_curves, plot_sobol_ranking, plot_te_distribution
from rvmodel.study.runner import evaluate_design


@pytest.fixture(scope="module")
def scenario():
    return small_scenario(error_types=PATTERN_TYPES, local={"magnitudes_um": [2.0, 6.0, 10.0], "nominal": True})


def _local_table():
    rows = []
    for t, label in [("cam_eccentricity", "Cam eccentricity error"), ("pin_radial", "Pin radial deviation")]:
        for e in (1.0, 5.0, 9.0):
            rows.append([t, label, e, 0.05 * e, 110 + e, e, 2.0 - e / 5, 9.7 - e, -1.0, -4.8, e != 5.0, True, 0, ""])
    return pd.DataFrame(rows, columns=LOCAL_COLUMNS)


def _is_png(path):
    data = path.read_bytes()
    return data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 2000


def test_docstring_examples_run():
    failures, attempted = doctest.testmod(plots)
    assert attempted > 0 and failures == 0


def test_local_plots_from_a_real_sweep(tmp_path, scenario):
    table = local_sensitivity(scenario)
    assert _is_png(plot_local_ranking(table, tmp_path / "ranking.png"))
    assert _is_png(plot_sensitivity_curves(table, tmp_path / "curves.png"))


def test_local_plots_from_a_hand_made_table(tmp_path):
    table = _local_table()
    assert _is_png(plot_local_ranking(table, tmp_path / "sub" / "ranking.png", magnitude_um=4.0))
    assert (tmp_path / "sub" / "ranking.png").stat().st_size > 0
    assert plot_sensitivity_curves(table, tmp_path / "curves.pdf").read_bytes()[:4] == b"%PDF"
    with pytest.raises(ValueError, match="local_table"):
        plot_local_ranking(table.assign(error_type="nominal:" + table["error_type"]), tmp_path / "x.png")


def test_sobol_ranking_plot(tmp_path):
    indices = pd.DataFrame({"error_type": ["a", "b"] * 2, "label": ["A", "B"] * 2,
                            "metric": ["te_max_abs"] * 2 + ["te_p2p"] * 2,
                            "s1": [0.6, -0.02, 0.3, 0.5], "s1_conf": [0.1] * 4,
                            "st": [0.7, 0.05, 0.4, 0.6], "st_conf": [0.1] * 4})
    assert _is_png(plot_sobol_ranking(indices, tmp_path / "sobol.png"))
    with pytest.raises(ValueError, match="te_p2p"):
        plot_sobol_ranking(indices[indices["metric"] == "te_max_abs"], tmp_path / "bad.png")


def test_te_distribution_plot(tmp_path, scenario):
    results = evaluate_design(scenario, sample_design(scenario, "montecarlo"))
    first = plot_te_distribution(results, scenario, tmp_path / "te.png")
    assert _is_png(first)
    # no timestamp in the file: the same plot twice gives the same bytes
    assert plot_te_distribution(results, scenario, tmp_path / "te2.png").read_bytes() == first.read_bytes()
    with pytest.raises(ValueError, match="te_max_abs_arcsec"):
        plot_te_distribution(results.assign(te_max_abs_arcsec=np.nan), scenario, tmp_path / "nan.png")


def test_an_unresolved_order_shows_where_aliased_order_says():
    """At the single run's default grid (1,280 samples per output revolution) the
    pin-passing order 1,560 shows as order 280: te.png marks it there."""
    from rvmodel.metrics import PIN_PASSING_ORDER, aliased_order

    theta = 2 * np.pi * np.arange(1280) / 1280
    spectrum = np.abs(np.fft.rfft(np.sin(PIN_PASSING_ORDER * theta + 0.3)))
    assert int(np.argmax(spectrum)) == aliased_order(PIN_PASSING_ORDER, 1280) == 280
    assert aliased_order(120, 1280) == 120 and aliased_order(1560, 3200) == 1560


def test_te_plot_draws_the_resolved_orders(tmp_path):
    from rvmodel.io.plotting import plot_te

    theta = 2 * np.pi * np.arange(1280) / 1280
    path = plot_te(theta, 1e-6 * np.sin(40 * theta) + 1e-8 * np.sin(1560 * theta), tmp_path / "te.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
