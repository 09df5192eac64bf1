"""Poses and the arm's reach: quaternions (w-first), tool-down orientations, the reach check,
and where a piece lies on the tracking station so that the marker reaches every point.

Reach (:func:`wrist_excess`, :func:`reach_violations`): a necessary condition only (the twin's
IK decides): the flange pose is the target times the inverse tool frame, the wrist centre (A5)
lies ``x_A6`` behind the flange along ``$FLANGE`` x, and it must be within ``x_A3 + |(x_A5, z_A4)|``
of the A2 axis (the arm stretched out); A2 sits ``x_A2`` out from the A1 axis toward the wrist,
``z_A1`` up.

Near the robot the arm cannot fold far enough: a tool pointing down at table height is out of
reach closer than 0.41-0.43 m from the A1 axis (measured with the twin's IK, marker and suction cup,
five directions); the marking layout keeps every mark :data:`MIN_TCP_RADIUS_M` out.

Marking layout (:func:`marking_layout`): the marks are centre-punched with the piece lying on the
tracking station, camera-corrected.  A large piece laid at the nominal place with the yaw the
gripper prefers can put marks beyond the arm.  The alternatives tried, in this order, the first
that reaches every mark winning:

1. the nominal place and yaw (no change);
2. the piece turned on the table (yaw every 15 deg) and moved on it (a 50 mm grid over the
   table, the whole piece on the table), nearest to the nominal place first;
3. several set-ups (at most :data:`MAX_SETUPS`): the marks split between placements of step 2,
   chosen greedily (the one adding the most marks first); the operator moves / turns the piece
   between them and the camera locates it again;
4. what still lies beyond the arm is marked by hand (the operator centre-punches it from the
   drawing), each such mark named with its excess reach.

A piece too large for the table at every yaw is marked where it lies (overhanging, the
operator supports it) — said in the layout's ``reason``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from twin.records.fab import Frame, MotionPlan

#: At most this many marking set-ups (the piece turned on the table between them).
MAX_SETUPS = 4
#: Closest a downward tool's TCP may come to the A1 axis at table height (m): the twin's IK
#: reaches from 0.41-0.43 m out (module docstring), plus a margin.
MIN_TCP_RADIUS_M = 0.45

__all__ = ["MIN_TCP_RADIUS_M", "MAX_SETUPS", "quat_axis", "quat_mul", "tool_down", "wrist_excess",
           "reach_violations", "MarkSetup", "MarkingLayout", "marking_layout"]


def quat_axis(axis: str, angle: float) -> tuple[float, float, float, float]:
    """Unit quaternion (w-first) of a rotation by ``angle`` (rad) about ``"x"``, ``"y"`` or ``"z"``."""
    c, s = math.cos(angle / 2), math.sin(angle / 2)
    return {"x": (c, s, 0.0, 0.0), "y": (c, 0.0, s, 0.0), "z": (c, 0.0, 0.0, s)}[axis]


def quat_mul(a, b) -> tuple[float, float, float, float]:
    """Hamilton product ``a * b`` (w-first)."""
    aw, ax, ay, az = a
    bw, bx, by, bz = b
    return (aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw)


def tool_down(yaw: float, tilt_x: float = 0.0) -> tuple[float, float, float, float]:
    """TCP orientation ``Rz(yaw) Ry(90 deg)``: the tool (TCP x) points down, TCP z is horizontal
    at ``yaw`` and TCP y at ``yaw + 90 deg`` (KUKA ``A yaw, B 90, C 0``); ``tilt_x`` then rotates
    the whole about the base x axis (rad)."""
    q = quat_mul(quat_axis("z", yaw), quat_axis("y", math.pi / 2))
    if tilt_x:
        q = quat_mul(quat_axis("x", tilt_x), q)
    return q


def _yaw_of(q) -> float:
    w, _, _, z = q
    return 2.0 * math.atan2(z, w)


def _wrap(a: float) -> float:
    return (a + math.pi) % (2 * math.pi) - math.pi


def _rot2(p, yaw):
    c, s = math.cos(yaw), math.sin(yaw)
    return (c * p[0] - s * p[1], s * p[0] + c * p[1])


def _radial(base: Frame, p) -> float:
    """Yaw (in ``base``) of the horizontal direction from the robot's A1 axis to point ``p`` of ``base``."""
    by = _yaw_of(base.quat_wxyz)
    wx, wy = _rot2(p, by)
    return _wrap(math.atan2(base.position[1] + wy, base.position[0] + wx) - by)


