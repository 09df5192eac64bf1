"""Benchmarks of the MuJoCo twin (issue 7): fold-cycle and grip real-time factors against raw
``mj_step`` of the same model (baseline measured in the same run), IK speed/success, the
loaded angle against the stroke formula, punch force against the shop formula, and the
calibration campaign.  Run: ``.venv/bin/python benchmarks/bench_sim.py [--plan FAB/plan.json]``
(~3 min on 2 cores; without ``--plan`` the folds of fab's synthetic plan, built as the fab
demo stage does)."""

from __future__ import annotations

import math
import os
import platform
import time

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402


def raw_steps(model, n: int) -> float:
    import mujoco

    d = mujoco.MjData(model)
    t0 = time.perf_counter()
    for _ in range(n):
        mujoco.mj_step(model, d)
    return time.perf_counter() - t0


def synthetic_plan():
    """fab's 21-piece synthetic plan (the ``twin demo`` fab stage without a selection, seed 0)."""
    import tempfile
    from pathlib import Path

    from twin.fab.demo import _synthetic_solution
    from twin.fab.package import find_solution, layout_order, load_sources, read_meshgraph
    from twin.fab.plan import build_plan

    out = Path(tempfile.mkdtemp(prefix="bench_sim_"))
    sol, stock = _synthetic_solution(out, False, 0)
    d, ff, layout = find_solution(sol)
    plan, _ = build_plan(ff, load_sources(ff, layout, stock, None, read_meshgraph(d)), layout_order(layout),
                         source=str(d))
    return plan


def _timers(model, data) -> dict:
    import mujoco

    n = max(data.timer[mujoco.mjtTimer.mjTIMER_STEP].number, 1)
    return {k: data.timer[getattr(mujoco.mjtTimer, "mjTIMER_" + k)].duration / n * 1e6
            for k in ("STEP", "POS_COLLISION", "CONSTRAINT", "POS_MAKE")}


def fold_plan_rows() -> None:
    """Per piece: its folds in the plan's order on the whole piece, fold RTF (stepping loop)
    and with model building, against raw ``mj_step`` of the same models (best of 3 each)."""
    import mujoco

    from twin.fab.bending import angle_for_stroke
    from twin.sim.fold import fold_piece
    from twin.stock.materials import get_material

    import sys

    from twin.errors import SimulationError

    if "--plan" in sys.argv:  # a saved plan (FAB/plan.json), e.g. the one BENCHMARKS.md quotes
        from twin.sim.rehearse import load_plan

        plan, _ = load_plan(sys.argv[sys.argv.index("--plan") + 1])
    else:
        plan = synthetic_plan()
    used = sorted({(fs.die or plan.tooling).name for p in plan.pieces for fs in p.folds})
    print(f"\nfolds of {'the plan' if '--plan' in sys.argv else 'fab' + chr(39) + 's synthetic plan'} "
          f"({len(plan.pieces)} pieces, {sum(len(p.folds) for p in plan.pieces)} folds, dies {', '.join(used)}), "
          "whole piece, plan order, best of 3:")
    print(f"{'piece':9s} {'folds':>5s} {'sim s':>6s} {'RTF':>6s} {'RTF+build':>9s} {'raw RTF':>8s} {'contacts':>8s} "
          f"{'us/step':>7s} {'coll':>5s} {'solver':>6s} {'max|loaded-formula| deg':>23s}")
    worst, allsim, allwall = 1e9, 0.0, 0.0
    for pp in plan.pieces:
        if not pp.folds:
            continue
        mat = get_material(pp.metal)
        best = None
        # each fold on its own die of the plan's die set (older plans: the plan's tooling); a
        # fold planned by hand (no die fits) is not pressed, later folds see it at its target
        dies = [fs.die or plan.tooling for fs in pp.folds]
        by_hand = [fs.die is None and fs.stroke_m == 0 and bool(plan.dies) for fs in pp.folds]
        pressed = [k for k in range(len(pp.folds)) if not by_hand[k]]
        if not pressed:
            continue
        try:
            fold_piece(pp.piece_id, [tuple(p) for p in pp.cut], mat, pp.thickness, list(pp.folds), pressed[0],
                       pp.folds[pressed[0]].stroke_m, dies[pressed[0]])
        except SimulationError as exc:
            print(f"{pp.piece_id:9s} not a tree of hinges (the rehearsal presses strips): {exc}")
            continue
        for _ in range(3):
            done, res, tot = [None] * len(pp.folds), [], 0.0
            for k, fs in enumerate(pp.folds):
                if by_hand[k]:
                    done[k] = fs.target_angle_rad
                    continue
                t0 = time.perf_counter()
                r = fold_piece(pp.piece_id, [tuple(p) for p in pp.cut], mat, pp.thickness, list(pp.folds), k,
                               fs.stroke_m, dies[k], done_angles=done)
                tot += time.perf_counter() - t0
                done[k] = r.final_angle
                res.append(r)
            if best is None or tot < best[1]:
                best = (res, tot)
        res, tot = best
        sim = sum(r.sim_seconds for r in res)
        loop = sum(r.wall_seconds for r in res)
        raw, ncon, tm = 0.0, [], {"STEP": 0.0, "POS_COLLISION": 0.0, "CONSTRAINT": 0.0}
        for r in res:  # raw mj_step of the same model from its initial state (no punch motion)
            bt = 1e9
            for _ in range(3):
                d = mujoco.MjData(r.model)
                t0 = time.perf_counter()
                for _ in range(r.steps):
                    mujoco.mj_step(r.model, d)
                bt = min(bt, time.perf_counter() - t0)
            raw += bt
            ncon.append(d.ncon)
            for key, v in _timers(r.model, d).items():
                if key in tm:
                    tm[key] += v / len(res)
        off = max(abs(math.degrees(r.loaded_angle - angle_for_stroke(pp.folds[k].stroke_m, mat, pp.thickness, dies[k])))
                  for r, k in zip(res, pressed))
        worst = min(worst, sim / loop)
        allsim += sim
        allwall += loop
        print(f"{pp.piece_id:9s} {len(res):5d} {sim:6.2f} {sim / loop:6.1f} {sim / tot:9.1f} {sim / raw:8.1f} "
              f"{np.mean(ncon):8.1f} {tm['STEP']:7.1f} {tm['POS_COLLISION']:5.1f} {tm['CONSTRAINT']:6.1f} {off:23.3f}")
    print(f"all folds: RTF {allsim / allwall:.1f}, worst piece {worst:.1f}")


