"""One fold, planned: the die from the set, compensation, die checks, stroke, force, verdict.

Choosing the die (:func:`choose_die`)
-------------------------------------
The cell has a die set (:data:`twin.fab.tooling.DIE_SET`, U20/U40/U60/U80).  A wider die
needs less force (``F = C UTS L t^2 / V``, :mod:`twin.fab.force`) but bends a larger inside
radius (``Ri ~ 0.14-0.20 V``), needs longer flanges (``>= (V/2) / cos(a)`` each side,
:func:`twin.fab.bending.min_flange_length`) and springs back more (the spring-back ratio
grows with ``Ri/t``, :mod:`twin.fab.springback`).  So, per fold:

1. a die is *feasible* when the thickness is in its range (V/160 .. V/6), its depth and the
   80 deg flange-angle limit allow the compensated angle, and both flanges are long enough;
2. of the feasible dies, the **narrowest the robot can push** (force <= the robot's pushing
   capacity, :mod:`twin.fab.robot`) — the most accurate robotic fold.  The force is that of
   the hardest *press*: the punch blade (120 mm) bends a fold longer than itself, or one
   whose whole length is too much force, in several presses (:mod:`twin.fab.strokes`), and
   each press's force acts on the sheet under the blade only;
3. none pushable: the **widest feasible die** (the least force), folded *manual*;
4. the flanges too short for every die (a narrow overlap flap): *manual by hand* off the die
   (hand seamer), ``die = None``, ``stroke_m = 0``; the compensated angle and force are the
   narrowest die's, a guide for the operator;
5. thickness or angle beyond every die: :class:`FabricationError` naming the piece, the fold,
   the narrowest die's reason and the dies tried.

:func:`plan_fold` chooses when given ``dies`` (plans always pass the set); with ``tooling`` alone
(its default U20, e.g. ``twin fab bend --die-v``) that one die is used, and a fold it cannot
make is an error.  A manual fold's ``manual_reason`` names the force per press on its die
against the capacity and, per other die, why that one is no better (flange too short, thickness
or angle out of range, force).
"""

from __future__ import annotations

import math
from typing import Sequence

from twin.errors import FabricationError
from twin.fab.bending import check_fold, flat_correction, fold_location, thickness_message
from twin.fab.force import bending_force, robot_can_push
from twin.fab.springback import SpringbackTable, compensate, default_table
from twin.fab.strokes import blade_beyond_fold, free_overhang, max_stroke_force, plan_strokes
from twin.fab.tooling import DEFAULT_TOOLING, DIE_SET, thickness_range
from twin.records.fab import FOLD_DIRECTIONS, FoldSpec, RobotSpec, Tooling
from twin.records.stock import Material

__all__ = ["BY_HAND", "plan_fold", "choose_die"]


def _blade() -> float:
    from twin.records.cell import cell_geometry

    return cell_geometry().punch_blade_m


def _plan_on(material, thickness, target_angle, length, die, table, flange_lengths, piece, fold,
             blade=None, overhang=(math.inf, math.inf), capacity_N=math.inf):
    """``(compensation, geometry, strokes, force)`` of one fold on ``die``; ``force`` is the
    hardest press's (:mod:`twin.fab.strokes`), the strokes laid out for ``capacity_N``."""
    comp = compensate(target_angle, material, thickness, die, table)
    geom = check_fold(material, thickness, comp.loaded_angle, flange_lengths, die, piece, fold, target_angle)
    per_m = bending_force(material, thickness, length, die.die_v) / length
    strokes = plan_strokes(length, _blade() if blade is None else blade, per_m, capacity_N, overhang)
    return comp, geom, strokes, max_stroke_force(strokes)


#: ``choose_die``'s verdict when no die of the set fits the flanges: folded by hand off the die.
BY_HAND = "manual: no die fits the flanges (by hand)"


def _die_label(d: Tooling) -> str:
    return d.name or f"V{d.die_v * 1e3:g}"


