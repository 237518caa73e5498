"""Measured units: 100 units through the workflow, and selective assembly of 3 lots of 24.

    python benchmarks/measured.py                 # both figures
    python benchmarks/measured.py --skip-workflow

1. ``workflow``: examples/make_measured.py writes 100 units' parts to a
   temporary folder, and Snakemake runs rule ``measured_units`` on them (32 steps
   per crank revolution, 2 cores), once to warm the kernels' cache, then again from
   scratch; the second wall time is the figure (target: at most 60 s).
2. ``assemble``: lots of 24 discs (12 per position), 24 crank shafts and 24 pin
   sets (in groups) for the frames of 8 units, drawn from the example's scenario;
   :func:`rvmodel.study.selective.selective_assembly` at 32 steps, its model runs
   included (target: at most 60 s).  Prints the model runs, the time, and the
   selective against random figures.
"""

from __future__ import annotations

import argparse
import importlib.util
import os
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))


def _script():
    spec = importlib.util.spec_from_file_location("make_measured", REPO / "examples" / "make_measured.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def workflow_figure(n_units: int = 100) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        _script().main(["--units", str(n_units), "--out", str(tmp / "measured")])
        config = {"scenarios": ["tight"], "scenario_dir": str(REPO / "config" / "scenarios"),
                  "measured": {"dir": str(tmp / "measured"), "spec_limit_arcsec": 20.0,
                               "simulation": {"solver": {"name": "quasistatic", "steps_per_crank_rev": 32}}},
                  "threads": {"simulate": 2, "local": 2}}
        (tmp / "config.yaml").write_text(yaml.safe_dump(config))
        command = [sys.executable, "-m", "snakemake", "results/measured/units.parquet", "--cores", "2",
                   "--directory", str(tmp / "run"), "--snakefile", str(REPO / "Snakefile"),
                   "--configfile", str(tmp / "config.yaml")]
        times = []
        for attempt in range(2):
            shutil.rmtree(tmp / "run", ignore_errors=True)
            start = time.perf_counter()
            done = subprocess.run(command, capture_output=True, text=True,
                                  env={**os.environ, "PYTHONPATH": str(REPO)})
            times.append(time.perf_counter() - start)
            if done.returncode != 0:
                raise SystemExit(f"snakemake failed:\n{done.stdout[-3000:]}\n{done.stderr[-3000:]}")
        import pandas as pd
        table = pd.read_parquet(tmp / "run" / "results" / "measured" / "units.parquet")
        print(f"workflow: {len(table)} measured units, rule measured_units from a clean run: "
              f"{times[1]:.1f} s warm ({times[0]:.1f} s the first time), 2 cores (target <= 60 s)")
        return times[1]


def assemble_figure(steps: int = 32) -> float:
    from rvmodel.study.scenario import Scenario
    from rvmodel.study.selective import selective_assembly
    from rvmodel.io.measured import Measurements, read_measurements, write_measurements
    from rvmodel.simulation import SimulationConfig
    scenario = Scenario.from_yaml(REPO / "examples" / "measured_scenario.yaml")
    tables = _script().measured_tables(scenario, 12, 24)   # 12 frames, 24 discs, 36 shafts, 24 pin sets
    with tempfile.TemporaryDirectory() as tmp:
        write_measurements(tables, tmp)
        full = read_measurements(tmp)
    data = dict(full.tables)
    data["assembly"] = data["assembly"].iloc[:8].reset_index(drop=True)     # 8 frames
    data["crank_shafts"] = data["crank_shafts"].iloc[:24].reset_index(drop=True)
    m = Measurements(full.directory, data, full.sources)
    config = SimulationConfig.from_dict({"solver": {"steps_per_crank_rev": steps}})
    from rvmodel.simulation import simulate
    simulate(steps_per_crank_rev=8)  # load the kernels before the clock starts
    start = time.perf_counter()
    result = selective_assembly(m, config, spec_limit_arcsec=20.0, n_random=200)
    seconds = time.perf_counter() - start
    table = result.comparison
    chosen = table[(table["assembly"] == "selective") & (table["evaluated_by"] == "model")].iloc[0]
    random = table[(table["assembly"] == "random") & (table["evaluated_by"] == "surrogate")]
    print(f"assemble: 8 units from 24 discs, 24 crank shafts, 24 pin sets ({steps} steps): "
          f"{seconds:.1f} s with its {result.model_runs} model runs, 1 core (target <= 60 s); "
          f"selective {chosen['units_in_spec']}/8 within 20 arcsec, worst {chosen['worst_arcsec']:.2f} arcsec; "
          f"random: {random['units_in_spec'].mean():.2f}/8 on average, median worst "
          f"{random['worst_arcsec'].median():.2f} arcsec; additive model within "
          f"{result.surrogate_error_arcsec:.2f} arcsec of the model ({result.method})")
    return seconds


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-workflow", action="store_true")
    parser.add_argument("--skip-assemble", action="store_true")
    args = parser.parse_args(argv)
    if not args.skip_assemble:
        assemble_figure()
    if not args.skip_workflow:
        workflow_figure()
    return 0


if __name__ == "__main__":
    sys.exit(main())
