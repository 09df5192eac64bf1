"""MITC4 flat-shell quadrilateral, vectorised over elements.

Membrane + bending + transverse shear with 6 DOF per node (u, v, w, θx, θy, θz), so
that folded plates — adjacent faces meeting at an angle along a fold line — are
modelled as they are.  Element formulation:

* membrane: bilinear isoparametric plane stress, 2×2 Gauss;
* drilling rotation θz: the Hughes–Brezzi penalty on the skew part of the
  displacement gradient, ``ε_d = ½(∂v/∂x − ∂u/∂y) − θz`` with ``K_tt = G·t`` (the
  smallest eigenvalue of the membrane constitutive matrix, as OpenSees' ShellMITC4
  does), 2×2 Gauss;  T. J. R. Hughes, F. Brezzi, "On drilling degrees of freedom",
  CMAME 72 (1989) 105–121;
* bending: Reissner–Mindlin plate, 2×2 Gauss; transverse shear by the MITC4
  assumed covariant strains tied at the edge mid-points, which removes shear locking
  for thin sheet (E. N. Dvorkin, K.-J. Bathe, "A continuum mechanics based four-node
  shell element for general nonlinear analysis", Eng. Comput. 1 (1984) 77–88);
  shear correction factor 5/6.

The element is flat: its local frame follows OpenSees' ShellMITC4 (``g1`` along the
mean of the two edge directions 0→1 and 3→2, ``g2`` Gram–Schmidt on 0→3/1→2, ``g3``
their cross product) and a slightly warped quad is projected onto that plane.

Sign conventions (local frame): rotations θx, θy are right-handed about the local
axes, so the normal's rotations are βx = θy, βy = −θx; curvatures κx = ∂βx/∂x,
κy = ∂βy/∂y, κxy = ∂βx/∂y + ∂βy/∂x; moments M = D_b κ; the surface stress is
σ(z) = N/t + 12·M·z/t³, so M > 0 stretches the top (+z) surface.
"""

from __future__ import annotations

import numpy as np

__all__ = ["element_frames", "stiffness", "shape_area_weights", "centre_operator", "centre_stresses",
           "surface_von_mises"]

_G = 1.0 / np.sqrt(3.0)
#: Gauss points (ξ, η) of the 2×2 rule, weights 1.
GAUSS = np.array([[-_G, -_G], [_G, -_G], [_G, _G], [-_G, _G]])
#: natural coordinates of the nodes, counter-clockwise
NODE_XI = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])


def _shape(xi: float, eta: float) -> tuple[np.ndarray, np.ndarray]:
    """Shape functions (4,) and their natural derivatives (2, 4) at (ξ, η)."""
    n = 0.25 * (1 + NODE_XI[:, 0] * xi) * (1 + NODE_XI[:, 1] * eta)
    dn = np.stack(
        [0.25 * NODE_XI[:, 0] * (1 + NODE_XI[:, 1] * eta), 0.25 * NODE_XI[:, 1] * (1 + NODE_XI[:, 0] * xi)]
    )
    return n, dn


