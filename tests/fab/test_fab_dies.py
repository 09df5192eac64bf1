"""The die set and the per-fold die choice (twin.fab.folds.choose_die) against hand computation."""

import math

import pytest

from twin.errors import FabricationError
from twin.fab.bending import inside_radius, min_flange_length
from twin.fab.folds import BY_HAND, choose_die, plan_fold
from twin.fab.force import bending_force
from twin.fab.robot import kr6_r900_sixx
from twin.fab.tooling import DIE_SET, die_named, thickness_range
from twin.stock.materials import get_material

AL = get_material("aluminium")
SS = get_material("stainless_steel")
LINE = ((0.0, 0.0), (0.2, 0.0))


def test_die_set_documented_values():
    assert [d.name for d in DIE_SET] == ["U20", "U40", "U60", "U80"]
    for d in DIE_SET:
        assert d.die_shoulder_radius == pytest.approx(d.die_v / 10) and d.die_depth == pytest.approx(d.die_v)
    assert die_named("U60").die_v == 0.06
    with pytest.raises(FabricationError, match="unknown die 'U99'.*U20, U40, U60, U80"):
        die_named("U99")
    # V/160 .. V/6: 0.5 mm still on U80 (80/160), 2 mm not below U20 (20/6 = 3.3 mm)
    assert thickness_range(die_named("U80"))[0] == pytest.approx(0.0005)


def test_force_falls_with_v_radius_grows():
    # 0.5 mm 5052 over 0.2 m: C = 1.20 (V/t >= 16): F = 1.2 * 228e6 * 0.2 * 0.25e-6 / V
    forces = [bending_force(AL, 0.0005, 0.2, d.die_v) for d in DIE_SET]
    assert forces[0] == pytest.approx(1.2 * 228e6 * 0.2 * 0.25e-6 / 0.02)  # 684 N
    assert forces == pytest.approx([684.0, 342.0, 228.0, 171.0])
    radii = [inside_radius(AL, 0.0005, d) for d in DIE_SET]
    assert radii == pytest.approx([0.14 * d.die_v for d in DIE_SET])


def test_narrowest_pushable_die_is_chosen():
    # 0.2 m is longer than the 120 mm punch blade: two presses of 0.1 m from the ends, each
    # 1.2 * 228e6 * 0.1 * 0.25e-6 / V: U20 342 N, U40 171 N, U60 114 N, U80 85.5 N
    f0 = plan_fold(AL, 0.0005, math.radians(20), LINE, flange_lengths=(0.1, 0.1), dies=DIE_SET)
    assert f0.die.name == "U20" and f0.robot_ok and f0.force_N == pytest.approx(342.0)  # < 539 N
    assert [v for s in f0.strokes for v in (s.s0_m, s.s1_m, s.contact_m)] == pytest.approx([0, 0.1, 0.1, 0.1, 0.2, 0.1])
    weak = kr6_r900_sixx(300.0)  # U20's 342 N is too much, U40's 171 N is not
    f = plan_fold(AL, 0.0005, math.radians(20), LINE, robot=weak, flange_lengths=(0.1, 0.1), dies=DIE_SET)
    assert f.die.name == "U40" and f.die_choice == "robot" and f.robot_ok and not f.manual_reason
    assert f.force_N == pytest.approx(171.0)
    assert f.inside_radius_m == pytest.approx(0.14 * 0.04)
    # a robot of 80 N pushes none (U80 85.5 N) -> the widest that fits, manual, with the reason
    f2 = plan_fold(AL, 0.0005, math.radians(20), LINE, robot=kr6_r900_sixx(80.0), flange_lengths=(0.1, 0.1),
                   dies=DIE_SET)
    assert f2.die.name == "U80" and f2.die_choice.startswith("manual") and not f2.robot_ok
    assert f2.manual_reason.startswith("86 N on the hardest of 2 presses (100 mm under the 120 mm blade) on U80 > "
                                       "robot capacity 80 N")
    # short flanges rule out the wide dies: 25 mm flanges fit U20/U40 (>= V/2 / cos a) but not U60
    assert min_flange_length(math.radians(21), die_named("U60")) > 0.025 > min_flange_length(math.radians(21),
                                                                                             die_named("U40"))
    f3 = plan_fold(AL, 0.0005, math.radians(20), LINE, robot=kr6_r900_sixx(80.0), flange_lengths=(0.025, 0.1),
                   dies=DIE_SET)
    assert f3.die.name == "U40" and not f3.robot_ok
    assert "U60: flange 25.0 mm < 30.6 mm needed" in f3.manual_reason and "U80: flange" in f3.manual_reason


