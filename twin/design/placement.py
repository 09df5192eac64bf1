"""Placement rules of the grouping search: stock as candidate arrays, and what fits a slot.

The grid (from :mod:`twin.design.analysis`): strips left to right across the span, two per
corrugation (mirrored flanks); each strip is filled from the span start (``t = 0``) with
pieces whose main axis runs along the strip.  The rules, all in :func:`slot_options`:

* **width** — a piece's width at both placed ends matches the strip's required width there,
  at most ``tol_w`` narrower and at most ``width_trim`` wider (cut down); the required width
  is for the *piece's own* fold depth (:func:`twin.design.analysis.piece_depth_factor`:
  E·t·h² kept equal), so thin or soft sheets need wider strips (material-aware folding);
* **staggering** — strip 0 takes pieces at their own length; every later strip is
  staggered against its left neighbour: its k-th piece ends so that its joint (the lap
  centre, ``end - overlap/2``) lies on the mid-point of the neighbour's (k + delta)-th piece
  (delta in {0, 1}, chosen by the strip's first piece), at most ``tol_l`` short of it, or is
  trimmed (by at most ``max_trim``) to end exactly there.  Joints never meet in a cross;
  each neighbour joint inside a piece becomes one of its fold lines (:func:`fold_stations`);
* **lanes** — a flank too wide for the stock is built from several strips side by side
  (``StripSpec.lanes``; flat lengthwise seams between them), each needing its share of the
  flank's width; the lanes stagger against each other like any neighbouring strips;
* **end of strip** — the last piece reaches the strip end and is trimmed there; a strip
  ends when the neighbour's next mid-point lies within ``min_len`` of the end;
* **long side** — on a curved arc the ridge edge is longer than the valley edge: a piece
  whose long sides differ by more than ``tol_l / 2`` must have its longer side where the
  strip wants it; **mirroring** (turning the sheet over) may fix that (``allow_mirror``);
* **use** — every piece at most once; a partitionable piece may instead give two
  fragments (halves along its main axis), each used at most once.

Domain reduction: every (piece, orientation) option is sorted by its start width once;
:func:`slot_options` cuts the window ``required - tol_w .. required + width_trim`` out with
a binary search before filtering.  Objective of a layout (the CP-SAT reference minimises it
too): consumed stock area weighted by type, ``sum area_i (1 + TYPE_COST[type_i])`` (m^2).
"""

from __future__ import annotations

from bisect import bisect_right
from dataclasses import dataclass
from typing import Sequence

import numpy as np

try:  # np.interp's own compiled kernel: the same values, without its per-call Python checks
    from numpy._core.multiarray import interp as _interp
except ImportError:  # pragma: no cover - older numpy
    _interp = np.interp

from twin.records.design import DesignScene, GroupingParams, Layout, StripSpec
from twin.records.stock import PIECE_TYPES, Classification, Piece

__all__ = ["Candidates", "Rules", "build_candidates", "rules_for", "slot_options", "fold_stations",
           "layout_cost", "check_layout", "TYPE_COST", "INDEXED", "SKEW_MAX"]


TYPE_COST = (0.0, 0.2, 0.5, 1.0)
#: Domain reduction by the width index; ``False`` scans every option (the benchmark's baseline).
INDEXED = True
_ORIENTS = ((0, 0), (1, 0), (0, 1), (1, 1))  # (rotated, mirrored)


@dataclass
class Candidates:
    """Stock as arrays (one row per whole piece or fragment), in the placed-frame terms.

    Shapes ``(C,)`` unless noted.  ``quad``: (C, 4, 2) piece-frame corners in canonical order
    (start-left, start-right, end-right, end-left) along the main axis, of the inscribed quad
    with strongly oblique ends cut back (:func:`_square_ends`); ``w0/w1`` end widths,
    ``sl/sr`` left/right long-side lengths, ``length`` along the main axis (m); ``area``: the
    consumed stock area (outline area, halved for a fragment) (m^2); ``stiff``: E·t (N/m);
    ``depth_f``: fold-depth factor; ``frag``: -1 whole, else fragment index of ``nfrag``.
    """

    keys: list[str]
    piece_ids: list[str]
    pidx: np.ndarray
    frag: np.ndarray
    quad: np.ndarray
    w0: np.ndarray
    w1: np.ndarray
    sl: np.ndarray
    sr: np.ndarray
    length: np.ndarray
    area: np.ndarray
    type_rank: np.ndarray
    metal: list[str]
    metal_code: np.ndarray
    thickness: np.ndarray
    stiff: np.ndarray
    depth_f: np.ndarray
    cost: np.ndarray
    outlines: list
    n_pieces: int

    def __len__(self) -> int:
        return len(self.keys)


