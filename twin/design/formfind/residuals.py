"""Residuals of a form-found shell, and its cut outlines with joint-overlap flaps.

All lengths reported in mm (keys end in ``_mm``), angles in degrees (``_deg``):

- ``max_planarity_mm``: largest distance of a face vertex from its face's least-squares
  plane (0 for triangles);
- ``max_target_distance_mm`` / ``mean_target_distance_mm``: distance of each 3D vertex from
  its target (the surface shifted by the vertex's corrugation offset along the normal);
- ``boundary_violations``: pieces whose cut outline (pattern + overlap flaps) is not inside
  the original stock outline (exact polygon test, shapely/GEOS, 1 µm tolerance);
- ``max_edge_mismatch_mm``: largest length difference of the two pattern edges that meet
  at a joint between neighbouring pieces;
- ``max_isometry_mm``: largest difference between a 3D face edge or diagonal and the same
  distance in its flat pattern (the sheet would have to stretch by this much);
- ``max_fold_angle_error_deg``, ``mountain_valley_violations``;
- ``max_joint_bend_deg``: the largest angle between the two pieces' faces at a lapped joint
  (the bend its overlap flap needs to lie on the neighbour; 0 where they are coplanar),
  :func:`joint_bends`;
- ``tangled_faces``: faces whose flat pattern is no longer a simple polygon of the
  placement's orientation (two edges cross, or it turned over, :func:`tangled_faces`): no
  sheet can be cut to it, and the shell FE cannot mesh it.  Planarity, isometry and the
  outline can all hold while a face's pattern is tangled (the fast stop test used to stop
  on such forms: ~5 % of a canopy loop's candidates);
- ``shell_area_ratio``: the form's 3D sheet area over the placement's (the mesh graph's
  vertices on the target): how much of the designed shell the form keeps.  The pull to the
  target measures distance along the normal only, so a shell that contracts along the
  surface (a cantilever's free edges moving in, the support vertices sliding along their
  line) is still "on target"; this says how much it gave up;
- ``usage_ratio``: the cut patterns' area over the placed pieces' (the inscribed quads as
  grouped), the paper's object usage (dimensionless, both).
"""

from __future__ import annotations

import numpy as np

from twin.design.formfind.goals import signed_fold_angle
from twin.design.formfind.model import Built
from twin.stock.geometry import face_groups, plane_deviation, vector_areas

__all__ = ["planarity", "target_distance", "residuals", "cut_polygons", "flap_polygon", "flap_corners",
           "fast_check",
           "check_points", "outside_distance",
           "concave_pieces", "exact_violations", "tangled_faces", "pattern_groups", "joint_bends", "FLAP_CHAMFER"]

#: Overlap flaps are trapezoids: their ends are chamfered at 45° so neighbouring flaps do
#: not collide at a corner and every flap point stays within the overlap width of its edge.
FLAP_CHAMFER = 1.0

_TOL = 1e-6  # m, containment tolerance


def planarity(P: np.ndarray, faces, groups: list | None = None) -> np.ndarray:
    """Per face the largest vertex distance from the least-squares plane (m), shape (F,);
    ``groups``: :func:`face_groups` of ``faces`` if known."""
    out = np.zeros(len(faces))
    from twin.design.formfind.goals import jit

    K = jit()
    for fis, idx in (face_groups(faces) if groups is None else groups):
        if K is not None:
            out[fis] = K.planarity_max(np.ascontiguousarray(P, dtype=float), idx)
            continue
        out[fis] = plane_deviation(P[idx])
    return out


def pattern_groups(built: Built) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    """The faces' flat patterns grouped by vertex count: ``[(face indices (g,), pattern point
    indices (g, k), orientation at the start (g,): +1 / -1)]``, what :func:`tangled_faces`
    works on (topology and start only: cached on ``built``)."""
    hit = getattr(built, "_pattern_groups", None)
    if hit is None:
        hit = built._pattern_groups = [(fis, idx, np.sign(_signed_area(built.P0[idx, :2])))
                                       for fis, idx in face_groups(built.face_pat, min_k=3)]
    return hit


def _signed_area(U: np.ndarray) -> np.ndarray:
    """Shoelace signed areas of polygons ``U`` (g, k, 2), shape (g,)."""
    x, y = U[..., 0], U[..., 1]
    return 0.5 * np.sum(x * np.roll(y, -1, axis=1) - np.roll(x, -1, axis=1) * y, axis=1)


