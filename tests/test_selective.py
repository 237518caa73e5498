"""Selective assembly: exact steps, the exact optimum on a tiny lot, and better than
random assembly of the shipped example's lots."""

from itertools import permutations
from pathlib import Path

import numpy as np
import pytest

from rvmodel.methods.assignment import assign, block_assignment, brute_force_assignment, objective_key
from rvmodel.study.selective import METRICS, measured_lots, part_responses, selective_assembly
from rvmodel.io.measured import Measurements, read_measurements
from rvmodel.simulation import SimulationConfig

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "measured"
COARSE = SimulationConfig.from_dict({"solver": {"steps_per_crank_rev": 8}})


@pytest.mark.parametrize("objective", ["yield", "worst"])
def test_one_step_is_the_exact_assignment(objective):
    """assign() against every permutation of small random cost matrices."""
    rng = np.random.default_rng(3)
    for _ in range(50):
        n, m = int(rng.integers(1, 4)), int(rng.integers(3, 6))
        cost = rng.uniform(0, 10, size=(n, m))
        chosen = assign(cost, objective, 5.0)
        assert len(set(chosen.tolist())) == n

        def key(columns):
            return objective_key(cost[np.arange(n), list(columns)], objective, 5.0)
        assert key(chosen) == min(key(c) for c in permutations(range(m), n))


def _tiny_lot() -> Measurements:
    """Two units of the example: their frames, two discs per position, six crank shafts."""
    m = read_measurements(EXAMPLE)
    tables = dict(m.tables)
    tables["assembly"] = tables["assembly"].iloc[:2].reset_index(drop=True)
    tables["discs"] = tables["discs"][tables["discs"]["disc_id"].isin(["D001", "D002", "D003", "D004"])]
    tables["crank_shafts"] = tables["crank_shafts"].iloc[:6]
    del tables["pin_groups"]
    return Measurements(m.directory, tables, m.sources)


@pytest.fixture(scope="module")
def tiny():
    m = _tiny_lot()
    lots = measured_lots(m)
    base, slot_kinds, runs = part_responses(m, lots, COARSE)
    return base, slot_kinds, runs


@pytest.mark.parametrize("objective", ["yield", "worst"])
def test_on_a_tiny_lot_the_assignment_equals_brute_force(tiny, objective):
    """2 units, 2 + 2 discs, 6 crank shafts: all 2 x 2 x 720 assemblies tried; the
    assignment (exact on a lot this small) finds the optimum, the search no worse than
    the median assembly."""
    base, slot_kinds, runs = tiny
    assert runs == 1 + 2 + 4 + 3 * 6  # ideal, frames, discs, each shaft at each position
    limit = float(METRICS["te_p2p"](base).mean())
    exact = brute_force_assignment(base, slot_kinds, METRICS["te_p2p"], objective, limit)
    m = _tiny_lot()
    result = selective_assembly(m, COARSE, spec_limit_arcsec=limit, objective=objective, n_random=4, n_validate=0)
    assert result.method == "exact"
    chosen = result.units["surrogate_arcsec"].to_numpy()
    assert objective_key(chosen, objective, limit) == exact.key


def test_the_search_beats_random_assembly_on_a_tiny_lot(tiny):
    """The heuristic search, where the exact one is cheap to check it against: no better
    than the optimum (a check of the bookkeeping), better than 90 % of random assemblies."""
    from rvmodel.methods.assignment import random_assignment, unit_metrics
    base, slot_kinds, _ = tiny
    p2p = METRICS["te_p2p"]
    exact = brute_force_assignment(base, slot_kinds, p2p, "worst")
    found = block_assignment(base, slot_kinds, p2p, "worst")
    rng = np.random.default_rng(0)
    random = [unit_metrics(base, slot_kinds, random_assignment(2, slot_kinds, rng), p2p).max() for _ in range(200)]
    assert exact.key[0] <= found.key[0] <= np.quantile(random, 0.1)


def test_assemble_beats_random_assembly_of_the_example_lots(tmp_path, capsys):
    """`rvmodel assemble` on the example (8 units, coarse resolution): more units within
    spec than the median random assembly of the same lots and a worst unit better than
    every random one, by the full model; the additive model within a few arcsec of the
    model; and its assembly.csv an assembly table of the same parts."""
    import json
    import shutil
    from rvmodel.cli import main
    from rvmodel.io.tables import read_table
    out = tmp_path / "out"
    assert main(["assemble", "--measured", str(EXAMPLE), "--spec-limit-arcsec", "20", "--steps", "8",
                 "--random", "50", "--out", str(out)]) == 0
    summary = json.loads(capsys.readouterr().out)
    units, meta = read_table(out / "selective_units.parquet")
    table, _ = read_table(out / "assembly_comparison.parquet")
    chosen = table[(table["assembly"] == "selective") & (table["evaluated_by"] == "model")].iloc[0]
    random = table[(table["assembly"] == "random") & (table["evaluated_by"] == "surrogate")]
    assert len(random) == 50
    assert chosen["units_in_spec"] > random["units_in_spec"].median()
    assert chosen["worst_arcsec"] < random["worst_arcsec"].min()
    assert chosen["worst_arcsec"] == pytest.approx(units["model_arcsec"].max())
    assert summary["surrogate_error_arcsec"] < 3.0  # docs/measured.md: within 2-3 arcsec on the example
    # ideal, 8 frames, 16 discs, 24 shafts at 3 positions, 3 pin groups; then the full runs
    # of the selective and as-built assemblies and of 2 random ones
    assert meta["rvmodel.model_runs"] == 1 + 8 + 16 + 3 * 24 + 3 + 4 * 8
    assert meta["rvmodel.method"] == "search"
    copy = tmp_path / "measured"
    shutil.copytree(EXAMPLE, copy)
    shutil.copy(out / "assembly.csv", copy / "assembly.csv")
    assert read_measurements(copy).units == list(units["unit_id"])
    assert (out / "assembly_comparison.png").stat().st_size > 10_000
