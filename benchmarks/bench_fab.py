"""Fabrication benchmarks: bending-model round trip and the cost of planning.

    .venv/bin/python benchmarks/bench_fab.py

1. Round trip target angle -> compensated stroke -> loaded angle -> angle after spring-back,
   every metal x 0.5/1/1.5/2 mm x 5..140 deg (where the die reaches), on the default die and a
   V = 8 t die: the largest error (deg); the floor is 0.5 deg.
2. Time per planned fold (compensation by bisection + die checks + force) against the bare
   stroke formula in the same run (ratio).
3. ``build_plan`` and ``write_package`` (warm: ezdxf imported) on the tests' form-found fixture
   (10 pieces): pieces/s.
4. The canopy (``twin design layout --scene scenes/canopy.toml --seed 0``, or a layout directory
   given as the first argument): the floors (cuts inside stock, hole pairing, DXF audit) and the
   robot/manual split per die, against U20 alone and against the whole fold in one press (the
   force model before strokes, same run); presses per fold; why the manual laps are manual and
   how many a 21 mm lap (U40's flange) would let the robot fold; the motion plans' reach:
   targets beyond the arm with the nominal station pose (baseline) and with the marking /
   gripping / die placements of :mod:`twin.fab.poses` and :mod:`twin.fab.motion`.
"""

from __future__ import annotations

import math
import os
import platform
import tempfile
import time
from pathlib import Path

from twin.errors import FabricationError
from twin.fab.bending import angle_for_stroke, stroke_from_flange_angle
from twin.fab.folds import plan_fold
from twin.fab.springback import default_table
from twin.fab.tooling import DEFAULT_TOOLING, DIE_SET, make_tooling
from twin.stock.materials import get_material

METALS = ("galvanized_steel", "aluminium", "stainless_steel", "copper")
THICK = (0.0005, 0.001, 0.0015, 0.002)


def round_trip() -> dict:
    table = default_table()
    out = {}
    for label, die in (("default die V=20 mm", lambda t: DEFAULT_TOOLING), ("V = 8 t", lambda t: make_tooling(die_v=8 * t)),
                       ("die set, chosen per 0.1 m fold", lambda t: None)):
        worst, n, skipped = 0.0, 0, 0
        for metal in METALS:
            m = get_material(metal)
            for t in THICK:
                tool = die(t)
                for deg in range(5, 141, 5):
                    try:
                        f = plan_fold(m, t, math.radians(deg), ((0, 0), (0.1, 0)), tooling=tool, table=table)
                    except FabricationError:
                        skipped += 1
                        continue
                    loaded = angle_for_stroke(f.stroke_m, m, t, f.die)
                    final = loaded - table.springback(loaded, m, t, f.die).springback
                    worst = max(worst, abs(math.degrees(final) - deg))
                    n += 1
        out[label] = (worst, n, skipped)
    return out


def timing() -> tuple[float, float]:
    m = get_material("stainless_steel")
    n = 2000
    t0 = time.perf_counter()
    for i in range(n):
        plan_fold(m, 0.001, math.radians(20 + (i % 100)), ((0, 0), (0.2, 0)), dies=DIE_SET)
    per_fold = (time.perf_counter() - t0) / n
    n2 = 200000
    t0 = time.perf_counter()
    for i in range(n2):
        stroke_from_flange_angle(0.3 + (i % 100) * 1e-3, 0.01, 0.006)
    per_formula = (time.perf_counter() - t0) / n2
    return per_fold, per_formula


def planning() -> tuple[int, float, float]:
    from twin.fab.package import find_solution, load_sources, write_package
    from twin.fab.plan import build_plan

    data = Path(__file__).resolve().parents[1] / "tests" / "fab" / "data"
    d, ff, layout = find_solution(data / "solution")
    sources = load_sources(ff, layout, data / "stock.json")
    reps = 3
    t0 = time.perf_counter()
    for _ in range(reps):
        plan, bolts = build_plan(ff, sources)
    t_plan = (time.perf_counter() - t0) / reps
    with tempfile.TemporaryDirectory() as tmp:
        write_package(plan, ff, bolts, Path(tmp) / "warm")  # imports ezdxf once
        t0 = time.perf_counter()
        write_package(plan, ff, bolts, Path(tmp) / "FAB")
        t_write = time.perf_counter() - t0
    return len(plan.pieces), t_plan, t_write