def _canonical_quad(c: Classification) -> np.ndarray:
    """Inscribed quad corners as (start-left, start-right, end-right, end-left) along the main axis."""
    q = np.asarray(c.inscribed_quad, dtype=float)
    ax = np.asarray(c.main_axis, dtype=float)
    ax = ax / np.linalg.norm(ax)
    perp = np.array([ax[1], -ax[0]])  # x' across (to the right of the axis), y' along it
    y = q @ ax
    x = q @ perp
    order = np.argsort(y, kind="stable")
    lo, hi = order[:2], order[2:]
    sl, sr = (lo[0], lo[1]) if x[lo[0]] <= x[lo[1]] else (lo[1], lo[0])
    el, er = (hi[0], hi[1]) if x[hi[0]] <= x[hi[1]] else (hi[1], hi[0])
    return _square_ends(q[[sl, sr, er, el]], ax)


#: Largest along-axis offset between the two corners of a piece's end that is placed as is (m).
SKEW_MAX = 0.10


def _square_ends(q: np.ndarray, ax: np.ndarray, skew_max: float = SKEW_MAX) -> np.ndarray:
    """A canonical quad (4, 2) with its oblique ends cut back to at most ``skew_max`` (m).

    The strips' joints are square to them; the form-finding absorbs slightly oblique ends,
    but a strongly oblique one (a trapezoid whose parallel sides run along its axis, a
    parallelogram) it would have to shear into the strip, out of the piece's outline.  So
    at each end the side whose corner sticks out by more than ``skew_max`` along the main
    axis ``ax`` is cut where the skew is ``skew_max``; the cut part is offcut.
    """
    q = np.array(q, dtype=float)
    y = q @ ax

    def at(a: np.ndarray, b: np.ndarray, yy: float) -> np.ndarray:
        da = float((b - a) @ ax)
        return a if abs(da) < 1e-12 else a + (yy - float(a @ ax)) / da * (b - a)

    if y[1] - y[0] > skew_max:  # start: the left corner sticks out backwards
        q[0] = at(q[0], q[3], y[1] - skew_max)
    elif y[0] - y[1] > skew_max:
        q[1] = at(q[1], q[2], y[0] - skew_max)
    if y[2] - y[3] > skew_max:  # end: the right corner sticks out forwards
        q[2] = at(q[1], q[2], y[3] + skew_max)
    elif y[3] - y[2] > skew_max:
        q[3] = at(q[0], q[3], y[2] + skew_max)
    return q


