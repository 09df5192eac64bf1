"""Elasto-plastic fold hinges: stiffness and yield moment from E, σ_y, UTS, t and fold length.

A fold of a sheet (thickness t, fold length L) is lumped into one hinge between two rigid
panels.  MuJoCo 4 joints have native ideal elasto-plasticity: a joint spring of stiffness
``k`` whose reference shifts permanently once the spring displacement exceeds
``springyield`` (``mjData.plastic``).  The hinge moment is therefore the
elastic–perfectly-plastic curve M(θ) = k (θ − θ_p) with |M| ≤ M_h = k · springyield, and
on release the fold springs back by exactly M_h / k (less whatever load stays on it).

Physical part (derivation; SI units)
------------------------------------
* Plane-strain modulus E' = E / (1 − ν²) (a sheet bent across a long fold line).
* Section: I = L t³ / 12.  First yield M_y = σ_y L t² / 6; fully plastic M_p = σ_y L t² / 4
  (rectangular section, elastic–perfectly-plastic material; e.g. Timoshenko & Gere,
  *Mechanics of Materials*, plastic bending of beams).
* Strain hardening: the fibres of a real bend are far past yield.  A Hollomon law
  σ = K εⁿ is fitted through the library's σ_y (at ε_y = 0.002 + σ_y/E) and UTS (Considère:
  necking at true strain n, so UTS_eng = K nⁿ e⁻ⁿ) — no data beyond the materials table.
  The outer-fibre strain of a bend with inside radius Ri is ε_s = ln(1 + t / (2 Ri + t)),
  and integrating σ = K (ε_s · 2y/t)ⁿ over the section gives the hinge moment

      M_h = (L t² / 4) · K ε_sⁿ · 2 / (n + 2)      (≥ M_p; = M_p when n → 0, K εⁿ → σ_y).

* Elastic unloading of the bend zone: the arc of the bend (neutral length
  L_arc = (Ri + t/2) θ_loaded) unloads its curvature by ΔM/(E' I) everywhere, so a hinge
  standing for it has k = E' I / L_b with L_b = L_arc.  This alone reproduces the
  closed-form elastic spring-back to first order (Δθ/θ = 3 Ri σ/(E t), Gardiner 1957).

Calibrated part
---------------
With L_b = L_arc the model predicts spring-back below what shops see (as the closed form
does; ../shared/DESIGN.md), by a factor 1.0–1.9 here.  The *effective bend-zone length*
L_b = c · L_arc carries what the lumped model leaves out (elastic unbending of the flanges
over the die span, the Bauschinger effect, anisotropy), with c = s_ref / s_phys: the
reference spring-back over the physical one for a 90° bend of that metal and Ri/t.

Reference (:func:`reference_springback`): the published press-brake ranges for 90° bends,
1–3° mild steel, 2–5° 5052-H32, 3–7° 304 (../shared/DESIGN.md; shop tables such as
Trumpf's *Bending technology*), 2–4° half-hard copper (no shop range published; the fab
stage's assumption, twin/fab/springback.py).  Spring-back rises with Ri/t, so within a
range the reference is placed by log(Ri/t) between the stock's thinnest (0.5 mm: near the
top) and thickest (2 mm: near the bottom) sheet on the cell's default die, using the
inner 80 % of the range (a shop range's ends are its least typical values).  These are
the calibration data standing in for the paper's physical test bends; give measured ones
through ``reference`` (a spring-back table file) and the same formula re-calibrates.
:func:`calibration_factor` reports c (printed by ``twin sim calibrate``).

Beyond that span (a thin sheet on a wide die of the set: 0.5 mm on U40 has Ri/t = 13, on
U80 26, against 6.4 at most on the default die) c is carried at the span's end, and the
physical part scales the spring-back with Ri/t.  (Placing the reference by log(Ri/t) but
clamping it at the range's end, as before, gave c down to 0.27: the hinge sprang back less
than a quarter of the elastic theory's value, and fab's compensation, which takes the elastic
floor there, over-bent such folds by ~1 deg in the rehearsal.)  Both parts depend on Ri/t
alone (M_h ∝ t², ε_s and L_arc/t are functions of Ri/t), so carrying c is exact in that sense.

Numerical part (not physical)
-----------------------------
``armature`` (added rotational inertia on the hinge) sets the hinge's natural frequency to
``omega`` (default 150 rad/s) so that the explicit spring is stable at the 1 ms step; the
fold is quasi-static (punch travel over ≥ 0.5 s ≫ 2π/omega = 42 ms), so inertia does not
change the equilibrium angles.  ``damping`` gives the hinge a damping ratio ``zeta``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

from twin.errors import SimulationError
from twin.records.fab import Tooling
from twin.records.stock import Material

__all__ = ["Hollomon", "hollomon_fit", "HingeParams", "hinge_params", "physical_springback",
           "reference_springback", "calibration_factor", "plane_strain_modulus", "SHOP_SPRINGBACK_RANGES_DEG"]


def plane_strain_modulus(m: Material) -> float:
    """E' = E / (1 − ν²) (Pa)."""
    return m.youngs_modulus / (1.0 - m.poisson ** 2)


