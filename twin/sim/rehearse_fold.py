"""The fold steps of a piece's rehearsal: place on the die, press each fold, release, compare.

Per fold of a :class:`~twin.records.fab.PiecePlan`, on the die of the plan's die set it is
made on (``FoldSpec.die``; older plans: the plan's tooling): the punch TCP reaches first
contact and the bottom of the stroke (IK, joint limits, collisions); for every fold after the
first the suction TCP re-grips beside the fold line to place the piece again; the fold is
pressed with the planned stroke (+ any injected ``wrong-stroke``) on the whole piece lying on
the die (:func:`twin.sim.fold.fold_piece`: its panels and plastic hinges, earlier folds kept
at their achieved angles; a note where the loaded angle is more than :data:`SEAT_TOL_DEG` off
the stroke formula, with a gravity-free diagnosis; a strip of the fold's length in the
test-bend press only when the fold lines do not form a tree of hinges), released, and the angle
after spring-back compared with the target (tolerance :data:`ANGLE_TOL_DEG`).  Folds fab
planned by hand (no die fits) are noted, not pressed.

Force: the simulated press bends the whole fold at once (one lumped hinge per fold line), so
its punch force is the whole fold's.  The plan presses a fold in strokes of the 120 mm blade
(``FoldSpec.strokes``, :mod:`twin.fab.strokes`), each acting on ``contact_m`` of sheet; the
force the robot must push is the hardest stroke's, taken as the simulated force per metre of
fold times that contact length (fab's own approximation, with the twin's force per metre).
That, not the whole fold's force, is compared with the robot's pushing capacity.
"""

from __future__ import annotations

import math

import numpy as np

from twin.errors import SimulationError
from twin.records.cell import cell_geometry
from twin.records.sim import FoldReport
from twin.sim.poses import _down_quat, _reach, _rz, _yaw_candidates

__all__ = ["ANGLE_TOL_DEG", "SEAT_TOL_DEG", "PUNCH_BLADE_M", "rehearse_folds", "press_force"]

#: A whole-piece fold whose loaded angle is further than this from the stroke formula did not
#: seat like the test strip (the strip follows the formula within 0.05 deg): noted.
SEAT_TOL_DEG = 0.5
#: Length of the punch blade for plans without strokes (the end effector model's ``punch_tip``).
PUNCH_BLADE_M = cell_geometry().punch_blade_m
ANGLE_TOL_DEG = 1.0


def press_force(fs, whole_fold_force: float, length: float) -> tuple[float, int]:
    """``(force N, presses)``: the hardest press's force of fold ``fs`` given the simulated
    force of the whole fold (module docstring); without planned strokes the blade's
    :data:`PUNCH_BLADE_M` tiles the fold (``ceil(L / b)`` presses, contact ``min(L, b)``)."""
    strokes = getattr(fs, "strokes", ()) or ()
    if length <= 0:
        return whole_fold_force, 1
    if strokes:
        return whole_fold_force * max(s.contact_m for s in strokes) / length, len(strokes)
    n = max(1, math.ceil(length / PUNCH_BLADE_M - 1e-9))
    return whole_fold_force * min(length, PUNCH_BLADE_M) / length, n