def build_candidates(pieces: Sequence[Piece], classifications: Sequence[Classification] | None = None,
                     allow_partition: bool = True) -> Candidates:
    """Candidates from stock pieces (classified here when ``classifications`` is None)."""
    from twin.design.analysis import piece_depth_factor
    from twin.stock.materials import get_material

    if classifications is None:
        from twin.stock.classify import classify_many

        classifications = classify_many(list(pieces))
    rows: dict[str, list] = {k: [] for k in ("keys", "ids", "pidx", "frag", "quad", "area", "type", "metal",
                                              "thick", "stiff", "f", "outline")}
    for i, (p, c) in enumerate(zip(pieces, classifications)):
        if p.thickness is None or p.metal not in ("galvanized_steel", "stainless_steel", "aluminium", "copper"):
            try:
                mat = get_material(p.metal)
            except Exception:
                continue  # unknown metal/thickness: cannot be designed with yet
            if p.thickness is None:
                continue
        else:
            mat = get_material(p.metal)
        q = _canonical_quad(c)
        rank = PIECE_TYPES.index(c.type) if c.type in PIECE_TYPES else 3
        stiff = mat.youngs_modulus * p.thickness
        f = piece_depth_factor(mat.youngs_modulus, p.thickness)
        parts = [(-1, q, c.area)]
        if allow_partition and c.partitionable:
            ml, mr = 0.5 * (q[0] + q[3]), 0.5 * (q[1] + q[2])
            parts.append((0, np.array([q[0], q[1], mr, ml]), 0.5 * c.area))
            parts.append((1, np.array([ml, mr, q[2], q[3]]), 0.5 * c.area))
        for k, qq, ar in parts:
            rows["keys"].append(p.id if k < 0 else f"{p.id}#{k + 1}/2")
            rows["ids"].append(p.id)
            rows["pidx"].append(i)
            rows["frag"].append(k)
            rows["quad"].append(qq)
            rows["area"].append(ar)
            rows["type"].append(rank)
            rows["metal"].append(p.metal)
            rows["thick"].append(p.thickness)
            rows["stiff"].append(stiff)
            rows["f"].append(f)
            rows["outline"].append(p.outline)
    quad = np.asarray(rows["quad"], dtype=float).reshape(-1, 4, 2)
    w0 = np.linalg.norm(quad[:, 1] - quad[:, 0], axis=1)
    w1 = np.linalg.norm(quad[:, 2] - quad[:, 3], axis=1)
    sl = np.linalg.norm(quad[:, 3] - quad[:, 0], axis=1)
    sr = np.linalg.norm(quad[:, 2] - quad[:, 1], axis=1)
    metals = sorted(set(rows["metal"]))
    tr = np.asarray(rows["type"], dtype=int)
    area = np.asarray(rows["area"], dtype=float)
    return Candidates(
        keys=rows["keys"], piece_ids=rows["ids"], pidx=np.asarray(rows["pidx"], dtype=int),
        frag=np.asarray(rows["frag"], dtype=int), quad=quad, w0=w0, w1=w1, sl=sl, sr=sr,
        length=0.5 * (sl + sr), area=area, type_rank=tr, metal=rows["metal"],
        metal_code=np.asarray([metals.index(m) for m in rows["metal"]], dtype=int),
        thickness=np.asarray(rows["thick"], dtype=float), stiff=np.asarray(rows["stiff"], dtype=float),
        depth_f=np.asarray(rows["f"], dtype=float), cost=area * (1.0 + np.asarray(TYPE_COST)[tr]),
        outlines=rows["outline"], n_pieces=len(pieces),
    )


@dataclass
class Rules:
    """Tolerances and switches shared by the heuristic and the CP-SAT reference (m)."""

    tol_w: float
    tol_l: float
    overlap: float
    min_len: float = 0.15
    min_fold_gap: float = 0.015
    max_trim: float = 0.25
    width_trim: float = 0.08
    allow_mirror: bool = True
    cantilever: bool = False
    stiff_at_support: bool = False


def rules_for(scene: DesignScene, params: GroupingParams, cantilever: bool) -> Rules:
    tol = scene.tolerances
    return Rules(
        tol_w=params.width_tol if params.width_tol > 0 else tol.width, min_len=params.min_length,
        min_fold_gap=params.min_fold_gap,
        max_trim=params.max_trim, width_trim=params.width_trim,
        tol_l=params.length_tol if params.length_tol > 0 else tol.length,
        overlap=params.overlap if params.overlap >= 0 else tol.overlap,
        allow_mirror=params.allow_mirror, cantilever=cantilever,
        stiff_at_support=scene.support_rule == "stiff_at_support",
    )


