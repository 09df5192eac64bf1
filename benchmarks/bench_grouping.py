"""Grouping search benchmark: canopy timing, a 2,000-piece stock, and the gap to CP-SAT.

Run: ``.venv/bin/python benchmarks/bench_grouping.py [--quick]``.  Prints

* the canopy scene with ``canopy-243`` stock: grouping time (median of 7, classification
  done before), and the same search with the width index switched off (every option
  scanned at every slot) as the baseline measured in the same run; the built depth at the
  support against the ideal one, and the search without lanes (branching only);
* the canopy scene with ``random-2000`` stock: grouping time (median of 3);
* the generative loop's case: the canopy grouped with random genomes decoded by
  :func:`twin.design.genome.decode` and no classifications passed (as the loop's evaluator
  does), median CPU per genome (min of 2), against the same calls with the stock/scene memos
  cleared before each (what every candidate paid before them), same layouts asserted;
* station splits: a one-corrugation arch on a stock of wide and half-width sheets that no
  whole-length lane count fills, with and without ``split_at``; the same without lanes
  (``max_lanes=1``), where only a branch transition fills;
* case IV: E·t of the placed sheets (area-weighted) per fifth of the canopy's span from the
  support, default ``w_support`` against 0, and Spearman's rank correlation;
* small instances (2 strips x 0.6 m of the arch scene, 12/25/40 pieces drawn from
  ``arch-60``, seeds 0-2): the heuristic (8 restarts) against the CP-SAT reference (2
  workers, 40 s limit): both objectives, the gap, CP-SAT's status and bound.
"""

from __future__ import annotations

import statistics
import sys
import time
from dataclasses import replace
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from twin.design import placement  # noqa: E402
from twin.design.cpsat import small_instance, solve_exact  # noqa: E402
from twin.design.grouping import group, search  # noqa: E402
from twin.design.scene import load_scene  # noqa: E402
from twin.records.design import GroupingParams  # noqa: E402
from twin.errors import DesignInfeasible  # noqa: E402
from twin.stock.classify import classify_many  # noqa: E402
from twin.stock.synth import synthesize  # noqa: E402


def timed(fn, n):
    """Median wall time and median CPU time (process_time: less sensitive to a shared machine)."""
    ts, cs = [], []
    out = None
    for _ in range(n):
        t, c = time.perf_counter(), time.process_time()
        out = fn()
        ts.append(time.perf_counter() - t)
        cs.append(time.process_time() - c)
    return statistics.median(ts), statistics.median(cs), out


def clear_memos() -> None:
    from twin.design import analysis, grouping

    grouping._MEMO.clear()
    analysis._GEOMETRY.clear()
    analysis._ANALYSES.clear()


def genome_case(sc, n: int) -> None:
    import numpy as np

    from twin.design.genome import N_GENES, decode

    pieces = synthesize(sc.stock, 0)
    rng = np.random.default_rng(0)
    P = [decode(rng.random(N_GENES), pieces, seed=0) for _ in range(n)]

    def run(cold: bool):
        cpu, lays = [], []
        for prm in P:
            best = None
            for _ in range(2):
                if cold:
                    clear_memos()
                c = time.process_time()
                try:
                    lay = group(sc, pieces, None, prm)
                except DesignInfeasible:  # the loop scores such a genome infeasible: timed all the same
                    lay = None
                dt = time.process_time() - c
                best = dt if best is None else min(best, dt)
            cpu.append(best)
            lays.append(lay)
        return statistics.median(cpu), lays

    c_warm, L_warm = run(False)
    c_cold, L_cold = run(True)
    assert all((a is None and b is None) or (a is not None and b is not None and a.strips == b.strips)
               for a, b in zip(L_warm, L_cold))
    infeasible = sum(x is None for x in L_warm)
    L_warm = [x for x in L_warm if x is not None]
    print(f"canopy / canopy-243, {n} random genomes (the loop's calls): grouping {c_warm * 1e3:.0f} ms CPU median; "
          f"memos cleared each call {c_cold * 1e3:.0f} ms (x{c_cold / c_warm:.1f}); same layouts; "
          f"{infeasible} infeasible (DesignInfeasible, timed too); mean cost "
          f"{statistics.mean(x.cost for x in L_warm):.3f} m^2, mean placements "
          f"{statistics.mean(len(x.placed()) for x in L_warm):.1f}, nodes median "
          f"{statistics.median(x.stats['nodes'] for x in L_warm):.0f}")