def _qrot(q, v):
    w, x, y, z = q
    # v' = q v q*
    ix = w * v[0] + y * v[2] - z * v[1]
    iy = w * v[1] + z * v[0] - x * v[2]
    iz = w * v[2] + x * v[1] - y * v[0]
    iw = -x * v[0] - y * v[1] - z * v[2]
    return (ix * w + iw * -x + iy * -z - iz * -y,
            iy * w + iw * -y + iz * -x - ix * -z,
            iz * w + iw * -z + ix * -y - iy * -x)


def _qconj(q):
    return (q[0], -q[1], -q[2], -q[3])


def _arm(robot):
    if robot is None:
        from twin.fab.robot import kr6_r900_sixx

        robot = kr6_r900_sixx()
    o = {name: (dx, dy, dz) for name, dx, dy, dz in robot.joint_origins}
    return o, o["A3"][0] + math.hypot(o["A5"][0], o["A4"][2]), o["A6"][0]


def wrist_excess(base: Frame, tool: Frame, position, quat_wxyz, robot=None, _arm_cache=None) -> float:
    """How far (m) the wrist centre of a TCP pose (``position``, ``quat_wxyz`` in ``base``, tool
    ``tool``) lies beyond the stretched arm; <= 0 within reach (module docstring)."""
    o, arm, x_a6 = _arm_cache or _arm(robot)
    q_w = quat_mul(base.quat_wxyz, quat_wxyz)  # TCP orientation in the world
    p_w = tuple(bp + r for bp, r in zip(base.position, _qrot(base.quat_wxyz, position)))
    q_f = quat_mul(q_w, _qconj(tool.quat_wxyz))  # flange orientation
    off = _qrot(q_f, tool.position)
    flange = tuple(p - d for p, d in zip(p_w, off))
    fx = _qrot(q_f, (1.0, 0.0, 0.0))
    wrist = tuple(f - x_a6 * e for f, e in zip(flange, fx))
    a1 = math.atan2(wrist[1], wrist[0])
    a2 = (o["A2"][0] * math.cos(a1), o["A2"][0] * math.sin(a1), o["A1"][2])
    return math.dist(wrist, a2) - arm


def reach_violations(plan: MotionPlan, robot=None) -> list[tuple[int, float]]:
    """Cartesian moves whose wrist centre lies beyond the arm's reach: ``[(move index, excess m)]``.

    ``robot``: a :class:`twin.records.RobotSpec` (default KR 6 R900 sixx); module docstring."""
    cache = _arm(robot)
    tools = {f.index: f for f in plan.tools}
    bases = {f.index: f for f in plan.bases}
    out = []
    for i, m in enumerate(plan.moves):
        if m.position is None:
            continue
        d = wrist_excess(bases[m.base], tools[m.tool], m.position, m.quat_wxyz, _arm_cache=cache)
        if d > 0:
            out.append((i, d))
    return out


@dataclass(frozen=True)
class MarkSetup:
    """One placement of the piece on the station for marking: its centre at ``xy`` (station
    frame, m) turned by ``yaw`` (rad), and the marks (indices into the plan's ``mark``) made there."""

    xy: tuple[float, float]
    yaw: float
    marks: tuple[int, ...]


@dataclass(frozen=True)
class MarkingLayout:
    """Where the marks are made: the set-ups in order, the marks left to the operator
    (``[(index, excess m)]``: the least excess over every placement tried; <= 0 where some
    placement reaches it but the set-ups ran out), and a sentence saying what was changed and
    why (``""``: the nominal pose reaches every mark)."""

    setups: tuple[MarkSetup, ...]
    by_hand: tuple[tuple[int, float], ...] = ()
    reason: str = ""
    tried: int = 0
    notes: tuple[str, ...] = field(default=())


