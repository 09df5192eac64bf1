"""Compiled 2D goal projections and tests (numba), in each piece's own frame: the stock
outline (``inside``, ``contains``), the joint-overlap flaps (``flap``) and the neighbours'
edge match (``edge_match``).  The numpy references are in :mod:`.goals2d`; the 3D kernels
and what they share (caching, shapes) are described in :mod:`.kernels`, which re-exports
these.
"""

from __future__ import annotations

import numpy as np

from twin.design.formfind._njit import njit

__all__ = ["contains", "inside", "flap", "edge_match"]


@njit(cache=True)
def _contains(x, y, ea, eb, r):
    """Even-odd test of point ``(x, y)`` in region ``r`` (edges ``ea[r]`` → ``eb[r]``)."""
    E = ea.shape[1]
    cnt = 0
    for e in range(E):
        ax, ay = ea[r, e, 0], ea[r, e, 1]
        bx, by = eb[r, e, 0], eb[r, e, 1]
        if (ay > y) != (by > y):
            xint = ax + (y - ay) * (bx - ax) / (by - ay)
            if x < xint:
                cnt += 1
    return cnt % 2 == 1


@njit(cache=True)
def _closest(x, y, ea, eb, r):
    """Closest point of region ``r``'s boundary to ``(x, y)`` (first of equals, as argmin)."""
    E = ea.shape[1]
    best = np.inf
    cx = 0.0
    cy = 0.0
    for e in range(E):
        ax, ay = ea[r, e, 0], ea[r, e, 1]
        abx, aby = eb[r, e, 0] - ax, eb[r, e, 1] - ay
        L2 = abx * abx + aby * aby
        qax, qay = x - ax, y - ay
        t = (qax * abx + qay * aby) / (L2 if L2 > 0 else 1.0)
        t = min(max(t, 0.0), 1.0)
        dx, dy = qax - t * abx, qay - t * aby
        d2 = dx * dx + dy * dy
        if d2 < best:
            best = d2
            cx = ax + t * abx
            cy = ay + t * aby
    return cx, cy


@njit(cache=True)
def contains(q, region, ea, eb):
    """Even-odd test of points ``q`` (n, 2) in regions ``region`` (n,) → bool (n,)."""
    n = q.shape[0]
    out = np.empty(n, dtype=np.bool_)
    for i in range(n):
        out[i] = _contains(q[i, 0], q[i, 1], ea, eb, region[i])
    return out


@njit(cache=True)
def inside(P, idx, region, ea, eb):
    """Inside region (see :class:`~.goals2d.InsideRegion`): (g, 1, 3), z = 0."""
    g = idx.shape[0]
    out = np.zeros((g, 1, 3))
    for m in range(g):
        x, y = P[idx[m, 0], 0], P[idx[m, 0], 1]
        if _contains(x, y, ea, eb, region[m]):
            out[m, 0, 0], out[m, 0, 1] = x, y
        else:
            out[m, 0, 0], out[m, 0, 1] = _closest(x, y, ea, eb, region[m])
    return out


@njit(cache=True)
def _notch(vx, vy, tx, ty, nx, ny, s, L, d, c, cp, rho):
    """A notch corner at ``v`` (from the edge start) inside the flap: ``(depth, d depth / d a
    (x, y), d depth / d b (x, y))``; depth 0 where it is not inside (see
    :meth:`~.goals2d.FlapInside._notches`)."""
    h = vx * nx + vy * ny
    q = vx * tx + vy * ty
    s0 = (d * q - c * h) / rho
    s1 = (d * (L - q) - c * h) / rho
    e = d - h
    if not (h > 0.0 and e > 0.0 and s0 > 0.0 and s1 > 0.0):
        return 0.0, 0.0, 0.0, 0.0, 0.0
    pvx, pvy = vx - q * tx, vy - q * ty
    rvx, rvy = s * vy, -s * vx
    rt = rvx * tx + rvy * ty
    prx, pry = rvx - rt * tx, rvy - rt * ty
    dqbx, dqby = pvx / L, pvy / L
    dhbx, dhby = prx / L, pry / L
    out = np.empty(4)
    for side_b in range(2):
        if side_b == 1:
            dqx, dqy, dhx, dhy, dLx, dLy = dqbx, dqby, dhbx, dhby, tx, ty
        else:
            dqx, dqy, dhx, dhy, dLx, dLy = -tx - dqbx, -ty - dqby, -nx - dhbx, -ny - dhby, -tx, -ty
        for comp in range(2):
            dq = dqx if comp == 0 else dqy
            dh = dhx if comp == 0 else dhy
            dL = dLx if comp == 0 else dLy
            dc = cp * dL
            drho = c / rho * dc
            if e <= min(s0, s1):
                dp = -dh
            elif s0 <= s1:
                dp = (d * dq - h * dc - c * dh - s0 * drho) / rho
            else:
                dp = (d * (dL - dq) - h * dc - c * dh - s1 * drho) / rho
            out[2 * side_b + comp] = dp
    return min(e, min(s0, s1)), out[0], out[1], out[2], out[3]


