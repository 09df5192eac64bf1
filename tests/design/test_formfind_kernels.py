"""The compiled projections (numba) against the numpy reference: two implementations, one answer."""

from __future__ import annotations

import numpy as np
import pytest

from twin.design.formfind import goals as G
from twin.design.formfind.residuals import fast_check, planarity
from twin.design.formfind.solve import form_find
from twin.design.formfind.synthetic import Sphere, corrugated_strips

pytest.importorskip("numba")


@pytest.fixture
def jit_and_numpy():
    """Call ``f()`` once compiled and once in numpy; restores the compiled default."""

    def both(f):
        G.set_jit(False)
        try:
            ref = f()
        finally:
            G.set_jit(True)
        assert G.jit() is not None
        return ref, f()

    yield both
    G.set_jit(True)


def _model(seed=3):
    return corrugated_strips(Sphere(3.0), n_strips=5, n_stations=6, b_range=(-0.2, 0.2), noise=0.01,
                             slack=(0.3, 1.0), overlap=0.02, seed=seed)


def test_every_goal_projects_alike(jit_and_numpy):
    m = _model()
    r = form_find(m, max_iter=5)  # a state off every goal's set: stretched, twisted, outside
    rng = np.random.default_rng(0)
    P = r.P + rng.normal(0.0, 0.01, r.P.shape) * np.r_[np.ones(r.built.n3), np.zeros(len(r.P) - r.built.n3)][:, None]
    seen = set()
    for g in r.built.groups:
        a, b = jit_and_numpy(lambda g=g: np.asarray(g.project(P)))
        assert a.shape == b.shape
        tol = 1e-9 if g.name == "pull" else 1e-12  # pull: per-point vs all-points Newton stop
        assert np.abs(a - b).max() <= tol, g.name
        seen.add(g.name)
    assert {"isometry", "planarity", "fold_angle", "mountain_valley", "pull", "smooth", "inside",
            "flap_inside", "edge_match"} <= seen
    # the residual tests the stop rule makes
    faces = [tuple(f) for f in m.faces]
    a, b = jit_and_numpy(lambda: planarity(P, faces))
    assert np.abs(a - b).max() <= 1e-12 and a.max() > 1e-3
    a, b = jit_and_numpy(lambda: fast_check(r.built, P))
    assert np.array_equal(a, b)


def test_degenerate_faces_project_alike(jit_and_numpy):
    """Repeated eigenvalues (a square, a regular pentagon, a collinear triple) and a face
    folded onto a line (rank-deficient Procrustes: the SVD path)."""
    sq = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0], [0, 1, 0.0]])
    pent = np.array([[np.cos(t), np.sin(t), 0.0] for t in np.linspace(0, 2 * np.pi, 6)[:-1]])
    line = np.array([[0, 0, 0], [1, 0, 0], [2, 0, 0.0]])
    P = np.vstack([sq, pent, line, np.c_[sq[:, :2], np.zeros(4)], np.zeros((4, 3))])
    pl = G.Planarity(idx=np.array([[0, 1, 2, 3]]), weight=1.0)
    pl5 = G.Planarity(idx=np.array([[4, 5, 6, 7, 8]]), weight=1.0)
    st = G.Straightness(idx=np.array([[9, 10, 11]]), weight=1.0)
    iso = G.Isometry(idx=np.array([[0, 1, 2, 3, 12, 13, 14, 15], [0, 1, 2, 3, 16, 17, 18, 19]]), weight=1.0)
    for g in (pl, pl5, st, iso):
        a, b = jit_and_numpy(lambda g=g: g.project(P))
        assert np.abs(a - b).max() <= 1e-12, g.name
    # a planar face projects onto itself; a straight line onto itself
    C = sq - sq.mean(axis=0)
    assert np.abs(pl.project(P)[0] - C).max() <= 1e-15
    assert np.abs(st.project(P)[0] - (line - line.mean(axis=0))).max() <= 1e-15


def test_solves_agree_compiled_and_numpy(jit_and_numpy):
    """The same solve, compiled and numpy, agrees to round-off; with the stock-limit
    escalations both converge, but which pieces an escalation strengthens can turn on
    round-off where one sits at the limit (seed 4: 3 escalations, forms 11 mm apart), so
    there the thresholds are compared, not the points."""
    a, b = jit_and_numpy(lambda: form_find(_model(4), max_iter=400, max_escalations=0))
    assert a.iterations == b.iterations
    assert abs(a.result.energy - b.result.energy) <= 1e-7 * a.result.energy  # measured 4e-9
    assert np.abs(a.P - b.P).max() < 1e-9
    a, b = jit_and_numpy(lambda: form_find(_model(4), max_iter=400))
    assert a.converged and b.converged and a.escalations == b.escalations
    for r in (a, b):
        assert r.residuals["boundary_violations"] == 0 and r.residuals["max_isometry_mm"] <= 1.0
