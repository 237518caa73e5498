"""The plots are written, non-empty, from real (tiny) and hand-made tables."""

import doctest

import numpy as np
import pandas as pd
import pytest

from _analysis_helpers import PATTERN_TYPES, small_scenario
from rvmodel.analysis import plots
from rvmodel.analysis.design import sample_design
from rvmodel.analysis.local import LOCAL_COLUMNS, local_sensitivity
from rvmodel.analysis.plots import plot_local_ranking, plot_sensitivity_curves, plot_sobol_ranking, plot_te_distribution
from rvmodel.analysis.runner import evaluate_design


@pytest.fixture(scope="module")
def scenario():
    return small_scenario(error_types=PATTERN_TYPES, local={"magnitudes_um": [2.0, 6.0, 10.0], "nominal": True})


def _local_table():
    rows = []
    for t, label in [("cam_eccentricity", "Cam eccentricity error"), ("pin_radial", "Pin radial deviation")]:
        for e in (1.0, 5.0, 9.0):
            rows.append([t, label, e, 0.05 * e, 110 + e, e, 2.0 - e / 5, 9.7 - e, -1.0, -4.8, e != 5.0, True])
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
