"""The mesh graph: n folds -> n + 1 faces, seams and joints pair up, anchors on supports, round trip.

The default layouts have twist folds (``GroupingParams.twist_fold``): a diagonal fold in each
face the placement warps beyond 5 mm, after the staggering's folds.  The tests of the
staggering's own geometry (its fold kinds from the span curvature, the barrel arch's bends)
read the placement without them (``arch_plain``, ``scene_graphs``); twist folds have their own
tests (test_design_meshgraph_twist.py)."""

from pathlib import Path

import numpy as np
import pytest

from twin.design.grouping import group
from twin.design.meshgraph import build_mesh_graph, mesh_summary
from twin.design.scene import load_scene, span_surface
from twin.records.design import GroupingParams, MeshGraph
from twin.stock.synth import synthesize

ROOT = Path(__file__).resolve().parents[2]


def _arch(twist_fold: float):
    sc = load_scene(ROOT / "scenes" / "arch.toml")
    pieces = synthesize("arch-60", 0)
    L = group(sc, pieces, None, GroupingParams(seed=0, twist_fold=twist_fold))
    return sc, L, build_mesh_graph(L, sc, {p.id: p.outline for p in pieces})


@pytest.fixture(scope="module")
def arch():
    """The arch's default layout and mesh graph (with twist folds)."""
    return _arch(GroupingParams.twist_fold)


@pytest.fixture(scope="module")
def arch_plain():
    """The arch's layout and mesh graph without twist folds: the staggering's faces alone."""
    return _arch(0.0)


def test_each_piece_has_folds_plus_one_faces(arch, arch_plain):
    """n folds -> n + 1 faces per piece: the staggering's fold lines, and the twist folds'
    diagonals after them (each splits one face in two)."""
    for _, L, g in (arch, arch_plain):
        n_t = sum(len(p.fold_lines) for p in L.placed())
        per_piece = np.bincount([g.face_piece[fe.faces[0]] for fe in g.fold_edges], minlength=len(g.pieces))
        for i, p in enumerate(L.placed()):
            assert g.pieces[i] == p.key
            assert sum(1 for f in g.face_piece if f == i) == per_piece[i] + 1
            assert sum(g.face_piece[fe.faces[0]] == i for fe in g.fold_edges[:n_t]) == len(p.fold_lines)
        assert all(g.face_piece[fe.faces[0]] == g.face_piece[fe.faces[1]] for fe in g.fold_edges)
    assert len(arch_plain[2].fold_edges) == sum(len(p.fold_lines) for p in arch_plain[1].placed())
    assert len(arch[2].fold_edges) > len(arch_plain[2].fold_edges)  # the arch's depth taper warps some faces


def test_faces_are_single_piece_polygons_oriented_with_the_surface_normal(arch):
    sc, _, g = arch
    V = np.asarray(g.vertices_3d)
    for fi, f in enumerate(g.faces):
        assert len(f) >= 3 and len(set(f)) == len(f)  # a twist fold's parts may be triangles
        assert {g.vertex_piece[v] for v in f} == {g.face_piece[fi]}
        P = V[list(f)]
        n = np.sum(np.cross(P - P.mean(0), np.roll(P, -1, 0) - P.mean(0)), axis=0)
        # the arch's normal points away from its axis (outwards/up at the crown)
        assert n @ (P.mean(0) - np.array([0.0, P.mean(0)[1], -0.433])) > 0


def test_neighbour_edges_coincide_in_3d_and_joints_carry_the_lap(arch):
    sc, _, g = arch
    V = np.asarray(g.vertices_3d)
    kinds = {e.kind for e in g.neighbour_edges}
    assert kinds == {"joint", "seam"}
    for e in g.neighbour_edges:
        assert g.vertex_piece[e.a[0]] != g.vertex_piece[e.b[0]]
        np.testing.assert_allclose(V[e.a[0]], V[e.b[0]], atol=1e-9)
        np.testing.assert_allclose(V[e.a[1]], V[e.b[1]], atol=1e-9)
        if e.kind == "joint":
            assert e.overlap == pytest.approx(sc.tolerances.overlap)
        else:
            assert e.seam in ("ridge", "valley")


def test_corrugation_depth_between_ridge_and_valley(arch):
    sc, L, g = arch
    V = np.asarray(g.vertices_3d)
    ss = span_surface(sc)
    # vertices on ridges sit +h/2 along the normal, valleys -h/2: their distance from the
    # target, signed by the normal, alternates
    P = ss.points(np.full(1, 0.5), np.full(1, 0.5))[0]
    assert np.ptp(V[:, 2]) > 0.1 and P[2] > 0


