"""The 2D goals: they act on pattern points (a piece's flat pattern in its own frame, z = 0),
and every projection keeps ``z = 0``.  See :mod:`.goals` for the goal form and the table.

=====================  ====  =========================================================
class                  k     what it asks
=====================  ====  =========================================================
:class:`InsideRegion`  1     a pattern point stays inside its piece's allowed region (the
                             stock outline, less a small safety margin)
:class:`Usage`         1     a pattern point stays where the layout placed it on the
                             stock (maximal object usage, least offcut)
:class:`FlapInside`    2     the joint-overlap flap on a pattern edge stays inside the
                             stock outline (the joint-overlap offset; its energy is its
                             own, see the class)
:class:`EdgeMatch`     4     two neighbours' pattern edges have equal length
:class:`LineRatio`     3     a fold end sits on its outline edge at a set length ratio
=====================  ====  =========================================================
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twin.design.formfind.goals import Closeness, GoalGroup, _c, centring, jit

__all__ = ["Regions", "InsideRegion", "Usage", "FlapInside", "EdgeMatch", "LineRatio"]


class Regions:
    """Allowed regions of pattern points, one simple polygon per piece, vectorised queries.

    ``polygons``: list of ``(n_i, 2)`` arrays (m, piece frame, any orientation).  Stored
    padded to ``(R, E, 2)`` edge start/end arrays; padding edges are zero-length at the last
    vertex (no crossings, a duplicate closest point).
    """

    def __init__(self, polygons: list[np.ndarray]) -> None:
        self.polygons = [np.asarray(p, dtype=float) for p in polygons]
        n = np.array([len(p) for p in self.polygons], dtype=np.int64)
        R, E = len(n), int(n.max())
        # every polygon's vertices stacked (sum n, 2) with their region, position, neighbours
        pts = np.concatenate(self.polygons)
        start = np.cumsum(n) - n
        reg = np.repeat(np.arange(R), n)
        pos = np.arange(len(pts)) - start[reg]
        nxt = pts[start[reg] + (pos + 1) % n[reg]]
        prv = pts[start[reg] + (pos - 1) % n[reg]]
        a = np.repeat(pts[start + n - 1][:, None, :], E, axis=1)
        b = a.copy()
        a[reg, pos] = pts
        b[reg, pos] = nxt
        self.a, self.b = a, b
        # reflex (notch) corners per region, padded (R, V, 2) with counts (R,)
        d1, d2 = pts - prv, nxt - pts
        turn = d1[:, 0] * d2[:, 1] - d1[:, 1] * d2[:, 0]
        twice = pts[:, 0] * nxt[:, 1] - nxt[:, 0] * pts[:, 1]
        sign = np.sign([twice[s:s + k].sum() for s, k in zip(start.tolist(), n.tolist())])
        tol = 1e-9 * np.maximum.reduceat(np.abs(turn), start)
        refl = turn * sign[reg] < -tol[reg]
        self.n_reflex = np.bincount(reg[refl], minlength=R).astype(np.int64)
        self.reflex = np.zeros((R, max(1, int(self.n_reflex.max(initial=0))), 2))
        rr = reg[refl]
        self.reflex[rr, np.arange(len(rr)) - (np.cumsum(self.n_reflex) - self.n_reflex)[rr]] = pts[refl]

    def _edges(self, region: np.ndarray) -> tuple:
        """Edge data gathered for ``region`` (n,): ``ax, ay, by, slope`` (n, E) each, kept
        for the last few region arrays (the goals ask with the same one every iteration)."""
        cache = self.__dict__.setdefault("_edge_cache", {})
        hit = cache.get(id(region))
        if hit is not None and hit[0] is region:
            return hit[1]
        a, b = self.a[region], self.b[region]
        dy = b[..., 1] - a[..., 1]
        with np.errstate(over="ignore", divide="ignore", invalid="ignore"):
            slope = (b[..., 0] - a[..., 0]) / np.where(dy == 0.0, 1.0, dy)
        out = (a[..., 0], a[..., 1], b[..., 1], slope)
        if len(cache) >= 8:
            cache.clear()
        cache[id(region)] = (region, out)
        return out

    def contains(self, q: np.ndarray, region: np.ndarray) -> np.ndarray:
        """Even-odd test of points ``q`` (n, 2) in regions ``region`` (n,) → bool (n,)."""
        K = jit()
        if K is not None:
            return K.contains(_c(q), np.asarray(region, dtype=np.int64), self.a, self.b)
        ax, ay, by, slope = self._edges(region)
        y = q[:, None, 1]
        x = q[:, None, 0]
        cond = (ay > y) != (by > y)
        with np.errstate(over="ignore", invalid="ignore"):
            xint = ax + (y - ay) * slope
        return (np.count_nonzero(cond & (x < xint), axis=1) % 2) == 1

    def closest_boundary(self, q: np.ndarray, region: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Closest boundary points (n, 2) and distances (n,) of points ``q`` (n, 2).

        The last answer is kept: the inside and usage goals ask for the same points."""
        memo = getattr(self, "_memo", None)
        if memo is not None and memo[0].shape == q.shape and memo[1] is region and np.array_equal(memo[0], q):
            return memo[2], memo[3]
        a, b = self.a[region], self.b[region]
        ab = b - a
        L2 = np.sum(ab * ab, axis=2)
        qa = q[:, None, :] - a
        t = np.clip(np.sum(qa * ab, axis=2) / np.where(L2 > 0, L2, 1.0), 0.0, 1.0)
        dv = qa - t[..., None] * ab
        d2 = np.sum(dv * dv, axis=2)
        k = np.argmin(d2, axis=1)
        n = np.arange(len(q))
        c = a[n, k] + t[n, k][:, None] * ab[n, k]
        out = (c, np.sqrt(d2[n, k]))
        self._memo = (q.copy(), region, out[0], out[1])
        return out


