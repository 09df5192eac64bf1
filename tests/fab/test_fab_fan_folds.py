"""A branch transition's fan of folds on one piece (twin.fab.relief, plan_piece, flat_pattern):
0.4 x 1.0 m, 1 mm steel, a transverse fold at y = 0.6 (mountain 10 deg) and from its left end
P = (0, 0.6) diagonals to (0.4, 1.0) (valley 15 deg) and (0.2, 1.0) (mountain 20 deg); its
mirror image and its reverse (the apex at the far end).  The plan is built through build_plan
from a form-found piece; the bent geometry is rebuilt from the corrected pattern with each
fold's real bend (flanges, an arc of mid-surface radius Ri + t/2 whose neutral fibre is BA long)
and compared with the design's sharp faces in 3D."""

import math

import numpy as np
import pytest
from shapely.geometry import LineString, Point, Polygon
from shapely.ops import polygonize, unary_union

from twin.errors import FabricationError
from twin.fab.bending import bend_allowance
from twin.fab.dxf import piece_dxf_document
from twin.fab.piece import CUT_TOLERANCE, plan_piece
from twin.fab.plan import PieceSource, build_plan
from twin.fab.relief import JAW_WIDTH, apex_clearance, fan_apexes, notch_radius, relief_diameter
from twin.records.formfind import FormFound, FormFoundPiece

W, L, T = 0.4, 1.0, 0.001
P, UR, E1 = (0.0, 0.6), (W, L), (0.2, L)
# faces of the sharp pattern, CCW: A below the transverse fold, B = S0, C the triangle, D the last
FACES = {"A": [(0.0, 0.0), (W, 0.0), (W, 0.6), P], "B": [P, (W, 0.6), UR], "C": [P, UR, E1], "D": [P, E1, (0.0, L)]}
# (line, kind, angle, from face, to face): the tree A -> B -> C -> D
FOLDS = [((P, (W, 0.6)), "mountain", 10.0, "A", "B"), ((P, UR), "valley", 15.0, "B", "C"),
         ((P, E1), "mountain", 20.0, "C", "D")]
HOLES = {"A": (0.2, 0.3), "B": (0.33, 0.68), "C": (0.2, 0.9), "D": (0.05, 0.9)}  # one inside each face

TRANSFORMS = {"as_drawn": lambda x, y: (x, y), "mirrored": lambda x, y: (W - x, y),
              "reversed": lambda x, y: (W - x, L - y)}


def _ccw(poly):
    return poly if Polygon(poly).exterior.is_ccw else poly[::-1]


def _rigid_hinge(a, e, n, theta, sigma, ba=0.0, rm=0.0):
    """The map (R, c), ``x3 = R [x, y, 0] + c``, from the flat plane to the plane of the face
    across a fold at line ``a + tau e`` (unit ``n`` into that face), bent by ``theta`` toward
    ``sigma z``: sharp (``ba = rm = 0``), or with a real bend whose neutral fibre is ``ba`` long
    and whose mid-surface radius is ``rm``: the flange is flat to ``s = -ba/2``, an arc, then the
    face from ``s = ba/2`` on (test_fab_flat's profile)."""
    a3, e3, n3, z = np.r_[a, 0.0], np.r_[e, 0.0], np.r_[n, 0.0], np.array([0.0, 0.0, 1.0])
    d = math.cos(theta) * n3 + sigma * math.sin(theta) * z  # the face's direction across the fold
    R = np.column_stack([e3, d, np.cross(e3, d)]) @ np.linalg.inv(np.column_stack([e3, n3, np.cross(e3, n3)]))
    # a point at s = ba/2 on the face lands at the arc's end; further points along d
    end = a3 + (-ba / 2 + rm * math.sin(theta)) * n3 + sigma * rm * (1 - math.cos(theta)) * z
    c = end - R @ (a3 + ba / 2 * n3)
    return R, c


def _compose(m1, m2):
    return m1[0] @ m2[0], m1[0] @ m2[1] + m1[1]


