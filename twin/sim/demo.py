"""``twin demo`` stage ``sim``: the rehearsal of the first pieces of the fabrication plan.

The spring-back table is made earlier, by the stage ``calibrate`` (:mod:`twin.sim.calibrate_demo`,
before ``fab``, so that the plan compensates with it).  This stage rehearses the first pieces
(3; ``--quick``: 1) of the plan the fab stage handed over in ``ctx.state["fab"]["plan"]`` (else
the bundled two-piece test plan) → ``OUT/sim/REH/rehearsal.json`` with pictures and a GIF per
piece.  Hands ``ctx.state["sim"]["rehearsal"]`` on.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["run"]


def _fallback_plan():
    import math

    from twin.fab.folds import plan_fold
    from twin.fab.tooling import DEFAULT_TOOLING
    from twin.records.fab import FabPlan, PiecePlan
    from twin.stock.materials import get_material

    pieces = []
    for pid, metal, t, L, W in (("D01", "aluminium", 0.001, 0.30, 0.16), ("D02", "galvanized_steel", 0.0005, 0.26, 0.14)):
        line = ((0.0, W / 2), (L, W / 2))
        fold = plan_fold(get_material(metal), t, math.radians(60), line, piece=pid, fold=0)
        pieces.append(PiecePlan(piece_id=pid, metal=metal, thickness=t, cut=((0, 0), (L, 0), (L, W), (0, W)),
                                mark=((0.01, 0.01), (L - 0.01, W - 0.01)), grip=(L / 2, W / 4, 0.0), folds=(fold,)))
    return FabPlan(pieces=tuple(pieces), tooling=DEFAULT_TOOLING, robot="KR 6 R900 sixx", source="twin.sim.demo")


def run(ctx) -> None:
    from twin.records import write_json_atomic
    from twin.sim.rehearse import rehearse_plan

    out = Path(ctx.out) / "sim"
    out.mkdir(parents=True, exist_ok=True)
    fab = ctx.state.get("fab") or {}
    plan = fab.get("plan") or _fallback_plan()
    n = 1 if ctx.quick else 3
    ids = [p.piece_id for p in plan.pieces[:n]]
    reh = rehearse_plan(plan, ids, seed=ctx.seed, out=out / "REH", media=True, plan_label=str(fab.get("dir", "")))
    reh_path = write_json_atomic(out / "REH" / "rehearsal.json", reh.to_dict())
    sb = (ctx.state.get("sim") or {}).get("springback")
    used: dict[str, int] = {}
    for p in plan.pieces:
        for f in p.folds:
            used[f.springback_table or "?"] = used.get(f.springback_table or "?", 0) + 1
    ctx.results["sim"] = {
        "springback_table": str(sb) if sb else None,
        "plan_folds_per_springback_table": used,
        "rehearsal": str(reh_path),
        "rehearsed": len(reh.pieces),
        "ok": sum(p.verdict == "ok" for p in reh.pieces),
        "fail": {p.piece_id: list(p.reasons)[:3] for p in reh.pieces if p.verdict != "ok"},
        "real_time_factor": round(reh.real_time_factor, 1),
    }
    ctx.state.setdefault("sim", {})["rehearsal"] = reh_path
    ctx.log(f"sim: {ctx.results['sim']['ok']}/{len(reh.pieces)} pieces ok")
