"""Form-finding benchmark: projective (prefactored, L-BFGS) vs explicit dynamic relaxation.

Runs, on the same goals and from the same start:

1. a synthetic corrugated strip shell on a sphere (double curvature, 20 strips x 16
   stations = 320 faces, 170 pieces, tight stock so the outline limit binds, 10 mm noise);
2. the real canopy (scenes/canopy.toml, canopy-243 stock): grouping → mesh graph → bridge.

For each: time and iterations of both solvers through ``form_find`` (the same stop test:
goals settled, then max planarity <= 0.5 mm and every cut inside its outline, with the
same escalation), their residuals, settled and in the fast mode (stop as soon as the
thresholds hold, 2 mm inset).  Then "at equal residual", on the issue's own residual
report (max planarity, max and mean target distance, boundary violations, edge mismatch):
both solvers from the same start on the same goals with no stop test, their residuals
recorded along the way, and each one's time to a report at least as good as the other's
on all five (DR capped; not reaching it gives a lower bound).  Where the two solvers end:
energies, gradients, and the projective solver restarted from DR's end state (does DR
crawl, or has it settled in another equilibrium?).  Times are CPU
seconds of this process (``time.process_time``; wall beside them: the machine is shared),
measured after a warm-up that loads the compiled goal kernels; the kernels' first compile
(empty numba cache, in a subprocess) and the numpy-only fast mode are measured separately.
Usage: ``.venv/bin/python benchmarks/bench_formfind.py [--quick] [--twist-fold M]``.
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
from twin.records import GroupingParams


def fast_model(model):
    """``model`` with the fast mode's safety inset on every piece (a copy)."""
    m = copy.deepcopy(model)
    for p in m.pieces:
        p.margin = FAST["margin"]
    return m


def fast_case(model, dr_seconds: float) -> dict:
    """The fast mode (:data:`~twin.design.formfind.bridge.FAST`: stop as soon as the residual
    thresholds hold, 2 mm inset) for both solvers: the same model, stop test and thresholds."""
    m = fast_model(model)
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


#: the residuals the issue's floor compares ("at equal residual"): a state is at least as good
#: as another when none of these is larger
FLOOR_RESIDUALS = ("max_planarity_mm", "max_target_distance_mm", "mean_target_distance_mm", "boundary_violations",
                   "max_edge_mismatch_mm")


def trajectory(model, solver: str, max_iter: int, max_cpu: float, every: int) -> dict:
    """One solver from the model's start with no stop test: the residual report every
    ``every`` iterations, ``[(iteration, solver CPU s, residuals)]`` (the CPU of the
    residual checks themselves is taken out), and the final points and energy."""
    from twin.design.formfind.residuals import residuals

    b = build(model)
    system = GoalSystem(len(b.P0), b.groups, fixed=b.fixed)
    eng = ProjectiveSolver(system) if solver == "projective" else DynamicRelaxationSolver(system)
    rec: list = []
    st = {"check": 0.0, "it": 0}
    c0 = time.process_time()

    def check(P):
        t = time.process_time()
        st["it"] += every
        r = residuals(b, P, exact_boundary=True)
        rec.append((st["it"], t - c0 - st["check"], {k: r[k] for k in FLOOR_RESIDUALS}))
        st["check"] += time.process_time() - t
        return t - c0 - st["check"] > max_cpu

    res = eng.solve(b.P0, StopRule(move_tol=0.0, max_iter=max_iter, check=check, check_every=every, early=True))
    p, bb, KP, E = system.state(res.P)
    return {"rec": rec, "P": res.P, "energy": E, "gradient": float(np.abs((KP - bb)[system.free]).max()),
            "system": system, "built": b}


def first_as_good(rec: list, ref: dict):
    """The first ``(iteration, CPU s)`` of ``rec`` at least as good as ``ref`` on every floor
    residual, or ``None``."""
    return next(((it, t) for it, t, r in rec if all(r[k] <= ref[k] for k in FLOOR_RESIDUALS)), None)


def equal_residual(model, fin: dict, dr_cpu: float) -> dict:
    """Each solver's time to a residual report at least as good as the other solver's
    ``fin`` (on all five floor residuals), from trajectories of both on ``model``, and where
    the two settle: the energies and gradients at the ends, and the projective solver
    restarted from DR's end state."""
    proj = trajectory(model, "projective", 3000, 20.0, 1)
    dr = trajectory(model, "dr", 10**8, dr_cpu, 10)
    refs = {s: {k: fin[s][k] for k in FLOOR_RESIDUALS} for s in ("projective", "dr")}
    out = {"projective_to_dr": first_as_good(proj["rec"], refs["dr"]),
           "dr_to_projective": first_as_good(dr["rec"], refs["projective"]), "refs": refs,
           "projective_to_own": first_as_good(proj["rec"], refs["projective"]),
           "dr_to_own": first_as_good(dr["rec"], refs["dr"]),
           "dr_searched": (dr["rec"][-1][0], dr["rec"][-1][1]) if dr["rec"] else (0, 0.0)}
    # is DR slow or elsewhere? the projective solver from DR's end state, on the same goals
    again = ProjectiveSolver(dr["system"]).solve(dr["P"], StopRule(move_tol=0.0, max_iter=300))
    out["basins"] = {"projective_energy": proj["energy"], "projective_gradient": proj["gradient"],
                     "dr_energy": dr["energy"], "dr_gradient": dr["gradient"],
                     "projective_from_dr_energy": again.energy,
                     "last": {"projective": proj["rec"][-1][2] if proj["rec"] else {},
                              "dr": dr["rec"][-1][2] if dr["rec"] else {}}}
    return out


