"""``twin demo`` stage ``fab``: the fabrication package of the selected solution.

Input, the first that exists:

1. ``ctx.state["selection"]["dir"]`` — the solution the designer selected (evaluation stage);
2. ``ctx.state["design"]["canopy"]["dir"]`` — the canopy's layout/form-found directory (also
   when the selection's plan fails: the reason is logged and kept in the results' ``note``);
3. otherwise a small synthetic corrugated shell form-found by the design engine
   (:func:`twin.design.formfind.synthetic.corrugated_strips`), so the stage runs on its own;
4. and where the design engine is not installed, two hand-made pieces (no joints).

Spring-back: the calibrated table of the sim stage's test bends, ``ctx.state["sim"]["springback"]``
(a path), when present, else ``OUT/sim/springback.json`` left by an earlier ``twin demo`` in the
same ``OUT`` (the sim stage runs after this one and calibrates on the plan's die), over the
shipped default for metals it lacks; else the default.  Each fold records the
table and whether its entries or the elastic floor gave the value (``FoldSpec.springback_table``,
``springback_source``); ``ctx.results["fab"]["springback_per_fold"]`` counts them.

Stock facts come from the layout, or ``ctx.state["stock"]`` (its database when the pieces are
there).  Writes ``OUT/fab/FAB/`` (plan.json, dxf/, krl/, assembly.json, cutlist.html) and a
bending-model table ``OUT/fab/bending.json`` (90 deg folds of 0.2 m per metal and thickness,
each on the die the choice rule gives); hands ``ctx.state["fab"] = {"dir", "plan"}`` to the twin's rehearsal.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

__all__ = ["run"]


def _synthetic_solution(out: Path, quick: bool, seed: int) -> tuple[Path, Path]:
    from twin.design.formfind.solve import form_find, to_record
    from twin.design.formfind.synthetic import Cylinder, corrugated_strips
    from twin.records import write_json_atomic

    # a 1.5 m cylinder patch, pieces of about 0.4 x 0.4 m (workshop-sized leftovers)
    model = corrugated_strips(Cylinder(1.5), n_strips=4 if quick else 6, n_stations=4 if quick else 6,
                              a_range=(0.3, 0.9), b_range=(0.0, 0.8 if quick else 1.2), depth=0.09, overlap=0.03,
                              seed=seed)
    ff = to_record(form_find(model), scene="synthetic-cylinder")
    sol = out / "synthetic_solution"
    write_json_atomic(sol / "formfound.json", ff.to_dict(), indent=None)
    metals = ("galvanized_steel", "aluminium", "stainless_steel", "copper")
    pieces = [{"id": ps.piece_id, "outline": [[float(x), float(y)] for x, y in ps.outline],
               "thickness": (0.0005, 0.001, 0.0015)[i % 3], "metal": metals[i % 4], "colour": "light_grey",
               "marker_id": 200 + i} for i, ps in enumerate(model.pieces)]
    stock = write_json_atomic(out / "synthetic_stock.json", {"schema": "twin.stock/1", "pieces": pieces})
    return sol, stock


def _springback_table(ctx):
    """The calibrated table the sim's test bends wrote (``ctx.state["sim"]["springback"]``) over
    the shipped default (for metals it lacks), or the default alone; and a line saying which."""
    from twin.fab.springback import SpringbackTable, default_table

    path = (ctx.state.get("sim") or {}).get("springback")
    how = "sim test bends"
    if not path and (Path(ctx.out) / "sim" / "springback.json").exists():
        path, how = Path(ctx.out) / "sim" / "springback.json", "sim test bends of an earlier run in this OUT"
    if path and Path(path).exists():
        table = SpringbackTable.load(path).with_fallback(default_table())
        return table, f"calibrated {path} ({how}), default table for metals it lacks"
    return default_table(), "default stand-in table (no calibrated table from the sim stage yet)"


def _handmade_plan(table=None):
    """Two hand-made pieces (no joints): a 0.5 mm aluminium piece with a valley and a mountain
    fold, a 1 mm galvanized piece with one valley fold."""
    from twin.fab.piece import plan_piece
    from twin.fab.robot import kr6_r900_sixx
    from twin.fab.tooling import DIE_SET
    from twin.records.fab import FabPlan

    rect = ((0.0, 0.0), (0.30, 0.0), (0.30, 0.14), (0.0, 0.14))
    a = plan_piece("H001", "aluminium", 0.0005, rect,
                   [(((0.10, 0.0), (0.10, 0.14)), "valley", math.radians(40)),
                    (((0.20, 0.0), (0.20, 0.14)), "mountain", math.radians(30))],
                   joint_edges=[((0.0, 0.0), (0.30, 0.0))], marker_id=901, table=table)
    b = plan_piece("H002", "galvanized_steel", 0.001, rect, [(((0.15, 0.0), (0.15, 0.14)), "valley", math.radians(25))],
                   joint_edges=[((0.30, 0.14), (0.0, 0.14))], assembly_index=1, marker_id=902, table=table)
    robot = kr6_r900_sixx()
    return FabPlan(pieces=(a, b), tooling=DIE_SET[0], dies=DIE_SET, robot=robot.name,
                   robot_push_capacity_N=robot.push_capacity_N,
                   springback_table=(table.path if table is not None else None) or "default", source="hand-made")


def _bending_table() -> list[dict]:
    from twin.fab.folds import plan_fold
    from twin.fab.tooling import DIE_SET
    from twin.stock.materials import get_material

    rows = []
    for metal in ("galvanized_steel", "aluminium", "stainless_steel", "copper"):
        for t in (0.0005, 0.001, 0.0015, 0.002):
            f = plan_fold(get_material(metal), t, math.radians(90), ((0.0, 0.0), (0.2, 0.0)), dies=DIE_SET)
            rows.append({"metal": metal, "thickness": t, "die": f.die.name, "die_choice": f.die_choice,
                         "stroke_m": f.stroke_m,
                         "loaded_angle_deg": math.degrees(f.compensated_angle_rad),
                         "springback_deg": math.degrees(f.springback_rad), "inside_radius_m": f.inside_radius_m,
                         "force_N": f.force_N, "robot_ok": f.robot_ok})
    return rows


def run(ctx) -> None:
    from twin.fab.package import find_solution, layout_order, load_sources, read_meshgraph, write_package
    from twin.fab.plan import build_plan
    from twin.records import write_json_atomic

    out = Path(ctx.out) / "fab"
    out.mkdir(parents=True, exist_ok=True)
    stock = db = None
    design_dir = ((ctx.state.get("design") or {}).get("canopy") or {}).get("dir")
    sel = (ctx.state.get("selection") or {}).get("dir") or design_dir
    try:
        import twin.design.formfind.solve  # noqa: F401  (the design engine)
        import twin.records.formfind  # noqa: F401
        have_design = True
    except ImportError:
        have_design = False
    note = ""
    table, table_note = _springback_table(ctx)
    ctx.log(f"fab: spring-back from the {table_note}")
    if sel and not (Path(sel) / "formfound.json").exists() and \
            not any((q / "formfound.json").exists() for q in Path(sel).iterdir() if q.is_dir()):
        note = f"{sel} has no formfound.json yet: planned a synthetic shell instead"
        ctx.log(f"fab: {note}")
        sel = None
    if sel:
        src_label = "selection"
        stock = (ctx.state.get("stock") or {}).get("canopy")
        db = (ctx.state.get("stock") or {}).get("db")  # pieces must still be available or reserved
    elif have_design:
        src_label = "synthetic"
        sel, stock = _synthetic_solution(out, ctx.quick, ctx.seed)
    if sel:
        from twin.errors import FabricationError

        def plan_of(path, db):
            d, ff, layout = find_solution(path)
            sources = load_sources(ff, layout, stock, db, read_meshgraph(d))
            return ff, *build_plan(ff, sources, layout_order(layout), source=str(d), table=table)

        try:
            ff, plan, bolts = plan_of(sel, db)
        except FabricationError as exc:
            if src_label != "selection":
                raise
            # the selection cannot be made: say why, and plan the design stage's canopy (or,
            # where it was not form-found, e.g. --quick, a synthetic shell) so the stages
            # after this one still run (the failure is in the results, not hidden)
            if design_dir and Path(sel) != Path(design_dir) and (Path(design_dir) / "formfound.json").exists():
                note = f"the selected solution cannot be fabricated ({exc}); planned the design stage's canopy instead"
                src_label, path = "design", design_dir
            elif have_design:
                note = f"the selected solution cannot be fabricated ({exc}); planned a synthetic shell instead"
                src_label = "synthetic"
                path, stock = _synthetic_solution(out, ctx.quick, ctx.seed)
            else:
                raise
            ctx.log(f"fab: {note}")
            ff, plan, bolts = plan_of(path, None)  # (not the selection: no inventory check of its pieces)
        title = f"Cut list — {ff.scene or src_label}"
    else:
        src_label, ff, bolts = "hand-made", None, []
        plan = _handmade_plan(table)
        title = "Cut list — hand-made pieces"
    summary = write_package(plan, ff, bolts, out / "FAB", title=title)
    rows = _bending_table()
    write_json_atomic(out / "bending.json", {"dies": [d.to_dict() for d in (plan.dies or (plan.tooling,))],
                                             "folds_90deg": rows})
    from twin.records import FabPlan, read_json

    plan = FabPlan.from_dict(read_json(out / "FAB" / "plan.json"))  # with the motion plans' handling notes
    ctx.state["fab"] = {"dir": out / "FAB", "plan": plan}
    used: dict[str, int] = {}
    for p in plan.pieces:
        for f in p.folds:
            k = f"{f.springback_table} / {f.springback_source}"
            used[k] = used.get(k, 0) + 1
    ctx.results["fab"] = summary | {"source": src_label, "note": note, "springback_table": table_note,
                                    "springback_per_fold": used,
                                    "springback_90deg_range": [round(min(r["springback_deg"] for r in rows), 2),
                                                               round(max(r["springback_deg"] for r in rows), 2)]}
    ctx.log(f"fab: {json.dumps(summary)}")