def tangled_faces(built: Built, P: np.ndarray) -> np.ndarray:
    """Indices of the faces whose flat pattern in ``P`` (N, 3) is tangled: two non-adjacent
    edges cross (a proper crossing), or its signed area has lost the sign it had at the
    start (``built.P0``) or vanished."""
    bad = []
    for fis, idx, sgn in pattern_groups(built):
        U = P[idx, :2]  # (g, k, 2)
        k = idx.shape[1]
        hit = (sgn != 0) & (_signed_area(U) * sgn <= 0.0)  # (a face degenerate at the start: crossings only)
        for i in range(k):
            for j in range(i + 2, k):
                if i == 0 and j == k - 1:
                    continue  # adjacent through the closing edge
                a, b, c, d = U[:, i], U[:, (i + 1) % k], U[:, j], U[:, (j + 1) % k]
                hit |= (_orient(a, b, c) * _orient(a, b, d) < 0) & (_orient(c, d, a) * _orient(c, d, b) < 0)
        bad.append(fis[hit])
    return np.concatenate(bad) if bad else np.zeros(0, dtype=np.int64)


def _orient(a: np.ndarray, b: np.ndarray, c: np.ndarray) -> np.ndarray:
    """Twice the signed area of triangles ``a, b, c`` (g, 2) each, shape (g,)."""
    return (b[:, 0] - a[:, 0]) * (c[:, 1] - a[:, 1]) - (b[:, 1] - a[:, 1]) * (c[:, 0] - a[:, 0])


def joint_bends(built: Built, P: np.ndarray) -> np.ndarray:
    """Per lapped joint (``built.joints`` with an overlap flap) the angle (rad) between the
    normals of the two pieces' faces on its 3D edge, shape (J,): the bend the flap needs."""
    pairs = _joint_faces(built)
    if not len(pairs):
        return np.zeros(0)
    N = np.zeros((len(built.model.faces), 3))
    for fis, idx in _face_sizes(built):
        N[fis] = vector_areas(P[idx])
    N /= np.maximum(np.linalg.norm(N, axis=1, keepdims=True), 1e-300)
    return np.arccos(np.clip(np.einsum("jd,jd->j", N[pairs[:, 0]], N[pairs[:, 1]]), -1.0, 1.0))


def _face_sizes(built: Built) -> list[tuple[np.ndarray, np.ndarray]]:
    """The 3D faces grouped by vertex count (triangles too), cached on ``built``."""
    hit = getattr(built, "_face_sizes", None)
    if hit is None:
        hit = built._face_sizes = face_groups(built.model.faces, min_k=3)
    return hit


def _joint_faces(built: Built) -> np.ndarray:
    """``(J, 2)``: per lapped joint the two pieces' faces on its edge (topology only: cached)."""
    hit = getattr(built, "_joint_faces", None)
    if hit is None:
        m = built.model
        face_of: dict[tuple[int, int, int], int] = {}  # (edge lo, edge hi, piece) -> face
        for fi, f in enumerate(m.faces):
            for a, b in zip(f, tuple(f[1:]) + (f[0],)):
                face_of[(min(a, b), max(a, b), int(m.face_piece[fi]))] = fi
        rows = []
        for jt in built.joints:
            e = (min(jt.i, jt.j), max(jt.i, jt.j))
            fa, fb = face_of.get((*e, jt.piece_a)), face_of.get((*e, jt.piece_b))
            if jt.width > 0 and fa is not None and fb is not None:
                rows.append((fa, fb))
        hit = built._joint_faces = np.array(rows, dtype=np.int64).reshape(-1, 2)
    return hit


def target_distance(built: Built, P: np.ndarray) -> np.ndarray | None:
    """Per 3D vertex the distance to its target (m), or ``None`` without a surface."""
    m = built.model
    if m.closest_point is None:
        return None
    X = P[: built.n3]
    owner = m.closest_point if hasattr(m.closest_point, "fresh") else getattr(m.closest_point, "__self__", None)
    if owner is not None and hasattr(owner, "fresh"):  # history-free, fully converged query
        q, n = owner.fresh()(X, exact=True)
    else:
        q, n = m.closest_point(X)
    off = np.zeros(len(X)) if m.offsets is None else np.asarray(m.offsets, dtype=float)
    return np.linalg.norm(X - (q + off[:, None] * n), axis=1)


