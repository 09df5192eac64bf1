"""Compiled goal projections and residual tests (numba), one loop over a group's members each.

The numpy versions in :mod:`.goals`, :mod:`.goals2d` and :mod:`.residuals` are the reference
(and the fallback where numba is missing or ``TWIN_FORMFIND_JIT=0``); these kernels compute
the same projections member by member, without numpy's per-call overhead, which dominated
the solvers' iterations (~14 goal groups of 10-40 small array operations each, 1.4 ms per
iteration on the canopy; compiled, ~0.1 ms).  ``cache=True`` keeps the machine code in
``__pycache__`` between processes: the first process compiles (a few seconds, measured in
``benchmarks/bench_formfind.py``), later ones load it.

Shapes: ``P`` (N, 3) float64 points (m); ``idx`` (g, k) int64 point indices; outputs as
the matching ``GoalGroup.project`` (``(g, r, 3)``).  Symmetric 3×3 eigenvectors come from
cyclic Jacobi rotations (converges to round-off for any spectrum, so no fallback needed).
"""

from __future__ import annotations

import numpy as np

# the 2D (piece-frame) kernels live in kernels2d: one namespace for the goals that call them
from twin.design.formfind._njit import ENABLED, njit
from twin.design.formfind.kernels2d import contains, edge_match, flap, inside

__all__ = ["ENABLED", "planarity", "straightness", "isometry", "fold", "inside", "flap", "edge_match",
           "contains", "planarity_max", "surface_gn", "surface_eval", "lbfgs_first", "lbfgs_second"]


@njit(cache=True)
def _eig3(A, V, w):
    """Eigen-decomposition of the symmetric 3×3 ``A`` (destroyed) in place: eigenvalues into
    ``w`` (3,), eigenvectors into the columns of ``V`` (3, 3)."""
    for a in range(3):
        for b in range(3):
            V[a, b] = 1.0 if a == b else 0.0
    for _ in range(60):
        off = A[0, 1] ** 2 + A[0, 2] ** 2 + A[1, 2] ** 2
        scale = A[0, 0] ** 2 + A[1, 1] ** 2 + A[2, 2] ** 2
        if off <= 1e-32 * scale or off == 0.0:
            break
        for r in range(3):
            p = 0 if r < 2 else 1
            q = 1 if r == 0 else 2
            apq = A[p, q]
            if apq == 0.0:
                continue
            theta = (A[q, q] - A[p, p]) / (2.0 * apq)
            t = 1.0 / (abs(theta) + np.sqrt(theta * theta + 1.0))
            if theta < 0.0:
                t = -t
            c = 1.0 / np.sqrt(t * t + 1.0)
            s = t * c
            for kk in range(3):
                akp, akq = A[kk, p], A[kk, q]
                A[kk, p] = c * akp - s * akq
                A[kk, q] = s * akp + c * akq
            for kk in range(3):
                apk, aqk = A[p, kk], A[q, kk]
                A[p, kk] = c * apk - s * aqk
                A[q, kk] = s * apk + c * aqk
            for kk in range(3):
                vkp, vkq = V[kk, p], V[kk, q]
                V[kk, p] = c * vkp - s * vkq
                V[kk, q] = s * vkp + c * vkq
    for i in range(3):
        w[i] = A[i, i]


@njit(cache=True)
def _centred(P, row, k, C):
    """``C[:k] = P[row] - mean`` (k, 3)."""
    m0 = 0.0
    m1 = 0.0
    m2 = 0.0
    for i in range(k):
        m0 += P[row[i], 0]
        m1 += P[row[i], 1]
        m2 += P[row[i], 2]
    m0 /= k
    m1 /= k
    m2 /= k
    for i in range(k):
        C[i, 0] = P[row[i], 0] - m0
        C[i, 1] = P[row[i], 1] - m1
        C[i, 2] = P[row[i], 2] - m2


