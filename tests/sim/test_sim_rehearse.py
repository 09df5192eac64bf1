"""Rehearsal of a hand-made plan: clean run passes, every injected fault is caught and named,
bad input gives a clear error, determinism, the CLI writes rehearsal.json (and media)."""

from __future__ import annotations

import json
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.mujoco

sys.path.insert(0, str(Path(__file__).parent))
from plan_fixture import make_plan  # noqa: E402


@pytest.fixture(scope="module")
def plan():
    return make_plan()


@pytest.fixture(scope="module")
def clean(plan):
    from twin.sim.rehearse import rehearse_plan

    return rehearse_plan(plan, media=False)


def test_clean_plan_passes(clean):
    for p in clean.pieces:
        assert p.verdict == "ok", p.reasons
        assert p.grip.held and p.grip.max_slip_m < 0.002
        assert len(p.folds) == 1 and abs(p.folds[0].error_deg) <= 1.0
        assert p.min_clearance_m > 0
    assert clean.real_time_factor > 1


@pytest.mark.parametrize("fault,needle", [
    ("pose-error=0.005", "pose error"),
    ("weak-vacuum=0.05", "grip drop"),
    ("wrong-stroke=+0.002", "fold 0: angle"),
    ("missing-piece", "missing piece"),
    ("unreachable", "unreachable"),
])
def test_injected_fault_is_caught(plan, fault, needle):
    from twin.sim.rehearse import parse_faults, rehearse_plan

    r = rehearse_plan(plan, pieces=["T01"], faults=parse_faults([fault]), media=False)
    p = r.pieces[0]
    assert p.verdict == "fail"
    assert any(needle in x for x in p.reasons), p.reasons


def test_bad_input(plan):
    from twin.errors import ConfigError
    from twin.sim.rehearse import parse_faults, rehearse_plan

    with pytest.raises(ConfigError, match="P999"):
        rehearse_plan(plan, pieces=["P999"], media=False)
    with pytest.raises(ConfigError, match="unknown fault"):
        parse_faults(["gremlins"])
    with pytest.raises(ConfigError, match="out of range"):
        parse_faults(["weak-vacuum=7"])


def test_fold_line_outside_outline_is_a_verdict_not_a_crash(plan):
    import dataclasses

    from twin.sim.rehearse import rehearse_plan

    pp = plan.pieces[0]
    bad_fold = dataclasses.replace(pp.folds[0], line=((1.0, 1.0), (1.2, 1.0)))
    bad = dataclasses.replace(plan, pieces=(dataclasses.replace(pp, folds=(bad_fold,)),))
    r = rehearse_plan(bad, media=False)
    assert r.pieces[0].verdict in ("ok", "fail")  # the fold press itself does not need the line


def test_rehearsal_is_deterministic(plan, clean):
    from twin.sim.rehearse import rehearse_plan

    again = rehearse_plan(plan, media=False)
    a = [(p.verdict, p.grip.max_slip_m, [f.achieved_angle_rad for f in p.folds]) for p in clean.pieces]
    b = [(p.verdict, p.grip.max_slip_m, [f.achieved_angle_rad for f in p.folds]) for p in again.pieces]
    assert a == b


@pytest.mark.render
def test_cli_writes_rehearsal_and_media(tmp_path, plan, capsys):
    from twin.cli import main
    from twin.records import write_json_atomic

    fab = tmp_path / "FAB"
    write_json_atomic(fab / "plan.json", plan.to_dict())
    assert main(["rehearse", str(fab), "--pieces", "T02", "--out", str(tmp_path / "REH")]) == 0
    data = json.loads((tmp_path / "REH" / "rehearsal.json").read_text())
    p = data["pieces"][0]
    assert {"piece_id", "verdict", "reasons", "grip", "folds", "min_clearance_m"} <= set(p)
    assert {"held", "max_slip_m"} <= set(p["grip"])
    assert {"target_angle_rad", "achieved_angle_rad", "error_deg"} <= set(p["folds"][0])
    assert "real_time_factor" in data
    for pic in p["pictures"]:
        assert (tmp_path / "REH" / pic).stat().st_size > 1000
    assert (tmp_path / "REH" / p["video"]).exists()
    assert main(["rehearse", str(tmp_path / "nowhere"), "--out", str(tmp_path / "R2")]) == 2
    assert "no such file" in capsys.readouterr().err


def test_piece_not_in_inventory_is_a_verdict(plan):
    from twin.sim.rehearse import rehearse_plan

    r = rehearse_plan(plan, media=False, inventory_ids={"T02"})
    assert r.pieces[0].verdict == "fail" and "not in the inventory" in r.pieces[0].reasons[0]
    assert r.pieces[1].verdict == "ok"


