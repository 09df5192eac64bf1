"""Large-deflection bending of a long plate strip (cylindrical bending): the local panel check.

A flank of a corrugated shell between two fold lines, long compared with its width b,
bends under a normal pressure q like a strip of unit length (Timoshenko &
Woinowsky-Krieger, *Theory of Plates and Shells*, 2nd ed., 1959, §1–3).  When the edges
cannot come closer (``restraint="immovable"``), a deflection of a few sheet thicknesses
stretches the mid-surface and the strip carries the load partly as a membrane — for a
0.5 mm sheet 0.6 m wide under 0.5 kPa the membrane carries nearly all of it.  When the
edges are free to move in the plane of the strip (``"movable"``: an open corrugation whose
folds can spread) there is no such tension and the linear solution holds.

Governing equation (TWK eq. 7), x across the strip from 0 to b, w down, S ≥ 0 the axial
tension per unit length (N/m), D = E·t³/(12(1-ν²)):

    D·w'''' − S·w'' = q,    S = E·t/(1-ν²) · 1/(2b) · ∫₀ᵇ w'² dx   (immovable edges)

with w = 0 at both edges and w' = 0 (``edges="clamped"``) or w'' = 0 (``"simply_supported"``).
For a given S the solution is closed form (TWK eqs. 9 and 19, with u = (b/2)·√(S/D));
S is found by a scalar root search.  Units: Pa, m, N.
"""

from __future__ import annotations

import math

import numpy as np

from twin.errors import EvaluationError

__all__ = ["strip_bending", "flat_panels", "panel_check"]


def _shape(S: float, q: float, b: float, D: float, edges: str, x: np.ndarray) -> np.ndarray:
    """Deflection w(x) (m) of the strip under axial tension S (closed form)."""
    if 0.5 * b * math.sqrt(max(S, 0.0) / D) < 1e-3:  # plain bending (u → 0; the closed form cancels)
        if edges == "clamped":
            return q * x**2 * (b - x) ** 2 / (24 * D)
        return q * x * (b**3 - 2 * b * x**2 + x**3) / (24 * D)
    k = math.sqrt(S / D)
    u = 0.5 * k * b
    xi = x - 0.5 * b  # from the middle
    if u > 300:  # membrane: the string with boundary layers of width 1/k at the edges
        w = q * (0.25 * b**2 - xi**2) / (2 * S)
        layer = np.exp(-k * (0.5 * b - np.abs(xi)))
        if edges == "clamped":
            return w - q * b / (2 * S * k) * (1 - layer)
        return w - q / (S * k**2) * (1 - layer)
    # particular q(b²/4 − ξ²)/(2S) plus the symmetric homogeneous C·cosh(kξ) + C0
    if edges == "simply_supported":
        C = q / (S * k**2 * math.cosh(u))  # w''(±b/2) = 0
    else:
        C = q * b / (2 * S * k * math.sinh(u))  # w'(±b/2) = 0
    C0 = -C * math.cosh(u)  # w(±b/2) = 0
    return q * (0.25 * b**2 - xi**2) / (2 * S) + C * np.cosh(k * xi) + C0


