"""The fan of a branch transition in the twin (tests/fab/test_fab_fan_folds.py's piece, planned by
fab): the sheet model's hinges on diagonal lines that start together at the relief notch fold the
panels exactly as sharp folds about those lines do, and the rehearsal presses the three folds on
their die, each within its tolerance of the target."""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.mujoco

sys.path.insert(0, str(Path(__file__).parents[1] / "fab"))
from test_fab_fan_folds import HOLES, T, TRANSFORMS, _apply, _compose, _design, _rigid_hinge  # noqa: E402


def _fab(name):
    """fab's plan of the piece (through build_plan) with the handling its motion plan gives it."""
    import dataclasses

    from twin.fab.motion import motion_plan_for_piece
    from twin.fab.plan import PieceSource, build_plan
    from twin.records.formfind import FormFound
    from twin.stock.materials import get_material

    ffp, *_ = _design(TRANSFORMS[name])
    plan, _ = build_plan(FormFound(residuals={}, pieces=(ffp,)),
                         {"F1": PieceSource("galvanized_steel", T, outline=ffp.cut_outline)})
    pp = plan.pieces[0]
    mp = motion_plan_for_piece(pp, get_material("galvanized_steel").density)
    pp = dataclasses.replace(pp, handling=mp.handling, handling_reason=mp.handling_reason)
    return dataclasses.replace(plan, pieces=(pp,))


@pytest.fixture(scope="module", params=["as_drawn", "mirrored"])
def fan(request):
    return request.param, _fab(request.param)


def test_fan_of_hinges_folds_like_sharp_folds_about_its_lines(fan):
    """piece_spec on fab's cut (with its relief notch) and fold lines: four faces, a hinge per
    fold on its own line; with every hinge at its target angle each face's hole is where the
    sharp folds about the same lines put it (the tree A -> B -> C -> D, valley toward +z)."""
    import mujoco

    from twin.sim.hinge import hinge_params
    from twin.sim.sheet import FoldHinge, piece_spec
    from twin.stock.materials import get_material

    name, plan = fan
    pp = plan.pieces[0]
    tf = TRANSFORMS[name]
    holes = {k: tf(*h) for k, h in HOLES.items()}
    mat = get_material(pp.metal)
    folds = list(pp.folds)
    hinges = [FoldHinge(f.line, f.direction, hinge_params(mat, T, math.dist(*f.line), f.compensated_angle_rad, f.die))
              for f in folds]
    spec, pm = piece_spec("F1", pp.cut, mat, T, hinges, root_point=holes["A"], name="p")
    assert len(pm.faces) == 4 and all(j is not None for j in pm.fold_joints)
    model = spec.compile()
    data = mujoco.MjData(model)
    for f, jn in zip(folds, pm.fold_joints):
        data.qpos[model.jnt_qposadr[model.joint(jn).id]] = f.target_angle_rad
    mujoco.mj_kinematics(model, data)
    from shapely.geometry import Point, Polygon

    def face_of(q):
        return next(fc for fc in pm.faces if Polygon(fc.polygon).contains(Point(q)))

    def world(q):
        fc = face_of(q)
        b = model.body(pm.face_bodies[fc.index]).id
        origin = np.zeros(2) if fc.parent is None else np.asarray(hinges[fc.fold].line[0], float)
        return data.xpos[b] + data.xmat[b].reshape(3, 3) @ np.r_[np.asarray(q) - origin, 0.0]

    assert face_of(holes["A"]).parent is None  # the root
    by = {round(math.degrees(f.target_angle_rad)): f for f in folds}
    maps = {"A": (np.eye(3), np.zeros(3))}
    for ang, f1, f2 in ((10, "A", "B"), (15, "B", "C"), (20, "C", "D")):
        f = by[ang]
        a, b = (np.asarray(q, float) for q in f.line)
        e = (b - a) / np.linalg.norm(b - a)
        n = np.array([-e[1], e[0]])
        if (np.asarray(holes[f2]) - a) @ n < 0:
            n = -n
        sigma = 1.0 if f.direction == "valley" else -1.0
        maps[f2] = _compose(maps[f1], _rigid_hinge(a, e, n, f.target_angle_rad, sigma))
    for k in "ABCD":
        assert np.allclose(world(holes[k]), _apply(maps[k], holes[k]), atol=1e-9, rtol=0), k
    assert abs(world(holes["D"])[2]) > 0.02  # the faces really are folded


def test_rehearsal_presses_the_fan_to_its_targets(fan):
    from twin.sim.rehearse import rehearse_plan
    from twin.sim.rehearse_fold import ANGLE_TOL_DEG

    _, plan = fan
    r = rehearse_plan(plan, media=False).pieces[0]
    assert not [x for x in r.reasons if x.startswith("fold")], r.reasons
    assert len(r.folds) == 3
    for fr in r.folds:
        assert abs(fr.error_deg) < ANGLE_TOL_DEG / 2, r.folds  # 0.13-0.20 deg short on U80
        assert fr.loaded_angle_rad > fr.target_angle_rad  # over-bent, sprung back
    # pressed on the whole piece (its four panels), not as strips
    assert not [n for n in r.notes if "strip" in n], r.notes
    # fab's verdicts stand in the rehearsal: every fold manual on U80, two for the fan apex
    assert sum("fan apex" in m for m in r.manual) == 2, r.manual
    assert r.verdict == "ok", r.reasons


