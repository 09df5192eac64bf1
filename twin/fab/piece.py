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
over at most once; the direction with the smaller largest angle first; within it the folds
on one die together, small angles first.
A punch from above makes valley folds with the top face up and mountain folds with it down;
whatever was bent before hangs below the sheet after the turn-over, so what is bent before
should be shallow.

Grip: the suction cup (radius :data:`CUP_RADIUS` = 20 mm, DESIGN.md's 40 mm cup) goes on the
point nearest the centre of mass of the cut outline that keeps the cup inside the outline and
clear of holes and fold lines (cup radius + clearance); its yaw follows the first fold line.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Iterable, Sequence

from twin.errors import FabricationError
from twin.fab.folds import plan_fold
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
    "flat_pattern",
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


#: Bend-allowance corrections below this (m) are not applied: a tenth of a micrometre, far under
#: the shear-cut tolerance (a 2 deg fold in 0.5 mm sheet corrects by ~0.02 um).
_MIN_CORRECTION = 1e-7


#: Outline points the strip removal leaves closer than this (m, at most; 4 h for smaller
#: half-corrections h) are merged: far under the 1 mm shear-cut tolerance, far over float noise.
#: (Uncapped, 4 h merged real corners: an 11 mm correction of a steep hand-folded flap on canopy
#: piece C177 dropped two corners of its other flap, 21 mm apart.)
_MERGE_CAP = 1e-4
#: An outline edge leaving a fold's end within this angle of the fold line's continuation means
#: the sheet goes on beside the fold there (a joint flap along part of an edge): the fold's strip
#: stops square at that end.  A steeper edge crosses the bend zone and is trimmed with it.
_CONTINUE_ANGLE = math.radians(45.0)
#: A fold end this close to the outline (m) is on it.
_ON_OUTLINE = 1e-6


def _fold_chord(poly, p0: Pt, u: Pt, L: float) -> tuple[float, float]:
    """``(e0, e1)``: where the fold's bend zone ends along its line (parameters from ``p0``
    along ``u``, m): the chord of the outline through the fold's middle, but a fold end on the
    outline where the sheet goes on along the line (a partial fold) ends it there; an end short
    of the outline inside the sheet runs on to it (the sheet cannot bend part of a line)."""
    from shapely.geometry import LineString, Point

    big = 10.0 * (math.sqrt(poly.area) + L + abs(p0[0]) + abs(p0[1]))
    line = LineString([(p0[0] - u[0] * big, p0[1] - u[1] * big), (p0[0] + u[0] * big, p0[1] + u[1] * big)])
    mid = Point(p0[0] + u[0] * L / 2, p0[1] + u[1] * L / 2)
    inter = poly.intersection(line)
    pieces = [g for g in getattr(inter, "geoms", [inter]) if g.geom_type == "LineString" and not g.is_empty]
    hit = [g for g in pieces if g.distance(mid) < 1e-9]
    if not hit:
        raise FabricationError(f"the fold line ({p0[0] * 1e3:.1f}, {p0[1] * 1e3:.1f})-"
                               f"({(p0[0] + u[0] * L) * 1e3:.1f}, {(p0[1] + u[1] * L) * 1e3:.1f}) mm does not "
                               f"run through the cut outline")
    ts = [(x - p0[0]) * u[0] + (y - p0[1]) * u[1] for x, y in hit[0].coords]
    c0, c1 = min(ts), max(ts)
    ring = poly.exterior

    def on(t):
        return ring.distance(Point(p0[0] + u[0] * t, p0[1] + u[1] * t)) <= _ON_OUTLINE

    e0 = 0.0 if c0 < -1e-12 and on(0.0) else c0
    e1 = L if c1 > L + 1e-12 and on(L) else c1
    return e0, e1


def _insert(ring: list[Pt], q: Pt) -> int:
    """Index of ``q`` in ``ring`` (CCW), inserted on its nearest edge unless it is a vertex."""
    best, bi, bl = math.inf, 0, 0.0
    m = len(ring)
    for i in range(m):
        a, b = ring[i], ring[(i + 1) % m]
        dx, dy = b[0] - a[0], b[1] - a[1]
        ll = dx * dx + dy * dy
        lam = 0.0 if ll == 0 else min(1.0, max(0.0, ((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / ll))
        d = math.hypot(a[0] + lam * dx - q[0], a[1] + lam * dy - q[1])
        if d < best:
            best, bi, bl = d, i, lam
    a, b = ring[bi], ring[(bi + 1) % m]
    if math.dist(a, q) < 1e-12:
        return bi
    if math.dist(b, q) < 1e-12:
        return (bi + 1) % m
    ring.insert(bi + 1, q)
    return bi + 1


def _continues(e: Pt, nbrs: Sequence[Pt], out: Pt) -> list[int]:
    """Which of the outline edges from the fold end ``e`` to ``nbrs`` run on within
    :data:`_CONTINUE_ANGLE` of the fold line's continuation ``out`` (unit): their indices."""
    c = math.cos(_CONTINUE_ANGLE)
    hit = []
    for i, q in enumerate(nbrs):
        d = math.dist(e, q)
        if d > 1e-12 and ((q[0] - e[0]) * out[0] + (q[1] - e[1]) * out[1]) / d > c:
            hit.append(i)
    return hit


def _clean(ring: list[Pt], h: float) -> list[Pt]:
    """Merge near-duplicate points (see :data:`_MERGE_CAP`), drop points on straight edges."""
    merge = max(1e-9, min(4.0 * h, _MERGE_CAP))
    clean: list[Pt] = []
    for q in ring:
        if not clean or math.dist(clean[-1], q) > merge:
            clean.append(q)
    if len(clean) > 1 and math.dist(clean[0], clean[-1]) <= merge:
        clean.pop()
    # drop vertices the closing-up left on a straight edge (an edge square to the fold)
    keep = []
    m = len(clean)
    for i in range(m):
        a, q, b = clean[i - 1], clean[i], clean[(i + 1) % m]
        ab = math.dist(a, b)
        if ab > 0 and abs((b[0] - a[0]) * (q[1] - a[1]) - (b[1] - a[1]) * (q[0] - a[0])) / ab < 1e-9:
            continue
        keep.append(q)
    return keep


def _trim(chain: list[Pt], p0: Pt, u: Pt, n: Pt, sig: float, h: float, t0: float, t1: float) -> list[Pt]:
    """The outline chain of one part (from one fold end to the other) less its bent strip
    ``0 <= sig s < h``, ``t0 <= t <= t1`` next to the fold ends, with the corners where a square
    end of the strip (:func:`_close_up`) meets its side ``sig s = h``; unmoved."""
    def st(q):
        dx, dy = q[0] - p0[0], q[1] - p0[1]
        return sig * (dx * n[0] + dy * n[1]), dx * u[0] + dy * u[1]

    def inside(q):
        s, t = st(q)
        return -1e-12 <= s < h and t0 - 1e-12 <= t <= t1 + 1e-12

    def leave(a, b):
        """Where the edge a (in the strip) -> b (out of it) leaves the strip, and the square end it
        leaves through (``t0``/``t1``), if any."""
        (sa, ta), (sb, tb) = st(a), st(b)
        best, end = 1.0, None
        for va, vb, lo, hi, ends in ((sa, sb, 0.0, h, None), (ta, tb, t0, t1, (t0, t1))):
            for lev, bad, e in ((lo, vb < lo - 1e-12, ends and ends[0]), (hi, vb > hi + 1e-12 if ends else vb >= hi,
                                                                           ends and ends[1])):
                if bad:
                    lam = 0.0 if vb == va else min(1.0, max(0.0, (lev - va) / (vb - va)))
                    if lam < best or (lam == best and end is None and ends):
                        best, end = lam, (e if ends else None)
        q = (a[0] + best * (b[0] - a[0]), a[1] + best * (b[1] - a[1]))
        return q, end

    m = len(chain)
    i = 0
    while i + 1 < m and inside(chain[i + 1]):
        i += 1
    j = m - 1
    while j - 1 >= 0 and inside(chain[j - 1]):
        j -= 1
    if i + 1 >= m or j - 1 < 0 or j - 1 < i + 1:
        raise FabricationError("a flange narrower than half the fold's bend-allowance correction")
    xa, ea = leave(chain[i], chain[i + 1])
    xb, eb = leave(chain[j], chain[j - 1])

    def corner(t):
        return (p0[0] + u[0] * t + n[0] * sig * h, p0[1] + u[1] * t + n[1] * sig * h)

    out = ([corner(ea)] if ea is not None else []) + [xa] + chain[i + 1:j] + [xb]
    return out + ([corner(eb)] if eb is not None else [])


def _close_up(poly: list[Pt], p0: Pt, u: Pt, n: Pt, L: float, h: float
              ) -> tuple[list[Pt], object, object, float]:
    """One fold's correction of the outline ``poly`` (CCW): ``(new outline, part -, part +, off)``.

    The fold's chord (:func:`_fold_chord`) splits the outline into the part on its ``-n`` side
    (moves by ``+h n``) and the part on its ``+n`` side (moves by ``-h n``); each first loses the
    strip ``|s| < h`` beside the chord, the sheet that is bent (:func:`_trim`).  At an end where
    the outline crosses the fold line that strip is trimmed by the outline as for a fold across
    the whole piece; at an end where the sheet goes on beside the fold (:func:`_continues`) it
    stops square at the end, and the sheet beyond keeps its place on its part (the step of ``h``
    a bend relief leaves).  The parts move by ``(off + h) n`` and ``(off - h) n``: ``off = 0`` for
    a fold across the piece (both toward the line), ``-+h`` where the sheet goes on past the ends
    with the ``-n`` / ``+n`` part only (that part, the body beside a flap, keeps its place, the
    flap and the fold's line move).  The parts are returned (unmoved shapely polygons) to place
    points on."""
    from shapely.geometry import Polygon

    P = Polygon(poly)
    e0, e1 = _fold_chord(P, p0, u, L)
    E0 = (p0[0] + u[0] * e0, p0[1] + u[1] * e0)
    E1 = (p0[0] + u[0] * e1, p0[1] + u[1] * e1)
    ring = list(poly)
    E0 = ring[_insert(ring, E0)]
    E1 = ring[_insert(ring, E1)]
    i0, i1 = ring.index(E0), ring.index(E1)
    m = len(ring)
    chain_m = [ring[(i0 + k) % m] for k in range((i1 - i0) % m + 1)]  # E0 -> E1, CCW: the -n side
    chain_p = [ring[(i1 + k) % m] for k in range((i0 - i1) % m + 1)]  # E1 -> E0: the +n side
    if len(chain_m) < 3 or len(chain_p) < 3:
        raise FabricationError("the fold line does not split the cut outline in two")
    cont0 = _continues(E0, (chain_m[1], chain_p[-2]), (-u[0], -u[1]))
    cont1 = _continues(E1, (chain_m[-2], chain_p[1]), u)
    big = 10.0 * (math.sqrt(P.area) + L + abs(p0[0]) + abs(p0[1]))
    t0 = e0 if cont0 else -big
    t1 = e1 if cont1 else big
    # the part the sheet goes on with past a fold end (the body beside a joint flap) keeps its place
    going_on = set(cont0) | set(cont1)
    off = -h if going_on == {0} else h if going_on == {1} else 0.0
    out = []
    for chain, sig in ((chain_m, -1.0), (chain_p, 1.0)):
        sh = off - sig * h
        out += [(q[0] + sh * n[0], q[1] + sh * n[1]) for q in _trim(chain, p0, u, n, sig, h, t0, t1)]
    out = _clean(out, h)
    res = Polygon(out)
    if len(out) < 3 or not res.is_valid or res.area <= 0:
        raise FabricationError("the flat pattern corrected for the bend allowance is not a simple polygon "
                               "(folds too close together for their bend zones, or a fold ending square "
                               "beside sheet that goes on: cut a bend relief there)")
    return out, Polygon(chain_m), Polygon(chain_p), off


def _side(q: Pt, part_m, part_p) -> float:
    """``+1`` for a point on the ``-n`` part, ``-1`` on the ``+n`` part, ``0`` on both (the chord)."""
    from shapely.geometry import Point

    dm, dp = part_m.distance(Point(q)), part_p.distance(Point(q))
    if abs(dm - dp) < 1e-12:
        return 0.0
    return 1.0 if dm < dp else -1.0


def flat_pattern(cut: Sequence[Pt], folds: Sequence[FoldSpec], points: Sequence[Pt] = ()
                 ) -> tuple[list[Pt], list[FoldSpec], list[Pt]]:
    """Apply the bend allowance to the sharp-fold pattern: ``(cut, folds, points)`` corrected.

    The form-finding's faces meet at sharp fold lines (mid-surfaces); bent with inside radius
    Ri, the flat length across a fold is the bend allowance, ``delta = -flat_correction_m``
    less (:func:`twin.fab.bending.flat_correction`).  For each fold in turn, the fold's segment
    splits the outline into the sheet on either side of it; both parts move toward the fold
    line by ``delta / 2`` (a strip of width ``delta`` along the fold segment is removed), so the
    fold line stays the bend's centre line (on the die axis), every flange keeps its shape, and
    after bending each flange lies where the design's face does.  The other fold lines and the
    ``points`` (drill holes, shape (k, 2), order kept) move with the part they lie on.  Each
    fold's shift is taken along its own normal, exact for the flanges.  Where the outline crosses
    the fold's end obliquely (a fold across the piece) it gets a jog of ``delta cot(angle)``
    inside the bend zone; where the sheet goes on beside the fold's end (a joint flap along part
    of an edge) the strip stops at the end and the sheet beyond stays in place on its part: a
    step of ``delta / 2`` at the flap's end, which a bend relief cut gives (see
    :func:`_close_up`).  The result is a simple counter-clockwise polygon.

    Raises:
        FabricationError: a fold line off the outline, or a result that is not a simple polygon.
    """
    from shapely.geometry import Polygon
    from shapely.geometry.polygon import orient

    poly = [tuple(map(float, q)) for q in cut]
    if Polygon(poly).exterior.is_ccw is False:
        poly = [(float(x), float(y)) for x, y in orient(Polygon(poly), 1.0).exterior.coords[:-1]]
    fs = list(folds)
    pts = [tuple(map(float, q)) for q in points]
    for k in range(len(fs)):
        f = fs[k]
        delta = -(f.flat_correction_m or 0.0)
        if delta <= _MIN_CORRECTION:
            continue
        (x0, y0), (x1, y1) = f.line
        L = math.hypot(x1 - x0, y1 - y0)
        u = ((x1 - x0) / L, (y1 - y0) / L)
        n = (-u[1], u[0])
        h = delta / 2.0
        poly, part_m, part_p, off = _close_up(poly, (x0, y0), u, n, L, h)

        def mv(q, sgn):
            return (q[0] + (off + sgn * h) * n[0], q[1] + (off + sgn * h) * n[1])

        for j in range(len(fs)):
            a, b = fs[j].line
            if j == k:
                fs[j] = dataclasses.replace(fs[j], line=(mv(a, 0.0), mv(b, 0.0))) if off else fs[j]
                continue
            mid = _side(((a[0] + b[0]) / 2, (a[1] + b[1]) / 2), part_m, part_p)
            fs[j] = dataclasses.replace(fs[j], line=tuple(mv(q, _side(q, part_m, part_p) or mid) for q in (a, b)))
        pts = [mv(q, _side(q, part_m, part_p)) for q in pts]
    return poly, fs, pts


def fold_order(folds: Sequence[FoldSpec]) -> list[FoldSpec]:
    """The order the folds are made in (see the module docstring).

    All folds of one direction together (one turn-over at most); the direction whose largest
    angle is smaller goes first; within a direction the folds on one die together (narrowest die
    first, so the operator changes dies as seldom as possible), and on a die the smaller angles
    first: a piece
    turned over then rests on flanges bent only a little, and short, steep flanges (the
    joint flaps) come last.
    """
    groups: dict[str, list[FoldSpec]] = {}
    for f in folds:
        groups.setdefault(f.direction, []).append(f)
    order = sorted(groups, key=lambda d: (max(f.target_angle_rad for f in groups[d]), d != "valley"))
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
        big = 10.0 * (math.sqrt(poly.area) + L)
        side = Polygon([(x0, y0), (x1, y1), (x1 + sig * n[0] * big, y1 + sig * n[1] * big),
                        (x0 + sig * n[0] * big, y0 + sig * n[1] * big)])
        region = poly.intersection(side)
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


def plan_piece(piece_id: str, metal: str, thickness: float, cut: Sequence[Pt],
               folds: Sequence[tuple[tuple[Pt, Pt], str, float]] = (),
               joint_edges: Sequence[tuple[Pt, Pt]] = (), drill: Sequence[Pt] | None = None,
               assembly_index: int = 0, marker_id: int | None = None,
               marker_pose: tuple[float, float, float] | None = None,
               stock_outline: Sequence[Pt] | None = None, robot: RobotSpec | None = None,
               tooling: Tooling | None = None, table: SpringbackTable | None = None,
               stagger: bool = False, joints: dict[int, str] | None = None,
               dies: Sequence[Tooling] | None = None,
               drill_diameters: Sequence[float] | None = None) -> PiecePlan:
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

    Raises:
        FabricationError: naming the piece: invalid cut, cut outside the stock outline, a fold
            the die cannot make (see :func:`twin.fab.folds.plan_fold`).
    """
    from shapely.geometry import Point, Polygon

    mat = get_material(metal)
    poly = Polygon(cut)
    if len(cut) < 3 or not poly.is_valid or poly.area <= 0:
        raise FabricationError(f"piece {piece_id}: cut outline is not a simple polygon with area > 0")
    if poly.exterior.is_ccw is False:
        cut = tuple(reversed(tuple(cut)))
        poly = Polygon(cut)
    fold_specs: list[FoldSpec] = []
    for k, (line, direction, angle) in enumerate(folds):
        fl = flange_lengths(cut, line)
        spec = plan_fold(mat, thickness, angle, line, direction, robot, tooling, table, fl, piece=piece_id, fold=k + 1,
                         dies=None if tooling is not None else (dies or DIE_SET), cut=cut)
        if joints and k in joints:
            spec = dataclasses.replace(spec, joint=joints[k])
        fold_specs.append(spec)
    if drill is None:
        holes: list[Pt] = []
        for a, b in joint_edges:
            holes += drill_row(a, b, stagger=stagger)
    else:
        holes = [tuple(map(float, h)) for h in drill]
    shortened = [(k + 1, -f.flat_correction_m) for k, f in enumerate(fold_specs) if (f.flat_correction_m or 0) < 0]
    try:
        cut, fold_specs, holes = flat_pattern(cut, fold_specs, holes)
    except FabricationError as exc:
        raise FabricationError(f"piece {piece_id}: {exc}") from None
    # the presses along each fold follow its line if the correction changed its length a little
    fold_specs = [dataclasses.replace(f, strokes=rescale_strokes(f.strokes, f.length_m or 0.0, math.dist(*f.line)))
                  if f.strokes and f.length_m and abs(math.dist(*f.line) - f.length_m) > 1e-9 else f
                  for f in fold_specs]
    poly = Polygon(cut)
    if not poly.is_valid or poly.area <= 0:
        raise FabricationError(f"piece {piece_id}: the flat pattern corrected for the bend allowance is not a "
                               f"simple polygon (folds too close together for their bend zones)")
    fold_specs_in_order = fold_specs
    fold_specs = fold_order(fold_specs)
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
            raise FabricationError(
                f"piece {piece_id}: drill hole of {d0 * 1e3:.1f} mm at ({h[0] * 1e3:.1f}, {h[1] * 1e3:.1f}) mm is "
                f"closer than {min_edge_distance(d0) * 1e3:.2f} mm to the cut edge (1.5 d0 + the cut tolerance)"
            )
    marks = [tuple(map(float, p)) for p in cut] + holes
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
    )
