"""Branch transitions: a corrugation whose branch count changes at a station (the paper's
branching, one corrugation into several of the same total width), from the grouping's
plans through the mesh graph's fan to form-finding."""

import sys
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from twin.design.analysis import analyse, branch_changes, split_part, transition_length
from twin.design.grouping import build_candidates, check_layout, group, rules_for
from twin.design.meshgraph import build_mesh_graph, fold_bends
from twin.design.scene import load_scene, span_surface
from twin.errors import DesignInfeasible
from twin.records.design import GroupingParams

ROOT = Path(__file__).resolve().parents[2]
sys.path.insert(0, str(Path(__file__).parent))
from test_design_grouping import _split_stock  # noqa: E402

#: no lanes: a flank is one strip, so only branching can take the narrow sheets; no twist folds,
#: so that every diagonal fold is a fan's (the default twist folds: their own test below)
NO_LANES = GroupingParams(corrugations=1, allow_partition=False, max_lanes=1, split_at=(0.25, 0.5, 0.75),
                          twist_fold=0.0)


def _third_stock():
    """The wide sheets of :func:`_split_stock` and third-width ones: a flank of three branches."""
    from test_design_grouping import rect

    return _split_stock()[:6] + [rect(f"N{i}", L, 0.145) for i, L in enumerate([0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6] * 3)]


@pytest.fixture(scope="module", params=["halves", "thirds"])
def arch_branch(request):
    """The one-corrugation arch without lanes on wide sheets and half- (1 -> 2 branches) or
    third-width ones (1 -> 3: the wide ridge runs on as a ridge, its flanks' fans have 3 folds)."""
    sc = load_scene(ROOT / "scenes" / "arch.toml")
    pieces = _split_stock() if request.param == "halves" else _third_stock()
    L = group(sc, pieces, None, NO_LANES)
    return sc, pieces, L, build_mesh_graph(L, sc, {p.id: p.outline for p in pieces})