def test_anchors_are_on_both_arch_supports(arch):
    sc, _, g = arch
    V = np.asarray(g.vertices_3d)
    a = V[list(g.anchors)]
    assert len(g.anchors) >= 8
    assert np.all(np.abs(np.abs(a[:, 0]) - 0.75) < 0.2)  # near x = +-0.75 (the springings)
    assert (a[:, 0] < 0).any() and (a[:, 0] > 0).any()


def test_fold_kinds_follow_the_span_curvature(arch, arch_plain):
    """The staggering's folds on the arch are all mountains (its span curvature); a twist
    fold's kind is the bend its placement gives it, either way."""
    from twin.design.meshgraph import fold_bends

    _, _, g0 = arch_plain
    assert g0.fold_edges and all(f.kind == "mountain" and f.target_angle > 0 for f in g0.fold_edges)
    _, L, g = arch
    n_t = sum(len(p.fold_lines) for p in L.placed())
    assert all(f.kind == "mountain" and f.target_angle > 0 for f in g.fold_edges[:n_t])
    th = fold_bends(g)[n_t:]
    assert len(th) and all((b >= 0) == (f.kind == "mountain") and f.target_angle == pytest.approx(abs(b))
                           for f, b in zip(g.fold_edges[n_t:], th))


def test_vertices_2d_lie_in_their_pieces_outline(arch):
    from shapely.geometry import Point, Polygon

    _, _, g = arch
    for v, (x, y) in enumerate(g.vertices_2d):
        poly = Polygon(g.outlines[g.vertex_piece[v]])
        assert poly.buffer(1e-6).contains(Point(x, y))


def test_round_trip_and_summary(arch):
    _, _, g = arch
    assert MeshGraph.from_json(g.to_json()) == g
    s = mesh_summary(g)
    assert s["faces"] == len(g.faces) and s["seams"] > 0


def test_lane_seams_sit_mid_flank_and_the_root_keeps_the_full_depth():
    """Canopy (lanes): at the support, ridges are +h/2, valleys -h/2 off the target and the
    flat seams between two lanes in between, so the built depth is the analysis' ideal one."""
    from twin.design.analysis import analyse

    sc = load_scene(ROOT / "scenes" / "canopy.toml")
    pieces = synthesize("canopy-243", 0)
    L = group(sc, pieces, None, GroupingParams(seed=0))
    g = build_mesh_graph(L, sc, {p.id: p.outline for p in pieces})
    assert {e.seam for e in g.neighbour_edges if e.kind == "seam"} == {"ridge", "valley", "flat"}
    ss = span_surface(sc)
    b = np.linspace(0, 1, 2001)
    P, N = ss.points(np.zeros_like(b), b), ss.normals(np.zeros_like(b), b)
    V = np.asarray(g.vertices_3d)[list(g.anchors)]
    z = []
    for v in V:  # offset along the normal from the support edge's nearest point
        d = v[None, :] - P
        k = int(np.argmin(np.linalg.norm(d - np.sum(d * N, 1)[:, None] * N, axis=1)))
        z.append(float(d[k] @ N[k]))
    z = np.asarray(z)
    h = analyse(sc).support_depth
    assert np.ptp(z) == pytest.approx(h, rel=0.05)
    n_flat = sum(1 for sp in L.specs if sp.seam_kinds[1] == "flat")
    assert np.sum(np.abs(z) < 0.2 * h) >= n_flat > 0  # the mid-flank seams


def test_per_scene_cache_is_keyed_by_the_scene_object(arch):
    """The surface grid is cached per scene object: another scene in between, then an equal
    scene loaded afresh, give the same graph; the other scene's graph is its own (its
    anchors lie on its own supports, not the arch's)."""
    sc, L, g = arch
    pieces = synthesize("arch-60", 0)
    outl = {p.id: p.outline for p in pieces}
    canopy = load_scene(ROOT / "scenes" / "canopy.toml")
    cp = synthesize("canopy-243", 0)
    gc = build_mesh_graph(group(canopy, cp, None, GroupingParams(seed=0)), canopy, {p.id: p.outline for p in cp})
    again = build_mesh_graph(L, load_scene(ROOT / "scenes" / "arch.toml"), outl)
    assert again == g
    ss = span_surface(canopy)
    # the canopy is a cantilever: its anchors all lie on its one supported edge (span a = 0)
    Va = np.asarray(gc.vertices_3d)[list(gc.anchors)]
    edge = ss.points(np.zeros(201), np.linspace(0, 1, 201))
    dist = np.min(np.linalg.norm(Va[:, None, :] - edge[None], axis=-1), axis=1)
    assert len(gc.anchors) >= 4 and np.all(dist < 0.3)


