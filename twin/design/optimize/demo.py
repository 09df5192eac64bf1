"""Demo stage ``optimise``: a small generative run for the arch and the canopy, the
report, and the selection of the best canopy solution (its pieces reserved).

Sizes: population 8 × 3 generations per scene (``--quick``: the canopy only, 4 × 1); the
front's best :data:`REFINE_TOP` are evaluated again on their settled form
(:func:`twin.design.optimize.refine.refine_front`; nothing to do in the default screened
run, whose near-feasible candidates were evaluated on their settled form already).
Writes ``OUT/optimise/<scene>/`` (archive, pareto.json, report.html, solutions/) and
``OUT/optimise/selection/``; later stages find ``ctx.state["selection"]["dir"]``.
"""

from __future__ import annotations

import json
from pathlib import Path

__all__ = ["run"]

#: the demo refines the front's best three on their settled form (~0.5 s each)
REFINE_TOP = 3


def run(ctx) -> None:
    from twin.design.optimize.driver import RunConfig, pareto, run as run_loop
    from twin.design.optimize.evaluator import DesignEvaluator
    from twin.design.optimize.refine import refine_front
    from twin.design.optimize.report import solution_id, write_report
    from twin.records import write_json_atomic

    root = Path(__file__).resolve().parents[3] / "scenes"
    scenes = ("canopy",) if ctx.quick else ("arch", "canopy")
    pop, gen = (4, 1) if ctx.quick else (8, 3)
    res = {}
    best_dir = None
    for name in scenes:
        out = ctx.out / "optimise" / name
        if out.exists():
            import shutil

            shutil.rmtree(out)
        ev = DesignEvaluator(str(root / f"{name}.toml"), seed=ctx.seed)
        a = run_loop(ev, out, RunConfig(pop=pop, gen=gen, seed=ctx.seed), workers=2)
        a.set_meta("evaluator", {"scene_path": ev.scene_path, "stock": ev.stock, "seed": ev.seed,
                                 "formfind_seconds": ev.formfind_seconds, "formfind": ev.formfind})
        front = pareto(a)  # ranked once: the report and the selection use the same list
        refined = refine_front(out, a, ev, front, top=REFINE_TOP)  # a fast loop's best, on their settled form
        report = write_report(out, a, ranked=front)
        par = json.loads((out / "pareto.json").read_text())
        res[name] = {"evaluated": par["evaluated"], "feasible": par["feasible"], "front": len(par["solutions"]),
                     "report": str(report), "best": par["solutions"][0] if par["solutions"] else None,
                     "refined": par.get("refined")}
        ctx.log(f"optimise {name}: {par['evaluated']} evaluated, {par['feasible']} feasible, "
                f"{len(par['solutions'])} on the front -> {report}")
        fd = (par.get("refined") or {}).get("objectives", {}).get("deflection_mm")
        if fd:
            ctx.log(f"optimise {name}: the front's best {par['refined']['refined']} on their settled form: deflection "
                    f"{fd['median_rel']:.0%} median off the fast form's (largest {fd['max_rel']:.0%}), feasible "
                    f"{par['refined']['feasible_fast']} fast / {par['refined']['feasible_settled']} settled")
        if name == scenes[-1]:
            # the best of the front that is still feasible on its settled form (else the best)
            pick = next((c for c in front[:REFINE_TOP] if (refined.get(solution_id(c)) or {}).get("feasible")),
                        front[0] if front else _least_violating(a))
            if pick is not None:
                best_dir = (Path(pick.files["formfound"]).parent, solution_id(pick), name, pick)
                if not pick.feasible:
                    ctx.log(f"optimise {name}: no feasible candidate in this small run; selecting the least "
                            f"violating one, {solution_id(pick)} ({pick.reason})")
    if best_dir is not None:
        import shutil

        src, sid, name, pick = best_dir
        sel = ctx.out / "optimise" / "selection"
        if sel.exists():
            shutil.rmtree(sel)
        shutil.copytree(src, sel)
        # the refinement step: the selection on its settled form (the run's where it has one:
        # the front's refinement, a screened candidate's own; else form-found again) before it
        # is fabricated
        from twin.design.optimize.evaluator import refine_solution
        from twin.design.optimize.refine import settled_of

        refined = refine_solution(sel, str(root / f"{name}.toml"), seed=ctx.seed, **settled_of(a, sid, src))
        ctx.log(f"optimise: selection {sid} refined ({refined['refined']['mode']} form): deflection "
                f"{refined['objectives']['deflection_mm']:.1f} mm, feasible {refined['feasible']}")
        layout = json.loads((sel / "layout.json").read_text())
        pieces = sorted({p["piece_id"] for strip in layout["strips"] for p in strip})
        reserved = 0
        if name == "canopy":
            from twin.stock.inventory import Inventory

            with Inventory.open(ctx.db, create=False) as inv:
                have = set(inv.ids())
                mine = [p for p in pieces if p in have]
                inv.reserve(mine, f"demo:{sid}")
                reserved = len(mine)
        info = {"scene": name, "id": sid, "pieces": pieces, "reserved": reserved, "feasible": pick.feasible,
                "objectives": pick.objectives, "constraints": pick.constraints, "reason": pick.reason}
        tr = refined.get("support_trend")
        if tr:  # the check: deeper corrugation and stiffer sheet toward the support
            info["support_trend"] = {k: tr["spearman"][k] for k in tr["spearman"]}
            ctx.log(f"optimise: selection {sid} toward the support: Spearman rho (vs distance) "
                    + ", ".join(f"{k} {v:+.2f}" for k, v in info["support_trend"].items())
                    + " (negative: grows toward the support)")
        write_json_atomic(sel / "selection.json", info)
        ctx.state["selection"] = {"dir": sel, "scene": name, "id": sid}
        res["selection"] = {k: v for k, v in info.items() if k != "pieces"} | {"pieces": len(pieces)}
    ctx.results["optimise"] = res


def _least_violating(archive):
    """The evaluated candidate with the smallest worst constraint violation (files present),
    among those that can be fabricated first: cuts inside their stock (``boundary``), planar
    faces (``planarity``) and joint flaps that can be bent (``joint_bend``) — a structural
    shortfall is the designer's call, a cut outside its sheet cannot be made."""
    import math

    ok = [c for c in archive.candidates() if c.files.get("formfound")
          and all(math.isfinite(v) for v in c.constraints.values())]

    def key(c):
        unbuildable = any(c.constraints.get(k, 0.0) > 0 for k in ("boundary", "planarity", "joint_bend"))
        return (unbuildable, max(c.constraints.values()))

    return min(ok, key=key, default=None)