def _apply(m, q):
    return m[0] @ np.r_[q, 0.0] + m[1]


def _design(tf):
    """The form-found piece of the transform ``tf``: faces flat and folded sharp (mid-surface)."""
    faces2 = {k: _ccw([tf(*q) for q in f]) for k, f in FACES.items()}
    maps = {"A": (np.eye(3), np.zeros(3))}
    for line, kind, ang, f1, f2 in FOLDS:
        a, b = (np.array(tf(*q)) for q in line)
        e = (b - a) / np.linalg.norm(b - a)
        n = np.array([-e[1], e[0]])
        if (np.array(tf(*HOLES[f2])) - a) @ n < 0:
            n = -n
        maps[f2] = _compose(maps[f1], _rigid_hinge(a, e, n, math.radians(ang), 1.0 if kind == "valley" else -1.0))
    faces3 = {k: [tuple(_apply(maps[k], q)) for q in f] for k, f in faces2.items()}
    cut = _ccw([tf(*q) for q in [(0.0, 0.0), (W, 0.0), (W, L), E1, (0.0, L), P]])
    lines = tuple(tuple(tf(*q) for q in line) for line, *_ in FOLDS)
    order = ("A", "B", "C", "D")
    ffp = FormFoundPiece("F1", tuple(cut), lines, tuple(tuple(faces3[k]) for k in order), key="F1",
                         fold_kinds=tuple(k for _, k, *_ in FOLDS),
                         fold_angles=tuple(math.radians(a) for _, _, a, *_ in FOLDS),
                         faces_2d=tuple(tuple(faces2[k]) for k in order))
    return ffp, faces2, faces3, maps


def _plan(tf, **kw):
    ffp, *_ = _design(tf)
    plan, bolts = build_plan(FormFound(residuals={}, pieces=(ffp,)),
                             {"F1": PieceSource("galvanized_steel", T, outline=ffp.cut_outline)}, **kw)
    assert not bolts
    return plan.pieces[0]


def _by_angle(pp):
    return {round(math.degrees(f.target_angle_rad)): f for f in pp.folds}


@pytest.fixture(scope="module", params=sorted(TRANSFORMS))
def case(request):
    tf = TRANSFORMS[request.param]
    return tf, _plan(tf)


def test_the_design_is_what_it_claims(case):
    tf, _ = case
    ffp, faces2, faces3, _ = _design(tf)
    assert Polygon(ffp.cut_outline).is_valid and Polygon(ffp.cut_outline).exterior.is_ccw
    assert unary_union([Polygon(f) for f in faces2.values()]).area == pytest.approx(W * L)
    # one apex on the outline's side where the three body folds meet
    (apex, ks, flaps), = fan_apexes(ffp.cut_outline, ffp.fold_lines)
    assert math.dist(apex, tf(*P)) < 1e-12 and ks == (0, 1, 2) and flaps == ()
    # the 3D faces are congruent with the flat ones and meet along the fold lines
    for k in faces2:
        f2, f3 = np.array(faces2[k]), np.array(faces3[k])
        assert np.allclose(np.linalg.norm(f2 - np.roll(f2, 1, 0), axis=1),
                           np.linalg.norm(f3 - np.roll(f3, 1, 0), axis=1))
    assert min(q[2] for f in faces3.values() for q in f) < -0.01 or max(q[2] for f in faces3.values() for q in f) > 0.01


def test_fan_apexes_count_body_folds_and_list_the_flaps_folds_ending_there():
    cut = [(0.0, 0.0), (W, 0.0), (W, L), (0.0, L)]
    across, diag, flap, far = (P, (W, 0.6)), (P, UR), (P, (0.015, L)), ((0.1, 0.0), (0.1, 0.3))
    # two body folds make the fan; the flap's fold ending there is listed, the other flap's is not
    assert fan_apexes(cut, [across, flap, diag, far], flaps={1, 3}) == [(P, (0, 2), (1,))]
    # a flap's fold meeting one body fold at the outline is no fan (as two body folds it is)
    assert fan_apexes(cut, [across, flap], flaps=(1,)) == []
    assert fan_apexes(cut, [across, flap]) == [(P, (0, 1), ())]
    # ends off the outline are no apex
    assert fan_apexes(cut, [((0.1, 0.5), (W, 0.5)), ((0.1, 0.5), UR)]) == []