@njit(cache=True)
def _closed_form(M, smallest, n):
    """Unit eigenvector of the smallest (or largest) eigenvalue of the symmetric 3×3 ``M``
    into ``n`` from the closed-form eigenvalues (Smith 1961, "Eigenvalues of a symmetric
    3 × 3 matrix", CACM 4(4)) and the cross product of two rows of ``M - λ I``; returns
    False (``n`` untouched) where that eigenvalue is not separated from the middle one by
    1e-4 of the spread, and the caller takes Jacobi.  The extreme eigenvalue is well
    conditioned in the formula even where the other two coincide (a square face), and the
    vector is then accurate to ~1e-12 relative; a face's projection is ~3× cheaper than
    by Jacobi sweeps."""
    a00, a11, a22 = M[0, 0], M[1, 1], M[2, 2]
    a01, a02, a12 = M[0, 1], M[0, 2], M[1, 2]
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00, b11, b22 = a00 - q, a11 - q, a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if not p2 > 0.0:
        return False
    pp = np.sqrt(p2 / 6.0)
    det = (b00 * (b11 * b22 - a12 * a12) - a01 * (a01 * b22 - a12 * a02) + a02 * (a01 * a12 - b11 * a02))
    r = det / (2.0 * pp * pp * pp)
    r = min(max(r, -1.0), 1.0)
    phi = np.arccos(r) / 3.0
    lam = q + 2.0 * pp * np.cos(phi + 2.0 * np.pi / 3.0) if smallest else q + 2.0 * pp * np.cos(phi)
    r0 = (a00 - lam, a01, a02)
    r1 = (a01, a11 - lam, a12)
    r2 = (a02, a12, a22 - lam)
    best = -1.0
    x = y = z = 0.0
    for t in range(3):
        if t == 0:
            u, v = r0, r1
        elif t == 1:
            u, v = r0, r2
        else:
            u, v = r1, r2
        cx = u[1] * v[2] - u[2] * v[1]
        cy = u[2] * v[0] - u[0] * v[2]
        cz = u[0] * v[1] - u[1] * v[0]
        nn = cx * cx + cy * cy + cz * cz
        if nn > best:
            best, x, y, z = nn, cx, cy, cz
    # |cross| ~ (product of the other two eigenvalues' distances to lam) <= (3 pp)^2
    spread = 3.0 * pp
    if not best > (1e-4 * spread * spread) ** 2:
        return False
    ln = np.sqrt(best)
    n[0], n[1], n[2] = x / ln, y / ln, z / ln
    return True


@njit(cache=True)
def _principal(C, k, smallest, M, V, w, n):
    """Unit eigenvector of the smallest (or largest) eigenvalue of ``C[:k]^T C[:k]`` into
    ``n`` (3,); ``M``, ``V`` (3, 3) and ``w`` (3,) are work space."""
    for a in range(3):
        for b in range(3):
            M[a, b] = 0.0
    for i in range(k):
        for a in range(3):
            for b in range(a, 3):
                M[a, b] += C[i, a] * C[i, b]
    M[1, 0], M[2, 0], M[2, 1] = M[0, 1], M[0, 2], M[1, 2]
    if _closed_form(M, smallest, n):
        return
    _eig3(M, V, w)
    j = 0
    for i in range(1, 3):
        if (smallest and w[i] < w[j]) or (not smallest and w[i] > w[j]):
            j = i
    n[0], n[1], n[2] = V[0, j], V[1, j], V[2, j]


@njit(cache=True)
def planarity(P, idx):
    """Planarity: the centred face points projected into their least-squares plane (g, k, 3)."""
    g, k = idx.shape
    out = np.empty((g, k, 3))
    C = np.empty((k, 3))
    M = np.empty((3, 3))
    V = np.empty((3, 3))
    w = np.empty(3)
    n = np.empty(3)
    for m in range(g):
        _centred(P, idx[m], k, C)
        _principal(C, k, True, M, V, w, n)
        for i in range(k):
            d = C[i, 0] * n[0] + C[i, 1] * n[1] + C[i, 2] * n[2]
            for a in range(3):
                out[m, i, a] = C[i, a] - d * n[a]
    return out


@njit(cache=True)
def planarity_max(P, idx):
    """Per face the largest vertex distance from its least-squares plane (m), (g,)."""
    g, k = idx.shape
    out = np.zeros(g)
    C = np.empty((k, 3))
    M = np.empty((3, 3))
    V = np.empty((3, 3))
    w = np.empty(3)
    n = np.empty(3)
    for m in range(g):
        _centred(P, idx[m], k, C)
        _principal(C, k, True, M, V, w, n)
        for i in range(k):
            d = abs(C[i, 0] * n[0] + C[i, 1] * n[1] + C[i, 2] * n[2])
            if d > out[m]:
                out[m] = d
    return out


@njit(cache=True)
def straightness(P, idx):
    """Straightness: the centred points projected onto their principal line (g, k, 3)."""
    g, k = idx.shape
    out = np.empty((g, k, 3))
    C = np.empty((k, 3))
    M = np.empty((3, 3))
    V = np.empty((3, 3))
    w = np.empty(3)
    d = np.empty(3)
    for m in range(g):
        _centred(P, idx[m], k, C)
        _principal(C, k, False, M, V, w, d)
        for i in range(k):
            s = C[i, 0] * d[0] + C[i, 1] * d[1] + C[i, 2] * d[2]
            for a in range(3):
                out[m, i, a] = s * d[a]
    return out


