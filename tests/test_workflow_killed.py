"""The Snakemake workflow killed: SIGKILL at any point (snakemake and every job it
started), then the README's recovery commands, end with every table byte-identical to
the uninterrupted run's (tests/_workflow.py's clean run, asked for once the killed runs
are over, so that it can be made meanwhile on the other worker)."""

from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import pytest

from _workflow import (RUN_TIMEOUT, SNAKEFILE, SNAKEMAKE, clean_run, comparable_files, run_env,  # noqa: F401
                       snakemake, tiny_config)  # (clean_run: the fixture, asked for by name below)

pytestmark = pytest.mark.slow  # snakemake runs


#: The README's recovery after a hard kill, in order.
RECOVERY = (("--unlock",), ("--cores", "2", "--rerun-incomplete"))


def _killed_when(workdir: Path, config: Path, ready, *args, timeout: float = RUN_TIMEOUT) -> bool:
    """Run the whole study and SIGKILL snakemake with every job it started (its process
    group: the job scripts and their joblib workers) as soon as ``ready()`` holds.
    False if the run ended first."""
    command = [*SNAKEMAKE, "--snakefile", str(SNAKEFILE), "--directory", str(workdir), "--cores", "2", *args,
               "--configfile", str(config)]
    process = subprocess.Popen(command, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=run_env(),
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


def test_a_hard_kill_at_any_point_recovers_to_the_clean_tables(request, tmp_path):
    """SIGKILL at the start (lock taken, first job starting), during the chunk jobs and
    during gather/analyses/plots; after each, the README's commands (--unlock, then
    --rerun-incomplete) are run and killed again at the next point; the last recovery
    ends with every table byte-identical to the uninterrupted run's."""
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
    root, _, _, _ = request.getfixturevalue("clean_run")
    clean, recovered = comparable_files(root), comparable_files(tmp_path)
    assert sorted(clean) == sorted(recovered)
    assert [name for name in clean if clean[name] != recovered[name]] == []