def _choose(material, thickness, target_angle, length, capacity_N, dies, table, flange_lengths, piece, fold,
            blade, overhang):
    """``(die, choice, why)``: :func:`choose_die`'s answer and, per die tried, why it is not the
    robot's (``[(die name, reason)]``, narrowest first)."""
    table = default_table() if table is None else table
    feasible, reasons, flange_only, why = [], [], [], []
    loc = fold_location(piece, fold)
    for die in sorted(dies, key=lambda d: d.die_v):
        try:
            _, geom, strokes, force = _plan_on(material, thickness, target_angle, length, die, table, None, None,
                                               None, blade, overhang, capacity_N)
        except FabricationError as exc:
            reasons.append(f"{_die_label(die)}: {exc}")
            why.append((_die_label(die), str(exc)))
            continue
        if flange_lengths is not None and min(flange_lengths) < geom.min_flange:
            flange_only.append(die)
            why.append((_die_label(die), f"flange {min(flange_lengths) * 1e3:.1f} mm < {geom.min_flange * 1e3:.1f} mm "
                                         f"needed (V/2 / cos of the flange angle)"))
            continue
        if robot_can_push(force, capacity_N):
            return die, "robot", why
        n = len(strokes)
        why.append((_die_label(die), f"{force:.0f} N on the hardest of {n} press{'es' if n > 1 else ''} "
                                     f"({max(s.contact_m for s in strokes) * 1e3:.0f} mm under the blade)"))
        feasible.append(die)
    if feasible:
        return feasible[-1], "manual: widest that fits", why
    if flange_only:
        return None, BY_HAND, why
    first = reasons[0].split(": ", 1)[1]
    raise FabricationError(f"{loc}{first}; no other die of the set "
                           f"({', '.join(r.split(':', 1)[0] for r in reasons[1:])}) fits either")


def choose_die(material: Material, thickness: float, target_angle: float, length: float, capacity_N: float,
               dies: Sequence[Tooling] = DIE_SET, table: SpringbackTable | None = None,
               flange_lengths: tuple[float, float] | None = None, piece: str | None = None,
               fold: int | str | None = None, blade: float | None = None,
               overhang: tuple[float, float] = (math.inf, math.inf)) -> tuple[Tooling | None, str]:
    """``(die, choice)`` for one fold by the rule of the module docstring.

    ``choice`` is ``"robot"``, ``"manual: widest that fits"``, or :data:`BY_HAND` (die ``None``:
    the thickness and angle suit a die but the flanges are too short for every one).  The force
    compared with ``capacity_N`` is the hardest press's of the fold's strokes with the punch blade
    ``blade`` (m; default the end effector's, :func:`twin.records.cell.punch_blade_length`) and
    the blade's free ``overhang`` past the fold's ends (:mod:`twin.fab.strokes`).  Raises
    :class:`FabricationError` (naming piece, fold, the narrowest die's reason and the dies
    tried) when the thickness or angle suit no die.
    """
    die, choice, _ = _choose(material, thickness, target_angle, length, capacity_N, dies, table, flange_lengths,
                             piece, fold, blade, overhang)
    return die, choice


