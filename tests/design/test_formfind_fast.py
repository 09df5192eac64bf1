"""The fast (early-stop) mode and its honest ``converged`` flag (arch scene, arch-60 stock)."""

from __future__ import annotations


import numpy as np
import pytest

from twin.design.formfind.bridge import form_find_graph, model_from_graph
from twin.design.formfind.residuals import exact_violations, planarity
from twin.design.formfind.solve import FAST_STALL, form_find
from twin.errors import FormFindingError

def test_fast_mode_meets_the_thresholds_sooner(arch):
    scene, graph = arch
    rec_s, res_s = form_find_graph(graph, scene, max_seconds=30.0)
    rec_f, res_f = form_find_graph(graph, scene, mode="fast", max_seconds=30.0)
    assert rec_f.converged and rec_s.converged
    # converged means the same thresholds in both modes, checked independently here
    faces = [tuple(f) for f in res_f.built.model.faces]
    assert planarity(res_f.P, faces).max() <= 0.5e-3
    assert exact_violations(res_f.built, res_f.P) == []
    assert rec_f.residuals["boundary_violations"] == 0
    assert res_f.iterations < res_s.iterations


def test_tight_budget_is_labelled_not_converged(arch):
    scene, graph = arch
    rec, res = form_find_graph(graph, scene, mode="fast", max_seconds=1e-4)
    assert not rec.converged and not res.converged
    # the residuals are still reported honestly for what came out
    assert rec.residuals["max_planarity_mm"] >= 0.0
    assert len(rec.pieces) == len(graph.pieces)


def test_repeated_solves_of_one_model_are_identical(arch):
    """The warm-started surface query must not carry history from one solve to the next."""
    scene, graph = arch
    model, _ = model_from_graph(graph, scene)
    a = form_find(model, stop="residual", max_iter=40)
    b = form_find(model, stop="residual", max_iter=40)
    assert a.iterations == b.iterations
    assert np.array_equal(a.P, b.P)


def test_bad_mode_and_stop_are_refused(arch):
    scene, graph = arch
    with pytest.raises(FormFindingError, match="mode 'quick'"):
        form_find_graph(graph, scene, mode="quick")
    model, _ = model_from_graph(graph, scene)
    with pytest.raises(FormFindingError, match="stop 'soon'"):
        form_find(model, stop="soon")


def test_stall_watch_calls_a_stall_only_when_the_same_pieces_stay_out():
    from twin.design.formfind.solve import StallWatch

    w = StallWatch(checks=4, ratio=0.8)
    # getting in (each check 30 % closer): never a stall
    assert not any(w.update([3], 1e-3 * 0.7**k) for k in range(12))
    # stuck at 0.4-0.5 mm: a stall once the window is full, not before
    w = StallWatch(checks=4, ratio=0.8)
    calls = [w.update([3, 5], d) for d in (5e-4, 4e-4, 4.5e-4, 4.2e-4)]
    assert calls == [False, False, False, True] and w.stalled
    # a check that finds the shell not flat (or nothing outside) starts the window again
    w = StallWatch(checks=4, ratio=0.8)
    assert not any(w.update(o, 5e-4) for o in ([3], [3], None, [3], [3], [3]))
    # different pieces each time: the shell is still moving, no stall
    w = StallWatch(checks=4, ratio=0.8)
    assert not any(w.update([k], 5e-4) for k in range(8))


def test_a_stalled_shell_escalates_early():
    """A tight stock: the shell is flat from the start with pieces just outside their outlines.
    Without the stall test the fast mode waits for the run to settle before it escalates;
    with it, the escalation comes after eight checks — the same thresholds, converged, and
    the same answer for the same model."""
    from twin.design.formfind.synthetic import Sphere, corrugated_strips

    m = corrugated_strips(Sphere(3.0), n_strips=3, n_stations=6, b_range=(-0.15, 0.15), slack=(0.2, 0.6),
                          overlap=0.02, seed=2)
    for p in m.pieces:
        p.margin = 2e-3  # the fast mode's inset
    late = form_find(m, stop="residual", stall=None, max_iter=600)
    early = form_find(m, stop="residual", stall=FAST_STALL, max_iter=600)
    assert late.converged and late.escalations == 1 and late.stalls == 0
    assert early.converged and early.escalations == 1 and early.stalls == 1
    assert early.iterations < 0.6 * late.iterations  # 67 vs 122 (stock and sheet escalated together)
    faces = [tuple(f) for f in early.built.model.faces]
    assert planarity(early.P, faces).max() <= 0.5e-3 and exact_violations(early.built, early.P) == []
    again = form_find(m, stop="residual", stall=FAST_STALL, max_iter=600)
    assert again.iterations == early.iterations and np.array_equal(again.P, early.P)
    # the settled mode never calls a stall
    assert form_find(m, stall=FAST_STALL, max_iter=600).stalls == 0
    # and the fast mode's default leaves it off
    assert form_find(m, stop="residual", max_iter=600).iterations == late.iterations