@njit(cache=True)
def _polar(M, R):
    """Orthonormal polar factor of the 3×2 ``M`` into ``R`` (closed form, as
    :func:`~.goals._polar32`); False where ``M`` is near rank-deficient (``R`` untouched)."""
    s00 = M[0, 0] * M[0, 0] + M[1, 0] * M[1, 0] + M[2, 0] * M[2, 0]
    s11 = M[0, 1] * M[0, 1] + M[1, 1] * M[1, 1] + M[2, 1] * M[2, 1]
    s01 = M[0, 0] * M[0, 1] + M[1, 0] * M[1, 1] + M[2, 0] * M[2, 1]
    det = s00 * s11 - s01 * s01
    tr = s00 + s11
    if not det > 1e-12 * max(tr, 1e-300) ** 2:
        return False
    sd = np.sqrt(det)
    t = np.sqrt(tr + 2.0 * sd)
    q00, q11, q01 = (s00 + sd) / t, (s11 + sd) / t, s01 / t
    qd = q00 * q11 - q01 * q01
    i00, i11, i01 = q11 / qd, q00 / qd, -q01 / qd
    for a in range(3):
        m0, m1 = M[a, 0], M[a, 1]
        R[a, 0] = m0 * i00 + m1 * i01
        R[a, 1] = m0 * i01 + m1 * i11
    return True


@njit(cache=True)
def isometry(P, idx):
    """Isometry (see :class:`~.goals.Isometry`): ``(out (g, 2k, 3), bad (g,) bool)``; members
    marked ``bad`` (near rank-deficient cross-covariance) are left for the SVD path."""
    g, k2 = idx.shape
    k = k2 // 2
    out = np.zeros((g, k2, 3))
    bad = np.zeros(g, dtype=np.bool_)
    CX = np.empty((k, 3))
    CU = np.empty((k, 2))
    S = np.empty((3, 3))
    M = np.empty((3, 2))  # work space: no array made per member
    R = np.empty((3, 2))
    N = np.empty((3, 2))
    for m in range(g):
        _centred(P, idx[m, :k], k, CX)
        u0 = 0.0
        u1 = 0.0
        for i in range(k):
            u0 += P[idx[m, k + i], 0]
            u1 += P[idx[m, k + i], 1]
        u0 /= k
        u1 /= k
        for i in range(k):
            CU[i, 0] = P[idx[m, k + i], 0] - u0
            CU[i, 1] = P[idx[m, k + i], 1] - u1
        M[:] = 0.0
        for i in range(k):
            for a in range(3):
                M[a, 0] += CX[i, a] * CU[i, 0]
                M[a, 1] += CX[i, a] * CU[i, 1]
        if not _polar(M, R):
            bad[m] = True
            continue
        # one majorisation step R <- polar(S R + M), S = CX^T CX (see Isometry)
        for a in range(3):
            for b in range(3):
                S[a, b] = 0.0
                for i in range(k):
                    S[a, b] += CX[i, a] * CX[i, b]
        for a in range(3):
            for c in range(2):
                N[a, c] = M[a, c] + S[a, 0] * R[0, c] + S[a, 1] * R[1, c] + S[a, 2] * R[2, c]
        if not _polar(N, R):
            bad[m] = True
            continue
        for i in range(k):
            c0 = 0.5 * (CU[i, 0] + CX[i, 0] * R[0, 0] + CX[i, 1] * R[1, 0] + CX[i, 2] * R[2, 0])
            c1 = 0.5 * (CU[i, 1] + CX[i, 0] * R[0, 1] + CX[i, 1] * R[1, 1] + CX[i, 2] * R[2, 1])
            for a in range(3):
                out[m, i, a] = c0 * R[a, 0] + c1 * R[a, 1]
            out[m, k + i, 0] = c0
            out[m, k + i, 1] = c1
    return out, bad


