"""Presses along a fold (twin.fab.strokes): layout, force per press, the blade past the fold's ends."""

import math

import pytest

from twin.fab.folds import plan_fold
from twin.fab.force import bending_force
from twin.fab.robot import kr6_r900_sixx
from twin.fab.strokes import blade_beyond_fold, free_overhang, plan_strokes, stroke_layout
from twin.fab.tooling import DIE_SET
from twin.records import FoldSpec
from twin.records.cell import cell_geometry
from twin.stock.materials import get_material

B = 0.12
GALV = get_material("galvanized_steel")


def _tiles(layout, L):
    assert layout[0][0] == 0.0 and layout[-1][1] == pytest.approx(L)
    for (a0, a1, *_), (b0, *_rest) in zip(layout, layout[1:]):
        assert b0 == pytest.approx(a1)
    for s0, s1, b0, b1 in layout:
        assert b1 - b0 == pytest.approx(B)  # the blade keeps its length
        assert b0 <= s0 + 1e-12 and b1 >= s1 - 1e-12  # the blade covers the stretch it bends


@pytest.mark.parametrize("L, lmax, n, contacts", [
    (0.08, math.inf, 1, [0.08]),          # shorter than the blade, pushable: one press
    (0.08, 0.05, 2, [0.04, 0.04]),        # too much force at once: half from each end
    (0.20, math.inf, 2, [0.10, 0.10]),    # longer than the blade: two presses from the ends
    (0.24, math.inf, 2, [0.12, 0.12]),
    (0.30, math.inf, 3, [0.10, 0.12, 0.10]),  # inside a long fold the whole blade is on the sheet
    (0.47, 0.01, 4, [0.1175, 0.12, 0.12, 0.1175]),
])
def test_layout_rules(L, lmax, n, contacts):
    lay = stroke_layout(L, B, lmax)
    assert len(lay) == n
    _tiles(lay, L)
    st = plan_strokes(L, B, 1000.0, 1000.0 * lmax if math.isfinite(lmax) else math.inf)
    assert [s.contact_m for s in st] == pytest.approx(contacts)
    assert [s.force_N for s in st] == pytest.approx([1000.0 * c for c in contacts])


def test_overhang_limits_the_end_presses():
    # 0.2 m fold, no room past its first end: the first press's blade starts at the end (contact 0.12)
    st = plan_strokes(0.2, B, 1.0, overhang=(0.0, B))
    assert st[0].blade_s0_m == pytest.approx(0.0) and st[0].contact_m == pytest.approx(0.12)
    assert st[1].contact_m == pytest.approx(0.08) and blade_beyond_fold(st, 0.2, (0.0, B)) == 0.0
    # a 0.1 m fold with 5 mm of room at each end: the 120 mm blade presses 10 mm of sheet beyond
    st = plan_strokes(0.1, B, 1.0, overhang=(0.005, 0.005))
    assert len(st) == 1 and st[0].contact_m == pytest.approx(0.11)
    assert blade_beyond_fold(st, 0.1, (0.005, 0.005)) == pytest.approx(0.01)


def test_free_overhang_from_the_outline():
    # an L-shaped piece: the fold x = 0.1 from y = 0 to 0.1 ends at the notch; past y = 0.1 the
    # line runs 0.03 m over no sheet, then enters the upper arm (y 0.13 .. 0.3)
    cut = ((0.0, 0.0), (0.2, 0.0), (0.2, 0.1), (0.05, 0.1), (0.05, 0.13), (0.2, 0.13), (0.2, 0.3), (0.0, 0.3))
    o0, o1 = free_overhang(cut, ((0.1, 0.0), (0.1, 0.1)), B)
    assert o0 == pytest.approx(B) and o1 == pytest.approx(0.03, abs=3e-4)
    assert free_overhang(None, ((0.1, 0.0), (0.1, 0.1)), B) == (B, B)


def test_plan_force_is_the_hardest_press_and_the_verdict_follows():
    # 0.6 mm galvanised steel on U20 over a 0.2 m lap: the whole length needs twice what one press does
    L, t = 0.2, 0.0006
    f = plan_fold(GALV, t, math.radians(10), ((0.0, 0.0), (L, 0.0)), flange_lengths=(0.015, 0.3), dies=DIE_SET)
    assert f.die.name == "U20"  # 15 mm flange: U40 needs >= 20 mm
    assert len(f.strokes) == 2 and f.force_N == pytest.approx(bending_force(GALV, t, 0.1, 0.02))
    cap = kr6_r900_sixx().push_capacity_N
    assert f.robot_ok == (f.force_N <= cap)
    # with the die given and a fold short enough for one press
    g = plan_fold(GALV, t, math.radians(10), ((0.0, 0.0), (0.05, 0.0)), flange_lengths=(0.015, 0.3), dies=DIE_SET)
    assert len(g.strokes) == 1 and g.force_N == pytest.approx(bending_force(GALV, t, 0.05, 0.02)) and g.robot_ok
    # the default blade is the end effector's
    assert f.strokes[0].blade_s1_m - f.strokes[0].blade_s0_m == pytest.approx(cell_geometry().punch_blade_m)


def test_sheet_past_both_ends_makes_the_fold_manual():
    # a 100 mm fold that stops 100 mm short of both side edges (the sheet goes on along its line):
    # the 120 mm blade would press 20 mm of sheet beyond it
    cut = ((0.0, 0.0), (0.3, 0.0), (0.3, 0.2), (0.0, 0.2))
    line = ((0.1, 0.1), (0.2, 0.1))
    assert free_overhang(cut, line, B) == pytest.approx((0.0, 0.0), abs=3e-4)
    f = plan_fold(get_material("aluminium"), 0.0005, math.radians(5), line, flange_lengths=(0.05, 0.05),
                  dies=DIE_SET, cut=cut)
    assert not f.robot_ok and "would also press 20 mm of sheet past the fold's end" in f.manual_reason
    # the same fold reaching the edges is the robot's
    g = plan_fold(get_material("aluminium"), 0.0005, math.radians(5), ((0.1, 0.0), (0.1, 0.1)),
                  flange_lengths=(0.05, 0.05), dies=DIE_SET, cut=((0.0, 0.0), (0.2, 0.0), (0.2, 0.1), (0.0, 0.1)))
    assert g.robot_ok and not g.manual_reason


def test_strokes_round_trip_in_the_fold_record():
    f = plan_fold(GALV, 0.0006, math.radians(10), ((0.0, 0.0), (0.3, 0.0)), flange_lengths=(0.05, 0.3), dies=DIE_SET)
    back = FoldSpec.from_dict(f.to_dict())
    assert back == f and len(back.strokes) == 3


def test_fold_longer_than_the_die_is_manual():
    g = cell_geometry()
    L = g.die_length + 0.05
    f = plan_fold(get_material("aluminium"), 0.0005, math.radians(5), ((0.0, 0.0), (L, 0.0)),
                  flange_lengths=(0.05, 0.05), dies=DIE_SET)
    assert not f.robot_ok and f"longer than the {g.die_length * 1e3:.0f} mm dies" in f.manual_reason
    assert plan_fold(get_material("aluminium"), 0.0005, math.radians(5), ((0.0, 0.0), (g.die_length, 0.0)),
                     flange_lengths=(0.05, 0.05), dies=DIE_SET).robot_ok
