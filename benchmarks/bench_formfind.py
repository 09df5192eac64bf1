"""Form-finding benchmark: projective (prefactored, L-BFGS) vs explicit dynamic relaxation.

Runs, on the same goals and from the same start:

1. a synthetic corrugated strip shell on a sphere (double curvature, 20 strips x 16
   stations = 320 faces, 170 pieces, tight stock so the outline limit binds, 10 mm noise);
2. the real canopy (scenes/canopy.toml, canopy-243 stock): grouping → mesh graph → bridge.

For each: time and iterations of both solvers through ``form_find`` (the same stop test:
goals settled, then max planarity <= 0.5 mm and every cut inside its outline, with the
same escalation), their residuals; then the "equal residual" ratio: the explicit solver,
from the same start on the same goals, run until its energy is within 0.1 % of the
projective solver's final energy (or its time cap, then the ratio is a lower bound), and the
other way round: the projective solver until it reaches the energy DR ended with.  And the
fast mode (stop as soon as the thresholds hold, 2 mm inset) for both solvers.  Times are CPU
seconds of this process (``time.process_time``; wall beside them: the machine is shared),
measured after a warm-up that loads the compiled goal kernels; the kernels' first compile
(empty numba cache, in a subprocess) and the numpy-only fast mode are measured separately.
Usage: ``.venv/bin/python benchmarks/bench_formfind.py [--quick]``.
"""

from __future__ import annotations

import argparse
import copy
import json
import os
import platform
import time

import numpy as np

from twin.design.formfind import goals as G
from twin.design.formfind.bridge import FAST
from twin.design.formfind.dynamic_relaxation import DynamicRelaxationSolver
from twin.design.formfind.model import build
from twin.design.formfind.projective import ProjectiveSolver, StopRule
from twin.design.formfind.solve import form_find
from twin.design.formfind.synthetic import Sphere, corrugated_strips
from twin.design.formfind.system import GoalSystem


def fast_case(model, dr_seconds: float) -> dict:
    """The fast mode (:data:`~twin.design.formfind.bridge.FAST`: stop as soon as the residual
    thresholds hold, 2 mm inset) for both solvers: the same model, stop test and thresholds."""
    m = copy.deepcopy(model)
    for p in m.pieces:
        p.margin = FAST["margin"]
    out = {}
    for solver in ("projective", "dr"):
        c0 = time.process_time()
        r = form_find(m, solver=solver, stop=FAST["stop"], max_seconds=20.0 if solver == "projective" else dr_seconds)
        out[solver] = {"converged": r.converged, "iterations": r.iterations, "seconds": round(r.seconds, 3),
                       "cpu": round(time.process_time() - c0, 3), "escalations": r.escalations,
                       **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.residuals.items()
                          if k != "violating_pieces"}}
    G.set_jit(False)  # the same solve with the numpy projections (the reference)
    c0 = time.process_time()
    r = form_find(m, stop=FAST["stop"], max_seconds=20.0)
    out["projective_numpy"] = {"iterations": r.iterations, "cpu": round(time.process_time() - c0, 3)}
    G.set_jit(True)
    out["ratio"] = round(out["dr"]["cpu"] / out["projective"]["cpu"], 1)
    out["ratio_iterations"] = round(out["dr"]["iterations"] / out["projective"]["iterations"], 1)
    return out


