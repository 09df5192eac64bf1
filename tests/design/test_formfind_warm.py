"""The compiled kernels' first use (numba compiling or loading its cache) is no part of a
form-finding's wall-clock budget: else a clone's first budgeted solve stops short."""

from __future__ import annotations

import os
import subprocess
import sys
import time

import pytest

import twin.design.formfind.solve as solve
from twin.design.formfind.synthetic import Sphere, corrugated_strips


def _model():
    return corrugated_strips(Sphere(4.0), n_strips=4, n_stations=6, b_range=(-0.1, 0.1), noise=0.005, seed=7)


def test_the_warm_up_runs_before_the_budget_starts(monkeypatch):
    """A warm-up slower than the whole budget (a stand-in for a cold compile) leaves the solve
    its full budget: it converges, and its own seconds stay below the budget."""
    free = solve.form_find(_model())
    assert free.converged
    calls = []

    def slow_warm(model):
        calls.append(model)
        time.sleep(1.5)

    monkeypatch.setattr(solve, "warm_kernels", slow_warm)
    r = solve.form_find(_model(), max_seconds=1.0)
    assert calls, "a budgeted solve warms the kernels first"
    assert r.converged and r.iterations == free.iterations
    assert r.seconds < 1.0
    calls.clear()
    solve.form_find(_model())  # no budget: nothing to protect, no warm-up
    assert not calls


def test_the_warm_up_changes_no_result(monkeypatch):
    """The throwaway solve has its own goals and closest-point history: a solve after it gives
    the same points as one in a process where it never ran."""
    monkeypatch.setattr(solve, "_WARM", {})
    solve.warm_kernels(_model())
    assert solve._WARM["done"]
    a = solve.form_find(_model(), max_seconds=60.0)
    b = solve.form_find(_model())
    assert a.iterations == b.iterations and (a.P == b.P).all()


@pytest.mark.slow
def test_a_cold_numba_cache_does_not_cut_a_budgeted_solve_short(tmp_path):
    """In a fresh process with an empty numba cache (a fresh clone: compiling takes 8-13 s
    CPU), the canopy's settled form-finding with `twin design layout`'s 5 s budget converges,
    as it does warm (before the warm-up it stopped after 2 iterations)."""
    code = ("import sys; sys.path.insert(0, 'benchmarks'); import bench_formfind as bf;"
            "from twin.design.formfind.bridge import form_find_graph;"
            "scene, graph = bf.canopy_graph();"
            "rec, res = form_find_graph(graph, scene, mode='settled', max_iter=600, max_seconds=5.0);"
            "print(res.iterations, rec.converged, res.seconds)")
    env = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    root = os.path.dirname(os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    out = subprocess.run([sys.executable, "-c", code], env=env, cwd=root, capture_output=True, text=True, check=True)
    its, conv, secs = out.stdout.split()[-3:]
    assert conv == "True" and int(its) > 100, out.stdout
    assert float(secs) < 5.0
