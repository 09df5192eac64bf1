"""``twin design run|resume|show|select`` and ``twin evaluate``: the generative loop's commands."""

from __future__ import annotations

import argparse
import json
import shutil
from pathlib import Path

__all__ = ["register"]


def _check_refine(args) -> None:
    from twin.errors import ConfigError

    if args.refine is not None and args.refine < 0:
        from twin.design.optimize.refine import DEFAULT_TOP

        raise ConfigError(f"--refine {args.refine}: expected a count of solutions (0: off, default {DEFAULT_TOP})")


def _kv(text: str | None, what: str) -> dict[str, float]:
    from twin.errors import ConfigError

    out: dict[str, float] = {}
    for part in (text or "").split(","):
        if not part.strip():
            continue
        if "=" not in part:
            raise ConfigError(f"--{what} {text!r}: expected NAME=VALUE[,NAME=VALUE...]")
        k, v = part.split("=", 1)
        try:
            out[k.strip()] = float(v)
        except ValueError:
            raise ConfigError(f"--{what}: {v!r} is not a number (in {part!r})") from None
    return out


def _preferences(args, objectives) -> "object":
    from twin.design.optimize.driver import Preferences
    from twin.errors import ConfigError

    weights = _kv(args.weights, "weights")
    refs = [_kv(r, "ref-point") for r in (args.ref_point or [])]
    roi = {}
    for part in (args.roi or "").split(","):
        if not part.strip():
            continue
        try:
            k, rng = part.split("=")
            lo, hi = (float(v) for v in rng.split(":"))
        except ValueError:
            raise ConfigError(f"--roi {args.roi!r}: expected NAME=LO:HI[,NAME=LO:HI...]") from None
        roi[k.strip()] = [lo, hi]
    for d, what in ((weights, "weights"), (roi, "roi"), *[(r, "ref-point") for r in refs]):
        bad = [k for k in d if k not in objectives]
        if bad:
            raise ConfigError(f"--{what}: unknown objective(s) {bad}; valid: {', '.join(objectives)}")
    return Preferences(weights=weights, ref_points=refs, roi=roi)


def _progress(total: int):
    bar, _ = _bar(total, "generations", "gen")

    def cb(gen, n_gen, n_eval):
        if bar is not None:
            bar.update(1)
            bar.set_postfix(evaluated=n_eval)

    return bar, cb


def _bar(total: int, desc: str, unit: str):
    """A progress bar on a terminal (``(None, no-op)`` when piped) and its ``(done, total)`` callback."""
    from twin.progress import quiet

    if quiet():
        return None, lambda *a: None
    from tqdm import tqdm

    bar = tqdm(total=total, desc=desc, unit=unit, leave=False)
    return bar, lambda done, tot: bar.update(1)


def _evaluator_from(run: Path):
    from twin.design.optimize.archive import Archive
    from twin.design.optimize.evaluator import DesignEvaluator
    from twin.errors import EvaluationError

    db = run / "archive.sqlite"
    if not db.exists():
        raise EvaluationError(f"{run}: no archive.sqlite here; not a run directory")
    a = Archive(db, create=False)
    conf = a.get_meta("evaluator")
    if not conf:
        raise EvaluationError(f"{db}: archive has no evaluator configuration (not made by twin design run)")
    # runs made before the evaluator had modes were fast runs, before twist folds had none:
    # resume them as they were made
    return a, DesignEvaluator(**{"formfind": "fast", "twist_fold": 0.0, **conf})


