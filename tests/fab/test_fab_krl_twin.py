"""A generated KRL program runs in the twin: the commissioning stage's KRL interpreter on the
MuJoCo KR 6 R900 sixx reaches every target and ends on the planned final pose."""

import dataclasses
import math

import pytest
from fabfixtures import sample_piece

from twin.fab.krl import write_krl
from twin.fab.motion import IO, motion_plan_for_piece
from twin.stock.materials import get_material

pytestmark = pytest.mark.mujoco


def test_generated_program_runs_in_the_twin(tmp_path):
    krl = pytest.importorskip("twin.comms.krl")
    from twin.comms.backend import make_backend
    from twin.comms.krl.interp import IOBus

    p = sample_piece()
    p = dataclasses.replace(p, folds=tuple(dataclasses.replace(f, robot_ok=True) for f in p.folds))
    mp = motion_plan_for_piece(p, get_material("aluminium").density)
    src, dat = write_krl(mp, tmp_path)
    prog, decls = krl.load_program(src)
    # the vacuum sensor and the operator answer at once
    io = IOBus(inputs={IO["vacuum_ok_in"]: True, IO["operator_ok_in"]: True})
    result = krl.run_program(prog, decls, make_backend("mujoco"), io=io)
    s = result.summary()
    assert s["motions"] == len(mp.moves)
    assert not s["truncated"]
    assert s["final_deviation_mm"] < 0.1
    # home at the end, joint for joint
    assert s["final_q_deg"] == pytest.approx([math.degrees(v) for v in mp.home], abs=1e-3)
    # the marker fired once per mark, the vacuum switched on for every grip
    outs = [(e[3], e[4]) for e in result.io_events if e[2] == "out"]
    assert outs.count((IO["marker_out"], True)) == len(p.mark)
    grips = sum(1 for e in mp.io_events if e.output == IO["vacuum_out"] and e.value)
    assert outs.count((IO["vacuum_out"], True)) == grips >= 2


def test_reach_check_agrees_with_the_twins_ik():
    pytest.importorskip("twin.comms.backend")
    import numpy as np

    from twin.comms.backend import make_backend, matrix_to_pose, pose_to_matrix
    from twin.fab.motion import CellFrames, reach_violations

    be = make_backend("mujoco")
    p = sample_piece()
    p = dataclasses.replace(p, folds=tuple(dataclasses.replace(f, robot_ok=True) for f in p.folds))
    for xy in ((0.2, 0.25), (0.85, 0.6)):
        mp = motion_plan_for_piece(p, 2680.0, CellFrames(piece_xy=xy, mark_layout=False))
        flagged = {i for i, _ in reach_violations(mp)}
        tools = {f.index: f for f in mp.tools}
        bases = {f.index: f for f in mp.bases}
        fails = set()
        for i, m in enumerate(mp.moves):
            if m.position is None:
                continue
            T = (pose_to_matrix(np.array(bases[m.base].position), np.array(bases[m.base].quat_wxyz))
                 @ pose_to_matrix(np.array(m.position), np.array(m.quat_wxyz))
                 @ np.linalg.inv(pose_to_matrix(np.array(tools[m.tool].position), np.array(tools[m.tool].quat_wxyz))))
            try:
                if be.ik(*matrix_to_pose(T), be.joint_positions()) is None:
                    fails.add(i)
            except Exception:  # the twin's IK raises for a target out of reach
                fails.add(i)
        # a necessary condition: whatever it flags the IK cannot reach
        assert flagged <= fails
        if xy == (0.85, 0.6):
            assert flagged


def test_relocated_marks_are_reached_by_the_twins_ik():
    """A 1 m strip whose marks the arm cannot reach at the nominal pose: the marking layout lays it
    elsewhere on the table; the twin's IK (independent of the wrist-distance check) reaches every
    marking pose."""
    pytest.importorskip("twin.comms.backend")
    import numpy as np

    from twin.comms.backend import make_backend, matrix_to_pose, pose_to_matrix
    from twin.fab.piece import plan_piece

    p = plan_piece("L1", "aluminium", 0.0008, ((0.0, 0.0), (1.0, 0.0), (1.0, 0.3), (0.0, 0.3)),
                   [(((0.0, 0.15), (1.0, 0.15)), "valley", math.radians(8))],
                   joint_edges=(((0.0, 0.0), (1.0, 0.0)), ((1.0, 0.3), (0.0, 0.3))))
    mp = motion_plan_for_piece(p, 2680.0)
    assert mp.notes and mp.notes[0].startswith("marking: laid at")
    be = make_backend("mujoco")
    tools = {f.index: f for f in mp.tools}
    bases = {f.index: f for f in mp.bases}
    q = be.joint_positions()
    n = 0
    for m in mp.moves:
        if m.position is None or "mark" not in m.comment:
            continue
        T = (pose_to_matrix(np.array(bases[m.base].position), np.array(bases[m.base].quat_wxyz))
             @ pose_to_matrix(np.array(m.position), np.array(m.quat_wxyz))
             @ np.linalg.inv(pose_to_matrix(np.array(tools[m.tool].position), np.array(tools[m.tool].quat_wxyz))))
        try:  # from the previous pose (a LIN between marks), else from home (a PTP)
            q = be.ik(*matrix_to_pose(T), q)
        except Exception:
            q = be.ik(*matrix_to_pose(T), np.array(mp.home))
        assert q is not None, m.comment
        n += m.comment.startswith(("above mark", "on mark", "off mark"))
    assert n == 3 * len(p.mark)  # (plus the lifts and PTP hops between far-apart marks, also reached)


def test_long_strip_program_runs_in_the_twin(tmp_path):
    """A 0.45 m strip's whole program (far-apart marks crossed by PTP, a fold pressed in four
    presses along the die) runs in the commissioning stage's interpreter to its final pose."""
    krl = pytest.importorskip("twin.comms.krl")
    from twin.comms.backend import make_backend
    from twin.comms.krl.interp import IOBus
    from twin.fab.piece import plan_piece

    p = plan_piece("L2", "aluminium", 0.0005, ((0.0, 0.0), (0.45, 0.0), (0.45, 0.2), (0.0, 0.2)),
                   [(((0.0, 0.1), (0.45, 0.1)), "valley", math.radians(8))])  # 4 marks: the corners
    mp = motion_plan_for_piece(p, 2680.0)
    assert any(m.comment.startswith("across to mark") for m in mp.moves)
    assert p.folds[0].robot_ok and len(p.folds[0].strokes) == 4
    src, dat = write_krl(mp, tmp_path)
    prog, decls = krl.load_program(src)
    io = IOBus(inputs={IO["vacuum_ok_in"]: True, IO["operator_ok_in"]: True})
    s = krl.run_program(prog, decls, make_backend("mujoco"), io=io).summary()
    assert s["motions"] == len(mp.moves) and not s["truncated"] and s["final_deviation_mm"] < 0.1