def flap_polygon(a: np.ndarray, b: np.ndarray, width: float, side: float) -> np.ndarray:
    """The chamfered overlap flap on pattern edge ``a→b`` (2D), the same shape as
    :class:`~twin.design.formfind.goals.FlapInside` keeps inside: shape (4, 2)."""
    t = b - a
    L = float(np.hypot(*t))
    t = t / L
    n = np.array([-t[1], t[0]]) * side
    c = min(FLAP_CHAMFER * width, 0.45 * L)
    return np.array([a, b, b + width * n - c * t, a + width * n + c * t])


def flap_corners(built: Built, P: np.ndarray) -> np.ndarray:
    """Every piece's overlap flaps (:func:`flap_polygon` each, the same numbers), piece by
    piece in ``built.flap_edges`` order: shape (f, 4, 2)."""
    _, _, ia, ib, w, sd, _ = _flap_index(built)
    a, b = P[ia, :2], P[ib, :2]
    t = b - a
    L = np.maximum(np.hypot(t[:, 0], t[:, 1]), 1e-300)  # (a collapsed edge: a flap of zero length, no NaN)
    t = t / L[:, None]
    n = np.stack([-t[:, 1], t[:, 0]], axis=1) * sd[:, None]
    c = np.minimum(FLAP_CHAMFER * w, 0.45 * L)[:, None]
    wn = w[:, None] * n
    return np.stack([a, b, b + wn - c * t, a + wn + c * t], axis=1)


def cut_polygons(built: Built, P: np.ndarray):
    """Per piece the shapely polygon of its cut outline: faces' union plus overlap flaps."""

    memo = getattr(built, "_cut_memo", None)  # the stop test, the residuals and the record ask alike
    if memo is not None and memo[0].shape == P.shape and np.array_equal(memo[0], P):
        return memo[1]
    out = _cut_polygons(built, P, range(len(built.model.pieces)))
    built._cut_memo = (np.array(P, copy=True), out)
    return out


def _cut_polygons(built: Built, P: np.ndarray, pieces) -> list:
    """The cut polygons of ``pieces`` (see :func:`cut_polygons`): the polygon of each pattern's
    boundary cycle (the faces' union where that is not a valid polygon) and its flaps."""
    import shapely
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    pieces = [int(pc) for pc in pieces]
    if not pieces:
        return []
    cyc = [built.boundary[pc] for pc in pieces]
    ring = [k for k, c in enumerate(cyc) if len(c) >= 3]
    body = [None] * len(pieces)
    if ring:  # every boundary cycle's polygon in one call
        which = np.repeat(np.arange(len(ring)), [len(cyc[k]) for k in ring])
        polys = shapely.polygons(shapely.linearrings(P[np.concatenate([cyc[k] for k in ring]), :2], indices=which))
        for k, poly, ok in zip(ring, polys, shapely.is_valid(polys)):
            body[k] = poly if ok else None
    fp = np.asarray(built.model.face_piece)
    for k, pc in enumerate(pieces):
        if body[k] is None:  # faces overlap or fold over: their union
            polys = [Polygon(P[list(built.face_pat[fi]), :2]) for fi in np.flatnonzero(fp == pc)]
            body[k] = unary_union([p if p.is_valid else p.buffer(0) for p in polys])
    n = np.array([len(lst) for lst in built.flap_edges], dtype=np.int64)
    if not n.any():
        return body
    flaps = shapely.polygons(flap_corners(built, P))
    start = np.cumsum(n) - n
    out = []
    for k, pc in enumerate(pieces):
        s, m = int(start[pc]), int(n[pc])
        out.append(shapely.union_all([body[k], *flaps[s:s + m]]) if m else body[k])
    return out


def _flap_index(built: Built) -> tuple:
    """``(pattern points (p,), their pieces (p,), flap ends a, b (f,), widths (f,), sides (f,),
    pieces (f,))``, the flaps piece by piece in ``built.flap_edges`` order (topology only:
    gathered once per build, the stop test asks every few iterations)."""
    idx = getattr(built, "_fast_idx", None)
    if idx is None:
        pts = np.arange(built.n3, len(built.P0))
        pc = np.zeros(len(pts), dtype=np.int64)
        for k, pp in enumerate(built.piece_points):
            pc[np.asarray(pp) - built.n3] = k
        fl = [(a, b, w, sd, k) for k, lst in enumerate(built.flap_edges) for (a, b, w, sd) in lst]
        idx = (pts, pc, np.array([f[0] for f in fl], dtype=np.int64), np.array([f[1] for f in fl], dtype=np.int64),
               np.array([f[2] for f in fl], dtype=float), np.array([f[3] for f in fl], dtype=float),
               np.array([f[4] for f in fl], dtype=np.int64))
        built._fast_idx = idx
    return idx


