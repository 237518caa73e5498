"""End-to-end tests of the Snakemake workflow (issue 4).

The workflow runs as a subprocess, exactly as a user runs it
(``snakemake --cores 2 --directory <tmp> --snakefile <repo>/Snakefile
--configfile <config>``), on a tiny study: three error types, 8 steps per
crank revolution, Sobol' N = 8, in a temporary working directory.

Checked: every table, plot, log and benchmark is produced and every table
reads back with its schema; an interrupted run resumes without recomputing
the finished chunks and ends with tables byte-identical to an uninterrupted
run's; a bad config or scenario fails before any job runs, naming the field;
``--lint`` is clean; dry runs work, with the SLURM profile too.
"""

from __future__ import annotations

import functools
import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
SNAKEFILE = REPO / "Snakefile"
SNAKEMAKE = [sys.executable, "-m", "snakemake"]


TABLES = ("design_sobol", "design_montecarlo", "results_sobol", "results_montecarlo", "local",
          "sobol_indices", "sobol_convergence", "linear_vs_sobol", "montecarlo_summary")
PLOTS = ("local_ranking", "sensitivity_curves", "sobol_ranking", "te_distribution")
# the decision analyses' (the tiny scenario has their sections)
DECIDE_TABLES = ("surrogate", "surrogate_sobol", "rare_event", "allocation", "allocation_path",
                 "allocation_surrogate")
DECIDE_PLOTS = ("surrogate_sobol", "allocation_path")

# The tests' config and scenario are the workflow's .test/ ones (also CI's).
TEST_CONFIG = yaml.safe_load((REPO / ".test" / "config" / "config.yaml").read_text())
TINY_SCENARIO = yaml.safe_load((REPO / ".test" / "config" / "scenarios" / "tiny.yaml").read_text())
# Sobol' design: 8 x (3 + 2) = 40 rows -> chunks of 16: 3 chunks; Monte Carlo: 16 rows -> 1 chunk.
CHUNK_SIZE = TEST_CONFIG["chunk_size"]
N_SOBOL_CHUNKS = 3
# each test runs snakemake in a subprocess; snakemake and its SLURM plugin are declared
# dependencies, checked by test_dependencies.py (never skipped)
pytestmark = pytest.mark.slow


def tiny_config(root: Path, **changes) -> Path:
    """Write the tiny scenario and a config running it under ``root``; return the config path."""
    scenario = dict(TINY_SCENARIO)
    scenario.update(changes.pop("scenario", {}))
    (root / "scenarios").mkdir(parents=True, exist_ok=True)
    (root / "scenarios" / "tiny.yaml").write_text(yaml.safe_dump(scenario, sort_keys=False))
    config = {**TEST_CONFIG, "scenario_dir": str(root / "scenarios")}
    config.update(changes)
    path = root / "tiny_config.yaml"
    path.write_text(yaml.safe_dump(config, sort_keys=False))
    return path


#: A guard against a hung run, not a speed limit: the tiny study takes about a minute alone,
#: and many minutes on a machine loaded far beyond its cores.
RUN_TIMEOUT = 900


def snakemake(workdir: Path, *args, configfile: Path | None = None, check: bool = True,
              timeout: float = RUN_TIMEOUT):
    command = [*SNAKEMAKE, "--snakefile", str(SNAKEFILE), "--directory", str(workdir), *args]
    if configfile is not None:  # last: --configfile takes several values
        command += ["--configfile", str(configfile)]
    done = subprocess.run(command, capture_output=True, text=True, timeout=timeout, env=_env())
    if check and done.returncode != 0:
        raise AssertionError(f"{' '.join(command)} failed ({done.returncode}):\n{done.stdout}\n{done.stderr}")
    return done


# One Monte Carlo run of the tiny study fails, as a run that does not converge does: the
# test hook tests/failure_hook is on the PYTHONPATH of every workflow run here (job scripts
# and their workers), so the workflow must finish with that run marked and listed.
FAILED_MC_ROW = 9
FAILURE_HOOK = Path(__file__).parent / "failure_hook"