def test_pattern_is_a_simple_polygon_inside_the_outline_with_a_relief_at_the_apex(case):
    tf, pp = case
    cut = Polygon(pp.cut)
    outline = Polygon(pp.stock_outline)
    assert cut.is_valid and cut.exterior.is_ccw
    assert outline.buffer(CUT_TOLERANCE).contains(cut)
    # the correction moves parts by tens of micrometres only (the deltas of 10-20 deg folds)
    assert cut.difference(outline).area < 1e-4 * W * L
    assert outline.hausdorff_distance(cut) < 0.05
    (x, y, d), = pp.reliefs
    assert math.dist((x, y), tf(*P)) < 1e-4
    # the relief: its hole covers every pair of bend zones' overlap (loaded angle, the fold's die)
    fs = list(pp.folds)
    half = [bend_allowance(f.compensated_angle_rad, f.inside_radius_m, T, f.k_factor) / 2 for f in fs]
    assert d == relief_diameter((x, y), [f.line for f in fs], half, T, CUT_TOLERANCE)
    zones = [LineString(f.line).buffer(b, cap_style="flat").intersection(cut) for f, b in zip(fs, half)]
    for i in range(3):
        for j in range(i + 1, 3):
            assert zones[i].intersection(zones[j]).area < 1e-9
    assert 2 * T <= d < 0.05  # a 29 mm hole on U80 (Ri 12.8 mm)
    # the outline goes round it: nothing of the cut within its radius (less the corrections)
    assert cut.distance(Point(x, y)) > d / 2 - 1e-4
    # the drilled relief is centre-punched; the notch's corners are not
    assert any(math.dist(m, (x, y)) < 1e-12 for m in pp.mark)
    assert not [m for m in pp.mark if 1e-9 < math.dist(m, (x, y)) < d / 2 + 1e-3]


def test_every_fold_planned_on_a_die_and_the_lines_apart(case):
    _, pp = case
    cut = Polygon(pp.cut)
    assert len(pp.folds) == 3
    for f in pp.folds:
        assert f.die is not None and f.die.name and f.stroke_m > 0 and f.strokes
        assert f.inside_radius_m == pytest.approx(0.16 * f.die.die_v)
        # from the notch to the far edge; at a corner (a line ending there) the strip removal moves the
        # corner point h = delta / 2 along the line: the end stays that far out (tens of um)
        h = max(-g.flat_correction_m for g in pp.folds) / 2
        assert cut.buffer(h).contains(LineString(f.line))
        assert max(cut.exterior.distance(Point(q)) for q in f.line) < h
        assert min(math.dist(q, pp.reliefs[0][:2]) for q in f.line) == pytest.approx(notch_radius(pp.reliefs[0][2]),
                                                                                     abs=1e-3)
    lines = [LineString(f.line) for f in pp.folds]
    assert all(lines[i].distance(lines[j]) > 0.004 for i in range(3) for j in range(i + 1, 3))  # 2 r sin(18.4/2 deg)
    # valley first (the smaller largest angle), then the turn-over: the mountains, small angle first
    assert [round(math.degrees(f.target_angle_rad)) for f in pp.folds] == [15, 10, 20]


