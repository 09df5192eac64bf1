"""Discrete Kirchhoff quadrilateral (DKQ) plate bending, vectorised over elements.

J.-L. Batoz, M. Ben Tahar, "Evaluation of a new quadrilateral thin plate bending element",
IJNME 18 (1982) 1655–1677.  The rotations of the normal β = (βx, βy) are interpolated
with the 8-node serendipity functions; their values at the edge mid-points follow from
the discrete Kirchhoff conditions on each edge (w cubic along the edge, the tangential
rotation quadratic with ∫(∂w/∂s + β_s) ds = 0, the normal rotation linear), so β depends
on the 12 corner DOFs (w, θx, θy) only and there is no transverse shear to lock.  This
matters for thin sheet between folds: a clamped panel two elements wide is rigid with
MITC4 (its only mode is transverse shear) and exact with DKQ.

Same conventions as :mod:`twin.design.fe.mitc4` (local frame, βx = θy, βy = −θx,
κ = (∂βx/∂x, ∂βy/∂y, ∂βx/∂y + ∂βy/∂x), M = D_b κ).
"""

from __future__ import annotations

import numpy as np

__all__ = ["bending_b"]

#: corner and mid-side nodes of the serendipity element, natural coordinates
_XI8 = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1], [0, -1], [1, 0], [0, 1], [-1, 0]], float)
#: mid-side node k (4..7) lies on the edge from corner _EDGE[k-4][0] to _EDGE[k-4][1]
_EDGE = ((0, 1), (1, 2), (2, 3), (3, 0))


def _serendipity_derivatives(xi: float, eta: float) -> np.ndarray:
    """Natural derivatives (2, 8) of the 8-node serendipity shape functions at (ξ, η)."""
    d = np.zeros((2, 8))
    for a in range(4):
        xa, ya = _XI8[a]
        # N = ¼(1+ξξa)(1+ηηa)(ξξa+ηηa−1)
        d[0, a] = 0.25 * xa * (1 + eta * ya) * (2 * xi * xa + eta * ya)
        d[1, a] = 0.25 * ya * (1 + xi * xa) * (xi * xa + 2 * eta * ya)
    for a in (4, 6):  # (0, ±1): N = ½(1−ξ²)(1+ηηa)
        ya = _XI8[a, 1]
        d[0, a] = -xi * (1 + eta * ya)
        d[1, a] = 0.5 * (1 - xi**2) * ya
    for a in (5, 7):  # (±1, 0): N = ½(1+ξξa)(1−η²)
        xa = _XI8[a, 0]
        d[0, a] = 0.5 * xa * (1 - eta**2)
        d[1, a] = -(1 + xi * xa) * eta
    return d


def _beta_nodes(xl: np.ndarray) -> np.ndarray:
    """(m, 8, 2, 24): β = (βx, βy) at the 8 serendipity nodes as rows over the element's
    24 local DOFs (node-major u, v, w, θx, θy, θz)."""
    m = xl.shape[0]
    T = np.zeros((m, 8, 2, 24))
    for i in range(4):
        T[:, i, 0, 6 * i + 4] = 1.0  # βx = θy
        T[:, i, 1, 6 * i + 3] = -1.0  # βy = −θx
    for k, (i, j) in enumerate(_EDGE):
        e = xl[:, j] - xl[:, i]
        L = np.linalg.norm(e, axis=1)
        C, S = e[:, 0] / L, e[:, 1] / L
        s = np.stack([C, S], axis=1)  # tangent (m, 2)
        n = np.stack([-S, C], axis=1)  # normal
        sn = np.stack([s, n], axis=1)  # (m, 2, 2): rows tangent, normal
        bi = sn @ T[:, i]  # (β_s, β_n) at the corners (m, 2, 24)
        bj = sn @ T[:, j]
        bs_i, bn_i, bs_j, bn_j = bi[:, 0], bi[:, 1], bj[:, 0], bj[:, 1]
        bs_k = -0.25 * (bs_i + bs_j)
        bs_k[:, 6 * j + 2] += -1.5 / L
        bs_k[:, 6 * i + 2] += 1.5 / L
        bn_k = 0.5 * (bn_i + bn_j)
        T[:, 4 + k] = s[:, :, None] * bs_k[:, None, :] + n[:, :, None] * bn_k[:, None, :]
    return T


def bending_b(xl: np.ndarray, Jinv: np.ndarray, xi: float, eta: float, T: np.ndarray | None = None) -> np.ndarray:
    """DKQ curvature B matrix (m, 3, 24) at (ξ, η).

    Args:
        xl: (m, 4, 2) local corner coordinates; Jinv: (m, 2, 2) inverse Jacobian of the
            bilinear geometry at (ξ, η) (rows ∂/∂x, ∂/∂y from ∂/∂ξ, ∂/∂η);
        T: :func:`_beta_nodes` (m, 8, 2, 24) or its :func:`beta_rows` (m, 8, 48)
            (computed when not given).
    """
    if T is None:
        T = _beta_nodes(xl)
    if T.ndim == 4:
        T = beta_rows(T)
    XY = (Jinv @ _serendipity_derivatives(xi, eta)) @ T  # (m, 2, 48): ∂/∂x, ∂/∂y of (βx | βy)
    B = np.empty((xl.shape[0], 3, 24))
    B[:, 0] = XY[:, 0, :24]
    B[:, 1] = XY[:, 1, 24:]
    B[:, 2] = XY[:, 1, :24] + XY[:, 0, 24:]
    return B


def beta_rows(T: np.ndarray) -> np.ndarray:
    """(m, 8, 48): the nodal βx rows (first 24) and βy rows (last 24) of :func:`_beta_nodes`
    side by side, contiguous, for one product per Gauss point."""
    return np.ascontiguousarray(T.reshape(T.shape[0], 8, 48))
