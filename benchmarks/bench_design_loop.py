"""The generative loop on the canopy: where one candidate's time goes, and a run's pace.

1. Breakdown of one candidate on one core (CPU seconds, median over ``--candidates``
   random genomes): genome decoding, grouping as the loop calls it, mesh graph,
   form-finding (fast mode), FE + metrics, the candidate's files; and the whole
   evaluator call on the same genomes.
2. A real NSGA-II run (``--pop`` × ``--gen``) with ``--workers`` processes: wall time, CPU
   time of the driver and its workers together (``getrusage``), per candidate, the report,
   and the extrapolation to the issue's 48 × 20 run.
3. ``--baseline TREE``: the same measurements, in the same run, with ``twin`` imported from
   another source tree (e.g. the loop's files as they were, the rest as now), and the ratios.
4. ``--profile``: the small run in one process under cProfile (driver and evaluation).

    .venv/bin/python benchmarks/bench_design_loop.py [--scene scenes/canopy.toml] [--candidates 5]
        [--pop 8] [--gen 2] [--workers 2] [--baseline DIR] [--profile] [--skip-run]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

STEPS = ("decode", "grouping", "mesh graph", "form-finding", "FE + metrics", "files")


def _cpu_children() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def _cpu_self() -> float:
    r = resource.getrusage(resource.RUSAGE_SELF)
    return r.ru_utime + r.ru_stime


def _evaluator(scene_path: str, seed: int, formfind: str | None):
    from twin.design.optimize.evaluator import DesignEvaluator

    return DesignEvaluator(scene_path, seed=seed, **({"formfind": formfind} if formfind else {}))


def breakdown(scene_path: str, n: int, seed: int = 0, formfind: str | None = None) -> dict:
    """Median CPU seconds per step and of the whole evaluator call, over ``n`` genomes
    the grouping can fill (the loop's own chain: the evaluator's context and calls)."""
    from twin.design import evaluate as ev_mod
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.genome import N_GENES, decode
    from twin.design.grouping import group
    from twin.design.meshgraph import build_mesh_graph
    from twin.design.optimize import evaluator as E
    from twin.errors import TwinError
    from twin.records import write_json_atomic

    T = time.process_time
    t0 = T()
    dev = _evaluator(scene_path, seed, formfind)
    # the evaluator's own grouping base (no station splits in the loop unless asked)
    base = {} if getattr(dev, "splits", True) else {"base": E._NO_SPLITS}
    if hasattr(E, "inputs_for"):  # one DesignInputs per process, classified once
        inp, limit = dev.context()
        scene, pieces, cls, stock, outlines = inp.scene, inp.pieces, inp.classifications, inp.by_id, inp.outlines

        def write(wd, recs):
            if hasattr(E, "write_candidate_files"):  # the evaluator's own files step
                from twin.records._base import compact_json

                r = dict(recs)
                E.write_candidate_files(wd, r["layout"], compact_json(r["meshgraph"]), r["formfound"],
                                        r["structure"], r["params"])
                return
            for k, d in recs:
                E.write_json_fast(wd / f"{k}.json", d.to_dict() if hasattr(d, "to_dict") else d)
    else:  # the loop before: the grouping classified the stock on every call
        scene, pieces, cls, stock, limit = dev.context()
        outlines = None

        def write(wd, recs):
            for k, d in recs:
                write_json_atomic(wd / f"{k}.json", d.to_dict() if hasattr(d, "to_dict") else d)
    setup = T() - t0
    tmp = Path(tempfile.mkdtemp(prefix="twinbd"))
    rng = np.random.default_rng(seed)
    rows, whole, tried = [], [], 0
    try:
        while len(rows) < n and tried < 4 * n:
            tried += 1
            x = rng.random(N_GENES)
            t = [T()]
            try:
                params = decode(x, pieces, seed=seed, **base)
                t.append(T())
                layout = group(scene, pieces, cls, params)
                t.append(T())
                graph = build_mesh_graph(layout, scene, outlines if outlines is not None else {p.id: p.outline for p in pieces})
                t.append(T())
                ff, _ = form_find_graph(graph, scene, mode="fast", max_iter=600, max_seconds=dev.formfind_seconds)
                t.append(T())
                ev = ev_mod.evaluate(scene, stock, layout, ff, limit=limit, supports=list(ff.supports) or list(ff.anchors))
                t.append(T())
                write(tmp / f"s{tried}", [("layout", layout), ("meshgraph", graph),
                                          ("formfound", ff), ("structure", ev), ("params", params)])
                t.append(T())
            except TwinError:
                continue
            rows.append(np.diff(t))
            c0 = T()
            dev(x, tmp / f"e{tried}")
            whole.append(T() - c0)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    R = np.array(rows)
    out = {k: float(np.median(R[:, i])) for i, k in enumerate(STEPS)}
    out["sum of steps"] = float(np.median(R.sum(axis=1)))
    out["evaluator call"] = float(np.median(whole))
    out["setup (per process)"] = setup
    out["n"] = len(rows)
    return out


def small_run(scene_path: str, pop: int, gen: int, workers: int, seed: int = 0, profile: bool = False,
              formfind: str | None = None) -> dict:
    """A real run: wall, CPU (driver + workers), per candidate; the report's wall time."""
    from twin.design.optimize.driver import RunConfig, run
    from twin.design.optimize.report import write_report

    tmp = Path(tempfile.mkdtemp(prefix="twinloop"))
    prof = None
    if profile:
        import cProfile

        prof = cProfile.Profile()
        workers = 1
    try:
        c0, k0, t0 = _cpu_self(), _cpu_children(), time.perf_counter()
        if prof is not None:
            prof.enable()
        a = run(_evaluator(scene_path, seed, formfind), tmp / "run", RunConfig(pop=pop, gen=gen, seed=seed), workers=workers)
        wall = time.perf_counter() - t0
        cpu = (_cpu_self() - c0) + (_cpu_children() - k0)
        t1 = time.perf_counter()
        write_report(tmp / "run", a)
        report = time.perf_counter() - t1
        if prof is not None:
            prof.disable()
        cands = a.candidates()
        n = len(cands)
        feasible = sum(c.feasible for c in cands)
        worker_wall = sum(c.seconds for c in cands)
        # what the run found, independent of timing and completion order
        import hashlib

        found = sorted((json.dumps([round(v, 12) for v in c.genome]),
                        json.dumps({k: (round(v, 9) if np.isfinite(v) else None) for k, v in c.objectives.items()}))
                       for c in cands)
        signature = hashlib.sha1(json.dumps(found).encode()).hexdigest()
        # a repeated design points at the files of the candidate that first evaluated it
        repeats = sum(1 for c in cands if c.files.get("structure")
                      and Path(c.files["structure"]).parent.name != f"p0g{c.gen:03d}i{c.idx:03d}")
        files_mb = sum(f.stat().st_size for f in (tmp / "run" / "solutions").rglob("*") if f.is_file()) / 1e6
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    if prof is not None:
        import pstats

        pstats.Stats(prof, stream=sys.stderr).sort_stats("cumulative").print_stats(40)
    return {"evaluated": n, "feasible": feasible, "wall_s": wall, "cpu_s": cpu, "per_eval_wall_s": wall / n,
            "per_eval_cpu_s": cpu / n, "eval_wall_sum_s": worker_wall, "report_s": report, "files_mb": files_mb,
            "repeated": repeats, "signature": signature,
            "workers": workers}