def test_bent_pattern_lands_on_the_design_faces(case):
    """Fold the corrected pattern with each fold's real bend, the tree A -> B -> C -> D: every
    face's hole lands on the design's, every corner of the corrected faces lies in its design
    face's plane and inside it (a bend zone's flat ends lie delta/2 inside the sharp line)."""
    tf, _ = case
    ffp, faces2, faces3, dmaps = _design(tf)
    holes = {k: tf(*h) for k, h in HOLES.items()}
    folds = list(zip(ffp.fold_lines, ffp.fold_kinds, ffp.fold_angles))  # as build_plan passes them (top face up)
    pp = plan_piece("F1", "galvanized_steel", T, ffp.cut_outline, folds, drill=[holes[k] for k in "ABCD"],
                    stock_outline=ffp.cut_outline)
    moved = dict(zip("ABCD", pp.drill))
    by = _by_angle(pp)
    maps = {"A": (np.eye(3), np.r_[np.array(holes["A"]) - np.array(moved["A"]), 0.0])}
    for line, kind, ang, f1, f2 in FOLDS:
        f = by[round(ang)]
        a, b = (np.array(q) for q in f.line)
        e = (b - a) / np.linalg.norm(b - a)
        n = np.array([-e[1], e[0]])
        if (np.array(moved[f2]) - a) @ n < 0:
            n = -n
        th = f.target_angle_rad
        ba = bend_allowance(th, f.inside_radius_m, T, f.k_factor)
        bend = _rigid_hinge(a, e, n, th, 1.0 if f.direction == "valley" else -1.0, ba, f.inside_radius_m + T / 2)
        maps[f2] = _compose(maps[f1], bend)
        assert -f.flat_correction_m > 0  # each fold shortens the pattern (5-50 um here)
    for k in "ABCD":
        assert np.allclose(_apply(maps[k], moved[k]), _apply(dmaps[k], holes[k]), atol=1e-9, rtol=0)
    # the corrected faces: the cut split by the corrected fold lines
    cut = Polygon(pp.cut)
    def grown(line):  # 1 mm longer at both ends, clipped to the cut: the ends that sit h out or in still split
        a, b = np.array(line[0]), np.array(line[1])
        e = (b - a) / np.linalg.norm(b - a)
        return LineString([a - 1e-3 * e, b + 1e-3 * e]).intersection(cut.buffer(1e-9))

    regions = [r for r in polygonize(unary_union([cut.exterior] + [grown(f.line) for f in pp.folds]))
               if r.area > 1e-6]
    assert len(regions) == 4
    counts = {}
    for k in "ABCD":
        reg, = [r for r in regions if r.contains(Point(moved[k]))]
        R3 = np.array(faces3[k])
        nrm = np.cross(R3[1] - R3[0], R3[2] - R3[0])
        nrm /= np.linalg.norm(nrm)
        design2 = Polygon(faces2[k]).buffer(1e-7)
        inv = dmaps[k]
        checked = 0
        for q in reg.exterior.coords:
            if any(LineString(f.line).distance(Point(q)) < bend_allowance(f.target_angle_rad, f.inside_radius_m, T,
                                                                           f.k_factor) / 2 + 1e-9 for f in pp.folds):
                continue  # in a bend zone: on the arc, not on the flange
            checked += 1
            x3 = _apply(maps[k], q)
            assert abs((x3 - R3[0]) @ nrm) < 1e-9
            # back to the design's flat frame of that face: inside the design face
            flat = np.linalg.solve(inv[0], x3 - inv[1])
            assert abs(flat[2]) < 1e-9 and design2.contains(Point(flat[0], flat[1]))
        counts[k] = checked
    assert counts["A"] >= 4 and counts["B"] >= 3 and counts["D"] >= 3, counts  # C: its hole only


