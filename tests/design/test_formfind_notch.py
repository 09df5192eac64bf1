"""A cut edge across a concave outline's notch: every pattern point inside, the cut polygon
not (a reflex corner of the outline inside the pattern).  The vertex goals cannot see it;
the escalation cuts the notch's side off the piece's solver region (solve._notch_cuts).

The case: the canopy at 8 corrugations with station splits and the default twist folds,
where two pieces with concave outlines (C189, C238: 72-80 % of their hulls) ended so,
unconverged, before the notch cut (measured 2026-12-12)."""

from pathlib import Path

import pytest
from shapely.geometry import Polygon

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module")
def split8():
    from twin.design.cli import DesignInputs
    from twin.records import GroupingParams

    inp = DesignInputs(ROOT / "scenes" / "canopy.toml", seed=0)
    _, g = inp.layout(GroupingParams(seed=0, corrugations=8, split_at=(0.25, 0.5, 0.75)))
    return inp, g


def test_without_the_notch_cut_the_edge_stays_across_the_notch(split8, monkeypatch):
    import twin.design.formfind.solve as S
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.formfind.residuals import fast_check

    inp, g = split8
    monkeypatch.setattr(S, "_notch_cuts", lambda built, P, pieces: set())
    ff, res = form_find_graph(g, inp.scene, mode="fast")
    assert not ff.converged and ff.residuals["boundary_violations"] > 0
    assert fast_check(res.built, res.P).all()  # every pattern point and flap corner inside


@pytest.mark.parametrize("mode", ["fast", "settled"])
def test_the_notch_cut_brings_the_cut_inside(split8, mode):
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.formfind.model import _eroded

    inp, g = split8
    ff, res = form_find_graph(g, inp.scene, mode=mode)
    assert ff.converged and ff.residuals["boundary_violations"] == 0 and ff.stats["escalations"] >= 1
    b = res.built
    cut = 0
    for pc, ps in enumerate(b.model.pieces):
        was = Polygon(_eroded(ps.outline, ps.margin, ps.piece_id))
        now = Polygon(b.regions.polygons[pc])
        if now.equals_exact(was, 0.0):
            continue
        cut += 1
        assert was.buffer(1e-9).contains(now)  # only ever smaller than the stock's
        assert now.area >= 0.5 * was.area
    assert cut >= 1
