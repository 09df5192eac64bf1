"""Rehearsal of a fabrication plan in the twin, piece by piece, with verdicts and reasons.

Per piece (a :class:`~twin.records.fab.PiecePlan`):

1. **locate** — the piece lies on the tracking-station table (ground truth: its centroid at
   the table centre, its long axis along world y); the located pose is the truth plus the vision stage's error
   (σ = 0.1 mm and 0.5 mrad, seeded) plus any injected ``pose-error``.
2. **mark** — every marking point is reached with the centre-punch TCP pointing down (IK,
   joint limits, collisions with table and die, clearance); the marks land where the
   located pose says, so a pose error shows as marks off the planned points (tolerance 1 mm).
   Where the nominal placement leaves a mark beyond the arm, the piece is laid elsewhere on the
   station or turned (15° steps, a 0.1 m grid, the outline on the table; as fab's marking
   layout does), the first placement the IK reaches every mark from winning, with a note; none:
   the nominal placement's ``unreachable`` verdict.
3. **cut** (manual) — the piece is replaced by its cut outline.
4. **grip** — the suction TCP goes to the plan's grip pose (on the located piece), the
   vacuum comes on, the robot lifts 0.2 m, moves above the die and lowers: the joint
   trajectory (synchronous min-jerk PTP at 50 % speed; 25 % or 12.5 % where the balance
   with the nominal vacuum fails — the wrist can turn the piece far) gives the cup path, along which the
   sheet (real mass, cut outline) is carried in :func:`twin.sim.grip.simulate_grip`
   — the cup's positions *and turns* along the path (seal breaks when its wrench exceeds
   the cup's capacity: tension, shear, peel, twist) — and checked by the closed-form
   balance with safety factor 2 (the path's angular acceleration on the piece's inertia
   about the cup included); the carried sheet meets the cell's tables and die on the way
   (a contact before the final lowering is a collision).  Of the grip/place yaws that
   reach, the one whose transport turns the wrist (A4–A6) least is used.  A piece fab's motion
   plan leaves to the operator (``PiecePlan.handling == "operator"``: beyond the arm with the
   fold on the die, or too heavy for the same force balance, :mod:`twin.fab.grip`) is not
   gripped; ``manual`` names the step and fab's reason, and the folds are rehearsed.
5. **place** on the die with the fold line along the die (reachability, collisions).
6. **fold** — the punch TCP along the fold line (reachability of first contact and the
   bottom of the stroke); the fold is pressed with the planned stroke (+ any injected
   ``wrong-stroke``) on the whole piece lying on the die (:func:`twin.sim.fold.fold_piece`:
   its panels and plastic hinges, earlier folds kept at their achieved angles, sectional
   tooling, formed faces clearing it; a note where the loaded angle is more than 0.5° off
   the stroke formula; a strip of the fold's length in the test-bend press only when the
   fold lines do not form a tree of hinges), released, and the angle after spring-back compared with the target (tolerance
   ±1°); the hardest press's force (the plan's strokes of the 120 mm blade) is compared with
   the robot's pushing capacity — :mod:`twin.sim.rehearse_fold`.  A fold fab planned manual is
   pressed and measured all the same; the piece's notes say it is manual and why.

Verdict ``fail`` with the reasons met (unreachable, joint limit, collision, grip slip/drop,
fold angle out of tolerance, force beyond robot capacity), else ``ok``.  Faults for testing
the rehearsal (``--inject``): ``pose-error=0.005`` (m), ``weak-vacuum=0.3`` (vacuum level),
``wrong-stroke=+0.002`` (m), ``missing-piece`` (the first rehearsed piece is not on the
table), ``unreachable`` (the first rehearsed piece lies at the table's far corner)
(:mod:`twin.sim.faults`).  Tool poses and IK checks: :mod:`twin.sim.poses`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twin.errors import ConfigError, SimulationError
from twin.sim.faults import Faults, parse_faults
from twin.sim.poses import _down_quat, _quat_mat, _quat_z, _reach, _rz, _seed, _yaw_candidates  # noqa: F401
from twin.sim.rehearse_fold import ANGLE_TOL_DEG, PUNCH_BLADE_M, SEAT_TOL_DEG, rehearse_folds  # noqa: F401
from twin.records.fab import FabPlan, PiecePlan
from twin.records.sim import GripReport, PieceRehearsal, Rehearsal

__all__ = ["Faults", "parse_faults", "rehearse_plan", "cli_rehearse", "load_plan", "MARK_TOL_M", "ANGLE_TOL_DEG",
           "SEAT_TOL_DEG", "PUNCH_BLADE_M"]

MARK_TOL_M = 0.001
#: Height of the transport's via points above the table and the die (m).
LIFT_M = 0.2
#: Located-pose error, σ per axis (m): the vision stage's floor, in-plane p95 ≤ 0.25 mm (a 2D
#: normal's p95 is 2.45 σ; it measures 0.017 mm on its synthetic frames, BENCHMARKS.md).
VISION_SIGMA_M = 0.0001
#: Located-yaw error, σ (rad): the vision stage's measured yaw p95 0.060° (1.96 σ).
VISION_YAW_SIGMA_RAD = 0.0005
SPEED_OVERRIDE = 0.5
#: Transport overrides tried in turn until the grip balance (nominal vacuum) holds.
TRANSPORT_OVERRIDES = (SPEED_OVERRIDE, SPEED_OVERRIDE / 2, SPEED_OVERRIDE / 4)
#: Axis accelerations (rad/s²) used for PTP moves: KUKA publishes none; 2 × v_max per second
#: gives ~0.3 s to full speed, the order of an AGILUS at 100 % override.
ACC_PER_VMAX = 2.0


_OBSTACLE_NAMES = {"table": "the tracking-station table", "obstacle1": "the folding table", "obstacle2": "the die"}


def _cell_obstacles(pos_t, yaw_t) -> list:
    """The cell's tables and die block as boxes in the frame of the piece lying on the
    station table (piece at ``pos_t``, yaw ``yaw_t``): what a carried sheet can hit."""
    from twin.sim.cell import CellLayout

    lay = CellLayout()
    Rt = _rz(yaw_t).T
    boxes = []
    # tracking-station table top (models/tracking_station: 1.2 x 0.8 x 0.03 m, frame at a corner)
    c = np.asarray(lay.station_pos, float) + _rz(lay.station_yaw) @ np.array([0.6, 0.4, -0.015])
    boxes.append((c, (0.6, 0.4, 0.015), lay.station_yaw))
    # folding table (0.7 x 0.35 m) and the die block on it (twin.sim.cell, twin.sim.die)
    dx, dy, dz = lay.die_pos
    top = dz - lay.die.height
    boxes.append((np.array([dx, dy, top - 0.015]), (0.35, 0.175, 0.015), lay.die_yaw))
    boxes.append((np.array([dx, dy, dz - lay.die.height / 2]),
                  (lay.die.length / 2, lay.die.v / 2 + lay.die.jaw_width, lay.die.height / 2), lay.die_yaw))
    out = []
    for c, h, yaw in boxes:
        out.append((Rt @ (np.asarray(c, float) - np.asarray(pos_t, float)), h, yaw - yaw_t))
    return out


@dataclass
class _Ctx:
    robot: object
    plan: FabPlan
    faults: Faults
    rng: np.random.Generator
    capacity: float
    media_dir: Path | None
    sim_s: float = 0.0
    wall_s: float = 0.0
    fold_sim_s: float = 0.0
    fold_wall_s: float = 0.0
    folds_whole: int = 0
    folds_strip: int = 0
    poses: list = field(default_factory=list)


def _station_to_world(xy) -> np.ndarray:
    from twin.sim.cell import CellLayout

    lay = CellLayout()
    return np.asarray(lay.station_pos, float) + _rz(lay.station_yaw) @ np.array([xy[0], xy[1], 0.0])


#: Robot-foot distances (m) within which a down-pointing marker reaches table height: the arm
#: cannot fold closer than ~0.42 m (fab's poses.py, measured with this twin's IK) nor stretch far
#: past 0.9 m; a cheap, generous filter before the IK decides.
_MARK_RADII = (0.38, 0.95)


def _other_placements(cut, marks, cen, yaw_0, lay) -> list:
    """Placements ``(station spot (x, y) m, yaw rad)`` to try when the nominal one leaves a mark
    beyond the arm: the piece turned in 15° steps at the table's centre, then moved over a 0.1 m
    grid, nearest first; only those with the outline on the station's table
    (:func:`twin.records.cell.cell_geometry`) and every mark
    within :data:`_MARK_RADII` of the robot's foot (at most 24)."""
    from twin.records.cell import cell_geometry

    tx0, ty0, tx1, ty1 = cell_geometry().station_table
    rel = np.asarray(cut, float) - cen
    relm = np.asarray(marks, float).reshape(-1, 2) - cen
    Rs = _rz(lay.station_yaw)
    out = []
    spots = sorted(((x / 10, y / 10) for x in range(2, 11) for y in range(2, 7)),
                   key=lambda p: math.dist(p, (0.6, 0.4)))
    for sp in spots:
        for k in range(24):
            yw = yaw_0 + math.radians(15 * k)
            if (sp, k) == ((0.6, 0.4), 0):
                continue
            pts = np.array([_station_to_world(sp) + _rz(yw) @ np.array([x, y, 0.0]) for x, y in rel])
            st = (Rs.T @ (pts - np.asarray(lay.station_pos, float)).T).T
            if st[:, 0].min() < tx0 - 1e-6 or st[:, 0].max() > tx1 + 1e-6 or st[:, 1].min() < ty0 - 1e-6 \
                    or st[:, 1].max() > ty1 + 1e-6:
                continue
            pm = np.array([_station_to_world(sp) + _rz(yw) @ np.array([x, y, 0.0]) for x, y in relm]).reshape(-1, 3)
            r = np.hypot(pm[:, 0], pm[:, 1])
            if len(r) and (r.min() < _MARK_RADII[0] or r.max() > _MARK_RADII[1]):
                continue
            out.append((sp, yw))
            if len(out) >= 24:
                return out
    return out


