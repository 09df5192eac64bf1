"""The bend allowance on joint flaps (twin.fab.flat.flat_pattern by region, and the bend-zone
checks of plan_piece): a short fold along part of the outline moves only its flap, the body
beside it keeps its place; a fold across the piece removes the strip as before."""

import dataclasses
import math

import pytest
from shapely.affinity import translate
from shapely.geometry import Point, Polygon

from twin.errors import FabricationError
from twin.fab.bending import bend_allowance, k_factor
from twin.fab.flat import flat_pattern
from twin.fab.piece import plan_piece
from twin.records.fab import FoldSpec

T = 0.001  # 1 mm galvanized steel
RI = 0.0032  # U20's inside radius (0.16 V), the narrowest die of the set


def _fold(line, angle_deg, ri=RI, t=T):
    """A FoldSpec with the closed-form bend allowance (DIN 6935 K) of a fold bent to angle_deg."""
    th = math.radians(angle_deg)
    k = k_factor(ri, t)
    corr = bend_allowance(th, ri, t, k) - 2 * math.tan(th / 2) * (ri + t / 2)
    return FoldSpec(line=line, direction="valley", target_angle_rad=th, compensated_angle_rad=th, stroke_m=0.0,
                    force_N=0.0, robot_ok=False, inside_radius_m=ri, k_factor=k, flat_correction_m=corr)


def _flap(a, b, w):
    """The form-finder's overlap flap on edge a->b (outward to the right of a->b for a CCW
    outline): a trapezoid w wide, its ends chamfered at 45 deg; returns the two outer corners."""
    L = math.dist(a, b)
    ux, uy = (b[0] - a[0]) / L, (b[1] - a[1]) / L
    nx, ny = uy, -ux  # outward
    return [(a[0] + ux * w + nx * w, a[1] + uy * w + ny * w), (b[0] - ux * w + nx * w, b[1] - uy * w + ny * w)]


def _near(p, q, tol=1e-12):
    return math.dist(p, q) < tol


# An L-shaped body: arms 0..300 x 0..100 and 0..150 x 0..250 (mm).  Flap A on the inner edge
# y = 100 (x 170..280, 20 mm, bent 140 deg: a ~11 mm correction), flap B on the left edge
# x = 0 (y 20..230, 15 mm, 10 deg).  A's fold line, extended, crosses the vertical arm and B.
A0, A1 = (0.280, 0.100), (0.170, 0.100)  # on the inner edge, walked as the CCW outline does
B0, B1 = (0.0, 0.230), (0.0, 0.020)
L_CUT = ([(0.0, 0.0), (0.3, 0.0), (0.3, 0.1), A0] + _flap(A0, A1, 0.020) + [A1, (0.15, 0.1), (0.15, 0.25),
         (0.0, 0.25), B0] + _flap(B0, B1, 0.015) + [B1])
A_FAR = _flap(A0, A1, 0.020)
B_FAR = _flap(B0, B1, 0.015)
B_HOLES = [(-0.0075, y) for y in (0.04, 0.09, 0.1, 0.11, 0.16, 0.21)]  # on B's centre line, one on A's line
BODY_HOLES = [(0.075, 0.0925), (0.225, 0.05)]


def test_l_cut_is_what_it_claims():
    p = Polygon(L_CUT)
    assert p.is_valid and p.exterior.is_ccw
    assert all(p.contains(Point(q)) for q in B_HOLES + BODY_HOLES)
    assert Polygon(L_CUT).exterior.distance(Point(B_HOLES[3])) == pytest.approx(0.0075)


def test_second_flap_on_an_adjacent_edge_stays_with_the_body():
    # B's own correction (10 deg: 10 um) left out, so what moves is A's doing
    fa, fb = _fold((A1, A0), 140.0), dataclasses.replace(_fold((B1, B0), 10.0), flat_correction_m=0.0)
    d = -fa.flat_correction_m
    assert d > 0.01  # the case is what it claims: a large allowance (a steep hand-folded flap)
    cut, (ga, gb), holes = flat_pattern(L_CUT, [fa, fb], B_HOLES + BODY_HOLES)
    # B's holes, B's outline and the body do not move (the half-plane shift cut B at y = 100 +- d/2)
    assert holes[:len(B_HOLES)] == [pytest.approx(h, abs=1e-12) for h in B_HOLES]
    assert holes[len(B_HOLES):] == [pytest.approx(h, abs=1e-12) for h in BODY_HOLES]
    for q in [(0.0, 0.0), (0.3, 0.0), (0.3, 0.1), (0.15, 0.1), (0.15, 0.25), (0.0, 0.25), B0, B1] + B_FAR:
        assert any(_near(q, c) for c in cut), q
    assert gb.line == fb.line
    # flap A: its far edge comes d nearer the body, its fold line (the bend's centre) d/2
    for q in A_FAR:
        assert any(_near((q[0], q[1] - d), c, 1e-9) for c in cut), q
    assert [c for q in ga.line for c in q] == pytest.approx([A1[0], A1[1] - d / 2, A0[0], A0[1] - d / 2], abs=1e-12)
    # the area lost: the body's strip d/2 x 110 mm beside the fold, the flap's d/2 strip less
    # its 45-deg chamfers' two triangles (d/2)^2 / 2
    h, lf = d / 2, math.dist(A0, A1)
    p = Polygon(cut)
    assert p.is_valid and p.exterior.is_ccw
    assert Polygon(L_CUT).area - p.area == pytest.approx(2 * h * lf - h * h, rel=1e-9)
    # B's flap keeps its width and both of its holes' edge distances
    for hq in B_HOLES:
        assert p.exterior.distance(Point(hq)) == pytest.approx(Polygon(L_CUT).exterior.distance(Point(hq)), abs=1e-12)


