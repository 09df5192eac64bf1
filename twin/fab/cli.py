"""``twin fab ...``: bending calculations and fabrication data.

* ``twin fab bend --metal M --thickness T --angle-deg A --length L [--die-v V] [--json]`` —
  one fold through the bending model: stroke, loaded angle, spring-back, inside radius,
  force and whether the robot can push it.
* ``twin fab plan SOLUTION_DIR --out FAB [--stock FILE] [--db DB]`` — the fabrication package
  of a form-found solution (plan.json, DXF, KRL, assembly.json, cutlist.html).
* ``twin fab krl MOTION.json --out DIR`` — KRL ``.src`` + ``.dat`` from a motion-plan record.
* ``twin fab springback add TABLE --metal M --thickness T --stroke S --measured-angle-deg A`` —
  add a measured test bend to a spring-back table (created if missing).

Bad arguments print one line ``twin: error: ...`` and exit 2.
"""

from __future__ import annotations

import argparse
import json
import math
import sys

__all__ = ["register"]


class _OneLineParser(argparse.ArgumentParser):
    """Argument errors as one line ``twin: error: <prog>: <message>`` and exit 2."""

    def error(self, message: str):  # type: ignore[override]
        print(f"twin: error: {self.prog}: {message}", file=sys.stderr)
        sys.exit(2)

    def parse_known_args(self, args=None, namespace=None):  # type: ignore[override]
        ns, extras = super().parse_known_args(args, namespace)
        if extras:
            self.error("unrecognized arguments: " + " ".join(extras))
        return ns, []