def main() -> None:
    from twin.fab.bending import stroke_for_angle
    from twin.fab.force import bending_force
    from twin.sim.bendtest import bend_test, build_bend_model, calibrate
    from twin.sim.grip import cup_path, simulate_grip
    from twin.sim.robot import Robot
    from twin.sim.sheet import piece_spec
    from twin.stock.materials import get_material

    print(f"machine: {os.cpu_count()} cpu, {platform.processor() or platform.machine()}, python {platform.python_version()}")
    # 1. fold cycle vs raw mj_step of the same model
    rows = []
    for metal, t in (("galvanized_steel", 0.001), ("stainless_steel", 0.0005), ("aluminium", 0.002)):
        mat = get_material(metal)
        s = stroke_for_angle(math.radians(90), mat, t)
        best = None
        for _ in range(3):
            r = bend_test(metal, t, s)
            best = r if best is None or r.wall_seconds < best.wall_seconds else best
        model, _ = build_bend_model(mat, t, s)
        raw = min(raw_steps(model, best.steps) for _ in range(3))
        rows.append((metal, t, best.sim_seconds / best.wall_seconds, best.sim_seconds / raw,
                     best.wall_seconds / raw, abs(best.loaded_angle_deg - 90.0),
                     best.punch_force_N / bending_force(mat, t, 0.05, 0.02)))
    print("\nfold cycle (90 deg test bend, 50 mm strip, 1 ms step), best of 3:")
    print(f"{'case':28s} {'RTF':>7s} {'raw RTF':>8s} {'overhead':>8s} {'|loaded-formula| deg':>21s} {'F/F_shop':>9s}")
    for m, t, rtf, rrtf, ov, da, fr in rows:
        print(f"{m + f' {t * 1e3:g} mm':28s} {rtf:7.1f} {rrtf:8.1f} {ov:8.2f} {da:21.3f} {fr:9.2f}")
    # 1b. every fold of fab's synthetic plan, per piece, on the whole piece (plan order)
    fold_plan_rows()
    # 2. grip transport vs raw mj_step
    outline = [(0, 0), (0.4, 0), (0.4, 0.3), (0, 0.3)]
    mat = get_material("galvanized_steel")
    path = cup_path([(0.2, 0.15, 0.001), (0.2, 0.15, 0.1), (0.5, 0.15, 0.1)], 5.0)
    best = None
    for _ in range(3):
        res = simulate_grip(lambda: piece_spec("B", outline, mat, 0.001, []), (0.2, 0.15), 0.001, path, 1.0)
        best = res if best is None or res.wall_seconds < best.wall_seconds else best
    raw = min(raw_steps(best.model, len(path)) for _ in range(3))
    print(f"\ngrip transport ({len(path)} steps): RTF {best.sim_seconds / best.wall_seconds:.1f}, "
          f"raw mj_step RTF {best.sim_seconds / raw:.1f}, overhead x{best.wall_seconds / raw:.2f}")
    # 3. IK
    r = Robot.cell(tcp="ee/tcp_punch")
    rng = np.random.default_rng(0)
    n, ok, times = 40, 0, []
    for _ in range(n):
        q = rng.uniform(r.lower * 0.7, r.upper * 0.7)
        pos, quat = r.fk(q)
        t0 = time.perf_counter()
        res = r.ik_result(pos, quat, np.clip(q + rng.normal(0, 0.3, 6), r.lower, r.upper))
        times.append(time.perf_counter() - t0)
        ok += res.converged
    print(f"\nIK (cell, punch TCP, random reachable targets): {ok}/{n} converged, median {np.median(times) * 1e3:.1f} ms, "
          f"p90 {np.percentile(times, 90) * 1e3:.1f} ms")
    # 4. calibration campaign, on the default die and on the demo's calibration die
    from twin.fab.tooling import DEFAULT_TOOLING, die_named
    from twin.sim.calibrate_demo import CALIBRATION_DIE

    for die in (DEFAULT_TOOLING, die_named(CALIBRATION_DIE)):
        t0 = time.perf_counter()
        entries = calibrate(["galvanized_steel", "stainless_steel", "aluminium", "copper"],
                            [0.0005, 0.001, 0.0015, 0.002], tooling=die)
        dt = time.perf_counter() - t0
        print(f"\ncalibration campaign on {die.name}, 16 cases: {dt:.1f} s wall, "
              f"{sum(e.iterations for e in entries) + len(entries)} test bends")
        print(f"{'metal':17s} {'t mm':>5s} {'stroke mm':>9s} {'springback deg':>14s} {'verify deg':>10s} "
              f"{'c (L_b/L_arc)':>13s}")
        for e in entries:
            print(f"{e.metal:17s} {e.thickness * 1e3:5.2f} {e.stroke_m * 1e3:9.3f} {e.springback_deg:14.2f} "
                  f"{e.verify_error_deg:+10.3f} {e.calibration_factor:13.2f}")


if __name__ == "__main__":
    main()
