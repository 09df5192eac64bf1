"""Fans of fold lines meeting on the outline: the relief hole at the apex, and the die's clearance.

A branch transition splits a face into a fan: two or more fold lines end at one point P on the
piece's outline (the apex; piece frame, m); so do a twist fold (a warped face's diagonal, corner
to corner) and the staggering fold ending at that corner, and a staggering fold between two twist
folds' corners ends at two apexes (it starts on both notches, its clearance checked at each).
P is on the outline, so the panels around it form an open chain: every fold of the fan bends on
its own (no closure condition as at an interior vertex), and the flat-pattern correction of
:mod:`twin.fab.flat` composes exactly, fold by fold.
What does not work is the sheet at P itself:

* **Bend zones overlap at the apex.**  A fold bends the strip ``|s| <= BA / 2`` about its line
  (``BA = theta (Ri + K t)``, the loaded angle's).  Near P the strips of the fan's folds overlap;
  there the sheet would have to bend about two axes at once (a doubly curved patch: stretch,
  buckle or tear), and the flat-pattern strips of neighbouring folds cross, so the corrected
  fold lines would cross too.  Sheet-metal practice drills a relief hole where bend lines meet;
  here a hole of diameter :func:`relief_diameter` centred on P: it removes every pair's overlap
  (the farthest point of any two zones' overlap from P) plus :data:`twin.fab.piece.CUT_TOLERANCE`
  for where the fold lands on the die, at least ``2 t``, rounded up to a :data:`RELIEF_STEP`
  drill.  Its centre is centre-punched and drilled like a bolt hole; the outline is then sheared
  through it (a half-round notch).  The fold lines start at the notch (:func:`cut_reliefs`).
* **Panels bent before hang onto the die near the apex.**  A fold is pressed with its faces flat
  on the die's shoulders; a panel across another fan fold made earlier in the *other* direction
  (before the turn-over) hangs below the shoulder plane (:func:`apex_clearance`).  Near P such a
  panel lies over the die's top (the shoulders and the jaws, ``V/2 + JAW_WIDTH`` each side of
  the axis), sagging by its distance from its fold line times ``sin(theta)``: it rests on a
  shoulder's crest up to ``V/2 cot(alpha)`` from the apex (``alpha`` the angle between the
  lines), and on a jaw where it sags more than the jaw lies low (``Rd``).  The cell's die is one
  500 mm block, so such a fold cannot be laid on it flat: :func:`twin.fab.piece.plan_piece`
  marks it manual (the operator presses it with a die section that stops that far short of
  the apex).  Earlier folds of the *same* direction lift their panels toward the punch, beside
  the blade only within about the relief's radius: no conflict.  With a fan of both directions
  no order avoids it (each fold made after the turn-over has a neighbour made before); the plan
  takes the direction order that leaves the robot more folds (:func:`twin.fab.piece.fold_order`).

Both grow with the die: the relief with Ri (0.16 V), the blocked length with V/2.  A fan's folds
the robot cannot push anyway go on the widest die by the die rule; where that fails the piece
(the relief takes a joint's bolt holes, a hole lies in a wide bend zone), plan_piece puts them on
the narrowest die that fits (U20's relief is about a quarter of U80's).

Measured (1 mm steel, 0.4 x 1.0 m, transverse 10 deg mountain at y = 0.6, diagonals 15 deg valley
and 20 deg mountain from its end): every fold manual on U80 (force; the 566 mm diagonal is longer
than the die), relief 29 mm, the mountain folds blocked 39 and 118 mm from the apex (sag up to
12.8 and 17.2 mm); the twin folds the fan within 0.2 deg, and with every panel touching the die
the sagging panel props the sheet (the 10 deg fold loaded 15.5 deg, tests/sim/test_sim_fan_folds.py).
"""

from __future__ import annotations

import math
from typing import Collection, Sequence

from twin.errors import FabricationError