@functools.cache
def _failing_run() -> str:
    """The fingerprint of the tiny study's Monte Carlo row FAILED_MC_ROW (its error set)."""
    import importlib.util

    from rvmodel.study.design import row_error_set, sample_design
    from rvmodel.study.scenario import Scenario

    spec = importlib.util.spec_from_file_location("failure_hook", FAILURE_HOOK / "sitecustomize.py")
    hook = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(hook)
    scenario = Scenario.from_dict(TINY_SCENARIO, name="tiny")
    design = sample_design(scenario, "montecarlo")
    inputs = [c for c in design.columns if c != "sample_id"]
    return hook.fingerprint(row_error_set(scenario, dict(zip(inputs, design[inputs].iloc[FAILED_MC_ROW]))))


def _env() -> dict:
    env = dict(os.environ)
    env.pop("SNAKEMAKE_PROFILE", None)
    env["PYTHONPATH"] = os.pathsep.join([str(FAILURE_HOOK), *filter(None, [env.get("PYTHONPATH")])])
    env["RVMODEL_TEST_FAIL_RUNS"] = _failing_run()
    return env


def outputs(workdir: Path, name: str = "tiny") -> dict[str, Path]:
    base = workdir / "results" / name
    files = {table: base / f"{table}.parquet" for table in TABLES}
    files.update({table: base / f"{table}.parquet" for table in DECIDE_TABLES})
    files.update({f"plot_{plot}": base / "plots" / f"{plot}.png" for plot in (*PLOTS, *DECIDE_PLOTS)})
    files["report"] = base / "report.md"
    return files


def expected_schema(table: str, scenario):
    from rvmodel.io import schemas

    name = {"design_sobol": "DESIGN_SCHEMA", "design_montecarlo": "DESIGN_SCHEMA",
            "results_sobol": "RESULTS_SCHEMA", "results_montecarlo": "RESULTS_SCHEMA", "local": "LOCAL_SCHEMA",
            "sobol_indices": "SOBOL_SCHEMA", "sobol_convergence": "CONVERGENCE_SCHEMA",
            "linear_vs_sobol": "LINEAR_VS_SOBOL_SCHEMA", "montecarlo_summary": "MONTE_CARLO_SCHEMA"}[table]
    schema = getattr(schemas, name)
    return schema(scenario) if callable(schema) else schema


def comparable_files(workdir: Path) -> dict[str, bytes]:
    """Every table (chunks included) and the report, by path relative to the results folder."""
    base = workdir / "results" / "tiny"
    files = sorted(base.rglob("*.parquet")) + [base / "report.md", base / "scenario.yaml"]
    return {str(path.relative_to(base)): path.read_bytes() for path in files}


@pytest.fixture(scope="module")
def clean_run(tmp_path_factory):
    """One uninterrupted run of the tiny study."""
    root = tmp_path_factory.mktemp("clean")
    config = tiny_config(root)
    started = time.monotonic()
    done = snakemake(root, "--cores", "2", configfile=config)
    return root, config, done, time.monotonic() - started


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