def test_a_branch_split_fills_what_neither_lanes_nor_whole_length_branching_can(arch_branch):
    sc, pieces, L, _ = arch_branch
    with pytest.raises(DesignInfeasible, match="corrugation 0 cannot be filled"):
        group(sc, pieces, None, replace(NO_LANES, split_at=()))
    assert check_layout(L, rules_for(sc, NO_LANES, analyse(sc, NO_LANES).cantilever),
                        build_candidates(pieces, None, False)) == []
    (a_s, k2, m2), k1 = L.stats["splits"][0], L.stats["branching"][0]
    assert k2 != k1 and m2 == 1 and L.stats["lanes"][0] == 1
    before = [sp for sp in L.specs if split_part(sp) < 0]
    after = [sp for sp in L.specs if split_part(sp) > 0]
    assert len(before) == 2 * k1 and len(after) == 2 * k2
    # the depth jumps by the branch ratio at the station, on every strip
    d_b = {round(float(np.interp(sp.length, sp.stations, sp.depths)), 9) for sp in before}
    d_a = {round(float(np.interp(sp.start, sp.stations, sp.depths)), 9) for sp in after}
    assert len(d_b) == len(d_a) == 1
    assert d_b.pop() * k1 == pytest.approx(d_a.pop() * k2, rel=1e-6)
    # a ridge of the wide part runs on as a valley of the narrow one at an even branch
    # ratio (1 -> 2), as a ridge at an odd one (1 -> 3)
    wide, narrow = (before, after) if k1 < k2 else (after, before)
    assert branch_changes(L.specs) == {0: -1 if k1 < k2 else 1}
    ridges = {round(sp.seam_b[1], 9) for sp in wide if sp.seam_kinds[1] == "ridge"}
    kind = {round(sp.seam_b[1], 9): sp.seam_kinds[1] for sp in narrow}
    assert {kind[b] for b in ridges} == {"valley" if (max(k1, k2) // min(k1, k2)) % 2 == 0 else "ridge"}
    # the pieces meeting the transition on the wide part (and on any part before the
    # station): a long face, no fold line in it
    h = float(np.interp(a_s, analyse(sc, NO_LANES).a, analyse(sc, NO_LANES).depth))
    ramp = transition_length(h, min(k1, k2), max(k1, k2))
    assert ramp > 0.1
    for sp in wide + before:
        assert sp.transition_length == pytest.approx(ramp)
        row = L.strips[sp.index]
        p = row[-1] if split_part(sp) < 0 else row[0]
        station = sp.length if split_part(sp) < 0 else sp.start
        assert all(abs(t - station) >= ramp - 1e-9 for f in p.fold_stations for t in f)
        mesh_end = p.start + (NO_LANES.overlap if NO_LANES.overlap >= 0 else sc.tolerances.overlap) / 2
        if split_part(sp) < 0 and p.slot > 0:
            assert station - mesh_end >= ramp - 1e-9
    assert all(sp.transition_length == 0.0 for sp in narrow if split_part(sp) > 0)
    assert type(L).from_dict(L.to_dict()).specs == L.specs  # layout.json keeps it
    assert group(sc, pieces, None, NO_LANES).strips == L.strips  # deterministic


def test_the_wide_part_folds_into_a_fan_that_meets_the_narrow_cross_section(arch_branch):
    """The wide flank's end face is cut by diagonal folds from its far valley-side corner
    into planar parts: triangles between the end edge's vertices at the narrow part's seams,
    which sit at the narrow part's ridge and valley heights; the parts tile the face."""
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    sc, pieces, L, g = arch_branch
    V = np.asarray(g.vertices_3d)
    V2 = np.asarray(g.vertices_2d)
    for e in g.neighbour_edges:
        np.testing.assert_allclose(V[list(e.a)], V[list(e.b)], atol=1e-9)
    assert {g.vertex_piece[v] for e in g.neighbour_edges for v in (*e.a, *e.b)} == set(range(len(g.pieces)))
    (a_s, k2, _), k1 = L.stats["splits"][0], L.stats["branching"][0]
    bc = branch_changes(L.specs)
    is_wide = {sp.index: bc.get(sp.parent, 0) == split_part(sp) != 0 for sp in L.specs}
    wide = [sp for sp in L.specs if is_wide[sp.index]]
    n_t = sum(len(p.fold_lines) for p in L.placed())  # the staggering's fold lines come first
    fan = list(g.fold_edges[n_t:])
    # per wide piece, one diagonal to each of the narrow part's seams on its end edge but
    # the corner on the apex's side: 2 of 3 for 1 -> 2 branches
    per_flank = 2 * max(k1, k2) // (2 * min(k1, k2))
    assert len(fan) == len(wide) * per_flank
    for fe in fan:
        fa, fb = (set(g.faces[f]) for f in fe.faces)
        assert fa & fb == {fe.v0, fe.v1}  # consecutive parts share exactly the diagonal
        assert fe.target_angle > np.radians(1)  # (3 deg at 1 -> 3 where the wide ridge stays a ridge)
    th = fold_bends(g)
    for k, fe in enumerate(g.fold_edges):
        if k >= n_t:
            assert (th[k] > 0) == (fe.kind == "mountain")
    # the parts of each wide piece tile its faces: no overlap, nothing lost
    for sp in wide:
        row = L.strips[sp.index]
        p = row[-1] if split_part(sp) < 0 else row[0]
        pc = g.pieces.index(p.key)
        polys = [Polygon(V2[list(f)]) for fi, f in enumerate(g.faces) if g.face_piece[fi] == pc]
        assert all(q.is_valid and q.area > 0 for q in polys)
        assert sum(q.area for q in polys) == pytest.approx(unary_union(polys).area, rel=1e-9)
    # the cross-section at the station is the narrow part's: every seam vertex there sits at
    # the narrow strips' offset (ridge +h_n/2, valley -h_n/2 along the normal)
    ss = span_surface(sc)
    h_n = float(np.interp(a_s, analyse(sc, NO_LANES).a, analyse(sc, NO_LANES).depth)) / max(k1, k2)
    narrow = [sp for sp in L.specs if split_part(sp) != 0 and not is_wide[sp.index]]
    checked = 0
    for sp in narrow:
        for b, kind in zip(sp.seam_b, sp.seam_kinds):
            z = {"ridge": 0.5, "valley": -0.5, "edge": -0.5}[kind] * h_n
            q = np.asarray(ss.points(np.array([a_s]), np.array([b])))[0]
            n = np.asarray(ss.normals(np.array([a_s]), np.array([b])))[0]
            hit = np.linalg.norm(V - (q + z * n), axis=1) < 1e-9
            owners = {is_wide[L.placed()[g.vertex_piece[v]].strip] for v in np.flatnonzero(hit)}
            assert owners == {True, False}, (b, kind)  # on both the wide and the narrow pieces
            checked += 1
    assert checked == 2 * len(narrow)


@pytest.mark.parametrize("mode", ["fast", "settled"])
def test_a_branch_transition_form_finds(arch_branch, mode):
    from twin.design.formfind.bridge import form_find_graph

    sc, _, L, g = arch_branch
    ff, _ = form_find_graph(g, sc, mode=mode)
    r = ff.residuals
    assert ff.converged
    assert r["max_planarity_mm"] <= 0.5 and r["boundary_violations"] == 0 and r["tangled_faces"] == 0
    assert r["max_edge_mismatch_mm"] <= 1.0
    if mode == "settled":  # the fan folds keep the bends they were laid out with (the fast form
        # may leave a nearly flat one, 3 deg at 1 -> 3, bent the other way: -5 deg)
        assert r["mountain_valley_violations"] == 0
    fans = [p for p in ff.pieces if len(p.fold_lines) > len([q for q in L.placed() if q.key == p.key][0].fold_lines)]
    bc = branch_changes(L.specs)
    assert len(fans) == sum(bc.get(sp.parent, 0) == split_part(sp) != 0 for sp in L.specs)


@pytest.mark.parametrize("mode", ["fast", "settled"])
def test_a_branch_transition_with_the_default_twist_folds_form_finds(arch_branch, mode):
    """The same layout with twist folds (``GroupingParams``' default): the warped faces the
    fans leave fold along a diagonal too, and the shell still form-finds, every fold bent its
    assigned way once settled, with more of its shell kept."""
    from twin.design.formfind.bridge import form_find_graph

    sc, pieces, L, g0 = arch_branch
    g = build_mesh_graph(replace(L, params=replace(L.params, twist_fold=GroupingParams.twist_fold)), sc,
                         {p.id: p.outline for p in pieces})
    def key(fe):  # a fold without its faces' indices (a split face moves those after it)
        return fe.v0, fe.v1, fe.kind, fe.target_angle

    assert len(g.fold_edges) > len(g0.fold_edges)
    assert set(map(key, g0.fold_edges)) <= set(map(key, g.fold_edges))  # the staggering's and the fans' stay
    ff, _ = form_find_graph(g, sc, mode=mode)
    ff0, _ = form_find_graph(g0, sc, mode=mode)
    r = ff.residuals
    assert ff.converged
    assert r["max_planarity_mm"] <= 0.5 and r["boundary_violations"] == 0 and r["tangled_faces"] == 0
    # the fast stop does not wait for the joints (1.19 mm at 1 -> 3, fast); settled they meet
    assert r["max_edge_mismatch_mm"] <= (1.0 if mode == "settled" else 2.0)
    assert r["shell_area_ratio"] >= ff0.residuals["shell_area_ratio"] - 0.01
    if mode == "settled":
        assert r["mountain_valley_violations"] == 0


def test_the_reverse_transition_on_the_canopy_form_finds():
    """Two branches into one (the wide part after the station) on the canopy at 6
    corrugations without lanes: the mesh meets and the shell form-finds."""
    from twin.design.cli import DesignInputs
    from twin.design.formfind.bridge import form_find_graph

    inp = DesignInputs(ROOT / "scenes" / "canopy.toml", seed=0)
    L, g = inp.layout(GroupingParams(seed=0, corrugations=6, max_lanes=1))
    assert 1 in branch_changes(L.specs).values()  # a wide part after its split
    V = np.asarray(g.vertices_3d)
    for e in g.neighbour_edges:
        np.testing.assert_allclose(V[list(e.a)], V[list(e.b)], atol=1e-9)
    ff, _ = form_find_graph(g, inp.scene, mode="fast")
    r = ff.residuals
    assert ff.converged and r["max_planarity_mm"] <= 0.5 and r["boundary_violations"] == 0
    assert r["tangled_faces"] == 0 and r["max_edge_mismatch_mm"] <= 1.0
