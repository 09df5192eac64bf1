"""Goals for form-finding: each goal type with its projection operator, grouped and vectorised.

A goal group acts on ``g`` members, each a fixed-size set of ``k`` point indices into the
solver's point array ``P`` (shape ``(N, 3)``, metres).  Member ``m`` has the quadratic energy

    E_m = w_m * || A_m @ P[idx[m]] - p_m ||^2 ,

where ``A_m`` (shape ``(r, k)``) is the goal's *differential* operator (identity for
closeness-type goals, the centring matrix ``I - 1/k`` for shape goals, a fixed row for
linear goals) and ``p_m`` (shape ``(r, 3)``) is the *projection* of the current points onto
the goal's constraint set, expressed in the same differential coordinates.  This is the
form of ShapeOp / Projective Dynamics (Bouaziz et al. 2012, 2014): the global matrix
``sum_m w_m S_m^T A_m^T A_m S_m`` is constant, only the projections change.  Every goal's
:meth:`GoalGroup.project` works on all members at once (numpy batched linear algebra), so
the local step is one vectorised call per goal type.

The 2D goals (:mod:`.goals2d`, also importable from here) act on *pattern points*: the flat
pattern of a piece lives in the piece's own frame as points with ``z = 0``; every 2D
projection keeps ``z = 0``.

Goal types (the paper's Kangaroo2 goals, see ../shared/paper.txt, "Form-finding"):

=====================  ====  =========================================================
class                  k     what it asks
=====================  ====  =========================================================
:class:`Closeness`     1     a point stays at a given position (soft anchor)
:class:`OnLine`        1     a 3D point stays on a line (a support it may slide along)
:class:`PullToSurface` 1     a 3D point lies on the target surface (+ offset · normal)
:class:`Planarity`     k     a face's vertices lie in one plane
:class:`Isometry`      2k    a 3D face is a rigid image of its flat pattern (sheet does
                             not stretch); projects 3D face and pattern to a consensus
:class:`FoldAngle`     4     bend angle at a fold reaches its target (signed: + mountain;
                             its energy is its own, see the class)
:class:`MountainValley` 4    a fold bends the assigned way (inequality)
:class:`Straightness`  3     three consecutive polyline points at 180° (smooth corrugation)
(the 2D goals)         –     InsideRegion, Usage, FlapInside, EdgeMatch, LineRatio: the
                             table in :mod:`.goals2d`
=====================  ====  =========================================================

Angles are bend angles: 0 flat, positive a mountain (the ridge points along the faces'
normals), negative a valley.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

import numpy as np

__all__ = [
    "GoalGroup",
    "Closeness",
    "PullToSurface",
    "OnLine",
    "Planarity",
    "Isometry",
    "FoldAngle",
    "MountainValley",
    "Straightness",
    "InsideRegion",
    "Usage",
    "EdgeMatch",
    "FlapInside",
    "LineRatio",
    "centring",
    "signed_fold_angle",
    "fold_gradient",
    "Regions",
]


def centring(k: int) -> np.ndarray:
    """The ``(k, k)`` centring matrix ``I - 1/k`` (removes the mean of k points)."""
    return np.eye(k) - np.full((k, k), 1.0 / k)


def _unit(v: np.ndarray, eps: float = 1e-300) -> np.ndarray:
    n = np.sqrt(np.sum(v * v, axis=-1, keepdims=True))
    return v / np.maximum(n, eps)


def _dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    return np.sum(a * b, axis=-1)


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Cross product over the last axis (size 3), without ``np.cross``'s axis shuffling."""
    out = np.empty(np.broadcast_shapes(a.shape, b.shape))
    out[..., 0] = a[..., 1] * b[..., 2] - a[..., 2] * b[..., 1]
    out[..., 1] = a[..., 2] * b[..., 0] - a[..., 0] * b[..., 2]
    out[..., 2] = a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]
    return out


_JIT: dict = {}


def jit():
    """The compiled projections (:mod:`.kernels`), or ``None`` where numba is missing, off
    (``TWIN_FORMFIND_JIT=0``) or switched off by :func:`set_jit`: then numpy does them."""
    if "k" not in _JIT:
        try:
            from twin.design.formfind import kernels

            _JIT["k"] = kernels if kernels.ENABLED else None
        except ImportError:  # pragma: no cover - numba is a dependency
            _JIT["k"] = None
    return _JIT["k"]