def measure(a) -> dict:
    b = breakdown(a.scene, a.candidates, formfind=a.formfind)
    r = None if a.skip_run else small_run(a.scene, a.pop, a.gen, a.workers, profile=a.profile, formfind=a.formfind)
    return {"breakdown": b, "run": r}


def _ratio(old: float | None, new: float) -> str:
    return f"{old / new:6.2f}x" if old else "   -"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--scene", default=str(Path(__file__).resolve().parents[1] / "scenes" / "canopy.toml"))
    ap.add_argument("--candidates", type=int, default=5)
    ap.add_argument("--pop", type=int, default=8)
    ap.add_argument("--gen", type=int, default=2)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--baseline", default=None, help="source tree to import twin from for the baseline")
    ap.add_argument("--profile", action="store_true", help="the run in one process under cProfile (stderr)")
    ap.add_argument("--skip-run", action="store_true", help="the per-candidate breakdown only")
    ap.add_argument("--formfind", default=None, help="the evaluator's mode (fast, settled, screen; default: its default)")
    ap.add_argument("--json", action="store_true", help=argparse.SUPPRESS)
    a = ap.parse_args()
    base = None
    if a.baseline:
        args = [sys.executable, __file__, "--json", "--scene", a.scene, "--candidates", str(a.candidates),
                "--pop", str(a.pop), "--gen", str(a.gen), "--workers", str(a.workers)] + (["--skip-run"] if a.skip_run else []) \
            + (["--formfind", a.formfind] if a.formfind else [])
        env = dict(os.environ, PYTHONPATH=str(Path(a.baseline).resolve()))
        res = subprocess.run(args, env=env, capture_output=True, text=True, check=True)
        base = json.loads(res.stdout.strip().splitlines()[-1])
    m = measure(a)
    if a.json:
        print(json.dumps(m))
        return
    import twin

    print(f"twin from {Path(twin.__file__).parent.parent}" + (f"; baseline from {a.baseline}" if base else ""))
    b, bb = m["breakdown"], (base or {}).get("breakdown", {})
    print(f"one candidate, CPU ms (median of {b['n']}):   baseline      now   ratio")
    for k in (*STEPS, "sum of steps", "evaluator call", "setup (per process)"):
        old = bb.get(k)
        print(f"  {k:22s} {'' if old is None else f'{old * 1e3:8.1f}':>8s} {b[k] * 1e3:8.1f}  {_ratio(old, b[k])}")
    r = m["run"]
    if r is None:
        return
    rb = (base or {}).get("run") or {}
    print(f"run pop {a.pop} x gen {a.gen}, {r['workers']} workers: {r['evaluated']} evaluated ({r['feasible']} feasible, "
          f"{r.get('repeated', 0)} repeated designs taken from the run's index)")
    for k, label in (("wall_s", "wall s"), ("cpu_s", "CPU s (driver + workers)"), ("per_eval_wall_s", "wall s per candidate"),
                     ("per_eval_cpu_s", "CPU s per candidate"), ("report_s", "report s"), ("files_mb", "solution files MB")):
        old = rb.get(k)
        print(f"  {label:26s} {'' if old is None else f'{old:8.3f}':>8s} {r[k]:8.3f}  {_ratio(old, r[k])}")
    if rb:
        print("  same genomes and objectives as the baseline: " + ("yes" if rb.get("signature") == r["signature"] else "NO"))
    print(f"extrapolated 48 x 20 run ({48 * 20} evaluations, {r['workers']} workers): "
          f"{48 * 20 * r['per_eval_wall_s'] / 60:.1f} min wall"
          + (f" (baseline {48 * 20 * rb['per_eval_wall_s'] / 60:.1f} min)" if rb else "")
          + f"; from CPU/candidate over 2 cores: {48 * 20 * r['per_eval_cpu_s'] / 2 / 60:.1f} min")


if __name__ == "__main__":
    main()