@dataclass(frozen=True)
class Hollomon:
    """σ = K εⁿ (Pa), fitted through σ_y and UTS of a material."""

    K: float
    n: float

    def stress(self, strain: float) -> float:
        return self.K * strain ** self.n


@lru_cache(maxsize=64)
def _hollomon(sy: float, uts: float, E: float) -> Hollomon:
    ey = 0.002 + sy / E
    target = math.log(sy / uts)

    def f(n: float) -> float:  # log(σ_y / UTS) predicted by the law minus observed
        return n * math.log(ey / n) + n - target

    lo, hi = 1e-4, 0.9
    if f(lo) * f(hi) > 0:
        raise SimulationError(f"cannot fit a hardening law to yield {sy / 1e6:.0f} MPa and UTS {uts / 1e6:.0f} MPa")
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        if f(lo) * f(mid) <= 0:
            hi = mid
        else:
            lo = mid
    n = 0.5 * (lo + hi)
    K = uts * math.exp(n) / n ** n
    return Hollomon(K=K, n=n)


def hollomon_fit(m: Material) -> Hollomon:
    """Hollomon law through the material's yield strength and UTS (module docstring)."""
    return _hollomon(m.yield_strength, m.uts, m.youngs_modulus)


def _moment_physics(m: Material, t: float, L: float, ri: float) -> tuple[float, float, float, float]:
    """(M_y, M_p, M_h, ε_s) for a bend with inside radius ``ri``."""
    sy = m.yield_strength
    my = sy * L * t * t / 6.0
    mp = sy * L * t * t / 4.0
    eps = math.log(1.0 + t / (2.0 * ri + t))
    h = hollomon_fit(m)
    mh = max(mp, L * t * t / 4.0 * h.stress(eps) * 2.0 / (h.n + 2.0))
    return my, mp, mh, eps


def physical_springback(m: Material, t: float, ri: float, loaded_angle: float) -> float:
    """Spring-back (rad) of the uncalibrated hinge: M_h L_arc / (E' I) (independent of L)."""
    _, _, mh, _ = _moment_physics(m, t, 1.0, ri)
    larc = (ri + t / 2.0) * loaded_angle
    return mh * larc / (plane_strain_modulus(m) * t ** 3 / 12.0)


#: Published spring-back ranges (deg) for 90° bends per metal (module docstring).
SHOP_SPRINGBACK_RANGES_DEG = {
    "galvanized_steel": (1.0, 3.0),
    "aluminium": (2.0, 5.0),
    "stainless_steel": (3.0, 7.0),
    "copper": (2.0, 4.0),
}
#: Stock thickness span (m) over which a range is spread (METHOD.md: 0.5–2 mm).
_T_SPAN = (0.0005, 0.002)
_INNER = 0.8


def reference_springback(material: Material, thickness: float, tooling: Tooling | None = None) -> float | None:
    """Reference spring-back (rad) of a 90° bend, or None for a metal without a shop range."""
    from twin.fab.bending import inside_radius
    from twin.fab.tooling import DEFAULT_TOOLING

    rng = SHOP_SPRINGBACK_RANGES_DEG.get(material.name)
    if rng is None:
        return None
    lo, hi = rng
    x = math.log(inside_radius(material, thickness, tooling or DEFAULT_TOOLING) / thickness)
    x_thin = math.log(inside_radius(material, _T_SPAN[0], DEFAULT_TOOLING) / _T_SPAN[0])
    x_thick = math.log(inside_radius(material, _T_SPAN[1], DEFAULT_TOOLING) / _T_SPAN[1])
    u = min(1.0, max(0.0, (x - x_thick) / (x_thin - x_thick)))  # 0 thick .. 1 thin
    return math.radians(lo + (hi - lo) * ((1 - _INNER) / 2 + _INNER * u))


def _reference_from_table(material: Material, thickness: float, path: str) -> float | None:
    from twin.fab.bending import angle_for_stroke

    table = _load_table(path)
    best = None
    for e in table.entries:
        if e.metal == material.name:
            d = abs(math.log(e.thickness / thickness))
            if best is None or d < best[0]:
                loaded = angle_for_stroke(e.stroke_m, material, e.thickness, table.tooling)
                # scale to a 90° bend by the ratio model (spring-back proportional to the bend)
                best = (d, math.radians(e.springback_deg) * (math.pi / 2) / loaded)
    return None if best is None else best[1]


@lru_cache(maxsize=8)
def _load_table(path: str):
    from twin.fab.springback import SpringbackTable

    return SpringbackTable.load(path)