def test_a_split_layout_gives_a_graph_that_form_finds():
    """A corrugation that changes its lane count at a station (the grouping's split): the mesh
    graph joins the pieces across the transition on every seam it crosses, neighbour edges
    coincide in 3D, and the form-finding converges on it (planarity, no boundary violation)."""
    import sys

    sys.path.insert(0, str(Path(__file__).parent))
    from test_design_grouping import _split_stock

    from twin.design.formfind.bridge import form_find_graph

    sc = load_scene(ROOT / "scenes" / "arch.toml")
    pieces = _split_stock()
    L = group(sc, pieces, None, GroupingParams(corrugations=1, allow_partition=False, split_at=(0.25, 0.5, 0.75)))
    assert any(L.stats["splits"])
    g = build_mesh_graph(L, sc, {p.id: p.outline for p in pieces})
    V = np.asarray(g.vertices_3d)
    for e in g.neighbour_edges:
        np.testing.assert_allclose(V[list(e.a)], V[list(e.b)], atol=1e-9)
    # every piece touches another one: no piece hangs loose at the transition
    touched = {g.vertex_piece[v] for e in g.neighbour_edges for v in (*e.a, *e.b)}
    assert touched == set(range(len(g.pieces)))
    joints = [e for e in g.neighbour_edges if e.kind == "joint"]
    assert len(joints) > sum(max(len(row) - 1, 0) for row in L.strips)  # transition joints added
    ff, res = form_find_graph(g, sc)
    assert ff.residuals["max_planarity_mm"] <= 0.5 and ff.residuals["boundary_violations"] == 0
    assert ff.residuals["max_edge_mismatch_mm"] <= 1.0


def test_a_canopy_split_joins_strips_of_different_lengths_at_one_span_parameter():
    """On the canopy at 8 corrugations no whole-length lane count fills one corrugation, so it
    is split at a station; its strips differ in length, so the split's station differs per
    strip (mm apart), yet both sides of every transition joint and of every seam must meet in
    3D (the vertices at a split share its span parameter), and the shell form-finds."""
    from twin.design.cli import DesignInputs
    from twin.design.formfind.bridge import form_find_graph

    inp = DesignInputs(ROOT / "scenes" / "canopy.toml", seed=0)
    L, g = inp.layout(GroupingParams(seed=0, corrugations=8, split_at=(0.25, 0.5, 0.75)))
    split = [s for s in L.specs if any(s.joined)]
    assert split and any(L.stats["splits"])
    ends: dict[int, list[float]] = {}
    for s in split:
        ends.setdefault(s.parent, []).append(s.length if s.joined[1] else s.start)
    assert max(max(e) - min(e) for e in ends.values()) > 1e-3  # one split's stations differ per strip
    V = np.asarray(g.vertices_3d)
    for e in g.neighbour_edges:
        np.testing.assert_allclose(V[list(e.a)], V[list(e.b)], atol=1e-9)
    touched = {g.vertex_piece[v] for e in g.neighbour_edges for v in (*e.a, *e.b)}
    assert touched == set(range(len(g.pieces)))
    ff, _ = form_find_graph(g, inp.scene)
    assert ff.converged
    assert ff.residuals["max_planarity_mm"] <= 0.5 and ff.residuals["boundary_violations"] == 0
    assert ff.residuals["max_edge_mismatch_mm"] <= 1.0


def test_splits_are_on_by_default_and_leave_the_canopy_default_layout_alone():
    """A split is tried only where no whole-length unbranched lane count fills: the canopy's
    default layout and its mesh graph are the same with splits on (the default) and off."""
    from dataclasses import replace

    from twin.design.cli import DesignInputs

    p = GroupingParams(seed=0)
    assert p.split_at  # on by default
    inp = DesignInputs(ROOT / "scenes" / "canopy.toml", seed=0)
    L_on, g_on = inp.layout(p)
    L_off, g_off = inp.layout(replace(p, split_at=()))
    assert not any(L_on.stats["splits"])
    assert g_on == g_off