def test_panels_bent_before_would_hang_onto_the_die_near_the_apex(case):
    """The mountain folds come after the turn-over, beside the valley fold bent before: its far
    side hangs below the shoulders near the apex and rests on U80's shoulder crest, V/2 = 40 mm
    off the axis, to V/2 cot(alpha) from the apex (40 mm along the transverse fold at 45 deg,
    120 mm along the diagonal 18.4 deg off; on the jaws, 8 mm lower, over less); the valley
    fold is made flat."""
    _, pp = case
    by = _by_angle(pp)
    assert "fan apex" not in by[15].manual_reason
    for ang, along in ((10, 40.0 / math.tan(math.radians(45.0))), (20, 40.0 / math.tan(math.radians(63.435 - 45.0)))):
        f = by[ang]
        assert not f.robot_ok and "fan apex" in f.manual_reason and "15 deg valley fold" in f.manual_reason
        mm = float(f.manual_reason.split("over the fold's first ")[1].split(" mm")[0])
        assert mm == pytest.approx(along, rel=0.03)
        hit = apex_clearance(pp.cut, pp.reliefs[0][:2], list(pp.folds), list(pp.folds).index(f),
                             [list(pp.folds).index(by[15])], f.die)
        assert hit is not None and hit[1] > 0.01
        # the sag is the deepest where the panel meets the die's top: the jaw's outer edge at most
        assert hit[1] <= (f.die.die_v / 2 + JAW_WIDTH) * math.sin(by[15].target_angle_rad) + 1e-9


def test_same_direction_fan_hangs_nothing_onto_the_die():
    # every fold a valley: the panels bent before rise toward the punch, none is flagged
    ffp, *_ = _design(TRANSFORMS["as_drawn"])
    folds = [(line, "valley", a) for line, a in zip(ffp.fold_lines, ffp.fold_angles)]
    pp = plan_piece("F2", "galvanized_steel", T, ffp.cut_outline, folds)
    assert len(pp.reliefs) == 1 and all("fan apex" not in f.manual_reason for f in pp.folds)


def test_dxf_draws_the_relief_and_the_fold_lines(case):
    _, pp = case
    doc = piece_dxf_document(pp)
    msp = doc.modelspace()
    circles = [c for c in msp.query("CIRCLE") if c.dxf.layer == "DRILL"]
    (x, y, d), = pp.reliefs
    assert any(abs(c.dxf.radius - d / 2 * 1e3) < 1e-6
               and math.dist((c.dxf.center.x, c.dxf.center.y), (x * 1e3, y * 1e3)) < 1e-6
               for c in circles)
    folds = [ln for ln in msp.query("LINE") if ln.dxf.layer.startswith("FOLD_")]
    assert sorted(ln.dxf.layer for ln in folds) == ["FOLD_MOUNTAIN", "FOLD_MOUNTAIN", "FOLD_VALLEY"]


def test_relief_too_large_for_the_faces_is_refused():
    # a 2 mm wide sliver between two fan folds: the relief cuts the piece apart or swallows a fold
    cut = [(0.0, 0.0), (0.4, 0.0), (0.4, 1.0), (0.0, 1.0)]
    folds = [(((0.0, 0.6), (0.4, 1.0)), "valley", math.radians(30)), (((0.0, 0.6), (0.4, 0.998)), "mountain",
                                                                     math.radians(30))]
    with pytest.raises(FabricationError, match="piece F3: .*relief hole"):
        plan_piece("F3", "galvanized_steel", T, cut, folds)


def _robot_fan(mirror: bool = False):
    """A fan the robot folds: 0.3 x 0.6 m, 0.5 mm aluminium (U20), all valley (nothing bent before
    hangs onto the die), transverse fold at y = 0.35 (10 deg), diagonals to (0.3, 0.6) (15 deg) and
    (0.15, 0.6) (20 deg); ``mirror``: the apex on the right side."""
    w, l, y1 = 0.3, 0.6, 0.35

    def tf(x, y):
        return (w - x, y) if mirror else (x, y)

    cut = _ccw([tf(*q) for q in ((0.0, 0.0), (w, 0.0), (w, l), (0.0, l))])
    folds = [((tf(0.0, y1), tf(w, y1)), "valley", math.radians(10)), ((tf(0.0, y1), tf(w, l)), "valley",
                                                                     math.radians(15)),
             ((tf(0.0, y1), tf(w / 2, l)), "valley", math.radians(20))]
    return plan_piece("R1", "aluminium", 0.0005, cut, folds)