def run_case(name: str, model, dr_seconds: float) -> dict:
    """Both solvers through :func:`form_find` (same stop test and escalation), then the
    raw DR from the same start until it reaches the projective solver's final energy."""
    b = build(model)
    out = {"case": name, "faces": len(model.faces), "pieces": len(model.pieces), "points": len(b.P0)}
    out["fast"] = fast_case(model, dr_seconds)
    finals = {}
    cpu = {}
    for solver in ("projective", "dr"):
        c0 = time.process_time()
        r = form_find(model, solver=solver, max_seconds=20.0 if solver == "projective" else dr_seconds)
        cpu[solver] = time.process_time() - c0
        finals[solver] = r
        out[solver] = {"converged": r.converged, "iterations": r.iterations, "seconds": round(r.seconds, 3),
                       "cpu": round(cpu[solver], 3), "energy": r.result.energy, "escalations": r.escalations,
                       **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.residuals.items()
                          if k != "violating_pieces"}}
    out["ratio_stop_test"] = round(cpu["dr"] / cpu["projective"], 1)
    # equal residual: the same goals (weights as the projective run ended with) and start,
    # DR until its energy is within 0.1 % of the projective solver's final energy
    rp = finals["projective"]
    target = rp.result.energy * 1.001
    system = GoalSystem(len(b.P0), rp.built.groups, fixed=b.fixed)  # the escalated weights
    c0 = time.process_time()
    dr = DynamicRelaxationSolver(system)
    rd = dr.solve(b.P0, StopRule(move_tol=np.inf, max_iter=10**7, max_seconds=dr_seconds,
                                 check=lambda P: system.energy(P, system.project(P)) <= target, check_every=10))
    td = time.process_time() - c0
    out["equal_energy_target"] = target
    out["dr_reached"] = bool(rd.converged)
    out["dr_s_to_equal_energy"] = round(td, 3)
    out["dr_iterations_to_equal_energy"] = rd.iterations
    out["dr_final_energy"] = system.energy(rd.P, system.project(rd.P))
    out["ratio_equal_energy"] = round(td / cpu["projective"], 1)
    # the other way: the projective solver from the same start on the same goals until its
    # energy is within 0.1 % of the energy the settled DR run ended with
    rdr = finals["dr"]
    target_dr = rdr.result.energy * 1.001
    system2 = GoalSystem(len(b.P0), rdr.built.groups, fixed=b.fixed)  # DR's escalated weights
    c0 = time.process_time()
    eng = ProjectiveSolver(system2)
    rp2 = eng.solve(b.P0, StopRule(move_tol=0.0, max_iter=10**5, max_seconds=20.0, early=True,
                                   check=lambda P: system2.energy(P, system2.project(P)) <= target_dr, check_every=1))
    tp = time.process_time() - c0
    out["projective_to_dr_energy"] = {"reached": bool(rp2.converged), "iterations": rp2.iterations,
                                      "cpu": round(tp, 3), "dr_iterations": rdr.iterations,
                                      "dr_cpu": round(cpu["dr"], 3), "ratio": round(cpu["dr"] / tp, 1)}
    return out


def canopy_graph():
    """The canopy scene and its mesh graph (grouping seed 0, canopy-243 stock)."""
    from pathlib import Path

    from twin.design.cli import load_pieces
    from twin.design.grouping import group
    from twin.design.meshgraph import build_mesh_graph
    from twin.design.scene import load_scene
    from twin.records import GroupingParams

    scene = load_scene("scenes/canopy.toml")
    pieces, cls = load_pieces(scene.stock, 0, Path("scenes"))
    layout = group(scene, pieces, cls, GroupingParams(seed=0))
    return scene, build_mesh_graph(layout, scene, {p.id: p.outline for p in pieces})


def canopy_model(scene, graph):
    from twin.design.formfind.bridge import model_from_graph

    t0 = time.perf_counter()
    model, _ = model_from_graph(graph, scene)
    return model, time.perf_counter() - t0


def end_to_end(scene, graph, repeats: int = 5) -> dict:
    """What the generative loop pays per candidate: ``form_find_graph(graph, scene,
    mode="fast")`` (bridge, build, solve, residuals, record), CPU seconds, median of ``repeats``."""
    from twin.design.formfind.bridge import form_find_graph

    out = {}
    for mode in ("fast", "settled"):
        cpu, wall = [], []
        for _ in range(repeats if mode == "fast" else 2):
            c0, w0 = time.process_time(), time.perf_counter()
            rec, res = form_find_graph(graph, scene, mode=mode, max_seconds=30.0)
            cpu.append(time.process_time() - c0)
            wall.append(time.perf_counter() - w0)
        out[mode] = {"cpu": round(float(np.median(cpu)), 3), "wall": round(float(np.median(wall)), 3),
                     "iterations": res.iterations, "converged": rec.converged, "escalations": res.escalations,
                     **{k: round(v, 3) for k, v in rec.residuals.items() if isinstance(v, float)}}
    return out