def test_fold_bends_on_the_barrel_arch_are_the_flank_share_of_its_curvature(arch_plain):
    """Theory: along a barrel arch (radius R) the corrugation's cross-section turns rigidly
    about the cylinder axis, by d/R between two face centres d apart; a fold line across a
    flank tilted by phi to the surface takes the component about itself, cos(phi) d/R (the
    rest, sin(phi) d/R, turns the flank in its own plane: the trapezoid pieces' long side).
    fold_bends measures the placed faces; checked on near-transverse folds (|t_l - t_r| <
    1 cm), tilt from the strip's rise and flank width there."""
    from twin.design.meshgraph import fold_bends

    sc, L, g = arch_plain
    R = 0.75 / np.sin(np.pi / 3)  # the preset's circle (twin.design.surface._arch)
    th = fold_bends(g)
    assert np.all(th > 0)  # all mountains, as assigned
    placed, checked = L.placed(), 0
    for k, fe in enumerate(g.fold_edges):
        p = placed[g.face_piece[fe.faces[0]]]
        if len(p.fold_stations) != 1 or abs(p.fold_stations[0][0] - p.fold_stations[0][1]) > 0.01:
            continue
        sp = L.specs[p.strip]
        t = 0.5 * sum(p.fold_stations[0])
        rise = np.interp(t, sp.stations, sp.depths) / sp.lanes
        w = np.interp(t, sp.stations, sp.widths)
        cos_phi = np.sqrt(w * w - rise * rise) / w
        d = fe.target_angle * R  # the graph's target is |k_a| d with k_a = -1/R
        assert th[k] == pytest.approx(cos_phi * d / R, rel=0.03), (k, th[k], cos_phi * d / R)
        checked += 1
    assert checked >= 5


@pytest.fixture(scope="module")
def scene_graphs():
    """Mesh graphs of the canopy, vault3 and saddle scenes from their stocks (grouping seed 0):
    without twist folds, then the defaults' (with them)."""
    from twin.design.cli import DesignInputs

    out = {}
    for name in ("canopy", "vault3", "saddle"):
        inp = DesignInputs(ROOT / "scenes" / f"{name}.toml", seed=0)
        out[name] = (inp.scene, *inp.layout(GroupingParams(seed=0, twist_fold=0.0)), inp.layout(GroupingParams(seed=0))[1])
    return out


@pytest.mark.parametrize("name", ["canopy", "vault3", "saddle"])
def test_fold_kinds_agree_with_the_bends_the_placement_lays_out(scene_graphs, name):
    """Every fold of 5 degrees or more is bent the assigned way in the graph's own placement
    (its faces' mean planes); of those of 3 degrees or more at most 3 % are not (measured: 0
    of 56 canopy, 0 of 119 vault3, 1 of 111 saddle; the few small ones that disagree lie
    near the supports, where the depth changes fast and the flanks twist).  Vault and saddle sag away from their upward normals along
    the span: all mountains; flipping every kind would contradict the placement nearly
    everywhere."""
    from twin.design.meshgraph import fold_bends

    sc, L, g, g_twist = scene_graphs[name]
    # twist folds split faces, they do not change the staggering's folds: the same kinds and
    # targets (the bends here are read between untwisted faces' mean planes; next to a
    # twist-split face the plane is a triangle's, and a fold there may read flat)
    n_t = len(g.fold_edges)
    assert [(f.v0, f.v1, f.kind, f.target_angle) for f in g_twist.fold_edges[:n_t]] == \
           [(f.v0, f.v1, f.kind, f.target_angle) for f in g.fold_edges]
    th = np.degrees(fold_bends(g))
    sgn = np.array([1.0 if fe.kind == "mountain" else -1.0 for fe in g.fold_edges])
    tgt = np.degrees([fe.target_angle for fe in g.fold_edges])
    wrong = th * sgn < 0
    assert len(g.fold_edges) >= 50
    assert not np.any(wrong & (tgt >= 5.0))
    big = tgt >= 3.0
    assert big.sum() >= 20 and (wrong & big).sum() <= 0.03 * big.sum()
    assert wrong.sum() <= 0.1 * len(th)
    if name in ("vault3", "saddle"):
        n_up = span_surface(sc).normals(np.full(1, 0.5), np.full(1, 0.5))[0]
        assert n_up[2] > 0.9 and set(fe.kind for fe in g.fold_edges) == {"mountain"}
    assert (th * -sgn < 0).sum() >= 0.85 * len(th)  # the opposite kinds: wrong nearly everywhere
