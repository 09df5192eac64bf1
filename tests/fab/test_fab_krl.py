"""KRL generation: files parse back (a small parser of the documented subset) to the planned
moves, frames, I/O and RSI segments."""

import math

import numpy as np
import pytest
from fabfixtures import sample_piece
from krlparse import parse_dat, run_src

from twin.errors import FabricationError
from twin.fab.krl import abc_to_quat, generate_krl, quat_to_abc, write_krl
from twin.fab.motion import IO, motion_plan_for_piece
from twin.records import MotionPlan
from twin.stock.materials import get_material

def _qclose(a, b):
    return abs(abs(float(np.dot(a, b))) - 1.0) < 1e-9


@pytest.fixture
def plan():
    import dataclasses

    p = sample_piece()
    p = dataclasses.replace(p, folds=tuple(dataclasses.replace(f, robot_ok=True) for f in p.folds))
    return p, motion_plan_for_piece(p, get_material("aluminium").density)


def test_abc_quaternion_round_trip():
    rng = np.random.default_rng(0)
    for _ in range(200):
        a, c = rng.uniform(-math.pi, math.pi, 2)
        b = rng.uniform(-math.pi / 2 + 1e-3, math.pi / 2 - 1e-3)
        q = abc_to_quat(a, b, c)
        assert quat_to_abc(q) == pytest.approx((a, b, c), abs=1e-9)
    assert quat_to_abc((0.0, 1.0, 0.0, 0.0)) == pytest.approx((0.0, 0.0, math.pi))
    # KUKA tools point along TCP x: "down" is B 90 (gimbal lock), A carries the yaw
    from twin.fab.motion import tool_down

    for yaw in np.linspace(-3.0, 3.0, 13):
        q = tool_down(float(yaw))
        a, b, c = quat_to_abc(q)
        assert b == pytest.approx(math.pi / 2) and a == pytest.approx(yaw) and c == pytest.approx(0.0, abs=1e-9)
        assert _qclose(abc_to_quat(a, b, c), q)


def test_krl_parses_back_to_the_plan(plan, tmp_path):
    piece, mp = plan
    src_path, dat_path = write_krl(mp, tmp_path / "krl")
    assert src_path.name == "P001.src" and dat_path.name == "P001.dat"
    dat = parse_dat(dat_path.read_text())
    moves, io = run_src(src_path.read_text(), dat)
    assert len(moves) == len(mp.moves)
    tools = {f.index: f for f in mp.tools}
    bases = {f.index: f for f in mp.bases}
    in_rsi = {i for s in mp.rsi_segments for i in range(s.first_move, s.last_move + 1)}
    for i, (got, want) in enumerate(zip(moves, mp.moves)):
        kind, comps = got["point"]
        assert got["kind"] == want.kind
        assert got["tool"] == f"TOOL_{tools[want.tool].name}" and got["base"] == f"BASE_{bases[want.base].name}"
        assert got["rsi"] == (i in in_rsi)
        if want.axes is not None:
            assert kind == "E6AXIS"
            assert [comps[f"A{k}"] for k in range(1, 7)] == pytest.approx([math.degrees(v) for v in want.axes], abs=1e-4)
        else:
            assert kind == "E6POS"
            assert [comps["X"], comps["Y"], comps["Z"]] == pytest.approx([v * 1000 for v in want.position], abs=1e-3)
            q = abc_to_quat(*(math.radians(comps[k]) for k in "ABC"))
            assert abs(abs(float(np.dot(q, want.quat_wxyz))) - 1) < 1e-8
        if want.kind == "lin":
            assert got["vel_cp"] == pytest.approx(want.vel, abs=1e-4)
            assert got["acc_cp"] == pytest.approx(want.acc, abs=1e-4)
        else:
            assert got["vel_axis"] == round(want.vel * 100)
    # frames in the .dat
    for f in mp.tools:
        comps = dat[f"TOOL_{f.name}"][1]
        assert [comps["X"], comps["Y"], comps["Z"]] == pytest.approx([v * 1000 for v in f.position], abs=1e-3)
    # I/O in order: the generator's outputs, waits and dwells equal the plan's events
    expected = [("out", o, False) for o in sorted({e.output for e in mp.io_events if e.output is not None})]
    movecorr_after = {s.first_move for s in mp.rsi_segments if s.movecorr}
    by_move = {}
    for e in mp.io_events:
        by_move.setdefault(e.after_move, []).append(e)
    assert movecorr_after  # the marking and gripping segments are camera-corrected
    for k in range(-1, len(mp.moves)):
        if k in movecorr_after:
            expected.append(("movecorr",))
        for e in by_move.get(k, ()):
            _expect_event(expected, e)
    assert io == expected
    # the marker fires once per mark, with the TCP on the mark (the move before the trigger)
    fires = [k for k, ev in enumerate(io) if ev == ("out", IO["marker_out"], True)]
    assert len(fires) == len(piece.mark)
    # each fold's stroke: a LIN of the punch down by exactly the planned stroke below first contact
    strokes = [m for m in mp.moves if m.comment.startswith("stroke")]
    assert len(strokes) == 2
    for m, f in zip(strokes, [f for f in piece.folds]):
        assert m.position[2] == pytest.approx(piece.thickness - f.stroke_m)
    # vacuum is on before every lift and off before every punch
    assert io.count(("wait_in", IO["vacuum_ok_in"], True)) >= 2


