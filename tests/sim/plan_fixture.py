"""A hand-made fabrication plan for the rehearsal tests (built with the fab stage's fold planner)."""

from __future__ import annotations

import math

from twin.fab.folds import plan_fold
from twin.fab.tooling import DEFAULT_TOOLING
from twin.records.fab import FabPlan, PiecePlan
from twin.stock.materials import get_material


def make_plan() -> FabPlan:
    pieces = []
    specs = [("T01", "aluminium", 0.001, 0.30, 0.16, 0.08), ("T02", "galvanized_steel", 0.0005, 0.26, 0.14, 0.07)]
    for pid, metal, t, L, W, fold_y in specs:
        mat = get_material(metal)
        line = ((0.0, fold_y), (L, fold_y))
        fold = plan_fold(mat, t, math.radians(60), line, "valley", piece=pid, fold=0)
        cut = ((0.0, 0.0), (L, 0.0), (L, W), (0.0, W))
        marks = ((0.01, 0.01), (L - 0.01, 0.01), (L - 0.01, W - 0.01), (0.01, W - 0.01))
        pieces.append(PiecePlan(piece_id=pid, metal=metal, thickness=t, cut=cut, mark=marks,
                                grip=(L / 2, fold_y / 2, 0.0), folds=(fold,), marker_id=len(pieces) + 1))
    return FabPlan(pieces=tuple(pieces), tooling=DEFAULT_TOOLING, robot="KR 6 R900 sixx")


#: A canopy piece of fab's 21-piece synthetic plan (S00-000, 0.5 mm galvanized, cut outline
#: and folds as fab planned them, rounded to 0.01 mm): a concave outline, two 5 deg corrugation
#: folds (U40, U60) and two 48 deg flaps 30-34 mm wide on U40 that meet at a relief notch.
CANOPY_CUT = ((0.1748, -0.00121), (0.21694, 0.00028), (0.21707, 0.00015), (0.21721, 2e-05), (0.22554, 0.00014),
              (0.22585, -0.00012), (0.25914, 0.00034), (0.36955, 0.11386), (0.36896, 0.15629), (0.2563, 0.26242),
              (0.13897, 0.3634), (0.00349, 0.1987), (0.00351, 0.19868), (0.0, 0.19443), (0.00014, 0.19431),
              (0.00333, 0.15226), (0.06826, 0.09645), (0.11008, 0.09962), (0.11058, 0.09914), (0.11206, 0.05725))
CANOPY_FOLDS = ((((0.21707, 0.00015), (0.36896, 0.15629)), "mountain", 0.08816, "U40"),
                (((0.11033, 0.09938), (0.2563, 0.26242)), "mountain", 0.09127, "U60"),
                (((0.11033, 0.09938), (0.21707, 0.00015)), "valley", 0.84479, "U40"),
                (((1e-05, 0.19442), (0.11033, 0.09938)), "valley", 0.84482, "U40"))


def make_multidie_plan(table=None) -> FabPlan:
    """Three pieces on three dies of the set: the canopy piece above (a 30 mm flap on U40, a
    corrugation fold on U60), a 1 mm aluminium sheet with a 30 mm flap on U40 and a fold on
    U20, and a 1.5 mm stainless sheet whose fold on U40 fab plans manual (force); each fold's
    stroke compensated with ``table`` (default: the shipped table)."""
    from twin.fab.robot import kr6_r900_sixx
    from twin.fab.tooling import DIE_SET, die_named

    robot = kr6_r900_sixx()
    pieces = []
    g = get_material("galvanized_steel")
    folds = tuple(plan_fold(g, 0.0005, ang, line, d, tooling=die_named(die), table=table, piece="M01", fold=k)
                  for k, (line, d, ang, die) in enumerate(CANOPY_FOLDS))
    pieces.append(PiecePlan(piece_id="M01", metal="galvanized_steel", thickness=0.0005, cut=CANOPY_CUT,
                            mark=CANOPY_CUT[::4], grip=(0.194, 0.156, 0.0), folds=folds, marker_id=11))
    a = get_material("aluminium")
    L, W = 0.24, 0.20
    lines = ((((0.0, 0.03), (L, 0.03)), "valley", math.radians(45), "U40"),
             (((0.0, 0.12), (L, 0.12)), "mountain", math.radians(20), "U20"))
    folds = tuple(plan_fold(a, 0.001, ang, line, d, tooling=die_named(die), table=table, piece="M02", fold=k)
                  for k, (line, d, ang, die) in enumerate(lines))
    cut = ((0.0, 0.0), (L, 0.0), (L, W), (0.0, W))
    pieces.append(PiecePlan(piece_id="M02", metal="aluminium", thickness=0.001, cut=cut, mark=cut,
                            grip=(L / 2, 0.075, 0.0), folds=folds, marker_id=12))
    s = get_material("stainless_steel")  # 1.5 mm stainless on U40: ~7 kN, far beyond the robot
    fold = plan_fold(s, 0.0015, math.radians(30), ((0.0, 0.07), (0.2, 0.07)), "valley", tooling=die_named("U40"),
                     table=table, piece="M03", fold=0)
    cut = ((0.0, 0.0), (0.2, 0.0), (0.2, 0.15), (0.0, 0.15))
    pieces.append(PiecePlan(piece_id="M03", metal="stainless_steel", thickness=0.0015, cut=cut, mark=cut,
                            grip=(0.1, 0.11, 0.0), folds=(fold,), marker_id=13))
    return FabPlan(pieces=tuple(pieces), tooling=DEFAULT_TOOLING, dies=DIE_SET, robot=robot.name,
                   robot_push_capacity_N=robot.push_capacity_N)
