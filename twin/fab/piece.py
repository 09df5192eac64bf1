"""Per-piece fabrication data from a cut outline and its folds: drill, mark, grip, fold plans.

Design-independent: the inputs are piece-frame geometry (m) — the cut outline, fold lines
with direction and target angle, and the joint edges that carry bolts — so this serves the
plan builder from a form-found solution and hand-made plans alike.

Bolted folded-overlap joints (one-sided lap; drill rules from EN 1993-1-3:2006 table 8.4 for
bolts in thin sheet: end distance e1 >= 1.0 d0, edge distance e2 >= 1.5 d0, pitch p1 >= 3 d0):
M5 bolts in ``d0 = 5.5 mm`` holes (:data:`HOLE_DIAMETER`, EN 20273 medium series); along a joint
edge the holes sit ``e2 = 2 d0 = 11 mm`` in from the edge, the first and last ``e1 = 3 d0`` from
the edge's ends (room for the manual cutting tolerance), evenly spaced at most
:data:`MAX_PITCH` = 60 mm apart; on alternate joints the row starts half a pitch in
(staggered), so bolts of neighbouring joints do not line up.

Marking: every cut-outline corner and every drill centre gets a centre-punch point (the
cutter joins the corners with a straight edge and shears along it; the driller drills on the
punch mark).  Manual shear cutting is accounted for with :data:`CUT_TOLERANCE` = 1 mm: every
drill centre keeps at least the standard's minimum edge distance 1.5 d0 plus that tolerance
from the cut outline (:data:`MIN_EDGE_DISTANCE`).

Fold order (:func:`fold_order`): the folds of one direction together, so the piece is turned
over at most once; the direction with the smaller largest angle first (on a piece with a fan of
both directions the other one when that leaves the robot more of them, see below); within it
the folds on one die together, small angles first.
A punch from above makes valley folds with the top face up and mountain folds with it down;
whatever was bent before hangs below the sheet after the turn-over, so what is bent before
should be shallow.

Fans (:mod:`twin.fab.relief`): where two or more body fold lines meet on the outline, a relief
hole is drilled at the apex (its centre punched; the cut goes round it, the notch's corners are
not marked) and the fold lines start on it; a fan fold beside which a panel bent earlier the
other way up would hang onto the die's top is manual, its ``manual_reason`` saying how far from
the apex the die must stop.

Grip: the suction cup (radius :data:`CUP_RADIUS` = 20 mm, DESIGN.md's 40 mm cup) goes on the
point nearest the centre of mass of the cut outline that keeps the cup inside the outline and
clear of holes and fold lines (cup radius + clearance); its yaw follows the first fold line.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, Sequence

from twin.errors import FabricationError
from twin.fab.flat import flat_pattern
from twin.fab.folds import plan_fold
from twin.fab.relief import apex_clearance, band, cut_reliefs, fan_apexes, notch_radius, relief_diameter
from twin.fab.springback import SpringbackTable
from twin.fab.strokes import rescale_strokes
from twin.fab.tooling import DIE_SET
from twin.records.fab import FoldSpec, PiecePlan, RobotSpec, Tooling
from twin.stock.materials import get_material

__all__ = [
    "HOLE_DIAMETER",
    "BOLT_SERIES",
    "min_edge_distance",
    "bolt_for_lap",
    "EDGE_DISTANCE",
    "END_DISTANCE",
    "MAX_PITCH",
    "CUT_TOLERANCE",
    "MIN_EDGE_DISTANCE",
    "CUP_RADIUS",
    "drill_row",
    "flange_lengths",
    "grip_pose",
    "fold_order",
    "plan_piece",
]

HOLE_DIAMETER = 0.0055
#: Bolts for the laps, largest first: (hole d0 m, bolt) — EN 20273 medium series clearance holes.
#: A joint gets the largest whose hole keeps 1.5 d0 + the cut tolerance to both lap edges
#: (:func:`bolt_for_lap`): a 15 mm lap takes M3 (needs 6.1 mm each side), 20 mm M5.
BOLT_SERIES = ((0.0055, "M5"), (0.0045, "M4"), (0.0034, "M3"))
EDGE_DISTANCE = 2.0 * HOLE_DIAMETER
END_DISTANCE = 3.0 * HOLE_DIAMETER
MAX_PITCH = 0.060
CUT_TOLERANCE = 0.001
MIN_EDGE_DISTANCE = 1.5 * HOLE_DIAMETER + CUT_TOLERANCE
CUP_RADIUS = 0.020
_GRIP_CLEARANCE = 0.005

Pt = tuple[float, float]


def min_edge_distance(d0: float) -> float:
    """Smallest distance (m) from a hole centre of diameter ``d0`` to a cut edge: 1.5 d0 + the cut tolerance."""
    return 1.5 * d0 + CUT_TOLERANCE


def bolt_for_lap(width: float) -> tuple[float, str] | None:
    """``(d0, bolt)`` of the largest bolt of :data:`BOLT_SERIES` whose hole, centred in a lap of
    ``width`` (m), keeps :func:`min_edge_distance` to both edges; ``None`` when none does."""
    for d0, name in BOLT_SERIES:
        if width / 2 >= min_edge_distance(d0) - 1e-9:
            return d0, name
    return None


def drill_row(a: Pt, b: Pt, inward: Pt | None = None, stagger: bool = False,
              d0: float = HOLE_DIAMETER) -> list[Pt]:
    """Hole centres along the joint edge ``a``-``b`` (m), ``e2`` inside toward ``inward``.

    ``inward`` is a vector pointing into the sheet (default: the left normal of a->b, which
    points inside for a counter-clockwise outline).  At least one hole.
    """
    ax, ay = a
    bx, by = b
    length = math.hypot(bx - ax, by - ay)
    if length <= 0:
        raise FabricationError("joint edge has zero length")
    ux, uy = (bx - ax) / length, (by - ay) / length
    nx, ny = (-uy, ux) if inward is None else inward
    nn = math.hypot(nx, ny) or 1.0
    nx, ny = nx / nn, ny / nn
    e1, e2 = 3.0 * d0, 2.0 * d0
    usable = length - 2 * e1
    if usable <= 0:
        ts = [length / 2]
    else:
        n = max(1, math.ceil(usable / MAX_PITCH))
        pitch = usable / n
        ts = [e1 + k * pitch for k in range(n + 1)]
        if stagger and n >= 1:
            ts = [e1 + (k + 0.5) * pitch for k in range(n)]
    return [(ax + ux * s + nx * e2, ay + uy * s + ny * e2) for s in ts]


def flange_lengths(cut: Sequence[Pt], line: tuple[Pt, Pt]) -> tuple[float, float]:
    """Mean depth (area / fold length, m) of the sheet on either side of a fold line.

    The fold line is extended across the outline; a side with no sheet has depth 0.
    """
    from shapely.geometry import LineString, Polygon
    from shapely.ops import split

    poly = Polygon(cut)
    (x0, y0), (x1, y1) = line
    L = math.hypot(x1 - x0, y1 - y0)
    if L <= 0:
        return (0.0, 0.0)
    ux, uy = (x1 - x0) / L, (y1 - y0) / L
    big = 10.0 * (math.sqrt(poly.area) + L + abs(x0) + abs(y0))
    cutter = LineString([(x0 - ux * big, y0 - uy * big), (x1 + ux * big, y1 + uy * big)])
    chord = poly.intersection(cutter).length or L
    left = right = 0.0
    for part in split(poly, cutter).geoms:
        c = part.representative_point()
        side = (c.x - x0) * (-uy) + (c.y - y0) * ux
        if side > 0:
            left += part.area
        else:
            right += part.area
    return (left / chord, right / chord)


def grip_pose(cut: Sequence[Pt], fold_lines: Iterable[tuple[Pt, Pt]] = (), holes: Iterable[Pt] = (),
              hole_diameter: float = HOLE_DIAMETER, cup_radius: float = CUP_RADIUS) -> tuple[float, float, float] | None:
    """``(x, y, yaw)`` of the suction cup on the piece, or ``None`` when no place fits."""
    from shapely.geometry import LineString, Point, Polygon
    from shapely.ops import nearest_points, unary_union

    poly = Polygon(cut)
    keep_out = [LineString(l).buffer(cup_radius + _GRIP_CLEARANCE) for l in fold_lines]
    keep_out += [Point(h).buffer(hole_diameter / 2 + cup_radius + _GRIP_CLEARANCE) for h in holes]
    region = poly.buffer(-(cup_radius + _GRIP_CLEARANCE))
    if keep_out:
        region = region.difference(unary_union(keep_out))
    if region.is_empty:
        return None
    com = poly.centroid
    p = com if region.contains(com) else nearest_points(region, com)[0]
    lines = list(fold_lines)
    yaw = 0.0
    if lines:
        (x0, y0), (x1, y1) = lines[0]
        yaw = math.atan2(y1 - y0, x1 - x0)
    return (float(p.x), float(p.y), yaw)


def fold_order(folds: Sequence[FoldSpec], first: str | None = None) -> list[FoldSpec]:
    """The order the folds are made in (see the module docstring).

    All folds of one direction together (one turn-over at most); the direction whose largest
    angle is smaller goes first (``first``: that direction instead); within a direction the folds
    on one die together (narrowest die first, so the operator changes dies as seldom as possible),
    and on a die the smaller angles first: a piece turned over then rests on flanges bent only a
    little, and short, steep flanges (the joint flaps) come last.
    """
    groups: dict[str, list[FoldSpec]] = {}
    for f in folds:
        groups.setdefault(f.direction, []).append(f)
    order = sorted(groups, key=lambda d: (d != first, max(f.target_angle_rad for f in groups[d]), d != "valley"))
    return [f for d in order for f in sorted(groups[d], key=lambda f: (_die_key(f), f.target_angle_rad))]


def _die_key(f: FoldSpec) -> float:
    """Sort key grouping the folds of one direction by die (fewer die changes), narrowest first."""
    return f.die.die_v if f.die is not None else math.inf


def _check_bend_zones(piece_id: str, thickness: float, cut: Sequence[Pt], folds: Sequence[FoldSpec],
                      holes: Sequence[Pt], dias: Sequence[float]) -> None:
    """Refuse holes that cannot be drilled flat and then bent (corrected pattern, folds in input order).

    A fold's bend zone is the strip ``|s| <= BA / 2`` about its line (the bend allowance
    ``BA = theta (Ri + K t)``, :func:`twin.fab.bending.bend_allowance`) along the fold's length.
    First, a joint flap (``FoldSpec.joint``) with holes must keep a flat part at least
    :func:`min_edge_distance` + the hole radius wide beyond its bend zone; then no hole may reach
    into any bend zone (its centre within ``BA / 2 + d0 / 2`` of the line, inside the fold's ends).

    Raises:
        FabricationError: naming the piece, the fold (1-based, as given), the hole or flap, and
            what would be valid.
    """
    from shapely.geometry import LineString, Point, Polygon

    from twin.fab.bending import bend_allowance

    poly = Polygon(cut)
    zones = []
    for k, f in enumerate(folds):
        if not f.inside_radius_m or f.k_factor is None:
            zones.append(None)
            continue
        ba = bend_allowance(f.target_angle_rad, f.inside_radius_m, thickness, f.k_factor)
        zones.append((ba, LineString(f.line).buffer(ba / 2.0, cap_style="flat")))
    desc = [f"fold {k + 1} (bent {math.degrees(f.target_angle_rad):.1f} deg on inside radius "
            f"{(f.inside_radius_m or 0.0) * 1e3:.1f} mm: bend zone {z[0] * 1e3:.1f} mm wide)" if z else ""
            for k, (f, z) in enumerate(zip(folds, zones))]
    for k, (f, z) in enumerate(zip(folds, zones)):
        if z is None or f.joint is None or not holes:
            continue
        ba = z[0]
        (x0, y0), (x1, y1) = f.line
        L = math.hypot(x1 - x0, y1 - y0)
        u = ((x1 - x0) / L, (y1 - y0) / L)
        n = (-u[1], u[0])
        fl = flange_lengths(cut, f.line)
        sig = 1.0 if fl[0] < fl[1] else -1.0  # the flap: the short side (left of the line for +1)
        region = poly.intersection(band((x0, y0), (x1, y1), (sig * n[0], sig * n[1]), 0.0,
                                        10.0 * (math.sqrt(poly.area) + L)))
        line = LineString(f.line).buffer(1e-9)
        flap = [g for g in getattr(region, "geoms", [region]) if g.geom_type == "Polygon" and g.intersects(line)]
        if not flap:
            continue
        on = [(hq, d0) for hq, d0 in zip(holes, dias) if any(g.distance(Point(hq)) < 1e-9 for g in flap)]
        if not on:
            continue
        depth = max(sig * ((x - x0) * n[0] + (y - y0) * n[1]) for g in flap for x, y in g.exterior.coords)
        d0 = max(d for _, d in on)
        flat = depth - ba / 2.0
        need = min_edge_distance(d0) + d0 / 2.0
        if flat < need - 1e-9:
            h = -(f.flat_correction_m or 0.0) / 2.0
            raise FabricationError(
                f"piece {piece_id}: the joint flap of {desc[k]} onto {f.joint} keeps only {flat * 1e3:.1f} mm flat "
                f"beyond its bend zone; its {d0 * 1e3:.1f} mm holes need >= {need * 1e3:.1f} mm (1.5 d0 + the cut "
                f"tolerance to the edge, the hole radius clear of the bend): the flap must be >= "
                f"{(need + ba / 2.0 + h) * 1e3:.1f} mm wide in the design (it is {(depth + h) * 1e3:.1f} mm), "
                f"or bent less or on a smaller radius")
    for hq, d0 in zip(holes, dias):
        for k, (f, z) in enumerate(zip(folds, zones)):
            if z is None or z[1].distance(Point(hq)) >= d0 / 2.0 - 1e-9:
                continue
            (x0, y0), (x1, y1) = f.line
            L = math.hypot(x1 - x0, y1 - y0)
            s = abs((hq[0] - x0) * (y1 - y0) - (hq[1] - y0) * (x1 - x0)) / L
            raise FabricationError(
                f"piece {piece_id}: drill hole of {d0 * 1e3:.1f} mm at ({hq[0] * 1e3:.1f}, {hq[1] * 1e3:.1f}) mm "
                f"reaches into the bend zone of {desc[k]}: its centre is {s * 1e3:.1f} mm from the fold line; a hole "
                f"must keep >= {(z[0] / 2.0 + d0 / 2.0) * 1e3:.1f} mm from it (half the bend zone + the hole radius) "
                f"or lie beyond the fold's ends")


def _fan_folds(cut, folds, joints) -> set[int]:
    """Indices of the body folds that end at a fan apex of the input (:func:`twin.fab.relief.fan_apexes`)."""
    return {k for _, ks, _ in fan_apexes(cut, [line for line, _, _ in folds], joints or ()) for k in ks}


def plan_piece(piece_id: str, metal: str, thickness: float, cut: Sequence[Pt],
               folds: Sequence[tuple[tuple[Pt, Pt], str, float]] = (),
               joint_edges: Sequence[tuple[Pt, Pt]] = (), drill: Sequence[Pt] | None = None,
               assembly_index: int = 0, marker_id: int | None = None,
               marker_pose: tuple[float, float, float] | None = None,
               stock_outline: Sequence[Pt] | None = None, robot: RobotSpec | None = None,
               tooling: Tooling | None = None, table: SpringbackTable | None = None,
               stagger: bool = False, joints: dict[int, str] | None = None,
               dies: Sequence[Tooling] | None = None,
               drill_diameters: Sequence[float] | None = None, narrow_fans: bool | None = None) -> PiecePlan:
    """The :class:`PiecePlan` of one piece.

    Args:
        piece_id, metal, thickness: the piece (thickness in m).
        cut: cut outline, piece frame (m), shape (n, 2).
        folds: ``(line, direction, target_angle_rad)`` per fold, piece frame.
        joint_edges: edges of ``cut`` that carry a bolted overlap (holes from :func:`drill_row`).
        drill: explicit hole centres instead (e.g. paired with a neighbour's); overrides joint_edges.
        drill_diameters: the hole diameter per ``drill`` centre (m); default :data:`HOLE_DIAMETER`.
        stock_outline: the original outline; the cut must lie inside it (1 mm tolerance).
        stagger: start the drill rows half a pitch in.
        joints: ``{fold index: neighbour id}`` for folds that bend an overlap flap onto a neighbour.
        tooling: one die for every fold; ``None`` chooses per fold from ``dies`` (default the
            cell's die set, :func:`twin.fab.folds.choose_die`).
        narrow_fans: put a fan's (:mod:`twin.fab.relief`) manual folds on the narrowest die of
            the set that fits them; ``None`` (default): only when the piece fails with every
            fold on the die the rule chooses (more force, a smaller relief and narrower bend
            zones: the widest die's relief can take a joint's bolt holes), the first failure
            kept if that fails too.

    Raises:
        FabricationError: naming the piece: invalid cut, cut outside the stock outline, a fold
            the die cannot make (see :func:`twin.fab.folds.plan_fold`).
    """
    if narrow_fans is None:
        args = {k: v for k, v in locals().items() if k != "narrow_fans"}
        try:
            return plan_piece(**args, narrow_fans=False)
        except FabricationError as exc:
            if tooling is not None or not _fan_folds(cut, folds, joints):
                raise
            try:
                pp = plan_piece(**args, narrow_fans=True)
            except FabricationError:
                raise exc from None
            return dataclasses.replace(pp, notes=pp.notes + (
                f"the fan's manual folds on the narrowest die that fits them: with the rule's dies {exc}",))
    from shapely.geometry import Point, Polygon

    mat = get_material(metal)
    poly = Polygon(cut)
    if len(cut) < 3 or not poly.is_valid or poly.area <= 0:
        raise FabricationError(f"piece {piece_id}: cut outline is not a simple polygon with area > 0")
    if poly.exterior.is_ccw is False:
        cut = tuple(reversed(tuple(cut)))
        poly = Polygon(cut)
    narrow = _fan_folds(cut, folds, joints) if narrow_fans else set()

    def plan_all(cut, lines) -> list[FoldSpec]:
        specs = []
        for k, (line, (_, direction, angle)) in enumerate(zip(lines, folds)):
            def on(ds):
                return plan_fold(mat, thickness, angle, line, direction, robot, tooling, table,
                                 flange_lengths(cut, line), piece=piece_id, fold=k + 1, dies=ds, cut=cut)

            spec = on(None if tooling is not None else (dies or DIE_SET))
            if k in narrow and spec.die is not None and not spec.robot_ok:
                for d in sorted(dies or DIE_SET, key=lambda d: d.die_v):
                    if d.die_v >= spec.die.die_v:
                        break
                    try:
                        alt = on((d,))
                    except FabricationError:
                        continue
                    if alt.die is not None:
                        spec = alt
                        break
            specs.append(dataclasses.replace(spec, joint=joints[k]) if joints and k in joints else spec)
        return specs

    fold_specs = plan_all(cut, [line for line, _, _ in folds])
    cut, fold_specs, reliefs = _relieve(piece_id, thickness, cut, folds, fold_specs, plan_all)
    if drill is None:
        holes: list[Pt] = []
        for a, b in joint_edges:
            holes += drill_row(a, b, stagger=stagger)
    else:
        holes = [tuple(map(float, h)) for h in drill]
    shortened = [(k + 1, -f.flat_correction_m) for k, f in enumerate(fold_specs) if (f.flat_correction_m or 0) < 0]
    try:
        cut, fold_specs, moved = flat_pattern(cut, fold_specs, holes + [p for p, _ in reliefs])
    except FabricationError as exc:
        raise FabricationError(f"piece {piece_id}: {exc}") from None
    holes = moved[:len(holes)]
    reliefs = [(p, d) for p, (_, d) in zip(moved[len(holes):], reliefs)]
    # the presses along each fold follow its line if the correction changed its length a little
    fold_specs = [dataclasses.replace(f, strokes=rescale_strokes(f.strokes, f.length_m or 0.0, math.dist(*f.line)))
                  if f.strokes and f.length_m and abs(math.dist(*f.line) - f.length_m) > 1e-9 else f
                  for f in fold_specs]
    poly = Polygon(cut)  # simple with area > 0: flat_pattern checks every fold's result
    fold_specs_in_order = fold_specs
    fold_specs = _fan_order(cut, fold_specs, reliefs)
    if stock_outline is not None:
        stock = Polygon(stock_outline)
        if not stock.buffer(CUT_TOLERANCE).contains(poly):
            over = poly.difference(stock).area
            raise FabricationError(
                f"piece {piece_id}: cut outline leaves the stock outline ({over * 1e6:.0f} mm^2 outside); "
                f"the cut must lie inside the piece's outline"
            )
    dias = [float(d) for d in drill_diameters] if drill_diameters is not None else [HOLE_DIAMETER] * len(holes)
    if len(dias) != len(holes):
        raise FabricationError(f"piece {piece_id}: {len(dias)} drill diameters for {len(holes)} holes")
    _check_bend_zones(piece_id, thickness, cut, fold_specs_in_order, holes, dias)
    inner = {}
    for h, d0 in zip(holes, dias):
        if d0 not in inner:
            inner[d0] = poly.buffer(-min_edge_distance(d0) + 1e-6)
        if not inner[d0].contains(Point(h)):
            near = [(c, d) for c, d in reliefs if math.dist(c, h) < notch_radius(d) + min_edge_distance(d0) + 1e-6]
            why = "".join(f"; the {d * 1e3:.1f} mm relief hole at the fan apex ({c[0] * 1e3:.1f}, {c[1] * 1e3:.1f}) "
                          f"mm cuts into it (the fan's bend zones overlap that far: bent less, on a narrower die, "
                          f"or the joint's holes kept clear of the apex)" for c, d in near)
            raise FabricationError(
                f"piece {piece_id}: drill hole of {d0 * 1e3:.1f} mm at ({h[0] * 1e3:.1f}, {h[1] * 1e3:.1f}) mm is "
                f"closer than {min_edge_distance(d0) * 1e3:.2f} mm to the cut edge (1.5 d0 + the cut tolerance){why}"
            )
    # the notch of a relief comes from its drilled hole: its centre is punched, not the arc's corners
    shift = sum(-(f.flat_correction_m or 0.0) for f in fold_specs) + 1e-6
    marks = [tuple(map(float, p)) for p in cut if all(math.dist(p, c) > notch_radius(d) + shift for c, d in reliefs)]
    marks += [tuple(map(float, c)) for c, _ in reliefs] + holes
    grip = grip_pose(cut, [f.line for f in fold_specs], holes)
    notes = []
    if grip is None:
        notes.append("no flat area for the suction cup: handle by hand")
    big = [f"{d * 1e3:.2f} mm" for _, d in shortened if d > 0.1 * CUT_TOLERANCE]
    if big:
        notes.append(f"flat pattern shortened for the bend allowance across {len(big)} fold(s) ({', '.join(big)}); "
                     f"the cut and fold lines drawn are the corrected pattern")
    for i, f in enumerate(fold_specs):
        if not f.robot_ok:
            notes.append(f"fold {i + 1} manual: {f.manual_reason or 'more force than the robot pushes'}")
    return PiecePlan(
        piece_id=piece_id,
        metal=metal,
        thickness=float(thickness),
        cut=tuple((float(x), float(y)) for x, y in cut),
        drill=tuple(holes),
        mark=tuple(marks),
        grip=grip,
        folds=tuple(fold_specs),
        assembly_index=assembly_index,
        hole_diameter=max(dias, default=HOLE_DIAMETER),
        drill_diameters=tuple(dias) if drill_diameters is not None else (),
        marker_id=marker_id,
        marker_pose=marker_pose,
        stock_outline=None if stock_outline is None else tuple((float(x), float(y)) for x, y in stock_outline),
        notes=tuple(notes),
        reliefs=tuple((float(c[0]), float(c[1]), float(d)) for c, d in reliefs),
    )


def _zone_half_width(f: FoldSpec, thickness: float) -> float:
    """Half the width (m) of a fold's bend zone at its loaded angle, ``BA / 2``."""
    from twin.fab.bending import bend_allowance

    if not f.inside_radius_m or f.k_factor is None:
        return 0.0
    return bend_allowance(f.compensated_angle_rad, f.inside_radius_m, thickness, f.k_factor) / 2.0


def _relieve(piece_id, thickness, cut, folds, specs, plan_all):
    """``(cut, specs, [(apex, diameter)])``: a relief hole at every fan apex (two or more body
    fold lines meeting on the outline, :mod:`twin.fab.relief`; where joint flaps' folds meet one
    body fold at a corner the flat pattern's square strip ends do, as before), the folds planned
    again on the relieved outline with their lines starting at the notch (three passes at most:
    a die chosen anew for the shorter line may need a larger hole)."""
    flaps = [k for k, f in enumerate(specs) if f.joint is not None]
    apexes = [(p, tuple(sorted(ks + fl))) for p, ks, fl in fan_apexes(cut, [f.line for f in specs], flaps)]
    if not apexes:
        return cut, specs, []
    lines0 = [line for line, _, _ in folds]
    reliefs: list[tuple[Pt, float]] = []
    for _ in range(3):
        need = [relief_diameter(p, [specs[i].line for i in ks], [_zone_half_width(specs[i], thickness) for i in ks],
                                thickness, CUT_TOLERANCE) for p, ks in apexes]
        if reliefs and all(d <= r[1] + 1e-12 for d, r in zip(need, reliefs)):
            break
        reliefs = [(p, max(d, reliefs[i][1] if reliefs else 0.0)) for i, ((p, _), d) in enumerate(zip(apexes, need))]
        new_cut, lines = cut_reliefs(cut, lines0, reliefs, piece_id)
        specs = plan_all(new_cut, lines)
    return new_cut, specs, reliefs


def _fan_order(cut, specs: list[FoldSpec], reliefs) -> list[FoldSpec]:
    """:func:`fold_order` with the fan folds' apex verdicts (:func:`_clear_apexes`); with a fan of
    both directions the other direction first too, kept when it leaves more folds to the robot
    (every fold made before the turn-over hangs onto the die beside the fan folds made after it:
    which side of the turn-over the fan's folds fall on decides how many)."""
    best = _clear_apexes(cut, specs, fold_order(specs), reliefs)
    if reliefs and len({f.direction for f in specs}) == 2:
        alt = _clear_apexes(cut, specs, fold_order(specs, first=best[-1].direction), reliefs)
        if sum(f.robot_ok for f in alt) > sum(f.robot_ok for f in best):
            best = alt
    return best


def _clear_apexes(cut, specs: list[FoldSpec], ordered: list[FoldSpec], reliefs) -> list[FoldSpec]:
    """``ordered`` with every fan fold that panels bent before would hang onto the die for
    marked manual (:func:`twin.fab.relief.apex_clearance`), the reason in ``manual_reason``."""
    if not reliefs:
        return ordered
    pos = {id(f): i for i, f in enumerate(ordered)}
    out = list(ordered)
    for apex, d in reliefs:
        fan = [k for k, f in enumerate(specs) if min(math.dist(q, apex) for q in f.line) <= d / 2 + 1e-3]
        for k in fan:
            f = specs[k]
            if f.die is None:
                continue
            done = [j for j in fan if pos[id(specs[j])] < pos[id(f)]]
            hit = apex_clearance(cut, apex, specs, k, done, f.die)
            if hit is None:
                continue
            t_len, sag, j = hit
            far = max(specs[j].line, key=lambda q: math.dist(q, apex))
            why = (f"at the fan apex ({round(apex[0] * 1e3) + 0}, {round(apex[1] * 1e3) + 0}) mm the panel across the "
                   f"{math.degrees(specs[j].target_angle_rad):.0f} deg {specs[j].direction} fold to "
                   f"({round(far[0] * 1e3) + 0}, {round(far[1] * 1e3) + 0}) mm (made before, the other way up) "
                   f"hangs up to {sag * 1e3:.1f} mm below the shoulders onto {f.die.name or 'the die'}'s top "
                   f"over the fold's first {t_len * 1e3:.0f} mm from the apex: the piece cannot lie flat on the "
                   f"cell's one-piece die; press it with a die section stopping {t_len * 1e3:.0f} mm short of the apex")
            i = pos[id(f)]
            g = out[i]
            out[i] = dataclasses.replace(g, robot_ok=False,
                                         manual_reason=f"{g.manual_reason}; {why}" if g.manual_reason else why)
    return out