def rehearse_piece(ctx: _Ctx, pp: PiecePlan, first: bool) -> PieceRehearsal:
    from shapely.geometry import Polygon

    from twin.sim.cell import CellLayout
    from twin.sim.grip import SAFETY_FACTOR, holding_force, path_balance, simulate_grip
    from twin.sim.sheet import piece_spec
    from twin.sim.trajectory import joint_move
    from twin.stock.materials import get_material

    reasons: list[str] = []
    notes: list[str] = []
    ctx.poses = []
    f = ctx.faults
    if f.missing_piece and first:
        return PieceRehearsal(piece_id=pp.piece_id, verdict="fail",
                              reasons=(f"missing piece: {pp.piece_id} (marker {pp.marker_id}) not found at the "
                                       "tracking station",))
    try:
        mat = get_material(pp.metal)
    except Exception as exc:  # StockError: unknown metal
        return PieceRehearsal(piece_id=pp.piece_id, verdict="fail", reasons=(f"bad plan: {exc}",))
    t = float(pp.thickness)
    cut = np.asarray(pp.cut, float)
    poly = Polygon(cut)
    if not poly.is_valid or poly.area <= 0:
        return PieceRehearsal(piece_id=pp.piece_id, verdict="fail", reasons=("bad plan: cut outline is not a simple polygon",))
    cen = np.array(poly.centroid.coords[0])
    # 1. locate: truth on the table, located = truth + vision error + injected error.  The
    # piece lies with its long axis across the robot's front (world y), where reach is best;
    # where that leaves a mark beyond the arm it is laid elsewhere / turned (2.).
    lay = CellLayout()
    spot = (1.10, 0.72) if (f.unreachable and first) else (0.6, 0.4)
    ev = np.linalg.eigh(np.cov((cut - cen).T))[1][:, -1]
    yaw_0 = math.pi / 2 - math.atan2(ev[1], ev[0])
    err = ctx.rng.normal(0.0, VISION_SIGMA_M, 2)
    if f.pose_error:
        ang = ctx.rng.uniform(0, 2 * math.pi)
        err = err + f.pose_error * np.array([math.cos(ang), math.sin(ang)])
    dyaw = ctx.rng.normal(0.0, VISION_YAW_SIGMA_RAD)

    # 2. mark, at the first placement whose marks the marker reaches
    def try_marks(pos_t, yaw_t):
        pos_l, yaw_l = pos_t + np.array([err[0], err[1], 0.0]), yaw_t + dyaw
        rsn, worst = [], 0.0
        for i, m in enumerate(pp.mark):
            pw = pos_l + _rz(yaw_l) @ np.array([m[0], m[1], 0.0]) + [0, 0, t]
            q, tried = None, []
            for psi in _yaw_candidates(pw):
                rs: list[str] = []
                q = _reach(ctx, "ee/tcp_marker", pw, _down_quat(psi), f"mark point {i} at {np.round(pw, 3).tolist()} m",
                           rs)
                if q is not None and not rs:
                    break
                if q is not None:
                    ctx.poses.pop()
                tried.append(rs)
                q = None
            if q is None:
                rsn.extend(min(tried, key=len))
                break
            worst = max(worst, float(np.linalg.norm((_rz(yaw_t).T @ (pw - pos_t))[:2] - np.asarray(m))))
        return rsn, worst, pos_l, yaw_l

    n_poses = len(ctx.poses)
    placements = [(spot, yaw_0)] + ([] if (f.unreachable and first) else _other_placements(cut, pp.mark, cen, yaw_0, lay))
    first_try = None
    for k_pl, (sp, yw) in enumerate(placements):
        pos_t = _station_to_world(sp) - _rz(yw) @ np.array([cen[0], cen[1], 0.0])
        del ctx.poses[n_poses:]
        mark_reasons, mark_err, pos_l, yaw_l = try_marks(pos_t, yw)
        if first_try is None:
            first_try = (mark_reasons, mark_err, pos_l, yaw_l, pos_t, yw)
        if not mark_reasons:
            yaw_t = yw
            if k_pl:
                notes.append(f"laid at ({sp[0]:.2f}, {sp[1]:.2f}) m on the station, turned "
                             f"{math.degrees((yw - yaw_0 + math.pi) % (2 * math.pi) - math.pi):+.0f} deg from the "
                             f"twin's nominal pose, so the marker reaches every mark (nominal: {first_try[0][0].split(': target')[0]})")
            break
    else:  # no placement reaches every mark: the nominal one's verdict
        del ctx.poses[n_poses:]
        mark_reasons, mark_err, pos_l, yaw_l, pos_t, yaw_t = first_try
    reasons.extend(mark_reasons)

    def w_loc(xy):  # piece point -> world, as the robot believes (located pose)
        return pos_l + _rz(yaw_l) @ np.array([xy[0], xy[1], 0.0])

    def truth_from_world(p):  # world point -> piece frame (truth)
        return (_rz(yaw_t).T @ (np.asarray(p) - pos_t))[:2]

    if mark_err > MARK_TOL_M:
        reasons.append(f"pose error: marks land {mark_err * 1000:.1f} mm off the planned points "
                       f"(tolerance {MARK_TOL_M * 1000:.0f} mm)")
    # 3. cut (manual): the sheet is now the cut outline; 4. grip
    grip = pp.grip if pp.grip is not None else (float(cen[0]), float(cen[1]), 0.0)
    g_world = w_loc(grip[:2]) + [0, 0, t]
    g_true = truth_from_world(g_world)
    vac = 1.0 if f.weak_vacuum is None else f.weak_vacuum
    fold_list = list(pp.folds)
    grip_report = None
    die = np.asarray(lay.die_pos, float)
    first_fold = fold_list[0] if fold_list else None
    if first_fold is not None:
        (x0, y0), (x1, y1) = first_fold.line
        yaw_d0 = -math.atan2(y1 - y0, x1 - x0)
        mid = np.array([(x0 + x1) / 2, (y0 + y1) / 2])
    else:
        yaw_d0, mid = 0.0, cen
    # the cup is round, so its yaw on the piece is free: try yaws (radial first) and both ways
    # round for the fold line on the die; the piece turns with the cup, so the cup's yaw on
    # the die follows from the one at the grip
    attempt_reasons: list[list[str]] = []
    manual: list[str] = []
    # fab's motion plan leaves the piece to the operator (beyond the arm with the fold on the die,
    # or too heavy for the cup's force balance): no grip to rehearse, the robot presses
    by_operator = pp.handling == "operator"
    q_grip = q_place = q_up = q_die_up = None
    yaw_d, pos_d = yaw_d0, None
    found = []  # (wrist turn rad, poses appended, the pose set)
    n0 = len(ctx.poses)
    for psi_g in ([] if by_operator else _yaw_candidates(g_world)):
        for flip in (0.0, math.pi):
            rs: list[str] = []
            yd = yaw_d0 + flip
            pd = die + [0, 0, t / 2] - _rz(yd) @ np.array([mid[0], mid[1], 0.0])
            gd = pd + _rz(yd) @ np.array([grip[0], grip[1], t / 2])
            psi_d = psi_g + (yd - yaw_l)
            n_poses = len(ctx.poses)
            qg = _reach(ctx, "ee/tcp_suction", g_world, _down_quat(psi_g), "grip pose", rs)
            qu = qdu = qp = None
            if qg is not None:
                qu = _reach(ctx, "ee/tcp_suction", g_world + [0, 0, LIFT_M], _down_quat(psi_g), "lift", rs, qg)
                if qu is not None:  # above the die on the lift pose's wrist branch (no wrist flip)
                    seed = qu.copy()
                    seed[0] = _seed(ctx.robot, gd)[0]
                    rs2: list[str] = []
                    qdu = _reach(ctx, "ee/tcp_suction", gd + [0, 0, LIFT_M], _down_quat(psi_d), "above the die", rs2,
                                 seed)
                    if qdu is None or rs2:
                        qdu = _reach(ctx, "ee/tcp_suction", gd + [0, 0, LIFT_M], _down_quat(psi_d), "above the die",
                                     rs)
                if qdu is not None:
                    qp = _reach(ctx, "ee/tcp_suction", gd, _down_quat(psi_d), "placing on the die", rs, qdu)
            if not rs and qp is not None:
                turn = float(np.sum(np.abs((qdu - qu)[3:])))
                found.append((turn, ctx.poses[n_poses:], (qg, qu, qdu, qp, yd, pd)))
            else:
                attempt_reasons.append(rs)
            del ctx.poses[n_poses:]
    if found:  # the candidate whose transport turns the wrist (A4-A6) least
        turn, poses, best = min(found, key=lambda c: c[0])
        ctx.poses[n0:] = poses
        q_grip, q_up, q_die_up, q_place, yaw_d, pos_d = best
    if q_place is None:
        if by_operator:
            manual.append(f"grip and placing on the die: by the operator ({pp.handling_reason or 'the plan says so'})")
        else:
            reasons.extend(min(attempt_reasons, key=len) if attempt_reasons else ["unreachable: grip"])
        pos_d = die + [0, 0, t / 2] - _rz(yaw_d0) @ np.array([mid[0], mid[1], 0.0])
    mass = mat.density * poly.area * t
    if q_grip is not None and q_up is not None and q_die_up is not None and q_place is not None:
        r = ctx.robot
        r.set_tcp("ee/tcp_suction")
        amax = ACC_PER_VMAX * r.vmax
        from twin.sim.sheet import polygon_inertia

        ccw = cut if Polygon(cut).exterior.is_ccw else cut[::-1]
        _, com, inertia = polygon_inertia(np.asarray(ccw, float), t, mat.density)
        com_vec = np.array([com[0] - g_true[0], com[1] - g_true[1], -t / 2])
        # the transport's override: the planned 50 %, halved (to 12.5 %) while the balance with
        # the *nominal* vacuum fails — as a planner slows a move for a heavy or turning piece;
        # an injected weak vacuum is not planned for
        for override in TRANSPORT_OVERRIDES:
            lift_move = joint_move(q_grip, q_up, r.vmax, amax, 0.001, override) \
                + joint_move(q_up, q_die_up, r.vmax, amax, 0.001, override)
            traj = lift_move + joint_move(q_die_up, q_place, r.vmax, amax, 0.001, override)
            poses = [r.fk(q) for q in traj.q]
            tcp = np.array([p_ for p_, _ in poses])
            rel = (_rz(yaw_t).T @ (tcp - tcp[0]).T).T
            path = rel + np.array([g_true[0], g_true[1], t])
            # the cup's turn along the path, in the piece's frame on the table (about the TCP)
            Rw = np.array([_quat_mat(qq) for _, qq in poses])
            Rz = _rz(yaw_t)
            rot = np.einsum("ij,njk,kl,lm->nim", Rz.T, Rw, Rw[0].T, Rz)
            if path_balance(mass, path, 0.001, holding_force(1.0), safety=SAFETY_FACTOR, rot=rot, com_vec=com_vec,
                            inertia=inertia).held:
                break
        if override != TRANSPORT_OVERRIDES[0]:
            notes.append(f"transport at {override * 100:g} % override (at {TRANSPORT_OVERRIDES[0] * 100:g} % the "
                         "grip's force balance with the nominal vacuum fails: the wrist turns the piece)")
        sv = r.speed_violations(traj.q, 0.001)
        if sv:
            reasons.append(sv[0])
        for q in traj.q[::50]:  # collisions along the transport, every 50 ms
            hits = r.collisions(q)
            if hits:
                a, b, dd = hits[0]
                reasons.append(f"collision: transport to the die: {a} with {b} ({-dd * 1000:.1f} mm)")
                break
        ctx.poses.extend(traj.q[::200])
        outline = [tuple(p) for p in cut]
        res = simulate_grip(lambda: piece_spec(pp.piece_id, outline, mat, t, []), g_true, t, path, vac, rot=rot,
                            obstacles=_cell_obstacles(pos_t, yaw_t), watch_until_s=len(lift_move.q) * 0.001)
        ctx.sim_s += res.sim_seconds
        ctx.wall_s += res.wall_seconds
        bal = path_balance(mass, path, 0.001, holding_force(vac), safety=SAFETY_FACTOR, rot=rot, com_vec=com_vec,
                           inertia=inertia)
        u = max(bal.pull_off, bal.slip, bal.peel)
        grip_report = GripReport(held=res.held, max_slip_m=res.max_slip_m, vacuum_level=vac,
                                 holding_force_N=holding_force(vac), balance_utilisation=u, mass_kg=mass)
        if res.hit is not None:
            tilt = math.degrees(math.acos(max(-1.0, min(1.0, float(rot[min(int(res.hit[0] / 0.001), len(rot) - 1), 2, 2])))))
            reasons.append(f"collision: the carried sheet hits {_OBSTACLE_NAMES.get(res.hit[1], res.hit[1])} at "
                           f"t = {res.hit[0]:.2f} s of the transport (the tool is tilted {tilt:.0f} deg there)")
        if not res.held:
            cup_com = float(np.hypot(com_vec[0], com_vec[1]))
            why = ("; the balance: " + "; ".join(r.removeprefix("grip drop: ") for r in bal.reasons)) \
                if bal.reasons else ""
            reasons.append(f"grip drop: the sheet ({mass:.2f} kg) left the cup at t = {res.dropped_at_s:.2f} s "
                           f"(vacuum {holding_force(vac):.0f} N, the cup {cup_com * 1000:.0f} mm from the sheet's "
                           f"centre of mass{why})")
        elif res.max_slip_m > 0.002:
            reasons.append(f"grip slip: {res.max_slip_m * 1000:.1f} mm")
        if res.held and u > 1:
            reasons.append("grip: force balance with safety factor "
                           f"{SAFETY_FACTOR:g} fails ({'; '.join(bal.reasons)})")
    # 5./6. folds
    folds_out = rehearse_folds(ctx, pp, mat, t, cut, die, reasons, notes, manual)
    clear = min((ctx.robot.min_clearance(q) for q in ctx.poses), default=None)
    try:
        from twin.sim.media import rehearsal_media

        pics, video = rehearsal_media(ctx, pp, mat, t, (pos_t, yaw_t), (pos_d, yaw_d), q_grip, q_place, folds_out)
    except Exception as exc:  # no OpenGL context (headless without EGL): the rehearsal stands without pictures
        pics, video = (), None
        notes.append(f"pictures skipped: {type(exc).__name__}: {str(exc)[:120]}")
    return PieceRehearsal(piece_id=pp.piece_id, verdict="fail" if reasons else "ok", reasons=tuple(reasons),
                          grip=grip_report, folds=tuple(folds_out), min_clearance_m=clear, notes=tuple(notes),
                          pictures=pics, video=video, manual=tuple(manual))


