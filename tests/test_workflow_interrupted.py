"""The Snakemake workflow interrupted (Ctrl-C): a rerun computes only the chunks that were
not finished and ends with every table byte-identical to the uninterrupted run's
(tests/_workflow.py's clean run, asked for once the interrupted run is over, so that it
can be made meanwhile on the other worker)."""

from __future__ import annotations

import re
import signal
import subprocess

import pytest

from _workflow import (N_SOBOL_CHUNKS, RUN_TIMEOUT, SNAKEFILE, SNAKEMAKE, clean_run, comparable_files,  # noqa: F401
                       run_env, snakemake, tiny_config)  # (clean_run: the fixture, asked for by name below)

pytestmark = pytest.mark.slow  # snakemake runs


def test_interrupted_run_resumes_and_equals_clean_run(request, tmp_path):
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
    process = subprocess.Popen(command, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True, env=run_env(),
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
    root, _, _, _ = request.getfixturevalue("clean_run")
    clean, resumed = comparable_files(root), comparable_files(tmp_path)
    assert sorted(clean) == sorted(resumed)
    different = [name for name in clean if clean[name] != resumed[name]]
    assert not different