def _expect_event(expected, e):
    """The KRL statements an I/O event becomes, in order."""
    if e.output is not None:
        expected.append(("out", e.output, e.value))
    if e.wait_input is not None:
        expected.append(("wait_in", e.wait_input, e.wait_input_value))
    if e.dwell_s > 0:
        expected.append(("wait_sec", round(e.dwell_s, 3)))


def test_manual_folds_are_left_out(tmp_path):
    from twin.fab.robot import kr6_r900_sixx

    p = sample_piece(robot=kr6_r900_sixx(50.0))  # a weak robot: these aluminium folds exceed its push
    assert not any(f.robot_ok for f in p.folds)
    mp = motion_plan_for_piece(p, 2680.0)
    src, dat = generate_krl(mp)
    assert "PUNCH" not in src and "manual" in src.splitlines()[1]
    moves, io = run_src(src, parse_dat(dat))
    assert len(moves) == len(mp.moves)


def test_motion_plan_json_round_trip(plan):
    _, mp = plan
    back = MotionPlan.from_json(mp.to_json())
    assert back == mp
    assert generate_krl(back) == generate_krl(mp)


def test_bad_motion_plans_are_refused(plan):
    import dataclasses

    _, mp = plan
    with pytest.raises(FabricationError, match="not a KRL identifier"):
        generate_krl(dataclasses.replace(mp, name="1bad-name"))
    bad_move = dataclasses.replace(mp.moves[1], tool=9)
    with pytest.raises(FabricationError, match="move 1: tool 9"):
        generate_krl(dataclasses.replace(mp, moves=(mp.moves[0], bad_move) + mp.moves[2:]))
    seg = mp.rsi_segments[0]
    with pytest.raises(FabricationError, match="overlaps"):
        generate_krl(dataclasses.replace(mp, rsi_segments=(seg, seg)))


def test_reach_check(plan):
    from twin.fab.motion import CellFrames, reach_violations

    piece, mp = plan
    assert reach_violations(mp) == []
    far = motion_plan_for_piece(piece, 2680.0, CellFrames(piece_xy=(0.85, 0.6), mark_layout=False))  # near the table's far edge
    bad = reach_violations(far)
    assert bad and all(e > 0 for _, e in bad)
    # what is flagged is on the station (base 1), the die stays in reach
    assert {far.moves[i].base for i, _ in bad} == {1}
