"""Target surfaces: NURBS evaluation (points, normals, curvatures), Rhino import, presets.

Evaluation is vectorised numpy: the B-spline basis and its first two derivatives are
built as dense ``(m, n)`` matrices for ``m`` parameter values (Cox-de Boor recursion, The
NURBS Book, Piegl & Tiller, eq. 2.5 and 2.9), the rational surface and its derivatives
follow from the homogeneous form (ibid. eq. 4.20), and the curvatures from the first and
second fundamental forms (do Carmo, *Differential Geometry of Curves and Surfaces* §3.3).

Parameters are normalised: every surface is evaluated on ``(u, v) in [0, 1]^2`` whatever
its knot domain.  :class:`SpanSurface` re-labels ``(u, v)`` as ``(a, b)`` = (along the span,
across it) for a scene's span direction.

Presets (all in m): ``arch`` (circular barrel arch, exact rational quadratic, chord 1.5 m; two linear
supports), ``canopy`` (double-curved anticlastic cantilever with unequal edge lengths; one
linear support), ``saddle`` (hyperbolic paraboloid; two curved supports), ``vault3``
(synclastic vault; three supports).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from twin.errors import DesignError
from twin.records.design import NurbsData

__all__ = ["NurbsSurface", "SpanSurface", "PRESETS", "preset", "load_3dm", "bernstein_knots"]


def bernstein_knots(degree: int, n: int | None = None) -> tuple[float, ...]:
    """A clamped uniform knot vector for ``n`` control points (default ``degree + 1``)."""
    n = degree + 1 if n is None else n
    inner = np.linspace(0.0, 1.0, n - degree + 1)[1:-1]
    return tuple([0.0] * (degree + 1) + [float(x) for x in inner] + [1.0] * (degree + 1))


def _basis(knots: np.ndarray, p: int, n: int, t: np.ndarray, nder: int = 2) -> list[np.ndarray]:
    """Dense B-spline basis ``N_{i,p}(t)`` and derivatives up to ``nder``: list of (m, n)."""
    t = np.asarray(t, dtype=float)
    nk = len(knots)
    # degree 0: half-open spans, the last non-empty span closed at its right end
    N0 = ((knots[None, :-1] <= t[:, None]) & (t[:, None] < knots[None, 1:])).astype(float)
    last = np.nonzero(knots[:-1] < knots[1:])[0][-1]
    at_end = t >= knots[last + 1]
    N0[at_end, :] = 0.0
    N0[at_end, last] = 1.0
    # table[d][k] = k-th derivative of the degree-d basis, shape (m, nk - 1 - d)
    table = [[N0] + [np.zeros_like(N0)] * nder]
    for d in range(1, p + 1):
        prev = table[-1]
        cnt = nk - 1 - d
        left_den = knots[d:d + cnt] - knots[:cnt]
        right_den = knots[d + 1:d + 1 + cnt] - knots[1:1 + cnt]
        with np.errstate(divide="ignore", invalid="ignore"):
            a = np.where(left_den > 0, 1.0 / np.where(left_den > 0, left_den, 1.0), 0.0)
            b = np.where(right_den > 0, 1.0 / np.where(right_den > 0, right_den, 1.0), 0.0)
        tl = (t[:, None] - knots[None, :cnt]) * a[None, :]
        tr = (knots[None, d + 1:d + 1 + cnt] - t[:, None]) * b[None, :]
        cur = [tl * prev[0][:, :cnt] + tr * prev[0][:, 1:cnt + 1]]
        for k in range(1, nder + 1):
            # derivative of the degree-d basis from the (k-1)-th derivative of degree d-1
            cur.append(d * (a[None, :] * prev[k - 1][:, :cnt] - b[None, :] * prev[k - 1][:, 1:cnt + 1]))
        table.append(cur)
    return [table[p][k][:, :n] for k in range(nder + 1)]


class NurbsSurface:
    """A NURBS surface evaluated on normalised parameters ``(u, v) in [0, 1]^2``."""

    def __init__(self, data: NurbsData, name: str = ""):
        self.data = data
        self.name = name
        self.p, self.q = (int(d) for d in data.degree)
        self.P = np.asarray(data.control_points, dtype=float)
        if self.P.ndim != 3 or self.P.shape[2] != 3:
            raise DesignError(f"surface {name!r}: control points must have shape (n_u, n_v, 3), got {self.P.shape}")
        nu, nv = self.P.shape[:2]
        self.W = np.ones((nu, nv)) if data.weights is None else np.asarray(data.weights, dtype=float)
        self.ku = np.asarray(data.knots_u, dtype=float)
        self.kv = np.asarray(data.knots_v, dtype=float)
        if len(self.ku) != nu + self.p + 1 or len(self.kv) != nv + self.q + 1:
            raise DesignError(
                f"surface {name!r}: knot vectors of length {len(self.ku)}/{len(self.kv)} do not fit "
                f"{nu}x{nv} control points of degree {self.p}/{self.q} (need {nu + self.p + 1}/{nv + self.q + 1})"
            )
        if self.W.shape != (nu, nv) or np.any(self.W <= 0) or not np.all(np.isfinite(self.P)):
            raise DesignError(f"surface {name!r}: weights must be positive, shape {(nu, nv)}, points finite")
        if np.any(np.diff(self.ku) < 0) or np.any(np.diff(self.kv) < 0):
            raise DesignError(f"surface {name!r}: knot vectors must not decrease")
        self.Pw = np.concatenate([self.P * self.W[..., None], self.W[..., None]], axis=2)  # (nu, nv, 4)
        self.dom_u = (self.ku[self.p], self.ku[nu])
        self.dom_v = (self.kv[self.q], self.kv[nv])

    # -- evaluation ----------------------------------------------------------------------
    def derivatives(self, u, v) -> dict[str, np.ndarray]:
        """Point and derivatives at parameters ``u, v`` (arrays of one shape ``s``).

        Returns ``{"S", "Su", "Sv", "Suu", "Suv", "Svv"}``, each of shape ``s + (3,)``, with
        derivatives taken with respect to the *normalised* parameters.
        """
        u = np.asarray(u, dtype=float)
        v = np.asarray(v, dtype=float)
        shape = np.broadcast(u, v).shape
        uu = np.clip(np.broadcast_to(u, shape).ravel(), 0.0, 1.0)
        vv = np.clip(np.broadcast_to(v, shape).ravel(), 0.0, 1.0)
        su = self.dom_u[1] - self.dom_u[0]
        sv = self.dom_v[1] - self.dom_v[0]
        Nu = _basis(self.ku, self.p, self.P.shape[0], self.dom_u[0] + su * uu)
        Nv = _basis(self.kv, self.q, self.P.shape[1], self.dom_v[0] + sv * vv)
        Nu = [Nu[0], Nu[1] * su, Nu[2] * su * su]
        Nv = [Nv[0], Nv[1] * sv, Nv[2] * sv * sv]

        nu_, nv_ = self.Pw.shape[:2]
        flat = self.Pw.reshape(nu_, nv_ * 4)
        rows = [(Nu[i] @ flat).reshape(-1, nv_, 4) for i in range(3)]

        def h(i, j):  # homogeneous derivative d^i/du^i d^j/dv^j, shape (m, 4)
            return np.sum(rows[i] * Nv[j][:, :, None], axis=1)

        A = {(i, j): h(i, j) for i, j in ((0, 0), (1, 0), (0, 1), (2, 0), (1, 1), (0, 2))}
        w = {k: a[:, 3:4] for k, a in A.items()}
        a = {k: a[:, :3] for k, a in A.items()}
        S = a[0, 0] / w[0, 0]
        Su = (a[1, 0] - w[1, 0] * S) / w[0, 0]
        Sv = (a[0, 1] - w[0, 1] * S) / w[0, 0]
        Suu = (a[2, 0] - 2 * w[1, 0] * Su - w[2, 0] * S) / w[0, 0]
        Svv = (a[0, 2] - 2 * w[0, 1] * Sv - w[0, 2] * S) / w[0, 0]
        Suv = (a[1, 1] - w[1, 0] * Sv - w[0, 1] * Su - w[1, 1] * S) / w[0, 0]
        out = {"S": S, "Su": Su, "Sv": Sv, "Suu": Suu, "Suv": Suv, "Svv": Svv}
        return {k: x.reshape(shape + (3,)) for k, x in out.items()}

    def points(self, u, v) -> np.ndarray:
        """Surface points, shape ``broadcast(u, v).shape + (3,)`` (m)."""
        return self.derivatives(u, v)["S"]

    def normals(self, u, v) -> np.ndarray:
        """Unit normals ``Su x Sv / |Su x Sv|``, shape ``s + (3,)``."""
        d = self.derivatives(u, v)
        n = np.cross(d["Su"], d["Sv"])
        return n / np.linalg.norm(n, axis=-1, keepdims=True)

    def curvatures(self, u, v) -> dict[str, np.ndarray]:
        """Curvatures (1/m) from the fundamental forms, signed by :meth:`normals`.

        Returns ``{"K": Gaussian, "H": mean, "k1", "k2": principal (k1 >= k2),
        "ku": normal curvature along u, "kv": along v}``, each of shape ``s``.
        """
        d = self.derivatives(u, v)
        n = np.cross(d["Su"], d["Sv"])
        n = n / np.linalg.norm(n, axis=-1, keepdims=True)
        E = np.sum(d["Su"] ** 2, -1)
        F = np.sum(d["Su"] * d["Sv"], -1)
        G = np.sum(d["Sv"] ** 2, -1)
        L = np.sum(d["Suu"] * n, -1)
        M = np.sum(d["Suv"] * n, -1)
        N = np.sum(d["Svv"] * n, -1)
        den = E * G - F * F
        K = (L * N - M * M) / den
        H = (E * N - 2 * F * M + G * L) / (2 * den)
        disc = np.sqrt(np.maximum(H * H - K, 0.0))
        return {"K": K, "H": H, "k1": H + disc, "k2": H - disc, "ku": L / E, "kv": N / G}

    def area(self, n: int = 64) -> float:
        """Surface area by Gauss-Legendre quadrature on an ``n x n`` grid (m^2)."""
        x, w = np.polynomial.legendre.leggauss(n)
        x = 0.5 * (x + 1)
        w = 0.5 * w
        U, V = np.meshgrid(x, x, indexing="ij")
        d = self.derivatives(U, V)
        jac = np.linalg.norm(np.cross(d["Su"], d["Sv"]), axis=-1)
        return float(np.einsum("i,ij,j->", w, jac, w))


@dataclass
class SpanSurface:
    """A surface seen in span coordinates: ``a`` along the span from its start, ``b`` across.

    Attributes:
        surface: the NURBS surface.
        span: ``"u"`` or ``"v"``.
        flip: ``a = 1 - u`` (or ``1 - v``): the span starts at the ``u1``/``v1`` edge.
    """

    surface: NurbsSurface
    span: str = "u"
    flip: bool = False

    def uv(self, a, b) -> tuple[np.ndarray, np.ndarray]:
        a = np.asarray(a, dtype=float)
        b = np.asarray(b, dtype=float)
        if self.flip:
            a = 1.0 - a
        return (a, b) if self.span == "u" else (b, a)

    def points(self, a, b) -> np.ndarray:
        return self.surface.points(*self.uv(a, b))

    def normals(self, a, b) -> np.ndarray:
        return self.surface.normals(*self.uv(a, b))

    def curvatures(self, a, b) -> dict[str, np.ndarray]:
        c = self.surface.curvatures(*self.uv(a, b))
        if self.span == "v":
            c["ku"], c["kv"] = c["kv"], c["ku"]
        c["ka"], c["kb"] = c.pop("ku"), c.pop("kv")
        return c

    def edge_of(self, a, b) -> list[str]:
        """Names of the surface edges (``u0`` ...) the span point ``(a, b)`` lies on."""
        u, v = self.uv(a, b)
        out = []
        for name, val in (("u0", u), ("u1", 1 - u), ("v0", v), ("v1", 1 - v)):
            if abs(float(val)) < 1e-9:
                out.append(name)
        return out


# -- presets -------------------------------------------------------------------------------

def _arch() -> NurbsData:
    """Barrel arch: a circular arc of 120 degrees, chord 1.5 m, extruded 0.8 m along y.

    One rational quadratic segment in u (weights 1, cos 60°, 1) is an exact circle of
    radius R = 0.75 / sin 60° = 0.866 m; degree 1 in v.  Sized for the ``arch-60`` stock
    (about 4.6 m^2 of small sheets).
    """
    half = np.pi / 3
    c = 0.75  # half chord
    R = c / np.sin(half)
    zc = -R * np.cos(half)  # circle centre below the springing line
    p0 = (-c, 0.0)
    p2 = (c, 0.0)
    p1 = (0.0, zc + R / np.cos(half))  # tangents' intersection
    w1 = np.cos(half)
    ys = (0.0, 0.8)
    cps = tuple(tuple((x, y, z) for y in ys) for (x, z) in (p0, p1, p2))
    return NurbsData((2, 1), bernstein_knots(2), bernstein_knots(1), cps, ((1.0, 1.0), (w1, w1), (1.0, 1.0)))


def _canopy() -> NurbsData:
    """Cantilever canopy: support edge u = 0 (3.0 m wide, y in [0, 3]), free tip at u = 1.

    Edge lengths differ: the side v = 0 reaches 1.75 m out, the side v = 1 reaches 2.25 m, the
    tip edge is 4.2 m wide (plan trapezoid).  Along the span it rises and curls (convex up),
    across it sags (anticlastic), cubic x quadratic B-spline.
    """
    nu, nv = 4, 3
    cps = []
    for i in range(nu):
        s = i / (nu - 1)
        row = []
        for j in range(nv):
            c = j / (nv - 1)
            reach = 1.75 + 0.5 * c  # unequal edge lengths
            x = s * reach
            y = -0.6 * s + c * (3.0 + 1.2 * s)  # widens from 3.0 m to 4.2 m
            z = 2.6 + 0.55 * np.sin(np.pi * 0.8 * s) - 0.25 * s * s  # rises, then curls down
            z += 0.30 * s * (1 - (2 * c - 1) ** 2) * -1.0  # sag across the span: anticlastic
            row.append((float(x), float(y), float(z)))
        cps.append(tuple(row))
    return NurbsData((3, 2), bernstein_knots(3, nu), bernstein_knots(2, nv), tuple(cps))


def _saddle() -> NurbsData:
    """Hyperbolic paraboloid z = 2.5 + 0.6 (x/2)^2 - 0.6 (y/2)^2 over [-2, 2]^2 (quadratic Bezier).

    Supports on the curved edges v = 0 and v = 1 (y = -2 and y = 2); the span runs along v.
    """
    xs = (-2.0, 0.0, 2.0)
    cps = []
    for x in xs:
        row = []
        for y in xs:
            # control net of z = c1 x^2 - c2 y^2: the middle control value is -f(2)
            zx = 0.6 if x != 0 else -0.6
            zy = 0.6 if y != 0 else -0.6
            row.append((x, y, 2.5 + zx - zy))
        cps.append(tuple(row))
    return NurbsData((2, 2), bernstein_knots(2), bernstein_knots(2), tuple(cps))


def _vault3() -> NurbsData:
    """Synclastic vault (elliptic paraboloid cap) over a 4.0 x 3.0 m plan:
    z = 2.0 - 0.25 (x - 2)^2 - 0.12 (y - 3)^2 (quadratic Bezier; highest at the open edge y = 3).

    Supports on u = 0, u = 1 and v = 0 (the edges x = 0, x = 4, y = 0); the span runs along u.
    """
    fx = (-1.0, 1.0, -1.0)  # Bernstein coefficients of -0.25 (x - 2)^2 on x in {0, 2, 4}
    gy = (-1.08, 0.0, 0.0)  # ... of -0.12 (y - 3)^2 on y in {0, 1.5, 3}
    cps = tuple(
        tuple((x, y, 2.0 + fx[i] + gy[j]) for j, y in enumerate((0.0, 1.5, 3.0)))
        for i, x in enumerate((0.0, 2.0, 4.0))
    )
    return NurbsData((2, 2), bernstein_knots(2), bernstein_knots(2), cps)


PRESETS = {"arch": _arch, "canopy": _canopy, "saddle": _saddle, "vault3": _vault3}


def preset(name: str) -> NurbsData:
    """The built-in surface ``name``; an unknown name raises :class:`DesignError`."""
    try:
        return PRESETS[name]()
    except KeyError:
        raise DesignError(f"unknown surface preset {name!r}; valid presets are {', '.join(PRESETS)}") from None


def load_3dm(path: str | Path, index: int = 0) -> NurbsData:
    """The ``index``-th NURBS surface (or Brep face) of a Rhino ``.3dm`` file, as :class:`NurbsData`.

    Rhino stores ``n + p - 1`` knots per direction (no end duplicates); they are padded here.
    Control points come back from rhino3dm in homogeneous form ``(w x, w y, w z, w)``.
    """
    import rhino3dm

    path = Path(path)
    if not path.is_file():
        raise DesignError(f"{path}: no such .3dm file")
    model = rhino3dm.File3dm.Read(str(path))
    if model is None:
        raise DesignError(f"{path}: not a readable Rhino .3dm file")
    found = []
    for obj in model.Objects:
        g = obj.Geometry
        if isinstance(g, rhino3dm.Brep):
            found.extend(f.UnderlyingSurface() for f in g.Faces)
        elif isinstance(g, rhino3dm.Surface):
            found.append(g)
    if len(found) <= index:
        raise DesignError(f"{path}: has {len(found)} surface(s); surface index {index} does not exist")
    s = found[index]
    ns = s if isinstance(s, rhino3dm.NurbsSurface) else s.ToNurbsSurface()
    if ns is None:
        raise DesignError(f"{path}: surface {index} cannot be converted to NURBS")
    nu, nv = ns.Points.CountU, ns.Points.CountV
    pu, pv = ns.Degree(0), ns.Degree(1)
    ku = [ns.KnotsU[i] for i in range(len(ns.KnotsU))]
    kv = [ns.KnotsV[i] for i in range(len(ns.KnotsV))]
    ku = [ku[0]] + ku + [ku[-1]]
    kv = [kv[0]] + kv + [kv[-1]]
    cps, ws = [], []
    for i in range(nu):
        row, wrow = [], []
        for j in range(nv):
            p = ns.Points[i, j]
            w = float(p.W) if ns.IsRational else 1.0
            if ns.IsRational:
                row.append((p.X / w, p.Y / w, p.Z / w))
            else:
                row.append((float(p.X), float(p.Y), float(p.Z)))
            wrow.append(w)
        cps.append(tuple(row))
        ws.append(tuple(wrow))
    return NurbsData((pu, pv), tuple(ku), tuple(kv), tuple(cps), tuple(ws) if ns.IsRational else None)
