"""Make a synthetic measured data set: part tables as a CMM would report them.

The parts are drawn from a tolerance scenario (default
examples/measured_scenario.yaml) with the project's own sampling: its Monte
Carlo design (seeded by the scenario's ``seeds.montecarlo``), one design row
per unit's worth of parts, each row turned into an error set
(:func:`rvmodel.study.design.row_error_set`) and then into the part tables
(:func:`rvmodel.io.measured.unit_part_tables`).  The assembly table puts row k's
parts into unit k (an as-built, unselected assembly).  Pin-diameter groups
for selective assembly are drawn from the scenario's ``pin_radius``
distribution: one radius deviation per pin set, rounded to its 1 um class.

    python examples/make_measured.py                       # examples/measured/, 8 units
    python examples/make_measured.py --units 100 --out /tmp/measured100

The same arguments give the same bytes.
"""

from __future__ import annotations

import argparse
from pathlib import Path
import sys

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # this checkout's rvmodel

from rvmodel.study.design import row_error_set, sample_design  # noqa: E402
from rvmodel.study.scenario import Scenario  # noqa: E402
from rvmodel.io.measured import read_measurements, unit_part_tables, write_measurements  # noqa: E402

HERE = Path(__file__).resolve().parent


def measured_tables(scenario: Scenario, n_units: int, pin_sets: int) -> dict[str, pd.DataFrame]:
    """The part tables of ``n_units`` units' worth of parts, plus ``pin_sets`` pin sets in groups."""
    scenario = scenario.replaced(montecarlo={"n_samples": n_units})
    design = sample_design(scenario, "montecarlo")
    inputs = [c for c in design.columns if c != "sample_id"]
    tables: dict[str, list] = {}
    for k, row in enumerate(design[inputs].itertuples(index=False)):
        errors = row_error_set(scenario, dict(zip(inputs, row)))
        # serial numbers per part kind, as a shop would give them
        ids = {"housing_id": f"H{k + 1:03d}", "disc1_id": f"D{2 * k + 1:03d}", "disc2_id": f"D{2 * k + 2:03d}",
               **{f"crank_shaft{i + 1}_id": f"C{3 * k + i + 1:03d}" for i in range(3)},
               "carrier_id": f"K{k + 1:03d}", "bearing_set_id": f"B{k + 1:03d}"}
        for name, frame in unit_part_tables(errors, f"U{k + 1:03d}", ids).items():
            tables.setdefault(name, []).append(frame)
    tables = {name: pd.concat(frames, ignore_index=True) for name, frames in tables.items()}
    if pin_sets:
        # one more stream of the same seed, after the design's
        rng = np.random.default_rng([scenario.seed_montecarlo, 1])
        radius = scenario.error_types["pin_radius"].distribution.scipy().rvs(size=pin_sets, random_state=rng)
        classes = np.rint(radius).astype(int)
        values, counts = np.unique(classes, return_counts=True)
        tables["pin_groups"] = pd.DataFrame({"pin_group_id": [f"P{v:+d}" for v in values],
                                             "pin_radius_deviation_um": values.astype(float), "sets": counts})
    return tables


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scenario", default=str(HERE / "measured_scenario.yaml"))
    parser.add_argument("--units", type=int, default=8, help="units' worth of parts (default 8)")
    parser.add_argument("--pin-sets", type=int, help="pin sets in the pin-diameter groups (default 2 x units)")
    parser.add_argument("--out", default=str(HERE / "measured"), help="directory of the tables")
    args = parser.parse_args(argv)
    scenario = Scenario.from_yaml(args.scenario)
    tables = measured_tables(scenario, args.units, 2 * args.units if args.pin_sets is None else args.pin_sets)
    paths = write_measurements(tables, args.out)
    read_measurements(args.out)  # what was written reads back
    print(f"wrote {len(paths)} tables, {args.units} units, to {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
