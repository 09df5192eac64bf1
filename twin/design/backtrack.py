"""The backtracking search over fixed strips, and its placements as records.

:class:`_Search` is the engine of :mod:`twin.design.grouping` (which tries lanes, branching
and splits around it) and holds the placement the CP-SAT reference returns: depth-first over
the strips' slots, ranked options per slot (:mod:`twin.design.placement` says what fits),
backtracking with back-jumps, branch and bound after the first layout, a swap pass, and a
complete mode without the ranked search's limits.  :func:`_placed_records` turns its state
into :class:`~twin.records.design.PlacedPiece` rows with their fold lines.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.design.analysis import neighbours
from twin.design.placement import (Candidates, Rules, _lerp, _Options, _req, _slot_options, _spec_arrays, fold_stations,
                                   spaced_folds)
from twin.records.design import GroupingParams, PlacedPiece, StripSpec

__all__ = ["_Placed", "_Search", "_placed_records"]

_LOG15 = math.log(1.5)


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
        # what depends on the candidates alone is kept on them (the loop searches one stock
        # with thousands of parameter sets): the option index and who shares material
        cache = cand.__dict__.setdefault("_search_cache", {})
        if rules.allow_mirror not in cache:
            cache[rules.allow_mirror] = _Options(cand, rules.allow_mirror)
        self.opts = cache[rules.allow_mirror]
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
        self._block = np.zeros(len(c), dtype=int)
        cache = c.__dict__.setdefault("_search_cache", {})
        if "shares" in cache:
            self._shares = cache["shares"]
            return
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
        cache["shares"] = self._shares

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
        w_end = w0 + (o.w1[idx] - w0) * np.minimum(np.maximum(ell / L, 0.0), 1.0)  # np.clip: 8x slower on small arrays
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
                    fr = np.minimum(np.maximum(pl.ell / o.L[idx], 0.0), 1.0)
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


def _req1(sa, t: float, f: float) -> float:
    """:func:`twin.design.placement._req` at one station (the same arithmetic)."""
    h2, hh = sa.at(t)
    return float(np.sqrt(h2 + (hh * f) ** 2))


def _placed_records(search: _Search) -> list[list[PlacedPiece]]:
    c, o, rules = search.cand, search.opts, search.rules
    joints = [[pl.t + pl.ell - rules.overlap / 2 for pl in strip[:-1]] for strip in search.strips]
    # staggering: the neighbours' joints in their strips are this piece's fold lines; a
    # split's transition joint is not (the mesh graph puts a side vertex where it meets a
    # neighbour): paired in order with the other side's joints it would skew the fold lines
    # (a canopy piece's fold ran 0.25 m oblique to a neighbour corrugation's split station)
    side_joints = [[sorted(j for k in nb for j in joints[k]) for nb in (search.left[s], search.right[s])]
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
            # no sliver faces: the mesh ends at the joint stations (overlap/2 in from an end
            # lapped over a neighbour in the strip)
            m0 = f0 + (rules.overlap / 2 if k > 0 else 0.0)
            m1 = f1 - (rules.overlap / 2 if k < len(strip) - 1 else 0.0)
            fst = spaced_folds(fst, m0, m1, rules.min_fold_gap)
            if spec.transition_length > 0.0:  # the piece meeting a branch transition: no fold near it
                if spec.joined[1] and k == len(strip) - 1:
                    fst = [f for f in fst if max(f) <= spec.length - spec.transition_length]
                elif spec.joined[0] and k == 0:
                    fst = [f for f in fst if min(f) >= spec.start + spec.transition_length]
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
                required_widths=(_req1(sa, t0, f), _req1(sa, t1, f)),
                fold_depth=h, fold_lines=tuple(lines), fold_stations=tuple((float(a), float(b)) for a, b in fst),
                quad=tuple((float(x), float(y)) for x, y in quad), metal=c.metal[ci], thickness=float(c.thickness[ci]),
            ))
        out.append(row)
    return out