RECT = ((0.0, 0.0), (0.3, 0.0), (0.3, 0.2), (0.0, 0.2))


def test_through_fold_is_the_strip_removal_of_a_rectangle():
    """Analytic: a strip of width d about x = 120 mm comes out, each side moves d/2 toward it."""
    f = _fold(((0.12, 0.0), (0.12, 0.2)), 90.0)
    d = -f.flat_correction_m
    h = d / 2
    pts = [(0.05, 0.1), (0.2, 0.03), (0.119, 0.15)]
    cut, (g,), out = flat_pattern(RECT, [f], pts)
    want = sorted([(h, 0.0), (0.3 - h, 0.0), (0.3 - h, 0.2), (h, 0.2)])
    assert [c for q in sorted(cut) for c in q] == pytest.approx([c for q in want for c in q], abs=1e-15)
    assert g.line == f.line  # the centre line stays
    assert [c for q in out for c in q] == pytest.approx([0.05 + h, 0.1, 0.2 - h, 0.03, 0.119 + h, 0.15], abs=1e-15)


def test_oblique_through_fold_is_the_two_halves_moved_together():
    """A parallelogram folded parallel to its slanted sides: the outline crosses the fold's ends
    at 63 deg, so the whole strip |s| < d/2 goes (the jog of d cot(63 deg) at the top and bottom
    edges); reference: the two halves beyond the strip, clipped and moved with shapely."""
    para = [(0.0, 0.0), (0.3, 0.0), (0.36, 0.12), (0.06, 0.12)]
    line = ((0.15, 0.0), (0.21, 0.12))
    f = _fold(line, 90.0)
    d = -f.flat_correction_m
    h = d / 2
    L = math.dist(*line)
    u = ((line[1][0] - line[0][0]) / L, (line[1][1] - line[0][1]) / L)
    n = (-u[1], u[0])
    cut, _, _ = flat_pattern(para, [f])
    p = Polygon(cut)
    big = 1.0

    def half(s0, s1):
        q0 = line[0]
        return Polygon([(q0[0] + u[0] * t + n[0] * s, q0[1] + u[1] * t + n[1] * s)
                        for t, s in ((-big, s0), (big, s0), (big, s1), (-big, s1))])

    left = translate(Polygon(para).intersection(half(h, big)), -h * n[0], -h * n[1])
    right = translate(Polygon(para).intersection(half(-big, -h)), h * n[0], h * n[1])
    assert p.is_valid and p.exterior.is_ccw and len(cut) == 8  # 4 corners + 2 jogs of 2 points
    assert p.area == pytest.approx(Polygon(para).area - d * L, rel=1e-12)
    assert p.area == pytest.approx(left.area + right.area, rel=1e-12)
    assert p.buffer(1e-12).contains(left) and p.buffer(1e-12).contains(right)


