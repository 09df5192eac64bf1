"""GQ12 membrane quadrilateral with drilling rotations, vectorised over elements.

Long Yu-qiu, Xu Yin, "Generalized conforming quadrilateral membrane element with vertex
rigid rotational freedom", Computers & Structures 52 (1994) 749–755; the membrane of
OpenSees' ShellDKGQ (L. Wang, X. Lu et al.), whose formulation this follows so that
DKQ + GQ12 is checked against ShellDKGQ on the same mesh.

The in-plane displacements are the bilinear ones plus, per corner i, a drilling field
``(u, v) += θz_i · (Nu_i(ξ, η), Nv_i(ξ, η))`` whose natural derivatives are

    Nu_i,ξ = ⅛[−2 sᵢ ξ (b₁ + b₃ tᵢ)(1 + tᵢ η) + sᵢ tᵢ (1 − η²)(b₂ + b₃ sᵢ)]
    Nu_i,η = ⅛[sᵢ tᵢ (1 − ξ²)(b₁ + b₃ tᵢ) − 2 tᵢ η (b₂ + b₃ sᵢ)(1 + sᵢ ξ)]
    Nv_i,· = the same with (a₁, a₂, a₃) in place of (b₁, b₂, b₃) and the sign changed,

with (sᵢ, tᵢ) the corner's natural coordinates and a₁ = ¼Σ sᵢ xᵢ, a₂ = ¼Σ tᵢ xᵢ,
a₃ = ¼Σ sᵢ tᵢ xᵢ (b's the same with y): the geometry's bilinear coefficients, so the
fields are translation invariant.  There is no drilling penalty (as in ShellDKGQ); the
drilling rotation is tied to the in-plane motion by these fields alone.

Strains ε = (∂u/∂x, ∂v/∂y, ∂u/∂y + ∂v/∂x); 2×2 Gauss like the rest of the element.
"""

from __future__ import annotations

import numpy as np

__all__ = ["membrane_b", "drill_coefficients"]

_S = np.array([-1.0, 1.0, 1.0, -1.0])
_T = np.array([-1.0, -1.0, 1.0, 1.0])


def drill_coefficients(xl: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Bilinear geometry coefficients (a, b), each (m, 3): a = ¼Σ(s, t, st)·x, b the same with y.

    Args:
        xl: (m, 4, 2) local corner coordinates (m).
    """
    basis = 0.25 * np.stack([_S, _T, _S * _T])  # (3, 4)
    a = xl[:, :, 0] @ basis.T
    b = xl[:, :, 1] @ basis.T
    return a, b


def _drill_natural(c: np.ndarray, xi: float, eta: float) -> np.ndarray:
    """(m, 2, 4) natural derivatives (∂/∂ξ, ∂/∂η) of the drilling field for coefficients c (m, 3)."""
    c1, c2, c3 = c[:, 0:1], c[:, 1:2], c[:, 2:3]  # (m, 1)
    p = c1 + c3 * _T  # (m, 4)
    q = c2 + c3 * _S
    d_xi = 0.125 * (-2.0 * _S * xi * p * (1.0 + _T * eta) + _S * _T * (1.0 - eta**2) * q)
    d_eta = 0.125 * (_S * _T * (1.0 - xi**2) * p - 2.0 * _T * eta * q * (1.0 + _S * xi))
    return np.stack([d_xi, d_eta], axis=1)


def membrane_b(dN: np.ndarray, Jinv: np.ndarray, ab: tuple[np.ndarray, np.ndarray], xi: float, eta: float) -> np.ndarray:
    """GQ12 membrane B matrix (m, 3, 24) at (ξ, η) over the element's 24 local DOFs
    (node-major u, v, w, θx, θy, θz).

    Args:
        dN: (m, 2, 4) Cartesian derivatives (∂/∂x, ∂/∂y) of the bilinear shape functions;
        Jinv: (m, 2, 2) inverse Jacobian at (ξ, η) (rows ∂/∂x, ∂/∂y from ∂/∂ξ, ∂/∂η);
        ab: :func:`drill_coefficients`.
    """
    a, b = ab
    du = Jinv @ _drill_natural(b, xi, eta)  # (m, 2, 4): Nu,x Nu,y
    dv = -(Jinv @ _drill_natural(a, xi, eta))  # Nv,x Nv,y
    m = dN.shape[0]
    B = np.zeros((m, 3, 4, 6))
    B[:, 0, :, 0] = dN[:, 0]
    B[:, 1, :, 1] = dN[:, 1]
    B[:, 2, :, 0] = dN[:, 1]
    B[:, 2, :, 1] = dN[:, 0]
    B[:, 0, :, 5] = du[:, 0]
    B[:, 1, :, 5] = dv[:, 1]
    B[:, 2, :, 5] = du[:, 1] + dv[:, 0]
    return B.reshape(m, 3, 24)
