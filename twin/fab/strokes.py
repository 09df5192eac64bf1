"""The strokes the robot presses along one fold, and the force of each.

The punch is one blade of fixed length ``b`` (the end effector's ``punch_tip`` edge, 120 mm,
:func:`twin.records.cell.punch_blade_length`).  The force of a press acts on the sheet under
the blade, ``F = C UTS l t^2 / V`` over that contact length ``l`` (:mod:`twin.fab.force`),
not over the whole fold; so the plan's force is the largest force of one press.

Layout of the presses (:func:`stroke_layout`), fold length ``L`` (positions along the fold line
from its first point):

1. **One press** when the fold is no longer than the blade and the robot can push the whole
   fold at once (``l_max >= L``, ``l_max = capacity / (F / L)``): the blade covers the fold and
   hangs past its ends by ``b - L`` in all.
2. **Two presses from the ends** when ``L <= 2 b`` and one press is not possible (longer than
   the blade, or too much force): each press bends the stretch from one end to the fold's
   middle, the blade hanging past that end over no sheet — a partial fold from each end, as
   with a short punch on a press brake.  Contact ``L / 2`` each.
3. **More presses** when ``L > 2 b``: ``n = ceil(L / b)`` equal stretches ``L / n``; the two at
   the ends hang the blade past the fold's ends (contact ``L / n``), the ones between lie
   under the whole blade (contact ``b``: the blade also presses its neighbours' stretches,
   already bent or not, and re-bending costs the same plastic moment), so the hardest press
   is the blade's length.  Fewer or shorter presses than that do not exist with one blade:
   only at a fold's ends can the blade hang past the sheet.

The blade can hang past an end only where no sheet lies on the fold line's extension
(:func:`free_overhang`: the extension outside the cut outline shrunk by ``SHEET_CLEARANCE``).
Where the sheet continues past an end (a junction with a collinear line, an outline that comes
back), the blade's reach past that end is limited; a fold shorter than the blade between two
such ends cannot be pressed without pressing the sheet beyond it: its press then shows the
extra ``contact_m`` and :func:`blade_beyond_fold` reports it (the plan makes such a fold manual).

Approximations: the force is per contact length as if each press were a full-length fold of
that length.  Not modelled: the force to drag the stretch not yet bent along (small for a
narrow lap flap, which bends out of the way; for the wide faces of a corrugation fold the
faces must twist elastically over the transition between a bent and an unbent stretch — at
the canopy's shallow angles a small extra, but unquantified here), and the angle in the short
transition zones where two presses meet.  The twin's rehearsal is the place to check both
(press the plan's strokes, not the whole fold at once).
"""

from __future__ import annotations

import math
from typing import Sequence

from twin.records.fab import Stroke

__all__ = ["SHEET_CLEARANCE", "free_overhang", "stroke_layout", "plan_strokes", "blade_beyond_fold",
           "max_stroke_force", "rescale_strokes"]

#: The blade must clear the sheet past a fold's end by this much across the line (m): the
#: punch nose radius (1 mm) is larger, but the outline there is the cut edge (a 0.2 mm margin
#: keeps the fold's own end point, on the outline, from counting as sheet).
SHEET_CLEARANCE = 2e-4


def free_overhang(cut: Sequence[tuple[float, float]] | None, line, blade: float) -> tuple[float, float]:
    """``(o0, o1)``: how far (m, at most ``blade``) the blade may hang past the fold's first and
    second end along the line without touching the sheet ``cut`` (piece frame, m).  ``cut``
    ``None``: no sheet past either end (``(blade, blade)``)."""
    if cut is None:
        return (blade, blade)
    from shapely.geometry import LineString, Polygon

    (x0, y0), (x1, y1) = line
    L = math.hypot(x1 - x0, y1 - y0)
    if L <= 0:
        return (blade, blade)
    ux, uy = (x1 - x0) / L, (y1 - y0) / L
    inner = Polygon(cut).buffer(-SHEET_CLEARANCE)
    out = []
    for (px, py), sx in (((x0, y0), -1.0), ((x1, y1), 1.0)):
        e = 1e-4
        seg = LineString([(px + sx * e * ux, py + sx * e * uy), (px + sx * blade * ux, py + sx * blade * uy)])
        hit = inner.intersection(seg)
        if hit.is_empty:
            out.append(blade)
            continue
        d = min(abs((cx - px) * ux + (cy - py) * uy) for g in getattr(hit, "geoms", [hit]) for cx, cy in g.coords)
        out.append(max(0.0, min(blade, d)))
    return (out[0], out[1])