class _Options:
    """Every (candidate, orientation) pair, the domain-reduction index.

    Options are grouped by fold-depth factor (metal and gauge: one required width per group
    at a station) and sorted by start width inside each group; ``key = group * 10 + w0``
    is one sorted array, so one binary search per group bound cuts every group's window.
    """

    def __init__(self, cand: Candidates, allow_mirror: bool):
        orients = [o for o in _ORIENTS if allow_mirror or o[1] == 0]
        C = len(cand)
        ci = np.concatenate([np.arange(C)] * len(orients))
        rot = np.concatenate([np.full(C, o[0]) for o in orients])
        mir = np.concatenate([np.full(C, o[1]) for o in orients])
        w0 = np.where(rot == 0, cand.w0[ci], cand.w1[ci])
        w1 = np.where(rot == 0, cand.w1[ci], cand.w0[ci])
        left = np.where((rot ^ mir) == 0, cand.sl[ci], cand.sr[ci])
        right = np.where((rot ^ mir) == 0, cand.sr[ci], cand.sl[ci])
        fr = np.round(cand.depth_f[ci], 9)
        self.groups = np.unique(fr)
        self.base = np.arange(len(self.groups)) * 10.0
        g = np.searchsorted(self.groups, fr)
        order = np.lexsort((w0, g))
        self.key = (g * 10.0 + w0)[order]
        self.ci, self.rot, self.mir = ci[order], rot[order], mir[order]
        self.w0, self.w1 = w0[order], w1[order]
        self.dw = self.w1 - self.w0
        self.asym = (left - right)[order]  # > 0: the left long side is longer
        self.L = cand.length[self.ci]
        self.f = cand.depth_f[self.ci]
        self.fmin = float(self.f.min()) if self.f.size else 1.0
        self.fmax = float(self.f.max()) if self.f.size else 1.0


def _req(spec_arr: tuple[np.ndarray, np.ndarray, np.ndarray], t, f) -> np.ndarray:
    """Required flank width at stations ``t`` for depth factors ``f`` (m)."""
    st, half2, h = spec_arr
    return np.sqrt(np.interp(t, st, half2) + (np.interp(t, st, h) * f) ** 2)


class _SpecArrays(tuple):
    """``(stations, half2, rise)`` arrays, plus the same as lists for scalar look-ups."""

    lists: tuple[list, list, list]

    def at(self, t: float) -> tuple[float, float]:
        """``(half2, rise)`` at one station ``t``: ``np.interp``'s arithmetic, without its
        per-call overhead (the search asks this at every node)."""
        st, h2, hh = self.lists
        if t <= st[0]:
            return h2[0], hh[0]
        if t >= st[-1]:
            return h2[-1], hh[-1]
        j = bisect_right(st, t) - 1
        dx = st[j + 1] - st[j]
        return ((h2[j + 1] - h2[j]) / dx * (t - st[j]) + h2[j], (hh[j + 1] - hh[j]) / dx * (t - st[j]) + hh[j])


def _spec_arrays(spec: StripSpec) -> _SpecArrays:
    """``(stations, half2, rise)``: the squared across-surface width and the rise over the
    strip (its lane's share ``depth / lanes`` of the corrugation depth) per station, so that
    a piece of depth factor ``f`` needs ``sqrt(half2 + (rise f)^2)`` (:func:`_req`)."""
    st = np.asarray(spec.stations)
    w = np.asarray(spec.widths)
    h = np.asarray(spec.depths) / max(getattr(spec, "lanes", 1), 1)
    out = _SpecArrays((st, np.maximum(w * w - h * h, 0.0), h))
    out.lists = tuple(a.tolist() for a in out)
    return out