def _finish(run: Path, archive, evaluator, prefs=None, refine: int | None = None) -> None:
    """Refine the front's best ``refine`` (default :data:`~twin.design.optimize.refine.DEFAULT_TOP`)
    on their settled form (unless the loop ran settled), write the report, print the summary line."""
    from twin.design.optimize.driver import pareto
    from twin.design.optimize.refine import DEFAULT_TOP, refine_front, refines
    from twin.design.optimize.report import write_report

    refine = DEFAULT_TOP if refine is None else refine
    ranked = pareto(archive, preferences=prefs)
    if refine > 0 and ranked and refines(evaluator):
        bar, cb = _bar(min(refine, len(ranked)), "settled forms", "solution")
        try:
            refine_front(run, archive, evaluator, ranked, top=refine, progress=cb)
        finally:
            if bar is not None:
                bar.close()
    write_report(run, archive, preferences=prefs, ranked=ranked)
    par = json.loads((run / "pareto.json").read_text())
    print(json.dumps({"run": str(run), "evaluated": par["evaluated"], "feasible": par["feasible"],
                      "front": len(par["solutions"]), "report": str(run / "report.html"),
                      **({"refined": par["refined"]} if "refined" in par else {})}))


def _cmd_run(args) -> int:
    from twin.design.optimize.archive import Archive
    from twin.design.optimize.driver import RunConfig, run
    from twin.design.optimize.evaluator import DesignEvaluator
    from twin.design.scene import load_scene
    from twin.errors import ConfigError
    from twin.records import GroupingParams

    load_scene(args.scene)  # validate before anything is written
    _check_refine(args)
    if args.pop < 4 or args.gen < 1:
        raise ConfigError(f"--pop {args.pop} / --gen {args.gen}: need a population of at least 4 and 1 generation")
    out = Path(args.out)
    if (out / "archive.sqlite").exists():
        raise ConfigError(f"{out}: already holds a run; use `twin design resume {out}` or another --out")
    conf = {"scene_path": str(Path(args.scene).resolve()), "stock": args.stock, "seed": args.seed,
            "formfind_seconds": args.formfind_seconds, "formfind": args.formfind, "splits": args.splits,
            "twist_fold": GroupingParams.twist_fold if args.twist_fold is None else args.twist_fold}
    ev = DesignEvaluator(**conf)
    prefs = _preferences(args, ev.objectives)
    out.mkdir(parents=True, exist_ok=True)
    Archive(out / "archive.sqlite").set_meta("evaluator", conf)
    bar, cb = _progress(args.gen)
    try:
        a = run(ev, out, RunConfig(pop=args.pop, gen=args.gen, seed=args.seed, algorithm=args.algorithm,
                                   preferences=prefs), workers=args.workers, scheduler=args.scheduler, on_generation=cb)
    finally:
        if bar is not None:
            bar.close()
    _finish(out, a, ev, prefs, args.refine)
    return 0


def _cmd_resume(args) -> int:
    from twin.design.optimize.driver import run

    _check_refine(args)
    out = Path(args.run)
    a, ev = _evaluator_from(out)
    phases = a.get_meta("phases", [])
    prefs = _preferences(args, ev.objectives)
    bar, cb = _progress(phases[-1]["config"]["gen"] if phases else 1)
    try:
        if prefs.active():
            a = run(ev, out, workers=args.workers, scheduler=args.scheduler, new_preferences=prefs, on_generation=cb)
        else:
            a = run(ev, out, workers=args.workers, scheduler=args.scheduler, resume=True, on_generation=cb)
    finally:
        if bar is not None:
            bar.close()
    _finish(out, a, ev, prefs if prefs.active() else None, args.refine)
    return 0


def _cmd_show(args) -> int:
    from twin.design.optimize.report import write_pareto

    out = Path(args.run)
    a, _ = _evaluator_from(out)
    par = write_pareto(out, a)
    sols = par["solutions"][: args.top]
    if args.json:
        print(json.dumps({**par, "solutions": sols}))
        return 0
    names = par["objectives"]
    print(f"{out}: {par['evaluated']} evaluated, {par['feasible']} feasible, {len(par['solutions'])} on the front")
    first = names[0]
    print("rank  id     " + "  ".join(f"{n:>14}" for n in names) + f"  {first + ' settled':>22}")
    for s in sols:
        st = s.get("settled") or {}
        v = (st.get("objectives") or {}).get(first)
        tail = "" if not st else (f"  {v:>22.4g}" if v is not None else f"  {'failed':>22}")
        print(f"{s['rank']:>4}  {s['id']}  " + "  ".join(f"{s['objectives'][n]:>14.4g}" for n in names) + tail)
    fd = par.get("refined", {}).get("objectives", {}).get(first)
    if fd:
        print(f"{first}: the fast form was off the settled one by a median {fd['median_rel']:.0%} "
              f"(largest {fd['max_rel']:.0%}) over the {par['refined']['refined']} refined")
    return 0


