"""Air bending on a U/V die: stroke <-> bend angle, inside radius, bend allowance, limits.

Angles are *bend angles* (0 = flat).  On a symmetric die both flanges rotate by the same
*flange angle* ``a`` from the horizontal, so the bend angle is ``theta = 2 a``.

Stroke-angle relation (derivation)
----------------------------------
Put the die shoulders' centres at ``(+-W, 0)`` with ``W = V / 2`` (V is the distance between
the shoulder-radius centres).  The flat sheet rests on the shoulders: its lower face at
``z = Rd``.  Under load the sheet is a circular arc of inside radius ``R`` (the punch nose, or
the larger natural radius the sheet forms, see :func:`inside_radius`) joined to two straight
flanges, each tangent to the arc and to a shoulder.  Take the right flange: its lower face is
the line through the shoulder-tangent point with unit normal ``n = (-sin a, cos a)``.  The
shoulder centre ``S = (W, 0)`` lies ``Rd`` below that line and the arc's centre
``P = (0, z_p)`` lies ``R + t`` above it, so ``n . (P - S) = Rd + R + t``:

    W sin a + z_p cos a = R + Rd + t     =>     z_p = (R + Rd + t - W sin a) / cos a.

At first contact (``a = 0``) ``z_p = R + Rd + t``; the stroke (vertical travel past first
contact) is ``y = (R + Rd + t) - z_p``:

    y = W tan a - (R + Rd + t)(sec a - 1)                              (1)

which is ../shared/DESIGN.md's formula with ``W = V/2`` and ``R`` the inside radius (the punch
radius Rp when the sheet wraps the punch).  Inverse: with ``u = tan(a/2)``, ``tan a = 2u/(1-u^2)``
and ``sec a - 1 = 2u^2/(1-u^2)``, (1) becomes ``(2K - y) u^2 - 2 W u + y = 0`` with
``K = R + Rd + t``, whose root in [0, 1) in a cancellation-free form is

    u = y / (W + sqrt(W^2 - (2K - y) y)),      a = 2 atan(u).          (2)

(1) increases monotonically in ``a`` on [0, pi/2) when ``W > K`` (``dy/da = sec a (W sec a - K tan a)``),
which :func:`check_fold` requires.

Inside radius, K-factor, bend allowance
---------------------------------------
Inside radius ``Ri = max(Rp, f V)`` with ``f`` per metal (:mod:`twin.fab.tooling`).  The neutral
fibre lies ``K t`` from the inside face; DIN 6935 (bending of flat steel products) gives the
correction factor ``k = 0.65 + 0.5 log10(Ri / t)`` (``k <= 1``, for ``Ri/t <= 5``) with the neutral
fibre at ``k t / 2``, so ``K = k / 2`` (at most 0.5).  Bend allowance (the arc length of the
neutral fibre) ``BA = theta (Ri + K t)``; outside set-back ``OSSB = tan(theta/2) (Ri + t)``;
bend deduction ``BD = 2 OSSB - BA`` (flat length = sum of outside flange lengths - BD).

Flat-pattern correction against the form-finding: the design models a fold as two planar
mid-surfaces meeting on the fold line (a sharp fold), whose flat length across the bend is
``2 tan(theta/2) (Ri + t/2)`` between the tangent lines; the real sheet needs the bend
allowance there, so the flat pattern is off by ``BA - 2 tan(theta/2) (Ri + t/2)`` per fold
(:func:`flat_correction`, negative: the real part needs less sheet); the plan applies it to
the cut outline, fold lines and holes (:func:`twin.fab.flat.flat_pattern`).  At the target angle,
with the loaded radius (spring-back changes the radius by well under 1 %).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from twin.errors import FabricationError
from twin.fab.tooling import DEFAULT_TOOLING, MAX_V_OVER_T, MIN_V_OVER_T, radius_factor, thickness_range
from twin.records.fab import Tooling
from twin.records.stock import Material

__all__ = [
    "MAX_FLANGE_ANGLE_RAD",
    "inside_radius",
    "stroke_from_flange_angle",
    "flange_angle_from_stroke",
    "stroke_for_angle",
    "angle_for_stroke",
    "max_bend_angle",
    "min_flange_length",
    "k_factor",
    "bend_allowance",
    "outside_setback",
    "bend_deduction",
    "flat_correction",
    "BendGeometry",
    "check_fold",
    "thickness_message",
    "fold_location",
]

#: Beyond this flange angle (80 deg, a 160 deg bend) the stroke grows without bound and the
#: flanges approach the die walls: no fold is planned past it.
MAX_FLANGE_ANGLE_RAD = math.radians(80.0)


def inside_radius(material: Material, thickness: float, tooling: Tooling = DEFAULT_TOOLING) -> float:
    """Inside bend radius under load (m): ``max(Rp, f(material) * V)``.  ``thickness`` unused
    by the rule (kept for the signature a thickness-dependent rule would need)."""
    del thickness
    return max(tooling.punch_radius, radius_factor(material) * tooling.die_v)


def _k(radius: float, thickness: float, tooling: Tooling) -> float:
    return radius + tooling.die_shoulder_radius + thickness


def stroke_from_flange_angle(a: float, half_v: float, k: float) -> float:
    """Equation (1): stroke (m) for flange angle ``a`` (rad), ``half_v = V/2``, ``k = R + Rd + t`` (m)."""
    return half_v * math.tan(a) - k * (1.0 / math.cos(a) - 1.0)


def flange_angle_from_stroke(y: float, half_v: float, k: float) -> float:
    """Equation (2): flange angle (rad) for stroke ``y`` (m); inverse of :func:`stroke_from_flange_angle`."""
    if y <= 0:
        return 0.0
    disc = half_v * half_v - (2.0 * k - y) * y
    if disc < 0:  # past the top of the curve (only when half_v <= k): no real angle
        raise FabricationError(f"stroke {y * 1e3:.3f} mm has no bend angle on this die (V/2 <= R + Rd + t)")
    return 2.0 * math.atan(y / (half_v + math.sqrt(disc)))


def stroke_for_angle(angle: float, material: Material, thickness: float,
                     tooling: Tooling = DEFAULT_TOOLING) -> float:
    """Stroke (m) that makes the loaded bend angle ``angle`` (rad) on ``tooling``."""
    r = inside_radius(material, thickness, tooling)
    return stroke_from_flange_angle(angle / 2.0, tooling.die_v / 2.0, _k(r, thickness, tooling))


def angle_for_stroke(stroke: float, material: Material, thickness: float,
                     tooling: Tooling = DEFAULT_TOOLING) -> float:
    """Loaded bend angle (rad) that the stroke ``stroke`` (m) makes on ``tooling``."""
    r = inside_radius(material, thickness, tooling)
    return 2.0 * flange_angle_from_stroke(stroke, tooling.die_v / 2.0, _k(r, thickness, tooling))


def max_bend_angle(material: Material, thickness: float, tooling: Tooling = DEFAULT_TOOLING) -> float:
    """Largest loaded bend angle (rad) the die makes: the stroke may not exceed the die depth
    (the sheet's lowest point stays above the channel floor) nor the flange angle 80 deg."""
    r = inside_radius(material, thickness, tooling)
    w, k = tooling.die_v / 2.0, _k(r, thickness, tooling)
    if w <= k:
        return 0.0
    a_depth = flange_angle_from_stroke(tooling.die_depth, w, k) if tooling.die_depth < _ymax(w, k) else math.inf
    return 2.0 * min(MAX_FLANGE_ANGLE_RAD, a_depth)


def _ymax(w: float, k: float) -> float:
    return stroke_from_flange_angle(MAX_FLANGE_ANGLE_RAD, w, k)


def min_flange_length(loaded_angle: float, tooling: Tooling = DEFAULT_TOOLING) -> float:
    """Shortest flange (fold line to sheet edge, m) that stays on the shoulder at the loaded
    angle: the flange spans ``(V/2) / cos(a)`` to the shoulder; at small angles this is the
    half die opening, at a 90 deg bend ~0.71 V (shop tables give ~0.7-0.8 V)."""
    return tooling.die_v / 2.0 / math.cos(loaded_angle / 2.0)


def k_factor(radius: float, thickness: float) -> float:
    """K-factor (neutral fibre offset / t, in (0, 0.5]) after DIN 6935: ``(0.65 + 0.5 log10(Ri/t)) / 2``."""
    if radius <= 0 or thickness <= 0:
        raise FabricationError(f"k_factor needs positive radius and thickness, got {radius!r}, {thickness!r}")
    k = 0.65 + 0.5 * math.log10(radius / thickness)
    return min(1.0, max(0.0, k)) / 2.0


def bend_allowance(angle: float, radius: float, thickness: float, k: float | None = None) -> float:
    """Arc length of the neutral fibre (m): ``theta (Ri + K t)``; ``k`` defaults to :func:`k_factor`."""
    if k is None:
        k = k_factor(radius, thickness)
    return angle * (radius + k * thickness)


def outside_setback(angle: float, radius: float, thickness: float) -> float:
    """Outside set-back (m): ``tan(theta/2) (Ri + t)``."""
    return math.tan(angle / 2.0) * (radius + thickness)


def flat_correction(angle: float, radius: float, thickness: float, k: float | None = None) -> float:
    """Real neutral-fibre length across a bend minus the sharp-fold mid-surface length (m)."""
    return bend_allowance(angle, radius, thickness, k) - 2.0 * math.tan(angle / 2.0) * (radius + thickness / 2.0)


def bend_deduction(angle: float, radius: float, thickness: float, k: float | None = None) -> float:
    """Bend deduction (m): ``2 OSSB - BA``; flat length = sum of outside flange lengths - BD."""
    return 2.0 * outside_setback(angle, radius, thickness) - bend_allowance(angle, radius, thickness, k)


@dataclass(frozen=True)
class BendGeometry:
    """The die-side facts of one bend (SI): inside radius, stroke and their limits."""

    inside_radius: float
    stroke: float
    max_angle: float
    min_flange: float
    k_factor: float
    bend_allowance: float


def check_fold(material: Material, thickness: float, loaded_angle: float,
               flange_lengths: tuple[float, float] | None = None,
               tooling: Tooling = DEFAULT_TOOLING, piece: str | None = None,
               fold: int | str | None = None, target_angle: float | None = None) -> BendGeometry:
    """Check that the die can make a fold and return its geometry.

    Args:
        material: the sheet's material.
        thickness: sheet thickness (m).
        loaded_angle: bend angle under load (rad), i.e. the compensated angle.
        flange_lengths: the shortest distances from the fold line to the sheet edge on
            either side (m), or ``None`` to skip that check.
        piece, fold: where the fold belongs (for error messages).
        target_angle: the angle wanted after spring-back (rad), named in messages.

    Raises:
        FabricationError: thickness outside the die's range, angle outside (0, max], or a
            flange shorter than :func:`min_flange_length`; the message names piece and fold.
    """
    loc = fold_location(piece, fold)
    t_lo, t_hi = thickness_range(tooling)
    if not (isinstance(thickness, (int, float)) and t_lo <= thickness <= t_hi):
        raise FabricationError(thickness_message(loc, thickness, tooling))
    r = inside_radius(material, thickness, tooling)
    w, k = tooling.die_v / 2.0, _k(r, thickness, tooling)
    if w <= k:
        raise FabricationError(
            f"{loc}die opening V = {tooling.die_v * 1e3:g} mm is too narrow for inside radius "
            f"{r * 1e3:.3g} mm + shoulder {tooling.die_shoulder_radius * 1e3:g} mm + thickness {_mm(thickness)}; "
            f"V/2 must exceed R + Rd + t"
        )
    a_max = max_bend_angle(material, thickness, tooling)
    if not (0.0 < loaded_angle <= a_max):
        wanted = (f"target bend angle {math.degrees(target_angle):.2f} deg needs a loaded angle of "
                  f"{math.degrees(loaded_angle):.2f} deg" if target_angle is not None
                  else f"loaded bend angle {math.degrees(loaded_angle):.2f} deg")
        raise FabricationError(
            f"{loc}{wanted}, out of range: this die bends {_mm(thickness)} {material.name} to at most "
            f"{math.degrees(a_max):.1f} deg under load (stroke <= die depth {tooling.die_depth * 1e3:g} mm, "
            f"flange angle <= 80 deg)"
        )
    lmin = min_flange_length(loaded_angle, tooling)
    if flange_lengths is not None:
        short = min(flange_lengths)
        if short < lmin:
            raise FabricationError(
                f"{loc}flange {short * 1e3:.1f} mm is too short for the die: a {math.degrees(loaded_angle):.1f} deg "
                f"bend on V = {tooling.die_v * 1e3:g} mm needs >= {lmin * 1e3:.1f} mm on each side "
                f"(half the die opening / cos of the flange angle)"
            )
    kf = k_factor(r, thickness)
    return BendGeometry(
        inside_radius=r,
        stroke=stroke_from_flange_angle(loaded_angle / 2.0, w, k),
        max_angle=a_max,
        min_flange=lmin,
        k_factor=kf,
        bend_allowance=bend_allowance(loaded_angle, r, thickness, kf),
    )


def fold_location(piece: str | None, fold: int | str | None) -> str:
    """``"piece P7, fold 2: "`` (or the parts that are known) for error messages."""
    parts = ([f"piece {piece}"] if piece is not None else []) + ([f"fold {fold}"] if fold is not None else [])
    return ", ".join(parts) + ": " if parts else ""


def thickness_message(loc: str, thickness: object, tooling: Tooling) -> str:
    """The error text for a thickness outside the die's range."""
    t_lo, t_hi = thickness_range(tooling)
    hint = ""
    if isinstance(thickness, (int, float)) and thickness >= 0.1:
        hint = " (millimetres given as metres? 1 mm is 0.001)"
    shown = f"{thickness:g} m" if isinstance(thickness, (int, float)) else repr(thickness)
    return (f"{loc}thickness {shown} is out of range for die opening V = {tooling.die_v * 1e3:g} mm; "
            f"valid {t_lo:.3g}-{t_hi:.3g} m ({t_lo * 1e3:.3g}-{t_hi * 1e3:.3g} mm, V/{MAX_V_OVER_T:g} .. V/{MIN_V_OVER_T:g}){hint}")


def _mm(t: object) -> str:
    return f"{t * 1e3:.3g} mm" if isinstance(t, (int, float)) else repr(t)