def set_jit(enabled: bool) -> None:
    """Use the compiled projections (``True``, where available) or the numpy reference."""
    _JIT.clear()
    if not enabled:
        _JIT["k"] = None


def _c(P: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(P, dtype=float)


def sym3_eigvec(C: np.ndarray, which: str) -> np.ndarray:
    """Unit eigenvector of the smallest (``"min"``) or largest (``"max"``) eigenvalue of
    symmetric 3×3 matrices ``C`` (g, 3, 3), closed form (trigonometric eigenvalues, Smith
    1961, then the widest cross product of two rows of ``C - λI``); ~10× faster than a
    batched ``eigh`` on small matrices.  Falls back to ``eigh`` where the eigenvalue is
    not well separated."""
    a, b, c = C[:, 0, 0], C[:, 1, 1], C[:, 2, 2]
    d, e, f = C[:, 0, 1], C[:, 1, 2], C[:, 0, 2]
    q = (a + b + c) / 3.0
    p1 = d * d + e * e + f * f
    p2 = (a - q) ** 2 + (b - q) ** 2 + (c - q) ** 2 + 2.0 * p1
    p = np.sqrt(p2 / 6.0)
    ps = np.where(p > 0, p, 1.0)
    Bm = (C - q[:, None, None] * np.eye(3)) / ps[:, None, None]
    detB = (Bm[:, 0, 0] * (Bm[:, 1, 1] * Bm[:, 2, 2] - Bm[:, 1, 2] * Bm[:, 2, 1])
            - Bm[:, 0, 1] * (Bm[:, 1, 0] * Bm[:, 2, 2] - Bm[:, 1, 2] * Bm[:, 2, 0])
            + Bm[:, 0, 2] * (Bm[:, 1, 0] * Bm[:, 2, 1] - Bm[:, 1, 1] * Bm[:, 2, 0]))
    phi = np.arccos(np.clip(detB / 2.0, -1.0, 1.0)) / 3.0
    lmax = q + 2.0 * p * np.cos(phi)
    lmin = q + 2.0 * p * np.cos(phi + 2.0 * np.pi / 3.0)
    lam = lmin if which == "min" else lmax
    M = C - lam[:, None, None] * np.eye(3)
    r0, r1, r2 = M[:, 0], M[:, 1], M[:, 2]
    cands = np.stack([_cross(r0, r1), _cross(r0, r2), _cross(r1, r2)], axis=1)
    nn = np.sum(cands * cands, axis=2)
    k = np.argmax(nn, axis=1)
    g = np.arange(len(C))
    v = cands[g, k]
    nv = np.sqrt(nn[g, k])
    lmid = 3.0 * q - lmax - lmin
    gap = np.minimum(np.abs(lam - lmid), np.abs(lmax - lmin))
    scale = np.maximum(np.abs(lmax), 1e-300)
    bad = (nv <= 1e-12 * scale**2) | (gap <= 1e-6 * scale) | ~np.isfinite(nv)
    out = v / np.where(nv > 0, nv, 1.0)[:, None]
    if np.any(bad):
        _, vec = np.linalg.eigh(C[bad])
        out[bad] = vec[:, :, 0] if which == "min" else vec[:, :, 2]
    return out


@dataclass
class GoalGroup:
    """``g`` members of one goal type.

    Attributes:
        idx: point indices, shape ``(g, k)``, int.
        weight: goal strengths, shape ``(g,)`` (1/m^2-free: energies are w·m^2).
        A: differential operator, shape ``(r, k)`` shared or ``(g, r, k)`` per member.
    """

    idx: np.ndarray
    weight: np.ndarray
    A: np.ndarray = field(default=None)  # type: ignore[assignment]
    name: str = ""

    def __post_init__(self) -> None:
        self.idx = np.ascontiguousarray(np.atleast_2d(np.asarray(self.idx, dtype=np.int64)))
        g, k = self.idx.shape
        w = np.asarray(self.weight, dtype=float)
        self.weight = np.broadcast_to(w, (g,)).astype(float).copy()
        if self.A is None:
            self.A = self.default_operator(k)
        self.A = np.asarray(self.A, dtype=float)
        if not self.name:
            self.name = type(self).__name__

    @property
    def size(self) -> int:
        return int(self.idx.shape[0])

    def default_operator(self, k: int) -> np.ndarray:
        return centring(k)

    def operator(self) -> np.ndarray:
        """``A`` broadcast to ``(g, r, k)``."""
        g, k = self.idx.shape
        if self.A.ndim == 2:
            return np.broadcast_to(self.A, (g,) + self.A.shape)
        return self.A

    def apply(self, P: np.ndarray) -> np.ndarray:
        """``A_m @ P[idx[m]]`` for every member, shape ``(g, r, 3)``."""
        return np.matmul(self.A, P[self.idx])

    def project(self, P: np.ndarray) -> np.ndarray:
        """Projection ``p`` of the current points, shape ``(g, r, 3)``."""
        raise NotImplementedError

    def project_energy(self, P: np.ndarray) -> tuple[np.ndarray, float]:
        """``(p, offset)``: the projection and what the group's energy exceeds
        ``sum w ||A x - p||^2`` by (0 for a true closest-point projection; see
        :class:`FoldAngle` for a goal whose energy is its own)."""
        return self.project(P), 0.0

    def residual(self, P: np.ndarray) -> np.ndarray:
        """Per-member distance ``||A x - p||`` (m), shape ``(g,)``."""
        d = self.apply(P) - self.project(P)
        return np.sqrt(np.sum(d * d, axis=(1, 2)))


# --------------------------------------------------------------------------- closeness type


@dataclass
class Closeness(GoalGroup):
    """Point ``idx[m, 0]`` stays at ``target[m]`` (m, shape ``(g, 3)``)."""

    target: np.ndarray = None  # type: ignore[assignment]

    def default_operator(self, k: int) -> np.ndarray:
        return np.eye(k)

    def project(self, P: np.ndarray) -> np.ndarray:
        return np.asarray(self.target, dtype=float).reshape(-1, 1, 3)


@dataclass
class OnLine(GoalGroup):
    """Point ``idx[m, 0]`` stays on the line through ``origin[m]`` along unit ``direction[m]``
    (both (g, 3)): a support that holds a vertex but lets it slide along the support line."""

    origin: np.ndarray = None  # type: ignore[assignment]
    direction: np.ndarray = None  # type: ignore[assignment]

    def default_operator(self, k: int) -> np.ndarray:
        return np.eye(k)

    def project(self, P: np.ndarray) -> np.ndarray:
        o = np.asarray(self.origin, dtype=float)
        d = _unit(np.asarray(self.direction, dtype=float))
        x = P[self.idx[:, 0]]
        return (o + _dot(x - o, d)[:, None] * d)[:, None, :]


@dataclass
class PullToSurface(GoalGroup):
    """3D point lies on the target surface, shifted by ``offset`` (m, ``(g,)``) along its normal.

    ``closest_point(points (n, 3)) -> (points (n, 3), unit normals (n, 3))`` is the target
    surface's closest-point query (the surface module's, or a sampled mesh's).  Corrugation
    ridges take ``+h/2`` and valleys ``-h/2`` so the shell's mid-surface is the target.
    """

    closest_point: Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]] = None  # type: ignore[assignment]
    offset: np.ndarray = None  # type: ignore[assignment]

    def default_operator(self, k: int) -> np.ndarray:
        return np.eye(k)

    def __post_init__(self) -> None:
        super().__post_init__()
        self.offset = np.zeros(self.size) if self.offset is None else np.broadcast_to(
            np.asarray(self.offset, dtype=float), (self.size,)).copy()

    def target(self, P: np.ndarray) -> np.ndarray:
        X = P[self.idx[:, 0]]
        if np.any(self.offset):
            # foot point of the offset surface: iterate once from the shifted point
            q, n = self.closest_point(X)
            return q + self.offset[:, None] * n
        q, _ = self.closest_point(X)
        return q

    def project(self, P: np.ndarray) -> np.ndarray:
        return self.target(P)[:, None, :]