def test_rehearsal_record_round_trips(clean):
    from twin.records import Rehearsal

    assert Rehearsal.from_dict(clean.to_dict()).to_dict() == clean.to_dict()


def test_fold_planned_by_hand_is_noted_not_pressed():
    """fab plans a fold no die of its set fits as by hand (die None, stroke 0): the rehearsal
    notes it and presses nothing, instead of failing the fold at 0 deg."""
    import dataclasses

    from plan_fixture import make_plan
    from twin.sim.rehearse import rehearse_plan

    plan = make_plan()
    p0 = plan.pieces[0]
    hand = dataclasses.replace(p0.folds[0], stroke_m=0.0, die=None,
                               die_choice="manual: no die fits the flanges (by hand)")
    plan = dataclasses.replace(plan, pieces=(dataclasses.replace(p0, folds=(hand,)),))
    r = rehearse_plan(plan, media=False).pieces[0]
    assert r.verdict == "ok", r.reasons
    assert r.folds == () and any("by hand" in n for n in r.notes)


def test_piece_whose_marks_the_nominal_placement_misses_is_laid_elsewhere():
    """A 1.1 m long sheet at the table's centre puts its far corners beyond the arm from the robot's
    foot: the twin lays it elsewhere / turns it on the station (as fab's marking layout does),
    the IK decides, and the note says where and why; the injected `unreachable` fault is still
    caught (that piece is not moved)."""
    from twin.records.fab import FabPlan, PiecePlan
    from twin.sim.rehearse import parse_faults, rehearse_plan

    L, W = 1.10, 0.30
    cut = ((0.0, 0.0), (L, 0.0), (L, W), (0.0, W))
    plan = FabPlan(pieces=(PiecePlan(piece_id="LONG", metal="aluminium", thickness=0.001, cut=cut, mark=cut,
                                     grip=(L / 2, W / 2, 0.0)),), tooling=make_plan().tooling)
    reh = rehearse_plan(plan, media=False)
    pr = reh.pieces[0]
    assert pr.verdict == "ok", pr.reasons
    laid = [n for n in pr.notes if n.startswith("laid at")]
    assert laid and "nominal: unreachable: mark point" in laid[0]
    bad = rehearse_plan(plan, faults=parse_faults(["unreachable"]), media=False).pieces[0]
    assert bad.verdict == "fail" and any(r.startswith("unreachable") for r in bad.reasons)


def test_piece_fab_leaves_to_the_operator_is_not_gripped_and_a_carried_one_drops():
    """fab's motion plan and the twin apply the same grip balance (twin.fab.grip): a sheet too heavy
    for the cup is planned `handling="operator"`; the rehearsal then leaves the grip to the
    operator (named in `manual`) and still presses and measures the fold.  The same piece
    planned as carried by the cup is caught by the twin as a grip drop."""
    import dataclasses
    import math

    from twin.fab.motion import motion_plan_for_piece
    from twin.fab.piece import plan_piece
    from twin.records.fab import FabPlan
    from twin.sim.rehearse import rehearse_plan
    from twin.stock.materials import get_material

    L, W, t = 1.1, 0.48, 0.0008
    cut = ((0.0, 0.0), (L, 0.0), (L, W), (0.0, W))
    p = plan_piece("HEAVY", "galvanized_steel", t, cut, [(((L / 2, 0.0), (L / 2, W)), "valley", math.radians(8))],
                   joint_edges=(((0.0, W), (0.0, 0.0)),))  # the bolt row off the fold (a hole on it is refused)
    mp = motion_plan_for_piece(p, get_material("galvanized_steel").density)
    assert mp.handling == "operator"
    by_hand = dataclasses.replace(p, handling=mp.handling, handling_reason=mp.handling_reason)
    carried = dataclasses.replace(p, handling="robot")
    tooling = make_plan().tooling
    r_hand = rehearse_plan(FabPlan(pieces=(by_hand,), tooling=tooling), media=False).pieces[0]
    assert not any(r.startswith("grip") for r in r_hand.reasons), r_hand.reasons
    assert any(m.startswith("grip and placing on the die: by the operator") for m in r_hand.manual)
    assert len(r_hand.folds) == 1 and abs(r_hand.folds[0].error_deg) <= 1.0
    r_cup = rehearse_plan(FabPlan(pieces=(carried,), tooling=tooling), media=False).pieces[0]
    assert r_cup.verdict == "fail" and any(r.startswith("grip") for r in r_cup.reasons), r_cup.reasons
