"""FormFound record shape, OBJ output, and the cut ⊂ outline invariant (hypothesis)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from shapely.geometry import MultiPoint, Polygon

from twin.design.formfind.model import FormModel, PieceSpec, Weights
from twin.design.formfind.solve import form_find, to_record
from twin.design.formfind.synthetic import Sphere, corrugated_strips
from twin.records.formfind import RESIDUAL_KEYS, FormFound


@pytest.fixture(scope="module")
def small():
    m = corrugated_strips(Sphere(4.0), n_strips=4, n_stations=4, b_range=(-0.1, 0.1), slack=(0.5, 1.2),
                          overlap=0.02, noise=0.003, seed=11)
    return m, form_find(m)


def test_formfound_json_shape_and_round_trip(small, tmp_path):
    m, r = small
    rec = to_record(r, scene="synthetic")
    d = json.loads(json.dumps(rec.to_dict()))
    assert set(RESIDUAL_KEYS) <= set(d["residuals"])
    assert len(d["pieces"]) == len(m.pieces)
    for p in d["pieces"]:
        assert {"piece_id", "cut_outline", "fold_lines", "faces_3d"} <= set(p)
        assert "schema" not in p
        assert all(len(xy) == 2 for xy in p["cut_outline"])
        assert all(len(seg) == 2 and len(seg[0]) == 2 for seg in p["fold_lines"])
        assert all(len(v) == 3 for f in p["faces_3d"] for v in f)
        assert len(p["fold_kinds"]) == len(p["fold_lines"])
    back = FormFound.from_dict(d)
    assert back.pieces[0].cut_outline == rec.pieces[0].cut_outline
    assert back.residuals["boundary_violations"] == 0
    path = rec.write_obj(tmp_path / "shell.obj")
    text = path.read_text()
    assert text.count("\nv ") == len(m.vertices)
    assert text.count("\nf ") == len(m.faces)
    import trimesh

    mesh = trimesh.load(path, force="mesh", process=False)
    assert len(mesh.vertices) == len(m.vertices)


def test_cut_outlines_inside_stock_and_folds_in_piece_frame(small):
    m, r = small
    rec = to_record(r)
    for p, ps in zip(rec.pieces, m.pieces):
        outline = Polygon(ps.outline)
        cut = Polygon(p.cut_outline)
        assert outline.buffer(1e-6).contains(cut), p.piece_id
        assert cut.area > 0.5 * Polygon(np.concatenate(p.faces_2d)).convex_hull.area
        for (a, b) in p.fold_lines:  # fold lines run inside the cut (piece frame)
            assert cut.buffer(1e-6).contains(Polygon([a, b, a]).buffer(1e-9))


def _one_piece(outline: np.ndarray, scale: float, angle: float, ratio: float) -> FormModel:
    """One two-face piece, its flat 3D twin lifted to z = 0, pattern centred on the outline."""
    poly = Polygon(outline)
    minx, miny, maxx, maxy = poly.bounds
    L, w = scale * (maxx - minx), 0.5 * scale * (maxy - miny)
    base = np.array([[0, 0], [ratio * L, 0], [L, 0], [L, w], [ratio * L, w], [0, w]]) - [L / 2, w / 2]
    c, s = np.cos(angle), np.sin(angle)
    uv = base @ np.array([[c, -s], [s, c]]).T + np.asarray(poly.centroid.coords[0])
    V = np.c_[uv, np.zeros(6)]
    faces = ((0, 1, 4, 5), (1, 2, 3, 4))
    return FormModel(vertices=V, faces=faces, face_piece=np.array([0, 0]),
                     pieces=[PieceSpec("H1", outline)], pattern=[uv[list(f)] for f in faces],
                     weights=Weights())


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(pts=st.lists(st.tuples(st.floats(0.0, 1.0), st.floats(0.0, 0.6)), min_size=5, max_size=12),
       scale=st.floats(0.3, 1.4), angle=st.floats(-np.pi, np.pi), ratio=st.floats(0.2, 0.8))
def test_cut_stays_inside_random_convex_outlines(pts, scale, angle, ratio):
    hull = MultiPoint(pts).convex_hull
    if hull.geom_type != "Polygon" or hull.area < 0.05:
        return
    outline = np.asarray(hull.exterior.coords)[:-1]
    m = _one_piece(outline, scale, angle, ratio)
    r = form_find(m, max_iter=1500)
    rec = to_record(r)
    cut = Polygon(rec.pieces[0].cut_outline)
    assert hull.buffer(1e-6).contains(cut)
    assert r.residuals["boundary_violations"] == 0
    assert r.residuals["max_isometry_mm"] < 0.5  # 3D follows the pattern, no stretching


def test_fold_kinds_are_the_bends_the_form_reached():
    """vault3's mesh graph makes every fold a mountain (its span sags away from the normal
    side); the settled form bends a few small ones the other way (the flanks' twist where
    the depth changes).  The record gives each fold the kind it is bent to, which is what
    fabrication must make: as many valleys as the residuals count violations, each of them
    bent the valley way in the form's own geometry."""
    from pathlib import Path

    from twin.design.cli import DesignInputs
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.formfind.goals import signed_fold_angle
    from twin.records.design import GroupingParams

    inp = DesignInputs(Path(__file__).resolve().parents[2] / "scenes" / "vault3.toml", seed=0)
    _, g = inp.layout(GroupingParams(seed=0, twist_fold=0.0))  # no twist folds: no valley in the graph
    assert {fe.kind for fe in g.fold_edges} == {"mountain"}
    ff, res = form_find_graph(g, inp.scene, mode="settled")
    kinds = [k for p in ff.pieces for k in p.fold_kinds]
    assert ff.residuals["mountain_valley_violations"] > 0
    assert kinds.count("valley") == ff.residuals["mountain_valley_violations"]
    b, P = res.built, res.P
    idx = np.array([[f.i, f.j, f.a, f.b] for f in b.folds])
    th = signed_fold_angle(P[idx[:, 0]], P[idx[:, 1]], P[idx[:, 2]], P[idx[:, 3]])
    assert int(np.sum(th < 0)) == kinds.count("valley")
