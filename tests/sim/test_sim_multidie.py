"""Rehearsal of a plan on several dies of the set (U20/U40/U60), with short flaps on a wide die.

The regression: on fab's multi-die canopy plan a 30 mm flap on U40 lost its shoulder: the
concave face's collision triangles included 6 mm × 218 mm slivers, and MuJoCo's capsule-vs-
sliver contact pushed the piece 10 mm across the die (folds 7–50 deg off).  The canopy piece of
the fixture is that plan's piece; every fold must land within the rehearsal's ±1 deg after
spring-back and load within 0.5 deg of the air-bending stroke formula on its own die.
"""

from __future__ import annotations

import math

import pytest

from plan_fixture import CANOPY_CUT, make_multidie_plan

pytestmark = pytest.mark.mujoco


@pytest.fixture(scope="module")
def calibrated_table():
    from twin.fab.springback import SpringbackTable
    from twin.fab.tooling import die_named
    from twin.sim.bendtest import calibrate

    u40 = die_named("U40")
    entries = calibrate(["galvanized_steel", "aluminium"], [0.0005, 0.001], tooling=u40) \
        + calibrate(["stainless_steel"], [0.0015], tooling=u40)
    return SpringbackTable.from_data({"tooling": {"die_v": u40.die_v, "die_shoulder_radius": u40.die_shoulder_radius,
                                                  "punch_radius": u40.punch_radius, "die_depth": u40.die_depth},
                                      "entries": [e.to_dict() for e in entries]})


def test_multidie_plan_rehearses_within_tolerance(calibrated_table):
    from twin.fab.bending import angle_for_stroke
    from twin.sim.rehearse import ANGLE_TOL_DEG, SEAT_TOL_DEG, rehearse_plan
    from twin.stock.materials import get_material

    plan = make_multidie_plan(calibrated_table)
    dies = {f.die.name for p in plan.pieces for f in p.folds}
    assert len(dies) >= 3
    # a short flap on a wide die: the canopy piece's first fold, 30 mm from the edge on U40
    assert plan.pieces[0].folds[0].die.name == "U40"
    reh = rehearse_plan(plan, media=False)
    assert reh.extra["folds_as_strip"] == 0
    for pp, pr in zip(plan.pieces, reh.pieces):
        assert pr.verdict == "ok", (pr.piece_id, pr.reasons)
        assert len(pr.folds) == len(pp.folds)
        mat = get_material(pp.metal)
        for fs, fr in zip(pp.folds, pr.folds):
            assert abs(fr.error_deg) <= ANGLE_TOL_DEG, (pr.piece_id, fr)
            expect = angle_for_stroke(fr.stroke_m, mat, pp.thickness, fs.die)
            assert abs(math.degrees(fr.loaded_angle_rad - expect)) <= SEAT_TOL_DEG, (pr.piece_id, fs.die.name)
        # the folds fab planned manual, and only those, are named as the operator's, with a reason
        assert [m.split(":")[0] for m in pr.manual] == [f"fold {k}" for k, fs in enumerate(pp.folds)
                                                         if not fs.robot_ok]
    assert reh.pieces[2].manual and "manual on U40" in reh.pieces[2].manual[0]
    # the robot's force is the hardest press's, never more than the whole fold's
    assert all(fr.punch_force_N > 0 for pr in reh.pieces for fr in pr.folds)


def test_concave_face_collision_pieces_are_convex_and_cover_it():
    from shapely.geometry import Polygon
    from shapely.ops import unary_union

    from twin.sim.sheet import _HULL_TOL, _convex_parts, _fatness

    P = Polygon(CANOPY_CUT)
    parts = _convex_parts(P)
    assert 1 < len(parts) < len(CANOPY_CUT) - 2  # merged: fewer than the triangulation's n - 2
    for q in parts:
        assert q.convex_hull.area - q.area < 1e-12
    U = unary_union(parts)
    assert P.difference(U).area < 1e-9  # covers the face
    # and stands out of it by no more than the merge tolerance along the outline
    assert U.difference(P).area <= _HULL_TOL * P.length
    # no slivers left on this outline (its triangulation has triangles of fatness 0.003)
    assert min(_fatness(q) for q in parts) > 0.3


def test_fold_lines_meeting_at_a_shallow_notch_still_form_a_tree():
    """fab's later flat pattern of the same canopy piece: three fold lines meet 0.3 mm from the
    notch's corner, and their 1 mm extensions cut two slivers (0.002 and 0.055 mm²) off it;
    those are no panels, and the piece still splits into its 5 faces, one hinge per fold."""
    from twin.sim.hinge import hinge_params
    from twin.sim.sheet import FoldHinge, piece_spec, split_faces
    from twin.stock.materials import get_material

    cut = ((0.17469, -0.00122), (0.21684, 0.00025), (0.21709, 0.00024), (0.2255, 0.00012), (0.25904, 0.00032),
           (0.36961, 0.11405), (0.36901, 0.15647), (0.25633, 0.26239), (0.1391, 0.36329), (0.00356, 0.1987),
           (4e-05, 0.19439), (0.00335, 0.15222), (0.06825, 0.09644), (0.11007, 0.09959), (0.11203, 0.05723))
    lines = (((0.21697, 0.00012), (0.36901, 0.15647)), ((0.11032, 0.09936), (0.25633, 0.26239)),
             ((0.11032, 0.09936), (0.21697, 0.00012)), ((4e-05, 0.19439), (0.11032, 0.09936)))
    faces = split_faces(cut, lines, "S00-000")
    assert len(faces) == 5
    from shapely.geometry import Polygon

    assert abs(sum(Polygon(f).area for f in faces) - Polygon(cut).area) < 1e-7  # nothing of size lost
    g = get_material("galvanized_steel")
    hinge = hinge_params(g, 0.0005, 0.15, 0.5)
    _, pm = piece_spec("S00-000", cut, g, 0.0005, [FoldHinge(ln, "valley", hinge) for ln in lines])
    assert all(j is not None for j in pm.fold_joints)