@njit(cache=True)
def _fold_grad(P, row, dX, t, G):
    """Bend angle of the fold ``P[row] + t dX`` (4 points) and its gradient into ``G`` (4, 3),
    as :func:`~.goals.fold_gradient`; returns ``(theta, hinge length)``."""
    xi0, xi1, xi2 = P[row[0], 0] + t * dX[0, 0], P[row[0], 1] + t * dX[0, 1], P[row[0], 2] + t * dX[0, 2]
    ex = P[row[1], 0] + t * dX[1, 0] - xi0
    ey = P[row[1], 1] + t * dX[1, 1] - xi1
    ez = P[row[1], 2] + t * dX[1, 2] - xi2
    ax = P[row[2], 0] + t * dX[2, 0] - xi0
    ay = P[row[2], 1] + t * dX[2, 1] - xi1
    az = P[row[2], 2] + t * dX[2, 2] - xi2
    bx = P[row[3], 0] + t * dX[3, 0] - xi0
    by = P[row[3], 1] + t * dX[3, 1] - xi1
    bz = P[row[3], 2] + t * dX[3, 2] - xi2
    L2 = max(ex * ex + ey * ey + ez * ez, 1e-300)
    ln = np.sqrt(L2)
    ux, uy, uz = ex / ln, ey / ln, ez / ln
    sa = (ax * ex + ay * ey + az * ez) / L2
    sb = (bx * ex + by * ey + bz * ez) / L2
    hax, hay, haz = ax - sa * ex, ay - sa * ey, az - sa * ez
    hbx, hby, hbz = bx - sb * ex, by - sb * ey, bz - sb * ez
    ha2 = max(hax * hax + hay * hay + haz * haz, 1e-300)
    hb2 = max(hbx * hbx + hby * hby + hbz * hbz, 1e-300)
    ha = np.sqrt(ha2)
    u1x, u1y, u1z = hax / ha, hay / ha, haz / ha
    u2x, u2y, u2z = uy * u1z - uz * u1y, uz * u1x - ux * u1z, ux * u1y - uy * u1x
    theta = np.arctan2(-(hbx * u2x + hby * u2y + hbz * u2z), -(hbx * u1x + hby * u1y + hbz * u1z))
    # wing gradients -(u x h_a) / |h_a|^2 and (u x h_b) / |h_b|^2, the hinge's from them
    G[2, 0] = -(uy * haz - uz * hay) / ha2
    G[2, 1] = -(uz * hax - ux * haz) / ha2
    G[2, 2] = -(ux * hay - uy * hax) / ha2
    G[3, 0] = (uy * hbz - uz * hby) / hb2
    G[3, 1] = (uz * hbx - ux * hbz) / hb2
    G[3, 2] = (ux * hby - uy * hbx) / hb2
    for c in range(3):
        G[0, c] = -(1.0 - sa) * G[2, c] - (1.0 - sb) * G[3, c]
        G[1, c] = -sa * G[2, c] - sb * G[3, c]
    return theta, ln


@njit(cache=True)
def fold(P, idx, angle, sign, inequality):
    """Fold angle (``inequality`` False: reach ``angle``) or mountain/valley (True: a fold bent
    against ``sign`` goes toward flat); see :class:`~.goals.FoldAngle`: ``(out (g, 4, 3),
    energy offset per member (g,))`` with the energy ``delta^2 / |grad theta|^2``."""
    g = idx.shape[0]
    out = np.empty((g, 4, 3))
    off = np.zeros(g)
    G = np.empty((4, 3))
    Gp = np.empty((4, 3))
    Gm = np.empty((4, 3))
    Z = np.zeros((4, 3))
    for m in range(g):
        row = idx[m]
        theta, ln = _fold_grad(P, row, Z, 0.0, G)
        if inequality:
            tgt = 0.0 if theta * sign[m] < 0.0 else theta
        else:
            tgt = angle[m]
        delta = tgt - theta
        for a in range(3):
            mu = 0.25 * (P[row[0], a] + P[row[1], a] + P[row[2], a] + P[row[3], a])
            for i in range(4):
                out[m, i, a] = P[row[i], a] - mu
        if delta == 0.0:
            continue
        N = 0.0
        for i in range(4):
            for a in range(3):
                N += G[i, a] * G[i, a]
        N = max(N, 1e-300)
        t = FOLD_FD * ln / np.sqrt(N)
        _fold_grad(P, row, G, t, Gp)
        _fold_grad(P, row, G, -t, Gm)
        c1 = delta / N
        c2 = delta * delta / (N * N) / (2.0 * t)
        vv = 0.0
        for i in range(4):
            for a in range(3):
                v = -c1 * G[i, a] - c2 * (Gp[i, a] - Gm[i, a])
                out[m, i, a] -= v
                vv += v * v
        off[m] = delta * delta / N - vv
    return out, off


#: :data:`.goals.FOLD_FD` (the fold goals' difference step, relative to the hinge length)
FOLD_FD = 1e-6


