"""Marking a piece the arm cannot reach at its nominal pose (twin.fab.poses.marking_layout)."""

import math

import pytest

from twin.fab import poses
from twin.fab.motion import DEFAULT_CELL, IO, CellFrames, motion_plan_for_piece, reach_violations
from twin.fab.piece import plan_piece

# a 1.0 x 0.3 m canopy-sized strip, marks all along its edges
LONG = ((0.0, 0.0), (1.0, 0.0), (1.0, 0.3), (0.0, 0.3))


def _long_piece():
    return plan_piece("L1", "aluminium", 0.0008, LONG, [(((0.0, 0.15), (1.0, 0.15)), "valley", math.radians(8))],
                      joint_edges=(((0.0, 0.0), (1.0, 0.0)), ((1.0, 0.3), (0.0, 0.3))))


def test_vectorised_marker_reach_equals_the_pose_by_pose_check():
    cache = poses._arm(None)
    trk, tool = DEFAULT_CELL.tracking, DEFAULT_CELL.tools[0]
    pts = [(0.1, 0.2), (0.5, -0.3), (-0.4, 0.6), (0.0, 0.0)]
    got = poses._marker_ok(pts, (0.3, 0.2), 0.7, trk, tool, 0.001, 0.05, cache)
    c, s = math.cos(0.7), math.sin(0.7)
    for (px, py), g in zip(pts, got):
        x, y = 0.3 + c * px - s * py, 0.2 + s * px + c * py
        q = poses.tool_down(poses._wrap(poses._radial(trk, (x, y)) + math.pi))
        wx, wy = trk.position[0] + y, trk.position[1] - x  # the station frame is turned -90 deg
        inner = poses.MIN_TCP_RADIUS_M - math.hypot(wx, wy)
        outer = max(poses.wrist_excess(trk, tool, (x, y, z), q) for z in (0.001, 0.051))
        assert g == pytest.approx(max(inner, outer), abs=1e-12)


def test_long_piece_is_laid_where_the_marker_reaches_every_mark():
    p = _long_piece()
    nominal = motion_plan_for_piece(p, 2680.0, CellFrames(mark_layout=False))
    far = reach_violations(nominal)
    assert far and all("mark" in nominal.moves[i].comment for i, _ in far)  # the nominal pose fails
    mp = motion_plan_for_piece(p, 2680.0)
    assert reach_violations(mp) == []
    assert mp.notes and mp.notes[0].startswith("marking: laid at") and "marks by hand" not in " ".join(mp.notes)
    # every mark punched once, each on the station table (inside the tracking station model's top)
    on = [m for m in mp.moves if m.comment.startswith("on mark")]
    assert len(on) == len(p.mark)
    assert sum(1 for e in mp.io_events if e.output == IO["marker_out"] and e.value) == len(p.mark)
    x0, y0, x1, y1 = DEFAULT_CELL.table
    assert all(x0 <= m.position[0] <= x1 and y0 <= m.position[1] <= y1 for m in on)


def test_two_set_ups_and_marks_by_hand_when_nothing_else_reaches():
    # with the piece held at the nominal place (no table to move it on), only turning it helps:
    # some marks at one yaw, the others after turning; what no set-up reaches is left to the operator
    p = _long_piece()
    tip = DEFAULT_CELL.piece_xy
    cell = CellFrames(table=None)
    lay = poses.marking_layout(p.mark, p.cut, poses_centre(p), tip, 0.0, cell.tracking, cell.tools[0],
                               p.thickness, cell.clearance, None)
    done = [i for s in lay.setups for i in s.marks]
    assert sorted(done + [i for i, _ in lay.by_hand]) == list(range(len(p.mark)))  # each mark once
    assert 2 <= len(lay.setups) <= poses.MAX_SETUPS and len({s.yaw for s in lay.setups}) == len(lay.setups)
    mp = motion_plan_for_piece(p, 2680.0, cell)
    assert reach_violations(mp) == [] or all("mark" not in mp.moves[i].comment for i, _ in reach_violations(mp))
    assert any(m.comment.startswith("home: the operator turns the piece") for m in mp.moves)


def poses_centre(p):
    from twin.fab.motion import _centroid

    return _centroid(p.cut)


def test_grip_far_from_the_fold_is_laid_on_the_die_by_hand():
    # a 0.6 m strip folded 0.1 m from one end, gripped 0.45 m from the fold: with the fold on the
    # die the cup is 0.45 m off the die axis: inside 0.45 m of A1 on the robot's side, beyond the
    # arm on the other, wherever along the die
    import dataclasses

    p = plan_piece("S1", "aluminium", 0.0005, ((0.0, 0.0), (0.6, 0.0), (0.6, 0.1), (0.0, 0.1)),
                   [(((0.1, 0.0), (0.1, 0.1)), "valley", math.radians(10))])
    p = dataclasses.replace(p, grip=(0.55, 0.05, 0.0))
    assert p.folds[0].robot_ok
    mp = motion_plan_for_piece(p, 2680.0)
    assert any(n.startswith("handling by hand: the cup cannot lay the piece on the die for fold 1") for n in mp.notes)
    assert reach_violations(mp) == []
    names = [e.name for e in mp.io_events]
    assert "operator: place fold 1" in names and not any(m.comment.startswith("lay the sheet") for m in mp.moves)
    assert sum(m.comment.startswith("stroke") for m in mp.moves) == len(p.folds[0].strokes)
    # the same piece gripped near the fold is the robot's to handle
    q = motion_plan_for_piece(dataclasses.replace(p, grip=(0.16, 0.05, 0.0)), 2680.0)
    assert not any(n.startswith("handling by hand") for n in q.notes) and reach_violations(q) == []