def split_case() -> None:
    from twin.records.stock import Piece

    def rect(pid, L, W):
        return Piece(pid, ((0.0, 0.0), (L, 0.0), (L, W), (0.0, W)), 0.001, "galvanized_steel", "light_grey")

    pieces = [rect(f"W{i}", L, 0.43) for i, L in enumerate([0.5, 0.6, 0.55, 0.65, 0.5, 0.6])]
    pieces += [rect(f"N{i}", L, 0.215) for i, L in enumerate([0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6] * 2)]
    sc = load_scene(ROOT / "scenes" / "arch.toml")
    p = GroupingParams(corrugations=1, allow_partition=False, split_at=())  # without splits
    c = time.process_time()
    try:
        group(sc, pieces, None, p)
        plain = "found a layout"
    except DesignInfeasible:
        plain = "DesignInfeasible"
    c_plain = time.process_time() - c
    _, c_split, L = timed(lambda: group(sc, pieces, None, replace(p, split_at=(0.25, 0.5, 0.75))), 3)
    print(f"station split (arch, 1 corrugation, 6 wide + 14 half-width sheets): without splits {plain} "
          f"({c_plain * 1e3:.0f} ms CPU); split_at (0.25, 0.5, 0.75): "
          f"split {L.stats['splits'][0]} (a, branches, lanes after; lanes before {L.stats['lanes'][0]}), "
          f"{len(L.placed())} placements, cost {L.cost:.3f} m^2, {c_split * 1e3:.0f} ms CPU")
    q = replace(p, max_lanes=1)  # no lanes: only a branch transition takes the half-width sheets
    try:
        group(sc, pieces, None, q)
        plain = "found a layout"
    except DesignInfeasible:
        plain = "DesignInfeasible"
    _, c_branch, LB = timed(lambda: group(sc, pieces, None, replace(q, split_at=(0.25, 0.5, 0.75))), 3)
    print(f"branch transition (the same, max_lanes=1): without splits {plain}; split_at: split "
          f"{LB.stats['splits'][0]} from {LB.stats['branching'][0]} branch(es), {len(LB.placed())} placements, "
          f"cost {LB.cost:.3f} m^2, {c_branch * 1e3:.0f} ms CPU")


def case_iv(sc, pieces, cls) -> None:
    import numpy as np
    from scipy.stats import spearmanr

    from twin.stock.materials import get_material

    for ws in (GroupingParams().w_support, 0.0):
        L = group(sc, pieces, cls, GroupingParams(seed=0, w_support=ws))
        x, y, w = [], [], []
        for row in L.strips:
            for q in row:
                x.append((q.start + q.length / 2) / L.specs[q.strip].stations[-1])
                y.append(get_material(q.metal).youngs_modulus * q.thickness)
                w.append(q.length * 0.5 * sum(q.widths))
        x, y, w = map(np.asarray, (x, y, w))
        band = np.minimum((x * 5).astype(int), 4)
        prof = [np.average(y[band == b], weights=w[band == b]) / 1e6 for b in range(5)]
        print(f"case IV, w_support {ws}: E*t (MN/m, area-weighted) by fifth of the span from the support: "
              + " ".join(f"{v:.0f}" for v in prof) + f"; Spearman(a, E*t) {spearmanr(x, y).statistic:+.2f}, "
              f"cost {L.cost:.2f} m^2")