def run_case(name: str, model, dr_seconds: float) -> dict:
    """Both solvers through :func:`form_find` (same stop test and escalation), settled and
    fast, then each solver's time to the other's residuals (:func:`equal_residual`)."""
    b = build(model)
    out = {"case": name, "faces": len(model.faces), "pieces": len(model.pieces), "points": len(b.P0)}
    out["fast"] = fast_case(model, dr_seconds)
    cpu = {}
    for solver in ("projective", "dr"):
        c0 = time.process_time()
        r = form_find(model, solver=solver, max_seconds=20.0 if solver == "projective" else dr_seconds)
        cpu[solver] = time.process_time() - c0
        out[solver] = {"converged": r.converged, "iterations": r.iterations, "seconds": round(r.seconds, 3),
                       "cpu": round(cpu[solver], 3), "energy": r.result.energy, "escalations": r.escalations,
                       **{k: (round(v, 4) if isinstance(v, float) else v) for k, v in r.residuals.items()
                          if k != "violating_pieces"}}
    out["ratio_stop_test"] = round(cpu["dr"] / cpu["projective"], 1)
    out["equal_residual"] = {"settled": equal_residual(model, out, dr_seconds),
                             "fast": equal_residual(fast_model(model), out["fast"], dr_seconds)}
    return out


def canopy_graph(twist_fold: float | None = None):
    """The canopy scene and its mesh graph (grouping seed 0, canopy-243 stock; twist folds
    the grouping's default unless ``twist_fold`` (m) is given, 0 for none)."""
    from pathlib import Path

    from twin.design.cli import load_pieces
    from twin.design.grouping import group
    from twin.design.meshgraph import build_mesh_graph
    from twin.design.scene import load_scene
    from twin.records import GroupingParams

    scene = load_scene("scenes/canopy.toml")
    pieces, cls = load_pieces(scene.stock, 0, Path("scenes"))
    params = GroupingParams(seed=0) if twist_fold is None else GroupingParams(seed=0, twist_fold=twist_fold)
    layout = group(scene, pieces, cls, params)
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
    ap.add_argument("--twist-fold", type=float, default=None, metavar="M",
                    help="the canopy's twist-fold threshold (m; default the grouping's, 0 for none)")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    cpu = next((ln.split(":", 1)[1].strip() for ln in open("/proc/cpuinfo") if ln.startswith("model name")), "?")
    print(f"# machine: {os.cpu_count()} CPUs, {cpu}, Python {platform.python_version()}, "
          f"load {os.getloadavg()[0]:.1f}")
    dr_cap = 10.0 if args.quick else 60.0
    comp = compile_seconds()
    m = corrugated_strips(Sphere(4.0), b_range=(-0.3, 0.3), seed=0, noise=0.01, slack=(0.5, 1.5))
    form_find(m, max_iter=3, max_seconds=60.0)  # warm-up (with warm_kernels): load the compiled kernels before anything is timed
    results = [run_case("synthetic corrugated sphere strips (320 faces)", m, dr_cap)]
    e2e = None
    try:
        scene, graph = canopy_graph(args.twist_fold)
        cm, tb = canopy_model(scene, graph)
        tw = GroupingParams.twist_fold if args.twist_fold is None else args.twist_fold
        r = run_case(f"canopy scene, canopy-243 stock (bridge), twist folds {tw * 1e3:g} mm", cm, dr_cap)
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
        for mode, er in r["equal_residual"].items():
            hd, hp = er["dr_to_projective"], er["projective_to_dr"]
            n, t = er["dr_searched"]
            print(f"  equal residual ({mode}: all of {', '.join(FLOOR_RESIDUALS)} at most the other's):")
            po, do = er["projective_to_own"], er["dr_to_own"]
            print(f"    the projective result ({_fmt(er['refs']['projective'])}): projective "
                  + (f"{po[0]} it, {po[1]:.3f} s" if po else "-") + "; DR "
                  + (f"{hd[0]} it, {hd[1]:.3f} s" if hd else f"NOT reached in {n} it, {t:.1f} s")
                  + (f" -> {'>= ' if not hd else ''}{(hd[1] if hd else t) / po[1]:.1f}x" if po else ""))
            print(f"    the DR result ({_fmt(er['refs']['dr'])}): DR "
                  + (f"{do[0]} it, {do[1]:.3f} s" if do else "-") + "; projective "
                  + (f"{hp[0]} it, {hp[1]:.3f} s" if hp else "NOT reached")
                  + (f" -> {do[1] / hp[1]:.1f}x" if (hp and do) else ""))
            bs = er["basins"]
            print(f"    ends: projective E={bs['projective_energy']:.5e} |grad|max={bs['projective_gradient']:.1e} "
                  f"({_fmt(bs['last']['projective'])}); DR E={bs['dr_energy']:.5e} |grad|max={bs['dr_gradient']:.1e} "
                  f"({_fmt(bs['last']['dr'])}); projective restarted from DR's end: E={bs['projective_from_dr_energy']:.5e}")
    if e2e:
        for mode, x in e2e.items():
            print(f"\nend to end form_find_graph(mode={mode!r}) on the canopy: {x['cpu']} s CPU, {x['wall']} s wall "
                  f"(median), {x['iterations']} it, converged={x['converged']}, planarity {x['max_planarity_mm']} mm, "
                  f"target mean {x['mean_target_distance_mm']} mm, fold error {x['max_fold_angle_error_deg']} deg")


def _fmt(r: dict) -> str:
    """A floor residual report in one short string."""
    return (f"planarity {r['max_planarity_mm']:.2f} mm, target {r['max_target_distance_mm']:.1f}/"
            f"{r['mean_target_distance_mm']:.2f} mm, {r['boundary_violations']} outside, edge {r['max_edge_mismatch_mm']:.2f} mm")


if __name__ == "__main__":
    main()