def rehearse_folds(ctx, pp, mat, t: float, cut, die, reasons: list, notes: list, manual: list | None = None) -> list:
    """Rehearse every fold of ``pp`` (module docstring); appends to ``reasons``/``notes``/``manual`` and
    returns the :class:`~twin.records.sim.FoldReport` per pressed fold.  ``ctx``: the
    rehearsal's context (robot, plan, faults, capacity, timing counters); ``cut`` (n, 2) m;
    ``die`` (3,) the die frame's world position (m)."""
    from twin.fab.bending import angle_for_stroke
    from twin.sim.bendtest import bend_test
    from twin.sim.fold import fold_piece

    f = ctx.faults
    fold_list = list(pp.folds)
    folds_out = []
    done: list[float | None] = [None] * len(fold_list)
    for k, fs in enumerate(fold_list):
        # the die of the plan's die set this fold is made on (older plans: the plan's tooling)
        tool_k = getattr(fs, "die", None) or ctx.plan.tooling
        if getattr(fs, "die", "n/a") is None and fs.stroke_m == 0:  # planned by hand: no die fits
            notes.append(f"fold {k}: planned by hand ({getattr(fs, 'die_choice', '') or 'no die'}): not rehearsed; "
                         "later folds assume it at its target angle")
            if manual is not None:
                manual.append(f"fold {k}: by hand off the die ({getattr(fs, 'die_choice', '') or 'no die fits'})")
            done[k] = fs.target_angle_rad
            continue
        (x0, y0), (x1, y1) = fs.line
        L = fs.length_m or math.hypot(x1 - x0, y1 - y0)
        yaw_f = -math.atan2(y1 - y0, x1 - x0)
        top = die + [0, 0, t]
        qa = _reach(ctx, "ee/tcp_punch", top + [0, 0, 0.02], _down_quat(0.0), f"fold {k}: punch approach", reasons)
        q_bottom = None
        if qa is not None:
            q_bottom = _reach(ctx, "ee/tcp_punch", top - [0, 0, fs.stroke_m], _down_quat(0.0),
                              f"fold {k}: bottom of the stroke", reasons, qa)
        if k > 0:  # re-grip beside the fold line and place again (the cup's yaw is free)
            p_re = die + [0, 0, t] + _rz(yaw_f) @ np.array([0.05, 0.05, 0.0])
            tried = []
            for psi in _yaw_candidates(p_re):
                rs: list[str] = []
                if _reach(ctx, "ee/tcp_suction", p_re, _down_quat(psi), f"fold {k}: re-placing on the die", rs) is not None \
                        and not rs:
                    break
                tried.append(rs)
            else:
                reasons.extend(min(tried, key=len))
        if fs.direction == "mountain":
            notes.append(f"fold {k}: mountain fold, the piece is turned over on the die")
        stroke = fs.stroke_m + f.wrong_stroke
        # the whole piece on the die (its panels and hinges, earlier folds at their angles)
        # decides; a strip of the fold's length only when the piece cannot be modelled
        # (fold lines that do not form a tree of hinges, a diverging simulation)
        try:
            pf = fold_piece(pp.piece_id, [tuple(p) for p in cut], mat, t, fold_list, k, stroke, tool_k,
                            done_angles=done)
            loaded, ach, force, sim_s, wall_s = pf.loaded_angle, pf.final_angle, pf.punch_force_N, pf.sim_seconds, \
                pf.wall_seconds
            ctx.folds_whole += 1
            try:
                expect = angle_for_stroke(stroke, mat, t, tool_k)
            except Exception:  # FabricationError: stroke beyond the die's curve
                expect = loaded
            if pf.mujoco_warnings or abs(loaded - expect) > math.radians(SEAT_TOL_DEG):
                why = ""
                try:  # is it the overhang's weight tipping the piece? the same press, weight carried
                    pg = fold_piece(pp.piece_id, [tuple(p) for p in cut], mat, t, fold_list, k, stroke,
                                    tool_k, done_angles=done, gravity=False)
                    if abs(pg.loaded_angle - expect) <= math.radians(SEAT_TOL_DEG):
                        why = (f"; with its weight carried it loads to {math.degrees(pg.loaded_angle):.2f} deg: the "
                               "overhang tips the piece on the shoulders (needs a sheet support or the robot holding it)")
                except SimulationError:
                    pass
                notes.append(f"fold {k}: the whole piece did not seat like a test strip: loaded "
                             f"{math.degrees(loaded):.2f} deg vs {math.degrees(expect):.2f} deg from the stroke"
                             f"{f', {pf.mujoco_warnings} MuJoCo warnings' if pf.mujoco_warnings else ''}{why}")
        except SimulationError as exc:
            try:
                bt = bend_test(pp.metal, t, stroke, tool_k, length=min(max(L, 0.01), 2.0))
            except SimulationError as exc2:
                reasons.append(f"fold {k}: cannot press: {exc2}")
                continue
            ctx.folds_strip += 1
            notes.append(f"fold {k} pressed as a {L * 1000:.0f} mm strip ({exc})")
            loaded, ach, force = math.radians(bt.loaded_angle_deg), math.radians(bt.final_angle_deg), bt.punch_force_N
            sim_s, wall_s = bt.sim_seconds, bt.wall_seconds
        done[k] = ach
        ctx.sim_s += sim_s
        ctx.wall_s += wall_s
        ctx.fold_sim_s += sim_s
        ctx.fold_wall_s += wall_s
        whole = force
        force, presses = press_force(fs, whole, L)
        e = math.degrees(ach - fs.target_angle_rad)
        folds_out.append(FoldReport(target_angle_rad=fs.target_angle_rad, achieved_angle_rad=ach, error_deg=e,
                                    stroke_m=stroke, punch_force_N=force, robot_ok=force <= ctx.capacity,
                                    loaded_angle_rad=loaded, springback_rad=loaded - ach))
        if abs(e) > ANGLE_TOL_DEG:
            reasons.append(f"fold {k}: angle {math.degrees(ach):.2f} deg vs target "
                           f"{math.degrees(fs.target_angle_rad):.2f} deg (error {e:+.2f} deg > ±{ANGLE_TOL_DEG:g})")
        if q_bottom is not None and fs.robot_ok:
            ctx.robot.set_tcp("ee/tcp_punch")
            model_cap = ctx.robot.push_capacity(q_bottom)
            if force > model_cap:
                notes.append(f"fold {k}: the robot model pushes at most {model_cap:.0f} N at this pose (torque limits) "
                             f"< {force:.0f} N")
        per = f"hardest of {presses} presses, {whole:.0f} N for the whole fold" if presses > 1 else "one press"
        if not fs.robot_ok:
            why = getattr(fs, "manual_reason", "") or fs.die_choice or "planned manual"
            if manual is not None:
                manual.append(f"fold {k}: manual on {tool_k.name or 'the die'} ({why}); the twin's press force "
                              f"{force:.0f} N ({per}), robot capacity {ctx.capacity:.0f} N")
        elif force > ctx.capacity:
            reasons.append(f"fold {k}: force {force:.0f} N ({per}) beyond robot capacity {ctx.capacity:.0f} N (manual)")
        if presses > 1:
            notes.append(f"fold {k}: {L * 1000:.0f} mm pressed in {presses} strokes of the punch blade (the twin "
                         "bends the whole fold at once: the transitions between strokes are not modelled)")
    return folds_out
