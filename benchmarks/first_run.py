"""The README's quick start on a fresh machine, timed: a new user's first hour.

    python benchmarks/first_run.py                 # clone, new venv, install, default workflow
    python benchmarks/first_run.py --pip-cache     # let pip use its download cache (not a fresh machine)
    python benchmarks/first_run.py --skip-install --python .venv/bin/python   # time the workflow only

What a new user does, in a temporary directory, with nothing shared with this
checkout but its committed sources:

1. ``git clone`` of this repository's HEAD (committed files only);
2. a new virtual environment of the Python that runs this script (3.11 for the
   README's figure), and the quick start's first line: ``pip install -e .``, with
   pip's download cache off unless ``--pip-cache`` (a fresh machine has none);
3. ``snakemake --cores 2`` from the clone's root, with an empty kernel cache
   (``RVMODEL_CACHE_DIR`` a new directory): the numba kernels compile in it.

It prints the wall time of each step and of the whole against the target (at most
4 minutes, install included), the CPU time of the workflow's processes, the lines
the workflow printed about compiling, and the foreign load (the machine's busy time
not spent by this benchmark, over the wall time): figures taken while other
processes used the cores are marked as such.  It asserts nothing.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
TARGET_S = 240.0


def machine_busy_seconds() -> float:
    """The machine's busy CPU time since boot, from /proc/stat (user + nice + system + irq + softirq + steal)."""
    with open("/proc/stat") as stat:
        fields = [int(x) for x in stat.readline().split()[1:]]
    busy = fields[0] + fields[1] + fields[2] + fields[5] + fields[6] + fields[7]
    return busy / os.sysconf("SC_CLK_TCK")


def children_cpu_seconds() -> float:
    usage = resource.getrusage(resource.RUSAGE_CHILDREN)
    return usage.ru_utime + usage.ru_stime


def timed(step: str, command: list[str], cwd: Path, env: dict, log: Path) -> dict:
    """Run ``command``, its output to ``log``; wall time, CPU time of its processes and the foreign load."""
    print(f"{step}: {' '.join(command)}", flush=True)
    busy0, cpu0, t0 = machine_busy_seconds(), children_cpu_seconds(), time.perf_counter()
    with open(log, "w") as out:
        done = subprocess.run(command, cwd=cwd, env=env, stdout=out, stderr=subprocess.STDOUT)
    wall = time.perf_counter() - t0
    cpu = children_cpu_seconds() - cpu0
    foreign = max(0.0, (machine_busy_seconds() - busy0) - cpu) / wall
    if done.returncode != 0:
        sys.exit(f"{step} failed (exit status {done.returncode}); its output: {log}")
    print(f"  {wall:6.1f} s wall, {cpu:6.1f} s CPU, foreign load {foreign:.2f} cores", flush=True)
    return {"wall": wall, "cpu": cpu, "foreign": foreign}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--pip-cache", action="store_true", help="let pip use its download cache")
    parser.add_argument("--skip-install", action="store_true", help="time the workflow only (needs --python)")
    parser.add_argument("--python", default=None, help="the interpreter of an existing environment with rvmodel")
    parser.add_argument("--keep", action="store_true", help="keep the temporary directory")
    args = parser.parse_args()
    if args.skip_install and not args.python:
        parser.error("--skip-install needs --python")

    work = Path(tempfile.mkdtemp(prefix="rvmodel-first-run-"))
    clone, kernels = work / "rvmodel", work / "kernel-cache"
    kernels.mkdir()
    print(f"in {work}", flush=True)
    subprocess.run(["git", "clone", "--quiet", str(ROOT), str(clone)], check=True)
    head = subprocess.run(["git", "rev-parse", "--short", "HEAD"], cwd=clone, capture_output=True, text=True).stdout

    env = dict(os.environ, RVMODEL_CACHE_DIR=str(kernels))
    env.pop("PYTHONPATH", None)
    steps = {}
    if args.skip_install:
        python = Path(args.python).resolve()
    else:
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-m", "venv", str(work / "venv")], check=True)
        venv_s = time.perf_counter() - t0
        python = work / "venv" / "bin" / "python"
        if not args.pip_cache:
            env["PIP_NO_CACHE_DIR"] = "1"
        steps["install"] = timed("install", [str(python), "-m", "pip", "install", "--quiet", "-e", "."], clone, env,
                                 work / "install.log")
        steps["install"]["wall"] += venv_s
    env["PATH"] = f"{python.parent}{os.pathsep}{env['PATH']}"
    steps["workflow"] = timed("workflow", ["snakemake", "--cores", "2"], clone, env, work / "workflow.log")

    log = (work / "workflow.log").read_text()
    compiling = [line for line in log.splitlines() if line.startswith("rvmodel:")]
    jobs = [line for line in log.splitlines() if "steps (100%) done" in line]
    total = sum(step["wall"] for step in steps.values())
    foreign = max(step["foreign"] for step in steps.values())
    print()
    print(f"README quick start at {head.strip()}, {sys.version.split()[0]}, "
          f"pip cache {'on' if args.pip_cache else 'off'}, empty kernel cache")
    for name, step in steps.items():
        print(f"  {name:9s} {step['wall']:6.1f} s wall  {step['cpu']:6.1f} s CPU")
    print(f"  total     {total:6.1f} s wall  (target <= {TARGET_S:.0f} s: {'PASS' if total <= TARGET_S else 'ABOVE'})")
    for line in compiling:
        print(f"  printed: {line}")
    if jobs:
        print(f"  {jobs[-1].strip()}")
    if foreign > 0.25:
        print(f"WARNING: other processes took {foreign:.2f} cores: these figures are too slow")
    if not args.keep:
        shutil.rmtree(work, ignore_errors=True)


if __name__ == "__main__":
    main()