def canopy(layout_dir: Path | None = None) -> dict:
    """The canopy demonstrator: ``twin design layout --scene scenes/canopy.toml --seed 0`` (run here
    into a temporary directory unless ``layout_dir`` is given), then the fabrication plan with the
    die set and, for comparison, on U20 alone; the floors checked independently of the planner:
    every cut inside its stock outline (shapely, 1 mm cut tolerance), every bolt's holes within
    1 mm in 3D (the plan's pairing on the form-found mesh), every DXF read back by ezdxf with a
    clean audit."""
    import collections

    import ezdxf
    from shapely.geometry import Polygon

    from twin.cli import main as twin_main
    from twin.fab.package import find_solution, layout_order, load_sources, read_meshgraph, write_package
    from twin.fab.plan import build_plan

    tmp = tempfile.TemporaryDirectory()
    if layout_dir is None:
        layout_dir = Path(tmp.name) / "canopy"
        root = Path(__file__).resolve().parents[1]
        t0 = time.perf_counter()
        import contextlib
        import io

        with contextlib.redirect_stdout(io.StringIO()):  # the layout's JSON summary
            rc = twin_main(["design", "layout", "--scene", str(root / "scenes" / "canopy.toml"), "--seed", "0",
                            "--out", str(layout_dir), "--quiet"])
        if rc != 0:
            raise SystemExit(f"twin design layout failed ({rc})")
        print(f"design layout (canopy, seed 0): {time.perf_counter() - t0:.1f} s")
    d, ff, layout = find_solution(layout_dir)
    sources = load_sources(ff, layout, None, None, read_meshgraph(d))
    order = layout_order(layout)
    t0 = time.perf_counter()
    plan, bolts = build_plan(ff, sources, order, source=str(d))
    t_plan = time.perf_counter() - t0
    out = Path(tmp.name) / "FAB"
    summary = write_package(plan, ff, bolts, out)
    outside = [p.piece_id for p in plan.pieces
               if p.stock_outline is None or not Polygon(p.stock_outline).buffer(1e-3).contains(Polygon(p.cut))]
    no_stock = sum(p.stock_outline is None for p in plan.pieces)
    audit = 0
    for f in sorted((out / "dxf").glob("*.dxf")):
        audit += len(ezdxf.readfile(f).audit().errors)
    folds = [(f, "flap" if f.joint else "corrugation", p) for p in plan.pieces for f in p.folds]
    by = collections.Counter((kind, f.die.name if f.die else "hand", f.robot_ok) for f, kind, _ in folds)
    u20, _ = build_plan(ff, sources, order, dies=(DEFAULT_TOOLING,), source=str(d))
    u20_robot = collections.Counter("flap" if f.joint else "corrugation" for p in u20.pieces for f in p.folds
                                    if f.robot_ok)
    # baseline: the whole fold in one press (a blade longer than every fold), the force model before strokes
    import twin.fab.folds as folds_mod

    from twin.records import Stroke

    split = folds_mod.plan_strokes
    folds_mod.plan_strokes = lambda length, blade, per_m, cap=math.inf, overhang=None: (
        Stroke(0.0, length, 0.0, length, length, per_m * length),)
    try:
        whole, _ = build_plan(ff, sources, order, source=str(d))
    finally:
        folds_mod.plan_strokes = split
    whole_robot = collections.Counter("flap" if f.joint else "corrugation" for p in whole.pieces for f in p.folds
                                      if f.robot_ok)
    # what-if: a shorter punch blade (a second punch on the end effector): more, shorter presses
    short_robot = {}
    blade = folds_mod._blade
    for b in (0.06, 0.08):
        folds_mod._blade = lambda b=b: b
        try:
            sp, _ = build_plan(ff, sources, order, source=str(d))
        finally:
            folds_mod._blade = blade
        short_robot[b] = collections.Counter("flap" if f.joint else "corrugation" for p in sp.pieces for f in p.folds
                                             if f.robot_ok)
    presses = collections.Counter(len(f.strokes) for f, _, _ in folds if f.robot_ok)
    # the manual laps: why, and what a 21 mm lap would allow (U40 needs >= 20 mm at these angles)
    from twin.fab.folds import plan_fold
    from twin.stock.materials import get_material

    lap_why = collections.Counter()
    wider = 0
    for f, kind, p in folds:
        if kind != "flap" or f.robot_ok:
            continue
        lap_why["no die fits the flap (by hand)" if f.die is None else
                f"force on {f.die.name}, wider dies need longer flanges" if "flange" in f.manual_reason else
                f"force on {f.die.name}"] += 1
        g = plan_fold(get_material(p.metal), p.thickness, f.target_angle_rad, f.line, f.direction,
                      flange_lengths=(0.021, 1.0), dies=DIE_SET, cut=p.cut)
        wider += g.robot_ok
    # reach: nominal station pose (no placement search) against the planned placements
    from twin.fab.motion import CellFrames, motion_plan_for_piece, reach_violations

    nominal_far = sum(bool(reach_violations(motion_plan_for_piece(p, get_material(p.metal).density,
                                                                  CellFrames(mark_layout=False))))
                      for p in plan.pieces)
    notes = collections.Counter()
    from twin.records import FabPlan, read_json

    for p in FabPlan.from_dict(read_json(out / "plan.json")).pieces:  # with the motion plans' notes
        for n in p.notes:
            for key in ("marking: laid at", "marking: no single placement", "marks by hand", "gripping: laid at",
                        "handling by hand", "along the die"):
                if key in n:
                    notes[key] += 1
    kinds = collections.Counter(kind for _, kind, _ in folds)
    shortened = [-f.flat_correction_m for f, _, _ in folds]
    json_sizes = collections.Counter(b.bolt for b in bolts)
    tmp.cleanup()
    return {"pieces": len(plan.pieces), "t_plan": t_plan, "summary": summary, "outside": outside,
            "no_stock": no_stock, "audit_errors": audit, "by": by, "kinds": kinds, "u20_robot": u20_robot,
            "max_pair_mm": max((b.error for b in bolts), default=0.0) * 1e3, "bolts": len(bolts),
            "bolt_sizes": dict(json_sizes), "max_flat_mm": max(shortened, default=0.0) * 1e3,
            "residuals": dict(ff.residuals), "unbolted": len(plan.extra.get("unbolted_joints", ())),
            "whole_robot": whole_robot, "short_robot": short_robot, "presses": dict(sorted(presses.items())), "lap_why": dict(lap_why),
            "laps_21mm_robot": wider, "nominal_far": nominal_far, "placement_notes": dict(notes)}