def test_partial_flap_leaves_the_edge_beyond_its_ends_in_place():
    """A 20 mm flap along the middle of the top edge (x 60..240 mm), bent 120 deg: the top edge
    beyond the flap's ends keeps y = 200 mm; a step of d/2 down to the bend's centre line at the
    flap's ends; the corrected cut stays inside the design outline (the stock check holds)."""
    a, b = (0.24, 0.2), (0.06, 0.2)
    far = _flap(a, b, 0.02)
    cut0 = [(0.0, 0.0), (0.3, 0.0), (0.3, 0.2), a] + far + [b, (0.0, 0.2)]
    p = plan_piece("P1", "galvanized_steel", T, cut0, [((b, a), "valley", math.radians(120))],
                   stock_outline=cut0, drill=[(0.03, 0.193), (0.27, 0.193)], drill_diameters=[0.0034, 0.0034])
    f = p.folds[0]
    assert f.inside_radius_m == pytest.approx(RI)  # by hand, the narrowest die's radius
    d = -f.flat_correction_m
    assert d > 0.002  # more than twice the 1 mm stock tolerance: a symmetric shift would leave the stock
    for q in [(0.0, 0.0), (0.3, 0.0), (0.3, 0.2), a, b, (0.0, 0.2)]:
        assert any(_near(q, c) for c in p.cut), q
    for x in (0.06, 0.24):  # the steps at the flap's ends
        assert any(_near((x, 0.2 - d / 2), c, 1e-12) for c in p.cut)
    assert f.line[0][1] == pytest.approx(0.2 - d / 2, abs=1e-12) and f.line[1][1] == pytest.approx(0.2 - d / 2)
    assert max(y for _, y in p.cut) == pytest.approx(0.22 - d, abs=1e-12)
    assert Polygon(cut0).buffer(1e-9).contains(Polygon(p.cut))
    # the holes beside the flap's ends are 4.4 mm from its centre line but beyond its ends:
    # not in its bend zone (they would be for the infinite line), and they did not move
    ba = bend_allowance(f.target_angle_rad, RI, T, f.k_factor)
    assert abs(0.193 - (0.2 - d / 2)) < ba / 2 + 0.0017
    assert list(p.drill) == [pytest.approx((0.03, 0.193), abs=1e-12), pytest.approx((0.27, 0.193), abs=1e-12)]


def test_hole_in_a_bend_zone_is_refused_naming_the_piece():
    # 90 deg on U20 (test_fab_flat's worked example): BA = 5.735 mm, so a 5.5 mm hole must keep
    # 2.87 + 2.75 = 5.62 mm from the fold line in the corrected pattern (d/2 = 0.83 mm nearer
    # than in the design)
    from twin.fab.tooling import DEFAULT_TOOLING

    def plan(x_mm):
        return plan_piece("W9", "galvanized_steel", T, RECT, [(((0.15, 0.0), (0.15, 0.2)), "valley", math.radians(90))],
                          drill=[(0.15 + x_mm / 1e3, 0.1)], tooling=DEFAULT_TOOLING)

    with pytest.raises(FabricationError) as e:
        plan(6.0)  # 5.17 mm from the line after the correction
    msg = str(e.value)
    assert msg.startswith("piece W9: drill hole of 5.5 mm") and "bend zone of fold 1" in msg and "5.6 mm" in msg
    assert plan(6.6).drill[0][0] == pytest.approx(0.1566 - 0.000832286, abs=1e-8)  # 5.77 mm: clear


def _flap_piece(angle_deg, holes_on_flap=True):
    """A 300 x 200 mm body, a 15 mm M3 joint flap along the top edge's middle onto 'NB'."""
    a, b = (0.24, 0.2), (0.06, 0.2)
    cut = [(0.0, 0.0), (0.3, 0.0), (0.3, 0.2), a] + _flap(a, b, 0.015) + [b, (0.0, 0.2)]
    holes = [(x, 0.2075) for x in (0.09, 0.15, 0.21)] if holes_on_flap else []
    return plan_piece("J7", "galvanized_steel", T, cut, [((b, a), "mountain", math.radians(angle_deg))],
                      drill=holes, drill_diameters=[0.0034] * len(holes), joints={0: "NB"})


def test_joint_flap_too_narrow_after_the_allowance_is_refused():
    # 140 deg on Ri 3.2 mm: d/2 = 5.7 mm off the flap, BA/2 = 4.5 mm of it bent: 4.8 mm stay flat,
    # an M3 hole (3.4 mm) needs 6.1 + 1.7 mm
    with pytest.raises(FabricationError) as e:
        _flap_piece(140.0)
    msg = str(e.value)
    assert msg.startswith("piece J7: the joint flap of fold 1") and "onto NB" in msg and "need >= 7.8 mm" in msg
    th = math.radians(140.0)
    k = k_factor(RI, T)
    flat = 0.015 - (2 * math.tan(th / 2) * (RI + T / 2) - bend_allowance(th, RI, T, k)) / 2 - bend_allowance(
        th, RI, T, k) / 2
    assert f"keeps only {flat * 1e3:.1f} mm flat" in msg
    # the same flap bent 60 deg keeps 12.9 mm flat: planned; without holes the 140 deg one is too
    p = _flap_piece(60.0)
    assert len(p.drill) == 3 and p.folds[0].joint == "NB"
    assert _flap_piece(140.0, holes_on_flap=False).folds[0].joint == "NB"
