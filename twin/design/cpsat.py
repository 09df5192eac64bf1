"""The exact reference: the grouping search's placement problem as an OR-Tools CP-SAT model.

Same rules as :mod:`twin.design.grouping` (width within ``-tol_w .. +width_trim`` at both
ends for the piece's own fold depth, staggering against the left neighbour's mid-points
with the first slot choosing the offset, trimming, long side, use at most once, fragments),
same objective (consumed stock area weighted by type), on fixed strips (no branching).

Stations are integers in mm.  Required widths come from per-material tables on a 1 cm grid
looked up with ``AddElement`` at ``t // 10`` and ``e // 10`` (the width of a strip changes by
well under a millimetre per centimetre), so a CP-SAT layout is checked with a 2 mm slop.

Use on small instances (up to ~40 pieces, a few strips): the model has one boolean per
strip, slot and (piece, orientation).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from twin.design.backtrack import _Placed, _Search
from twin.design.placement import Candidates, Rules, _Options, _req, _spec_arrays
from twin.records.design import GroupingParams, StripSpec

__all__ = ["CpSatResult", "solve_exact"]


@dataclass
class CpSatResult:
    """Outcome of :func:`solve_exact`.

    Attributes:
        status: CP-SAT status name (``OPTIMAL``, ``FEASIBLE``, ``INFEASIBLE``, ``UNKNOWN``).
        cost: objective of the layout found (m^2), ``inf`` without one.
        bound: CP-SAT's lower bound on the objective (m^2).
        seconds: wall time of the solve.
        search: a :class:`twin.design.backtrack._Search` holding the placement (for records).
    """

    status: str
    cost: float
    bound: float
    seconds: float
    search: _Search | None


def solve_exact(specs: list[StripSpec], cand: Candidates, rules: Rules, params: GroupingParams | None = None,
                time_limit: float = 30.0, hint: _Search | None = None, seed: int = 0,
                workers: int = 1) -> CpSatResult:
    """Solve the placement exactly (within ``time_limit`` seconds; one worker is deterministic)."""
    from ortools.sat.python import cp_model

    params = params or GroupingParams()
    o = _Options(cand, rules.allow_mirror)
    m = cp_model.CpModel()
    MM = 1000
    ov = int(round(rules.overlap * MM))
    tolw = int(round(rules.tol_w * MM))
    trimw = int(round(rules.width_trim * MM))
    toll = int(round(rules.tol_l * MM))
    maxtrim = int(round(rules.max_trim * MM))
    minlen = int(round(rules.min_len * MM))
    Lmm = np.round(o.L * MM).astype(int)
    w0mm = np.round(o.w0 * MM).astype(int)
    w1mm = np.round(o.w1 * MM).astype(int)
    fvals = sorted(set(np.round(o.f, 9)))
    fgroup = np.array([fvals.index(v) for v in np.round(o.f, 9)])
    costs = np.round(cand.cost[o.ci] * 1e5).astype(int)

    X: dict[tuple[int, int], list[tuple[int, object]]] = {}
    use, last, T, ELL, E, M2 = {}, {}, {}, {}, {}, {}
    K = []
    for s, sp in enumerate(specs):
        Ls = int(round(sp.length * MM))
        sa = _spec_arrays(sp)
        # options that can start somewhere in this strip (width, long side)
        grid = np.linspace(0.0, sp.length, 41)
        okw = np.zeros(len(o.ci), dtype=bool)
        for x in grid:
            d = o.w0 - _req(sa, x, o.f)
            okw |= (d >= -rules.tol_w - 0.002) & (d <= rules.width_trim + 0.002)
        if sp.long_side != 0:
            okw &= ~((np.abs(o.asym) > rules.tol_l / 2) & (np.sign(o.asym) != -sp.long_side))
        opts_s = np.nonzero(okw)[0]
        lmin = max(float(np.min(o.L[opts_s])) if opts_s.size else 1.0, rules.min_len)
        k_s = int(min(10, math.ceil(sp.length / max(lmin - rules.overlap - rules.max_trim, 0.5 * lmin)) + 2))
        K.append(k_s)
        ncm = int(math.ceil(sp.length * 100)) + 2
        tables = {g: [int(round(float(_req(sa, i / 100.0, fvals[g])) * MM)) for i in range(ncm)]
                  for g in sorted(set(fgroup[opts_s].tolist()))}
        for k in range(k_s):
            use[s, k] = m.NewBoolVar(f"use{s}_{k}")
            last[s, k] = m.NewBoolVar(f"last{s}_{k}")
            T[s, k] = m.NewIntVar(0, Ls, f"t{s}_{k}")
            ELL[s, k] = m.NewIntVar(0, int(Lmm.max()) + 1, f"l{s}_{k}")
            E[s, k] = m.NewIntVar(0, Ls + int(Lmm.max()), f"e{s}_{k}")
            m.Add(E[s, k] == T[s, k] + ELL[s, k])
            M2[s, k] = m.NewIntVar(0, 2 * Ls + 2 * int(Lmm.max()), f"m2{s}_{k}")
            m.Add(M2[s, k] == 2 * T[s, k] + ELL[s, k])
            m.AddImplication(last[s, k], use[s, k])
            xs = []
            for oi in opts_s:
                xs.append((int(oi), m.NewBoolVar(f"x{s}_{k}_{oi}")))
            X[s, k] = xs
            m.Add(sum(v for _, v in xs) == use[s, k])
            Lsel = sum(int(Lmm[oi]) * v for oi, v in xs)
            # width at both ends, per material table
            tc = m.NewIntVar(0, ncm - 1, f"tc{s}_{k}")
            ec = m.NewIntVar(0, ncm - 1, f"ec{s}_{k}")
            ecl = m.NewIntVar(0, Ls, f"ecl{s}_{k}")
            m.AddMinEquality(ecl, [E[s, k], Ls])
            m.AddDivisionEquality(tc, T[s, k], 10)
            m.AddDivisionEquality(ec, ecl, 10)
            wr0, wr1 = {}, {}
            for g, tab in tables.items():
                wr0[g] = m.NewIntVar(0, 10 * MM, f"wr0_{s}_{k}_{g}")
                wr1[g] = m.NewIntVar(0, 10 * MM, f"wr1_{s}_{k}_{g}")
                m.AddElement(tc, tab, wr0[g])
                m.AddElement(ec, tab, wr1[g])
            for oi, v in xs:
                g = int(fgroup[oi])
                m.Add(w0mm[oi] - wr0[g] >= -tolw).OnlyEnforceIf(v)
                m.Add(w0mm[oi] - wr0[g] <= trimw).OnlyEnforceIf(v)
                Lo = int(Lmm[oi])
                wend = Lo * int(w0mm[oi]) + (int(w1mm[oi]) - int(w0mm[oi])) * ELL[s, k] - Lo * wr1[g]
                m.Add(wend >= -tolw * Lo).OnlyEnforceIf(v)
                m.Add(wend <= trimw * Lo).OnlyEnforceIf(v)
                m.Add(ELL[s, k] <= Lo).OnlyEnforceIf(v)
            # sequencing
            if k == 0:
                m.Add(use[s, k] == 1)
                m.Add(T[s, k] == 0)
            else:
                m.Add(use[s, k] == use[s, k - 1] - last[s, k - 1])
                m.Add(T[s, k] == E[s, k - 1] - ov).OnlyEnforceIf(use[s, k])
            # last piece: reaches the strip end, trimmed there
            m.Add(T[s, k] + Lsel >= Ls).OnlyEnforceIf(last[s, k])
            m.Add(E[s, k] == Ls).OnlyEnforceIf(last[s, k])
            if s == 0:
                nl = [use[s, k], last[s, k].Not()]
                m.Add(ELL[s, k] == Lsel).OnlyEnforceIf(nl)
                m.Add(E[s, k] <= Ls - minlen - 1).OnlyEnforceIf(nl)
                for oi, v in xs:
                    if Lmm[oi] < minlen:
                        m.Add(v == 0).OnlyEnforceIf(last[s, k].Not())
        m.Add(sum(last[s, k] for k in range(k_s)) == 1)
        # redundant: the pieces' lengths cover the strip and its laps (tightens the bound)
        m.Add(sum(int(Lmm[oi]) * v for k in range(k_s) for oi, v in X[s, k])
              >= Ls + ov * (sum(use[s, k] for k in range(k_s)) - 1))
        if s > 0:
            delta = m.NewBoolVar(f"delta{s}")
            for k in range(k_s):
                for d, dl in ((0, delta.Not()), (1, delta)):
                    j = k + d
                    lmode = m.NewBoolVar(f"lm{s}_{k}_{d}")
                    if j >= K[s - 1]:
                        m.Add(lmode == 1)
                    else:
                        far = m.NewBoolVar(f"far{s}_{k}_{d}")
                        m.Add(M2[s - 1, j] >= 2 * (Ls - minlen)).OnlyEnforceIf(far)
                        m.Add(M2[s - 1, j] < 2 * (Ls - minlen)).OnlyEnforceIf(far.Not())
                        m.AddBoolOr([use[s - 1, j].Not(), far]).OnlyEnforceIf(lmode)
                        m.AddImplication(lmode.Not(), use[s - 1, j])
                        m.AddImplication(lmode.Not(), far.Not())
                    m.Add(last[s, k] == lmode).OnlyEnforceIf([dl, use[s, k]])
                    if j < K[s - 1]:
                        lits = [dl, use[s, k], last[s, k].Not()]
                        Lsel = sum(int(Lmm[oi]) * v for oi, v in X[s, k])
                        m.Add(M2[s - 1, j] - 2 * T[s, k] >= 2 * minlen).OnlyEnforceIf(lits)
                        m.Add(2 * E[s, k] <= M2[s - 1, j] + ov).OnlyEnforceIf(lits)
                        m.Add(2 * E[s, k] >= M2[s - 1, j] + ov - 2 * toll).OnlyEnforceIf(lits)
                        m.Add(2 * (T[s, k] + Lsel) <= M2[s - 1, j] + ov + 2 * maxtrim).OnlyEnforceIf(lits)
                        trim = m.NewBoolVar(f"trim{s}_{k}_{d}")
                        m.Add(2 * E[s, k] == M2[s - 1, j] + ov).OnlyEnforceIf(lits + [trim])
                        m.Add(ELL[s, k] == Lsel).OnlyEnforceIf(lits + [trim.Not()])
    # each piece (or each fragment) at most once
    by_piece: dict[int, list] = {}
    for (s, k), xs in X.items():
        for oi, v in xs:
            by_piece.setdefault(int(cand.pidx[o.ci[oi]]), []).append((int(cand.frag[o.ci[oi]]), v))
    for _, lst in by_piece.items():
        whole = [v for f, v in lst if f < 0]
        for fr in (0, 1):
            part = [v for f, v in lst if f == fr]
            m.Add(sum(whole) + sum(part) <= 1)
    obj = []
    for (s, k), xs in X.items():
        for oi, v in xs:
            obj.append(int(costs[oi]) * v)
    m.Minimize(sum(obj))
    if hint is not None:
        chosen = {(s, k): pl.opt for s, row in enumerate(hint.strips) for k, pl in enumerate(row)}
        # map the hint's option indices (its own _Options) to ours by (candidate, rot, mir)
        key = {(int(o.ci[i]), int(o.rot[i]), int(o.mir[i])): i for i in range(len(o.ci))}
        for (s, k), xs in X.items():
            want = None
            if (s, k) in chosen:
                h = hint.opts
                want = key.get((int(h.ci[chosen[s, k]]), int(h.rot[chosen[s, k]]), int(h.mir[chosen[s, k]])))
            for oi, v in xs:
                m.AddHint(v, 1 if oi == want else 0)
    solver = cp_model.CpSolver()
    solver.parameters.max_time_in_seconds = float(time_limit)
    solver.parameters.num_workers = int(workers)
    solver.parameters.random_seed = int(seed)
    st = solver.Solve(m)
    name = solver.StatusName(st)
    if st not in (cp_model.OPTIMAL, cp_model.FEASIBLE):
        return CpSatResult(name, math.inf, solver.BestObjectiveBound() / 1e5 if st == cp_model.UNKNOWN else math.inf,
                           solver.WallTime(), None)
    se = _Search(specs, cand, rules, params)
    for s in range(len(specs)):
        row = []
        for k in range(K[s]):
            if not solver.Value(use[s, k]):
                break
            oi = next(oi for oi, v in X[s, k] if solver.Value(v))
            t = solver.Value(T[s, k]) / MM
            el = solver.Value(ELL[s, k]) / MM
            row.append(_Placed(int(oi), t, el))
        se.strips[s] = row
    se.opts = o
    cost = float(sum(cand.cost[o.ci[pl.opt]] for row in se.strips for pl in row))
    return CpSatResult(name, cost, solver.BestObjectiveBound() / 1e5, solver.WallTime(), se)


def small_instance(n_pieces: int = 30, n_strips: int = 2, seed: int = 0, scene: str = "arch",
                   stock: str = "arch-60", length: float = 1.0):
    """A small placement instance for the gap measurement: ``(specs, cand, rules, params)``.

    The first ``n_strips`` strips of the bundled scene, cut to their first ``length`` metres
    (its last strip's right seam made a free edge), and ``n_pieces`` pieces drawn (seeded)
    from the stock preset.
    """
    from dataclasses import replace
    from pathlib import Path

    from twin.design.analysis import analyse, strips_for
    from twin.design.grouping import build_candidates, rules_for
    from twin.design.scene import load_scene
    from twin.stock.classify import classify_many
    from twin.stock.synth import synthesize

    root = Path(__file__).resolve().parents[2]
    sc = load_scene(root / "scenes" / f"{scene}.toml")
    params = GroupingParams(seed=seed)
    an = analyse(sc, params)
    specs = []
    for sp in strips_for(sc, an, None, sc.tolerances.length)[:n_strips]:
        st = np.asarray(sp.stations)
        keep = st < length
        cut = lambda v: tuple(float(x) for x in np.append(np.asarray(v)[keep], np.interp(length, st, v)))  # noqa: E731
        specs.append(replace(sp, length=float(length), stations=cut(st), widths=cut(sp.widths), depths=cut(sp.depths)))
    specs[-1] = replace(specs[-1], seam_kinds=(specs[-1].seam_kinds[0], "edge"))
    pieces = synthesize(stock, 0)
    rng = np.random.default_rng(seed)
    pick = sorted(rng.choice(len(pieces), size=min(n_pieces, len(pieces)), replace=False).tolist())
    sub = [pieces[i] for i in pick]
    cand = build_candidates(sub, classify_many(sub), params.allow_partition)
    return specs, cand, rules_for(sc, params, an.cantilever), params