__all__ = ["RELIEF_STEP", "JAW_WIDTH", "notch_radius", "fan_apexes", "band", "relief_diameter", "cut_reliefs",
           "apex_clearance"]

Pt = tuple[float, float]

#: Relief-hole diameters are rounded up to this drill step (m).
RELIEF_STEP = 0.0005
#: Width of the die's top beside each shoulder (m): the jaw of models/air_bending_die (README).
JAW_WIDTH = 0.03
#: Fold-line ends this close (m) are one point; an apex this close to the outline is on it.
_SHARED = 1e-6
#: Quarter-circle segments of a relief's polygon in the cut (:func:`notch_radius`).
_QUAD = 8
#: A panel sagging less than this below the shoulder plane (m) rests on the die as flat sheet.
_SAG_TOL = 2e-4


def notch_radius(d: float) -> float:
    """Corner radius (m) of the polygon standing for a relief hole of diameter ``d`` in the cut:
    a 32-gon round the hole (its sides touch it), so the cut keeps no sheet the drill removes."""
    return d / 2.0 / math.cos(math.pi / (4 * _QUAD))


def _ends(line) -> tuple[Pt, Pt]:
    (x0, y0), (x1, y1) = line
    return (float(x0), float(y0)), (float(x1), float(y1))


def fan_apexes(cut: Sequence[Pt], lines: Sequence[tuple[Pt, Pt]], flaps: Collection[int] = ()
               ) -> list[tuple[Pt, tuple[int, ...], tuple[int, ...]]]:
    """``[(apex, fan folds, flap folds)]``: points on the outline ``cut`` (n, 2) where two or more
    of the body fold ``lines`` end together (within 1 um), in the order first met, with the indices
    into ``lines`` of those folds and of the joint flaps' folds that end there too.  ``flaps``: the
    indices of the joint flaps' folds, which make no fan (a flap's fold alone, or flaps' folds
    meeting one body fold at a corner: the flat pattern's square strip ends do there)."""
    from shapely.geometry import Point, Polygon

    ring = Polygon(cut).exterior
    out: list[tuple[Pt, list[int]]] = []
    for k, line in enumerate(lines):
        if k in flaps:
            continue
        for e in _ends(line):
            for p, ks in out:
                if math.dist(p, e) <= _SHARED:
                    if k not in ks:
                        ks.append(k)
                    break
            else:
                out.append((e, [k]))

    def ending(p):  # the flaps' folds that end at p
        return tuple(k for k in sorted(flaps) if min(math.dist(p, e) for e in _ends(lines[k])) <= _SHARED)

    return [(p, tuple(ks), ending(p)) for p, ks in out if len(ks) >= 2 and ring.distance(Point(p)) <= _SHARED]


def _ray(apex: Pt, line) -> tuple[Pt, float]:
    """Unit direction from ``apex`` along ``line`` (away from it) and the line's length."""
    a, b = _ends(line)
    far = b if math.dist(a, apex) <= math.dist(b, apex) else a
    L = math.dist(apex, far)
    return ((far[0] - apex[0]) / L, (far[1] - apex[1]) / L), L


def band(a: Pt, b: Pt, n: Pt, s0: float, s1: float):
    """The quadrilateral (shapely, counter-clockwise for ``s0 < s1`` and ``n`` the left normal of
    a->b) swept by the segment ``a``-``b`` moved from ``s0`` to ``s1`` (m) along the unit vector
    ``n``: corners ``a + s0 n, b + s0 n, b + s1 n, a + s1 n``.  A fold's bend zone (``s1 = -s0``
    about its line); the sheet beside a line out to a far ``s1``."""
    from shapely.geometry import Polygon

    return Polygon([(a[0] + n[0] * s0, a[1] + n[1] * s0), (b[0] + n[0] * s0, b[1] + n[1] * s0),
                    (b[0] + n[0] * s1, b[1] + n[1] * s1), (a[0] + n[0] * s1, a[1] + n[1] * s1)])