@pytest.mark.parametrize("mirror", [False, True])
def test_robot_lays_each_fan_fold_on_the_die_axis(mirror):
    """The motion plan turns the piece so that each fold line, diagonal or not, lies on the die's
    x axis: the cup, at the plan's grip point, sits where the fold's frame puts it (either way
    round, shifted along the die at most by the room the die leaves), the presses on the axis."""
    from twin.fab.motion import DEFAULT_CELL, motion_plan_for_piece, reach_violations
    from twin.stock.materials import get_material

    pp = _robot_fan(mirror)
    assert len(pp.reliefs) == 1 and all(f.robot_ok for f in pp.folds)
    mp = motion_plan_for_piece(pp, get_material("aluminium").density)
    assert mp.handling == "robot" and not reach_violations(mp)
    g = np.array(pp.grip[:2])
    placed = [m for m in mp.moves if m.comment.startswith("over the die, fold ")]
    assert len(placed) == 3
    for m in placed:
        f = pp.folds[int(m.comment.split("fold ")[1].split(" ")[0]) - 1]
        a, b = np.array(f.line[0]), np.array(f.line[1])
        phi = math.atan2(*(b - a)[::-1])
        room = 0.5 * (DEFAULT_CELL.die_length - np.linalg.norm(b - a))
        ok = False
        for ph in (phi, phi + math.pi):
            c, s = math.cos(ph), math.sin(ph)
            d = g - (a + b) / 2
            x, y = c * d[0] + s * d[1], -s * d[0] + c * d[1]
            ok |= abs(m.position[1] - y) < 1e-6 and abs(m.position[0] - x) <= room + 1e-6
        assert ok, (m.comment, m.position)
    presses = [m for m in mp.moves if m.comment.startswith("punch over fold")]
    assert len(presses) == sum(len(f.strokes) for f in pp.folds) and all(abs(m.position[1]) < 1e-12 for m in presses)


@pytest.mark.slow
@pytest.mark.mujoco
def test_robot_fan_program_runs_in_the_twin(tmp_path):
    """The fan's KRL program on the twin's KR 6 R900 sixx (8 s): every target reached, home at the end."""
    krl = pytest.importorskip("twin.comms.krl")
    from twin.comms.backend import make_backend
    from twin.comms.krl.interp import IOBus
    from twin.fab.krl import write_krl
    from twin.fab.motion import IO, motion_plan_for_piece
    from twin.stock.materials import get_material

    mp = motion_plan_for_piece(_robot_fan(), get_material("aluminium").density)
    src, _ = write_krl(mp, tmp_path)
    prog, decls = krl.load_program(src)
    res = krl.run_program(prog, decls, make_backend("mujoco"), io=IOBus(inputs={IO["vacuum_ok_in"]: True,
                                                                                IO["operator_ok_in"]: True}))
    s = res.summary()
    assert s["motions"] == len(mp.moves) and not s["truncated"] and s["final_deviation_mm"] < 0.1


# The design engine's fan (arch stock without lanes, the corrugation 1 -> 2 at a = 0.5, piece W5 as
# form-found; a piece turned bottom up, so the kinds are the top face's): the apex at a corner of
# the left flap, the 48.5 deg diagonal ending at the V between the end edge's two joint flaps,
# whose 45 deg chamfer lies 8 deg off the diagonal's continuation
W5_CUT = ((0.27332, 0.02328), (0.27938, 0.1942), (0.26492, 0.20972), (0.27976, 0.22488), (0.27801, 0.38989),
          (0.26286, 0.40473), (0.01515, 0.42986), (0.00016, 0.41485), (0.00033, 0.03466), (0.01533, 0.01967),
          (0.2578, 0.00882))
W5_FOLDS = ((((0.26286, 0.40473), (0.01533, 0.01967)), "mountain", 1.05377),
            (((0.26492, 0.20972), (0.01533, 0.01967)), "valley", 0.84688))