def compile_seconds() -> dict:
    """The compiled kernels' first-use cost: a fresh process with an empty numba cache
    (compiles) and one with the cache just written (loads), each timing one fast solve."""
    import subprocess
    import sys
    import tempfile

    code = ("import time; t=time.process_time(); w=time.perf_counter();"
            "from twin.design.formfind.solve import form_find;"
            "from twin.design.formfind.synthetic import Sphere, corrugated_strips;"
            "form_find(corrugated_strips(Sphere(3.0), n_strips=3, n_stations=4, overlap=0.01, seed=0), max_iter=3);"
            "print(time.process_time()-t, time.perf_counter()-w)")
    out = {}
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, NUMBA_CACHE_DIR=tmp)
        for key in ("compile", "cached"):
            r = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True)
            c, w = (float(x) for x in r.stdout.split()[-2:])
            out[key] = {"cpu": round(c, 2), "wall": round(w, 2)}
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quick", action="store_true", help="cap the DR reference at 10 s")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "?")
    print(f"# machine: {os.cpu_count()} CPUs, {cpu}, Python {platform.python_version()}, "
          f"load {os.getloadavg()[0]:.1f}")
    dr_cap = 10.0 if args.quick else 60.0
    comp = compile_seconds()
    m = corrugated_strips(Sphere(4.0), b_range=(-0.3, 0.3), seed=0, noise=0.01, slack=(0.5, 1.5))
    form_find(m, max_iter=3)  # warm-up: load the compiled kernels before anything is timed
    results = [run_case("synthetic corrugated sphere strips (320 faces)", m, dr_cap)]
    e2e = None
    try:
        scene, graph = canopy_graph()
        cm, tb = canopy_model(scene, graph)
        r = run_case("canopy scene, canopy-243 stock (bridge)", cm, dr_cap)
        r["bridge_seconds"] = round(tb, 3)
        results.append(r)
        e2e = end_to_end(scene, graph)
    except Exception as exc:  # the grouping stage may be missing on a partial checkout
        results.append({"case": "canopy", "error": f"{type(exc).__name__}: {exc}"})
    if args.json:
        print(json.dumps({"compile": comp, "cases": results, "end_to_end": e2e}, indent=1))
        return
    print(f"compiled kernels, first use in a fresh process: empty cache {comp['compile']['cpu']} s CPU "
          f"({comp['compile']['wall']} s wall); cache written {comp['cached']['cpu']} s CPU")
    for r in results:
        print(f"\n## {r['case']}")
        if "error" in r:
            print("  skipped:", r["error"])
            continue
        print(f"  faces {r['faces']}, pieces {r['pieces']}, solver points {r['points']}")
        for s in ("projective", "dr"):
            x = r[s]
            print(f"  settled {s:10s} converged={x['converged']!s:5s} it={x['iterations']:6d} cpu={x['cpu']:7.3f}s "
                  f"wall={x['seconds']:7.3f}s esc={x['escalations']} "
                  f"E={x['energy']:.5e} planarity={x['max_planarity_mm']:.3f}mm "
                  f"target max/mean={x['max_target_distance_mm']:.2f}/{x['mean_target_distance_mm']:.2f}mm "
                  f"viol={x['boundary_violations']} edge={x['max_edge_mismatch_mm']:.3f}mm "
                  f"iso={x['max_isometry_mm']:.3f}mm fold={x['max_fold_angle_error_deg']:.1f}deg "
                  f"mv={x['mountain_valley_violations']}")
        print(f"  DR/projective CPU, settled stop test: {r['ratio_stop_test']}x")
        fc = r["fast"]
        for s in ("projective", "dr"):
            x = fc[s]
            print(f"  fast    {s:10s} converged={x['converged']!s:5s} it={x['iterations']:6d} cpu={x['cpu']:7.3f}s "
                  f"wall={x['seconds']:7.3f}s esc={x['escalations']} "
                  f"planarity={x['max_planarity_mm']:.3f}mm viol={x['boundary_violations']} "
                  f"target max/mean={x['max_target_distance_mm']:.2f}/{x['mean_target_distance_mm']:.2f}mm "
                  f"edge={x['max_edge_mismatch_mm']:.3f}mm iso={x['max_isometry_mm']:.3f}mm "
                  f"fold={x['max_fold_angle_error_deg']:.1f}deg mv={x['mountain_valley_violations']}")
        print(f"  fast    projective, numpy projections: it={fc['projective_numpy']['iterations']} "
              f"cpu={fc['projective_numpy']['cpu']:.3f}s")
        print(f"  DR/projective, fast stop test (same thresholds): {fc['ratio']}x CPU, {fc['ratio_iterations']}x iterations")
        reach = "reached" if r["dr_reached"] else "NOT reached"
        print(f"  DR to the projective settled energy (<= {r['equal_energy_target']:.5e}): {reach} after "
              f"{r['dr_iterations_to_equal_energy']} it, {r['dr_s_to_equal_energy']} s CPU (energy then "
              f"{r['dr_final_energy']:.5e}) -> ratio {'>= ' if not r['dr_reached'] else ''}{r['ratio_equal_energy']}x")
        pd = r["projective_to_dr_energy"]
        print(f"  projective to the DR settled energy: {'reached' if pd['reached'] else 'NOT reached'} after "
              f"{pd['iterations']} it, {pd['cpu']} s CPU (DR: {pd['dr_iterations']} it, {pd['dr_cpu']} s) "
              f"-> ratio {pd['ratio']}x")
    if e2e:
        for mode, x in e2e.items():
            print(f"\nend to end form_find_graph(mode={mode!r}) on the canopy: {x['cpu']} s CPU, {x['wall']} s wall "
                  f"(median), {x['iterations']} it, converged={x['converged']}, planarity {x['max_planarity_mm']} mm, "
                  f"target mean {x['mean_target_distance_mm']} mm, fold error {x['max_fold_angle_error_deg']} deg")


if __name__ == "__main__":
    main()
