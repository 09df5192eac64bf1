"""The flat pattern corrected for the bend allowance (twin.fab.flat.flat_pattern): a worked
example, and the bent geometry rebuilt numerically from the corrected pattern."""

import math

import numpy as np
import pytest

from twin.fab.piece import plan_piece
from twin.fab.tooling import DEFAULT_TOOLING

RECT = ((0.0, 0.0), (0.3, 0.0), (0.3, 0.12), (0.0, 0.12))


def _one_fold(angle_deg=90.0, **kw):
    return plan_piece("W1", "galvanized_steel", 0.001, RECT, [(((0.15, 0.0), (0.15, 0.12)), "valley",
                                                               math.radians(angle_deg))],
                      drill=[(0.02, 0.06), (0.28, 0.06)], tooling=DEFAULT_TOOLING, **kw)


def test_worked_example_90deg_on_u20():
    # 1 mm galvanized on U20: Ri = 0.16 * 20 = 3.2 mm, K = (0.65 + 0.5 log10 3.2) / 2 = 0.4512875,
    # BA = pi/2 (3.2 + 0.4512875) = 5.735429 mm; the sharp fold's mid-surface length between the
    # tangent lines is 2 tan 45 (3.2 + 0.5) = 7.4 mm, so the pattern is 1.664571 mm shorter,
    # 0.832286 mm off each side of the fold line, which stays at x = 150 mm.
    p = _one_fold()
    f = p.folds[0]
    assert f.inside_radius_m == pytest.approx(0.0032) and f.flat_correction_m == pytest.approx(-1.664571e-3, abs=1e-8)
    xs = sorted({round(x, 9) for x, _ in p.cut})
    assert xs == pytest.approx([0.000832286, 0.3 - 0.000832286], abs=1e-8)
    assert [c for q in f.line for c in q] == pytest.approx([0.15, 0.0, 0.15, 0.12])
    assert [c for q in p.drill for c in q] == pytest.approx([0.02 + 0.000832286, 0.06, 0.28 - 0.000832286, 0.06],
                                                            abs=1e-8)
    assert any("shortened for the bend allowance" in n for n in p.notes)


@pytest.mark.parametrize("angle_deg", [12.0, 45.0, 90.0, 120.0])
def test_bent_pattern_lands_on_the_design_faces(angle_deg):
    """Bend the corrected pattern: flat flanges, a bend zone whose neutral fibre is BA long on
    radius Ri + K t, mid-surface radius Ri + t/2; the two flanges' mid-planes must meet on the
    line the design's faces meet on, 150 mm from each outer edge, as the design's faces do."""
    p = _one_fold(angle_deg)
    f = p.folds[0]
    t, ri, k, th = 0.001, f.inside_radius_m, f.k_factor, f.target_angle_rad
    ba = th * (ri + k * t)
    x_l = min(x for x, _ in p.cut)
    x_r = max(x for x, _ in p.cut)
    xf = f.line[0][0]
    l1 = (xf - ba / 2) - x_l  # flat flange lengths of the pattern (fold line = bend centre)
    l2 = x_r - (xf + ba / 2)
    rm = ri + t / 2
    # profile: flange 1 along +x from the edge, arc centre above its end, flange 2 turned by th
    t1 = np.array([l1, 0.0])
    c = t1 + [0.0, rm]
    t2 = c + rm * np.array([math.sin(th), -math.cos(th)])
    d2 = np.array([math.cos(th), math.sin(th)])
    far = t2 + l2 * d2
    # intersection of the two flange lines (y = 0 and t2 + s d2)
    s = -t2[1] / d2[1]
    x_meet = t2 + s * d2
    assert x_meet[1] == pytest.approx(0.0, abs=1e-12)
    assert x_meet[0] == pytest.approx(0.15, abs=1e-7)  # first face: 150 mm, as designed
    assert np.linalg.norm(far - x_meet) == pytest.approx(0.15, abs=1e-7)  # second face too
    # a hole on the second flange keeps its distance to the design's fold line
    hole = p.drill[1]
    on_flange = t2 + (hole[0] - (xf + ba / 2)) * d2
    assert np.linalg.norm(on_flange - x_meet) == pytest.approx(0.28 - 0.15, abs=1e-7)


