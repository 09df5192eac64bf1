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


def test_tangled_faces_against_shapely():
    """tangled_faces against an independent reference: a face is tangled when its flat
    pattern is not a valid (simple) shapely polygon or has lost its starting orientation."""
    from twin.design.formfind.residuals import tangled_faces

    r = _solved()
    b = r.built
    rng = np.random.default_rng(2)
    seen = {True: 0, False: 0}
    for trial in range(40):
        P = r.P.copy()
        pat = np.arange(b.n3, len(P))
        P[pat, :2] += rng.normal(0.0, 0.03 * (trial % 5 + 1), (len(pat), 2))  # 30-150 mm: some faces tangle
        got = set(tangled_faces(b, P).tolist())
        for fi, f in enumerate(b.face_pat):
            U, U0 = P[list(f), :2], b.P0[list(f), :2]
            poly = Polygon(U)
            ref = not poly.is_valid or poly.area <= 0 or Polygon(U).exterior.is_ccw != Polygon(U0).exterior.is_ccw
            assert (fi in got) == ref, (trial, fi, U.tolist())
            seen[ref] += 1
    assert seen[True] > 20 and seen[False] > 20


def test_the_fast_stop_waits_for_untangled_patterns(monkeypatch):
    """Canopy candidates of the loop (the genomes of rng 11, without twist folds: those fold
    the warped faces that tangled, and these genomes no longer tangle with them): with the
    tangle test taken out of the stop test, some fast forms stop with a face's pattern
    crossed over itself; with it, no converged form has one."""
    from dataclasses import replace

    import twin.design.formfind.solve as S
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.genome import N_GENES, decode
    from twin.design.optimize.evaluator import _NO_SPLITS, inputs_for
    from twin.errors import TwinError

    inp, _ = inputs_for(str(__import__("pathlib").Path(__file__).resolve().parents[2] / "scenes" / "canopy.toml"))
    rng = np.random.default_rng(11)
    graphs = []
    for _ in range(14):
        try:
            graphs.append(inp.layout(decode(rng.random(N_GENES), inp.pieces, seed=0,
                                            base=replace(_NO_SPLITS, twist_fold=0.0)))[1])
        except TwinError:
            continue
    assert len(graphs) >= 6

    def tangled_counts():
        out = []
        for g in graphs:
            rec, res = form_find_graph(g, inp.scene, mode="fast", max_iter=600)
            out.append((rec.converged, rec.residuals["tangled_faces"]))
        return out

    with_check = tangled_counts()
    assert all(t == 0 for conv, t in with_check if conv)
    assert sum(conv for conv, _ in with_check) >= 6
    real = S.tangled_faces
    monkeypatch.setattr(S, "tangled_faces", lambda built, P: real(built, P)[:0])
    without = tangled_counts()
    assert any(conv and t > 0 for conv, t in without)


def test_sheet_areas_against_shapely_and_under_scaling():
    """`sheet_areas` of planar faces is their polygon area (shapely, in each face's plane for
    the patterns); scaling every point by s scales both by s^2, and the two ratios the
    residuals report follow: 1 at the start, s^2 when the whole shell shrinks by s."""
    from twin.design.formfind.residuals import residuals, sheet_areas

    r = _solved()
    b = r.built
    a3, ap = sheet_areas(b, b.P0)
    ref = sum(Polygon(b.P0[list(f), :2]).area for f in b.face_pat)  # patterns lie at z = 0
    assert ap == np.float64(ap) and abs(ap - ref) <= 1e-12 * ref
    s = 0.7
    a3s, aps = sheet_areas(b, s * b.P0)
    assert abs(a3s - s * s * a3) <= 1e-12 * a3 and abs(aps - s * s * ap) <= 1e-12 * ap
    assert residuals(b, b.P0)["shell_area_ratio"] == 1.0 and residuals(b, b.P0)["usage_ratio"] == 1.0
    shrunk = residuals(b, s * b.P0)
    assert abs(shrunk["shell_area_ratio"] - s * s) < 1e-12 and abs(shrunk["usage_ratio"] - s * s) < 1e-12

