"""The form-finding model: a folded-piece mesh, its flat patterns, and the goals built from it.

A :class:`FormModel` describes a corrugated shell as the solver sees it:

- a 3D mesh (``vertices`` (n, 3) m, ``faces`` as vertex-index tuples, counter-clockwise
  seen from the side the target surface's normal points to), every face belonging to one
  piece (``face_piece``); faces of one piece share their fold lines, faces of neighbouring
  pieces share their joint edges (a conforming mesh: staggering puts every neighbour's
  corner on a fold line, so there are no hanging vertices);
- per piece its original stock outline and an initial flat pattern (2D coordinates, piece
  frame, of every face vertex): the cut-and-fold pattern the sheet is made from.

:func:`build` turns it into solver points and goal groups.  Points ``P`` (shape (N, 3), m)
hold first the ``n`` 3D vertices, then one *pattern point* per (piece, vertex) pair at
``z = 0`` in the piece's frame.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

from twin.design.formfind import goals as G
from twin.errors import FormFindingError
from twin.stock.geometry import face_groups

__all__ = ["Weights", "PieceSpec", "FormModel", "Built", "build"]


@dataclass
class Weights:
    """Goal strengths (dimensionless: every goal's energy is weight × m²).

    Sheet metal does not stretch, so isometry, planarity and the neighbours' edge match
    dominate; the target surface, fold angles and fairness goals are soft wishes (the
    stock decides what can be built, the target what is wished for); ``inside`` is the
    hard 2D limit (stock outline), strengthened by :func:`form_find` where it is violated.
    Measured on the canopy: with isometry/planarity at 1 the equilibrium keeps 1.5 mm of
    non-planarity and 8 mm of sheet stretch; at 10 both fall below the tolerance, at 15 the
    equilibrium sits clearly below it (canopy settled 0.29 → 0.23 mm).  Chosen over the four
    scene families (canopy, arch, vault3, saddle; fast and settled stop): isometry and
    planarity 15, pull 0.05, fold angle 0.1 converge in all eight; 10/10 (with fold 0.05 or
    0.1) fails saddle settled, 20/20 converges too but leaves the canopy's fast form rougher
    (125 / 17 mm max / mean off target against 52 / 15), and a stronger pull (0.1-0.15, fold
    0.1-0.3: forms nearer the target on canopy and arch) failed vault3 (pieces pulled out of
    their outlines) before vault3 and saddle had their depth floor and every goal's gradient
    was its energy's.  Now all eight converge with pull 0.1-0.3 (fold 0.2-0.3), nearer the
    target (canopy settled 6.2 → 3.1 mm mean at pull 0.15, fold 0.3); not yet the default:
    the generative loop's feasibility and timing were not re-measured with it (BENCHMARKS.md
    "Form-finding").
    """

    isometry: float = 15.0
    planarity: float = 15.0
    fold_angle: float = 0.1
    mountain_valley: float = 1.0
    pull: float = 0.05
    smooth: float = 0.01
    inside: float = 10.0
    usage: float = 0.002
    slide: float = 10.0
    edge_match: float = 10.0
    line_ratio: float = 0.1


@dataclass
class PieceSpec:
    """One piece of stock in the model.

    Attributes:
        piece_id: stock id (or placement key).
        outline: original stock outline, piece frame, (k, 2) m.
        margin: safety inset of the solver's 2D projections (m): the solver keeps pattern
            points and flap corners this far inside, so its soft equilibrium lands inside.
    """

    piece_id: str
    outline: np.ndarray
    margin: float = 2e-4


@dataclass
class FormModel:
    """Input of form-finding (see the module docstring).

    Attributes:
        vertices: (n, 3) initial 3D positions (m).
        faces: tuple of vertex-index tuples, CCW "up".
        face_piece: (F,) piece index of each face.
        pieces: the pieces.
        pattern: per face, (k, 2) initial 2D coordinates (piece frame, m) of its vertices;
            a vertex shared by two faces of one piece has one pattern point (mean taken).
        anchors: 3D vertex indices held exactly (supports).
        closest_point: target surface query ``(n, 3) -> (points, normals)`` or ``None``.
        offsets: (n,) signed offset along the surface normal of each vertex's target (m):
            ``+h/2`` ridges, ``-h/2`` valleys, 0 on the mid-surface.
        fold_angles: ``{(i, j): angle}`` target bend angle (rad, + mountain) of the fold at
            3D edge ``(i, j)`` (either order); folds without a target keep their sign.
        fold_signs: ``{(i, j): ±1}`` mountain/valley assignment where no angle is set.
        polylines: chains of 3D vertex indices that should run smoothly (180° at each
            inner point): ridge and valley lines of the corrugation.
        flap_side: ``{(i, j): piece index}`` which piece carries the overlap flap of the joint at
            3D edge ``(i, j)``; default: the lower piece index (a one-sided lap); ``-1``:
            both pieces (a lap whose length is shared, each side carrying ``width``).
        overlap: default width of a joint's overlap flap (m); ``joint_overlap``:
            ``{(i, j): width}`` per joint edge.  0: no flap.
        slides: ``{vertex: direction (3,)}`` supported vertices that may slide along the
            support line through their initial position (held exactly: ``anchors``).
        weights: goal strengths.
    """

    vertices: np.ndarray
    faces: tuple[tuple[int, ...], ...]
    face_piece: np.ndarray
    pieces: list[PieceSpec]
    pattern: list[np.ndarray]
    anchors: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    closest_point: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] | None = None
    offsets: np.ndarray | None = None
    fold_angles: dict = field(default_factory=dict)
    fold_signs: dict = field(default_factory=dict)
    polylines: list = field(default_factory=list)
    flap_side: dict = field(default_factory=dict)
    overlap: float = 0.0
    joint_overlap: dict = field(default_factory=dict)
    slides: dict = field(default_factory=dict)
    weights: Weights = field(default_factory=Weights)


@dataclass
class Fold:
    """A fold line: 3D hinge ``(i, j)`` (CCW in face ``fa``), wings ``a``/``b``, piece, pattern ends."""

    i: int
    j: int
    a: int
    b: int
    fa: int
    fb: int
    piece: int
    target: float | None
    sign: float


@dataclass
class Joint:
    """A joint edge between two pieces: 3D edge, the two pieces, pattern edges, flap owner."""

    i: int
    j: int
    piece_a: int
    piece_b: int
    pat_a: tuple[int, int]
    pat_b: tuple[int, int]
    flap_piece: int
    width: float = 0.0
    side: float = 1.0
    side_b: float = 1.0


@dataclass
class Built:
    """A model made ready for a solver.

    Attributes:
        P0: (N, 3) initial points; ``n3`` 3D vertices first.
        groups: goal groups; ``fixed``: held point indices.
        face_pat: per face the pattern point indices (same order as its vertices).
        piece_points: per piece its pattern point indices; ``point_vertex``: 3D vertex of
            each pattern point (index ``P`` row - n3).
        boundary: per piece the pattern point cycle of its outer boundary (CCW).
        folds, joints: fold lines and joint edges.
        check_regions: per piece its stock outline; ``regions``: the solver's (outline
            eroded by the piece's margin).
        flap_edges: per piece its overlap flaps ``(pattern a, pattern b, width, side)``.
    """

    model: FormModel
    P0: np.ndarray
    n3: int
    groups: list
    fixed: np.ndarray
    face_pat: list
    piece_points: list
    point_vertex: np.ndarray
    boundary: list
    folds: list
    joints: list
    regions: G.Regions
    check_regions: G.Regions
    region_polys: list
    check_polys: list
    flap_edges: list


def _fresh_query(cp):
    """A warm-starting closest-point query without history: each build (each solve) gets its
    own, so the result of a solve never depends on an earlier solve of the same model."""
    if hasattr(cp, "fresh"):  # the projector itself
        return cp.fresh()
    owner = getattr(cp, "__self__", None)  # or one of its bound methods
    if owner is not None and hasattr(owner, "fresh"):
        return getattr(owner.fresh(), cp.__name__)
    return cp


def _edge_key(i: int, j: int) -> tuple[int, int]:
    return (i, j) if i < j else (j, i)


_ERODED: dict = {}


def _eroded(outline: np.ndarray, d: float, piece_id: str) -> np.ndarray:
    """``outline`` (k, 2) eroded by ``d`` (m), as a vertex array; remembered per outline (the
    generative loop builds hundreds of models from one stock)."""
    key = (np.asarray(outline, dtype=float).tobytes(), float(d))
    hit = _ERODED.get(key)
    if hit is None:
        if len(_ERODED) > 4096:
            _ERODED.clear()
        hit = _ERODED[key] = _eroded_now(outline, d, piece_id)
        hit.flags.writeable = False
    return hit


def _eroded_now(outline: np.ndarray, d: float, piece_id: str) -> np.ndarray:
    from shapely.geometry import Polygon

    poly = Polygon(outline)
    if not poly.is_valid:
        poly = poly.buffer(0)
    er = poly.buffer(-d, quad_segs=32) if d > 0 else poly
    if er.is_empty:
        raise FormFindingError(
            f"piece {piece_id}: outline is narrower than twice the safety margin ({d * 1e3:.2f} mm)")
    if er.geom_type == "MultiPolygon":
        er = max(er.geoms, key=lambda g: g.area)
    if d > 0:  # drop the arc vertices erosion puts at reflex corners (stays >= d/2 inside)
        er = er.simplify(0.5 * d, preserve_topology=True)
    xy = np.asarray(er.exterior.coords)[:-1]
    return xy


def _boundary_cycle(faces_pat: list[tuple[int, ...]]) -> list[int]:
    """Outer boundary cycle of a set of CCW faces (pattern indices), CCW."""
    count: dict[tuple[int, int], int] = {}
    for f in faces_pat:
        for a, b in zip(f, f[1:] + f[:1]):
            count[_edge_key(a, b)] = count.get(_edge_key(a, b), 0) + 1
    nxt: dict[int, int] = {}
    for f in faces_pat:
        for a, b in zip(f, f[1:] + f[:1]):
            if count[_edge_key(a, b)] == 1:
                nxt[a] = b
    if not nxt:
        return []
    start = min(nxt)
    cyc = [start]
    while True:
        n = nxt.get(cyc[-1])
        if n is None or n == start or len(cyc) > len(nxt):
            break
        cyc.append(n)
    return cyc


def _fold_sign(X: np.ndarray, f: Fold) -> float:
    return float(np.sign(G.signed_fold_angle(X[[f.i]], X[[f.j]], X[[f.a]], X[[f.b]])[0]))


def build(model: FormModel) -> Built:
    """Make solver points and goals from ``model``; checks its consistency."""
    X = np.asarray(model.vertices, dtype=float)
    n3 = len(X)
    faces = [tuple(int(v) for v in f) for f in model.faces]
    fp = np.asarray(model.face_piece, dtype=np.int64)
    if len(fp) != len(faces) or len(model.pattern) != len(faces):
        raise FormFindingError(
            f"model: {len(faces)} faces but {len(fp)} piece indices and {len(model.pattern)} face patterns")
    npc = len(model.pieces)
    for fi, f in enumerate(faces):
        if len(f) < 3 or len(set(f)) != len(f) or min(f) < 0 or max(f) >= n3:
            raise FormFindingError(f"face {fi}: invalid vertex indices {f} (need >= 3 distinct in 0..{n3 - 1})")
        if not 0 <= fp[fi] < npc:
            raise FormFindingError(f"face {fi}: piece index {fp[fi]} not in 0..{npc - 1}")
        if np.shape(model.pattern[fi]) != (len(f), 2):
            raise FormFindingError(f"face {fi}: pattern shape {np.shape(model.pattern[fi])}, expected ({len(f)}, 2)")
    W = model.weights
    # ---- pattern points: one per (piece, vertex), numbered in the order the faces first
    # name them; face corners flattened (corner c: face ff[c], vertex fv[c], next vertex fn[c])
    flen = np.array([len(f) for f in faces], dtype=np.int64)
    fv = np.array([v for f in faces for v in f], dtype=np.int64)
    ff = np.repeat(np.arange(len(faces), dtype=np.int64), flen)
    fstart = np.cumsum(flen) - flen
    corner = np.arange(len(fv)) - fstart[ff]
    fn = fv[fstart[ff] + (corner + 1) % flen[ff]]
    _, first, inv = np.unique(fp[ff] * n3 + fv, return_index=True, return_inverse=True)
    order = np.argsort(first)
    rank = np.empty_like(order)
    rank[order] = np.arange(len(order))
    pt = rank[inv]  # pattern point of each face corner
    npt = len(order)
    pv = fv[first[order]]  # 3D vertex of each pattern point
    pat_piece = fp[ff[first[order]]]
    if npt:  # mean of each pattern point's face copies (summed in face order)
        uvs = np.concatenate([np.asarray(p, dtype=float) for p in model.pattern])
        cnt = np.bincount(pt, minlength=npt).astype(float)
        U = np.stack([np.bincount(pt, uvs[:, 0], npt), np.bincount(pt, uvs[:, 1], npt)], axis=1) / cnt[:, None]
    else:
        U = np.zeros((0, 2))
    P0 = np.zeros((n3 + len(U), 3))
    P0[:n3] = X
    P0[n3:, :2] = U
    rows = (n3 + pt).tolist()
    face_pat = [tuple(rows[s:s + k]) for s, k in zip(fstart.tolist(), flen.tolist())]
    by_piece = np.argsort(pat_piece, kind="stable")
    ends = np.cumsum(np.bincount(pat_piece, minlength=npc))[:-1]
    piece_points = [(n3 + ks).tolist() for ks in np.split(by_piece, ends)]
    for pc, pts in enumerate(piece_points):
        if not pts:
            raise FormFindingError(f"piece {model.pieces[pc].piece_id}: has no faces in the mesh")
    key_pt = dict(zip(zip(pat_piece.tolist(), pv.tolist()), range(npt)))
    # ---- edges → folds (same piece) and joints (two pieces), in the order the faces first
    # name them; an edge's first corner gives its direction (i, j) and face a
    lo, hi = np.minimum(fv, fn), np.maximum(fv, fn)
    _, efirst, einv, ecount = np.unique(lo * n3 + hi, return_index=True, return_inverse=True, return_counts=True)
    if ecount.size and ecount.max() > 2:
        c = int(efirst[ecount > 2].min())
        raise FormFindingError(f"edge {(int(lo[c]), int(hi[c]))}: shared by {int(ecount[einv[c]])} faces "
                               "(a sheet edge joins at most two)")
    # the second corner of each shared edge: the later of its two corners
    second = np.zeros(len(efirst), dtype=np.int64)
    np.maximum.at(second, einv, np.arange(len(fv)))
    shared = np.flatnonzero(ecount == 2)
    shared = shared[np.argsort(efirst[shared])]
    fold_targets = {_edge_key(*k): float(v) for k, v in model.fold_angles.items()}
    fold_signs = {_edge_key(*k): float(v) for k, v in model.fold_signs.items()}
    flap_side = {_edge_key(*k): int(v) for k, v in model.flap_side.items()}
    joint_overlap = {_edge_key(*k): float(v) for k, v in model.joint_overlap.items()}
    folds: list[Fold] = []
    joints: list[Joint] = []
    area2_of: dict[int, float] = {}  # twice the signed pattern area per face
    fpl = fp.tolist()
    sa, si, sj, sb = ff[efirst[shared]], fv[efirst[shared]], fn[efirst[shared]], ff[second[shared]]
    fold = fp[sa] == fp[sb]
    corners = np.full((len(faces), int(flen.max(initial=0))), -1, dtype=np.int64)
    corners[ff, corner] = fv
    wings = iter(zip(_wings(X, faces, corners, sa[fold], si[fold], sj[fold]).tolist(),
                     _wings(X, faces, corners, sb[fold], si[fold], sj[fold]).tolist()))
    for fa, i, j, fb in zip(sa.tolist(), si.tolist(), sj.tolist(), sb.tolist()):
        e = _edge_key(i, j)
        if fpl[fa] == fpl[fb]:
            wa, wb = next(wings)
            fo = Fold(i=i, j=j, a=wa, b=wb, fa=fa, fb=fb, piece=fpl[fa],
                      target=fold_targets.get(e), sign=0.0)
            if fo.target is not None:
                fo.sign = float(np.sign(fo.target))
            elif e in fold_signs:
                fo.sign = fold_signs[e]
            else:
                fo.sign = _fold_sign(X, fo)
            folds.append(fo)
        else:
            pa, pb = fpl[fa], fpl[fb]
            ka = (n3 + key_pt[(pa, i)], n3 + key_pt[(pa, j)])
            kb = (n3 + key_pt[(pb, i)], n3 + key_pt[(pb, j)])
            owner = flap_side.get(e, min(pa, pb))
            width = float(joint_overlap.get(e, model.overlap))

            def side_of(face: int) -> float:
                # the flap lies outside the face: right of its edge if the pattern face is CCW
                if face not in area2_of:
                    pat = np.asarray(model.pattern[face], dtype=float)
                    x, y = pat[:, 0], pat[:, 1]
                    area2_of[face] = float(x[:-1] @ y[1:] + x[-1] * y[0] - x[1:] @ y[:-1] - x[0] * y[-1])
                return -1.0 if area2_of[face] > 0 else 1.0

            joints.append(Joint(i=i, j=j, piece_a=pa, piece_b=pb, pat_a=ka, pat_b=kb,
                                flap_piece=owner, width=width, side=side_of(fa), side_b=side_of(fb)))
    # ---- regions
    region_polys, check_polys = [], []
    for pc, ps in enumerate(model.pieces):
        outline = np.asarray(ps.outline, dtype=float)
        check_polys.append(outline)
        region_polys.append(_eroded(outline, ps.margin, ps.piece_id))
    regions = G.Regions(region_polys)
    check_regions = G.Regions(check_polys)
    flap_edges = [[] for _ in range(npc)]
    for jn in joints:
        if jn.width > 0:
            # pattern edges oriented as in their own face (a→b along face a, b→a along
            # face b) so that the side applies; flap_piece -1: both carry a flap
            if jn.flap_piece in (jn.piece_a, -1):
                flap_edges[jn.piece_a].append((jn.pat_a[0], jn.pat_a[1], jn.width, jn.side))
            if jn.flap_piece in (jn.piece_b, -1):
                flap_edges[jn.piece_b].append((jn.pat_b[1], jn.pat_b[0], jn.width, jn.side_b))
    # ---- goal groups
    groups: list[G.GoalGroup] = []
    for fis, idx3 in sorted(face_groups(faces, min_k=1), key=lambda g: g[1].shape[1]):
        k = idx3.shape[1]
        idxp = np.array([face_pat[fi] for fi in fis])
        if W.isometry > 0:
            groups.append(G.Isometry(idx=np.hstack([idx3, idxp]), weight=W.isometry, name="isometry"))
        if W.planarity > 0 and k > 3:
            groups.append(G.Planarity(idx=idx3, weight=W.planarity, name="planarity"))
    if folds:
        fidx = np.array([[f.i, f.j, f.a, f.b] for f in folds])
        tgt = [m for m, f in enumerate(folds) if f.target is not None]
        if tgt and W.fold_angle > 0:
            groups.append(G.FoldAngle(idx=fidx[tgt], weight=W.fold_angle,
                                      angle=np.array([folds[m].target for m in tgt]), name="fold_angle"))
        sgn = [m for m, f in enumerate(folds) if f.sign != 0]
        if sgn and W.mountain_valley > 0:
            groups.append(G.MountainValley(idx=fidx[sgn], weight=W.mountain_valley,
                                           sign=np.array([folds[m].sign for m in sgn]), name="mountain_valley"))
    if model.closest_point is not None and W.pull > 0:
        off = np.zeros(n3) if model.offsets is None else np.asarray(model.offsets, dtype=float)
        groups.append(G.PullToSurface(idx=np.arange(n3)[:, None], weight=W.pull,
                                      closest_point=_fresh_query(model.closest_point), offset=off, name="pull"))
    if model.slides and W.slide > 0:
        sv = np.array(sorted(model.slides), dtype=np.int64)
        groups.append(G.OnLine(idx=sv[:, None], weight=W.slide, origin=X[sv],
                               direction=np.array([model.slides[v] for v in sv.tolist()], dtype=float),
                               name="slide"))
    trip = [(c[t], c[t + 1], c[t + 2]) for c in model.polylines for t in range(len(c) - 2)]
    if trip and W.smooth > 0:
        groups.append(G.Straightness(idx=np.array(trip), weight=W.smooth, name="smooth"))
    pidx = np.arange(n3, n3 + len(U))
    if len(U):
        groups.append(G.InsideRegion(idx=pidx[:, None], weight=W.inside, regions=regions,
                                     region=pat_piece, name="inside"))
        if W.usage > 0:
            groups.append(G.Usage(idx=pidx[:, None], weight=W.usage, target=P0[n3:].copy(), name="usage"))
    fl = [(a, b, w, sd, pc) for pc, lst in enumerate(flap_edges) for (a, b, w, sd) in lst]
    if fl and W.inside > 0:
        groups.append(G.FlapInside(idx=np.array([(a, b) for a, b, *_ in fl]), weight=W.inside,
                                   regions=regions, region=np.array([f[4] for f in fl]),
                                   width=np.array([f[2] for f in fl]), side=np.array([f[3] for f in fl]),
                                   name="flap_inside"))
    if joints and W.edge_match > 0:
        groups.append(G.EdgeMatch(idx=np.array([jn.pat_a + jn.pat_b for jn in joints]),
                                  weight=W.edge_match, name="edge_match"))
    # ---- line ratios: a boundary pattern point between two collinear neighbours
    fpat_of: list[list[tuple[int, ...]]] = [[] for _ in range(npc)]
    for fi in range(len(faces)):
        fpat_of[fpl[fi]].append(face_pat[fi])
    boundary = [_boundary_cycle(fpat) for fpat in fpat_of]
    # each boundary point with its neighbours (a, m, b); collinear ones (to 1e-6 of the chord)
    trio = np.array([(cyc[t - 1], cyc[t], cyc[(t + 1) % len(cyc)]) for cyc in boundary for t in range(len(cyc))],
                    dtype=np.int64).reshape(-1, 3)
    pa, pm, pb = P0[trio[:, 0], :2], P0[trio[:, 1], :2], P0[trio[:, 2], :2]
    ab, am = pb - pa, pm - pa
    L = np.hypot(ab[:, 0], ab[:, 1])
    with np.errstate(divide="ignore", invalid="ignore"):
        cross = np.abs(ab[:, 0] * am[:, 1] - ab[:, 1] * am[:, 0]) / L
    lr_idx, lr_r = [], []
    for t in np.flatnonzero((L > 0) & (cross < 1e-6 * np.maximum(L, 1e-3))).tolist():
        r = float(np.dot(am[t], ab[t]) / float(L[t]) ** 2)  # one dot product per ratio: its rounding kept
        if 0.0 < r < 1.0:
            lr_idx.append(tuple(trio[t].tolist()))
            lr_r.append(r)
    if lr_idx and W.line_ratio > 0:
        groups.append(G.LineRatio(idx=np.array(lr_idx), weight=W.line_ratio, ratio=np.array(lr_r),
                                  name="line_ratio"))
    anchors = np.unique(np.asarray(model.anchors, dtype=np.int64))
    if anchors.size and (anchors.min() < 0 or anchors.max() >= n3):
        raise FormFindingError(f"anchors: vertex index out of range 0..{n3 - 1}")
    return Built(model=model, P0=P0, n3=n3, groups=groups, fixed=anchors, face_pat=face_pat,
                 piece_points=piece_points, point_vertex=np.asarray(pv, dtype=np.int64), boundary=boundary,
                 folds=folds, joints=joints, regions=regions, check_regions=check_regions,
                 region_polys=region_polys, check_polys=check_polys, flap_edges=flap_edges)


def _wings(X: np.ndarray, faces: list, corners: np.ndarray, fa: np.ndarray, i: np.ndarray, j: np.ndarray) -> np.ndarray:
    """:func:`_wing` of faces ``fa`` (m,) at hinges ``i-j`` (m,) each, vectorised; ``corners``
    (F, k) the faces' vertices padded with -1.  Where the farthest two vertices are within
    1e-9 of the face's size of each other (or a distance is not finite) :func:`_wing`
    decides, so its rounding picks between near-equals, as before."""
    V = corners[fa]  # (m, k)
    e = X[j] - X[i]
    e = e / np.maximum(np.linalg.norm(e, axis=1), 1e-300)[:, None]
    r = X[V] - X[i][:, None]
    h = r - np.sum(r * e[:, None], axis=2)[..., None] * e[:, None]
    ok = (V >= 0) & (V != i[:, None]) & (V != j[:, None])
    d = np.where(ok, np.linalg.norm(h, axis=2), -np.inf)
    m = np.arange(len(V))
    k = np.argmax(d, axis=1)
    best = d[m, k]
    d[m, k] = -np.inf
    size = np.where(ok, np.linalg.norm(r, axis=2), 0.0).max(axis=1, initial=0.0)
    out = V[m, k]
    for t in np.flatnonzero(~(np.isfinite(best) & np.isfinite(size) & (best - d.max(axis=1) > 1e-9 * size))).tolist():
        out[t] = _wing(X, faces[fa[t]], int(i[t]), int(j[t]))
    return out


def _wing(X: np.ndarray, face: tuple[int, ...], i: int, j: int) -> int:
    """The vertex of ``face`` farthest from the hinge line ``i-j``."""
    e = X[j] - X[i]
    e = e / max(np.linalg.norm(e), 1e-300)
    best, bd = -1, -1.0
    for v in face:
        if v in (i, j):
            continue
        r = X[v] - X[i]
        d = float(np.linalg.norm(r - np.dot(r, e) * e))
        if d > bd:
            best, bd = v, d
    return best