def strip_bending(q: float, b: float, t: float, E: float, nu: float, edges: str = "clamped",
                  restraint: str = "immovable", n: int = 401) -> dict[str, float]:
    """Mid-span deflection and stresses of a long plate strip under uniform pressure.

    Args:
        q: pressure normal to the strip (Pa); b: width between the supported edges (m);
        t: thickness (m); E (Pa), nu: elastic constants.
        edges: ``"clamped"`` or ``"simply_supported"``.
        restraint: ``"immovable"`` (edges held in the plane: membrane action) or
            ``"movable"`` (no in-plane restraint: linear bending).
        n: integration points across the strip.
    Returns:
        ``w_m`` mid-span deflection, ``w_linear_m`` the small-deflection value,
        ``tension_N_per_m`` S, ``u`` = (b/2)√(S/D), ``stress_Pa`` the largest surface
        stress σ = S/t + 6·|M|/t² (at the edge when clamped, mid-span when simply supported).
    """
    if edges not in ("clamped", "simply_supported"):
        raise EvaluationError(f"strip_bending: edges must be 'clamped' or 'simply_supported', got {edges!r}")
    if restraint not in ("immovable", "movable"):
        raise EvaluationError(f"strip_bending: restraint must be 'immovable' or 'movable', got {restraint!r}")
    if min(b, t, E) <= 0 or not 0 <= nu < 0.5:
        raise EvaluationError(f"strip_bending: b {b!r}, t {t!r}, E {E!r} must be > 0 and 0 <= nu {nu!r} < 0.5")
    D = E * t**3 / (12 * (1 - nu**2))
    C = E * t / (1 - nu**2)
    x = np.linspace(0.0, b, n)
    q = abs(float(q))

    def stretch(S: float) -> float:
        w = _shape(S, q, b, D, edges, x)
        dw = np.gradient(w, x)
        return C / (2 * b) * float(np.trapezoid(dw**2, x)) - S

    S = 0.0
    if restraint == "immovable" and q > 0:
        from scipy.optimize import brentq

        hi = max(C / (2 * b) * float(np.trapezoid(np.gradient(_shape(0.0, q, b, D, edges, x), x) ** 2, x)), 1e-9)
        # stretch(0) > 0 >= stretch(hi): the tension of the linear deflection is an upper bound
        S = hi if stretch(hi) >= 0 else brentq(stretch, 0.0, hi, xtol=1e-12 * hi, rtol=1e-10)
    w = _shape(S, q, b, D, edges, x)
    mid = n // 2
    return {
        "w_m": float(w[mid]),
        "w_linear_m": float(_shape(0.0, q, b, D, edges, x)[mid]),
        "tension_N_per_m": float(S),
        "u": float(0.5 * b * math.sqrt(S / D)),
        "stress_Pa": float(S / t + 6 * _moment(S, q, b, D, edges) / t**2),
    }


def _moment(S: float, q: float, b: float, D: float, edges: str) -> float:
    """|M| (N·m/m) where it is largest: the clamped edge, or mid-span when simply supported."""
    if 0.5 * b * math.sqrt(max(S, 0.0) / D) < 1e-3:
        return q * b**2 / (12 if edges == "clamped" else 8)
    k = math.sqrt(S / D)
    u = 0.5 * k * b
    if edges == "clamped":  # M(±b/2) = q/k² − (q·b/(2k))·coth u
        coth = 1.0 if u > 300 else 1.0 / math.tanh(u)
        return abs(q / k**2 - q * b / (2 * k) * coth)
    sech = 0.0 if u > 300 else 1.0 / math.cosh(u)  # M(0) = (q/k²)(1 − sech u)
    return q / k**2 * (1 - sech)


def flat_panels(vertices: np.ndarray, faces, angle_deg: float = 5.0) -> np.ndarray:
    """Panel label (F,) of each face: faces joined across a shared edge where they meet at
    less than ``angle_deg`` (a flat lane seam, a shallow fold) form one panel, whose
    long edges are the real folds of the corrugation."""
    V = np.asarray(vertices, float)
    normals = []
    for f in faces:
        P = V[list(f)] - V[list(f)].mean(axis=0)
        n = 0.5 * np.sum(np.cross(P, np.roll(P, -1, axis=0)), axis=0)
        normals.append(n / max(np.linalg.norm(n), 1e-300))
    normals = np.array(normals)
    parent = list(range(len(faces)))

    def find(i):
        while parent[i] != i:
            parent[i] = parent[parent[i]]
            i = parent[i]
        return i

    owner: dict[tuple[int, int], int] = {}
    cos_max = math.cos(math.radians(angle_deg))
    for fi, f in enumerate(faces):
        for a, b in zip(f, tuple(f[1:]) + tuple(f[:1])):
            key = (min(a, b), max(a, b))
            if key in owner:
                fj = owner[key]
                if abs(normals[fi] @ normals[fj]) >= cos_max:
                    parent[find(fi)] = find(fj)
            else:
                owner[key] = fi
    roots = np.array([find(i) for i in range(len(faces))])
    return np.unique(roots, return_inverse=True)[1]


