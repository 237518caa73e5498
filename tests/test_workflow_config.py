"""The Snakemake workflow at parse time: a bad config or scenario fails before any job
runs, naming the field (a YAML error with its file, line and column); an unwritable
results folder too; ``--lint`` is clean; dry runs of the default, full and test configs
work, with the SLURM profile too."""

from __future__ import annotations

import pytest
import yaml

from _workflow import REPO, snakemake, tiny_config

pytestmark = pytest.mark.slow  # snakemake runs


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


def test_an_unwritable_results_folder_fails_at_parse_time(tmp_path):
    (tmp_path / "blocker").write_text("a file where the results folder should be")
    config = tiny_config(tmp_path, results_dir="blocker/results")
    done = snakemake(tmp_path, "--cores", "2", configfile=config, check=False)
    assert done.returncode != 0 and "config.results_dir: cannot write to" in done.stderr, done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "logs").exists()
