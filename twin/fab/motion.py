"""The robot program of one piece as a :class:`twin.records.MotionPlan` (SI units).

The cell (world = robot base, z up).  Its geometry is read, like the twin's cell
(``twin/sim/cell.py``, which this module may not import), from the one cell file
``scenes/fabrication_cell/cell.toml`` (:func:`twin.records.cell.cell_geometry`):

* tracking station base ``TRACKING``: the station frame (table corner, z up, table top z = 0)
  at (0.30, 0.60, 0) rotated -90 deg about z; pieces lie on it at a nominal pose, and the
  camera corrects that pose at run time over RSI.
* folding station base ``FOLDING``: the die frame at (-0.05, -0.62, 0.06): origin on the die's
  fold line at the shoulder tops, x along the die, z up.

Tools, KUKA conventions: TCP frames are given in ``$FLANGE`` (x out of the flange face) and a
TCP's **x axis is the tool's working direction**, so a tool pointing down is ``B 90``.  From
models/end_effector (whose flange site is ROS-I ``tool0``, z out; ``$FLANGE = tool0 Ry(-90 deg)``):
``PUNCH`` (axial, 175.7 mm out; TCP y along the blade), ``SUCTION`` (cup facing the flange's
-z, 45.7 mm out and 105 mm aside), ``MARKER`` (spring centre punch facing +z, 45.7 mm out,
110 mm aside).

Postures: a side-mounted tool pointing down reaches best with the flange's x axis (the
forearm) pointing away from the robot, so the marker and the cup are turned about the
vertical to match the radial direction of each target (for the cup this fixes where it sits
on the piece: the piece's nominal yaw on the station and its yaw on the die are chosen for
it, and each fold line may lie on the die either way round, whichever needs less turning).

I/O (:data:`IO`): ``$OUT[1]`` vacuum valve, ``$OUT[2]`` marker punch trigger, ``$OUT[3]``
operator request lamp; ``$IN[1]`` vacuum reached, ``$IN[2]`` operator done.

Sequence per piece: home -> mark every marking point (camera-corrected, RSI) -> operator:
cut and drill by hand, put the piece back, confirm -> grip (camera-corrected) -> for each
robot fold, in the plan's order: place the piece with the fold line on the die axis (valley
folds top face up, mountain folds bottom face up: where the direction changes the piece goes
back to the station and the operator turns it over), release, press the compensated stroke
with the punch (one press per :class:`twin.records.Stroke` of the fold, the blade moved
along the die axis between them), re-grip -> leave the piece on the die -> home.  Manual
folds are skipped (the plan marks them).  Assumptions, for the rehearsal in the twin to
check: the gripped face stays level while carried and contains the current fold's flange;
after turning over, the piece lies on the station at its nominal place.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from twin.fab.grip import force_balance
from twin.fab.krl import krl_name
from twin.fab.poses import (MIN_TCP_RADIUS_M, MarkingLayout, MarkSetup, _arm, _radial, _rot2, _wrap,  # noqa: F401
                            _yaw_of, marking_layout, quat_axis, quat_mul, reach_violations, tool_down, wrist_excess)
from twin.records.cell import GRIP_SAFETY_FACTOR, cell_geometry
from twin.records.fab import Frame, IOEvent, MotionPlan, Move, PiecePlan, RSISegment
from twin.stock.geometry import polygon_area

__all__ = ["IO", "CellFrames", "DEFAULT_CELL", "HOME_AXES", "motion_plan_for_piece", "quat_mul", "quat_axis",
           "tool_down", "reach_violations"]

#: Digital I/O of the cell.
IO = {"vacuum_out": 1, "marker_out": 2, "lamp_out": 3, "vacuum_ok_in": 1, "operator_ok_in": 2}

#: Between marks farther apart than this (m), or with the marker turning more than
#: ``MARK_HOP_TURN`` (rad) about the vertical, the marker lifts ``MARK_HOP_LIFT_M`` more and
#: moves across by PTP instead of a straight LIN.
MARK_HOP_M = 0.15
MARK_HOP_TURN = math.radians(30.0)
MARK_HOP_LIFT_M = 0.1

#: Home {A1 0, A2 -90, A3 90, A4 0, A5 90, A6 0} (rad): the twin's home keyframe, wrist down.
HOME_AXES = (0.0, -math.pi / 2, math.pi / 2, 0.0, math.pi / 2, 0.0)


@dataclass(frozen=True)
class CellFrames:
    """Frames and motion parameters of the cell (m, rad, m/s).

    Attributes:
        tracking: station frame in the robot base (a rotation about z only).
        folding: die frame in the robot base (a rotation about z only).
        tools: ``MARKER``, ``SUCTION``, ``PUNCH`` TCPs in ``$FLANGE`` (KUKA: x out of the flange).
        piece_xy: nominal place of the piece's centre (its cut outline's centroid) on the
            station (m); its yaw is chosen per piece for the gripper's posture.  For marking the
            piece may lie elsewhere on the table, turned, or in two set-ups, so that the marker
            reaches every mark (:func:`twin.fab.poses.marking_layout`).
        table: the station table ``(x0, y0, x1, y1)`` (station frame, m; the tracking station
            model's table top) the piece must lie on; ``None``: no limit.
        die_length: length of the dies in the holder (m); a fold may lie off the die's middle
            by up to half the difference to its own length when that brings the grip in reach.
        mark_layout: search the marking placement (``False``: mark at the nominal pose, reach
            or not, e.g. to test the reach check).
        clearance: approach height above a surface (m).
        travel_vel, travel_acc: PTP fractions of the axis limits.
        lin_vel, lin_acc: approach LIN speed (m/s) and acceleration (m/s^2).
        contact_vel: LIN speed for the last millimetres and the marking contact (m/s).
        stroke_vel: punch speed during the stroke (m/s).
        vacuum_hold_N: suction holding force (N): ΔP · A · η of the end effector's cup
            (:meth:`twin.records.cell.CellGeometry.holding_force`, the twin's value too).
        grip_safety: safety factor on the holding force when choosing carry accelerations; a
            piece the cup cannot lift with it at the slowest carry acceleration is laid on the
            die by the operator (the twin's grip check: pull-off ``F_h ≥ S·m·(g + a)``).
        dwell_s: dwell at the bottom of a stroke (s).
        default_die: the die mounted in the holder at the start (its base is ``folding``);
            every die of the set sits in the same holder, shoulder tops at the die frame,
            and has its own base ``DIE_<name>`` (same nominal pose, measured separately on a
            real cell).  A fold on another die sends the piece back to the station, the
            operator mounts the die (lamp ``$OUT[3]``, confirm ``$IN[2]``), and the piece is
            gripped again.
    """

    tracking: Frame = Frame(1, "TRACKING", cell_geometry().relative(cell_geometry().station_position),
                            quat_axis("z", cell_geometry().station_yaw))
    folding: Frame = Frame(2, "FOLDING", cell_geometry().relative(cell_geometry().die_position),
                           quat_axis("z", cell_geometry().die_yaw))
    tools: tuple[Frame, ...] = (
        Frame(1, "MARKER", (0.0457, 0.0, 0.110), quat_axis("y", -math.pi / 2)),
        Frame(2, "SUCTION", (0.0457, 0.0, -0.105), quat_axis("y", math.pi / 2)),
        Frame(3, "PUNCH", (0.1757, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
    )
    piece_xy: tuple[float, float] = (0.20, 0.25)
    table: tuple[float, float, float, float] | None = cell_geometry().station_table
    mark_layout: bool = True
    die_length: float = cell_geometry().die_length
    clearance: float = 0.05
    travel_vel: float = 0.3
    travel_acc: float = 0.5
    lin_vel: float = 0.1
    lin_acc: float = 0.5
    contact_vel: float = 0.01
    stroke_vel: float = 0.005
    vacuum_hold_N: float = cell_geometry().holding_force()
    grip_safety: float = GRIP_SAFETY_FACTOR
    dwell_s: float = 0.5
    default_die: str = "U20"


DEFAULT_CELL = CellFrames()
#: The slowest carry acceleration (m/s^2) a motion plan uses with the cup.
_MIN_CARRY_ACC = 0.1


def _die_name(f, cell: CellFrames) -> str:
    """The die a fold is made on (its ``FoldSpec.die``; plans without one: the cell's default)."""
    return f.die.name if f.die is not None and f.die.name else cell.default_die


def _die_base(name: str, cell: CellFrames) -> Frame:
    """The base frame of die ``name``: ``FOLDING`` for the default die, else ``DIE_<name>`` at
    the same holder (index 3 + the die's place in :data:`twin.fab.tooling.DIE_SET`)."""
    if name == cell.default_die:
        return cell.folding
    from twin.fab.tooling import DIE_SET

    names = [d.name for d in DIE_SET]
    k = names.index(name) if name in names else len(names) + (sum(map(ord, name)) % 8)
    return Frame(3 + k, krl_name(f"DIE_{name}")[:19], cell.folding.position, cell.folding.quat_wxyz)


def _centroid(poly) -> tuple[float, float]:
    a = cx = cy = 0.0
    n = len(poly)
    for i in range(n):
        x0, y0 = poly[i]
        x1, y1 = poly[(i + 1) % n]
        cr = x0 * y1 - x1 * y0
        a, cx, cy = a + cr, cx + (x0 + x1) * cr, cy + (y0 + y1) * cr
    if abs(a) < 1e-15:
        return (sum(p[0] for p in poly) / n, sum(p[1] for p in poly) / n)
    return (cx / (3 * a), cy / (3 * a))



def motion_plan_for_piece(piece: PiecePlan, density: float, cell: CellFrames = DEFAULT_CELL,
                          name: str | None = None) -> MotionPlan:
    """The motion plan of ``piece`` (module docstring); ``density`` (kg/m^3) sets carry accelerations."""
    tools = {f.name: f.index for f in cell.tools}
    trk, fold_base = cell.tracking, cell.folding
    t = piece.thickness
    moves: list[Move] = []
    events: list[IOEvent] = []
    segs: list[RSISegment] = []

    def add(kind, tool, base, pos=None, quat=None, axes=None, vel=None, acc=None, comment="", nm=""):
        if vel is None:
            vel = cell.travel_vel if kind == "ptp" else cell.lin_vel
        if acc is None:
            acc = cell.travel_acc if kind == "ptp" else cell.lin_acc
        moves.append(Move(kind, tools[tool], base.index, pos, quat, axes, vel, acc,
                          nm or f"XP{len(moves) + 1}", comment))
        return len(moves) - 1

    def event(name, output, value, wait_in=None, dwell=0.0):
        events.append(IOEvent(len(moves) - 1, output, value, name, wait_in, True, dwell))

    robot_folds = [f for f in piece.folds if f.robot_ok]
    mass = density * polygon_area(piece.cut) * t
    gx, gy = piece.grip[:2] if piece.grip is not None else (0.0, 0.0)
    px, py = cell.piece_xy
    cx, cy = _centroid(piece.cut)  # the piece is laid with its centre on the nominal place
    # carry acceleration: the largest (<= lin_acc, up and sideways alike) the cup holds the piece
    # with by the twin's force balance (pull-off, slip, peel about the cup's rim)
    com_offset = math.hypot(gx - cx, gy - cy)

    def grip_balance(acc: float):
        return force_balance(mass, acc, acc, cell.vacuum_hold_N, com_offset, safety=cell.grip_safety)

    carry_acc, slowest = cell.lin_acc, grip_balance(_MIN_CARRY_ACC)
    too_heavy = not slowest.held
    if too_heavy:
        carry_acc = _MIN_CARRY_ACC
    elif not grip_balance(carry_acc).held:
        lo, hi = _MIN_CARRY_ACC, cell.lin_acc
        for _ in range(30):
            lo, hi = ((lo + hi) / 2, hi) if grip_balance((lo + hi) / 2).held else (lo, (lo + hi) / 2)
        carry_acc = lo
    die_yaw = _radial(fold_base, (0.0, 0.0))  # the cup's TCP z on the die: radial, outward

    suction = next(fr for fr in cell.tools if fr.name == "SUCTION")
    cache = _arm(None)

    def cup_excess(base, xy, yaw_tool) -> float:
        """Reach excess (m) of the cup on the sheet and above it at ``xy`` of ``base``; near the
        robot, how far inside :data:`twin.fab.poses.MIN_TCP_RADIUS_M`."""
        q = tool_down(yaw_tool)
        e = max(wrist_excess(base, suction, (xy[0], xy[1], z), q, _arm_cache=cache) for z in (t, t + cell.clearance))
        wx, wy = _rot2(xy, _yaw_of(base.quat_wxyz))
        return max(e, MIN_TCP_RADIUS_M - math.hypot(base.position[0] + wx, base.position[1] + wy))

    # fold placements (piece frame -> die): fold line direction phi (either way round), cup yaw c,
    # shift along the die axis; the first in reach of: the fold either way round (the cup turned
    # least on a re-grip), centred on the die, then shifted along it (the fold staying on the die)
    def placement(f, mirrored: bool, c_prev: float | None):
        (x0, y0), (x1, y1) = f.line
        if mirrored:
            y0, y1 = -y0, -y1
        phi0 = math.atan2(y1 - y0, x1 - x0)
        mid = ((x0 + x1) / 2, (y0 + y1) / 2)
        g = (gx, -gy) if mirrored else (gx, gy)
        room = max(0.0, 0.5 * (cell.die_length - math.hypot(x1 - x0, y1 - y0)))
        shifts = [0.0] + [sg * k * 0.025 for k in range(1, int(room / 0.025) + 1) for sg in (1, -1)]
        best = None
        for i, phi in enumerate((phi0, _wrap(phi0 + math.pi))):
            c = c_prev if c_prev is not None else _wrap(die_yaw + phi)
            turn = abs(_wrap(c - phi - die_yaw))
            gd = _rot2((g[0] - mid[0], g[1] - mid[1]), -phi)
            for sh in shifts:
                e = cup_excess(cell.folding, (gd[0] + sh, gd[1]), _wrap(c - phi))
                key = (e > 0, abs(sh), turn if c_prev is not None else 0.0, i, e)
                if best is None or key < best[0]:
                    best = (key, phi, c, sh)
                if e <= 0:
                    break
        key, phi, c, sh = best
        return phi, mid, _wrap(die_yaw + phi) if c_prev is None else c, sh, not key[0]

    def station_yaw(c: float, mirrored: bool, place=None) -> float:
        """Piece yaw on the station that puts a cup of yaw ``c`` (piece frame) radial."""
        qx, qy = place or (px, py)
        g = (gx - cx, -(gy - cy)) if mirrored else (gx - cx, gy - cy)
        yaw = 0.0
        for _ in range(3):  # fixed point: the grip point's radial direction depends on the yaw
            gxs, gys = _rot2(g, yaw)
            yaw = _wrap(_radial(trk, (qx + gxs, qy + gys)) - c)
        return yaw

    def grip_place(c: float, mirrored: bool):
        """``(place, yaw)`` of the piece on the station for gripping: the nominal place, else the
        nearest on the table (50 mm grid) where the cup reaches the grip point."""
        g = (gx - cx, -(gy - cy)) if mirrored else (gx - cx, gy - cy)
        ol = [((p[0] - cx), -(p[1] - cy)) if mirrored else (p[0] - cx, p[1] - cy) for p in piece.cut]
        places = [cell.piece_xy]
        if cell.table is not None:
            x0, y0, x1, y1 = cell.table
            places += sorted(((x0 + i * 0.05, y0 + j * 0.05) for i in range(int((x1 - x0) / 0.05) + 1)
                              for j in range(int((y1 - y0) / 0.05) + 1)), key=lambda q: math.dist(q, cell.piece_xy))
        for k, place in enumerate(places):
            yaw = station_yaw(c, mirrored, place)
            gs = _rot2(g, yaw)
            if k and cell.table is not None and not all(
                    cell.table[0] <= place[0] + u <= cell.table[2] and cell.table[1] <= place[1] + v <= cell.table[3]
                    for u, v in (_rot2(o, yaw) for o in ol)):
                continue
            if cup_excess(trk, (place[0] + gs[0], place[1] + gs[1]), _wrap(yaw + c)) <= 0:
                return place, yaw
        return cell.piece_xy, station_yaw(c, mirrored, cell.piece_xy)

    first = placement(robot_folds[0], robot_folds[0].direction == "mountain", None) if robot_folds else None
    c1 = first[2] if first else 0.0
    (px, py), piece_yaw = grip_place(c1, bool(first) and robot_folds[0].direction == "mountain")
    moved = [] if (px, py) == tuple(cell.piece_xy) else [f"gripping: laid at ({px:.2f}, {py:.2f}) m on the station "
                                                         "so the cup reaches the grip point"]

    def on_station(p, mirrored=False):
        q = (p[0] - cx, -(p[1] - cy)) if mirrored else (p[0] - cx, p[1] - cy)
        x, y = _rot2(q, piece_yaw)
        return (px + x, py + y)

    add("ptp", "MARKER", trk, axes=HOME_AXES, comment="home", nm="XHOME")

    # ---- marking, camera-corrected; where the piece lies for it: twin.fab.poses.marking_layout
    mark_notes: list[str] = []
    if piece.mark:
        marker = next(f for f in cell.tools if f.name == "MARKER")
        lay = (marking_layout(piece.mark, piece.cut, (cx, cy), (px, py), piece_yaw, trk, marker, t, cell.clearance,
                              cell.table) if cell.mark_layout
               else MarkingLayout((MarkSetup((px, py), piece_yaw, tuple(range(len(piece.mark)))),)))
        if lay.reason:
            mark_notes.append(f"marking: {lay.reason}")
        if lay.by_hand:
            mark_notes.append("marks by hand (beyond the arm): " + ", ".join(
                f"{i + 1} ({e * 1e3:.0f} mm too far)" if e > 0 else f"{i + 1} (would need one more set-up)"
                for i, e in lay.by_hand))
        first = True
        for si, su in enumerate(lay.setups):
            if not su.marks:
                continue
            if not first:
                add("ptp", "MARKER", trk, axes=HOME_AXES, nm=f"XHOME_TURN{si}",
                    comment=f"home: the operator turns the piece "
                            f"{math.degrees(_wrap(su.yaw - lay.setups[si - 1].yaw)):+.0f} deg, centre to "
                            f"({su.xy[0]:.2f}, {su.xy[1]:.2f}) m on the table (camera locates it again)")
                event("operator", IO["lamp_out"], True, wait_in=IO["operator_ok_in"])
                event("operator", IO["lamp_out"], False)
            k0 = len(moves)
            cs, sn = math.cos(su.yaw), math.sin(su.yaw)
            prev = None
            for j, k in enumerate(su.marks):
                m = piece.mark[k]
                x = su.xy[0] + cs * (m[0] - cx) - sn * (m[1] - cy)
                y = su.xy[1] + sn * (m[0] - cx) + cs * (m[1] - cy)
                yaw_m = _wrap(_radial(trk, (x, y)) + math.pi)  # marker: TCP z points back to the robot
                q = tool_down(yaw_m)
                if prev is not None and (math.dist(prev[:2], (x, y)) > MARK_HOP_M
                                         or abs(_wrap(yaw_m - prev[2])) > MARK_HOP_TURN):
                    # a long hop or a large turn of the tool: up, PTP across (a straight LIN between far
                    # marks can pass by the A1 axis, where A1 would have to spin), down
                    px0, py0, _ = prev
                    add("lin", "MARKER", trk, (px0, py0, t + cell.clearance + MARK_HOP_LIFT_M), tool_down(prev[2]),
                        comment=f"up from mark {su.marks[j - 1] + 1}")
                    add("ptp", "MARKER", trk, (x, y, t + cell.clearance + MARK_HOP_LIFT_M), q,
                        comment=f"across to mark {k + 1}")
                add("ptp" if j == 0 else "lin", "MARKER", trk, (x, y, t + cell.clearance), q,
                    comment=f"above mark {k + 1}")
                prev = (x, y, yaw_m)
                add("lin", "MARKER", trk, (x, y, t), q, vel=cell.contact_vel, comment=f"on mark {k + 1}")
                event("marker", IO["marker_out"], True, dwell=0.1)
                event("marker", IO["marker_out"], False)
                add("lin", "MARKER", trk, (x, y, t + cell.clearance), q, comment=f"off mark {k + 1}")
            segs.append(RSISegment(k0, len(moves) - 1, movecorr=True,
                                   reason=f"marker pose of piece {piece.piece_id} (marking"
                                          + (f", set-up {si + 1}" if len(lay.setups) > 1 else "") + ")"))
            first = False
        turned = bool(robot_folds) and robot_folds[0].direction == "mountain"
        add("ptp", "MARKER", trk, axes=HOME_AXES, nm="XHOME_CUT",
            comment="home: cut and drill by hand, put the piece back" + (" turned over" if turned else ""))
        event("operator", IO["lamp_out"], True, wait_in=IO["operator_ok_in"])
        event("operator", IO["lamp_out"], False)

    def grip_at_station(label, c, mirrored):
        x, y = on_station((gx, gy), mirrored)
        gyaw = _wrap(piece_yaw + c)
        q = tool_down(gyaw)
        k0 = len(moves)
        add("ptp", "SUCTION", trk, (x, y, t + cell.clearance), q, comment=f"above grip point ({label})")
        add("lin", "SUCTION", trk, (x, y, t), q, vel=cell.contact_vel, comment="cup on the sheet")
        event("vacuum", IO["vacuum_out"], True, wait_in=IO["vacuum_ok_in"], dwell=0.2)
        add("lin", "SUCTION", trk, (x, y, t + cell.clearance), q, acc=carry_acc, comment="lift")
        segs.append(RSISegment(k0, len(moves) - 1, movecorr=True,
                               reason=f"marker pose of piece {piece.piece_id} (gripping)"))
        return q

    def die_change(name: str) -> None:
        event(f"operator: mount die {name}", IO["lamp_out"], True, wait_in=IO["operator_ok_in"])
        event(f"operator: die {name} mounted", IO["lamp_out"], False)

    def _press(f, fold_base, shift, sgn, half):
        """The presses of fold ``f`` (FoldSpec.strokes): the blade's centre on the die axis at its
        distance from the fold's middle (+ ``shift``); the fold runs along the die's ``sgn`` x."""
        qp = tool_down(-math.pi / 2)  # punch: TCP y (the blade) along the die's x axis
        presses = [shift + sgn * (0.5 * (st.blade_s0_m + st.blade_s1_m) - half) for st in f.strokes] or [shift]
        for j, xs in enumerate(presses):
            tag = f" (press {j + 1} of {len(presses)})" if len(presses) > 1 else ""
            add("ptp" if j == 0 else "lin", "PUNCH", fold_base, (xs, 0.0, t + cell.clearance), qp,
                comment=f"punch over fold {piece.folds.index(f) + 1}{tag}")
            add("lin", "PUNCH", fold_base, (xs, 0.0, t), qp, vel=cell.contact_vel, comment="first contact")
            add("lin", "PUNCH", fold_base, (xs, 0.0, t - f.stroke_m), qp, vel=cell.stroke_vel,
                acc=0.1, comment=f"stroke {f.stroke_m * 1e3:.3f} mm on die {_die_name(f, cell)} -> "
                                 f"{math.degrees(f.compensated_angle_rad):.2f} deg "
                                 f"loaded, {math.degrees(f.target_angle_rad):.2f} deg after spring-back{tag}")
            events.append(IOEvent(len(moves) - 1, None, False, "dwell at the bottom of the stroke", None, True,
                                  cell.dwell_s))
            add("lin", "PUNCH", fold_base, (xs, 0.0, t + cell.clearance), qp, comment="retract")

    by_operator = ""  # why the operator lays the piece on the die, if the cup cannot
    if not robot_folds:  # the robot only marks: nothing for the cup to carry
        by_operator = ("every fold is manual (the plan says why): the robot marks, the operator folds"
                       if piece.folds else "no fold: the robot marks only")
    if robot_folds:
        ordered = robot_folds  # the plan's fold order
        mirrored = ordered[0].direction == "mountain"
        c = c1  # cup yaw in the (possibly mirrored) piece frame
        mounted = cell.default_die
        # can the cup lay the piece on the die for every fold (either way round, shifted along the
        # die)?  If not, the operator lays it there by hand for each fold and the robot presses
        unreached = []
        m_, c_ = mirrored, c
        for f in ordered:
            if (f.direction == "mountain") != m_:
                m_ = not m_
                c_ = placement(f, m_, None)[2]
            if not placement(f, m_, c_)[4]:
                unreached.append(piece.folds.index(f) + 1)
        if too_heavy:
            unreached = [piece.folds.index(f) + 1 for f in ordered]
            moved = [m for m in moved if not m.startswith("gripping:")]
            moved.append(f"handling by hand: the cup cannot carry the piece ({mass:.2f} kg, centre of mass "
                         f"{com_offset * 1e3:.0f} mm off the cup) even at {_MIN_CARRY_ACC:g} m/s^2: "
                         + "; ".join(slowest.reasons) + "; the operator lays the piece on the die for each fold, "
                         "the robot presses")
            by_operator = moved[-1].removeprefix("handling by hand: ")
        elif unreached:
            moved = [m for m in moved if not m.startswith("gripping:")]
            moved.append(f"handling by hand: the cup cannot lay the piece on the die for fold"
                         f"{'s' if len(unreached) > 1 else ''} {', '.join(map(str, unreached))} (its grip point "
                         f"lies beyond the arm with the fold on the die, either way round, shifted along the die "
                         f"too); the operator lays the piece on the die for each fold, the robot presses")
            by_operator = moved[-1].removeprefix("handling by hand: ")
        if _die_name(ordered[0], cell) != mounted:
            mounted = _die_name(ordered[0], cell)
            die_change(mounted)  # before the first grip, the robot at home
        if not unreached:
            grip_at_station("first grip", c, mirrored)
        for n, f in enumerate(ordered):
            if unreached:
                fold_base = _die_base(_die_name(f, cell), cell)
                if _die_name(f, cell) != mounted:
                    mounted = _die_name(f, cell)
                    die_change(mounted)
                k = piece.folds.index(f) + 1
                add("ptp", "PUNCH", fold_base, (0.0, 0.0, t + cell.clearance + 0.1), tool_down(-math.pi / 2),
                    comment=f"clear of the die: operator lays the piece with fold {k} on the die axis, centred, "
                            f"its first end toward the die's +x" + (", bottom face up" if f.direction == "mountain"
                                                                     else ""))
                event(f"operator: place fold {k}", IO["lamp_out"], True, wait_in=IO["operator_ok_in"])
                event(f"operator: fold {k} placed", IO["lamp_out"], False)
                _press(f, fold_base, 0.0, 1.0, math.dist(*f.line) / 2)
                continue
            fold_base = _die_base(_die_name(f, cell), cell)
            turn = (f.direction == "mountain") != mirrored
            change = _die_name(f, cell) != mounted
            if turn or change:
                # back on the station: the operator turns the piece over and/or changes the die,
                # then a fresh grip
                x, y = on_station((gx, gy), mirrored)
                q_set = tool_down(_wrap(piece_yaw + c))
                todo = " and ".join((["turns the piece over"] if turn else [])
                                    + ([f"mounts die {_die_name(f, cell)}"] if change else []))
                add("ptp", "SUCTION", trk, (x, y, t + cell.clearance), q_set, acc=carry_acc,
                    comment="back to the station")
                add("lin", "SUCTION", trk, (x, y, t), q_set, vel=cell.contact_vel, acc=carry_acc, comment="set down")
                event("vacuum", IO["vacuum_out"], False, dwell=0.2)
                add("lin", "SUCTION", trk, (x, y, t + cell.clearance), q_set,
                    comment=f"clear: operator {todo}")
                if change:
                    mounted = _die_name(f, cell)
                    die_change(mounted)
                if turn:
                    event("operator", IO["lamp_out"], True, wait_in=IO["operator_ok_in"])
                    event("operator", IO["lamp_out"], False)
                    mirrored = not mirrored
                    c = placement(f, mirrored, None)[2]
                    (px, py), piece_yaw = grip_place(c, mirrored)  # where the operator lays the turned piece
                grip_at_station("after turning over" if turn else f"after mounting die {mounted}", c, mirrored)
            phi, mid, _, shift, _ok = placement(f, mirrored, c)
            g = (gx, -gy) if mirrored else (gx, gy)
            gd = _rot2((g[0] - mid[0], g[1] - mid[1]), -phi)  # grip point on the die
            gd = (gd[0] + shift, gd[1])  # the piece shifted along the die axis for the arm's reach
            if shift:
                moved.append(f"fold {piece.folds.index(f) + 1}: laid {shift * 1e3:+.0f} mm along the die from its "
                             "middle so the cup reaches the grip point")
            yaw = _wrap(c - phi)
            q = tool_down(yaw)
            add("ptp", "SUCTION", fold_base, (gd[0], gd[1], t + cell.clearance), q, acc=carry_acc,
                comment=f"over the die, fold {piece.folds.index(f) + 1} on the die axis")
            add("lin", "SUCTION", fold_base, (gd[0], gd[1], t), q, vel=cell.contact_vel, acc=carry_acc,
                comment="lay the sheet on the shoulders")
            event("vacuum", IO["vacuum_out"], False, dwell=0.2)
            add("lin", "SUCTION", fold_base, (gd[0], gd[1], t + cell.clearance), q, comment="clear")
            (lx0, ly0), (lx1, ly1) = f.line
            if mirrored:
                ly0, ly1 = -ly0, -ly1
            sgn = 1.0 if math.cos(math.atan2(ly1 - ly0, lx1 - lx0) - phi) > 0 else -1.0
            _press(f, fold_base, shift, sgn, 0.5 * math.hypot(lx1 - lx0, ly1 - ly0))
            if n < len(ordered) - 1:
                # re-grip: the gripped face has risen by half the final bend angle about the die axis
                alpha = f.target_angle_rad / 2 * (1 if gd[1] >= 0 else -1)
                ry, rz = gd[1] * math.cos(alpha), abs(gd[1]) * math.sin(abs(alpha)) + t
                qg = tool_down(yaw, alpha)
                add("ptp", "SUCTION", fold_base, (gd[0], ry, rz + cell.clearance), qg, comment="above the grip point")
                add("lin", "SUCTION", fold_base, (gd[0], ry, rz), qg, vel=cell.contact_vel, comment="re-grip")
                event("vacuum", IO["vacuum_out"], True, wait_in=IO["vacuum_ok_in"], dwell=0.2)
                add("lin", "SUCTION", fold_base, (gd[0], ry, rz + cell.clearance), qg, acc=carry_acc, comment="lift")
    add("ptp", "PUNCH" if robot_folds else "MARKER", trk, axes=HOME_AXES, comment="home", nm="XHOME_END")

    manual = [i + 1 for i, f in enumerate(piece.folds) if not f.robot_ok]
    used = sorted({_die_name(f, cell) for f in robot_folds})
    comment = (f"piece {piece.piece_id}: {len(piece.mark)} marks, {len(robot_folds)} robot folds"
               + (f" on die{'s' if len(used) > 1 else ''} {', '.join(used)}" if used else "")
               + (f"; folds {', '.join(map(str, manual))} are manual (the plan says why)" if manual else ""))
    return MotionPlan(
        name=name or krl_name(piece.piece_id, "P"),
        piece_id=piece.piece_id,
        tools=cell.tools,
        bases=(cell.tracking, cell.folding) + tuple(_die_base(n, cell) for n in used if n != cell.default_die),
        moves=tuple(moves),
        io_events=tuple(events),
        rsi_segments=tuple(segs),
        home=HOME_AXES,
        comment=comment + "".join(f"\n{x}" for x in mark_notes + moved),
        notes=tuple(mark_notes + moved),
        handling="operator" if by_operator else "robot",
        handling_reason=by_operator,
    )
