"""The flat pattern: the sharp-fold cut outline corrected for each fold's bend allowance.

:func:`flat_pattern` takes a piece's cut outline, fold lines and drill holes in the piece
frame (m) as the form-finding gives them (faces meeting at sharp mid-surface fold lines) and
removes, along each fold segment, the strip that bending on the fold's inside radius takes
up (:func:`twin.fab.bending.flat_correction`), moving every part of the sheet, with its holes
and other folds, toward the fold line.  Used by :func:`twin.fab.piece.plan_piece`, which first
cuts a relief hole where fold lines meet on the outline (a fan apex, :mod:`twin.fab.relief`): the
lines then start apart on its notch, each fold's chord splits the panels of the fan cleanly, and
the parts' shifts compose fold by fold (across each fold its two faces come ``delta`` nearer,
nothing else moves relative to it).  Without the hole the shared end moved with one part and
the other lines crossed the first fold's line.
"""

from __future__ import annotations

import dataclasses
import math
from typing import Sequence

from twin.errors import FabricationError
from twin.records.fab import FoldSpec

__all__ = ["flat_pattern"]

Pt = tuple[float, float]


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
#: A fold end whose square stop crosses the outline: its continuation is probed this far (m) and
#: runs into a notch when the probe lies further outside the sheet than this angle's sine times
#: that (:func:`_into_notch`).
_GAP_PROBE = 1e-3
_GAP_ANGLE = math.radians(3.0)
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
    best, bi = math.inf, 0
    m = len(ring)
    for i in range(m):
        a, b = ring[i], ring[(i + 1) % m]
        dx, dy = b[0] - a[0], b[1] - a[1]
        ll = dx * dx + dy * dy
        lam = 0.0 if ll == 0 else min(1.0, max(0.0, ((q[0] - a[0]) * dx + (q[1] - a[1]) * dy) / ll))
        d = math.hypot(a[0] + lam * dx - q[0], a[1] + lam * dy - q[1])
        if d < best:
            best, bi = d, i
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

    def corrected(cont0, cont1):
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
        return out, off, len(out) >= 3 and res.is_valid and res.area > 0

    out, off, ok = corrected(cont0, cont1)
    if not ok and (cont0 or cont1):
        # an end in a notch whose side lies within _CONTINUE_ANGLE of the fold's continuation (a fan's
        # diagonal at the V between two joint flaps' chamfers): the square stop crossed the outline;
        # where the continuation leaves the sheet at once the strip is trimmed by the outline instead
        out, off, ok = corrected(*(c if not _into_notch(P, e, d) else []
                                   for c, e, d in ((cont0, E0, (-u[0], -u[1])), (cont1, E1, u))))
    if not ok:
        raise FabricationError("the flat pattern corrected for the bend allowance is not a simple polygon "
                               "(folds too close together for their bend zones, or a fold ending square "
                               "beside sheet that goes on: cut a bend relief there)")
    return out, Polygon(chain_m), Polygon(chain_p), off


def _into_notch(poly, e: Pt, out: Pt) -> bool:
    """Does the fold line's continuation ``out`` (unit) past its end ``e`` leave the sheet ``poly``
    (shapely) at once: :data:`_GAP_PROBE` on, further outside than :data:`_GAP_ANGLE` allows?"""
    from shapely.geometry import Point

    q = Point(e[0] + out[0] * _GAP_PROBE, e[1] + out[1] * _GAP_PROBE)
    return poly.distance(q) > _GAP_PROBE * math.sin(_GAP_ANGLE)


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