@njit(cache=True)
def flap(P, idx, region, width, side, ea, eb, rp, rn):
    """Flap inside (see :class:`~.goals2d.FlapInside`): ``(out (g, 2, 3), energy offset per
    member (g,))``, z = 0: the edge ends moved by ``-J^T r`` of the corners outside, and by
    the depth gradients of the region's notch corners ``rp`` (R, V, 2; ``rn`` (R,) of them
    per region) inside the flap."""
    g = idx.shape[0]
    out = np.zeros((g, 2, 3))
    off = np.zeros(g)
    for m in range(g):
        ax, ay = P[idx[m, 0], 0], P[idx[m, 0], 1]
        bx, by = P[idx[m, 1], 0], P[idx[m, 1], 1]
        out[m, 0, 0], out[m, 0, 1] = ax, ay
        out[m, 1, 0], out[m, 1, 1] = bx, by
        tx, ty = bx - ax, by - ay
        L = max(np.sqrt(tx * tx + ty * ty), 1e-300)
        tx /= L
        ty /= L
        s = side[m]
        nx, ny = -ty * s, tx * s
        d = width[m]
        c = min(d, 0.45 * L)
        cp = 0.45 if 0.45 * L < d else 0.0
        r0x = r0y = r1x = r1y = 0.0
        f0x, f0y = ax + d * nx + c * tx, ay + d * ny + c * ty
        if not _contains(f0x, f0y, ea, eb, region[m]):
            cx, cy = _closest(f0x, f0y, ea, eb, region[m])
            r0x, r0y = f0x - cx, f0y - cy
        f1x, f1y = bx + d * nx - c * tx, by + d * ny - c * ty
        if not _contains(f1x, f1y, ea, eb, region[m]):
            cx, cy = _closest(f1x, f1y, ea, eb, region[m])
            r1x, r1y = f1x - cx, f1y - cy
        r2 = r0x * r0x + r0y * r0y + r1x * r1x + r1y * r1y
        nax = nay = nbx = nby = 0.0
        if rn[region[m]] > 0:
            rho = np.sqrt(c * c + d * d)
            for k in range(rn[region[m]]):
                pen, pax, pay, pbx, pby = _notch(rp[region[m], k, 0] - ax, rp[region[m], k, 1] - ay, tx, ty, nx, ny,
                                                 s, L, d, c, cp, rho)
                if pen > 0.0:
                    r2 += pen * pen
                    nax += pen * pax
                    nay += pen * pay
                    nbx += pen * pbx
                    nby += pen * pby
        if r2 == 0.0:
            continue
        # Pt = I - t t^T; sR = s [[0, -1], [1, 0]]; Q± = (d sR ± c I) Pt / L; tt = t t^T
        p00, p01, p11 = 1.0 - tx * tx, -tx * ty, 1.0 - ty * ty
        # d sR Pt: sR = [[0, -s], [s, 0]]
        m00, m01 = -s * p01, -s * p11
        m10, m11 = s * p00, s * p01
        qp00, qp01 = (d * m00 + c * p00) / L, (d * m01 + c * p01) / L
        qp10, qp11 = (d * m10 + c * p01) / L, (d * m11 + c * p11) / L
        qm00, qm01 = (d * m00 - c * p00) / L, (d * m01 - c * p01) / L
        qm10, qm11 = (d * m10 - c * p01) / L, (d * m11 - c * p11) / L
        t00, t01, t11 = tx * tx, tx * ty, ty * ty
        # J0b = Qp + cp tt, J0a = I - J0b, J1b = I + Qm - cp tt, J1a = -(Qm - cp tt)
        j0b00, j0b01, j0b10, j0b11 = qp00 + cp * t00, qp01 + cp * t01, qp10 + cp * t01, qp11 + cp * t11
        k00, k01, k10, k11 = qm00 - cp * t00, qm01 - cp * t01, qm10 - cp * t01, qm11 - cp * t11
        # g = J^T r: (J^T r)_i = sum_k J[k, i] r_k
        gax = (1.0 - j0b00) * r0x - j0b10 * r0y - k00 * r1x - k10 * r1y + nax
        gay = -j0b01 * r0x + (1.0 - j0b11) * r0y - k01 * r1x - k11 * r1y + nay
        gbx = j0b00 * r0x + j0b10 * r0y + (1.0 + k00) * r1x + k10 * r1y + nbx
        gby = j0b01 * r0x + j0b11 * r0y + k01 * r1x + (1.0 + k11) * r1y + nby
        out[m, 0, 0] -= gax
        out[m, 0, 1] -= gay
        out[m, 1, 0] -= gbx
        out[m, 1, 1] -= gby
        off[m] = r2 - gax * gax - gay * gay - gbx * gbx - gby * gby
    return out, off


@njit(cache=True)
def edge_match(P, idx):
    """Edge match (see :class:`~.goals2d.EdgeMatch`): both edges' half vectors scaled to the
    mean length (g, 4, 3)."""
    g = idx.shape[0]
    out = np.empty((g, 4, 3))
    da = np.empty(3)  # work space: no array made per member
    db = np.empty(3)
    for m in range(g):
        for a in range(3):
            da[a] = 0.5 * (P[idx[m, 0], a] - P[idx[m, 1], a])
            db[a] = 0.5 * (P[idx[m, 2], a] - P[idx[m, 3], a])
        la = 2.0 * np.sqrt(da[0] ** 2 + da[1] ** 2 + da[2] ** 2)
        lb = 2.0 * np.sqrt(db[0] ** 2 + db[1] ** 2 + db[2] ** 2)
        L = 0.5 * (la + lb)
        sa = L / max(la, 1e-300)
        sb = L / max(lb, 1e-300)
        for a in range(3):
            out[m, 0, a] = da[a] * sa
            out[m, 1, a] = -da[a] * sa
            out[m, 2, a] = db[a] * sb
            out[m, 3, a] = -db[a] * sb
    return out
