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
or its branch count at a station (:func:`twin.design.analysis.strips_for`, :func:`_plans`).
The ranked search is incomplete on purpose (it fails fast); before giving up, a complete
backtracking pass (every fitting option, no retry limits) runs within a node budget
(:func:`search` always, :func:`group` with ``params.complete_nodes`` > 0); when nothing
helps, :class:`DesignInfeasible` names the deficit.  After the first complete corrugation
the search goes on as branch and bound for a node budget, then a swap pass replaces pieces by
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
from dataclasses import replace
from typing import Sequence

import numpy as np

from twin.design import placement
from twin.design.backtrack import _Placed, _placed_records, _Search  # noqa: F401  (re-exported)
from twin.design.placement import (TYPE_COST, Candidates, Rules, _Options, _req, _spec_arrays,  # noqa: F401
                                   build_candidates, check_layout, fold_stations, layout_cost, rules_for,
                                   slot_options)
from twin.errors import DesignInfeasible
from twin.records.design import DesignScene, GroupingParams, Layout, StripSpec
from twin.records.stock import Classification, Piece

__all__ = ["Candidates", "Rules", "build_candidates", "rules_for", "slot_options", "search", "group",
           "layout_cost", "check_layout", "fold_stations", "TYPE_COST", "placement"]

_DEBUG = False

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
    the corrugation built one way up to span parameter ``a`` and another from there onward
    (wide pieces where they fit, narrow ones where the stock forces it, in either
    direction), at each ``a`` of ``split_at`` in turn.  First the lane splits, which keep
    the branch count, so the depth is continuous across the transition joint; then the
    branch splits (the paper's branching: one corrugation into ``k2`` of the same total
    width, or the reverse, unlaned; the branch counts a multiple of one another, so every
    seam of the wider part runs on across the transition), which change the depth there
    and fold the wider part's end faces into a fan (:mod:`twin.design.meshgraph`).  A
    branch split needs the strip widths of the lane split with the same product, but no
    lengthwise (flat) seams: it is what fills where ``max_lanes`` is 1, or where the
    lanes' side-by-side pieces do not.
    """
    out: list[tuple[int, int, tuple | None]] = []
    lanes = sorted({m for k, m in configs if k == 1})
    ks = sorted({k for k, m in configs})
    at = [float(a) for a in params.split_at if 0.0 < float(a) < 1.0]
    for k, m in configs:
        out.append((k, m, None))
        if k == 1 and m == lanes[-1]:
            out += [(1, m1, (a, 1, m2)) for a in at for m1 in lanes for m2 in lanes if m1 != m2]
            pairs = sorted(((k1, k2) for k1 in ks for k2 in ks if k1 != k2 and max(k1, k2) % min(k1, k2) == 0),
                           key=lambda p: (p[0] > p[1], max(p), p))
            out += [(k1, 1, (a, k2, 1)) for a in at for k1, k2 in pairs]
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
        if not done and params.complete and params.complete_nodes > 0:
            # the ranked search is incomplete (it fails fast); before giving up, complete
            # backtracking on each configuration that passes the width screen, in the same
            # order, sharing one node budget
            left = params.complete_nodes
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