def test_two_folds_move_their_sides():
    # two parallel folds: every face loses delta/2 at each of its folds: the outer faces
    # (edge to fold centre) become 100 - d/2 mm, the middle one 100 - d mm, the pattern 300 - 2d
    p = plan_piece("W2", "galvanized_steel", 0.001, RECT,
                   [(((0.1, 0.0), (0.1, 0.12)), "valley", math.radians(90)),
                    (((0.2, 0.0), (0.2, 0.12)), "mountain", math.radians(90))], tooling=DEFAULT_TOOLING)
    d = -p.folds[0].flat_correction_m
    xs = sorted({round(x, 9) for x, _ in p.cut})
    assert xs == pytest.approx([d, 0.3 - d], abs=1e-8)
    lines = sorted(f.line[0][0] for f in p.folds)
    assert lines == pytest.approx([0.1 + d / 2, 0.2 - d / 2], abs=1e-9)
    assert lines[0] - xs[0] == pytest.approx(0.1 - d / 2) and lines[1] - lines[0] == pytest.approx(0.1 - d)
    # a shallow corrugation fold (6 deg on the die the robot chooses) changes the pattern by microns
    q = plan_piece("W3", "aluminium", 0.0005, RECT, [(((0.15, 0.0), (0.15, 0.12)), "valley", math.radians(6))])
    assert 0 < -q.folds[0].flat_correction_m < 1e-5


@pytest.mark.parametrize("delta", [3.3e-8, 2e-7, 1e-6, 1e-4])
def test_tiny_correction_keeps_a_corner_on_the_fold_line(delta):
    """Canopy piece C183 (demo selection): a flap fold of 2.3 deg ends at an outline corner with
    the outline going on to both sides; its correction of ~3e-8 m used to drop that corner (the
    two points the strip leaves there, 2h apart, each looked like a point on a straight edge), and
    a drill hole 7.7 mm from the true edge was then "closer than 6.1 mm" to the cut."""
    import dataclasses

    from shapely.geometry import Point, Polygon

    from twin.fab.folds import plan_fold
    from twin.fab.flat import flat_pattern
    from twin.stock.materials import get_material

    cut = [(0.37435, 0.07545), (0.35376, 0.08056), (0.20188, 0.10659), (0.01431, 0.13249), (0.00983, 0.11176),
           (0.03892, 0.06665), (0.05965, 0.06217), (0.22021, 0.05567), (0.38017, 0.03674), (0.38527, 0.05733)]
    line = ((0.05965, 0.06217), (0.01431, 0.13249))
    f = dataclasses.replace(plan_fold(get_material("aluminium"), 0.0005, math.radians(2.3), line,
                                      "mountain"), flat_correction_m=-delta)
    hole = (0.02962238, 0.12258417)
    c2, _, (h2,) = flat_pattern(cut, [f], [hole])
    a0, a1 = Polygon(cut).area, Polygon(c2).area
    assert Polygon(c2).is_valid and len(c2) == len(cut)
    if delta < 1e-7:  # below a tenth of a micrometre the correction is not applied
        assert a0 == a1
    else:  # about a strip of width delta along the fold (84 mm): the corner did not go
        assert 0.5 * delta * math.dist(*line) < a0 - a1 < 2 * delta * math.dist(*line)
    assert any(math.dist(q, (0.01431, 0.13249)) < 2 * delta + 1e-9 for q in c2)  # the corner is still there
    d0 = Polygon(cut).exterior.distance(Point(hole))
    assert Polygon(c2).exterior.distance(Point(h2)) == pytest.approx(d0, abs=delta + 1e-9)