def calibration_factor(material: Material, thickness: float, tooling: Tooling | None = None,
                       reference: str | None = None) -> float:
    """c = s_ref / s_phys for a 90° bend (1.0 for a metal without reference data).

    ``reference``: a spring-back table file of measured bends (the nearest thickness of
    the metal is used); default the shop ranges (:func:`reference_springback`).
    """
    from twin.fab.bending import inside_radius
    from twin.fab.tooling import DEFAULT_TOOLING

    tl = tooling or DEFAULT_TOOLING
    if reference is None:
        # both the reference and the physical part depend on Ri/t alone; outside the span the
        # reference was placed over (0.5-2 mm on the default die) c is carried at its end,
        # and the physics scales the spring-back with Ri/t beyond it (module docstring)
        rt = inside_radius(material, thickness, tl) / thickness
        span = sorted(inside_radius(material, t, DEFAULT_TOOLING) / t for t in _T_SPAN)
        rt_c = min(max(rt, span[0]), span[1])
        thickness = inside_radius(material, thickness, DEFAULT_TOOLING) / rt_c
        tl = DEFAULT_TOOLING
    ref = (reference_springback(material, thickness, tl) if reference is None
           else _reference_from_table(material, thickness, str(reference)))
    if ref is None:
        return 1.0
    ri = inside_radius(material, thickness, tl)
    # the reference is the spring-back *after* reaching 90 deg: loaded = 90 deg + ref
    phys = physical_springback(material, thickness, ri, math.pi / 2 + ref)
    return ref / phys


@dataclass(frozen=True)
class HingeParams:
    """One fold hinge (SI).

    Attributes:
        stiffness: k (N m/rad).  yield_moment: M_h (N m), the plateau.  springyield: M_h/k (rad).
        first_yield_moment: M_y = σ_y L t²/6.  plastic_moment: M_p = σ_y L t²/4.
        surface_strain: ε_s.  bend_zone_length: L_b (m).  arc_length: L_arc (m).
        inside_radius: Ri (m).  armature (kg m²) and damping (N m s/rad): numerical.
        calibrated: whether L_b includes the calibration factor.
    """

    stiffness: float
    yield_moment: float
    springyield: float
    first_yield_moment: float
    plastic_moment: float
    surface_strain: float
    bend_zone_length: float
    arc_length: float
    inside_radius: float
    armature: float
    damping: float
    calibrated: bool

    @property
    def springback(self) -> float:
        """Spring-back (rad) on release from the plateau: M_h / k."""
        return self.yield_moment / self.stiffness


def hinge_params(material: Material, thickness: float, fold_length: float, loaded_angle: float,
                 tooling: Tooling | None = None, calibrated: bool = True, hardening: bool = True,
                 omega: float = 150.0, zeta: float = 0.5, reference: str | None = None) -> HingeParams:
    """Hinge parameters of a fold (module docstring).

    Args:
        material, thickness (m), fold_length (m): the sheet and the fold.
        loaded_angle: bend angle under load (rad) the fold is made to (sets L_arc).
        tooling: the die (sets the inside radius); default the fab stage's default tooling.
        calibrated: apply the bend-zone calibration (else L_b = L_arc, the physical floor).
        hardening: use the hardened plateau M_h (else M_p, elastic–perfectly-plastic).
        omega, zeta: numerical hinge frequency (rad/s) and damping ratio.
    """
    from twin.fab.bending import inside_radius
    from twin.fab.tooling import DEFAULT_TOOLING

    tl = tooling or DEFAULT_TOOLING
    for name, v in (("thickness", thickness), ("fold_length", fold_length)):
        if not (isinstance(v, (int, float)) and v > 0 and math.isfinite(v)):
            raise SimulationError(f"hinge {name} = {v!r} m is invalid; expected a positive length")
    if not (0 < loaded_angle < math.pi):
        raise SimulationError(f"loaded angle {loaded_angle!r} rad is invalid; expected 0 < angle < pi")
    ri = inside_radius(material, thickness, tl)
    my, mp, mh, eps = _moment_physics(material, thickness, fold_length, ri)
    larc = (ri + thickness / 2.0) * loaded_angle
    lb = larc
    if calibrated:
        lb = larc * calibration_factor(material, thickness, tl, reference)
    k = plane_strain_modulus(material) * fold_length * thickness ** 3 / 12.0 / lb
    m_plateau = mh if hardening else mp
    arm = k / omega ** 2
    return HingeParams(stiffness=k, yield_moment=m_plateau, springyield=m_plateau / k, first_yield_moment=my,
                       plastic_moment=mp, surface_strain=eps, bend_zone_length=lb, arc_length=larc,
                       inside_radius=ri, armature=arm, damping=2.0 * zeta * math.sqrt(k * arm), calibrated=calibrated)