def test_interrupted_run_resumes_and_equals_clean_run(clean_run, tmp_path):
    root, _, _, _ = clean_run
    config = tiny_config(tmp_path)
    chunk_root = tmp_path / "results" / "tiny" / "chunks"
    chunk_dir = chunk_root / "sobol"

    # 1. only the first chunk (and what it needs)
    snakemake(tmp_path, "--cores", "2", "results/tiny/chunks/sobol/chunk_0000.parquet", configfile=config)
    first = chunk_dir / "chunk_0000.parquet"
    first_mtime = first.stat().st_mtime_ns
    assert not (chunk_dir / "chunk_0001.parquet").exists()

    # 2. the whole study on one core, interrupted (SIGINT, as Ctrl-C) once it has
    #    finished two more chunks (read from its log, so the chunks are recorded
    #    as complete; a chunk running at that moment is killed mid-way)
    command = [*SNAKEMAKE, "--snakefile", str(SNAKEFILE), "--directory", str(tmp_path),
               "--cores", "1", "--configfile", str(config)]
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=_env(),
                               bufsize=1)
    finished, interrupted, lines = 0, False, []
    for line in process.stdout:
        lines.append(line)
        if "(Rule: simulate_chunk)" in line and line.startswith("Finished"):
            finished += 1
            if finished == 2:
                process.send_signal(signal.SIGINT)
                interrupted = True
    process.wait(timeout=RUN_TIMEOUT)
    assert interrupted, "the run finished before it could be interrupted:\n" + "".join(lines)
    assert not (tmp_path / "results" / "tiny" / "report.md").exists()
    kept = {p: p.stat().st_mtime_ns for p in chunk_root.rglob("chunk_*.parquet")}
    assert len(kept) == 3 and kept[first] == first_mtime, sorted(kept)
    # no half-written file is left behind
    assert not list((tmp_path / "results").rglob("*.tmp"))

    # 3. rerun: only the missing chunks are computed; the temporary file that a writer
    #    killed outright leaves (here of a kept chunk, which no job rewrites) is removed
    #    at the start
    stale = first.with_name(f".{first.name}.{2 ** 40}.{'0' * 32}.tmp")
    stale.write_bytes(b"PAR1 half a table")
    done = snakemake(tmp_path, "--cores", "2", configfile=config)
    log = done.stdout + done.stderr
    assert not stale.exists() and "Removed the temporary file of a killed job" in log
    for path, mtime in kept.items():
        assert path.stat().st_mtime_ns == mtime, f"{path} was recomputed"
    # the chunk jobs the rerun started, read from their messages (rule simulate_chunk)
    recomputed = sorted(set(re.findall(r"Simulating (\w+) chunk (\d{4}) of scenario", log)))
    missing = N_SOBOL_CHUNKS + 1 - len(kept)  # + the Monte Carlo chunk
    assert missing >= 1 and len(recomputed) == missing, (recomputed, log)

    # 4. every table (and the report) equals the uninterrupted run's, byte for byte
    clean, resumed = comparable_files(root), comparable_files(tmp_path)
    assert sorted(clean) == sorted(resumed)
    different = [name for name in clean if clean[name] != resumed[name]]
    assert not different


@pytest.mark.parametrize("change, field", [
    ({"chunk_size": 0}, "config.chunk_size"),
    ({"threads": {"simulate": "two"}}, "config.threads.simulate"),
    ({"scenarios": ["no_such_scenario"]}, "no_such_scenario"),
    ({"scenario_overrides": {"sobol": {"n_base": 100}}}, "scenario.sobol.n_base"),
    ({"scenario": {"error_types": {"cam_eccentricity": {"distribution": {"kind": "gauss"}}}}}, "scenario.error_types.cam_eccentricity.distribution.kind"),
    ({"scenario": {"local": {"rel_step": 0.7}}}, "scenario.local.rel_step"),
    ({"scenario": {"seeds": {"sobol": 1, "montecarlo": 2, "mc": 3}}}, "scenario.seeds"),
])
def test_bad_config_fails_before_any_job_naming_the_field(tmp_path, change, field):
    config = tiny_config(tmp_path, **change)
    done = snakemake(tmp_path, "--cores", "2", configfile=config, check=False)
    assert done.returncode != 0
    assert field in done.stderr, done.stderr
    assert not (tmp_path / "results").exists() and not (tmp_path / "logs").exists()


def test_lint_is_clean(tmp_path):
    done = snakemake(REPO, "--lint", check=False)
    assert done.returncode == 0, done.stdout + done.stderr
    assert "Lints for" not in done.stdout + done.stderr, done.stdout + done.stderr


def test_dry_run_of_the_default_full_and_test_configs(tmp_path):
    for configfile in (REPO / "config" / "config.yaml", REPO / "config" / "full.yaml",
                       REPO / ".test" / "config" / "config.yaml"):
        done = snakemake(tmp_path, "-n", "--cores", "2", configfile=configfile)
        text = done.stdout + done.stderr
        assert "simulate_chunk" in text and "report" in text
        for name in yaml.safe_load(configfile.read_text())["scenarios"]:
            assert f"results/{name}/report.md" in text


def test_dry_run_with_the_slurm_profile(tmp_path):
    done = snakemake(tmp_path, "-n", "--profile", str(REPO / "workflow" / "profiles" / "slurm"),
                     configfile=REPO / "config" / "config.yaml")
    text = done.stdout + done.stderr
    assert "Using profile" in text and "simulate_chunk" in text
    # the chunk jobs and the small jobs are bundled into group jobs
    assert "Group job chunks" in text and "Group job post" in text