def rehearse_plan(plan: FabPlan, pieces: list[str] | None = None, faults: Faults | None = None, seed: int = 0,
                  out: Path | None = None, media: bool = True, capacity_N: float | None = None,
                  progress=None, plan_label: str = "", inventory_ids: set[str] | None = None) -> Rehearsal:
    """Rehearse the plan's pieces (all, or ``pieces`` in the given order); see the module doc.

    ``inventory_ids``: the piece ids the inventory holds; a planned piece not among them is
    a ``fail`` verdict ("not in the inventory") and is not rehearsed.
    """
    from twin.sim.robot import Robot

    faults = faults or Faults()
    by_id = {p.piece_id: p for p in plan.pieces}
    if pieces:
        missing = [p for p in pieces if p not in by_id]
        if missing:
            raise ConfigError(f"piece(s) {', '.join(missing)} are not in the plan; the plan has "
                              f"{', '.join(list(by_id)[:12])}{' ...' if len(by_id) > 12 else ''}")
        todo = [by_id[p] for p in pieces]
    else:
        todo = list(plan.pieces)
    if capacity_N is None:
        capacity_N = plan.robot_push_capacity_N
    if capacity_N is None:
        from twin.fab.robot import kr6_r900_sixx

        capacity_N = kr6_r900_sixx().push_capacity_N
    ctx = _Ctx(robot=Robot.cell(), plan=plan, faults=faults, rng=np.random.default_rng(seed),
               capacity=float(capacity_N), media_dir=(Path(out) / "media") if (out and media) else None)
    results = []
    it = progress(todo) if progress else todo
    for i, pp in enumerate(it):
        if inventory_ids is not None and pp.piece_id not in inventory_ids:
            results.append(PieceRehearsal(piece_id=pp.piece_id, verdict="fail",
                                          reasons=(f"missing piece: {pp.piece_id} is not in the inventory",)))
            continue
        try:
            results.append(rehearse_piece(ctx, pp, first=(i == 0)))
        except SimulationError as exc:  # a piece the twin cannot model: a verdict, not a crash
            results.append(PieceRehearsal(piece_id=pp.piece_id, verdict="fail", reasons=(f"cannot simulate: {exc}",)))
    rtf = ctx.sim_s / ctx.wall_s if ctx.wall_s > 0 else 0.0
    return Rehearsal(pieces=tuple(results), real_time_factor=rtf, plan=plan_label, faults=faults.given, seed=seed,
                     extra={"sim_seconds": ctx.sim_s, "wall_seconds": ctx.wall_s,
                            "fold_real_time_factor": ctx.fold_sim_s / ctx.fold_wall_s if ctx.fold_wall_s else None,
                            # the rest of the simulated time is the carried sheet's (grip transport)
                            "grip_real_time_factor": ((ctx.sim_s - ctx.fold_sim_s) / (ctx.wall_s - ctx.fold_wall_s)
                                                      if ctx.wall_s - ctx.fold_wall_s > 0 else None),
                            "robot_push_capacity_N": ctx.capacity, "folds_whole_piece": ctx.folds_whole,
                            "folds_as_strip": ctx.folds_strip})