def _zone(apex: Pt, u: Pt, L: float, b: float):
    """The bend zone of a fan fold: the strip ``|s| <= b`` from the apex along ``u`` (:func:`band`)."""
    return band(apex, (apex[0] + u[0] * L, apex[1] + u[1] * L), (-u[1], u[0]), -b, b)


def relief_diameter(apex: Pt, lines: Sequence[tuple[Pt, Pt]], half_widths: Sequence[float], thickness: float,
                    tolerance: float) -> float:
    """Diameter (m) of the relief hole at ``apex`` for the fan ``lines`` with bend-zone half
    widths ``half_widths`` (``BA / 2`` each, m): twice the farthest point of any two zones'
    overlap from the apex plus ``tolerance``, at least ``2 thickness``, rounded up to
    :data:`RELIEF_STEP` (module docstring)."""
    zones = []
    for line, b in zip(lines, half_widths):
        u, L = _ray(apex, line)
        zones.append(_zone(apex, u, L, b))
    reach = 0.0
    for i in range(len(zones)):
        for j in range(i + 1, len(zones)):
            ov = zones[i].intersection(zones[j])
            for g in getattr(ov, "geoms", [ov]):
                if g.geom_type == "Polygon" and not g.is_empty:
                    reach = max(reach, max(math.dist(apex, q) for q in g.exterior.coords))
    d = max(2.0 * (reach + tolerance), 2.0 * thickness)
    return math.ceil(d / RELIEF_STEP - 1e-9) * RELIEF_STEP


def cut_reliefs(cut: Sequence[Pt], lines: Sequence[tuple[Pt, Pt]], reliefs: Sequence[tuple[Pt, float]],
                piece: str = "?") -> tuple[list[Pt], list[tuple[Pt, Pt]]]:
    """``(cut, lines)`` with a hole of diameter ``d`` cut at each ``(apex, d)`` of ``reliefs``
    (the outline goes round it: a half-round notch, :func:`notch_radius`) and every fold line that ends at an
    apex starting on the notch instead (its direction kept; a line between two apexes on both notches).

    Raises:
        FabricationError: a relief that cuts the piece in two or swallows a fold line.
    """
    from shapely.geometry import LineString, Point, Polygon
    from shapely.geometry.polygon import orient

    poly = Polygon(cut)
    for apex, d in reliefs:
        poly = poly.difference(Point(apex).buffer(notch_radius(d), quad_segs=_QUAD))
        if poly.geom_type != "Polygon" or poly.is_empty:
            raise FabricationError(f"piece {piece}: the {d * 1e3:.1f} mm relief hole at ({apex[0] * 1e3:.1f}, "
                                   f"{apex[1] * 1e3:.1f}) mm cuts the piece apart; the fan's faces are too narrow "
                                   f"for their bend zones")
    poly = orient(poly, 1.0)
    out = []
    for k, line in enumerate(lines):
        a, b = _ends(line)
        at = [next(((p, d) for p, d in reliefs if math.dist(p, e) <= _SHARED), None) for e in (a, b)]
        if at == [None, None]:
            out.append((a, b))
            continue
        inter = poly.intersection(LineString([a, b]))
        segs = [g for g in getattr(inter, "geoms", [inter]) if g.geom_type == "LineString" and g.length > 0]
        # the line's stretch in the sheet: the one reaching its free end; between two apexes (a fold
        # from one fan to another, e.g. a staggering fold between two twist folds' corners) the longest
        free = [Point(e) for e, r in zip((a, b), at) if r is None]
        seg = None if not segs else (min(segs, key=lambda g: g.distance(free[0])) if free
                                     else max(segs, key=lambda g: g.length))
        if seg is None or (free and seg.distance(free[0]) > 1e-9):
            apex, d = at[0] or at[1]
            raise FabricationError(f"piece {piece}: fold {k + 1} lies inside the {d * 1e3:.1f} mm relief hole at "
                                   f"its apex ({apex[0] * 1e3:.1f}, {apex[1] * 1e3:.1f}) mm")
        qa, qb = sorted(((float(x), float(y)) for x, y in (seg.coords[0], seg.coords[-1])),
                        key=lambda q: math.dist(q, a))
        out.append((qa if at[0] else a, qb if at[1] else b))
    return [(float(x), float(y)) for x, y in poly.exterior.coords[:-1]], out


