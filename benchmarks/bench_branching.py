"""Branch transitions without lanes: how often a split that changes the branch count is
found, and how often its shell form-finds.

Usage: ``.venv/bin/python benchmarks/bench_branching.py [--quick]``.  For each of the four
scenes, its stock preset drawn with seeds 0-2 (``--quick``: seed 0) and the analysis's
corrugation count plus 0-3, the grouping runs with ``max_lanes=1`` (a flank is one strip,
so only branching takes narrower sheets; grouping seed = stock seed), and every layout
with a branch transition is form-found fast and settled.  Prints one row per case and a
summary per scene: layouts, those with transitions (and how many transitions), converged
fast / settled, the largest settled fold error and mountain/valley violation count, the
fans' folds (:func:`fan_errors`: how many end more than 30 deg off the bend the mesh graph
gave them, how many bent the other way, the largest error), and for each failure its
tangled faces and boundary violations.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def fan_errors(graph, res) -> list[tuple[float, float]]:
    """``(assigned, reached)`` signed bend (deg, + mountain) of every fan fold of ``graph``
    (the diagonal folds of a branch transition's fan: the folds that end on a joint's vertex,
    which no staggering fold does), reached in the form-found ``res``
    (:func:`twin.design.meshgraph.fold_bends` of its relaxed vertices)."""
    from dataclasses import replace

    import numpy as np

    from twin.design.formfind.bridge import model_from_graph
    from twin.design.meshgraph import fold_bends

    on_joint = {v for e in graph.neighbour_edges if e.kind == "joint" for v in (*e.a, *e.b)}
    fan = [k for k, fe in enumerate(graph.fold_edges) if fe.v0 in on_joint or fe.v1 in on_joint]
    _, info = model_from_graph(graph, None)
    P = np.asarray(res.vertices)[np.asarray(info["vertex_of"])]
    reached = np.degrees(fold_bends(replace(graph, vertices_3d=tuple(map(tuple, P.tolist())))))
    return [(float(np.degrees(graph.fold_edges[k].target_angle)) * (1 if graph.fold_edges[k].kind == "mountain" else -1),
             float(reached[k])) for k in fan]


def sweep(seeds: range) -> list[dict]:
    from twin.design.analysis import analyse, branch_changes
    from twin.design.cli import DesignInputs
    from twin.design.formfind.bridge import form_find_graph
    from twin.errors import TwinError
    from twin.records import GroupingParams

    rows = []
    for scene in ("arch", "canopy", "saddle", "vault3"):
        for seed in seeds:
            inp = DesignInputs(ROOT / "scenes" / f"{scene}.toml", seed=seed)
            n0 = analyse(inp.scene).corrugations
            for corr in range(n0, n0 + 4):
                row = {"scene": scene, "seed": seed, "corrugations": corr}
                try:
                    layout, graph = inp.layout(GroupingParams(seed=seed, corrugations=corr, max_lanes=1))
                except TwinError:
                    rows.append({**row, "layout": False})
                    continue
                row.update(layout=True, transitions=len(branch_changes(layout.specs)))
                if row["transitions"]:
                    for mode in ("fast", "settled"):
                        try:
                            ff, res = form_find_graph(graph, inp.scene, mode=mode, max_seconds=20.0)
                        except TwinError as exc:
                            row[mode] = {"converged": False, "error": str(exc)[:120]}
                            continue
                        r = ff.residuals
                        fan = fan_errors(graph, res)
                        row[mode] = {"converged": ff.converged, "iterations": res.iterations,
                                     "mv": r["mountain_valley_violations"],
                                     "fold_error_deg": round(r["max_fold_angle_error_deg"], 1),
                                     "violations": r["boundary_violations"], "tangled": r["tangled_faces"],
                                     "fan_folds": len(fan), "fan_off30": sum(abs(b - a) > 30 for a, b in fan),
                                     "fan_flipped": sum(abs(a) >= 10 and a * b < 0 for a, b in fan),
                                     "fan_error_deg": round(max((abs(b - a) for a, b in fan), default=0.0), 1)}
                print(json.dumps(row), flush=True)
                rows.append(row)
    return rows


def summary(rows: list[dict]) -> None:
    tot = [0, 0, 0, 0]
    for scene in ("arch", "canopy", "saddle", "vault3"):
        lay = [r for r in rows if r["scene"] == scene and r["layout"]]
        tr = [r for r in lay if r["transitions"]]
        fast = sum(r["fast"]["converged"] for r in tr)
        settled = sum(r["settled"]["converged"] for r in tr)
        fe = [r["settled"].get("fold_error_deg", float("nan")) for r in tr]
        mv = [r["settled"].get("mv", 0) for r in tr]
        print(f"{scene}: {len(lay)} layouts, {len(tr)} with transitions ({sum(r['transitions'] for r in tr)}), "
              f"converged fast {fast}, settled {settled}; settled fold error max {max(fe, default=0):.0f} deg, "
              f"m/v violations max {max(mv, default=0)}")
        for mode in ("fast", "settled"):
            fans = [r[mode] for r in tr if "fan_folds" in r[mode]]
            print(f"   {mode} fan folds {sum(f['fan_folds'] for f in fans)}: "
                  f"{sum(f['fan_off30'] for f in fans)} more than 30 deg off, "
                  f"{sum(f['fan_flipped'] for f in fans)} of 10 deg or more bent the other way, "
                  f"largest error {max((f['fan_error_deg'] for f in fans), default=0):.0f} deg")
        for r in tr:
            for mode in ("fast", "settled"):
                if not r[mode]["converged"]:
                    print(f"   not converged: seed {r['seed']}, {r['corrugations']} corrugations, {mode}: "
                          f"{r[mode].get('tangled', '-')} tangled, {r[mode].get('violations', '-')} outside"
                          + (f", {r[mode]['error']}" if "error" in r[mode] else ""))
        tot = [tot[0] + len(lay), tot[1] + len(tr), tot[2] + fast, tot[3] + settled]
    print(f"all: {tot[0]} layouts, {tot[1]} with branch transitions, converged fast {tot[2]}, settled {tot[3]}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="stock seed 0 only")
    args = ap.parse_args()
    summary(sweep(range(1) if args.quick else range(3)))


if __name__ == "__main__":
    main()
