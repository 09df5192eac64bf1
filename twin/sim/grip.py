"""Vacuum grip: holding force, the force-balance check (rotation included), and the simulated grip.

Holding force (models/end_effector/README.md): F_h = ΔP · A · η · v, with ΔP = 60 kPa
(ejector vacuum), A = π (0.040 m / 2)², η = 0.8 (seal efficiency) and v ∈ [0, 1] the vacuum
level (1 = nominal; a leaking seal or a weak pump is v < 1): 60.3 N at v = 1.

Force balance (pull-off, slip, peel; Schmalz load cases I and II): :func:`twin.fab.grip.force_balance`,
the same check the motion plan applies.

The simulation (:func:`simulate_grip`) carries the sheet (real panel masses, free joint)
with a cup driven kinematically along the TCP path — positions and, with ``rot``, the
TCP's turns (the robot's tracking is taken as exact; it is better than 0.5° in
twin.sim.robot) — and frictional contact.  The seal is a breakable weld (default; the
wrench check of :func:`simulate_grip`, twist included) or, for comparison, MuJoCo's
``adhesion`` actuator on a ring of lip contacts (margin 1 mm, gap 0.9 mm).  Adhesion was
re-checked and gets hold/drop right against the balance, but leaves the sheet hanging at
the margin's edge where it creeps up to 6 mm along the lip; the measurements are in
models/end_effector/README.md.  :func:`path_balance` adds the path's angular acceleration
on the piece's inertia about the cup.  With S = 1 the simulated outcome and the balance
must agree away from the threshold (tests/sim/test_sim_grip.py).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from twin.constants import GRAVITY
from twin.errors import SimulationError
from twin.fab.grip import CUP_FRICTION, GripBalance, force_balance
from twin.records.cell import GRIP_SAFETY_FACTOR, SEAL_EFFICIENCY, VACUUM_DP, cell_geometry

__all__ = ["VACUUM_DP", "CUP_DIAMETER", "SEAL_EFFICIENCY", "CUP_FRICTION", "SAFETY_FACTOR",
           "holding_force", "GripBalance", "force_balance", "path_balance", "GripResult", "simulate_grip",
           "cup_path"]

#: Vacuum, cup and seal: one place for the twin and the robot programs (twin.records.cell;
#: the cup's diameter is the end effector model's ``cup`` geom).
CUP_DIAMETER = cell_geometry().cup_diameter_m
#: Compliant lip of the cup (m): contact and vacuum act within it (geom margin, gap 0).
CUP_LIP = 0.001
#: The rubber lip is compliant: MuJoCo's default-soft contact (time constant 20 ms).  A stiff
#: cup contact would hold the sheet exactly at the margin's edge, where adhesion loses contact.
CUP_SOLREF = (0.02, 1.0)
#: Safety factor for horizontal handling (Schmalz; twin.records.cell).
SAFETY_FACTOR = GRIP_SAFETY_FACTOR
#: Adhesion seal (numerical parameters, models/end_effector/README.md): the lip is a centre
#: and a ring of contact spheres of radius LIP_BALL with margin CUP_LIP; within the outer
#: ADHESION_GAP_FRACTION of the margin a contact carries adhesion but no repulsion, so the
#: sheet hangs at ~0.1 mm instead of being pushed off the margin; stiff lip contacts.
LIP_POINTS = 8
LIP_BALL = 0.002
ADHESION_GAP_FRACTION = 0.9
LIP_SOLREF = (0.002, 1.0)
LIP_SOLIMP = (0.95, 0.99, 0.001, 0.5, 2.0)


def holding_force(vacuum_level: float = 1.0) -> float:
    """F_h = ΔP · A · η · v (N)."""
    if not (0.0 <= vacuum_level <= 1.5):
        raise SimulationError(f"vacuum level {vacuum_level!r} out of range; valid 0 .. 1.5 (1 = nominal)")
    return cell_geometry().holding_force(vacuum_level)


@dataclass
class GripResult:
    """Simulated grip: held to the end, largest slip of the grip point (m), when it dropped (s).

    ``samples``: qpos snapshots (for pictures) when recording was asked."""

    held: bool
    max_slip_m: float
    dropped_at_s: float | None
    sim_seconds: float
    wall_seconds: float
    peak_acc: tuple[float, float] = (0.0, 0.0)
    samples: list = field(default_factory=list)
    seal_broke_at_s: float | None = None
    mujoco_warnings: int = 0
    z_track: object = None
    model: object = None
    max_gap_m: float = 0.0
    #: (t s, obstacle geom name): the carried sheet's first contact with an obstacle, or None
    hit: tuple | None = None


def cup_path(waypoints, peak_acc: float, dt: float = 0.001, dwell: float = 0.2):
    """Cup positions (n, 3) m along straight min-jerk segments through ``waypoints`` (k, 3)
    with peak acceleration ``peak_acc`` (m/s²) on every segment, plus ``dwell`` s at each end."""
    from twin.sim.trajectory import min_jerk

    pts = [np.asarray(p, float) for p in waypoints]
    out = [np.repeat(pts[0][None, :], int(dwell / dt), axis=0)]
    for a, b in zip(pts[:-1], pts[1:]):
        L = float(np.linalg.norm(b - a))
        if L < 1e-9:
            continue
        T = math.sqrt(5.773502691896258 * L / peak_acc)
        n = max(2, int(math.ceil(T / dt)))
        s, _ = min_jerk(np.arange(1, n + 1) / n)
        out.append(a + np.outer(s, b - a))
    out.append(np.repeat(pts[-1][None, :], int(dwell / dt), axis=0))
    return np.vstack(out)


def simulate_grip(piece_spec_fn, grip_xy, thickness: float, path: np.ndarray, vacuum_level: float = 1.0,
                  table_z: float = 0.0, dt: float = 0.001, slip_drop: float = 0.01, record_every: int = 0,
                  mu: float = CUP_FRICTION, release_at_s: float | None = None,
                  check_every: int = 4, rot: np.ndarray | None = None, seal: str = "weld",
                  obstacles=None, watch_until_s: float | None = None) -> GripResult:
    """Carry a sheet along ``path`` (n, 3) m (cup face positions, one per step of ``dt``).

    ``piece_spec_fn()`` returns ``(MjSpec, PieceModel)`` of the sheet (twin.sim.sheet.piece_spec),
    lying flat with its frame at the world origin on a table at ``table_z``; ``grip_xy`` (2,)
    is the grip point in the piece frame.  Vacuum seal model (module docstring): once the
    vacuum is on and the cup sits on the sheet, a weld between cup and sheet carries the
    load; every step its wrench at the cup face is checked against the cup's capacity —
    tension T ≤ F_h, shear ≤ μ (F_h − T), peel moment ≤ (F_h − T) r_cup — and the seal
    breaks (the weld is switched off, the sheet moves freely: slides, tips, falls) when
    one is exceeded.  The sheet counts as dropped once the grip point is ``slip_drop``
    from the cup centre.  ``release_at_s``: switch the vacuum off then (a planned release;
    the sheet is then free and is not counted as dropped).  The seal and the slip are
    checked every ``check_every`` steps (4 ms: the seal's break is resolved to 4 ms, well
    below the 0.2–1 s of a handling move).  ``record_every`` > 0 keeps
    ``(t, qpos)`` samples; ``GripResult.z_track`` holds the sheet's root height per step.

    ``seal``: ``"weld"`` (default) — the breakable weld described above; ``"adhesion"`` —
    MuJoCo's ``adhesion`` actuator on the cup's lip (a centre and a ring of contact
    spheres, margin :data:`CUP_LIP`, gap 0.9 of it), the sheet held or lost by contact
    physics alone: it holds light sheets where the balance says but hangs at the margin's
    edge, where a heavy sheet slides off (module docstring; not used by the rehearsal).  ``rot``
    (n, 3, 3): the cup's orientation along the path relative to its start (world frame;
    None: no rotation) — the cup turns on a ball joint with prescribed angle and angular
    velocity, so the path's angular acceleration acts on the sheet's inertia.
    ``obstacles``: boxes ``(centre (3,), half sizes (3,), yaw rad)`` in the sheet's frame
    that the carried sheet can hit (the cell's tables and die); None: a 4 x 4 m table
    top at ``table_z``; ``GripResult.hit`` names the first obstacle the sheet touches once
    lifted 5 mm clear of the table, before ``watch_until_s`` (default: the whole path; the
    rehearsal stops watching when the final lowering onto the die begins).
    """
    if seal not in ("adhesion", "weld"):
        raise SimulationError(f"seal {seal!r}; valid: adhesion, weld")
    import time

    import mujoco

    spec, pm = piece_spec_fn()
    spec.option.timestep = dt
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    root = spec.body(pm.root_body)
    root.pos = [0, 0, table_z + thickness / 2]
    if obstacles is None:
        spec.worldbody.add_geom(name="table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[2, 2, 0.02],
                                pos=[0, 0, table_z - 0.02], rgba=[0.8, 0.78, 0.72, 1])
    else:
        for j, (c, h, yaw) in enumerate(obstacles):
            spec.worldbody.add_geom(name="table" if j == 0 else f"obstacle{j}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                    size=list(map(float, h)), pos=list(map(float, c)),
                                    quat=[math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)], rgba=[0.8, 0.78, 0.72, 1])
    gx, gy = float(grip_xy[0]), float(grip_xy[1])
    half_h = 0.005
    z_cup = table_z + thickness + half_h
    # the cup is moved kinematically (qpos and qvel prescribed every step) on three slides, so the
    # seal weld sees the true relative velocity (a mocap body has none, and the weld's damping
    # would then make the sheet lag by ~2 tc v)
    cup = spec.worldbody.add_body(name="cup", pos=[gx, gy, z_cup])
    for k, ax in enumerate(("x", "y", "z")):
        cup.add_joint(name=f"cup_{ax}", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[float(k == 0), float(k == 1), float(k == 2)])
    cup.add_geom(name="cup_carrier", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.005, 0, 0], mass=0.1,
                 contype=0, conaffinity=0, group=3)
    # the rotation acts about the cup face centre (the TCP): a child body at the face
    cupr = cup.add_body(name="cup_face", pos=[0, 0, -half_h])
    # prescribed every step; the armature (numerical) keeps the sheet's reaction from turning
    # the light cup within a step (the robot's wrist is in effect infinitely stiff here)
    cupr.add_joint(name="cup_rot", type=mujoco.mjtJoint.mjJNT_BALL, armature=100.0)
    if seal == "weld":
        g = cupr.add_geom(name="cup", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CUP_DIAMETER / 2, half_h, 0],
                          pos=[0, 0, half_h], friction=[mu, 0.005, 0.0001], rgba=[0.1, 0.1, 0.1, 1])
        g.priority = 2
        g.solref = list(CUP_SOLREF)
        g.mass = 1.0
        # the weld is the whole seal: a cup-sheet contact beside it would form an internal
        # force pair with the weld (measured: 26 N of spurious tension on a 0.47 kg sheet
        # once the cup tilts past 60 deg) and break the seal for nothing
        g.contype = 0
        g.conaffinity = 0
    else:
        g = cupr.add_geom(name="cup", type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[CUP_DIAMETER / 2, half_h, 0],
                          pos=[0, 0, half_h + LIP_BALL], rgba=[0.1, 0.1, 0.1, 1], contype=0, conaffinity=0)
        g.mass = 1.0
        for j, (x, y) in enumerate(_lip_points()):  # the lip: centre + ring, each a contact of the cup
            lg = cupr.add_geom(name=f"lip{j}", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[LIP_BALL, 0, 0],
                               pos=[x, y, LIP_BALL], friction=[mu, 0.005, 0.0001], rgba=[0.1, 0.1, 0.1, 1])
            lg.priority = 2
            lg.margin = CUP_LIP
            lg.gap = ADHESION_GAP_FRACTION * CUP_LIP
            lg.solref = list(LIP_SOLREF)
            lg.solimp = list(LIP_SOLIMP)
            lg.mass = 0.01
        act = spec.add_actuator(name="vacuum", target="cup_face", trntype=mujoco.mjtTrn.mjTRN_BODY)
        act.set_to_adhesion(gain=max(holding_force(vacuum_level), 1e-9))
        act.ctrlrange = [0, 1]
    eq = spec.add_equality(name="seal", type=mujoco.mjtEq.mjEQ_WELD, name1="cup_face", name2=pm.root_body,
                           objtype=mujoco.mjtObj.mjOBJ_BODY)
    eq.active = False
    eq.solref = [0.002, 1.0]
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"grip model does not compile: {exc}") from None
    data = mujoco.MjData(model)
    cq = np.array([model.jnt_qposadr[model.joint(f"cup_{a}").id] for a in "xyz"])
    cv = np.array([model.jnt_dofadr[model.joint(f"cup_{a}").id] for a in "xyz"])
    root_id = model.body(pm.root_body).id
    eq_id = model.equality("seal").id
    cup_id = model.body("cup_face").id
    rq = model.jnt_qposadr[model.joint("cup_rot").id]
    rv = model.jnt_dofadr[model.joint("cup_rot").id]
    if rot is not None:
        rot = np.asarray(rot, float)
        if rot.shape != (len(path), 3, 3):
            raise SimulationError(f"rot has shape {rot.shape}; expected ({len(path)}, 3, 3) like the path")
        quats = np.zeros((len(rot), 4))
        for i, R in enumerate(rot):
            mujoco.mju_mat2Quat(quats[i], np.ascontiguousarray(R).ravel())
            if i and quats[i] @ quats[i - 1] < 0:  # keep the sign continuous (q and -q are one turn)
                quats[i] *= -1
        # angular velocity in the cup's own frame (a ball joint's qvel): log(R_i^T R_i+1) / dt
        omega = np.zeros((len(rot), 3))
        for i in range(len(rot) - 1):
            qd = np.zeros(4)
            qi = np.zeros(4)
            mujoco.mju_negQuat(qi, quats[i])
            mujoco.mju_mulQuat(qd, qi, quats[i + 1])
            mujoco.mju_quat2Vel(omega[i], qd, dt)
    grip_local = np.array([gx, gy, thickness / 2])  # cup face centre on the sheet, root frame
    path = np.asarray(path, float)
    offset = np.array([gx, gy, z_cup]) - (path[0] + [0, 0, half_h])
    vel = np.gradient(path, dt, axis=0) if len(path) > 1 else np.zeros_like(path)

    cup_home = np.array([gx, gy, z_cup])
    # the cup's slide coordinates along the whole path, computed once (the loop only copies)
    cup_q = path + offset + np.array([0.0, 0.0, half_h]) - cup_home

    def put_cup(pos, v, i=None):
        data.qpos[cq] = pos - cup_home
        data.qvel[cv] = v
        if rot is not None and i is not None:
            data.qpos[rq:rq + 4] = quats[i]
            data.qvel[rv:rv + 3] = omega[i]
        else:  # the cup does not turn (prescribed, like its position)
            data.qpos[rq:rq + 4] = (1.0, 0.0, 0.0, 0.0)
            data.qvel[rv:rv + 3] = 0.0

    put_cup(path[0] + offset + [0, 0, half_h], np.zeros(3))
    for _ in range(50):  # settle on the table, vacuum off
        put_cup(path[0] + offset + [0, 0, half_h], np.zeros(3))
        mujoco.mj_step(model, data)
    f_h = holding_force(vacuum_level)
    r_cup = CUP_DIAMETER / 2
    # engage the seal: weld the sheet where it lies relative to the cup
    act_on = seal == "adhesion" and f_h > 0
    if act_on:
        data.ctrl[0] = 1.0
    elif f_h > 0:
        mujoco.mj_forward(model, data)
        _engage(model, data, eq_id, root_id, grip_local)
    max_slip, max_gap, dropped, broke = 0.0, 0.0, None, None
    samples = []
    qf = np.zeros(model.nv)
    eq_type = int(mujoco.mjtConstraint.mjCNSTR_EQUALITY)
    dadr = model.jnt_dofadr[model.body_jntadr[root_id]]
    t0 = time.perf_counter()
    z_track = np.zeros(len(path))
    released = False
    lifted, hit = False, None
    sheet_bodies = {model.body(b).id for b in pm.face_bodies}
    for i, p in enumerate(path):
        if release_at_s is not None and not released and i * dt >= release_at_s:
            data.eq_active[eq_id] = 0
            if seal == "adhesion":
                data.ctrl[0] = 0.0
            released = True
        data.qpos[cq] = cup_q[i]
        data.qvel[cv] = vel[i]
        if rot is not None:
            data.qpos[rq:rq + 4] = quats[i]
            data.qvel[rv:rv + 3] = omega[i]
        mujoco.mj_step(model, data)
        z_track[i] = data.xpos[root_id][2]
        if i % check_every and i != len(path) - 1:
            continue
        if not lifted and z_track[i] > table_z + thickness / 2 + 0.005:
            lifted = True
        if lifted and hit is None and (watch_until_s is None or i * dt < watch_until_s):
            con = data.contact
            for g1, g2 in zip(con.geom1[:data.ncon], con.geom2[:data.ncon]):
                b1, b2 = model.geom_bodyid[g1], model.geom_bodyid[g2]
                if (b1 == 0) != (b2 == 0) and root_id in (b1, b2) or (b1 == 0 and b2 in sheet_bodies) \
                        or (b2 == 0 and b1 in sheet_bodies):
                    g0 = g1 if b1 == 0 else g2
                    hit = (i * dt, model.geom(int(g0)).name)
                    break
        if data.eq_active[eq_id]:
            # weld wrench on the sheet: J^T f over the weld's rows, free-joint dofs (force world, torque local)
            nefc = data.nefc
            rows = np.nonzero((data.efc_type[:nefc] == eq_type) & (data.efc_id[:nefc] == eq_id))[0]
            if len(rows):
                qf[:] = 0
                mujoco.mj_mulJacTVec(model, data, qf, _masked(data, rows))
            F = qf[dadr:dadr + 3]
            R = data.xmat[root_id].reshape(3, 3)
            tau_o = R @ qf[dadr + 3:dadr + 6]
            arm = R @ grip_local
            tau_c = tau_o - np.array([arm[1] * F[2] - arm[2] * F[1], arm[2] * F[0] - arm[0] * F[2],
                                      arm[0] * F[1] - arm[1] * F[0]])
            n = data.xmat[cup_id].reshape(3, 3)[:, 2]  # cup axis, into the cup (the cup faces down)
            T = float(F @ n)
            shear = float(np.linalg.norm(F - T * n))
            peel = float(np.linalg.norm(tau_c - (tau_c @ n) * n))
            spare = f_h - T
            twist = abs(float(tau_c @ n))
            if T > f_h or shear > mu * max(spare, 0.0) or peel > max(spare, 0.0) * r_cup \
                    or twist > mu * max(spare, 0.0) * 2 * r_cup / 3:
                data.eq_active[eq_id] = 0
                broke = i * dt
        R = data.xmat[root_id].reshape(3, 3)
        gp = data.xpos[root_id] + R @ grip_local
        cup_face = data.xpos[cup_id]
        rel = data.xmat[cup_id].reshape(3, 3).T @ (gp - cup_face)  # in the cup frame (z: cup axis)
        dist = float(np.linalg.norm(rel))
        slip = float(np.hypot(rel[0], rel[1]))  # along the lip; the gap across it is the lip's margin
        max_slip = max(max_slip, slip)
        max_gap = max(max_gap, abs(float(rel[2])))
        if dropped is None and dist > slip_drop and not released:
            dropped = i * dt
        if record_every and i % record_every == 0:
            samples.append((i * dt, data.qpos.copy()))
    wall = time.perf_counter() - t0
    if not np.all(np.isfinite(data.qpos)):
        raise SimulationError("grip simulation diverged")
    res = GripResult(held=dropped is None, max_slip_m=max_slip, dropped_at_s=dropped,
                     sim_seconds=len(path) * dt, wall_seconds=wall, samples=samples)
    res.seal_broke_at_s = broke
    res.mujoco_warnings = int(sum(w.number for w in data.warning))
    res.z_track = z_track
    res.model = model
    res.max_gap_m = max_gap
    res.hit = hit
    return res


def _lip_points() -> list[tuple[float, float]]:
    """Contact points of the cup's lip (m, cup frame): the centre and a ring of
    :data:`LIP_POINTS` at 85 % of the cup radius (one contact could not resist peel)."""
    r = 0.85 * CUP_DIAMETER / 2
    return [(0.0, 0.0)] + [(r * math.cos(a), r * math.sin(a))
                           for a in np.linspace(0.0, 2 * math.pi, LIP_POINTS, endpoint=False)]


def _masked(data, rows):
    v = np.zeros(data.nefc)
    v[rows] = data.efc_force[rows]
    return v


def path_balance(mass: float, path: np.ndarray, dt: float, holding: float, com_offset: float = 0.0,
                 mu: float = CUP_FRICTION, safety: float = SAFETY_FACTOR, rot: np.ndarray | None = None,
                 com_vec=None, inertia=None) -> GripBalance:
    """The force balance at every sample of a cup path (n, 3) m at step ``dt``, rotation included.

    ``rot`` (n, 3, 3): the cup's orientation along the path relative to its start (None: it
    does not turn); ``com_vec`` (3,): the sheet's centre of mass from the cup face centre in
    the start frame (default ``(com_offset, 0, 0)``); ``inertia`` (3, 3) kg m²: the sheet's
    inertia about its centre of mass in the start frame (default none, a point mass).

    Per sample (accelerations by finite differences, smoothed over 5 ms): ω and α of the
    cup, the centre of mass's acceleration a_c = a_cup + α × r + ω × (ω × r), the wrench
    the cup must apply, F = m (a_c + g ẑ) and about the cup τ = r × F + I α + ω × I ω; split
    along the cup axis n into tension T = F·n, shear |F − T n|, peel moment |τ − (τ·n) n|
    and twist |τ·n|, checked as in :func:`force_balance` — pull-off S T ≤ F_h, slip
    S shear ≤ μ (F_h − T), peel S peel ≤ (F_h − T) r_cup — plus the twist a turning path
    adds: S twist ≤ μ (F_h − T) (2/3) r_cup (friction torque of a uniformly pressed disc).
    Without rotation and with a horizontal offset this is exactly :func:`force_balance`.
    The worst sample decides.
    """
    path = np.asarray(path, float)
    if len(path) < 3:
        return force_balance(mass, 0.0, 0.0, holding, com_offset, mu, safety)
    k = max(1, int(round(0.005 / dt)))

    def smooth(x):
        if k > 1 and len(x) > k:
            ker = np.ones(k) / k
            return np.column_stack([np.convolve(x[:, j], ker, mode="same") for j in range(x.shape[1])])
        return x

    acc = smooth(np.gradient(np.gradient(path, dt, axis=0), dt, axis=0))
    n_s = len(path)
    R = np.repeat(np.eye(3)[None], n_s, axis=0) if rot is None else np.asarray(rot, float)
    if R.shape != (n_s, 3, 3):
        raise SimulationError(f"rot has shape {R.shape}; expected ({n_s}, 3, 3) like the path")
    omega = np.zeros((n_s, 3))
    if rot is not None:  # world angular velocity: log(R_i+1 R_i^T) / dt
        D = np.einsum("nij,nkj->nik", R[1:], R[:-1])
        ang = np.arccos(np.clip((np.trace(D, axis1=1, axis2=2) - 1) / 2, -1.0, 1.0))
        w = np.stack([D[:, 2, 1] - D[:, 1, 2], D[:, 0, 2] - D[:, 2, 0], D[:, 1, 0] - D[:, 0, 1]], axis=1)
        small = ang < 1e-12
        scale = np.where(small, 0.5, ang / (2 * np.sin(np.where(small, 1.0, ang))))
        omega[:-1] = w * scale[:, None] / dt
        omega[-1] = omega[-2]
        omega = smooth(omega)
    alpha = smooth(np.gradient(omega, dt, axis=0))
    r0 = np.array([com_offset, 0.0, 0.0]) if com_vec is None else np.asarray(com_vec, float)
    I0 = np.zeros((3, 3)) if inertia is None else np.asarray(inertia, float)
    rc = CUP_DIAMETER / 2
    r = R @ r0                                           # (n, 3) cup -> centre of mass, world
    Iw = np.einsum("nij,jk,nlk->nil", R, I0, R)          # (n, 3, 3)
    a_c = acc + np.cross(alpha, r) + np.cross(omega, np.cross(omega, r))
    F = mass * (a_c + np.array([0.0, 0.0, GRAVITY]))
    tau = np.cross(r, F) + np.einsum("nij,nj->ni", Iw, alpha) + np.cross(omega, np.einsum("nij,nj->ni", Iw, omega))
    n = R[:, :, 2]                                       # cup axis, from the sheet into the cup
    T = np.einsum("ni,ni->n", F, n)
    shear = np.linalg.norm(F - T[:, None] * n, axis=1)
    tn = np.einsum("ni,ni->n", tau, n)
    peel_m = np.linalg.norm(tau - tn[:, None] * n, axis=1)
    twist = np.abs(tn)
    spare = holding - T
    with np.errstate(divide="ignore", invalid="ignore"):
        pull = safety * np.maximum(T, 0.0) / holding if holding > 0 else np.full(n_s, math.inf)
        pos = spare > 0
        slip = np.where(pos, safety * shear / (mu * spare), np.where(shear == 0, 0.0, math.inf))
        peel = np.where(pos, safety * peel_m / (spare * rc), np.where(peel_m == 0, 0.0, math.inf))
        tw = np.where(pos, safety * twist / (mu * spare * 2 * rc / 3), np.where(twist == 0, 0.0, math.inf))
    u = np.maximum.reduce([pull, slip, peel, tw])
    i = int(np.argmax(u))
    reasons = []
    if pull[i] > 1:
        reasons.append(f"grip drop: vacuum holds {holding:.1f} N < {safety:g} x {T[i]:.1f} N (tension x S)")
    if slip[i] > 1:
        reasons.append(f"grip slip: friction {mu:g} x {max(spare[i], 0):.1f} N < {safety:g} x {shear[i]:.1f} N "
                       "(shear x S)")
    if peel[i] > 1:
        reasons.append(f"grip peel: {peel_m[i]:.2f} N m about the cup rim (centre of mass "
                       f"{np.linalg.norm(r0[:2]) * 1000:.0f} mm off the cup)")
    if tw[i] > 1:
        reasons.append(f"grip twist: {twist[i]:.2f} N m about the cup axis > {safety:g}-fold friction torque "
                       f"{mu * max(spare[i], 0) * 2 * rc / 3:.2f} N m (the path turns the piece)")
    return GripBalance(held=not reasons, pull_off=float(pull[i]), slip=float(slip[i]),
                       peel=float(max(peel[i], tw[i])), reasons=tuple(reasons))


def _engage(model, data, eq_id: int, root_id: int, grip_local: np.ndarray) -> None:
    """Switch the seal weld on at the current relative pose (anchor at the cup face centre)."""
    import mujoco

    cup_body = model.body("cup_face").id
    qc = data.xquat[cup_body].copy()
    pc = data.xpos[cup_body].copy()
    qs = data.xquat[root_id].copy()
    ps = data.xpos[root_id].copy()
    Rs = data.xmat[root_id].reshape(3, 3)
    Rc = data.xmat[cup_body].reshape(3, 3)
    anchor_world = ps + Rs @ grip_local
    qci = np.zeros(4)
    mujoco.mju_negQuat(qci, qc)
    qrel = np.zeros(4)
    mujoco.mju_mulQuat(qrel, qci, qs)
    ed = model.eq_data[eq_id]
    ed[0:3] = grip_local                       # anchor in body2 (sheet) frame
    ed[3:6] = Rc.T @ (anchor_world - pc)       # the same point in body1 (cup) frame
    ed[6:10] = qrel
    ed[10] = 1.0                               # torquescale
    if len(ed) > 11:
        ed[11] = 0.0
    data.eq_active[eq_id] = 1