@njit(cache=True)
def _bilinear(tab, u, v, val):
    """Tabulated ``S, Su, Sv`` into ``val`` (9,) at normalised parameters ``(u, v)``."""
    m = tab.shape[0] - 1
    fu, fv = u * m, v * m
    i = min(int(fu), m - 1)
    j = min(int(fv), m - 1)
    a, b = fu - i, fv - j
    w00, w10, w01, w11 = (1 - a) * (1 - b), a * (1 - b), (1 - a) * b, a * b
    for c in range(9):
        val[c] = w00 * tab[i, j, c] + w10 * tab[i + 1, j, c] + w01 * tab[i, j + 1, c] + w11 * tab[i + 1, j + 1, c]


@njit(cache=True)
def surface_gn(x, uv, tab, steps, tol):
    """Gauss-Newton on ``|S(u, v) - x|^2`` per point, from ``uv`` (n, 2, updated in place),
    at most ``steps`` steps, each point stopping once its parameters move ≤ ``tol``."""
    val = np.empty(9)
    for p in range(x.shape[0]):
        u, v = uv[p, 0], uv[p, 1]
        for _ in range(steps):
            _bilinear(tab, u, v, val)
            r0, r1, r2 = x[p, 0] - val[0], x[p, 1] - val[1], x[p, 2] - val[2]
            a = val[3] * val[3] + val[4] * val[4] + val[5] * val[5]
            b = val[3] * val[6] + val[4] * val[7] + val[5] * val[8]
            c = val[6] * val[6] + val[7] * val[7] + val[8] * val[8]
            gu = val[3] * r0 + val[4] * r1 + val[5] * r2
            gv = val[6] * r0 + val[7] * r1 + val[8] * r2
            det = a * c - b * b
            if abs(det) <= 1e-300:
                det = 1e-300
            du = (c * gu - b * gv) / det
            dv = (a * gv - b * gu) / det
            # a parameter on its bound that the step pushes out stays there, and the other
            # takes the 1D Newton step along that edge (projected Newton: the answer is the
            # closest point of the edge curve, not the coupled step's clamp)
            hold_u = (u <= 0.0 and du < 0.0) or (u >= 1.0 and du > 0.0)
            hold_v = (v <= 0.0 and dv < 0.0) or (v >= 1.0 and dv > 0.0)
            if hold_u and hold_v:
                du = 0.0
                dv = 0.0
            elif hold_u:
                du = 0.0
                dv = gv / c if c > 1e-300 else 0.0
            elif hold_v:
                dv = 0.0
                du = gu / a if a > 1e-300 else 0.0
            nu = min(max(u + du, 0.0), 1.0)
            nv = min(max(v + dv, 0.0), 1.0)
            moved = max(abs(nu - u), abs(nv - v))
            u, v = nu, nv
            if moved <= tol:
                break
        uv[p, 0], uv[p, 1] = u, v


@njit(cache=True)
def surface_eval(uv, tab):
    """Tabulated surface points (n, 3) and unit normals (n, 3) at parameters ``uv`` (n, 2)."""
    n = uv.shape[0]
    S = np.empty((n, 3))
    N = np.empty((n, 3))
    val = np.empty(9)
    for p in range(n):
        _bilinear(tab, uv[p, 0], uv[p, 1], val)
        S[p, 0], S[p, 1], S[p, 2] = val[0], val[1], val[2]
        nx = val[4] * val[8] - val[5] * val[7]
        ny = val[5] * val[6] - val[3] * val[8]
        nz = val[3] * val[7] - val[4] * val[6]
        ln = max(np.sqrt(nx * nx + ny * ny + nz * nz), 1e-300)
        N[p, 0], N[p, 1], N[p, 2] = nx / ln, ny / ln, nz / ln
    return S, N


@njit(cache=True)
def lbfgs_first(q, S, Y, rho, order, alpha):
    """First loop of the L-BFGS two-loop recursion, newest pair first, in place on ``q`` (n,);
    ``S``, ``Y`` (m, n) ring buffers, ``rho`` (m,) = 1 / (y·s), ``order`` the slots oldest
    first; ``alpha`` (m,) receives the coefficients."""
    for t in range(order.shape[0] - 1, -1, -1):
        i = order[t]
        a = 0.0
        for j in range(q.shape[0]):
            a += S[i, j] * q[j]
        a *= rho[i]
        alpha[i] = a
        for j in range(q.shape[0]):
            q[j] -= a * Y[i, j]


@njit(cache=True)
def lbfgs_second(r, S, Y, rho, order, alpha):
    """Second loop, oldest pair first, in place on ``r`` (n,) = H0^-1 q."""
    for t in range(order.shape[0]):
        i = order[t]
        bb = 0.0
        for j in range(r.shape[0]):
            bb += Y[i, j] * r[j]
        bb *= rho[i]
        c = alpha[i] - bb
        for j in range(r.shape[0]):
            r[j] += c * S[i, j]