@dataclass
class InsideRegion(GoalGroup):
    """Pattern point stays inside ``regions`` polygon ``region[m]`` (inequality, z kept 0)."""

    regions: Regions = None  # type: ignore[assignment]
    region: np.ndarray = None  # type: ignore[assignment]

    def default_operator(self, k: int) -> np.ndarray:
        return np.eye(k)

    def project(self, P: np.ndarray) -> np.ndarray:
        K = jit()
        if K is not None:
            return K.inside(_c(P), self.idx, np.asarray(self.region, dtype=np.int64), self.regions.a, self.regions.b)
        q = P[self.idx[:, 0], :2]
        inside = self.regions.contains(q, self.region)
        out = np.zeros((self.size, 1, 3))
        out[:, 0, :2] = q
        if not inside.all():
            o = ~inside
            out[o, 0, :2], _ = self.regions.closest_boundary(q[o], self.region[o])
        return out


@dataclass
class Usage(Closeness):
    """Pattern point stays where the layout put it on the stock: maximal object usage.

    The grouping search sizes every piece to the largest usable part of its sheet (its
    inscribed quad as placed); this goal holds each pattern point there (``target``,
    (g, 3), z = 0), so a piece only shrinks where the 3D form or the stock limit makes it.
    (A pull toward the outline boundary instead would let pieces creep along their
    outlines — a near-null mode that stalls any iterative solver.)
    """