def element_frames(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Local frames and in-plane coordinates of quads.

    Args:
        xyz: node coordinates per element, shape (m, 4, 3) (m).
    Returns:
        R: rotation matrices, shape (m, 3, 3), rows g1, g2, g3 (local = R @ global).
        xl: local in-plane coordinates, shape (m, 4, 2) (m), centred on the element.
    """
    v1 = 0.5 * (xyz[:, 2] + xyz[:, 1] - xyz[:, 3] - xyz[:, 0])
    v2 = 0.5 * (xyz[:, 3] + xyz[:, 2] - xyz[:, 1] - xyz[:, 0])
    g1 = v1 / np.linalg.norm(v1, axis=1, keepdims=True)
    v2 = v2 - np.sum(v2 * g1, axis=1, keepdims=True) * g1
    g2 = v2 / np.linalg.norm(v2, axis=1, keepdims=True)
    g3 = np.cross(g1, g2)
    R = np.stack([g1, g2, g3], axis=1)
    c = xyz.mean(axis=1, keepdims=True)
    xl = (xyz - c) @ np.swapaxes(R[:, :2], 1, 2)
    return R, xl


def _jacobians(xl: np.ndarray, dn: np.ndarray) -> np.ndarray:
    """Jacobians J[m] = [[x,ξ, y,ξ], [x,η, y,η]] for natural derivatives dn (2, 4)."""
    return dn @ xl


def _constitutive(E, nu, t):
    """Membrane, bending and shear matrices, each (m, k, k)."""
    m = E.shape[0]
    base = np.zeros((m, 3, 3))
    base[:, 0, 0] = base[:, 1, 1] = 1.0
    base[:, 0, 1] = base[:, 1, 0] = nu
    base[:, 2, 2] = 0.5 * (1 - nu)
    c = E / (1 - nu**2)
    Dm = base * (c * t)[:, None, None]
    Db = base * (c * t**3 / 12.0)[:, None, None]
    G = E / (2 * (1 + nu))
    Ds = np.zeros((m, 2, 2))
    Ds[:, 0, 0] = Ds[:, 1, 1] = 5.0 / 6.0 * G * t
    return Dm, Db, Ds, G * t


def _jacobian(xl: np.ndarray, xi: float, eta: float):
    """Shape functions n (4,), Cartesian derivatives dN (m, 2, 4), det J (m,) and J⁻¹ (m, 2, 2) at (ξ, η)."""
    n, dn = _shape(xi, eta)
    J = _jacobians(xl, dn)
    detJ = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
    Jinv = np.empty_like(J)  # closed-form 2 × 2 inverse
    Jinv[:, 0, 0] = J[:, 1, 1] / detJ
    Jinv[:, 1, 1] = J[:, 0, 0] / detJ
    Jinv[:, 0, 1] = -J[:, 0, 1] / detJ
    Jinv[:, 1, 0] = -J[:, 1, 0] / detJ
    return n, Jinv @ dn, detJ, Jinv


def _b_matrices(xl: np.ndarray, xi: float, eta: float, parts: str = "mdb"):
    """Membrane (m,3,24), drill (m,24), bending (m,3,24) B matrices and det J at (ξ, η);
    those not named in ``parts`` (m: membrane, d: drill, b: bending) are None."""
    m = xl.shape[0]
    n, dN, detJ, Jinv = _jacobian(xl, xi, eta)
    Nx, Ny = dN[:, 0], dN[:, 1]
    Bm = np.zeros((m, 3, 4, 6)) if "m" in parts else None
    Bd = np.zeros((m, 4, 6)) if "d" in parts else None
    Bb = np.zeros((m, 3, 4, 6)) if "b" in parts else None
    if Bm is not None:
        Bm[:, 0, :, 0] = Nx
        Bm[:, 1, :, 1] = Ny
        Bm[:, 2, :, 0] = Ny
        Bm[:, 2, :, 1] = Nx
        Bm = Bm.reshape(m, 3, 24)
    if Bd is not None:
        Bd[:, :, 0] = -0.5 * Ny
        Bd[:, :, 1] = 0.5 * Nx
        Bd[:, :, 5] = -n
        Bd = Bd.reshape(m, 24)
    if Bb is not None:  # βx = θy, βy = −θx
        Bb[:, 0, :, 4] = Nx
        Bb[:, 1, :, 3] = -Ny
        Bb[:, 2, :, 4] = Ny
        Bb[:, 2, :, 3] = -Nx
        Bb = Bb.reshape(m, 3, 24)
    return Bm, Bd, Bb, detJ, Jinv


def _covariant_shear_rows(xl: np.ndarray, xi: float, eta: float) -> np.ndarray:
    """B rows (m, 2, 24) of the covariant shear strains (γ_ξ, γ_η) at a tying point."""
    m = xl.shape[0]
    n, dn = _shape(xi, eta)
    J = _jacobians(xl, dn)  # rows: x,ξ y,ξ ; x,η y,η
    B = np.zeros((m, 2, 24))
    for a in range(2):
        for i in range(4):
            o = 6 * i
            B[:, a, o + 2] = dn[a, i]
            # β·x,a = βx x,a + βy y,a = θy x,a − θx y,a
            B[:, a, o + 4] = n[i] * J[:, a, 0]
            B[:, a, o + 3] = -n[i] * J[:, a, 1]
    return B


def _shear_b(xl: np.ndarray, xi: float, eta: float, Jinv: np.ndarray, tying) -> np.ndarray:
    """MITC4 Cartesian shear B (m, 2, 24) at (ξ, η) from the tying-point rows."""
    A, C, B_, D = tying  # (0,-1), (0,1), (-1,0), (1,0)
    g_xi = 0.5 * (1 - eta) * A[:, 0] + 0.5 * (1 + eta) * C[:, 0]
    g_eta = 0.5 * (1 - xi) * B_[:, 1] + 0.5 * (1 + xi) * D[:, 1]
    cov = np.stack([g_xi, g_eta], axis=1)  # (m, 2, 24)
    return Jinv @ cov


def stiffness(xyz: np.ndarray, E: np.ndarray, nu: np.ndarray, t: np.ndarray, incompatible: bool = False,
              bending: str = "mitc4", membrane: str | None = None,
              centre: bool = False) -> np.ndarray | tuple[np.ndarray, np.ndarray]:
    """Global-frame element stiffness matrices.

    Args:
        xyz: (m, 4, 3) node coordinates (m), counter-clockwise seen from +g3.
        E, nu, t: (m,) Young's modulus (Pa), Poisson's ratio, thickness (m).
        incompatible: enrich the membrane with the incompatible bubble modes 1 − ξ²,
            1 − η² (QM6: R. L. Taylor, P. J. Beresford, E. L. Wilson, "A non-conforming
            element for stress analysis", IJNME 10 (1976) 1211–1219; derivatives through
            the centre Jacobian, so the patch test passes), condensed per element.  The
            bilinear membrane locks in in-plane bending (parasitic shear): a flank of a
            corrugation spanning as a deep beam with two elements across is several times
            too stiff; with the modes a rectangle bends exactly.  Off: plain MITC4, as
            OpenSees' ShellMITC4.
        bending: ``"mitc4"`` (Reissner–Mindlin with MITC4 shear) or ``"dkq"`` (discrete
            Kirchhoff, :mod:`twin.design.fe.dkq`: thin plates, no transverse shear; the
            bending of OpenSees' ShellDKGQ).
        membrane: ``"bilinear"`` (+ Hughes–Brezzi drilling penalty, ShellMITC4's),
            ``"qm6"`` (the same with the incompatible modes) or ``"gq12"`` (Long & Xu's
            generalized conforming membrane with drilling fields, :mod:`twin.design.fe.gq12`,
            ShellDKGQ's, no penalty); None: ``"qm6"`` if ``incompatible`` else ``"bilinear"``.
        centre: also return :func:`centre_operator` (sharing the element geometry).
    Returns:
        (m, 24, 24) stiffness matrices (N/m, N, N·m) for DOFs ordered node-major
        (u, v, w, θx, θy, θz) in the global frame.
    """
    membrane = _membrane_kind(membrane, incompatible)
    incompatible = membrane == "qm6"
    R, xl = element_frames(xyz)
    Dm, Db, Ds, ktt = _constitutive(np.asarray(E, float), np.asarray(nu, float), np.asarray(t, float))
    gq = None
    if membrane == "gq12":
        from twin.design.fe import gq12

        gq = gq12.drill_coefficients(xl)
    dkq_T = None
    if bending == "dkq":
        from twin.design.fe import dkq

        dkq_T = dkq.beta_rows(dkq._beta_nodes(xl))
    elif bending != "mitc4":
        raise ValueError(f"bending must be 'mitc4' or 'dkq', got {bending!r}")
    tying = [_covariant_shear_rows(xl, *p) for p in ((0.0, -1.0), (0.0, 1.0), (-1.0, 0.0), (1.0, 0.0))] if dkq_T is None else None
    m = xyz.shape[0]
    # all strain rows of all Gauss points stacked, B (m, r, 24) and weighted D·B, so that
    # K = Bᵀ·(w D B) is one batched product (few large temporaries instead of many)
    Brows, DBrows, Bmem, DBinc = [], [], [], []
    if incompatible:
        _, dn0 = _shape(0.0, 0.0)
        J0 = _jacobians(xl, dn0)
        det0 = J0[:, 0, 0] * J0[:, 1, 1] - J0[:, 0, 1] * J0[:, 1, 0]
        J0inv = np.linalg.inv(J0)
        Kaa = np.zeros((m, 4, 4))
    parts = ("m" if gq is None else "") + ("d" if gq is None else "") + ("b" if dkq_T is None else "")
    for xi, eta in GAUSS:
        Bm, Bd, Bb, detJ, Jinv = _b_matrices(xl, xi, eta, parts)
        w = detJ[:, None, None]
        if gq is not None:
            Bm = gq12.membrane_b(Jinv @ _shape(xi, eta)[1], Jinv, gq, xi, eta)
        Brows.append(Bm)
        DBrows.append(w * (Dm @ Bm))
        if dkq_T is None:
            Bs = _shear_b(xl, xi, eta, Jinv, tying)
            Brows.append(Bs)
            DBrows.append(w * (Ds @ Bs))
        else:
            Bb = dkq.bending_b(xl, Jinv, xi, eta, dkq_T)
        Brows.append(Bb)
        DBrows.append(w * (Db @ Bb))
        if gq is None:
            Brows.append(Bd[:, None, :])
            DBrows.append((w[:, :, 0] * ktt[:, None])[:, :, None] * Bd[:, None, :])
        if incompatible:
            # modes (a_u1, a_u2, a_v1, a_v2): ∂(1−ξ²)/∂ξ = −2ξ, ∂(1−η²)/∂η = −2η; Cartesian
            # derivatives J0⁻¹·(natural) scaled by det J0 / det J (Taylor's QM6)
            nat = np.array([[-2.0 * xi, 0.0], [0.0, -2.0 * eta]])  # rows: ∂/∂ξ, ∂/∂η; cols: mode
            d = (J0inv @ nat) * (det0 / detJ)[:, None, None]  # (m, 2, 2): ∂/∂x, ∂/∂y
            Bi = np.zeros((m, 3, 4))
            Bi[:, 0, 0:2] = d[:, 0]
            Bi[:, 1, 2:4] = d[:, 1]
            Bi[:, 2, 0:2] = d[:, 1]
            Bi[:, 2, 2:4] = d[:, 0]
            DBi = w * (Dm @ Bi)
            Bmem.append(Bm)
            DBinc.append(DBi)
            Kaa += _bt(Bi) @ DBi
    B = _to_global(np.concatenate(Brows, axis=1), R)
    K = _bt(B) @ _to_global(np.concatenate(DBrows, axis=1), R)
    if incompatible:
        Kua = _bt(_to_global(np.concatenate(Bmem, axis=1), R)) @ np.concatenate(DBinc, axis=1)  # (m, 24, 4)
        K -= Kua @ np.linalg.solve(Kaa, _bt(Kua))
    if centre:
        return K, _centre(xl, R, Dm, Db, dkq_T, gq)
    return K


def _centre(xl, R, Dm, Db, dkq_T, gq) -> np.ndarray:
    """:func:`centre_operator` from the element geometry (dkq_T / gq: DKQ and GQ12 data or None)."""
    Bm, _, Bb, _, Jinv0 = _b_matrices(xl, 0.0, 0.0, ("m" if gq is None else "") + ("b" if dkq_T is None else ""))
    if dkq_T is not None:
        from twin.design.fe import dkq

        Bb = dkq.bending_b(xl, Jinv0, 0.0, 0.0, dkq_T)
    if gq is not None:
        from twin.design.fe import gq12

        Bm = gq12.membrane_b(Jinv0 @ _shape(0.0, 0.0)[1], Jinv0, gq, 0.0, 0.0)
    return _to_global(np.concatenate([Dm @ Bm, Db @ Bb], axis=1), R)


def _to_global(B: np.ndarray, R: np.ndarray) -> np.ndarray:
    """Rows over local element DOFs (m, r, 24) → rows over global DOFs: B · T, T the
    block-diagonal (8 blocks of R)."""
    m, r, _ = B.shape
    return (B.reshape(m, r * 8, 3) @ R).reshape(m, r, 24)


def _membrane_kind(membrane: str | None, incompatible: bool) -> str:
    if membrane is None:
        return "qm6" if incompatible else "bilinear"
    if membrane not in ("bilinear", "qm6", "gq12"):
        raise ValueError(f"membrane must be 'bilinear', 'qm6' or 'gq12', got {membrane!r}")
    return membrane


def _bt(B: np.ndarray) -> np.ndarray:
    """Batched transpose of (m, a, b) → (m, b, a)."""
    return np.swapaxes(B, 1, 2)


def shape_area_weights(xyz: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Consistent nodal area weights ∫N_i dA, element areas and unit normals.

    Returns:
        weights (m, 4) (m²), areas (m,) (m²), normals (m, 3) (= g3).
    """
    R, xl = element_frames(xyz)
    weights = np.zeros((xyz.shape[0], 4))
    for xi, eta in GAUSS:
        n, dn = _shape(xi, eta)
        J = _jacobians(xl, dn)
        detJ = J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]
        weights += detJ[:, None] * n[None, :]
    return weights, weights.sum(axis=1), R[:, 2]


def centre_operator(xyz: np.ndarray, E, nu, t, bending: str = "mitc4", membrane: str = "bilinear") -> np.ndarray:
    """(m, 6, 24) map from global element displacements to the centre's stress resultants
    ``(Nx, Ny, Nxy, Mx, My, Mxy)`` in the element frame (N/m, N·m/m)."""
    R, xl = element_frames(xyz)
    Dm, Db, _, _ = _constitutive(np.asarray(E, float), np.asarray(nu, float), np.asarray(t, float))
    dkq_T, gq = None, None
    if bending == "dkq":
        from twin.design.fe import dkq

        dkq_T = dkq.beta_rows(dkq._beta_nodes(xl))
    if membrane == "gq12":
        from twin.design.fe import gq12

        gq = gq12.drill_coefficients(xl)
    return _centre(xl, R, Dm, Db, dkq_T, gq)


def surface_von_mises(N: np.ndarray, M: np.ndarray, t: np.ndarray) -> np.ndarray:
    """(m, ...) larger of the two surface von Mises stresses σ(±t/2) = N/t ± 6M/t² (Pa)
    for resultants N, M of shape (m, 3, ...)."""
    t = np.asarray(t, float).reshape((-1,) + (1,) * (N.ndim - 2))
    vm = None
    for s in (-1.0, 1.0):
        sx, sy, txy = (N[:, k] / t + s * 6.0 * M[:, k] / t**2 for k in range(3))
        v = np.sqrt(sx**2 - sx * sy + sy**2 + 3 * txy**2)
        vm = v if vm is None else np.maximum(vm, v)
    return vm


def centre_stresses(xyz: np.ndarray, u_elem: np.ndarray, E, nu, t, bending: str = "mitc4",
                    membrane: str = "bilinear") -> dict[str, np.ndarray]:
    """Stress resultants and surface von Mises stress at element centres.

    Args:
        xyz: (m, 4, 3) node coordinates; u_elem: (m, 24) global element displacements.
    Returns:
        dict with ``N`` (m, 3) membrane forces (N/m), ``M`` (m, 3) moments (N·m/m),
        ``von_mises`` (m,) the larger surface von Mises stress (Pa).
    """
    NM = (centre_operator(xyz, E, nu, t, bending, membrane) @ u_elem[:, :, None])[:, :, 0]
    N, M = NM[:, :3], NM[:, 3:]
    return {"N": N, "M": M, "von_mises": surface_von_mises(N, M, t)}