def stroke_layout(length: float, blade: float, max_contact: float = math.inf,
                  overhang: tuple[float, float] = (math.inf, math.inf)) -> list[tuple[float, float, float, float]]:
    """The presses of a fold of ``length`` (module docstring): ``[(s0, s1, blade_s0, blade_s1)]`` (m
    along the line).  ``max_contact``: the longest stretch the robot can push at once (m);
    ``overhang``: how far the blade may hang past each end (:func:`free_overhang`)."""
    L, b = float(length), float(blade)
    o0, o1 = (min(b, max(0.0, o)) for o in overhang)

    def one() -> list[tuple[float, float, float, float]]:
        # centred, shifted as far as the overhangs allow (if they allow b - L in all)
        hang = b - L
        a0 = min(o0, max(hang / 2, hang - o1))
        return [(0.0, L, -a0, L + (b - L - a0))]

    if L <= b and L <= max_contact:
        return one()
    if L <= 2 * b:
        # two presses from the ends; a press hangs the blade past its end by at most o, so its
        # stretch is at least b - o; split as evenly as that allows
        # (the first press bends 0..c0 with the blade at c0 - b..c0, the second c0..L with it at c0..c0 + b)
        lo = max(b - o0, L - b, 0.0)
        hi = min(b, L - (b - o1), L)
        c0 = min(max(L / 2, lo), hi) if lo <= hi else 0.5 * (lo + hi)
        return [(0.0, c0, c0 - b, c0), (c0, L, c0, c0 + b)]
    n = math.ceil(L / b)
    h = L / n
    out = []
    for i in range(n):
        s0, s1 = i * h, (i + 1) * h
        if i == 0:
            out.append((s0, s1, s1 - b if b - h <= o0 else -o0, s1 if b - h <= o0 else b - o0))
        elif i == n - 1:
            out.append((s0, s1, s0 if b - h <= o1 else L + o1 - b, s0 + b if b - h <= o1 else L + o1))
        else:
            mid = 0.5 * (s0 + s1)
            out.append((s0, s1, mid - b / 2, mid + b / 2))
    return out


def plan_strokes(length: float, blade: float, force_per_m: float, capacity_N: float = math.inf,
                 overhang: tuple[float, float] = (math.inf, math.inf)) -> tuple[Stroke, ...]:
    """The :class:`~twin.records.fab.Stroke` records of a fold: :func:`stroke_layout` with the
    robot's longest pushable stretch ``capacity_N / force_per_m``, each press's contact (the
    blade over the fold, plus any sheet it reaches past an end beyond the free ``overhang``) and
    force ``force_per_m * contact`` (N)."""
    L = float(length)
    o0, o1 = overhang
    lmax = capacity_N / force_per_m if force_per_m > 0 else math.inf
    out = []
    for s0, s1, b0, b1 in stroke_layout(L, blade, lmax, overhang):
        contact = min(b1, L) - max(b0, 0.0) + max(0.0, -b0 - o0) + max(0.0, b1 - L - o1)
        out.append(Stroke(s0_m=float(s0), s1_m=float(s1), blade_s0_m=float(b0), blade_s1_m=float(b1),
                          contact_m=float(contact), force_N=float(force_per_m * contact)))
    return tuple(out)


def blade_beyond_fold(strokes: Sequence[Stroke], length: float, overhang: tuple[float, float]) -> float:
    """How far (m) the blade of any press reaches past a fold's end onto sheet (0: never)."""
    o0, o1 = overhang
    return max((max(0.0, -s.blade_s0_m - o0, s.blade_s1_m - length - o1) for s in strokes), default=0.0)


def max_stroke_force(strokes: Sequence[Stroke]) -> float:
    """The hardest press's force (N)."""
    return max((s.force_N for s in strokes), default=0.0)


def rescale_strokes(strokes: Sequence[Stroke], old_length: float, new_length: float) -> tuple[Stroke, ...]:
    """The presses of a fold whose line changed length slightly (the flat-pattern correction):
    positions scaled to the new length about the line's first point, blade length and forces kept."""
    if not strokes or old_length <= 0 or abs(new_length - old_length) < 1e-12:
        return tuple(strokes)
    k = new_length / old_length
    out = []
    for s in strokes:
        half = 0.5 * (s.blade_s1_m - s.blade_s0_m)
        c = 0.5 * (s.blade_s0_m + s.blade_s1_m) * k
        out.append(Stroke(s0_m=s.s0_m * k, s1_m=s.s1_m * k, blade_s0_m=c - half, blade_s1_m=c + half,
                          contact_m=s.contact_m, force_N=s.force_N))
    return tuple(out)