def plan_fold(material: Material, thickness: float, target_angle: float,
              line: tuple[tuple[float, float], tuple[float, float]],
              direction: str = "valley", robot: RobotSpec | None = None,
              tooling: Tooling | None = DEFAULT_TOOLING, table: SpringbackTable | None = None,
              flange_lengths: tuple[float, float] | None = None,
              piece: str | None = None, fold: int | str | None = None,
              length: float | None = None, dies: Sequence[Tooling] | None = None,
              cut: Sequence[tuple[float, float]] | None = None, blade: float | None = None) -> FoldSpec:
    """Plan one fold.

    Args:
        material: the sheet's material.
        thickness: sheet thickness (m).
        target_angle: bend angle wanted after spring-back (rad), > 0.
        line: fold line ``((x0, y0), (x1, y1))`` in the piece frame (m).
        direction: ``"mountain"`` or ``"valley"``.
        robot: the robot (its ``push_capacity_N`` decides ``robot_ok``); default KR 6 R900 sixx.
        tooling: one die to use (default U20, the single-die behaviour callers of this
            function had before the die set); ignored when ``dies`` is given.
        table: spring-back table (default: the shipped one).
        flange_lengths: shortest distances fold line -> sheet edge on the two sides (m), checked
            against the die; ``None`` skips the check.
        piece, fold: where the fold belongs, for error messages.
        length: bend length for the force (m); default the length of ``line``.
        dies: choose the fold's die from these (:func:`choose_die`; pass
            :data:`twin.fab.tooling.DIE_SET` for the cell's set, as :func:`twin.fab.piece.plan_piece`
            and the plan do by default).
        cut: the piece's outline (piece frame, m), to see where the punch blade may hang past
            the fold's ends (:func:`twin.fab.strokes.free_overhang`); ``None``: free at both ends.
        blade: punch blade length (m); default the end effector's (120 mm).

    The fold's ``strokes`` are the presses along it (:mod:`twin.fab.strokes`), ``force_N`` the
    hardest press's force, ``robot_ok`` whether the robot pushes every press; ``manual_reason``
    says why a fold is manual.

    Raises:
        FabricationError: naming piece and fold: bad direction, angle out of range, thickness
            out of every die's range, flange too short for every die.
    """
    loc = fold_location(piece, fold)
    if direction not in FOLD_DIRECTIONS:
        raise FabricationError(f"{loc}direction {direction!r} is invalid; expected one of {', '.join(FOLD_DIRECTIONS)}")
    if not (isinstance(target_angle, (int, float)) and math.isfinite(target_angle) and 0 < target_angle < math.pi):
        raise FabricationError(f"{loc}target bend angle {target_angle!r} rad is out of range; expected 0 < angle < pi")
    if dies is not None:
        tooling = None
    cands = (tooling,) if tooling is not None else tuple(dies or DIE_SET)
    if not (isinstance(thickness, (int, float)) and any(
            thickness_range(d)[0] <= thickness <= thickness_range(d)[1] for d in cands)):
        if len(cands) == 1:
            raise FabricationError(thickness_message(loc, thickness, cands[0]))
        lo = min(thickness_range(d)[0] for d in cands)
        hi = max(thickness_range(d)[1] for d in cands)
        shown = f"{thickness:g} m" if isinstance(thickness, (int, float)) else repr(thickness)
        hint = (" (millimetres given as metres? 1 mm is 0.001)"
                if isinstance(thickness, (int, float)) and thickness >= 0.1 else "")
        raise FabricationError(f"{loc}thickness {shown} is out of range for every die of the set "
                               f"({', '.join(d.name for d in cands)}); valid {lo:.3g}-{hi:.3g} m "
                               f"({lo * 1e3:.3g}-{hi * 1e3:.3g} mm, V/160 .. V/6 of the dies){hint}")
    if robot is None:
        from twin.fab.robot import kr6_r900_sixx

        robot = kr6_r900_sixx()
    table = default_table() if table is None else table
    (x0, y0), (x1, y1) = line
    line_len = math.hypot(x1 - x0, y1 - y0)
    if length is None:
        length = line_len
    if not length > 0:
        raise FabricationError(f"{loc}fold line has zero length; expected two distinct end points")
    blade = _blade() if blade is None else float(blade)
    cap = robot.push_capacity_N
    overhang = free_overhang(cut, line, blade) if cut is not None else (blade, blade)
    if tooling is not None:
        die, choice, why = tooling, "given", []
    else:
        die, choice, why = _choose(material, thickness, target_angle, length, cap, cands, table, flange_lengths,
                                   piece, fold, blade, overhang)
    if die is None:  # by hand: the over-bend and force the narrowest usable die would need, as a guide
        ref = next(d for d in sorted(cands, key=lambda d: d.die_v)
                   if thickness_range(d)[0] <= thickness <= thickness_range(d)[1])
        comp, geom, strokes, force = _plan_on(material, thickness, target_angle, length, ref, table, None, piece,
                                              fold, blade, overhang, cap)
    else:
        comp, geom, strokes, force = _plan_on(material, thickness, target_angle, length, die, table, flange_lengths,
                                              piece, fold, blade, overhang, cap)
    beyond = blade_beyond_fold(strokes, length, overhang) if die is not None else 0.0
    from twin.records.cell import cell_geometry

    die_len = cell_geometry().die_length
    ok = die is not None and robot_can_push(force, cap) and beyond <= 1e-6 and length <= die_len + 1e-9
    reason = ""
    if not ok:
        if die is not None and length > die_len + 1e-9:
            reason = (f"the fold is {length * 1e3:.0f} mm long, longer than the {die_len * 1e3:.0f} mm dies in the "
                      f"holder (scenes/fabrication_cell/cell.toml)")
        elif die is None:
            reason = "no die of the set fits the flanges (" + "; ".join(f"{n}: {r}" for n, r in why) + "): fold by hand"
        elif beyond > 1e-6:
            reason = (f"the {blade * 1e3:.0f} mm punch blade would also press {beyond * 1e3:.0f} mm of sheet past "
                      f"the fold's end (the sheet continues on the fold line)")
        else:
            n = len(strokes)
            reason = (f"{force:.0f} N on the hardest of {n} press{'es' if n > 1 else ''} "
                      f"({max(s.contact_m for s in strokes) * 1e3:.0f} mm under the {blade * 1e3:.0f} mm blade) on "
                      f"{_die_label(die)} > robot capacity {cap:.0f} N")
            others = [f"{n}: {r}" for n, r in why if n != _die_label(die)]
            if others:
                reason += "; other dies: " + "; ".join(others)
    return FoldSpec(
        line=((float(x0), float(y0)), (float(x1), float(y1))),
        direction=direction,
        target_angle_rad=float(target_angle),
        compensated_angle_rad=comp.loaded_angle,
        stroke_m=geom.stroke if die is not None else 0.0,
        force_N=force,
        robot_ok=ok,
        inside_radius_m=geom.inside_radius,
        springback_rad=comp.springback,
        springback_source=comp.springback_source,
        length_m=length,
        k_factor=geom.k_factor,
        flat_correction_m=flat_correction(target_angle, geom.inside_radius, thickness, geom.k_factor),
        die=die,
        die_choice=choice,
        springback_table=table.label_for(material),
        strokes=strokes if die is not None else (),
        manual_reason=reason,
    )