def _finite(text: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not math.isfinite(v):
        raise argparse.ArgumentTypeError(f"{text!r} is not a finite number")
    return v


def _positive(text: str) -> float:
    v = _finite(text)
    if v <= 0:
        raise argparse.ArgumentTypeError(f"{text!r} must be > 0")
    return v


def _tooling_args(p: argparse.ArgumentParser) -> None:
    p.add_argument("--die-v", type=_positive, default=None, metavar="M",
                   help="use this one die: opening V between shoulder-radius centres (m); default: each fold "
                        "gets the die of the set U20/U40/U60/U80 by twin.fab.folds.choose_die")
    p.add_argument("--die-shoulder-radius", type=_positive, default=None, metavar="M",
                   help="die shoulder radius (m; default V/10, 0.002 on the default die)")
    p.add_argument("--punch-radius", type=_positive, default=None, metavar="M", help="punch nose radius (m; default 0.001)")
    p.add_argument("--die-depth", type=_positive, default=None, metavar="M", help="die channel depth (m; default 0.020)")


def _cell_args(p: argparse.ArgumentParser) -> None:
    """Spring-back table and robot options (``bend`` and ``plan``)."""
    p.add_argument("--springback-table", default=None, metavar="FILE", help="calibrated spring-back table (JSON)")
    p.add_argument("--robot", default="kr6_r900_sixx", help="robot model (kr6_r900_sixx, kr10_r1100_sixx)")
    p.add_argument("--robot-capacity", type=_positive, default=None, metavar="N", help="robot pushing capacity (N)")


def _group(sub: argparse._SubParsersAction, name: str, help: str, dest: str) -> argparse._SubParsersAction:
    """A command group (``twin fab``, ``twin fab springback``): bare, it prints its help."""
    g = sub.add_parser(name, help=help)
    g.set_defaults(func=None, _parser=g)
    return g.add_subparsers(dest=dest, metavar="COMMAND", parser_class=_OneLineParser)


def _given_tooling(args: argparse.Namespace):
    """The one die the --die-* options describe, or ``None`` (choose per fold from the die set)."""
    from twin.fab.tooling import make_tooling

    if all(getattr(args, k) is None for k in ("die_v", "die_shoulder_radius", "punch_radius", "die_depth")):
        return None
    return make_tooling(args.die_v, args.die_shoulder_radius, args.punch_radius, args.die_depth)


def _cmd_bend(args: argparse.Namespace) -> int:
    from twin.fab.folds import plan_fold
    from twin.fab.robot import get_robot
    from twin.fab.springback import SpringbackTable, default_table
    from twin.stock.materials import get_material

    material = get_material(args.metal)
    tooling = _given_tooling(args)
    table = (SpringbackTable.load(args.springback_table).with_fallback(default_table()) if args.springback_table
             else default_table())
    robot = get_robot(args.robot, args.robot_capacity)
    from twin.fab.tooling import DIE_SET

    fold = plan_fold(material, args.thickness, math.radians(args.angle_deg), ((0.0, 0.0), (args.length, 0.0)),
                     robot=robot, tooling=tooling, table=table, fold="bend",
                     dies=DIE_SET if tooling is None else None)
    out = {
        "stroke_m": fold.stroke_m,
        "loaded_angle_deg": math.degrees(fold.compensated_angle_rad),
        "springback_deg": math.degrees(fold.springback_rad or 0.0),
        "inside_radius_m": fold.inside_radius_m,
        "force_N": fold.force_N,
        "robot_ok": fold.robot_ok,
        "fold_force_N": fold.force_N if not fold.strokes else
        sum(st.force_N * (st.s1_m - st.s0_m) / st.contact_m for st in fold.strokes if st.contact_m > 0),
        "strokes": [st.to_dict() for st in fold.strokes],
        "manual_reason": fold.manual_reason,
        "target_angle_deg": args.angle_deg,
        "springback_source": fold.springback_source,
        "robot_capacity_N": robot.push_capacity_N,
        "die": fold.die.name if fold.die else "",
        "die_v_m": fold.die.die_v if fold.die else None,
        "die_choice": fold.die_choice,
        "springback_table": fold.springback_table,
        "k_factor": fold.k_factor,
        "flat_correction_m": fold.flat_correction_m,
    }
    if args.json:
        print(json.dumps(out))
    else:
        verdict = "robot" if fold.robot_ok else f"manual (robot pushes {robot.push_capacity_N:.0f} N)"
        print(f"{args.metal} {args.thickness * 1e3:g} mm, {args.angle_deg:g} deg over {args.length * 1e3:g} mm "
              f"on die {fold.die.name} (V = {fold.die.die_v * 1e3:g} mm, {fold.die_choice})")
        print(f"  stroke          {fold.stroke_m * 1e3:.3f} mm")
        print(f"  loaded angle    {out['loaded_angle_deg']:.2f} deg")
        print(f"  spring-back     {out['springback_deg']:.2f} deg ({fold.springback_source})")
        print(f"  inside radius   {fold.inside_radius_m * 1e3:.2f} mm")
        print(f"  force           {fold.force_N:.0f} N on the hardest of {len(fold.strokes)} press(es) -> {verdict}")
        if fold.manual_reason:
            print(f"  manual because  {fold.manual_reason}")
    return 0


def _cmd_plan(args: argparse.Namespace) -> int:
    from twin.fab.package import find_solution, layout_order, load_sources, read_meshgraph, write_package
    from twin.fab.plan import build_plan
    from twin.fab.robot import get_robot
    from twin.fab.springback import SpringbackTable, default_table

    d, ff, layout = find_solution(args.solution)
    db = args.db if getattr(args, "db_given", False) else None
    sources = load_sources(ff, layout, args.stock, db, read_meshgraph(d))
    order = layout_order(layout)
    tooling = _given_tooling(args)
    table = (SpringbackTable.load(args.springback_table).with_fallback(default_table()) if args.springback_table
             else default_table())
    robot = get_robot(args.robot, args.robot_capacity)
    plan, bolts = build_plan(ff, sources, order, robot, tooling, table, source=str(d))
    summary = write_package(plan, ff, bolts, args.out)
    if args.json:
        print(json.dumps(summary))
    else:
        print(f"{summary['out']}: {summary['pieces']} pieces, {summary['folds']} folds "
              f"({summary['robot_folds']} robot, {summary['manual_folds']} manual), {summary['bolts']} bolts "
              f"(holes pair within {summary['max_hole_pair_error_mm']:.2f} mm)"
              + (f"; {summary['unbolted_joints']} joints without room for a bolt (plan.json extra.unbolted_joints)"
                 if summary.get("unbolted_joints") else "")
              + (f"; {summary['marking_relocated']} pieces laid elsewhere on the station for marking"
                 if summary.get("marking_relocated") else "")
              + (f"; marks by hand on {len(summary['marks_by_hand'])} pieces" if summary.get("marks_by_hand") else "")
              + (f"; {len(summary['out_of_reach'])} pieces with targets beyond the arm" if summary.get("out_of_reach")
                 else ""))
    return 0


def _cmd_krl(args: argparse.Namespace) -> int:
    from twin.errors import RecordError
    from twin.fab.krl import write_krl
    from twin.records import MotionPlan, read_json

    try:
        mp = MotionPlan.from_dict(read_json(args.motion))
    except RecordError as exc:
        msg = str(exc)
        raise RecordError(msg if msg.startswith(str(args.motion)) else f"{args.motion}: {msg}") from None
    src, dat = write_krl(mp, args.out)
    print(f"{src}\n{dat}")
    return 0


def _cmd_springback_add(args: argparse.Namespace) -> int:
    from pathlib import Path

    from twin.fab.springback import SpringbackTable
    from twin.fab.tooling import make_tooling
    from twin.stock.materials import get_material

    get_material(args.metal)
    path = Path(args.table)
    if path.exists():
        table = SpringbackTable.load(path)
        if any(v is not None for v in (args.die_v, args.die_shoulder_radius, args.punch_radius, args.die_depth)):
            from twin.errors import ConfigError

            raise ConfigError(f"{path}: the table's die is fixed by the file; omit the --die-* options")
    else:
        table = SpringbackTable(tooling=make_tooling(args.die_v, args.die_shoulder_radius, args.punch_radius,
                                                     args.die_depth), source="measured test bends")
    e = table.add_measurement(args.metal, args.thickness, args.stroke, math.radians(args.measured_angle_deg),
                              source=args.source)
    table.save(path)
    print(f"{path}: added {e.metal} {e.thickness * 1e3:g} mm, stroke {e.stroke_m * 1e3:.3f} mm, "
          f"spring-back {e.springback_deg:.2f} deg ({len(table.entries)} entries)")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from twin.cli import common

    fsub = _group(sub, "fab", "fabrication: bending physics, plans, DXF, KRL", "fab_command")

    b = fsub.add_parser("bend", parents=[common()], help="one fold through the bending model (stroke, force, spring-back)")
    b.add_argument("--metal", required=True, help="galvanized_steel, stainless_steel, aluminium, copper")
    b.add_argument("--thickness", type=_positive, required=True, metavar="M", help="sheet thickness (m, 1 mm = 0.001)")
    b.add_argument("--angle-deg", type=_positive, required=True, help="target bend angle after spring-back (deg, 0 = flat)")
    b.add_argument("--length", type=_positive, required=True, metavar="M", help="fold length (m)")
    _tooling_args(b)
    _cell_args(b)
    b.add_argument("--json", action="store_true", help="print JSON")
    b.set_defaults(func=_cmd_bend)

    pl = fsub.add_parser("plan", parents=[common()], help="fabrication package of a form-found solution")
    pl.add_argument("solution", metavar="SOLUTION_DIR", help="directory with formfound.json (and layout.json)")
    pl.add_argument("--out", required=True, metavar="FAB", help="output directory (replaced when complete)")
    pl.add_argument("--stock", default=None, metavar="FILE", help="stock file (outlines, markers, metal, thickness); "
                    "with --db the inventory is used too and every piece must still be available or reserved")
    _tooling_args(pl)
    _cell_args(pl)
    pl.add_argument("--json", action="store_true", help="print the summary as JSON")
    pl.set_defaults(func=_cmd_plan)

    k = fsub.add_parser("krl", parents=[common()], help="KRL .src/.dat from a motion-plan record (JSON)")
    k.add_argument("motion", metavar="MOTION.json", help="a twin.motion_plan/1 record")
    k.add_argument("--out", required=True, metavar="DIR", help="directory for NAME.src and NAME.dat")
    k.set_defaults(func=_cmd_krl)

    ssub = _group(fsub, "springback", "spring-back tables", "springback_command")
    a = ssub.add_parser("add", parents=[common()], help="add a measured test bend to a table (created if missing)")
    a.add_argument("table", metavar="TABLE", help="spring-back table JSON file")
    a.add_argument("--metal", required=True)
    a.add_argument("--thickness", type=_positive, required=True, metavar="M")
    a.add_argument("--stroke", type=_positive, required=True, metavar="M", help="stroke made (m)")
    a.add_argument("--measured-angle-deg", type=_positive, required=True, help="bend angle measured after release (deg)")
    a.add_argument("--source", default="measured", help="note stored with the entry")
    _tooling_args(a)
    a.set_defaults(func=_cmd_springback_add)