def main(quick: bool = False) -> None:
    sc = load_scene(ROOT / "scenes" / "canopy.toml")
    pieces = synthesize("canopy-243", 0)
    cls = classify_many(pieces)
    p = GroupingParams(seed=0)
    t_idx, c_idx, L = timed(lambda: group(sc, pieces, cls, p), 7)
    placement.INDEXED = False
    t_scan, c_scan, L2 = timed(lambda: group(sc, pieces, cls, p), 3)
    placement.INDEXED = True
    assert L2.strips == L.strips
    print(f"canopy / canopy-243: grouping {t_idx * 1e3:.0f} ms wall, {c_idx * 1e3:.0f} ms CPU median (floor 200 ms); "
          f"full scan {t_scan * 1e3:.0f} ms wall, {c_scan * 1e3:.0f} ms CPU (index speed-up x{c_scan / c_idx:.2f}); "
          f"{len(L.placed())} placements in {len(L.specs)} strips, "
          f"branching {L.stats['branching']}, lanes {L.stats['lanes']}, {L.stats['nodes']} nodes, cost {L.cost:.3f} m^2, "
          f"ideal support depth {L.stats['support_depth']:.3f} m, built {L.stats['built_support_depth_min']:.3f}–"
          f"{L.stats['built_support_depth']:.3f} m")
    t_b, c_b, LB1 = timed(lambda: group(sc, pieces, cls, replace(p, max_lanes=1)), 3)
    print(f"canopy / canopy-243, lanes off (branching only, the earlier search): {t_b * 1e3:.0f} ms wall, "
          f"{c_b * 1e3:.0f} ms CPU; branching {LB1.stats['branching']}, splits {LB1.stats['splits']}, built support depth "
          f"{LB1.stats['built_support_depth_min']:.3f}–{LB1.stats['built_support_depth']:.3f} m")
    genome_case(sc, 8 if quick else 20)
    split_case()
    case_iv(sc, pieces, cls)
    big = synthesize("random-2000", 0)
    bcls = classify_many(big)
    t_big, c_big, LB = timed(lambda: group(sc, big, bcls, p), 3)
    placement.INDEXED = False
    t_bs, c_bs, _ = timed(lambda: group(sc, big, bcls, p), 1)
    placement.INDEXED = True
    print(f"canopy / random-2000: grouping {t_big * 1e3:.0f} ms wall, {c_big * 1e3:.0f} ms CPU median (floor 2000 ms); "
          f"full scan {c_bs * 1e3:.0f} ms CPU (x{c_bs / c_big:.2f}); {len(LB.placed())} placements, "
          f"{LB.stats['nodes']} nodes")
    sizes = (12, 25) if quick else (12, 25, 40)
    seeds = (0,) if quick else (0, 1, 2)
    print("gap to CP-SAT (2 strips x 0.6 m):")
    print(" pieces seed  heuristic_m2  heur_ms  cpsat_m2  status    bound_m2  cpsat_s  gap_%")
    gaps = []
    for n in sizes:
        for seed in seeds:
            specs, cand, rules, params = small_instance(n, 2, seed, length=0.6)
            prm = replace(params, restarts=8)
            t = time.perf_counter()
            h = search(specs, cand, rules, prm)
            th = time.perf_counter() - t
            r = solve_exact(specs, cand, rules, prm, time_limit=40, hint=h if h.ok else None, workers=2)
            gap = (h.cost - r.cost) / r.cost * 100 if h.ok and r.cost < float("inf") else float("nan")
            if r.status == "OPTIMAL" and h.ok:
                gaps.append(gap)
            print(f" {n:6d} {seed:4d}  {h.cost:12.4f}  {th * 1e3:7.0f}  {r.cost:8.4f}  {r.status:8s}  {r.bound:8.4f}"
                  f"  {r.seconds:7.1f}  {gap:5.2f}")
    if gaps:
        print(f"max gap over instances CP-SAT solved to optimality: {max(gaps):.2f} % (floor 5 %), "
              f"mean {statistics.mean(gaps):.2f} %, n = {len(gaps)}")


if __name__ == "__main__":
    main("--quick" in sys.argv)
