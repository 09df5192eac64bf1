"""Twist folds: a warped face of the placement gets a diagonal fold (GroupingParams.twist_fold)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from shapely.geometry import Polygon

from twin.design.cli import DesignInputs
from twin.design.formfind.bridge import form_find_graph
from twin.design.meshgraph import build_mesh_graph, fold_bends
from twin.records.design import GroupingParams, MeshGraph

ROOT = Path(__file__).resolve().parents[2]


def test_a_record_from_before_twist_folds_reads_as_without_them():
    """A schema-tagged GroupingParams without the field was written before twist folds
    existed, laid out without them: it reads as 0 (a hand-written partial file gets the default)."""
    old = {k: v for k, v in GroupingParams().to_dict().items() if k != "twist_fold"}
    assert GroupingParams.from_dict(old).twist_fold == 0.0
    assert GroupingParams.from_dict({"seed": 3}).twist_fold == GroupingParams.twist_fold
    assert GroupingParams.from_dict(GroupingParams(twist_fold=0.01).to_dict()).twist_fold == 0.01


def _warp(X):
    C = X - X.mean(axis=0)
    return float(np.abs(C @ np.linalg.svd(C)[2][-1]).max())


@pytest.fixture(scope="module")
def canopy():
    inp = DesignInputs(str(ROOT / "scenes" / "canopy.toml"), None, 0)
    layout, plain = inp.layout(GroupingParams(twist_fold=0.0))
    outlines = {pid: p.outline for pid, p in inp.by_id.items()}
    return inp, layout, plain, outlines


def test_on_by_default_and_each_warped_face_splits_in_two_planar_parts(canopy):
    inp, layout, plain, outlines = canopy
    tol = GroupingParams().twist_fold
    assert tol == 0.005
    g = build_mesh_graph(replace(layout, params=replace(layout.params, twist_fold=tol)), inp.scene, outlines)
    assert g == inp.layout(GroupingParams())[1]  # the default layout's graph
    V, V2 = np.asarray(plain.vertices_3d), np.asarray(plain.vertices_2d)
    assert g.vertices_3d == plain.vertices_3d and g.neighbour_edges == plain.neighbour_edges  # only faces split
    warped = [f for f in plain.faces if _warp(V[list(f)]) > tol]
    assert warped and len(g.faces) == len(plain.faces) + len(warped)
    new = set(g.faces) - set(plain.faces)
    assert len(new) == 2 * len(warped)
    for f in warped:  # its two parts tile it in the piece frame and share one diagonal
        parts = [p for p in new if set(p) <= set(f)]
        assert len(parts) == 2 and len(set(parts[0]) & set(parts[1])) == 2
        area = sum(Polygon(V2[list(p)]).area for p in parts)
        assert abs(area - Polygon(V2[list(f)]).area) <= 1e-12 + 1e-9 * area
        for p in parts:  # a triangle is flat; a part with a side vertex (placed on the curved target) flatter
            assert _warp(V[list(p)]) < (1e-12 if len(p) == 3 else _warp(V[list(f)]))
    extra = g.fold_edges[len(plain.fold_edges):]
    assert len(extra) == len(warped)
    for fe, b in zip(extra, fold_bends(g)[len(plain.fold_edges):]):  # kind and target from the placed bend
        assert fe.kind == ("mountain" if b >= 0 else "valley") and fe.target_angle == pytest.approx(abs(b))
        assert set(g.faces[fe.faces[0]]) & set(g.faces[fe.faces[1]]) == {fe.v0, fe.v1}
    for fe in g.fold_edges[: len(plain.fold_edges)]:  # the staggering folds still lie between their faces' parts
        assert {fe.v0, fe.v1} <= set(g.faces[fe.faces[0]]) & set(g.faces[fe.faces[1]])
    assert MeshGraph.from_dict(g.to_dict()) == g


def test_the_canopy_keeps_its_shell_with_twist_folds(canopy):
    """Without twist folds the canopy's form gives up a third of its shell to flatten faces the
    depth taper twists; with a diagonal fold in every warped face it keeps >= 90 % and lies
    nearer the target."""
    inp, layout, plain, outlines = canopy
    base, _ = form_find_graph(plain, inp.scene, mode="settled", max_iter=3000)
    g = build_mesh_graph(replace(layout, params=replace(layout.params, twist_fold=1e-9)), inp.scene, outlines)
    rec, _ = form_find_graph(g, inp.scene, mode="settled", max_iter=3000)
    assert base.converged and rec.converged
    assert base.residuals["shell_area_ratio"] < 0.75
    assert rec.residuals["shell_area_ratio"] > 0.9
    assert rec.residuals["mean_target_distance_mm"] < base.residuals["mean_target_distance_mm"]


def test_twist_folds_beside_a_branch_transitions_fans():
    """On a layout with fans (a branch transition), the fans' parts are left as they are and
    every fold, fan or twist, still lies between the two faces it names."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from test_design_branching import NO_LANES, _split_stock

    from twin.design.grouping import group
    from twin.design.scene import load_scene

    sc = load_scene(ROOT / "scenes" / "arch.toml")
    pieces = _split_stock()
    L = group(sc, pieces, None, NO_LANES)
    outlines = {p.id: p.outline for p in pieces}
    plain = build_mesh_graph(L, sc, outlines)
    g = build_mesh_graph(replace(L, params=replace(L.params, twist_fold=1e-9)), sc, outlines)
    assert len(g.faces) > len(plain.faces)
    fans = [f for f in plain.faces if len(f) == 3]
    assert fans and all(f in g.faces for f in fans)  # a fan's triangles are not split again
    for fe in g.fold_edges:
        assert {fe.v0, fe.v1} <= set(g.faces[fe.faces[0]]) & set(g.faces[fe.faces[1]])
    rec, _ = form_find_graph(g, sc, mode="settled", max_iter=3000)
    assert rec.converged
