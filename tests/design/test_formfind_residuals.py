"""Residual shortcuts against their definitions: the cut polygon and the convex-outline test."""

from __future__ import annotations

import numpy as np
from shapely.geometry import Polygon
from shapely.ops import unary_union

from twin.design.formfind.residuals import (concave_pieces, cut_polygons, exact_violations, fast_check,
                                            flap_polygon)
from twin.design.formfind.solve import form_find
from twin.design.formfind.synthetic import Sphere, corrugated_strips


def _solved(**kw):
    m = corrugated_strips(Sphere(4.0), n_strips=5, n_stations=6, b_range=(-0.15, 0.15), slack=(0.3, 0.9),
                          overlap=0.02, seed=5, **kw)
    return form_find(m, max_iter=30)


def test_cut_polygon_is_the_union_of_faces_and_flaps():
    r = _solved()
    b, P = r.built, r.P
    fp = np.asarray(b.model.face_piece)
    cuts = cut_polygons(b, P)
    assert any(b.flap_edges)
    for pc, cut in enumerate(cuts):
        faces = [Polygon(P[list(b.face_pat[fi]), :2]) for fi in np.flatnonzero(fp == pc)]
        flaps = [Polygon(flap_polygon(P[a, :2], P[c, :2], w, sd)) for (a, c, w, sd) in b.flap_edges[pc]]
        ref = unary_union([f if f.is_valid else f.buffer(0) for f in faces] + flaps)
        assert cut.symmetric_difference(ref).area <= 1e-12 * ref.area


def test_vertex_test_decides_convex_outlines_exactly():
    """Where every vertex and flap corner is inside a convex outline, so is the cut polygon;
    the exact test is left only for concave outlines."""
    seen: set = set()
    for it in (0, 3, 30):
        m = corrugated_strips(Sphere(4.0), n_strips=5, n_stations=6, b_range=(-0.15, 0.15), slack=(0.3, 0.9),
                              overlap=0.02, seed=5)
        r = form_find(m, max_iter=max(it, 1))
        b, P = r.built, r.P
        assert len(concave_pieces(b)) == 0  # the synthetic stock is quads
        ok = fast_check(b, P)
        exact = set(exact_violations(b, P))
        # fast has no tolerance, exact 1 µm: passing fast implies passing exact
        assert exact <= set(np.flatnonzero(~ok).tolist())
        seen.update(exact)
    assert seen  # some states did violate
    # a concave outline is found as such
    m = corrugated_strips(Sphere(4.0), n_strips=2, n_stations=3, seed=1)
    o = np.asarray(m.pieces[0].outline, dtype=float)
    c = o.mean(axis=0)
    notch = 0.5 * (o[0] + o[1]) * 0.8 + 0.2 * c  # a vertex pushed inwards between corners 0 and 1
    m.pieces[0].outline = np.vstack([o[:1], notch, o[1:]])
    r = form_find(m, max_iter=1)
    assert concave_pieces(r.built).tolist() == [0]