def _marker_ok(points, xy, yaw, trk: Frame, tool: Frame, t: float, clearance: float, cache):
    """Per point (relative to the piece's centre, piece frame) the worst excess (m) of its two
    marker poses (on the sheet and the approach above), the piece's centre at ``xy`` turned by
    ``yaw`` on the station; the marker pointing down with its TCP z toward the robot, as the
    motion plan moves it; a point closer than :data:`MIN_TCP_RADIUS_M` to A1 counts by how much.
    ``yaw`` a number: a list (one per point); a sequence of yaws: an array (yaws, points).
    Vectorised :func:`wrist_excess`: for a tool pointing down at world yaw psi the wrist centre
    is the TCP plus ``Rz(psi) v`` with one vector ``v`` per tool."""
    import numpy as np

    o, arm, x_a6 = cache
    v = _down_offset(tool, x_a6)
    pts = np.asarray(points, float).reshape(-1, 2)
    scalar = np.ndim(yaw) == 0
    yw = np.atleast_1d(np.asarray(yaw, float))[:, None]
    c, s = np.cos(yw), np.sin(yw)
    xs = xy[0] + c * pts[None, :, 0] - s * pts[None, :, 1]
    ys = xy[1] + s * pts[None, :, 0] + c * pts[None, :, 1]
    by = _yaw_of(trk.quat_wxyz)
    cb, sb = math.cos(by), math.sin(by)
    wx = trk.position[0] + cb * xs - sb * ys
    wy = trk.position[1] + sb * xs + cb * ys
    psi = np.arctan2(wy, wx) + math.pi  # the marker's TCP z points back to the robot
    cp, sp = np.cos(psi), np.sin(psi)
    worst = MIN_TCP_RADIUS_M - np.hypot(wx, wy)  # too close to the robot
    for z in (t, t + clearance):
        wz = trk.position[2] + z
        rx = wx + cp * v[0] - sp * v[1]
        ry = wy + sp * v[0] + cp * v[1]
        rz = wz + v[2]
        a1 = np.arctan2(ry, rx)
        d = np.sqrt((rx - o["A2"][0] * np.cos(a1)) ** 2 + (ry - o["A2"][0] * np.sin(a1)) ** 2 + (rz - o["A1"][2]) ** 2)
        worst = np.maximum(worst, d - arm)
    return worst[0].tolist() if scalar else worst


def _down_offset(tool: Frame, x_a6: float) -> tuple[float, float, float]:
    """Wrist centre minus TCP (world, m) for ``tool`` pointing down at yaw 0 (:func:`tool_down`)."""
    q_f = quat_mul(tool_down(0.0), _qconj(tool.quat_wxyz))
    off = _qrot(q_f, tool.position)
    fx = _qrot(q_f, (1.0, 0.0, 0.0))
    return tuple(-d - x_a6 * e for d, e in zip(off, fx))


