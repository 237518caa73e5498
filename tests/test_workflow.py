"""The Snakemake workflow's uninterrupted run of the tiny study (tests/_workflow.py): every
table, plot, log and benchmark, each table with its schema; a failed model run marked,
counted and listed; the workflow's numbers equal to the in-process API's; the jobs
announce themselves; the HTML report; a rerun does nothing."""

from __future__ import annotations

import pytest

from _workflow import (DECIDE_PLOTS, DECIDE_TABLES, FAILED_MC_ROW, N_SOBOL_CHUNKS, PLOTS, TABLES, TINY_SCENARIO,
                       clean_run, expected_schema, outputs, snakemake)  # noqa: F401  (clean_run: the fixture)

pytestmark = pytest.mark.slow  # snakemake runs


def test_clean_run_produces_every_output_with_its_schema(clean_run):
    from rvmodel.study.scenario import Scenario
    from rvmodel.io.tables import read_table

    root, _, _, _ = clean_run
    scenario = Scenario.from_yaml(root / "results" / "tiny" / "scenario.yaml")
    for key, path in outputs(root).items():
        assert path.is_file() and path.stat().st_size > 0, key
        if key in TABLES:
            frame, meta = read_table(path, expected_schema(key, scenario))
            assert len(frame) > 0, key
            assert meta["rvmodel.scenario_hash"] == scenario.hash(), key
    chunks = sorted((root / "results" / "tiny" / "chunks" / "sobol").glob("chunk_*.parquet"))
    assert [p.name for p in chunks] == [f"chunk_{i:04d}.parquet" for i in range(N_SOBOL_CHUNKS)]
    design, _ = read_table(root / "results" / "tiny" / "design_sobol.parquet")
    results, _ = read_table(root / "results" / "tiny" / "results_sobol.parquet")
    assert list(results["sample_id"]) == list(design["sample_id"]) and len(design) == 40
    assert results["newton_iterations_max"].min() > 0
    # the pngs are images
    for plot in PLOTS:
        assert (root / "results" / "tiny" / "plots" / f"{plot}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # every rule logs, the heavy ones are benchmarked
    logs = root / "logs" / "tiny"
    assert (logs / "local.log").is_file() and (logs / "sobol.log").is_file() and (logs / "report.log").is_file()
    assert len(list((logs / "simulate_sobol").glob("chunk_*.log"))) == N_SOBOL_CHUNKS
    bench = root / "results" / "tiny" / "benchmarks"
    assert (bench / "local.tsv").is_file() and len(list((bench / "simulate_sobol").glob("*.tsv"))) == N_SOBOL_CHUNKS
    report = (root / "results" / "tiny" / "report.md").read_text()
    for type_id in TINY_SCENARIO["error_types"]:
        assert type_id in report


def test_a_failed_run_is_marked_counted_and_listed(clean_run):
    """The Monte Carlo run that the test hook fails: NaN metrics, -1 and its message in its
    row; counted out of spec by the yields; listed by the report; the workflow finished."""
    from rvmodel.io.tables import read_table

    root, _, _, _ = clean_run
    base = root / "results" / "tiny"
    results, _ = read_table(base / "results_montecarlo.parquet")
    failed = results[results["newton_iterations_max"] < 0]
    assert failed["sample_id"].tolist() == [FAILED_MC_ROW] and failed["te_p2p_arcsec"].isna().all()
    message = failed["failure_message"].iloc[0]
    assert message.startswith("ConvergenceError: quasistatic solver: Newton failed")
    yields, _ = read_table(base / "montecarlo_yield.parquet")
    assert (yields["n_failed_runs"] == 1).all() and (yields["n_samples"] == 16).all()
    report = (base / "report.md").read_text()
    section = report[report.index("## Failed runs"):]
    assert "1 model run failed" in section and f"| tiny | montecarlo | {FAILED_MC_ROW} | cam_eccentricity_um=" in section
    assert message in section


def test_workflow_numbers_equal_the_in_process_api(clean_run):
    """A Monte Carlo row is run_metrics of that row's error set, and the local table is
    local_sensitivity of the same scenario: equal to the last bit (the workflow's worker
    processes load the same compiled kernels as this one)."""
    import pandas as pd

    from rvmodel import run_metrics
    from rvmodel.study.design import row_error_set
    from rvmodel.study.local import local_sensitivity
    from rvmodel.study.scenario import Scenario
    from rvmodel.io.tables import read_table

    root, _, _, _ = clean_run
    base = root / "results" / "tiny"
    scenario = Scenario.from_yaml(base / "scenario.yaml")
    design, _ = read_table(base / "design_montecarlo.parquet")
    results, _ = read_table(base / "results_montecarlo.parquet")
    row = 5
    assert results["sample_id"][row] == design["sample_id"][row]
    metrics = run_metrics(row_error_set(scenario, design.iloc[row]), **scenario.simulation_kwargs())
    for column in ("te_max_abs_arcsec", "te_p2p_arcsec", "te_mean_arcsec", "te_rms_urad"):
        assert results[column][row] == metrics[column], column
    assert metrics["te_p2p_arcsec"] > 0.1  # a set with errors, not the ideal reducer
    local, _ = read_table(base / "local.parquet")
    pd.testing.assert_frame_equal(local, local_sensitivity(scenario), check_exact=True)


def test_the_run_says_what_it_does(clean_run):
    """Every job announces itself (its rule's message) on the terminal."""
    _, _, done, _ = clean_run
    text = done.stdout + done.stderr
    for line in ("Resolving scenario tiny", "Simulating sobol chunk 0000 of scenario tiny (16 runs, threads: 1)",
                 "Local sensitivities of scenario tiny", "Plotting sobol_ranking of scenario tiny",
                 "Writing the report of scenario tiny"):
        assert line in text, line


def test_report_html_has_the_captioned_figures_and_tables(clean_run):
    """``snakemake --report report.html`` after a run: one HTML file with every figure
    and analysis table of the scenario, each with its caption."""
    root, config, _, _ = clean_run
    snakemake(root, "--report", str(root / "report.html"), configfile=config)
    html = (root / "report.html").read_text()
    for name in (*(f"{plot}.png" for plot in (*PLOTS, *DECIDE_PLOTS)), "sobol_indices.parquet",
                 "montecarlo_summary.parquet", *(f"{table}.parquet" for table in DECIDE_TABLES), "report.md"):
        assert name in html, name
    for caption in ("stencil straddles a kink", "Sobol' total indices ST", "specification limit",
                    "Monte Carlo summary (Parquet)", "Tolerance study of the RV-80E",
                    # the decision analyses' (rules surrogate, rare_event, allocation)
                    "Polynomial-chaos surrogate of each metric", "Yield at ppm (Parquet)",
                    "Tolerance allocation (Parquet)", "from the polynomial-chaos surrogate",
                    "along the optimiser's iterates"):
        assert caption in html, caption


def test_rerun_does_nothing(clean_run):
    root, config, _, _ = clean_run
    done = snakemake(root, "--cores", "2", "-n", configfile=config)
    assert "Nothing to be done" in done.stdout + done.stderr