@dataclass
class FlapInside(GoalGroup):
    """The overlap flap on pattern edge ``(a, b)`` stays inside the stock outline.

    The flap is the chamfered trapezoid ``a, b, b + d s n - c t, a + d s n + c t`` (``t`` the
    unit edge direction, ``n`` its left normal, ``s`` = +1/-1 the flap's side, ``d`` the
    overlap width, ``c = min(d, 0.45 |ab|)`` the chamfer): the joint-overlap offset.  The
    energy is ``w`` times the squared distance of each outer corner ``f(a, b)`` outside the
    region to the region; the corners turn with the edge, so the "projection" is
    ``x - J^T r`` (``r = f - closest(f)``, ``J = df / d(a, b)``) and :meth:`project_energy`
    reports the energy as the goal's own: the gradient the solvers use is the energy's.
    (Shifting only the edge end next to the corner by ``-r``, the earlier projection, was
    no closest point: it left out how the corners turn and slide with the edge.)  A concave
    region's notch corner inside the flap adds ``w`` times its squared depth (its distance
    to the nearest of the flap's outer edge and chamfered sides): a flap whose four corners
    are inside can still cover a notch, which the stock-outline polygon test then reports.
    """

    regions: Regions = None  # type: ignore[assignment]
    region: np.ndarray = None  # type: ignore[assignment]
    width: np.ndarray = None  # type: ignore[assignment]
    side: np.ndarray = None  # type: ignore[assignment]

    def default_operator(self, k: int) -> np.ndarray:
        return np.eye(k)

    def __post_init__(self) -> None:
        super().__post_init__()
        self.width = np.broadcast_to(np.asarray(self.width, dtype=float), (self.size,)).copy()
        self.side = np.broadcast_to(np.asarray(self.side, dtype=float), (self.size,)).copy()

    def frame(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, ...]:
        """The flaps' edge frames: unit direction ``t`` and flap-side normal ``n`` (g, 2),
        edge length ``L``, chamfer ``c`` and its derivative ``d c / d L`` (g,)."""
        t = b - a
        L = np.maximum(np.linalg.norm(t, axis=1), 1e-300)
        t = t / L[:, None]
        n = np.stack([-t[:, 1], t[:, 0]], axis=1) * self.side[:, None]
        c = np.minimum(self.width, 0.45 * L)
        cp = np.where(0.45 * L < self.width, 0.45, 0.0)
        return t, n, L, c, cp

    def corners(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """The flap's two outer corners (near ``a``, near ``b``), each (g, 2)."""
        t, n, _, c, _ = self.frame(a, b)
        d = self.width[:, None]
        return a + d * n + c[:, None] * t, b + d * n - c[:, None] * t

    def project(self, P: np.ndarray) -> np.ndarray:
        return self.project_energy(P)[0]

    def project_energy(self, P: np.ndarray) -> tuple[np.ndarray, float]:
        K = jit()
        if K is not None:
            out, off = K.flap(_c(P), self.idx, np.asarray(self.region, dtype=np.int64), self.width, self.side,
                              self.regions.a, self.regions.b, self.regions.reflex, self.regions.n_reflex)
            return out, float(np.dot(self.weight, off))
        a, b = P[self.idx[:, 0], :2], P[self.idx[:, 1], :2]
        out = np.zeros((self.size, 2, 3))
        out[:, 0, :2], out[:, 1, :2] = a, b
        r2 = np.zeros(self.size)
        fa, fb = self.corners(a, b)
        r = []
        for f in (fa, fb):
            rr = np.zeros_like(f)
            o = ~self.regions.contains(f, self.region)
            if o.any():
                c, _ = self.regions.closest_boundary(f[o], self.region[o])
                rr[o] = f[o] - c
            r.append(rr)
            r2 += np.sum(rr * rr, axis=1)
        na, nb, p2 = self._notches(a, b)
        if not r2.any() and not p2.any():
            return out, 0.0
        # corner Jacobians: t = (b - a) / L, n = s R t; d t / d b = (I - t t^T) / L
        t, _, L, c, cp = self.frame(a, b)
        Pt = np.eye(2) - t[:, :, None] * t[:, None, :]
        Rm = np.array([[0.0, -1.0], [1.0, 0.0]])
        d = self.width
        sR = self.side[:, None, None] * Rm
        I2 = np.eye(2)
        tt = t[:, :, None] * t[:, None, :]
        Qp = np.matmul(d[:, None, None] * sR + c[:, None, None] * I2, Pt) / L[:, None, None]  # d(dn + ct)/db
        Qm = np.matmul(d[:, None, None] * sR - c[:, None, None] * I2, Pt) / L[:, None, None]  # d(dn - ct)/db
        J0b = Qp + cp[:, None, None] * tt
        J0a = I2 - J0b
        J1b = I2 + Qm - cp[:, None, None] * tt
        J1a = -(Qm - cp[:, None, None] * tt)
        ga = np.einsum("gki,gk->gi", J0a, r[0]) + np.einsum("gki,gk->gi", J1a, r[1]) + na
        gb = np.einsum("gki,gk->gi", J0b, r[0]) + np.einsum("gki,gk->gi", J1b, r[1]) + nb
        out[:, 0, :2] -= ga
        out[:, 1, :2] -= gb
        off = r2 + p2 - np.sum(ga * ga, axis=1) - np.sum(gb * gb, axis=1)
        return out, float(np.dot(self.weight, off))

    def _notches(self, a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Notch corners inside the flaps: half the gradient of their squared depths with
        respect to ``a`` and ``b`` ((g, 2) each) and the squared depths summed (g,)."""
        g = self.size
        ga, gb, p2 = np.zeros((g, 2)), np.zeros((g, 2)), np.zeros(g)
        reg = np.asarray(self.region, dtype=np.int64)
        nr = self.regions.n_reflex[reg]
        if not nr.any():
            return ga, gb, p2
        t, n, L, c, cp = self.frame(a, b)
        s = self.side
        d = self.width
        rho = np.sqrt(c * c + d * d)
        for k in range(int(nr.max())):
            v = self.regions.reflex[reg, k] - a
            h = np.sum(v * n, axis=1)  # depth into the flap from its edge
            q = np.sum(v * t, axis=1)  # position along the edge
            s0 = (d * q - c * h) / rho  # inside the chamfered sides
            s1 = (d * (L - q) - c * h) / rho
            e = d - h  # below the outer edge
            live = (k < nr) & (h > 0.0) & (e > 0.0) & (s0 > 0.0) & (s1 > 0.0)
            if not live.any():
                continue
            # d/db: dt/db = Pt / L (Pt = I - t t^T), so dq/db = Pt v / L, dh/db = Pt (sR)^T v / L
            Ptv = v - q[:, None] * t
            Rv = np.stack([v[:, 1], -v[:, 0]], axis=1) * s[:, None]  # (sR)^T v
            PtRv = Rv - np.sum(Rv * t, axis=1)[:, None] * t
            dq_b, dh_b, dL_b = Ptv / L[:, None], PtRv / L[:, None], t
            pen = np.minimum(e, np.minimum(s0, s1))
            which = np.where(e <= np.minimum(s0, s1), 0, np.where(s0 <= s1, 1, 2))
            for dq, dh, dL, gg in ((-t - dq_b, -n - dh_b, -t, ga), (dq_b, dh_b, dL_b, gb)):
                dc = cp[:, None] * dL
                drho = (c / rho)[:, None] * dc
                d0 = (d[:, None] * dq - h[:, None] * dc - c[:, None] * dh - s0[:, None] * drho) / rho[:, None]
                d1 = (d[:, None] * (dL - dq) - h[:, None] * dc - c[:, None] * dh - s1[:, None] * drho) / rho[:, None]
                dp = np.where((which == 0)[:, None], -dh, np.where((which == 1)[:, None], d0, d1))
                gg += np.where(live[:, None], pen[:, None] * dp, 0.0)
            p2 += np.where(live, pen * pen, 0.0)
        return ga, gb, p2


@dataclass
class EdgeMatch(GoalGroup):
    """Pattern edges ``(a0, a1)`` and ``(b0, b1)`` of two neighbours have equal length."""

    def default_operator(self, k: int) -> np.ndarray:
        A = np.zeros((4, 4))
        A[:2, :2] = centring(2)
        A[2:, 2:] = centring(2)
        return A

    def project(self, P: np.ndarray) -> np.ndarray:
        K = jit()
        if K is not None:
            return K.edge_match(_c(P), self.idx)
        D = self.apply(P)  # (g, 4, 3): ±half edge vectors
        la = 2.0 * np.linalg.norm(D[:, 0], axis=1)
        lb = 2.0 * np.linalg.norm(D[:, 2], axis=1)
        L = 0.5 * (la + lb)
        out = D.copy()
        out[:, :2] *= (L / np.maximum(la, 1e-300))[:, None, None]
        out[:, 2:] *= (L / np.maximum(lb, 1e-300))[:, None, None]
        return out


@dataclass
class LineRatio(GoalGroup):
    """Point ``m`` lies on segment ``a → b`` at length ratio ``ratio``: ``m = (1-r) a + r b``.

    Linear (``A = [-(1-r), 1, -r]`` per member, projection 0): it keeps a fold end on its
    outline edge where the grouping set it (the staggering mid-point).
    """

    ratio: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        r = np.atleast_1d(np.asarray(self.ratio, dtype=float))
        g = np.atleast_2d(np.asarray(self.idx)).shape[0]
        r = np.broadcast_to(r, (g,))
        A = np.zeros((g, 1, 3))
        A[:, 0, 0] = -(1.0 - r)
        A[:, 0, 1] = 1.0
        A[:, 0, 2] = -r
        self.A = A
        self.ratio = r.copy()
        super().__post_init__()

    def project(self, P: np.ndarray) -> np.ndarray:
        return np.zeros((self.size, 1, 3))