def _cmd_select(args) -> int:
    from twin.design.optimize.report import write_pareto
    from twin.errors import ConfigError
    from twin.records import write_json_atomic

    out = Path(args.run)
    a, _ = _evaluator_from(out)
    par = write_pareto(out, a)
    by_id = {s["id"]: s for s in par["solutions"]}
    if args.id not in by_id:
        valid = ", ".join(list(by_id)[:10])
        raise ConfigError(f"{out}: {args.id!r} is not on the Pareto front; valid ids are {valid}")
    sol = by_id[args.id]
    src = Path(sol["dir"])
    layout = json.loads((src / "layout.json").read_text())
    piece_ids = sorted({p["piece_id"] for strip in layout["strips"] for p in strip})
    sel = Path(args.out)
    tmp = sel.with_name(f".{sel.name}.tmp")
    shutil.rmtree(tmp, ignore_errors=True)
    shutil.copytree(src, tmp)
    write_json_atomic(tmp / "selection.json", {"run": str(out), "id": args.id, "objectives": sol["objectives"],
                                               "constraints": sol["constraints"], "feasible": sol["feasible"],
                                               "pieces": piece_ids})
    # the refinement step: the chosen candidate on its settled form (the run's where it has one:
    # the front's refinement, a screened candidate's own; else form-found again), evaluated with
    # the panel check and support trend
    from twin.design.optimize.evaluator import refine_solution
    from twin.design.optimize.refine import settled_of

    conf = a.get_meta("evaluator")
    refine_solution(tmp, conf["scene_path"], conf.get("stock"), conf.get("seed", 0), **settled_of(a, args.id, src))
    reserved = 0
    if args.db_given or Path(args.db).exists():
        from twin.stock.inventory import Inventory

        try:
            with Inventory.open(args.db, create=False) as inv:
                inv.reserve(piece_ids, f"{out.name}:{args.id}")
                reserved = len(piece_ids)
        except Exception:
            shutil.rmtree(tmp, ignore_errors=True)
            raise
    if sel.exists():
        shutil.rmtree(sel)
    tmp.replace(sel)
    print(json.dumps({"selection": str(sel), "id": args.id, "pieces": len(piece_ids), "reserved": reserved}))
    return 0


def _cmd_evaluate(args) -> int:
    from twin.design.cli import DesignInputs
    from twin.design.evaluate import evaluate
    from twin.design.optimize.evaluator import supports_of
    from twin.errors import EvaluationError
    from twin.records import read_json, write_json_atomic
    from twin.records.design import Layout, MeshGraph
    from twin.records.formfind import FormFound

    d = Path(args.dir)
    missing = [f for f in ("layout.json", "meshgraph.json", "formfound.json") if not (d / f).exists()]
    if missing:
        raise EvaluationError(f"{d}: incomplete design directory, missing {', '.join(missing)} "
                              "(write one with `twin design layout`)")
    layout = Layout.from_dict(read_json(d / "layout.json"))
    graph = MeshGraph.from_dict(read_json(d / "meshgraph.json"))
    ff = FormFound.from_dict(read_json(d / "formfound.json"))
    seed = args.seed
    if seed is None:  # the seed the candidate was made with (it also seeds a stock preset)
        seed = int(read_json(d / "params.json").get("seed", 0)) if (d / "params.json").exists() else 0
    inp = DesignInputs(args.scene, args.stock, seed)
    missing_p = sorted({p.piece_id for p in ff.pieces} - set(inp.by_id))
    if missing_p:
        raise EvaluationError(f"{d}: pieces {missing_p[:5]} are not in the stock {inp.spec!r}")
    ev = evaluate(inp.scene, inp.by_id, layout, ff, supports=tuple(ff.supports) or supports_of(graph, inp.scene))
    write_json_atomic(d / "structure.json", ev)
    print(json.dumps({"structure": str(d / "structure.json"), **ev["objectives"], "feasible": ev["feasible"]}))
    return 0