# --------------------------------------------------------------------------- shape goals


@dataclass
class Planarity(GoalGroup):
    """The ``k`` vertices of a face lie in their least-squares plane (centred differential)."""

    def project(self, P: np.ndarray) -> np.ndarray:
        K = jit()
        if K is not None:
            return K.planarity(_c(P), self.idx)
        X = P[self.idx]
        C = X - X.mean(axis=1, keepdims=True)  # (g, k, 3) centred
        n = sym3_eigvec(np.matmul(C.transpose(0, 2, 1), C), "min")  # plane normal
        return C - _dot(C, n[:, None, :])[:, :, None] * n[:, None, :]


@dataclass
class Isometry(GoalGroup):
    """3D face ``idx[:, :k]`` is a rigid image of its flat pattern ``idx[:, k:]`` (z = 0).

    The projection finds the best rotation ``R`` (3×2, orthonormal columns) and the consensus
    flat shape ``U' = (C U + C X R) / 2``, then returns ``U' R^T`` for the 3D face and ``U'``
    for the pattern: the face stays isometric to what is cut from the sheet.  The closest
    such pair maximises ``tr(R^T M) + |C X R|^2 / 2`` (``M = (C X)^T C U``): Procrustes
    (``R`` the polar factor of ``M``) drops the second term, exact only for a planar face;
    one majorisation step ``R <- polar(S R + M)`` (``S = (C X)^T C X``; it never lowers the
    objective, which is convex in ``R``) takes the rest to below the finite-difference
    noise on steep canopy states (gradient against energy 1e-2 -> 2e-5 relative), so the
    gradient the solvers use is the energy's.
    """

    def default_operator(self, k2: int) -> np.ndarray:
        k = k2 // 2
        A = np.zeros((k2, k2))
        A[:k, :k] = centring(k)
        A[k:, k:] = centring(k)
        return A

    def project(self, P: np.ndarray) -> np.ndarray:
        K = jit()
        if K is None:
            return _isometry(P, self.idx)
        out, bad = K.isometry(_c(P), self.idx)
        if bad.any():  # near rank-deficient: the SVD path
            out[bad] = _isometry(P, self.idx[bad])
        return out