def test_a_scenario_yaml_error_names_its_file_line_and_column(tmp_path):
    config = tiny_config(tmp_path)
    scenario = tmp_path / "scenarios" / "tiny.yaml"
    scenario.write_text(scenario.read_text().replace("spec_metric: te_p2p", "spec_metric: [te_p2p"))
    done = snakemake(tmp_path, "--cores", "2", configfile=config, check=False)
    line = next(i for i, text in enumerate(scenario.read_text().splitlines(), 1) if "[te_p2p" in text)
    assert done.returncode != 0 and "not valid YAML" in done.stderr, done.stderr
    assert f"{scenario}:{line + 1}:" in done.stderr or f"{scenario}:{line}:" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr
    assert not (tmp_path / "results").exists()


#: The README's recovery after a hard kill, in order.
RECOVERY = (("--unlock",), ("--cores", "2", "--rerun-incomplete"))


def _killed_when(workdir: Path, config: Path, ready, *args, timeout: float = RUN_TIMEOUT) -> bool:
    """Run the whole study and SIGKILL snakemake with every job it started (its process
    group: the job scripts and their joblib workers) as soon as ``ready()`` holds.
    False if the run ended first."""
    command = [*SNAKEMAKE, "--snakefile", str(SNAKEFILE), "--directory", str(workdir), "--cores", "2", *args,
               "--configfile", str(config)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=_env(),
                               start_new_session=True)
    deadline = time.monotonic() + timeout
    try:
        while process.poll() is None and time.monotonic() < deadline:
            if ready():
                os.killpg(process.pid, signal.SIGKILL)
                return True
            time.sleep(0.02)
        return False
    finally:
        if process.poll() is None:
            os.killpg(process.pid, signal.SIGKILL)
        process.wait()


def _no_truncated_table(workdir: Path) -> int:
    import pyarrow.parquet as pq
    tables = list((workdir / "results").rglob("*.parquet"))
    for path in tables:
        pq.read_table(path)  # a truncated file has no footer and raises
    return len(tables)


@pytest.mark.slow
def test_a_hard_kill_at_any_point_recovers_to_the_clean_tables(clean_run, tmp_path):
    """SIGKILL at the start (lock taken, first job starting), during the chunk jobs and
    during gather/analyses/plots; after each, the README's commands (--unlock, then
    --rerun-incomplete) are run and killed again at the next point; the last recovery
    ends with every table byte-identical to the uninterrupted run's."""
    root, _, _, _ = clean_run
    config = tiny_config(tmp_path)
    results = tmp_path / "results" / "tiny"
    points = {
        "start": lambda: any((tmp_path / ".snakemake" / "locks").glob("*")),
        "chunk jobs": lambda: any((results / "chunks").rglob("chunk_*.parquet")),
        "gather and plots": lambda: (results / "results_sobol.parquet").exists()
                                    or (results / "results_montecarlo.parquet").exists(),
    }
    first = True
    for name, ready in points.items():
        assert _killed_when(tmp_path, config, ready, *(() if first else RECOVERY[1])), f"ended before '{name}'"
        first = False
        _no_truncated_table(tmp_path)
        assert not (results / "report.md").exists(), name
        snakemake(tmp_path, *RECOVERY[0], configfile=config)
    snakemake(tmp_path, *RECOVERY[1], configfile=config)
    # a job killed between a table's write and its rename left its temporary file: gone now
    assert not list((tmp_path / "results").rglob("*.tmp"))
    clean, recovered = comparable_files(root), comparable_files(tmp_path)
    assert sorted(clean) == sorted(recovered)
    assert [name for name in clean if clean[name] != recovered[name]] == []


def test_an_unwritable_results_folder_fails_at_parse_time(tmp_path):
    (tmp_path / "blocker").write_text("a file where the results folder should be")
    config = tiny_config(tmp_path, results_dir="blocker/results")
    done = snakemake(tmp_path, "--cores", "2", configfile=config, check=False)
    assert done.returncode != 0 and "config.results_dir: cannot write to" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "logs").exists()