def test_panel_bent_before_props_the_sheet_when_it_touches_the_die():
    """What fab's apex verdict says, in the twin: the transverse fold pressed after the turn-over,
    the valley fold made before.  With only the fold's two faces on the tooling (the rehearsal's
    sectional tooling) it loads as the stroke says; with every panel touching the die the panel
    across the valley fold rests on the die's top near the apex and props the sheet: the fold
    comes out about 5 deg off and the valley fold is pushed back."""
    from twin.fab.bending import angle_for_stroke
    from twin.sim.fold import fold_piece
    from twin.stock.materials import get_material

    pp = _fab("as_drawn").pieces[0]
    mat = get_material(pp.metal)
    folds = list(pp.folds)
    k = [round(math.degrees(f.target_angle_rad)) for f in folds].index(10)
    v = [round(math.degrees(f.target_angle_rad)) for f in folds].index(15)
    f = folds[k]
    done = [None] * 3
    done[v] = folds[v].target_angle_rad
    expect = angle_for_stroke(f.stroke_m, mat, T, f.die)
    sectional = fold_piece("F1", pp.cut, mat, T, folds, k, f.stroke_m, f.die, done_angles=done)
    everything = fold_piece("F1", pp.cut, mat, T, folds, k, f.stroke_m, f.die, done_angles=done,
                            tooling_contacts="all")
    assert abs(math.degrees(sectional.loaded_angle - expect)) < 0.1
    assert math.degrees(everything.loaded_angle - expect) > 2.0
    assert math.degrees(folds[v].target_angle_rad - everything.fold_angles[v]) > 2.0


@pytest.mark.parametrize("mirror", [False, True])
def test_robot_fan_rehearses_clean(mirror):
    """The all-valley thin fan the robot folds (tests/fab's _robot_fan): gripped, laid on U20 with
    each diagonal on the die axis, pressed: every fold within 0.1 deg, nothing left to the operator."""
    from test_fab_fan_folds import _robot_fan

    from twin.fab.tooling import DIE_SET
    from twin.records.fab import FabPlan
    from twin.sim.rehearse import rehearse_plan

    pp = _robot_fan(mirror)
    r = rehearse_plan(FabPlan(pieces=(pp,), tooling=DIE_SET[0], dies=DIE_SET), media=False).pieces[0]
    assert r.verdict == "ok", r.reasons
    assert len(r.folds) == 3 and all(abs(f.error_deg) < 0.1 for f in r.folds), r.folds
    assert not r.manual


def test_mixed_thin_fan_rehearses_with_the_turn_over():
    """The thin fan of both directions, mountains first (fab's order for it): the two mountain folds
    by the robot with the piece turned over, the valley fold manual on its die; all within 0.1 deg."""
    from twin.fab.piece import plan_piece
    from twin.fab.tooling import DIE_SET
    from twin.records.fab import FabPlan
    from twin.sim.rehearse import rehearse_plan

    cut = ((0.0, 0.0), (0.3, 0.0), (0.3, 0.6), (0.0, 0.6))
    pp = plan_piece("R2", "aluminium", 0.0005, cut, [
        (((0.0, 0.35), (0.3, 0.35)), "mountain", math.radians(10)),
        (((0.0, 0.35), (0.3, 0.6)), "valley", math.radians(15)),
        (((0.0, 0.35), (0.15, 0.6)), "mountain", math.radians(20))])
    assert [f.robot_ok for f in pp.folds] == [True, True, False]
    r = rehearse_plan(FabPlan(pieces=(pp,), tooling=DIE_SET[0], dies=DIE_SET), media=False).pieces[0]
    assert r.verdict == "ok", r.reasons
    assert len(r.folds) == 3 and all(abs(f.error_deg) < 0.1 for f in r.folds), r.folds
    assert any("turned over" in n for n in r.notes) and any("fan apex" in m for m in r.manual)


def test_design_engines_fan_rehearses():
    """The arch's fan piece W5 (tests/fab: its diagonal into the flaps' V, the relief on U20 beside a
    joint's M3 hole): pressed on the whole piece, both fan folds within 0.1 deg of their targets."""
    from test_fab_fan_folds import W5_CUT, W5_FOLDS

    from twin.fab.piece import plan_piece
    from twin.fab.tooling import DIE_SET
    from twin.records.fab import FabPlan
    from twin.sim.rehearse import rehearse_plan

    pp = plan_piece("W5", "galvanized_steel", T, W5_CUT, W5_FOLDS, drill=[(0.0239, 0.0424)], drill_diameters=[0.0034])
    r = rehearse_plan(FabPlan(pieces=(pp,), tooling=DIE_SET[0], dies=DIE_SET), media=False).pieces[0]
    assert not [x for x in r.reasons if x.startswith("fold")], r.reasons
    assert len(r.folds) == 2 and all(abs(f.error_deg) < 0.1 for f in r.folds), r.folds
    assert not [n for n in r.notes if "strip" in n or "did not seat" in n], r.notes