def test_flanges_too_short_for_every_die_fold_by_hand():
    # a 5 mm flange: U20 needs >= 10 mm (V/2): no die of the set -> by hand, off the die
    f = plan_fold(SS, 0.001, math.radians(30), LINE, flange_lengths=(0.005, 0.1), piece="P3", fold=2, dies=DIE_SET)
    assert f.die is None and f.die_choice == BY_HAND and not f.robot_ok and f.stroke_m == 0.0
    assert f.compensated_angle_rad > f.target_angle_rad  # the over-bend to aim for, as on U20
    # with the die given, the same fold is an error naming piece and fold
    with pytest.raises(FabricationError, match=r"piece P3, fold 2: flange 5.0 mm is too short.*V = 20 mm"):
        plan_fold(SS, 0.001, math.radians(30), LINE, flange_lengths=(0.005, 0.1), piece="P3", fold=2,
                  tooling=die_named("U20"))
    # a thickness no die takes is an error naming every die tried
    with pytest.raises(FabricationError, match=r"piece P3, fold 2: thickness 0.02 m is out of range"):
        plan_fold(SS, 0.02, math.radians(30), LINE, piece="P3", fold=2, dies=DIE_SET)


def test_given_die_is_used_alone():
    d = die_named("U20")
    f = plan_fold(AL, 0.0005, math.radians(20), LINE, tooling=d, robot=kr6_r900_sixx(300.0))
    assert f.die == d and f.die_choice == "given" and not f.robot_ok  # 342 N per press > 300 N
    assert plan_fold(AL, 0.0005, math.radians(20), LINE).die == d  # the default: U20 alone


def test_choose_die_thick_steel_stays_narrow():
    # 2 mm stainless over 0.2 m: U80 (V/t 40) needs 1.2*505e6*0.2*4e-6/0.08 = 6060 N: manual on the widest
    die, why = choose_die(SS, 0.002, math.radians(15), 0.2, 539.0)
    assert die.name == "U80" and why.startswith("manual")


def test_die_in_krl_and_cut_list(tmp_path):
    from krlparse import parse_dat, run_src

    from twin.fab.cutlist import cutlist_html
    from twin.fab.krl import generate_krl
    from twin.fab.motion import IO, motion_plan_for_piece
    from twin.fab.piece import plan_piece
    from twin.records import FabPlan

    # a robot of 350 N; 0.5 mm aluminium.  A 0.3 m fold: three presses, the middle one under the
    # whole 120 mm blade: 410 N on U20 > 350 N, 205 N on U40 -> robot on U40; a 0.1 m fold in one
    # press stays on U20 (342 N)
    weak = kr6_r900_sixx(350.0)
    cut = ((0.0, 0.0), (0.3, 0.0), (0.3, 0.3), (0.0, 0.3))
    p = plan_piece("D1", "aluminium", 0.0005, cut,
                   [(((0.1, 0.0), (0.1, 0.3)), "valley", math.radians(10)),
                    (((0.2, 0.18), (0.3, 0.18)), "valley", math.radians(20))], robot=weak)
    # fold order groups by die, narrowest first: the U20 fold, then the U40 one
    assert [f.die.name for f in p.folds] == ["U20", "U40"] and all(f.robot_ok for f in p.folds)
    mp = motion_plan_for_piece(p, AL.density)
    src, dat = generate_krl(mp)
    pts = parse_dat(dat)
    assert "BASE_DIE_U40" in dat and "$BASE = BASE_DIE_U40" in src and "$BASE = BASE_FOLDING" in src
    assert "on dies U20, U40" in src.splitlines()[1]
    moves, io = run_src(src, pts)
    assert len(moves) == len(mp.moves)
    # one die change: U20 is in the holder, U40 is mounted before the second fold
    changes = [e.name for e in mp.io_events if e.name.startswith("operator: mount die")]
    assert changes == ["operator: mount die U40"]
    assert sum(1 for e in io if e == ("out", IO["lamp_out"], True)) >= 2
    # the stroke on each die is the plan's
    strokes = [m for m in mp.moves if m.comment.startswith("stroke")]
    assert [len(f.strokes) for f in p.folds] == [1, 3]
    assert [m.comment.split(" on die ")[1].split()[0] for m in strokes] == ["U20", "U40", "U40", "U40"]
    assert [round(float(m.comment.split()[1]) * 1e-3, 6) for m in strokes] == \
        [round(f.stroke_m, 6) for f in p.folds for _ in f.strokes]
    # the three presses of the long fold (0.3 m in three 0.1 m stretches): the middle blade centred
    # on the die's middle, the end ones hanging 20 mm past the fold's ends: centres at
    # +-(0.15 - 0.1 + 0.06) = +-0.11 m along the die axis (the flat-pattern correction shortens
    # the line by a few micrometres)
    xs = sorted(m.position[0] for m in strokes[1:])
    assert xs == pytest.approx([-0.11, 0.0, 0.11], abs=1e-4)
    # a piece whose first fold needs another die gets it mounted before the first grip
    q = plan_piece("D2", "aluminium", 0.0005, cut, [(((0.1, 0.0), (0.1, 0.3)), "valley", math.radians(10))],
                   robot=weak)
    mq = motion_plan_for_piece(q, AL.density)
    names = [e.name for e in mq.io_events]
    assert "operator: mount die U40" in names
    first_grip = next(i for i, m in enumerate(mq.moves) if m.comment.startswith("above grip point"))
    assert next(e.after_move for e in mq.io_events if e.name == "operator: mount die U40") < first_grip
    html = cutlist_html(FabPlan(pieces=(p,), tooling=DIE_SET[0], dies=DIE_SET))
    assert "U40" in html and "U20" in html