def _isometry(P: np.ndarray, idx: np.ndarray) -> np.ndarray:
    """The numpy :meth:`Isometry.project` of members ``idx`` (g, 2k)."""
    k = idx.shape[1] // 2
    X = P[idx[:, :k]]
    U = P[idx[:, k:], :2]
    CX = X - X.mean(axis=1, keepdims=True)
    CU = U - U.mean(axis=1, keepdims=True)
    M = np.matmul(CX.transpose(0, 2, 1), CU)  # (g, 3, 2)
    R = _polar32(M)  # (g, 3, 2), orthonormal columns: Procrustes
    R = _polar32(np.matmul(np.matmul(CX.transpose(0, 2, 1), CX), R) + M)  # one majorisation step
    Uc = 0.5 * (CU + np.matmul(CX, R))
    out = np.zeros((len(X), 2 * k, 3))
    out[:, :k, :] = np.matmul(Uc, R.transpose(0, 2, 1))
    out[:, k:, :2] = Uc
    return out


def _polar32(M: np.ndarray) -> np.ndarray:
    """Orthonormal polar factor ``R = M (M^T M)^(-1/2)`` of (g, 3, 2) matrices (closed form:
    the square root of an SPD 2×2 matrix S is ``(S + sqrt(det S) I) / sqrt(tr S + 2 sqrt(det S))``).
    Falls back to the SVD where ``M`` is near rank-deficient."""
    S = np.matmul(M.transpose(0, 2, 1), M)
    det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
    tr = S[:, 0, 0] + S[:, 1, 1]
    ok = det > 1e-12 * np.maximum(tr, 1e-300) ** 2
    sd = np.sqrt(np.where(ok, det, 1.0))
    t = np.sqrt(np.where(ok, tr + 2.0 * sd, 1.0))
    Q = (S + sd[:, None, None] * np.eye(2)) / t[:, None, None]  # sqrt(S)
    qdet = Q[:, 0, 0] * Q[:, 1, 1] - Q[:, 0, 1] * Q[:, 1, 0]
    Qi = np.empty_like(Q)
    Qi[:, 0, 0], Qi[:, 1, 1] = Q[:, 1, 1], Q[:, 0, 0]
    Qi[:, 0, 1], Qi[:, 1, 0] = -Q[:, 0, 1], -Q[:, 1, 0]
    Qi /= np.where(ok, qdet, 1.0)[:, None, None]
    R = np.matmul(M, Qi)
    if not np.all(ok):
        u, _, vt = np.linalg.svd(M[~ok], full_matrices=False)
        R[~ok] = u @ vt
    return R