def apex_clearance(cut: Sequence[Pt], apex: Pt, folds: Sequence, k: int, done: Sequence[int],
                   die) -> tuple[float, float, int] | None:
    """Does a panel bent before hang onto the die when fan fold ``k`` (index into ``folds``,
    :class:`~twin.records.fab.FoldSpec`) is laid on it (module docstring)?

    ``done``: the fan folds at ``apex`` already made; ``die``: the fold's
    :class:`~twin.records.fab.Tooling`.  The die's top as the sheet meets it: the shoulders'
    crests ``V/2`` off the axis (the sheet's plane), the jaws beyond them ``Rd`` lower, out to
    ``V/2 + JAW_WIDTH``.  Returns ``(length from the apex along fold k over which a panel touches
    them, its deepest sag below the shoulders there m, the earlier fold j whose panel it is)`` or
    ``None``.  First order: each earlier fold's far side (from fold k) turned by its own angle alone.
    """
    from shapely.geometry import LineString, Polygon

    fk = folds[k]
    u, L = _ray(apex, fk.line)
    hv, rd = die.die_v / 2.0, die.die_shoulder_radius
    n = (-u[1], u[0])
    crests = [LineString([(apex[0] + sg * hv * n[0], apex[1] + sg * hv * n[1]),
                          (apex[0] + u[0] * L + sg * hv * n[0], apex[1] + u[1] * L + sg * hv * n[1])])
              for sg in (1.0, -1.0)]
    jaws = _zone(apex, u, L, hv + JAW_WIDTH).difference(_zone(apex, u, L, hv + rd))
    sheet = Polygon(cut).buffer(0)
    worst = None
    for j in done:
        fj = folds[j]
        if j == k or fj.direction == fk.direction:
            continue  # made the same way up: its panel rises toward the punch side, off the die
        v, Lj = _ray(apex, fj.line)
        nv = (-v[1], v[0])
        side = 1.0 if (u[0] * nv[0] + u[1] * nv[1]) < 0 else -1.0  # the far side of j from k
        big = 10.0 * (L + Lj)
        sin_j = math.sin(fj.target_angle_rad)

        def sagging(depth):  # the far side where the panel sags more than ``depth`` below the sheet's plane
            o = (apex[0] + side * nv[0] * depth / sin_j, apex[1] + side * nv[1] * depth / sin_j)
            return band((o[0] - v[0] * big, o[1] - v[1] * big), (o[0] + v[0] * big, o[1] + v[1] * big),
                        (side * nv[0], side * nv[1]), 0.0, big)

        hits = [sheet.intersection(sagging(_SAG_TOL)).intersection(c) for c in crests]
        hits.append(sheet.intersection(sagging(rd + _SAG_TOL)).intersection(jaws))
        pts = [q for h in hits for g in getattr(h, "geoms", [h]) if not g.is_empty
               for q in (g.exterior.coords if g.geom_type == "Polygon" else g.coords)]
        if not pts:
            continue
        t_max = max((q[0] - apex[0]) * u[0] + (q[1] - apex[1]) * u[1] for q in pts)
        sag = max(side * ((q[0] - apex[0]) * nv[0] + (q[1] - apex[1]) * nv[1]) * sin_j for q in pts)
        if worst is None or t_max > worst[0]:
            worst = (t_max, sag, j)
    return worst