def test_design_engines_fan_with_a_diagonal_into_the_flaps_v():
    """The diagonal's end at the V: the chamfer within 45 deg of its continuation read as sheet going
    on beside it, and the square stop of its strip crossed the outline (refused, before and without
    the relief); the continuation runs into the notch, so the strip is trimmed by the outline.  The
    relief at the corner apex is large: two steep folds 20 deg apart on U80's 12.8 mm radius."""
    pp = plan_piece("W5", "galvanized_steel", T, W5_CUT, W5_FOLDS)
    cut = Polygon(pp.cut)
    assert cut.is_valid and Polygon(W5_CUT).buffer(CUT_TOLERANCE).contains(cut)
    (x, y, d), = pp.reliefs
    assert math.dist((x, y), (0.01533, 0.01967)) < 1e-3 and 0.07 < d < 0.09
    end = next(f for f in pp.folds if math.dist(f.line[0], (0.26492, 0.20972)) < 1e-3)
    # the end stays in the V (within the other fold's shift, 0.4-0.7 mm here)
    assert cut.exterior.distance(Point(end.line[0])) < max(-f.flat_correction_m for f in pp.folds) / 2
    assert all(f.die.name == "U80" for f in pp.folds)
    # the flap's M3 bolt hole (as the joint placed it) that U80's relief takes: on U80 alone refused,
    # naming the relief; with the die set the fan's manual folds go on U20 (Ri 3.2 mm), a 22.5 mm relief
    from twin.fab.tooling import die_named

    hole = dict(drill=[(0.0239, 0.0424)], drill_diameters=[0.0034])
    with pytest.raises(FabricationError, match="relief hole at the fan apex"):
        plan_piece("W5", "galvanized_steel", T, W5_CUT, W5_FOLDS, tooling=die_named("U80"), **hole)
    pq = plan_piece("W5", "galvanized_steel", T, W5_CUT, W5_FOLDS, **hole)
    assert all(f.die.name == "U20" and not f.robot_ok for f in pq.folds) and pq.reliefs[0][2] == pytest.approx(0.0225)
    assert any("narrowest die" in n and "relief hole at the fan apex" in n for n in pq.notes)
    assert Polygon(pq.cut).exterior.distance(Point(pq.drill[0])) > 1.5 * 0.0034 + CUT_TOLERANCE


def test_mixed_fan_is_ordered_to_leave_the_robot_most_folds():
    """The thin fan with the brief's directions (transverse and outer diagonal mountain, the middle
    one valley): valley first (the rule: its largest angle is smaller) hangs the valley fold's far
    side onto the die beside both mountain folds (35 and 89 mm from the apex on U20); mountains
    first leaves only the valley fold beside sagging panels (95 mm): two robot folds instead of one."""
    w, l, y1 = 0.3, 0.6, 0.35
    cut = ((0.0, 0.0), (w, 0.0), (w, l), (0.0, l))
    folds = [(((0.0, y1), (w, y1)), "mountain", math.radians(10)), (((0.0, y1), (w, l)), "valley", math.radians(15)),
             (((0.0, y1), (w / 2, l)), "mountain", math.radians(20))]
    pp = plan_piece("R2", "aluminium", 0.0005, cut, folds)
    assert [(f.direction, round(math.degrees(f.target_angle_rad))) for f in pp.folds] == [
        ("mountain", 10), ("mountain", 20), ("valley", 15)]
    assert [f.robot_ok for f in pp.folds] == [True, True, False]
    assert "fan apex" in pp.folds[2].manual_reason and "mountain fold" in pp.folds[2].manual_reason
    # the rule's order, for comparison: one robot fold
    from twin.fab.piece import _clear_apexes, fold_order

    import dataclasses

    specs = sorted((dataclasses.replace(f, robot_ok=True, manual_reason="") for f in pp.folds),
                   key=lambda f: f.target_angle_rad)
    assert fold_order(specs)[0].direction == "valley"
    assert sum(f.robot_ok for f in _clear_apexes(pp.cut, specs, fold_order(specs), [(pp.reliefs[0][:2],
                                                                                      pp.reliefs[0][2])])) == 1


