"""The CP-SAT reference: optimal on tiny instances, never worse than the heuristic, same rules."""

from dataclasses import replace

import pytest

from twin.design.cpsat import small_instance, solve_exact
from twin.design.grouping import _placed_records, check_layout, search
from twin.records.design import Layout

pytest.importorskip("ortools")


@pytest.mark.parametrize("seed", [0, 2])
def test_cpsat_is_optimal_valid_and_bounds_the_heuristic(seed):
    specs, cand, rules, params = small_instance(12, 1, seed, length=0.8)
    heur = search(specs, cand, rules, replace(params, restarts=4))
    res = solve_exact(specs, cand, rules, params, time_limit=60, hint=heur if heur.ok else None)
    assert res.status == "OPTIMAL"
    L = Layout("x", tuple(tuple(r) for r in _placed_records(res.search)), tuple(specs))
    assert check_layout(L, rules, cand, slop=0.002) == []
    assert heur.ok
    assert heur.cost >= res.cost - 1e-6  # an optimum is a lower bound for any valid layout
    assert (heur.cost - res.cost) / res.cost <= 0.05


def test_cpsat_and_heuristic_agree_on_infeasibility():
    specs, cand, rules, params = small_instance(4, 1, 0, length=1.5)  # 4 small pieces, 1.5 m strip
    heur = search(specs, cand, rules, params)
    res = solve_exact(specs, cand, rules, params, time_limit=30)
    assert not heur.ok
    assert res.status == "INFEASIBLE" and res.search is None


def test_heuristic_finds_the_layout_cpsat_finds_on_the_former_miss():
    """12 pieces, 2 strips x 0.6 m of the arch, seed 0: the ranked search (beam, back-jump
    limits) found no layout where CP-SAT proves one optimal; the complete backtracking
    pass (``GroupingParams.complete``) must find a valid one within 5 % of the optimum."""
    specs, cand, rules, params = small_instance(12, 2, 0, length=0.6)
    heur = search(specs, cand, rules, replace(params, restarts=8))
    assert heur.ok
    L = Layout("x", tuple(tuple(r) for r in _placed_records(heur)), tuple(specs))
    assert check_layout(L, rules, cand) == []
    res = solve_exact(specs, cand, rules, params, time_limit=60, hint=heur)
    assert res.status == "OPTIMAL"
    assert heur.cost >= res.cost - 1e-6
    assert (heur.cost - res.cost) / res.cost <= 0.05
