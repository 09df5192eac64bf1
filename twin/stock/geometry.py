"""Polygon helpers for sheet outlines: area, orientation, simplicity, containment,
the minimum-area bounding frame and fiducial marker placement; and the vector area of 3D
polygons (a formed sheet's faces).

Outlines are arrays of shape ``(n, 2)`` in metres (any sequence of ``(x, y)`` pairs is
accepted), counter-clockwise for a valid piece, without a repeated closing vertex.
numpy does the arithmetic; shapely (GEOS) answers the questions where robust
predicates matter (simplicity, the pole of inaccessibility, exact square-in-polygon).
Shapely is imported inside the functions that use it.
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from twin.errors import StockError, where

__all__ = [
    "as_array",
    "signed_area",
    "polygon_area",
    "is_ccw",
    "orient_ccw",
    "is_simple",
    "is_convex",
    "face_groups",
    "vector_areas",
    "plane_deviation",
    "PolygonQuery",
    "points_in_polygon",
    "segments_enter_convex",
    "quads_inside",
    "chords_inside",
    "convex_hull",
    "min_area_frame",
    "min_area_frames",
    "main_axes",
    "main_axis",
    "to_frame",
    "place_marker",
]


def _nxt(a: np.ndarray) -> np.ndarray:
    """The next vertex of each vertex (a cyclic shift by one along axis 0; faster than np.roll)."""
    return np.concatenate([a[1:], a[:1]])


def _prv(a: np.ndarray) -> np.ndarray:
    """The previous vertex of each vertex."""
    return np.concatenate([a[-1:], a[:-1]])


def as_array(outline: Sequence[Sequence[float]] | np.ndarray) -> np.ndarray:
    """Outline as a float array of shape (n, 2); drops a repeated closing vertex."""
    a = np.asarray(outline, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2:
        raise StockError(f"outline must be a list of [x, y] points, got an array of shape {a.shape}")
    if len(a) > 1 and np.array_equal(a[0], a[-1]):
        a = a[:-1]
    return a


def signed_area(outline) -> float:
    """Shoelace signed area (m^2): positive for counter-clockwise outlines."""
    a = as_array(outline)
    x, y = a[:, 0], a[:, 1]
    return 0.5 * float(np.dot(x, _nxt(y)) - np.dot(_nxt(x), y))


def polygon_area(outline) -> float:
    """Unsigned area (m^2) of a simple polygon."""
    return abs(signed_area(outline))


def is_ccw(outline) -> bool:
    """True when the outline runs counter-clockwise (positive signed area)."""
    return signed_area(outline) > 0.0


def orient_ccw(outline) -> np.ndarray:
    """The outline as an (n, 2) array, reversed if it ran clockwise."""
    a = as_array(outline)
    return a if signed_area(a) >= 0.0 else a[::-1].copy()


def is_simple(outline) -> bool:
    """True for a simple polygon (no self-intersection, >= 3 distinct vertices, area > 0).

    Uses shapely's (GEOS) validity test, so touching edges and spikes count as invalid.
    """
    import shapely

    a = as_array(outline)
    if len(a) < 3 or not np.all(np.isfinite(a)):
        return False
    poly = shapely.Polygon(a)
    return bool(poly.is_valid and poly.area > 0.0)


def is_convex(outline, rel_tol: float = 1e-9) -> bool:
    """True when every turn of the (CCW) outline is a left turn or straight.

    ``rel_tol`` scales with the squared size of the outline so collinear vertices from a
    scan do not count as reflex.
    """
    a = orient_ccw(outline)
    d = _nxt(a) - a
    dn = _nxt(d)
    cross = d[:, 0] * dn[:, 1] - d[:, 1] * dn[:, 0]
    scale = float(np.ptp(a, axis=0).max()) ** 2
    return bool(np.all(cross >= -rel_tol * scale))


def face_groups(faces, min_k: int = 4) -> list[tuple[np.ndarray, np.ndarray]]:
    """The faces (vertex index sequences) of at least ``min_k`` vertices grouped by vertex
    count, for the batched polygon functions here: ``[(face indices (g,), vertex indices
    (g, k))]``; by default (no triangles) what a planarity test works on."""
    by_k: dict[int, list[int]] = {}
    for fi, f in enumerate(faces):
        by_k.setdefault(len(f), []).append(fi)
    return [(np.array(fis, dtype=np.int64), np.array([faces[fi] for fi in fis], dtype=np.int64))
            for k, fis in by_k.items() if k >= min_k]


def vector_areas(P: np.ndarray) -> np.ndarray:
    """Vector areas of 3D polygons ``P`` (..., k, 3) by Newell's method: normal × area (m²),
    shape (..., 3), the normal on the side the vertices run counter-clockwise from."""
    c = P - P.mean(axis=-2, keepdims=True)
    return 0.5 * np.sum(np.cross(c, np.roll(c, -1, axis=-2)), axis=-2)


def plane_deviation(P: np.ndarray) -> np.ndarray:
    """Largest distance (m) of the vertices of 3D polygons ``P`` (..., k, 3) from their
    least-squares plane, shape (...): 0 for a planar polygon (a face's non-planarity)."""
    C = P - P.mean(axis=-2, keepdims=True)
    _, vec = np.linalg.eigh(np.einsum("...ki,...kj->...ij", C, C))
    return np.abs(np.einsum("...kd,...d->...k", C, vec[..., :, 0])).max(axis=-1)


class PolygonQuery:
    """A polygon prepared for many point and segment queries (edge arrays computed once).

    Args:
        outline: (n, 2) simple polygon (m), either orientation.
        tol: boundary tolerance (m): points within ``tol`` of an edge count as inside.
    """

    def __init__(self, outline, tol: float = 0.0):
        self.a = as_array(outline)
        self.b = np.concatenate([self.a[1:], self.a[:1]])
        self.d = self.b - self.a
        self.L2 = np.maximum((self.d * self.d).sum(axis=1), 1e-300)
        self.tol = float(tol)

    def near_boundary(self, p: np.ndarray) -> np.ndarray:
        """Points (M, 2) within ``tol`` of an edge -> bool (M,)."""
        a, d = self.a, self.d
        px, py = p[:, 0:1], p[:, 1:2]
        t = np.clip(((px - a[:, 0]) * d[:, 0] + (py - a[:, 1]) * d[:, 1]) / self.L2, 0.0, 1.0)
        dx = px - (a[:, 0] + t * d[:, 0])
        dy = py - (a[:, 1] + t * d[:, 1])
        return (dx * dx + dy * dy).min(axis=1) <= self.tol * self.tol

    def contains(self, points) -> np.ndarray:
        """Points (..., 2) inside or within ``tol`` of the boundary -> bool (...).

        Crossing-number test; the distance to the boundary is computed only for the
        points the crossing test puts outside.
        """
        p = np.asarray(points, dtype=float)
        shp = p.shape[:-1]
        p = p.reshape(-1, 2)
        a, b = self.a, self.b
        px, py = p[:, 0:1], p[:, 1:2]
        cond = (a[:, 1] > py) != (b[:, 1] > py)
        with np.errstate(divide="ignore", invalid="ignore"):
            xint = a[:, 0] + (py - a[:, 1]) * (self.d[:, 0] / self.d[:, 1])
        inside = (np.count_nonzero(cond & (px < xint), axis=1) % 2) == 1
        if self.tol > 0.0 and not inside.all():
            out = np.flatnonzero(~inside)
            inside[out] = self.near_boundary(p[out])
        return inside.reshape(shp)

    def chords_inside(self, p: np.ndarray, q: np.ndarray) -> np.ndarray:
        """Whether each segment ``p[i] q[i]`` (B, 2) lies in the closed polygon -> bool (B,).

        The segment is cut wherever it meets an edge or passes within ``tol`` of a
        vertex; it lies inside exactly when the midpoint of every piece does (between
        cuts, inside-ness cannot change).  A convex polygon whose corners lie on the
        boundary of a simple polygon is inside it exactly when its edges are (a simple
        polygon has no holes).
        """
        p = np.asarray(p, dtype=float)
        q = np.asarray(q, dtype=float)
        B = len(p)
        if B == 0:
            return np.zeros(0, dtype=bool)
        a, e = self.a, self.d
        d = q - p
        wx = a[None, :, 0] - p[:, 0:1]
        wy = a[None, :, 1] - p[:, 1:2]
        dx, dy = d[:, 0:1], d[:, 1:2]
        den = dx * e[None, :, 1] - dy * e[None, :, 0]
        with np.errstate(divide="ignore", invalid="ignore"):
            t = (wx * e[None, :, 1] - wy * e[None, :, 0]) / den
            u = (wx * dy - wy * dx) / den
        t = np.where((u >= 0) & (u <= 1) & (t > 0) & (t < 1), t, np.nan)
        L2 = np.maximum(dx * dx + dy * dy, 1e-300)
        tv = (wx * dx + wy * dy) / L2
        ex = p[:, 0:1] + tv * dx - a[None, :, 0]
        ey = p[:, 1:2] + tv * dy - a[None, :, 1]
        tv = np.where((tv > 0) & (tv < 1) & (ex * ex + ey * ey <= self.tol * self.tol), tv, np.nan)
        ts = np.concatenate([np.zeros((B, 1)), t, tv, np.ones((B, 1))], axis=1)
        ts.sort(axis=1)                                               # NaNs sort last
        mids = 0.5 * (ts[:, :-1] + ts[:, 1:])
        valid = ~np.isnan(mids)
        r, c = np.nonzero(valid)
        pts = p[r] + mids[r, c][:, None] * d[r]
        ok = np.ones(B, dtype=bool)
        bad = ~self.contains(pts)
        ok[r[bad]] = False
        return ok


def points_in_polygon(points, outline, tol: float = 0.0) -> np.ndarray:
    """Which points lie inside the polygon or within ``tol`` (m) of its boundary.

    Args:
        points: shape (m, 2) or (..., 2), m.
        outline: shape (n, 2), m.
        tol: boundary tolerance (m); points within ``tol`` of an edge count as inside.

    Returns:
        bool array of shape ``points.shape[:-1]``.  Crossing-number test, vectorised.
    """
    return PolygonQuery(outline, tol).contains(points)


def chords_inside(p: np.ndarray, q: np.ndarray, outline, tol: float) -> np.ndarray:
    """Whether each segment ``p[i] q[i]`` (B, 2) lies inside the closed polygon (within
    ``tol``, m); see :meth:`PolygonQuery.chords_inside`."""
    return PolygonQuery(outline, tol).chords_inside(p, q)


def segments_enter_convex(quads: np.ndarray, seg_a: np.ndarray, seg_b: np.ndarray,
                          tol: float) -> np.ndarray:
    """Whether any segment passes through the interior of each convex CCW polygon.

    The polygons are shrunk by ``tol`` (m) first, so segments lying on or within ``tol``
    of a polygon's boundary do not count.  Cyrus–Beck clipping, vectorised.

    Args:
        quads: shape (B, k, 2), convex CCW polygons (a zero-length edge is allowed).
        seg_a, seg_b: shape (E, 2), segment end points.
        tol: inward shrink (m).

    Returns:
        bool array of shape (B,): True where some segment enters the shrunk interior.
    """
    q = np.asarray(quads, dtype=float)
    e = np.concatenate([q[:, 1:], q[:, :1]], axis=1) - q             # (B, k, 2)
    L = np.hypot(e[..., 0], e[..., 1])
    ok = L > 0.0
    Ls = np.where(ok, L, 1.0)
    nx = np.where(ok, e[..., 1] / Ls, 0.0)                           # outward normal of a CCW edge
    ny = np.where(ok, -e[..., 0] / Ls, 0.0)
    c = nx * q[..., 0] + ny * q[..., 1] - tol                        # n.x <= c inside (shrunk)
    c = np.where(ok, c, np.inf)
    d = seg_b - seg_a                                                # (E, 2)
    # num = c - n.p0 ; den = n.d ; constraint den * t <= num
    num = c[:, None, :] - (nx[:, None, :] * seg_a[None, :, 0, None] + ny[:, None, :] * seg_a[None, :, 1, None])
    den = nx[:, None, :] * d[None, :, 0, None] + ny[:, None, :] * d[None, :, 1, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = num / den
    pos = den > 0.0
    neg = den < 0.0
    t_hi = np.where(pos, t, np.inf).min(axis=2)
    t_lo = np.where(neg, t, -np.inf).max(axis=2)
    # parallel edges: the segment is outside that half-plane entirely when num < 0
    blocked = ((den == 0.0) & (num < 0.0)).any(axis=2)
    t0 = np.maximum(t_lo, 0.0)
    t1 = np.minimum(t_hi, 1.0)
    enters = (t1 > t0) & ~blocked
    return enters.any(axis=1)


def quads_inside(quads: np.ndarray, outline: np.ndarray, tol: float) -> np.ndarray:
    """Exact containment of convex CCW polygons in a simple polygon, within ``tol`` (m).

    A convex polygon Q lies inside the simple polygon P when no edge of P passes through
    the interior of Q (shrunk by ``tol``) and one interior point of Q lies in P: the
    interior of Q is connected, so the boundary of P not entering it means Q is wholly
    inside or wholly outside.

    Args:
        quads: shape (B, k, 2), convex CCW polygons (m).
        outline: shape (n, 2), CCW simple polygon (m).
        tol: tolerance (m).

    Returns:
        bool array of shape (B,).
    """
    q = np.asarray(quads, dtype=float)
    if len(q) == 0:
        return np.zeros(0, dtype=bool)
    a = as_array(outline)
    b = _nxt(a)
    hit = segments_enter_convex(q, a, b, tol)
    cen = q.mean(axis=1)
    inside = points_in_polygon(cen, a, tol=tol)
    return ~hit & inside


def convex_hull(outline) -> np.ndarray:
    """Convex hull (monotone chain), CCW, shape (h, 2); collinear points dropped."""
    pts = np.unique(as_array(outline), axis=0)
    if len(pts) < 3:
        return pts
    pts = pts[np.lexsort((pts[:, 1], pts[:, 0]))]

    def half(points):
        out: list = []
        for p in points:
            while len(out) >= 2:
                o, a = out[-2], out[-1]
                if (a[0] - o[0]) * (p[1] - o[1]) - (a[1] - o[1]) * (p[0] - o[0]) <= 0.0:
                    out.pop()
                else:
                    break
            out.append(p)
        return out

    lower = half(pts)
    upper = half(pts[::-1])
    return np.array(lower[:-1] + upper[:-1])


def min_area_frames(hulls: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Minimum-area bounding rectangles of many convex CCW polygons at once.

    Rotating calipers: the best rectangle has a side along a hull edge.  Ties (a
    triangle's rectangles all have twice its area) go to the most elongated rectangle, so
    the choice does not depend on how the outline is turned.  Elementwise arithmetic only,
    so a polygon gets the same answer alone or in a batch.

    Args:
        hulls: shape (P, m, 2), convex CCW polygons (m); repeated or collinear points allowed.

    Returns:
        ``(centres (P, 2), axes (P, 2, 2), extents (P, 2))``: axes rows are unit vectors,
        the first along the longer side; extents (long, short) in m.
    """
    h = np.asarray(hulls, dtype=float)
    e = np.concatenate([h[:, 1:], h[:, :1]], axis=1) - h             # (P, m, 2)
    L = np.hypot(e[..., 0], e[..., 1])
    keep = L > 0
    Ls = np.where(keep, L, 1.0)
    ux, uy = e[..., 0] / Ls, e[..., 1] / Ls                           # (P, m) edge directions
    hx, hy = h[..., 0][:, :, None], h[..., 1][:, :, None]             # (P, pts, 1)
    pu = hx * ux[:, None, :] + hy * uy[:, None, :]                    # (P, pts, dirs)
    pv = -hx * uy[:, None, :] + hy * ux[:, None, :]
    wu = pu.max(axis=1) - pu.min(axis=1)
    wv = pv.max(axis=1) - pv.min(axis=1)
    areas = np.where(keep, wu * wv, np.inf)
    tied = areas <= areas.min(axis=1, keepdims=True) * (1.0 + 1e-9)
    rank = np.cumsum(tied, axis=1) - 1
    score = np.where(tied, np.maximum(wu, wv) * (1.0 - 1e-12 * rank), -np.inf)
    i = np.argmax(score, axis=1)
    r = np.arange(len(h))
    u = np.stack([ux[r, i], uy[r, i]], axis=1)
    v = np.stack([-u[:, 1], u[:, 0]], axis=1)
    a_u, a_v = wu[r, i], wv[r, i]
    cu = 0.5 * (pu[r, :, i].max(axis=1) + pu[r, :, i].min(axis=1))
    cv = 0.5 * (pv[r, :, i].max(axis=1) + pv[r, :, i].min(axis=1))
    centre = cu[:, None] * u + cv[:, None] * v
    long_u = (a_u >= a_v)[:, None]
    ax0 = np.where(long_u, u, v)
    ax1 = np.where(long_u, v, -u)
    ext = np.stack([np.maximum(a_u, a_v), np.minimum(a_u, a_v)], axis=1)
    return centre, np.stack([ax0, ax1], axis=1), ext


def min_area_frame(outline, convex: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The minimum-area oriented bounding rectangle of one outline (see :func:`min_area_frames`).

    Args:
        outline: (n, 2) points (m).
        convex: the points already form a convex CCW polygon (skips the hull).

    Returns:
        ``(centre, axes, extents)``: centre (2,) m; axes (2, 2), rows are unit vectors,
        the first along the longer side; extents (2,) m, the side lengths (long, short).
    """
    h = as_array(outline) if convex else convex_hull(outline)
    if len(h) < 3:
        raise StockError(f"outline is degenerate (fewer than 3 non-collinear points): {as_array(outline).tolist()}")
    c, a, e = min_area_frames(h[None])
    return c[0], a[0], e[0]


def main_axes(hulls: np.ndarray) -> np.ndarray:
    """Main axes (P, 2) of convex CCW polygons (P, m, 2): the long side of the minimum-area
    bounding rectangle, sign fixed so that ``x > 0`` (or ``x == 0`` and ``y > 0``)."""
    _, axes, _ = min_area_frames(hulls)
    d = axes[:, 0]
    flip = (d[:, 0] < -1e-12) | ((np.abs(d[:, 0]) <= 1e-12) & (d[:, 1] < 0))
    d = np.where(flip[:, None], -d, d)
    return d / np.hypot(d[:, 0], d[:, 1])[:, None]


def main_axis(outline, convex: bool = False) -> np.ndarray:
    """Unit vector (2,) of the outline's longer axis (see :func:`main_axes`)."""
    h = as_array(outline) if convex else convex_hull(outline)
    if len(h) < 3:
        raise StockError(f"outline is degenerate (fewer than 3 non-collinear points): {as_array(outline).tolist()}")
    return main_axes(h[None])[0]


def to_frame(points, axis: np.ndarray, origin=(0.0, 0.0)) -> np.ndarray:
    """Coordinates (u, v) of points (..., 2) in the frame with x along ``axis`` (m)."""
    p = np.asarray(points, dtype=float) - np.asarray(origin, dtype=float)
    ax = np.asarray(axis, dtype=float)
    return np.stack([p[..., 0] * ax[0] + p[..., 1] * ax[1], -p[..., 0] * ax[1] + p[..., 1] * ax[0]], axis=-1)


def _square(x: float, y: float, yaw: float, size: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    h = 0.5 * size
    corners = np.array([[-h, -h], [h, -h], [h, h], [-h, h]])
    return corners @ np.array([[c, s], [-s, c]]) + [x, y]


def place_marker(outline, size: float = 0.06, margin: float = 0.01,
                 piece_id: str | None = None) -> tuple[float, float, float]:
    """Where to print a square fiducial of side ``size`` on the sheet.

    The marker sits at the point of largest clearance from the sheet's edges (the pole of
    inaccessibility, shapely's ``polylabel``), its x-axis along the main axis; points
    within 10 % of the largest clearance count as ties, and the one nearest the sheet's
    centroid wins (a strip's marker sits mid-strip, not at whichever end polylabel finds).
    Candidates are the poles, the centroid and a 15 x 15 grid; when the square does not
    fit at the first, the others follow by clearance.

    Args:
        outline: (n, 2) CCW simple polygon, piece frame (m).
        size: marker side (m).
        margin: clear sheet around the marker (m).
        piece_id: named in the error message.

    Returns:
        ``(x, y, yaw)`` in the piece frame (m, m, rad), yaw in (-pi, pi].

    Raises:
        StockError: the sheet cannot hold the marker; the message gives the clearance.
    """
    import shapely
    from shapely.ops import polylabel

    if not (size > 0 and margin >= 0):
        raise StockError(f"{where(piece=piece_id)}marker size {size!r} m and margin {margin!r} m must be > 0 and >= 0")
    a = orient_ccw(outline)
    poly = shapely.Polygon(a)
    if not poly.is_valid or poly.area <= 0:
        raise StockError(f"{where(piece=piece_id)}outline is not a simple polygon; cannot place a marker")
    ax = main_axis(a)
    yaw = math.atan2(ax[1], ax[0])
    inner = poly.buffer(-margin, join_style="mitre") if margin > 0 else poly
    need = 0.5 * size
    best = None
    top = 0.0
    if not inner.is_empty:
        scale = math.sqrt(poly.area)
        parts = sorted(getattr(inner, "geoms", [inner]), key=lambda g: -g.area)
        poles = [polylabel(g, tolerance=1e-4 * scale) for g in parts]
        cen = poly.centroid
        c_pole = float(inner.boundary.distance(poles[0]))
        if inner.contains(cen) and inner.boundary.distance(cen) >= 0.9 * c_pole and \
                inner.contains(shapely.Polygon(_square(cen.x, cen.y, yaw, size))):
            return float(cen.x), float(cen.y), float(yaw)             # the usual case
        minx, miny, maxx, maxy = inner.bounds
        gx, gy = np.meshgrid(np.linspace(minx, maxx, 15), np.linspace(miny, maxy, 15))
        pts = np.vstack([np.array([[q.x, q.y] for q in poles] + [[cen.x, cen.y]]),
                         np.stack([gx.ravel(), gy.ravel()], axis=1)])
        clear = shapely.distance(shapely.points(pts), inner.boundary)
        clear = np.where(shapely.contains_xy(inner, pts[:, 0], pts[:, 1]), clear, -1.0)
        top = float(clear.max()) + margin
        # near-ties in clearance (a strip's whole mid-line) go to the point nearest the
        # sheet's centroid: the marker then sits mid-sheet, where the robot also grips
        dc = np.hypot(pts[:, 0] - cen.x, pts[:, 1] - cen.y)
        near_best = clear >= 0.9 * clear.max()
        order = np.concatenate([np.flatnonzero(near_best)[np.argsort(dc[near_best], kind="stable")],
                                np.argsort(-clear, kind="stable")])
        for i in order[:60]:
            if clear[i] < need:
                continue
            if inner.contains(shapely.Polygon(_square(pts[i, 0], pts[i, 1], yaw, size))):
                best = pts[i]
                break
    if best is None:
        raise StockError(
            f"{where(piece=piece_id)}sheet too small for a {size * 1000:.0f} mm marker with "
            f"{margin * 1000:.0f} mm margin (largest clearance from the edge {max(top, 0.0) * 1000:.1f} mm; "
            f"needs at least {(need + margin) * 1000:.1f} mm)"
        )
    return float(best[0]), float(best[1]), float(yaw)