def main() -> None:
    print(f"machine: {os.cpu_count()} CPUs, {platform.processor() or platform.machine()}, Python {platform.python_version()}")
    for label, (worst, n, skipped) in round_trip().items():
        print(f"round trip ({label}): max error {worst:.2e} deg over {n} folds ({skipped} beyond the die), floor 0.5 deg")
    per_fold, per_formula = timing()
    print(f"plan_fold: {per_fold * 1e6:.1f} us/fold; bare stroke formula {per_formula * 1e6:.3f} us "
          f"(ratio {per_fold / per_formula:.0f}x)")
    n, t_plan, t_write = planning()
    print(f"build_plan: {n} pieces in {t_plan:.3f} s ({n / t_plan:.1f} pieces/s); "
          f"write_package (plan, DXF, KRL, assembly, cut list): {t_write:.3f} s ({n / t_write:.1f} pieces/s)")
    import sys

    c = canopy(Path(sys.argv[1]) if len(sys.argv) > 1 else None)
    print(f"canopy: {c['pieces']} pieces planned in {c['t_plan']:.2f} s; {c['bolts']} bolts {c['bolt_sizes']}, "
          f"holes pair within {c['max_pair_mm']:.3f} mm (floor 1 mm); cuts outside their stock outline: "
          f"{len(c['outside'])} ({c['no_stock']} without a stock outline); DXF audit errors: {c['audit_errors']}")
    print(f"canopy: joints without room for a bolt: {c['unbolted']}")
    print(f"canopy folds: {dict(c['kinds'])}; flat pattern shortened by at most {c['max_flat_mm']:.3f} mm per fold")
    for (kind, die, ok), k in sorted(c["by"].items()):
        print(f"  {kind:12s} {die}  {'robot ' if ok else 'manual'}  {k}")
    print(f"  on U20 alone: robot folds {dict(c['u20_robot'])}")
    print(f"  whole fold in one press (baseline, same run): robot folds {dict(c['whole_robot'])}")
    print(f"  presses per robot fold: {c['presses']}")
    for b, cnt in c["short_robot"].items():
        print(f"  what-if, a {b * 1e3:.0f} mm punch blade: robot folds {dict(cnt)}")
    print(f"  manual laps: {c['lap_why']}; with 21 mm laps {c['laps_21mm_robot']} of them would be the robot's")
    print(f"  pieces with targets beyond the arm: {len(c['summary']['out_of_reach'])} "
          f"(nominal station pose, no placement search: {c['nominal_far']}); placements: {c['placement_notes']}")


if __name__ == "__main__":
    main()