def _pref_args(p) -> None:
    from twin.design.optimize.refine import DEFAULT_TOP

    p.add_argument("--weights", default=None, help="objective weights, e.g. deflection_mm=2,waste_m2=1")
    p.add_argument("--ref-point", action="append", default=None,
                   help="reference point (repeatable), e.g. deflection_mm=10,waste_m2=2,fab_time_h=5,deviation_mm=5")
    p.add_argument("--roi", default=None, help="region of interest, e.g. deflection_mm=0:12,waste_m2=0:3")
    p.add_argument("--workers", type=int, default=2, help="evaluation processes (default 2)")
    p.add_argument("--refine", type=int, default=None, metavar="N",
                   help=f"evaluate the front's best N again on their settled form (default {DEFAULT_TOP}; 0: off)")
    p.add_argument("--scheduler", default=None, help="Dask scheduler tcp://HOST:PORT (instead of processes)")


def register(sub: argparse._SubParsersAction) -> None:
    from twin.cli import common
    from twin.design import cli as design_cli

    dsub = design_cli.DESIGN_SUBPARSERS
    p = dsub.add_parser("run", parents=[common()], help="the generative loop: NSGA-II over the grouping space")
    p.add_argument("--scene", required=True)
    p.add_argument("--stock", default=None, help="stock file, inventory or preset (default: the scene's)")
    p.add_argument("--pop", type=int, default=48)
    p.add_argument("--gen", type=int, default=20)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--algorithm", default="nsga2", choices=["nsga2", "rnsga2", "nsga3", "moead"])
    p.add_argument("--formfind-seconds", type=float, default=None,
                   help="wall-clock budget of a candidate's form-finding (s); default: the iteration cap alone, "
                        "so results do not depend on the machine's load")
    p.add_argument("--formfind", default="screen", choices=["screen", "fast", "settled"],
                   help="each candidate's form-finding: screen (default: fast, then settled for the candidates "
                        "near feasible: the front is of settled forms), fast (stop once the thresholds hold, ~0.1 s) "
                        "or settled (to equilibrium, ~0.5 s; the FE then sees the form that would be built)")
    p.add_argument("--splits", action="store_true",
                   help="let the grouping split a corrugation's lane count at a station (slower; off in the loop)")
    p.add_argument("--twist-fold", type=float, default=None, metavar="M",
                   help="a diagonal fold in every face the placement warps by more than M metres, so the form "
                        "keeps its shell; default the grouping's (0.005), 0 for none")
    p.add_argument("--out", required=True, help="run directory")
    _pref_args(p)
    p.set_defaults(func=_cmd_run)
    p = dsub.add_parser("resume", parents=[common()], help="continue a run (or a new phase with changed preferences)")
    p.add_argument("run")
    _pref_args(p)
    p.set_defaults(func=_cmd_resume)
    p = dsub.add_parser("show", parents=[common()], help="the ranked Pareto front of a run")
    p.add_argument("run")
    p.add_argument("--top", type=int, default=5)
    p.add_argument("--json", action="store_true")
    p.set_defaults(func=_cmd_show)
    p = dsub.add_parser("select", parents=[common()], help="pick a solution: copy it to SEL and reserve its pieces")
    p.add_argument("run")
    p.add_argument("id")
    p.add_argument("--out", required=True)
    p.set_defaults(func=_cmd_select)
    p = sub.add_parser("evaluate", parents=[common()], help="evaluate one layout/form-found directory (structure.json)")
    p.add_argument("dir")
    p.add_argument("--scene", required=True)
    p.add_argument("--stock", default=None)
    p.add_argument("--seed", type=int, default=None, help="stock preset seed (default: the directory's params.json)")
    p.set_defaults(func=_cmd_evaluate)