def slot_options(opts: _Options, spec: StripSpec, sarr, t: float, mode: str, target: float,
                 rules: Rules, avail: np.ndarray, end: float | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Options that fit the slot starting at ``t``: indices into ``opts`` and placed lengths.

    ``mode`` is ``"free"`` (no left neighbour: own length, or the last piece), ``"stagger"``
    (the lap centre at ``target``, the neighbour's mid-point, within ``tol_l`` below it, or
    trimmed onto it) or ``"last"`` (reach the strip end).  ``avail``: bool per candidate;
    ``end``: where the strip's last piece ends (default ``spec.length``; a split's
    transition joint adds half the overlap).
    """
    idx, ell, _, _ = _slot_options(opts, spec, sarr, t, mode, target, rules, avail, end)
    return idx, ell


def _slot_options(opts: _Options, spec: StripSpec, sarr, t: float, mode: str, target: float,
                  rules: Rules, avail: np.ndarray, end: float | None = None):
    """:func:`slot_options` plus the required widths at both placed ends of each option."""
    st, half2, hh = sarr
    h2_0, h_0 = sarr.at(t) if isinstance(sarr, _SpecArrays) else (float(np.interp(t, st, half2)),
                                                                  float(np.interp(t, st, hh)))
    empty = _EMPTY
    if INDEXED:
        rg = np.sqrt(h2_0 + (h_0 * opts.groups) ** 2)
        i0 = np.searchsorted(opts.key, opts.base + rg - rules.tol_w, side="left")
        i1 = np.searchsorted(opts.key, opts.base + rg + rules.width_trim, side="right")
        keep = i1 > i0
        if not keep.any():
            return empty
        if keep.size == 1:
            idx = np.arange(int(i0[0]), int(i1[0]))
        else:
            lens, starts = (i1 - i0)[keep], i0[keep]
            offs = np.cumsum(lens) - lens
            idx = np.arange(int(lens.sum())) + np.repeat(starts - offs, lens)
    else:
        idx = np.arange(len(opts.w0))
    # every rule on the whole window, then one selection (fewer small-array copies)
    f = opts.f[idx]
    r0 = np.sqrt(h2_0 + (h_0 * f) ** 2)
    d = opts.w0[idx] - r0
    ok = avail[opts.ci[idx]] & (d >= -rules.tol_w) & (d <= rules.width_trim)
    if spec.long_side != 0:
        a = opts.asym[idx]
        ok &= ~((np.abs(a) > rules.tol_l / 2) & (np.sign(a) != -spec.long_side))
    L = opts.L[idx]
    Ls = spec.length if end is None else end
    if mode == "last":
        ok &= t + L >= Ls
        ell = np.full(L.shape, Ls - t)
    elif mode == "free":
        last = t + L >= Ls
        ok &= last | ((t + L < Ls - rules.min_len) & (L >= rules.min_len))
        ell = np.where(last, Ls - t, L)
    else:
        ell_star = target + rules.overlap / 2 - t
        ok &= (L >= ell_star - rules.tol_l) & (L <= ell_star + rules.max_trim)
        ell = np.minimum(L, ell_star)
    if spec.transition_length > 0.0:  # the piece meeting a branch transition needs a long end face
        ramp, ov = spec.transition_length, rules.overlap
        if spec.joined[1]:  # the last piece's mesh begins at its joint; an earlier one leaves room for it
            ok &= np.where(t + ell >= Ls - 1e-9, spec.length - (t + ov / 2) >= ramp,
                           spec.length - (t + ell - ov / 2) >= ramp)
        elif t < spec.start - 1e-9:  # the first piece after the transition: its mesh ends at its joint
            ok &= (t + ell >= Ls - 1e-9) | (t + ell - ov / 2 - spec.start >= ramp)
    if not ok.any():
        return empty
    frac = np.minimum(np.maximum(ell / L, 0.0), 1.0)
    w_end = opts.w0[idx] + opts.dw[idx] * frac
    te = t + ell
    r1 = np.sqrt(_interp(te, st, half2) + (_interp(te, st, hh) * f) ** 2)  # float arrays: np.interp's kernel
    d = w_end - r1
    ok &= (d >= -rules.tol_w) & (d <= rules.width_trim)
    sel = np.flatnonzero(ok)
    return idx[sel], ell[sel], r0[sel], r1[sel]


_EMPTY = (np.zeros(0, dtype=int), np.zeros(0), np.zeros(0), np.zeros(0))


def fold_stations(joints_left: Sequence[float], joints_right: Sequence[float], t0: float, t1: float,
                  left_edge: bool, right_edge: bool) -> list[tuple[float, float]]:
    """Fold lines of a piece spanning ``[t0, t1]`` from its neighbours' joint stations.

    Each neighbour joint strictly inside the piece is a fold-line end; left and right ends
    are paired in order.  A side on a free surface edge takes the other side's stations
    (a fold line square to the strip).  Unpaired joints on a side with a neighbour stay
    side vertices without a fold.
    """
    inside = lambda js: [j for j in js if t0 + 1e-6 < j < t1 - 1e-6]  # noqa: E731
    jl, jr = inside(joints_left), inside(joints_right)
    if left_edge and right_edge:
        return []
    if left_edge:
        return [(j, j) for j in jr]
    if right_edge:
        return [(j, j) for j in jl]
    return list(zip(jl, jr))


def spaced_folds(fst: Sequence[tuple[float, float]], m0: float, m1: float, gap: float) -> list[tuple[float, float]]:
    """The fold lines of ``fst`` (``(left, right)`` stations, in order) with both ends at least
    ``gap`` from the piece's mesh ends ``m0, m1`` and from the previous fold line kept (m)."""
    out: list[tuple[float, float]] = []
    for tl, tr in fst:
        if min(tl, tr) - m0 < gap or m1 - max(tl, tr) < gap:
            continue
        if out and min(tl - out[-1][0], tr - out[-1][1]) < gap:
            continue
        out.append((tl, tr))
    return out


