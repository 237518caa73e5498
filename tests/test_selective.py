"""Selective assembly: exact steps, the exact optimum on a tiny lot, and better than
random assembly of the shipped example's lots."""

from itertools import permutations
from pathlib import Path

import numpy as np
import pytest

from rvmodel.analysis.assignment import assign, block_assignment, brute_force_assignment, objective_key
from rvmodel.analysis.selective import METRICS, measured_lots, part_responses, selective_assembly
from rvmodel.measured import Measurements, check_assembly, read_measurements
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
    from rvmodel.analysis.assignment import random_assignment, unit_metrics
    base, slot_kinds, _ = tiny
    p2p = METRICS["te_p2p"]
    exact = brute_force_assignment(base, slot_kinds, p2p, "worst")
    found = block_assignment(base, slot_kinds, p2p, "worst")
    rng = np.random.default_rng(0)
    random = [unit_metrics(base, slot_kinds, random_assignment(2, slot_kinds, rng), p2p).max() for _ in range(200)]
    assert exact.key[0] <= found.key[0] <= np.quantile(random, 0.1)


def test_selective_assembly_beats_random_assembly_of_the_example_lots():
    """All units of the example, its lots, at a coarse resolution: more units within spec
    than the median random assembly and a worst unit better than every random one, by the
    full model; the additive model is within a few arcsec of the full model."""
    m = read_measurements(EXAMPLE)
    result = selective_assembly(m, COARSE, spec_limit_arcsec=20.0, n_random=50, n_validate=1)
    table = result.comparison
    chosen = table[(table["assembly"] == "selective") & (table["evaluated_by"] == "model")].iloc[0]
    random = table[(table["assembly"] == "random") & (table["evaluated_by"] == "surrogate")]
    assert chosen["units_in_spec"] > random["units_in_spec"].median()
    assert chosen["worst_arcsec"] < random["worst_arcsec"].min()
    print("additive model against the model, largest difference (arcsec):", result.surrogate_error_arcsec)
    assert result.surrogate_error_arcsec < 3.0  # docs/measured.md: within 2-3 arcsec on the example
    assert result.model_runs == 1 + 8 + 16 + 3 * 24 + 3 + 3 * 8
    # the chosen assembly is a valid assembly table of the same parts
    check = Measurements(m.directory, {**m.tables, "assembly": result.assembly}, m.sources)
    check_assembly(check)