def check_points(built: Built, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The points the vertex test checks: every pattern point and the two outer corners of
    every overlap flap, ``(q (m, 2) m, piece (m,) int)``."""
    pts, pc, ia, ib, w, sd, owner = _flap_index(built)
    if not len(ia):
        return P[pts, :2], pc
    corners = flap_corners(built, P)
    return np.concatenate([P[pts, :2], corners[:, 3], corners[:, 2]]), np.concatenate([pc, owner, owner])


def fast_check(built: Built, P: np.ndarray) -> np.ndarray:
    """Vectorised boundary test: per piece, are all its pattern points and flap corners inside
    its stock outline?  → bool (pieces,).  Exact for convex outlines; :func:`residuals`
    makes the exact polygon test."""
    q, r = check_points(built, P)
    ok = np.ones(len(built.piece_points), dtype=bool)
    ok[np.unique(r[~built.check_regions.contains(q, r)])] = False
    return ok


def outside_distance(built: Built, P: np.ndarray, pieces: list[int]) -> float:
    """Largest distance (m) by which a pattern point or flap corner of ``pieces`` lies
    outside its stock outline (the vertex test's points, :func:`check_points`)."""
    q, r = check_points(built, P)
    sel = np.isin(r, pieces)
    q, r = q[sel], r[sel]
    bad = ~built.check_regions.contains(q, r)
    if not bad.any():
        return 0.0
    return float(built.check_regions.closest_boundary(q[bad], r[bad])[1].max())


_OUTLINES: dict = {}


def _outline(outline: np.ndarray) -> tuple[bool, bool, object]:
    """A stock outline (k, 2) as the boundary tests see it: ``(concave, strictly convex,
    allowed)``.  ``concave``: invalid, or its hull larger by 1e-9 of its area (what
    :func:`concave_pieces` reports); ``strictly convex``: valid with no corner turning the
    other way, not even by round-off; ``allowed``: the outline grown by the 1 µm tolerance,
    prepared.  Remembered per outline (the generative loop builds hundreds of models from
    one stock)."""
    o = np.asarray(outline, dtype=float)
    key = (o.shape, o.tobytes())
    hit = _OUTLINES.get(key)
    if hit is None:
        import shapely
        from shapely.geometry import Polygon

        if len(_OUTLINES) > 4096:
            _OUTLINES.clear()
        poly = Polygon(o)
        valid = poly.is_valid
        concave = not valid or poly.convex_hull.area - poly.area > 1e-9 * max(poly.area, 1e-300)
        prv, nxt = np.roll(o, 1, axis=0), np.roll(o, -1, axis=0)
        turn = (o[:, 0] - prv[:, 0]) * (nxt[:, 1] - o[:, 1]) - (o[:, 1] - prv[:, 1]) * (nxt[:, 0] - o[:, 0])
        twice = float(np.sum(o[:, 0] * nxt[:, 1] - nxt[:, 0] * o[:, 1]))  # twice the signed area
        strict = valid and not concave and twice != 0.0 and bool(np.all(turn * np.sign(twice) >= 0.0))
        allowed = (poly if valid else poly.buffer(0)).buffer(_TOL)
        shapely.prepare(allowed)
        hit = _OUTLINES[key] = (concave, strict, allowed)
    return hit


def concave_pieces(built: Built) -> np.ndarray:
    """Indices of the pieces whose stock outline is not convex, (c,) int.

    For a convex outline :func:`fast_check` is exact: a polygon lies in the convex hull of
    its vertices, and a convex outline holding every vertex (pattern points, flap corners)
    holds that hull; only concave outlines need the polygon test (1 of the canopy's 78)."""
    hit = getattr(built, "_concave", None)
    if hit is None:
        hit = built._concave = np.array([k for k, ps in enumerate(built.model.pieces) if _outline(ps.outline)[0]],
                                        dtype=np.int64)
    return hit


def exact_violations(built: Built, P: np.ndarray, pieces=None) -> list[int]:
    """Indices of the pieces (of ``pieces``, default all) whose cut polygon (faces' union plus
    flaps, :func:`cut_polygons`) is not inside their stock outline (within 1 µm): the exact
    test behind ``boundary_violations``.  With ``pieces`` left out, a strictly convex outline
    that holds every pattern point and flap corner (:func:`fast_check`) is passed without
    the polygon: the cut lies in those points' hull, so inside (what the polygon test would
    say, the 1 µm tolerance covering the corners' round-off); the others take the polygon test."""
    outlines = [_outline(ps.outline) for ps in built.model.pieces]
    if pieces is None:
        sure = fast_check(built, P) & np.array([o[1] for o in outlines], dtype=bool)
        pieces = np.flatnonzero(~sure)
    pieces = [int(pc) for pc in pieces]
    return [pc for pc, cut in zip(pieces, _cut_polygons(built, P, pieces)) if not outlines[pc][2].contains(cut)]


def sheet_areas(built: Built, P: np.ndarray) -> tuple[float, float]:
    """Total area (m²) of the 3D faces and of their flat patterns at points ``P`` (N, 3):
    the norms of the faces' Newell vector areas (the area of a planar face; of a warped one,
    its projection on the best plane)."""
    return tuple(float(sum(np.linalg.norm(vector_areas(P[g[1]]), axis=-1).sum() for g in groups))
                 for groups in (_face_sizes(built), pattern_groups(built)))


def _start_areas(built: Built) -> tuple[float, float]:
    """:func:`sheet_areas` of the start ``built.P0`` (the placement), remembered on ``built``."""
    hit = getattr(built, "_start_areas", None)
    if hit is None:
        hit = built._start_areas = sheet_areas(built, built.P0)
    return hit


def residuals(built: Built, P: np.ndarray, exact_boundary: bool = True) -> dict:
    """All residuals of points ``P`` (N, 3) for ``built`` (see the module docstring)."""

    m = built.model
    faces = [tuple(f) for f in m.faces]
    pl = planarity(P, faces)
    td = target_distance(built, P)
    # boundary
    if exact_boundary:
        viol = [m.pieces[k].piece_id for k in exact_violations(built, P)]
    else:
        ok = fast_check(built, P)
        viol = [m.pieces[k].piece_id for k in np.flatnonzero(~ok)]
    # joints
    if built.joints:
        ja = np.array([j.pat_a for j in built.joints])
        jb = np.array([j.pat_b for j in built.joints])
        mism = np.abs(np.linalg.norm(P[ja[:, 0]] - P[ja[:, 1]], axis=1) - np.linalg.norm(P[jb[:, 0]] - P[jb[:, 1]], axis=1))
    else:
        mism = np.zeros(0)
    # isometry: all vertex pairs of each face, faces of one size at a time (a face and its
    # pattern have as many vertices: the two groupings hold the same faces in the same order)
    iso = 0.0
    for (_, idx3), (_, idxp, _) in zip(_face_sizes(built), pattern_groups(built)):
        X, U = P[idx3], P[idxp]  # (g, k, 3)
        dX = np.linalg.norm(X[:, :, None] - X[:, None], axis=3)
        dU = np.linalg.norm(U[:, :, None] - U[:, None], axis=3)
        iso = max(iso, float(np.abs(dX - dU).max()))
    # folds
    ferr, mv = 0.0, 0
    if built.folds:
        idx = np.array([[f.i, f.j, f.a, f.b] for f in built.folds])
        th = signed_fold_angle(P[idx[:, 0]], P[idx[:, 1]], P[idx[:, 2]], P[idx[:, 3]])
        for f, t in zip(built.folds, th):
            if f.target is not None:
                ferr = max(ferr, abs(t - f.target))
            if f.sign != 0 and t * f.sign < -1e-9:
                mv += 1
    anchors = built.fixed
    a3, ap = sheet_areas(built, P)
    a30, ap0 = _start_areas(built)
    return {
        "max_planarity_mm": float(pl.max() * 1e3) if len(pl) else 0.0,
        "max_target_distance_mm": float(td.max() * 1e3) if td is not None else 0.0,
        "mean_target_distance_mm": float(td.mean() * 1e3) if td is not None else 0.0,
        "boundary_violations": len(viol),
        "max_edge_mismatch_mm": float(mism.max() * 1e3) if len(mism) else 0.0,
        "max_isometry_mm": iso * 1e3,
        "max_fold_angle_error_deg": float(np.degrees(ferr)),
        "mountain_valley_violations": int(mv),
        "max_anchor_error_mm": float(np.abs(P[anchors] - built.P0[anchors]).max() * 1e3) if len(anchors) else 0.0,
        "tangled_faces": int(tangled_faces(built, P).size),
        "max_joint_bend_deg": float(np.degrees(jb.max())) if (jb := joint_bends(built, P)).size else 0.0,
        "shell_area_ratio": a3 / a30 if a30 > 0 else 1.0,
        "usage_ratio": ap / ap0 if ap0 > 0 else 1.0,
        "violating_pieces": viol,
    }
