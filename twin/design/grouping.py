"""The grouping search: pieces placed into a virtual staggered grid of corrugation strips.

The rules of a slot are in :mod:`twin.design.placement`.  The search (:func:`group`) fills
the corrugations one after the other, each depth-first over its strips' slots: at each slot
the width-indexed options that fit are ranked by the rule hierarchy — type rank (trapezoid
< quad < triangle < irregular), same metal and thickness as the neighbour (else similar
stiffness), fit, length, consumed stock per covered area (the objective's measure), the
case-IV rule (stiffer sheets toward the supports), the per-piece priorities and a seeded
tie-break — and the best ``beam`` are tried in order.  When none fits, the search
backtracks: the last piece is taken back and eliminated at its slot, the next candidate
tried; a strip that fails jumps back to the slot of its left neighbour it depends on
(back-jumping).  A corrugation that cannot be completed within its budgets is built in
lanes or *branched* (one corrugation into several of the same total width, narrower and
shallower) and searched again; with ``params.split_at`` it may also change its lane count
at a station (:func:`twin.design.analysis.strips_for`).  The ranked search is incomplete
on purpose (it fails fast); before giving up, a complete backtracking pass (every fitting
option, no retry limits) runs within the node budget; when nothing helps,
:class:`DesignInfeasible` names the deficit.  After the first complete corrugation the
search goes on as branch and bound for a node budget, then a swap pass replaces pieces by
cheaper unused ones that fit the same slot.  Everything is deterministic for a seed (node
budgets, not time limits); restarts (``params.restarts``) try other first pieces and
tie-breaks and keep the cheapest.

The stock-only work (classification, candidate arrays) and the scene's surface analysis
are memoised on their content, so the generative loop's thousands of calls on one stock and
scene pay for them once.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, replace
from typing import Sequence

import numpy as np

from twin.design import placement
from twin.design.analysis import neighbours
from twin.design.placement import (TYPE_COST, Candidates, Rules, _Options, _lerp, _req, _slot_options,
                                   _spec_arrays, build_candidates, check_layout, fold_stations, layout_cost,
                                   rules_for, slot_options)
from twin.errors import DesignInfeasible
from twin.records.design import DesignScene, GroupingParams, Layout, PlacedPiece, StripSpec
from twin.records.stock import Classification, Piece

__all__ = ["Candidates", "Rules", "build_candidates", "rules_for", "slot_options", "search", "group",
           "layout_cost", "check_layout", "fold_stations", "TYPE_COST", "placement"]

_DEBUG = False
_LOG15 = math.log(1.5)

#: Memo of the stock-only work of :func:`group` (classification, candidate arrays), keyed by
#: the pieces' content: the generative loop groups the same stock with thousands of
#: parameter sets, and classifying the canopy stock alone costs ~3x a whole search.
_MEMO: dict[tuple, object] = {}
_MEMO_MAX = 8


def _memo(key: tuple, make):
    if key in _MEMO:
        return _MEMO[key]
    val = make()
    if len(_MEMO) >= _MEMO_MAX:
        _MEMO.pop(next(iter(_MEMO)))
    _MEMO[key] = val
    return val


def _stock_key(pieces: Sequence[Piece]) -> tuple:
    """What the classification and the candidates depend on, per piece."""
    return tuple((p.id, p.metal, p.thickness, p.outline) for p in pieces)


def _classified(pieces: Sequence[Piece], key: tuple) -> list[Classification]:
    from twin.stock.classify import classify_many

    return _memo(("cls", key), lambda: classify_many(list(pieces)))


def _candidates(pieces: Sequence[Piece], classifications: Sequence[Classification], allow_partition: bool,
                key: tuple) -> Candidates:
    """:func:`build_candidates`, memoised on the stock and its classifications (read-only arrays)."""
    def make():
        cand = build_candidates(pieces, classifications, allow_partition)
        for v in vars(cand).values():
            if isinstance(v, np.ndarray):
                v.setflags(write=False)
        return cand

    try:
        ck = hash(tuple(classifications))
    except TypeError:
        return build_candidates(pieces, classifications, allow_partition)
    return _memo(("cand", key, ck, tuple(c.piece_id for c in classifications), allow_partition), make)


@dataclass
class _Placed:
    opt: int
    t: float
    ell: float


class _Search:
    def __init__(self, specs, cand: Candidates, rules: Rules, params: GroupingParams):
        self.cand = cand
        self.rules = rules
        self._set_geometry(list(specs))
        self.cand = cand
        self.rules = rules
        self.params = params
        self.opts = _Options(cand, rules.allow_mirror)
        rng = np.random.default_rng(params.seed)
        self.jitter = rng.random(len(cand)) * (1e-3 if params.restart == 0 else 0.3)
        pr = params.priorities or {}
        self.prio = np.array([float(pr.get(cand.piece_ids[i], pr.get(cand.keys[i], 0.0))) for i in range(len(cand))])
        order = np.argsort(np.argsort(-cand.stiff, kind="stable"), kind="stable")
        self.stiff_rank = order / max(len(cand) - 1, 1)  # 0 = stiffest
        # per-option copies of what the ranking reads (one gather per slot instead of two)
        oc = self.opts.ci
        self.o_type = params.w_type * cand.type_rank[oc]
        self.o_metal, self.o_thick, self.o_stiff = cand.metal_code[oc], cand.thickness[oc], cand.stiff[oc]
        self.o_cost, self.o_prio, self.o_jitter = cand.cost[oc], self.prio[oc], self.jitter[oc]
        self.o_srank = self.stiff_rank[oc]
        self.target_len = float(np.median(cand.length)) if len(cand) else 1.0
        self.ref_area = float(np.median(cand.area)) if len(cand) else 1.0
        self.whole_used = np.zeros(cand.n_pieces, dtype=bool)
        self.frag_used = np.zeros((cand.n_pieces, 2), dtype=bool)
        self.strips: list[list[_Placed]] = [[] for _ in self.specs]
        self._init_usage()
        self.delta = np.zeros(len(specs) + 1, dtype=int)
        self.first_nodes = 0
        self.improve_budget = params.improve_nodes
        self.nodes = 0
        self.backtracks = 0
        self.fail: tuple[int, float] | None = None
        self.beam = params.beam

    def _set_geometry(self, specs: list[StripSpec]) -> None:
        """Strips, their neighbours and fill ranges ``[t0, tend]`` (a split's transition
        joint laps across the split station: half the overlap on each side)."""
        self.specs = specs
        self.sarr = [_spec_arrays(sp) for sp in specs]
        self.left, self.right = neighbours(specs)
        ov = self.rules.overlap / 2
        self.t0 = [sp.start - ov if sp.joined[0] else sp.start for sp in specs]
        self.tend = [sp.length + ov if sp.joined[1] else sp.length for sp in specs]
        self.full_len = [sp.stations[-1] for sp in specs]
        self.plain = all(self.left[k] == ([k - 1] if k else []) for k in range(len(specs)))

    def left_row(self, s: int) -> list[_Placed]:
        """The pieces along strip ``s``'s left seam, in order (one strip's row unless a
        neighbouring corrugation is split at a station)."""
        ls = self.left[s]
        if len(ls) == 1:
            return self.strips[ls[0]]
        return [pl for j in ls for pl in self.strips[j]]

    def _kbase(self, s: int, left: list[_Placed]) -> int:
        """Left pieces whose mid-point lies before strip ``s``'s start (0 from the span start)."""
        t0 = self.t0[s]
        if t0 <= 0.0:
            return 0
        return sum(1 for pl in left if pl.t + pl.ell / 2 <= t0 + 1e-9)

    # -- usage -----------------------------------------------------------------------------
    def avail(self) -> np.ndarray:
        """Bool per candidate: neither it nor material it shares is in use."""
        return self._block == 0

    def _use(self, ci: int, flag: bool) -> None:
        p, k = self.cand.pidx[ci], self.cand.frag[ci]
        if k < 0:
            self.whole_used[p] = flag
        else:
            self.frag_used[p, k] = flag
        self._block[self._shares[ci]] += 1 if flag else -1

    def _init_usage(self) -> None:
        c = self.cand
        by_piece: dict[int, list[int]] = {}
        for i, p in enumerate(c.pidx):
            by_piece.setdefault(int(p), []).append(i)
        self._shares = []
        for i in range(len(c)):
            group = by_piece[int(c.pidx[i])]
            if c.frag[i] < 0:
                self._shares.append(np.array(group))
            else:
                self._shares.append(np.array([j for j in group if c.frag[j] < 0 or c.frag[j] == c.frag[i]]))
        self._block = np.zeros(len(c), dtype=int)

    # -- slots -----------------------------------------------------------------------------
    def slot_mode(self, s: int, t: float, delta: int) -> tuple[str, float] | None:
        """The rule for the next slot of strip ``s`` at ``t``; ``delta`` is the strip's offset.

        Slot k of a staggered strip ends at the mid-point of its left neighbour's slot
        ``k + delta``; the first slot chooses ``delta`` (0: a short first piece, 1: a long
        one, which lines strip s up with strip s - 2 in a brickwork pattern).
        """
        if not self.left[s]:
            return "free", 0.0
        left = self.left_row(s)
        k = len(self.strips[s]) + delta + self._kbase(s, left)
        if k >= len(left):
            return "last", 0.0
        m = left[k].t + left[k].ell / 2
        if m >= self.tend[s] - self.rules.min_len:
            return "last", 0.0
        if m - t < self.rules.min_len:
            return None
        return "stagger", m

    def ranked(self, s: int, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Ranked options for the next slot: option indices, placed lengths, offsets."""
        if self.left[s] and not self.strips[s]:
            deltas = (0, 1)
        else:
            deltas = (self.delta[s],)
        parts = []
        first = None
        for d in deltas:
            mode = self.slot_mode(s, t, d)
            # offset 1 adds nothing when both offsets make this the strip's last slot (the
            # same options twice); a last slot under offset 1 beside a staggered one under
            # offset 0 is a real alternative (a one-piece strip), as in the CP-SAT model
            if mode is None or (d == 1 and mode[0] == "last" and first == "last"):
                continue
            if d == 0:
                first = mode[0]
            idx, ell, r0, r1 = _slot_options(self.opts, self.specs[s], self.sarr[s], t, mode[0], mode[1],
                                             self.rules, self.avail(), self.tend[s])
            if idx.size:
                parts.append((idx, ell, np.full(idx.size, d), self._score(s, t, mode, idx, ell, r0, r1)))
        if not parts:
            return np.zeros(0, dtype=int), np.zeros(0), np.zeros(0, dtype=int)
        idx, ell, dl, score = (np.concatenate(x) for x in zip(*parts))
        order = np.argsort(score, kind="stable")[: self.beam]
        return idx[order], ell[order], dl[order]

    def _score(self, s: int, t: float, mode, idx: np.ndarray, ell: np.ndarray, r0: np.ndarray,
               r1: np.ndarray) -> np.ndarray:
        p, o, c = self.params, self.opts, self.cand
        w0, L = o.w0[idx], o.L[idx]
        w_end = w0 + (o.w1[idx] - w0) * np.clip(ell / L, 0.0, 1.0)
        fit = (np.abs(w0 - r0) + np.abs(w_end - r1)) / self.rules.tol_w
        if mode[0] == "stagger":
            lm = np.abs(L - ell) / self.rules.tol_l
        elif mode[0] == "last":
            lm = (L - ell) / max(self.target_len, 1e-9)
        else:
            lm = np.abs(L - self.target_len) / max(self.target_len, 1e-9)
        ref = self._neighbour(s, t)
        if ref is None:
            mat = np.zeros(idx.size)
        else:
            th, tr = self.o_thick[idx], c.thickness[ref]
            same = (self.o_metal[idx] == c.metal_code[ref]) & (np.abs(th - tr) <= 1e-8 + 1e-5 * abs(tr))
            similar = np.abs(np.log(self.o_stiff[idx] / c.stiff[ref])) < _LOG15
            mat = np.where(same, 0.0, np.where(similar, 1.0, 2.0))
        # consumed (type-weighted) stock per covered area: what the objective counts
        covered = ell * 0.5 * (r0 + r1)
        eff = self.o_cost[idx] / np.maximum(covered, 1e-9)
        score = (self.o_type[idx] + p.w_material * mat + p.w_fit * fit + p.w_length * lm
                 + p.w_area * eff + self.o_prio[idx] + self.o_jitter[idx])
        if self.rules.stiff_at_support:
            x = t / self.full_len[s]
            want = x if self.rules.cantilever else 1.0 - abs(2 * x - 1)
            score = score + p.w_support * np.abs(self.o_srank[idx] - want)
        return score

    def _neighbour(self, s: int, t: float) -> int | None:
        if self.strips[s]:
            return int(self.opts.ci[self.strips[s][-1].opt])
        if self.left[s]:
            left = self.left_row(s)
            for pl in left:
                if pl.t + pl.ell > t:
                    return int(self.opts.ci[pl.opt])
        return None

    def _lower_bound(self, s: int, t: float) -> float:
        rem = self.tend[s] - t + self.rest_len[s + 1]
        return rem * self.min_cpl

    def run(self, s_begin: int = 0, s_end: int | None = None, max_retries: int = 4, complete: bool = False,
            budget: int | None = None) -> bool:
        """Depth-first search with backtracking over strips ``[s_begin, s_end)``.

        Strips before ``s_begin`` stay as placed.  Returns True when every strip of the
        range is filled (they hold the layout found), False otherwise (they are empty).

        The plain search is incomplete on purpose (it fails fast, so that the caller can
        try lanes or branching): each slot tries its best ``params.beam`` options, a strip
        that fails jumps back at most ``max_retries`` times and gets a node budget of its
        own.  ``complete=True`` lifts these three limits: the backtracking then tries every
        option that fits every slot (the same rules as the CP-SAT model) within
        ``params.max_nodes`` (or ``budget``) — exhaustive on small instances.

        With ``params.improve`` the search goes on after the first full layout as branch and
        bound (cost so far + remaining length x cheapest cost per length >= best: prune) for
        ``params.improve_nodes`` more nodes, and keeps the cheapest layout.
        """
        S = len(self.specs) if s_end is None else s_end
        lens = [self.tend[k] - self.t0[k] if s_begin <= k < S else 0.0 for k in range(len(self.specs))]
        self.rest_len = np.concatenate([np.cumsum(lens[::-1])[::-1], [0.0]])
        n0 = self.nodes
        first_nodes = None
        self.fail = None
        o, c = self.opts, self.cand
        self.min_cpl = float(np.min(c.cost[o.ci] / o.L)) if len(o.ci) else 0.0
        self.best: list[list[_Placed]] | None = None
        self.best_cost = math.inf
        budget = self.params.max_nodes if budget is None else int(budget)
        stack: list[tuple] = []
        s, t, J = s_begin, self.t0[s_begin], 0.0
        if len(self.delta) < len(self.specs) + 1:
            self.delta = np.zeros(len(self.specs) + 1, dtype=int)
        self.beam = len(self.opts.ci) if complete else self.params.beam
        idx, ell, dl = self.ranked(s, t)
        # restart r starts from the r-th ranked first piece (a discrepancy at the root)
        i = self.params.restart % max(idx.size, 1) if s_begin == 0 else 0
        retries = np.zeros(S, dtype=int)
        kmax = np.zeros(S + 1, dtype=int)
        nodes_in = np.zeros(S + 1, dtype=int)
        strip_budget = max(150, self.params.max_nodes // max(16 * len(self.specs), 1))
        self.beam = self.params.beam
        if complete:
            strip_budget = max_retries = budget
            self.beam = len(self.opts.ci)
        while True:
            self.nodes += 1
            if self.nodes - n0 > budget:
                if self.best is None:
                    self.fail = self.fail or (s, t)
                break
            if s < S:
                kmax[s] = max(kmax[s], len(self.strips[s]))
                if self.best is None:
                    nodes_in[s] += 1
                    if nodes_in[s] > strip_budget:
                        self.fail = (s, t)
                        break
            if i < idx.size:
                opt, el = int(idx[i]), float(ell[i])
                ci = int(o.ci[opt])
                Jn = J + float(c.cost[ci])
                if self.best is not None:
                    nt = t + el - self.rules.overlap
                    lb = Jn + (self._lower_bound(s, nt) if t + el < self.tend[s] - 1e-9 else
                               self.rest_len[s + 1] * self.min_cpl)
                    if lb >= self.best_cost - 1e-12:
                        i += 1
                        continue
                stack.append((s, t, idx, ell, dl, i + 1, J))
                self._use(ci, True)
                if not self.strips[s]:
                    self.delta[s] = int(dl[i])
                self.strips[s].append(_Placed(opt, t, el))
                J = Jn
                if t + el >= self.tend[s] - 1e-9:
                    s = s + 1
                    t = self.t0[s] if s < len(self.specs) else 0.0
                    if s == S:
                        if J < self.best_cost - 1e-12:
                            self.best_cost = J
                            self.best = [list(r) for r in self.strips[s_begin:S]]
                            if first_nodes is None:
                                first_nodes = self.nodes - n0
                                self.first_nodes += first_nodes
                        if not self.params.improve:
                            break
                        budget = min(self.params.max_nodes, first_nodes) + self.improve_budget
                        idx, ell, dl, i = np.zeros(0, dtype=int), np.zeros(0), np.zeros(0, dtype=int), 0
                        continue
                else:
                    t = t + el - self.rules.overlap
                idx, ell, dl = self.ranked(s, t)
                i = 0
                continue
            # exhausted: backtrack (the piece taken back is eliminated at its slot)
            if self.best is None and (self.fail is None or (s, t) > self.fail):
                self.fail = (s, t)
            if not stack:
                break
            ps, pt, pidx, pell, pdl, pi, pJ = stack.pop()
            if ps < s and s < S and ps >= s_begin and self.left[s] == [ps]:
                # back-jump: slot k of strip s depends on slot k of strip s - 1 (its
                # mid-point) and on the slots before it; later slots of s - 1 are innocent
                if self.best is None:
                    retries[s] += 1
                    if retries[s] > max_retries:
                        self.fail = (s, t)
                        break
                j = min(int(kmax[s]) + 1, len(self.strips[ps]) - 1)
                while len(self.strips[ps]) - 1 > j and stack:
                    placed = self.strips[ps].pop()
                    self._use(int(o.ci[placed.opt]), False)
                    ps, pt, pidx, pell, pdl, pi, pJ = stack.pop()
                kmax[s] = 0
            self.backtracks += 1
            placed = self.strips[ps].pop()
            self._use(int(o.ci[placed.opt]), False)
            s, t, idx, ell, dl, i, J = ps, pt, pidx, pell, pdl, pi, pJ
        for k in range(s_begin, S):  # take everything back, then lay the best down
            for pl in self.strips[k]:
                self._use(int(o.ci[pl.opt]), False)
            self.strips[k] = []
        if self.best is None:
            return False
        for k, row in zip(range(s_begin, S), self.best):
            self.strips[k] = row
            for pl in row:
                self._use(int(o.ci[pl.opt]), True)
        if self.params.improve:
            self.swap_pass(s_begin, S)
            self.best_cost = float(sum(c.cost[o.ci[pl.opt]] for k in range(s_begin, S) for pl in self.strips[k]))
        return True

    def swap_pass(self, s_begin: int = 0, s_end: int | None = None) -> int:
        """Local improvement: replace each placed piece by the cheapest unused option that fits
        the same slot (same start and placed length, so no neighbour is affected) and has a
        similar stiffness (within a factor 1.5, keeping the material pattern)."""
        o, c, rules = self.opts, self.cand, self.rules
        S = len(self.specs) if s_end is None else s_end
        swaps = 0
        for s in range(s_begin, S):
            sp, sa = self.specs[s], self.sarr[s]
            row = self.strips[s]
            for k, pl in enumerate(row):
                ci = int(o.ci[pl.opt])
                last = k == len(row) - 1
                self._use(ci, False)
                av = self.avail()[o.ci]
                L = o.L
                if last:
                    okl = L >= pl.ell - 1e-9
                else:
                    mode = self.slot_mode(s, pl.t, int(self.delta[s])) if self.left[s] else ("free", 0.0)
                    trimmed = mode is not None and mode[0] == "stagger" and \
                        abs(pl.t + pl.ell - (mode[1] + rules.overlap / 2)) < 1e-9
                    okl = (L >= pl.ell - 1e-9) & (L <= pl.ell + rules.max_trim) if trimmed else np.abs(L - pl.ell) < 1e-9
                ok = av & okl & (c.cost[o.ci] < c.cost[ci] - 1e-12) & \
                    (np.abs(np.log(c.stiff[o.ci] / c.stiff[ci])) < math.log(1.5))
                if sp.long_side != 0:
                    ok &= ~((np.abs(o.asym) > rules.tol_l / 2) & (np.sign(o.asym) != -sp.long_side))
                idx = np.nonzero(ok)[0]
                if idx.size:
                    f = o.f[idx]
                    d0 = o.w0[idx] - _req(sa, pl.t, f)
                    fr = np.clip(pl.ell / o.L[idx], 0, 1)
                    d1 = o.w0[idx] + (o.w1[idx] - o.w0[idx]) * fr - _req(sa, pl.t + pl.ell, f)
                    good = (d0 >= -rules.tol_w) & (d0 <= rules.width_trim) & (d1 >= -rules.tol_w) & (d1 <= rules.width_trim)
                    idx = idx[good]
                if idx.size:
                    best = int(idx[np.argmin(c.cost[o.ci[idx]])])
                    row[k] = _Placed(best, pl.t, pl.ell)
                    ci = int(o.ci[best])
                    swaps += 1
                self._use(ci, True)
        self.swaps = getattr(self, "swaps", 0) + swaps
        return swaps

    def set_specs(self, specs: list[StripSpec], keep: int) -> None:
        """Replace the strips from ``keep`` on (after branching); earlier strips stay placed."""
        for k in range(keep, len(self.strips)):
            for pl in self.strips[k]:
                self._use(int(self.opts.ci[pl.opt]), False)
        self._set_geometry(list(specs))
        self.strips = self.strips[:keep] + [[] for _ in self.specs[keep:]]
        self.delta = np.zeros(len(self.specs) + 1, dtype=int)


def _placed_records(search: _Search) -> list[list[PlacedPiece]]:
    c, o, rules = search.cand, search.opts, search.rules
    joints = [[pl.t + pl.ell - rules.overlap / 2 for pl in strip[:-1]] for strip in search.strips]
    # a split's transition joints are joints on the neighbouring strips' seams too
    ends = [([sp.start] if sp.joined[0] else []) + ([sp.length] if sp.joined[1] else []) for sp in search.specs]
    side_joints = [[sorted(j for k in nb for j in joints[k] + ends[k]) for nb in (search.left[s], search.right[s])]
                   for s in range(len(search.specs))]
    out = []
    for s, strip in enumerate(search.strips):
        spec = search.specs[s]
        row = []
        for k, pl in enumerate(strip):
            ci = int(o.ci[pl.opt])
            rot, mir = int(o.rot[pl.opt]), int(o.mir[pl.opt])
            q = c.quad[ci]  # SL, SR, ER, EL
            if (rot, mir) == (0, 0):
                ll, lr, ur, ul = q[0], q[1], q[2], q[3]
            elif (rot, mir) == (1, 0):
                ll, lr, ur, ul = q[2], q[3], q[0], q[1]
            elif (rot, mir) == (0, 1):
                ll, lr, ur, ul = q[1], q[0], q[3], q[2]
            else:
                ll, lr, ur, ul = q[3], q[2], q[1], q[0]
            L = float(o.L[pl.opt])
            fe = min(pl.ell / L, 1.0)
            quad = (ll, lr, _lerp(lr, ur, fe), _lerp(ll, ul, fe))
            t0, t1 = pl.t, pl.t + pl.ell
            # at a split's transition joint the piece's mesh ends on the split station
            f0 = spec.start if k == 0 and spec.joined[0] else t0
            f1 = spec.length if k == len(strip) - 1 and spec.joined[1] else t1
            fst = fold_stations(side_joints[s][0], side_joints[s][1], f0, f1, spec.seam_kinds[0] == "edge",
                                spec.seam_kinds[1] == "edge")
            lines = []
            for tl, tr in fst:
                pa = _lerp(ll, ul, (tl - t0) / L)
                pb = _lerp(lr, ur, (tr - t0) / L)
                lines.append(((float(pa[0]), float(pa[1])), (float(pb[0]), float(pb[1]))))
            f = float(o.f[pl.opt])
            sa = search.sarr[s]
            h = float(np.interp(0.5 * (t0 + t1), spec.stations, spec.depths)) * f  # the corrugation's, not the lane's rise
            w_end = float(o.w0[pl.opt] + (o.w1[pl.opt] - o.w0[pl.opt]) * fe)
            fr = None if c.frag[ci] < 0 else (int(c.frag[ci]), 2)
            row.append(PlacedPiece(
                piece_id=c.piece_ids[ci], strip=s, slot=k, start=float(t0), length=float(pl.ell),
                piece_length=L, mirrored=bool(mir), rotated=bool(rot), fragment=fr,
                widths=(float(o.w0[pl.opt]), w_end),
                required_widths=(float(_req(sa, t0, f)), float(_req(sa, t1, f))),
                fold_depth=h, fold_lines=tuple(lines), fold_stations=tuple((float(a), float(b)) for a, b in fst),
                quad=tuple((float(x), float(y)) for x, y in quad), metal=c.metal[ci], thickness=float(c.thickness[ci]),
            ))
        out.append(row)
    return out


def search(specs: list[StripSpec], cand: Candidates, rules: Rules, params: GroupingParams) -> _Search:
    """Run the search on fixed strips (no branching), ``params.restarts`` times.

    Restart r > 0 ranks with a larger seeded jitter (seed + r); the cheapest complete layout
    wins.  ``.ok`` tells whether one was found, ``.cost`` its objective.
    """
    best = None
    for r in range(max(1, params.restarts)):
        se = _Search(specs, cand, rules, replace(params, seed=params.seed + r, restart=r))
        se.ok = se.run()  # type: ignore[attr-defined]
        se.cost = se.best_cost if se.ok else math.inf  # type: ignore[attr-defined]
        if best is None or se.cost < best.cost:  # type: ignore[attr-defined]
            best = se
    if not best.ok and params.complete:  # type: ignore[attr-defined]
        se = _Search(specs, cand, rules, params)
        se.ok = se.run(complete=True)  # type: ignore[attr-defined]
        se.cost = se.best_cost if se.ok else math.inf  # type: ignore[attr-defined]
        se.completed = True  # type: ignore[attr-defined]
        if se.ok:  # type: ignore[attr-defined]
            best = se
    return best


def _deficit(specs, cand: Candidates, rules: Rules, fail) -> str:
    need = sum(float(np.trapezoid(s.widths, s.stations)) for s in specs)
    have = float(cand.area[cand.frag < 0].sum())
    parts = [f"needs about {need:.2f} m^2 of sheet for {len(specs)} strips, stock has {have:.2f} m^2"]
    if fail is not None:
        s, t = fail
        if s < len(specs):
            sp = specs[s]
            w = float(np.interp(t, sp.stations, sp.widths))
            parts.append(f"strip {s} cannot be filled from station {t:.2f} m (needs width {w:.3f} ± {rules.tol_w:.3f} m "
                         f"for 1 mm steel; stock end widths span {cand.w0.min():.3f}–{max(cand.w0.max(), cand.w1.max()):.3f} m)")
    return "; ".join(parts)


def _plans(configs: list[tuple[int, int]], params: GroupingParams) -> list[tuple[int, int, tuple | None]]:
    """Per corrugation, what the search tries in order: ``(branches, lanes, split)``.

    The whole-length configurations in order (lanes before branching, since lanes keep the
    depth), and with ``params.split_at`` after the unbranched ones the splits at a station:
    the corrugation built with one lane count up to span parameter ``a`` and another from
    there onward (wide pieces where they fit, narrow ones where the stock forces it, in
    either direction), at each ``a`` of ``split_at`` in turn.  A split keeps the branch
    count, so the depth is continuous across its transition joint.
    """
    out: list[tuple[int, int, tuple | None]] = []
    for k, m in configs:
        out.append((k, m, None))
        if k == 1 and m == max(mm for kk, mm in configs if kk == 1):
            lanes = sorted({mm for kk, mm in configs if kk == 1})
            for a in params.split_at:
                for m1 in lanes:
                    for m2 in lanes:
                        if m1 != m2 and 0.0 < float(a) < 1.0:
                            out.append((1, m1, (float(a), 1, m2)))
    return out


def _range_of(specs: list[StripSpec], c: int) -> tuple[int, int]:
    """``[begin, end)``: the strips that corrugation ``c`` (before branching) became."""
    ks = [k for k, sp in enumerate(specs) if sp.parent == c]
    return min(ks), max(ks) + 1


def _widths_available(se: _Search, begin: int, end: int, need: int = 2) -> bool:
    """Quick screen before searching strips ``[begin, end)``: at stations every ~0.2 m each
    strip must have at least ``need`` unused pieces whose start width fits (any orientation)."""
    o, rules = se.opts, se.rules
    av = se.avail()[o.ci]
    for s in range(begin, end):
        st, half2, hh = se.sarr[s]
        t0, t1 = se.t0[s], se.tend[s]
        ts = np.linspace(t0, t0 + (t1 - t0) * 0.95, max(2, int((t1 - t0) / 0.2)))
        r = np.sqrt(np.interp(ts, st, half2)[:, None] + (np.interp(ts, st, hh)[:, None] * o.f[None, :]) ** 2)
        d = o.w0[None, :] - r
        fit = (d >= -rules.tol_w) & (d <= rules.width_trim) & av[None, :]
        if np.any(fit.sum(axis=1) < need):
            se.fail = (s, float(ts[int(np.argmin(fit.sum(axis=1)))]))
            return False
    return True


def group(scene: DesignScene, pieces: Sequence[Piece], classifications: Sequence[Classification] | None = None,
          params: GroupingParams | None = None) -> Layout:
    """Place ``pieces`` on ``scene``: the full search with branching; raises :class:`DesignInfeasible`.

    With ``params.restarts`` > 1 the whole search runs that many times (restart r: seed + r,
    the r-th ranked first piece, a larger tie-break jitter) and the cheapest layout wins.
    """
    params = params or GroupingParams()
    key = _stock_key(pieces)
    if classifications is None:
        classifications = _classified(pieces, key)
    best = None
    for r in range(max(1, params.restarts)):
        try:
            lay = _group_once(scene, pieces, classifications, replace(params, seed=params.seed + r, restart=r), key)
        except DesignInfeasible:
            if r == max(1, params.restarts) - 1 and best is None:
                raise
            continue
        if best is None or lay.cost < best.cost - 1e-12:
            best = lay
    return replace(best, params=params)


def _group_once(scene: DesignScene, pieces: Sequence[Piece], classifications: Sequence[Classification],
                params: GroupingParams, key: tuple | None = None) -> Layout:
    from twin.design.analysis import analyse, strips_for

    params = params or GroupingParams()
    t0 = time.perf_counter()
    an = analyse(scene, params)
    cand = _candidates(pieces, classifications, params.allow_partition, key or _stock_key(pieces))
    rules = rules_for(scene, params, an.cantilever)
    if len(cand) == 0:
        raise DesignInfeasible(f"scene {scene.name}: the stock has no usable piece (metal and thickness known)")
    branching = [1] * an.corrugations
    specs = strips_for(scene, an, branching, rules.tol_l)
    need = sum(float(np.trapezoid(s.widths, s.stations)) for s in specs)
    have = float(cand.area[cand.frag < 0].sum())
    if need > have:
        raise DesignInfeasible(f"scene {scene.name}: stock too small: the surface needs about {need:.2f} m^2 of sheet, "
                               f"the stock has {have:.2f} m^2 (deficit {need - have:.2f} m^2)")
    n = an.corrugations
    branching, lanes = [1] * n, [1] * n
    # per corrugation, the (branch, lanes) tried in order: full depth first (more lanes of
    # narrower strips), then branched (shallower); (2, 1) needs the widths of (1, 2) but only
    # half the depth, so branching is the fallback for what lanes cannot fill
    configs = [(k, m) for k in range(1, max(1, params.max_branch) + 1) for m in range(1, max(1, params.max_lanes) + 1)]
    plans = _plans(configs, params)
    splits: list = [None] * n
    specs = strips_for(scene, an, branching, rules.tol_l, lanes)
    se = _Search(specs, cand, rules, params)
    se.improve_budget = max(1, params.improve_nodes // max(n, 1))
    attempts = 0
    for c in range(n):
        failed: set[int] = set()
        done = False
        for branching[c], lanes[c], splits[c] in plans:
            # k branches of m lanes each give the same strips, widths and rises as k' x m'
            # with k m = k' m' (the (2, 1) flank quarters are the (1, 2) lanes): a product
            # that failed fails again
            if splits[c] is None and branching[c] * lanes[c] in failed:
                continue
            attempts += 1
            specs = strips_for(scene, an, branching, rules.tol_l, lanes, splits)
            begin, end = _range_of(specs, c)
            se.set_specs(specs, begin)
            if _widths_available(se, begin, end) and se.run(begin, end):
                done = True
                break
            if splits[c] is None:
                failed.add(branching[c] * lanes[c])
            if _DEBUG:
                print("attempt", attempts, "fail", se.fail, "branching", branching, "lanes", lanes, "nodes", se.nodes)
        if not done and params.complete:
            # the ranked search is incomplete (it fails fast); before giving up, complete
            # backtracking on each configuration that passes the width screen, in the same
            # order, sharing one node budget
            left = params.max_nodes
            splits[c] = None
            for branching[c], lanes[c] in configs:
                if left <= 0:
                    break
                specs = strips_for(scene, an, branching, rules.tol_l, lanes)
                begin, end = _range_of(specs, c)
                se.set_specs(specs, begin)
                if not _widths_available(se, begin, end, need=1):
                    continue
                attempts += 1
                n0 = se.nodes
                if se.run(begin, end, complete=True, budget=left):
                    done = True
                    break
                left -= se.nodes - n0
        if not done:
            splits[c] = None
            raise DesignInfeasible(
                f"scene {scene.name}: corrugation {c} cannot be filled with up to {configs[-1][0]} branches of "
                f"{configs[-1][1]} lanes per flank{' or split at a station' if params.split_at else ''} "
                f"({attempts} attempts, {se.nodes} nodes): "
                + _deficit(specs, cand, rules, se.fail))
    nodes, backtracks = se.nodes, se.backtracks
    strips = _placed_records(se)
    used_pieces = set()
    used_keys = set()
    for row in strips:
        for p in row:
            used_pieces.add(p.piece_id)
            used_keys.add(p.key)
    unused = tuple(p.id for p in pieces if p.id not in used_pieces)
    offcuts = tuple(k for k, pid, fr in zip(cand.keys, cand.piece_ids, cand.frag)
                    if fr >= 0 and pid in used_pieces and k not in used_keys and
                    any(f"{pid}#" in u for u in used_keys))
    layout = Layout(scene=scene.name, strips=tuple(tuple(r) for r in strips), specs=tuple(specs), unused=unused,
                    offcuts=offcuts, params=params)
    cost = layout_cost(layout, cand)
    built = [float(sp.depths[0]) for sp in specs]
    stats = {"nodes": nodes, "backtracks": backtracks, "attempts": attempts, "branching": branching, "lanes": lanes,
             "splits": [list(x) if x else None for x in splits],
             "built_support_depth": max(built), "built_support_depth_min": min(built),
             "first_nodes": se.first_nodes, "seconds": round(time.perf_counter() - t0, 4),
             "pieces_used": len(used_keys), "support_depth": an.support_depth,
             "corrugations": an.corrugations, "strips": len(specs)}
    return replace(layout, cost=cost, stats=stats)