def load_plan(path: str | Path) -> tuple[FabPlan, str]:
    """A plan from ``FAB/plan.json`` or a directory holding it."""
    from twin.records import read_json

    p = Path(path)
    if p.is_dir():
        p = p / "plan.json"
    data = read_json(p)
    try:
        return FabPlan.from_dict(data), str(p)
    except Exception as exc:
        from twin.errors import RecordError

        if isinstance(exc, RecordError):
            raise RecordError(f"{p}: {exc}") from None
        raise


def cli_rehearse(args) -> int:
    import json

    from twin.progress import progress
    from twin.records import write_json_atomic

    plan, label = load_plan(args.plan)
    faults = parse_faults(args.inject)
    ids = [x.strip() for x in args.pieces.split(",") if x.strip()] if args.pieces else None
    out = Path(args.out)
    inv_ids = None
    if getattr(args, "db_given", False):  # check the plan's pieces against the inventory
        from twin.stock.inventory import Inventory

        with Inventory.open(args.db, create=False) as inv:
            inv_ids = set(inv.ids())
    t0 = time.perf_counter()
    reh = rehearse_plan(plan, ids, faults, args.seed, out, not args.no_media,
                        progress=lambda it: progress(it, desc="rehearsal", unit="piece"), plan_label=label,
                        inventory_ids=inv_ids)
    path = write_json_atomic(out / "rehearsal.json", reh.to_dict())
    n_ok = sum(p.verdict == "ok" for p in reh.pieces)
    print(json.dumps({"rehearsal": str(path), "pieces": len(reh.pieces), "ok": n_ok,
                      "fail": len(reh.pieces) - n_ok, "real_time_factor": round(reh.real_time_factor, 1),
                      "seconds": round(time.perf_counter() - t0, 1)}))
    return 0