def _lerp(a, b, f):
    return (1 - f) * np.asarray(a) + f * np.asarray(b)


def layout_cost(layout: Layout, cand: Candidates) -> float:
    """The objective of a layout: ``sum area_i (1 + TYPE_COST[type_i])`` over placements (m^2)."""
    key_to = {k: i for i, k in enumerate(cand.keys)}
    return float(sum(cand.cost[key_to[p.key]] for p in layout.placed()))


def check_layout(layout: Layout, rules: Rules, cand: Candidates, slop: float = 1e-9) -> list[str]:
    """Independent check of every rule on a finished layout; returns the violations (empty: valid)."""
    errs = []
    seen: dict[str, str] = {}
    for p in layout.placed():
        for k in ([p.piece_id, p.key] if p.fragment else [p.piece_id, p.piece_id + "#1/2", p.piece_id + "#2/2"]):
            if k in seen and not (p.fragment and k == p.piece_id and seen[k] != p.key and "#" in seen[k]):
                errs.append(f"{p.key} uses material already used by {seen[k]}")
        seen[p.key] = p.key
        if p.fragment:
            seen.setdefault(p.piece_id, p.key)
        else:
            seen[p.piece_id + "#1/2"] = seen[p.piece_id + "#2/2"] = p.key
    from twin.design.analysis import neighbours

    lefts, _ = neighbours(layout.specs)
    half = rules.overlap / 2
    for s, (row, spec) in enumerate(zip(layout.strips, layout.specs)):
        if not row:
            errs.append(f"strip {s} is empty")
            continue
        t0 = spec.start - half if spec.joined[0] else spec.start
        t1 = spec.length + half if spec.joined[1] else spec.length
        if abs(row[0].start - t0) > slop:
            errs.append(f"strip {s} does not start at {t0:.3f}")
        end = row[-1].start + row[-1].length
        if end < t1 - 1e-6 - slop:
            errs.append(f"strip {s} ends at {end:.3f} < {t1:.3f}")
        for a, b in zip(row, row[1:]):
            if abs(b.start - (a.start + a.length - rules.overlap)) > 1e-6 + slop:
                errs.append(f"strip {s}: gap/overlap error between {a.key} and {b.key}")
        for p in row:
            for w, r in zip(p.widths, p.required_widths):
                if not -rules.tol_w - slop <= w - r <= rules.width_trim + slop:
                    errs.append(f"{p.key}: width {w:.3f} vs required {r:.3f} beyond tolerance")
        if lefts[s]:
            left = [p for j in lefts[s] for p in layout.strips[j]]
            kb = 0 if t0 <= 0 else sum(1 for p in left if p.start + p.length / 2 <= t0 + 1e-9)
            best: list[str] | None = None
            for delta in (kb, kb + 1):  # the first slot chooses the offset against the neighbour
                e: list[str] = []
                for k, p in enumerate(row[:-1]):
                    if k + delta >= len(left):
                        e.append(f"strip {s} slot {k}: no neighbour piece to stagger against")
                        continue
                    m = left[k + delta].start + left[k + delta].length / 2
                    j = p.start + p.length - rules.overlap / 2
                    if not -rules.tol_l - slop <= j - m <= slop:
                        e.append(f"strip {s} slot {k}: joint {j:.3f} is {abs(j - m):.3f} m from the mid-point {m:.3f}")
                if best is None or len(e) < len(best):
                    best = e
            errs.extend(best or [])
    return errs