def _sheet(pid, L, W, t, metal="galvanized_steel"):
    cut = ((0.0, 0.0), (L, 0.0), (L, W), (0.0, W))
    # the bolt row along an edge the fold does not cross (a row along the bottom edge put a hole
    # on the fold line at L/2, in its bend zone: refused by plan_piece)
    return plan_piece(pid, metal, t, cut, [(((L / 2, 0.0), (L / 2, W)), "valley", math.radians(8))],
                      joint_edges=(((0.0, W), (0.0, 0.0)),))


def test_piece_too_heavy_for_the_cup_is_laid_on_the_die_by_the_operator():
    """The motion plan applies the twin's force balance (twin.fab.grip): a sheet whose weight x the
    safety factor exceeds the cup's holding force is not carried; the operator lays it on the
    die, the robot presses — said in the plan with the balance's reason."""
    from twin.constants import GRAVITY
    from twin.fab.grip import force_balance
    from twin.stock.materials import get_material

    rho = get_material("galvanized_steel").density
    light, heavy = _sheet("LIGHT", 0.4, 0.3, 0.0008), _sheet("HEAVY", 1.1, 0.48, 0.0008)
    hold, sf = DEFAULT_CELL.vacuum_hold_N, DEFAULT_CELL.grip_safety
    m_heavy = rho * 1.1 * 0.48 * 0.0008
    assert sf * m_heavy * GRAVITY > hold  # the case is what it claims: too heavy even at rest
    assert not force_balance(m_heavy, 0.0, 0.0, hold).held
    mp_l = motion_plan_for_piece(light, rho)
    mp_h = motion_plan_for_piece(heavy, rho)
    assert mp_l.handling == "robot" and mp_l.handling_reason == "" and all(f.robot_ok for f in light.folds)
    assert all(f.robot_ok for f in heavy.folds)  # the press is the robot's, only the carry is not
    assert mp_h.handling == "operator" and "grip drop" in mp_h.handling_reason
    # the light piece is carried by the cup, the heavy one never gripped (no vacuum switched on)
    assert any(e.output == IO["vacuum_out"] and e.value for e in mp_l.io_events)
    assert not any(e.output == IO["vacuum_out"] and e.value for e in mp_h.io_events)
    assert any("operator: place fold" in e.name for e in mp_h.io_events)


def test_carry_acceleration_keeps_the_grip_force_balance():
    """A piece near the cup's limit is carried slower: at the chosen acceleration the balance holds
    (with its centre of mass off the cup), and a little faster it would not."""
    from twin.fab.grip import force_balance
    from twin.stock.materials import get_material

    rho = get_material("galvanized_steel").density
    p = _sheet("MID", 0.62, 0.44, 0.0008)
    from twin.fab.motion import _centroid
    from twin.stock.geometry import polygon_area

    mass = rho * polygon_area(p.cut) * p.thickness  # the cut outline (flat pattern), as planned
    mp = motion_plan_for_piece(p, rho)
    assert mp.handling == "robot"
    carry = [m.acc for m in mp.moves if m.kind == "lin" and m.comment == "lift"]  # m/s^2 (LIN)
    assert carry, [m.comment for m in mp.moves]
    acc = min(carry)
    assert acc < DEFAULT_CELL.lin_acc
    cx, cy = _centroid(p.cut)
    off = math.hypot(p.grip[0] - cx, p.grip[1] - cy)
    assert force_balance(mass, acc, acc, DEFAULT_CELL.vacuum_hold_N, off).held
    assert not force_balance(mass, acc * 1.2 + 0.05, acc * 1.2 + 0.05, DEFAULT_CELL.vacuum_hold_N, off).held


def test_piece_with_only_manual_folds_is_not_carried():
    """Every fold beyond the robot (force): the robot only marks; the plan says the operator
    handles the piece, so the twin does not rehearse a carry that never happens."""
    from twin.stock.materials import get_material

    p = _sheet("STIFF", 0.9, 0.45, 0.001)
    assert p.folds and not any(f.robot_ok for f in p.folds)
    mp = motion_plan_for_piece(p, get_material("galvanized_steel").density)
    assert mp.handling == "operator" and "every fold is manual" in mp.handling_reason
    assert not any(e.output == IO["vacuum_out"] and e.value for e in mp.io_events)