def signed_fold_angle(xi: np.ndarray, xj: np.ndarray, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
    """Bend angle (rad) at hinge ``i→j`` between face A (wing ``a``) and face B (wing ``b``).

    Shapes ``(g, 3)`` each → ``(g,)``.  Face A is oriented so that ``i→j`` runs along its
    counter-clockwise boundary; its normal ``(xj-xi) × (xa-xi)`` points "up".  0 is flat,
    positive a mountain (B bends down, away from A's normal: the ridge points up), negative
    a valley.
    """
    e = _unit(xj - xi)
    ra = xa - xi
    ra = ra - _dot(ra, e)[:, None] * e
    rb = xb - xi
    rb = rb - _dot(rb, e)[:, None] * e
    u1 = _unit(ra)
    u2 = _cross(e, u1)
    return np.arctan2(-_dot(rb, u2), -_dot(rb, u1))


def fold_gradient(X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bend angle (:func:`signed_fold_angle`) of folds ``X`` (g, 4, 3) = ``(i, j, a, b)`` and
    its gradient with respect to the four points, ``(theta (g,), grad (g, 4, 3))`` (1/m).

    The wings: ``d theta / d x_a = -(e x h_a) / |h_a|^2``, ``d theta / d x_b = (e x h_b) /
    |h_b|^2`` (``e`` the unit hinge, ``h`` a wing's offset from the hinge line); the hinge
    ends take the wings' gradients weighted by where the wings project onto the hinge
    (``s = (x - x_i) . e / L``): ``d/dx_i = -(1 - s_a) g_a - (1 - s_b) g_b``, ``d/dx_j = -s_a
    g_a - s_b g_b`` (the dihedral-angle gradient of discrete shells, e.g. Grinspun et al.
    2003, "Discrete shells", SCA; Tamstorf & Grinspun 2013).  It sums to zero over the four
    points (a translation does not bend)."""
    xi, xj, xa, xb = X[:, 0], X[:, 1], X[:, 2], X[:, 3]
    e = xj - xi
    L2 = np.maximum(np.sum(e * e, axis=1), 1e-300)
    eu = e / np.sqrt(L2)[:, None]
    ra, rb = xa - xi, xb - xi
    sa = np.sum(ra * e, axis=1) / L2
    sb = np.sum(rb * e, axis=1) / L2
    ha = ra - sa[:, None] * e
    hb = rb - sb[:, None] * e
    ha2 = np.maximum(np.sum(ha * ha, axis=1), 1e-300)
    hb2 = np.maximum(np.sum(hb * hb, axis=1), 1e-300)
    u1 = ha / np.sqrt(ha2)[:, None]
    u2 = _cross(eu, u1)
    th = np.arctan2(-_dot(hb, u2), -_dot(hb, u1))
    ga = -_cross(eu, ha) / ha2[:, None]
    gb = _cross(eu, hb) / hb2[:, None]
    gi = -(1.0 - sa)[:, None] * ga - (1.0 - sb)[:, None] * gb
    gj = -sa[:, None] * ga - sb[:, None] * gb
    return th, np.stack([gi, gj, ga, gb], axis=1)


@dataclass
class FoldAngle(GoalGroup):
    """Four points ``(i, j, a, b)`` (hinge, wing of A, wing of B) reach bend angle ``angle`` (rad).

    The energy is ``w delta^2 / |grad theta|^2`` (``delta = angle - theta``): the squared
    distance of the four points to the set of the target angle, to first order (the
    Sampson distance); a fold whose wing has slid onto the hinge line, where the angle is
    ill-defined, carries almost none.  Its "projection" is the point that makes
    ``w (A x - p)`` exactly half the energy's gradient — the Gauss-Newton step onto the
    set, ``A x + delta grad theta / |grad theta|^2``, plus the term from ``|grad theta|``
    changing (a Hessian-vector product by a central difference of the gradient) — and
    :meth:`project_energy` reports the energy as the goal's own.  (The earlier projection,
    both wings rotated about the hinge by half the error each, was no closest point — the
    optimum splits the rotation by the wings' heights and moves the hinge too — and its
    gradient could point uphill: the line searches of steep canopy genomes failed on it,
    BENCHMARKS.md "Steep-web genomes".)
    """

    angle: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        super().__post_init__()
        self.angle = np.broadcast_to(np.asarray(self.angle, dtype=float), (self.size,)).copy()

    def current(self, P: np.ndarray) -> np.ndarray:
        X = P[self.idx]
        return signed_fold_angle(X[:, 0], X[:, 1], X[:, 2], X[:, 3])

    def target_angle(self, theta: np.ndarray) -> np.ndarray:
        return self.angle

    def project(self, P: np.ndarray) -> np.ndarray:
        return self.project_energy(P)[0]

    def project_energy(self, P: np.ndarray) -> tuple[np.ndarray, float]:
        K = jit()
        if K is not None:
            ineq = isinstance(self, MountainValley)
            out, off = K.fold(_c(P), self.idx, self.angle, self.sign if ineq else self.angle, ineq)
            return out, float(np.dot(self.weight, off))
        X = P[self.idx]
        theta, gr = fold_gradient(X)
        delta = self.target_angle(theta) - theta
        N = np.maximum(np.sum(gr * gr, axis=(1, 2)), 1e-300)
        # grad N = 2 H grad theta, H the Hessian of theta: a central difference along grad theta
        L = np.linalg.norm(X[:, 1] - X[:, 0], axis=1)
        t = (FOLD_FD * L / np.sqrt(N))[:, None, None]
        Hg = (fold_gradient(X + t * gr)[1] - fold_gradient(X - t * gr)[1]) / (2.0 * t)
        v = -(delta / N)[:, None, None] * gr - (delta * delta / (N * N))[:, None, None] * Hg  # grad E / 2w
        out = X - X.mean(axis=1, keepdims=True) - v
        off = delta * delta / N - np.sum(v * v, axis=(1, 2))
        return out, float(np.dot(self.weight, off))


#: the fold goals' difference step along ``grad theta``, relative to the hinge length
FOLD_FD = 1e-6


@dataclass
class MountainValley(FoldAngle):
    """Fold ``(i, j, a, b)`` bends the assigned way: ``sign`` +1 mountain, -1 valley.

    An inequality: a fold bent the wrong way is pulled toward flat (the energy of
    :class:`FoldAngle` with target 0), one bent the right way is left alone.  (``angle``
    is ignored; give ``sign``.)  The energy is continuously differentiable at flat.
    """

    sign: np.ndarray = None  # type: ignore[assignment]

    def __post_init__(self) -> None:
        if self.angle is None:
            self.angle = 0.0
        super().__post_init__()
        self.sign = np.broadcast_to(np.asarray(self.sign, dtype=float), (self.size,)).copy()

    def target_angle(self, theta: np.ndarray) -> np.ndarray:
        return np.where(theta * self.sign < 0.0, 0.0, theta)


@dataclass
class Straightness(GoalGroup):
    """Three consecutive polyline points ``(a, b, c)`` lie on one line (180° at ``b``)."""

    def project(self, P: np.ndarray) -> np.ndarray:
        K = jit()
        if K is not None:
            return K.straightness(_c(P), self.idx)
        X = P[self.idx]
        C = X - X.mean(axis=1, keepdims=True)  # (g, 3, 3) centred
        d = sym3_eigvec(np.matmul(C.transpose(0, 2, 1), C), "max")  # line direction
        return _dot(C, d[:, None, :])[:, :, None] * d[:, None, :]


# --------------------------------------------------------------------------- 2D goals
_GOALS_2D = ("Regions", "InsideRegion", "Usage", "FlapInside", "EdgeMatch", "LineRatio")


def __getattr__(name: str):
    """The 2D goals live in :mod:`.goals2d`; they are reachable from here too."""
    if name in _GOALS_2D:
        from twin.design.formfind import goals2d

        return getattr(goals2d, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