def test_plan_with_a_relief_round_trips_through_json(case):
    import json

    from twin.records.fab import PiecePlan

    _, pp = case
    assert PiecePlan.from_dict(json.loads(json.dumps(pp.to_dict()))) == pp and pp.reliefs


# Twist folds (GroupingParams.twist_fold): each of two faces side by side folded along a diagonal, corner to
# corner; the diagonals end at the two ends of the staggering fold between the faces (a Z), so that fold runs
# from one fan apex to another.  0.6 x 0.3 m, 0.5 mm aluminium; faces A1 A2 | B1 B2 across the diagonals.
Z_CUT = ((0.0, 0.0), (0.6, 0.0), (0.6, 0.3), (0.0, 0.3))
Z_FOLDS = ((((0.3, 0.0), (0.0, 0.3)), "mountain", 10.0, "A1", "A2"),
           (((0.3, 0.0), (0.3, 0.3)), "valley", 18.0, "A2", "B1"),
           (((0.3, 0.3), (0.6, 0.0)), "mountain", 15.0, "B1", "B2"))
Z_HOLES = {"A1": (0.09, 0.09), "A2": (0.2, 0.2), "B1": (0.4, 0.1), "B2": (0.51, 0.21)}


def test_staggering_fold_between_two_twist_folds_fans():
    """Each end of the staggering fold is an apex with a relief (refused before: the fold was cut
    back at one notch and then read as swallowed by the other); it starts on both notches.  The
    mountains first (the rule), so the valley fold's panels beside both apexes hang onto the die: manual,
    naming both.  Bent with each fold's real bend from the corrected pattern, every face's hole lands on
    the design's sharp-folded one (the bend allowances compose across both fans)."""
    folds = [(line, kind, math.radians(a)) for line, kind, a, *_ in Z_FOLDS]
    pp = plan_piece("Z1", "aluminium", 0.0005, Z_CUT, folds, drill=list(Z_HOLES.values()))
    assert [math.dist(r[:2], q) < 1e-4 for r, q in zip(pp.reliefs, ((0.3, 0.0), (0.3, 0.3)))] == [True, True]
    by = _by_angle(pp)
    for r in pp.reliefs:
        assert min(math.dist(q, r[:2]) for q in by[18].line) == pytest.approx(notch_radius(r[2]), abs=1e-3)
    assert [round(math.degrees(f.target_angle_rad)) for f in pp.folds] == [10, 15, 18]
    assert by[10].robot_ok and by[15].robot_ok and not by[18].robot_ok
    assert by[18].manual_reason.count("at the fan apex") == 2 and "(300, 0) mm" in by[18].manual_reason
    moved = dict(zip(Z_HOLES, pp.drill))
    sharp = {"A1": (np.eye(3), np.zeros(3))}
    bent = {"A1": (np.eye(3), np.r_[np.array(Z_HOLES["A1"]) - np.array(moved["A1"]), 0.0])}
    for (a, b), kind, ang, f1, f2 in Z_FOLDS:
        f = by[round(ang)]
        sigma = 1.0 if kind == "valley" else -1.0
        for maps, line, hole, real in ((sharp, (a, b), Z_HOLES[f2], False), (bent, f.line, moved[f2], True)):
            p, q = (np.array(x) for x in line)
            e = (q - p) / np.linalg.norm(q - p)
            n = np.array([-e[1], e[0]]) * (1 if (np.array(hole) - p) @ np.array([-e[1], e[0]]) > 0 else -1)
            extra = (bend_allowance(f.target_angle_rad, f.inside_radius_m, 0.0005, f.k_factor),
                     f.inside_radius_m + 0.00025) if real else ()
            maps[f2] = _compose(maps[f1], _rigid_hinge(p, e, n, f.target_angle_rad, sigma, *extra))
        assert -f.flat_correction_m > 1e-6
    for k in Z_HOLES:
        assert np.allclose(_apply(bent[k], moved[k]), _apply(sharp[k], Z_HOLES[k]), atol=1e-9, rtol=0), k