def marking_layout(marks, outline, centre, nominal_xy, nominal_yaw, trk: Frame, tool: Frame, t: float,
                   clearance: float, table: tuple[float, float, float, float] | None, robot=None,
                   yaw_step_deg: float = 15.0, grid_m: float = 0.05) -> MarkingLayout:
    """The marking set-ups of one piece (module docstring).

    Args:
        marks: marking points, piece frame (m), shape (j, 2); outline: the cut outline (m), (n, 2).
        centre: the piece-frame point laid at the place (the outline's centroid).
        nominal_xy, nominal_yaw: the place and yaw the motion plan prefers (station frame, m, rad).
        trk: the station base; tool: the marker TCP; t: sheet thickness; clearance: approach height (m).
        table: the station table ``(x0, y0, x1, y1)`` in the station frame (m); ``None``: no limit.
    """
    cache = _arm(robot)
    rel = [(m[0] - centre[0], m[1] - centre[1]) for m in marks]
    ol = [(p[0] - centre[0], p[1] - centre[1]) for p in outline]
    n = len(rel)
    all_idx = tuple(range(n))
    ex0 = _marker_ok(rel, nominal_xy, nominal_yaw, trk, tool, t, clearance, cache)
    if all(e <= 0 for e in ex0):
        return MarkingLayout((MarkSetup(tuple(nominal_xy), nominal_yaw, all_idx),), tried=1)

    import numpy as np

    k_yaw = int(round(360 / yaw_step_deg))
    yaws = [_wrap(nominal_yaw + math.radians(k * yaw_step_deg)) for k in range(k_yaw)]
    olp = np.asarray(ol, float).reshape(-1, 2)
    boxes = []  # per yaw: the turned outline's extent about the centre (min x, min y, max x, max y)
    for yaw in yaws:
        c, s_ = math.cos(yaw), math.sin(yaw)
        xs, ys = c * olp[:, 0] - s_ * olp[:, 1], s_ * olp[:, 0] + c * olp[:, 1]
        boxes.append((xs.min(), ys.min(), xs.max(), ys.max()))
    limit = table

    def fits(xy, k):
        if limit is None:
            return True
        b = boxes[k]
        return (limit[0] - 1e-9 <= xy[0] + b[0] and xy[0] + b[2] <= limit[2] + 1e-9
                and limit[1] - 1e-9 <= xy[1] + b[1] and xy[1] + b[3] <= limit[3] + 1e-9)

    places = [tuple(nominal_xy)]
    if table is not None:
        nx = int((table[2] - table[0]) / grid_m)
        ny = int((table[3] - table[1]) / grid_m)
        places += [(table[0] + i * grid_m, table[1] + j * grid_m) for i in range(nx + 1) for j in range(ny + 1)]
    places.sort(key=lambda p: math.dist(p, nominal_xy))
    on_table = any(fits(xy, k) for xy in places for k in range(k_yaw))
    if not on_table:  # too large for the table at every yaw: placed overhanging (supported by hand)
        limit = None
    over = "" if on_table else " (overhanging the table, supported by hand)"
    ex_of: dict[tuple[int, int], np.ndarray] = {}
    for pi, xy in enumerate(places):
        ks = [k for k in range(k_yaw) if fits(xy, k)]
        if not ks:
            continue
        exs = _marker_ok(rel, xy, [yaws[k] for k in ks], trk, tool, t, clearance, cache)
        for k, ex in zip(ks, exs):
            yaw = yaws[k]
            if np.all(ex <= 0):
                return MarkingLayout((MarkSetup(xy, yaw, all_idx),), tried=len(ex_of) + 2,
                                     reason=f"laid at ({xy[0]:.2f}, {xy[1]:.2f}) m on the station{over}, turned "
                                            f"{math.degrees(_wrap(yaw - nominal_yaw)):+.0f} deg from the nominal pose, "
                                            f"so the marker reaches every mark")
            ex_of[(pi, k)] = ex
    if not ex_of:  # nothing fits at all (cannot happen: on_table False lifts the limit)
        ex_of[(0, 0)] = np.asarray(ex0)
    # several set-ups: the operator moves / turns the piece on the table between them (the camera
    # locates it again); greedily the placement that adds the most marks (the nearest to the
    # nominal one of equals), up to MAX_SETUPS
    oks = {key: ex <= 0 for key, ex in ex_of.items()}
    covered = np.zeros(n, bool)
    chosen = []
    for _ in range(MAX_SETUPS):
        key, gain = max(((key, int(np.sum(ok & ~covered))) for key, ok in oks.items()), key=lambda kg: kg[1])
        if gain == 0:
            break
        chosen.append((key, tuple(int(i) for i in np.nonzero(oks[key] & ~covered)[0])))
        covered |= oks[key]
    worst = np.min(np.stack(list(ex_of.values())), axis=0)
    left = tuple((int(i), float(worst[i])) for i in range(n) if not covered[i])
    where = "" if on_table else "; the piece is larger than the table at every yaw: it overhangs, supported by hand"
    tried = len(ex_of) + 1
    setups = tuple(MarkSetup(places[pi], yaws[k], marks) for (pi, k), marks in chosen)
    if len(setups) > 1:
        reason = ("no single placement on the station reaches every mark: marked in "
                  f"{len(setups)} set-ups, the operator moving / turning the piece on the table between them ("
                  + "; ".join(f"({su.xy[0]:.2f}, {su.xy[1]:.2f}) m, "
                              f"{math.degrees(_wrap(su.yaw - nominal_yaw)):+.0f} deg" for su in setups) + ")")
    elif setups:
        su = setups[0]
        reason = (f"laid at ({su.xy[0]:.2f}, {su.xy[1]:.2f}) m on the station, turned "
                  f"{math.degrees(_wrap(su.yaw - nominal_yaw)):+.0f} deg from the nominal pose")
    else:
        reason = "no placement on the station reaches any mark"
    if left:
        reason += (f"; {len(left)} mark(s) beyond the arm's reach in the set-ups ({tried} placements tried, "
                   f"up to {MAX_SETUPS} set-ups): punched by hand")
    return MarkingLayout(setups or (MarkSetup(tuple(nominal_xy), nominal_yaw, ()),), left, reason + where,
                         tried=tried)