def panel_check(vertices, faces, face_piece, E, nu, t, rho, fy, snow: float, wind: float, self_weight: bool = True,
                angle_deg: float = 5.0) -> dict:
    """The local check of every flat panel (flank between folds) as a long plate strip.

    Per panel: width b = area / length (length: its extent along its principal axis),
    the thinnest sheet in it, the normal pressure q = (snow·|n_z| + ρ·t·g)·|n_z| or, when
    larger, wind + ρ·t·g·|n_z| (Pa), and :func:`strip_bending` with clamped edges (the
    neighbouring flanks hold the rotation), once with movable edges (linear: what an
    open corrugation whose folds can spread shows) and once immovable (membrane action:
    the lower bound a restrained panel reaches).

    Args:
        vertices (n, 3), faces, face_piece (F,); E, nu, t, rho, fy (P,) per piece (SI).
    Returns:
        ``panels`` count; ``max_width_m``; ``max_linear_m`` / ``max_membrane_m`` the
        largest mid-panel deflection of the two bounds; ``max_stress_linear_Pa`` /
        ``max_stress_membrane_Pa`` and the utilisations (/ f_y); ``governing`` the panel
        of the largest linear deflection (``width_m``, ``thickness_m``, ``q_Pa``).
    """
    from twin.constants import GRAVITY

    V = np.asarray(vertices, float)
    face_piece = np.asarray(face_piece, int)
    lab = flat_panels(V, faces, angle_deg)
    out = {"panels": int(lab.max()) + 1 if len(lab) else 0, "max_width_m": 0.0, "max_linear_m": 0.0,
           "max_membrane_m": 0.0, "max_stress_linear_Pa": 0.0, "max_stress_membrane_Pa": 0.0,
           "max_utilisation_linear": 0.0, "max_utilisation_membrane": 0.0, "governing": None}
    for k in range(out["panels"]):
        fs = np.flatnonzero(lab == k)
        idx = sorted({int(v) for f in fs for v in faces[f]})
        P = V[idx] - V[idx].mean(axis=0)
        axes = np.linalg.svd(P, full_matrices=False)[2]
        vec = sum(0.5 * np.sum(np.cross(V[list(faces[f])] - V[list(faces[f])].mean(axis=0),
                                        np.roll(V[list(faces[f])] - V[list(faces[f])].mean(axis=0), -1, axis=0)), axis=0)
                  for f in fs)
        area = float(np.linalg.norm(vec))
        nz = abs(float(vec[2])) / max(area, 1e-300)
        length = float(np.ptp(P @ axes[0]))
        b = area / max(length, 1e-9)
        p = min((int(face_piece[f]) for f in fs), key=lambda i: t[i])
        g = rho[p] * t[p] * GRAVITY * nz if self_weight else 0.0
        q = max((snow * nz) * nz + g, wind + g)
        lin = strip_bending(q, b, t[p], E[p], nu[p], "clamped", "movable")
        mem = strip_bending(q, b, t[p], E[p], nu[p], "clamped", "immovable")
        out["max_width_m"] = max(out["max_width_m"], b)
        out["max_membrane_m"] = max(out["max_membrane_m"], mem["w_m"])
        out["max_stress_linear_Pa"] = max(out["max_stress_linear_Pa"], lin["stress_Pa"])
        out["max_stress_membrane_Pa"] = max(out["max_stress_membrane_Pa"], mem["stress_Pa"])
        out["max_utilisation_linear"] = max(out["max_utilisation_linear"], lin["stress_Pa"] / fy[p])
        out["max_utilisation_membrane"] = max(out["max_utilisation_membrane"], mem["stress_Pa"] / fy[p])
        if lin["w_m"] > out["max_linear_m"]:
            out["max_linear_m"] = lin["w_m"]
            out["governing"] = {"panel": k, "faces": fs.tolist(), "width_m": b, "thickness_m": float(t[p]), "q_Pa": q}
    return out
