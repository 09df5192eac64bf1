"""One fold of a whole piece on the die: the piece's own panels and plastic hinges, in 3D.

The piece (its cut outline and every fold line, :func:`twin.sim.sheet.piece_spec`) lies on
the U die with fold ``k`` along the die axis, the face on one side of the fold as the root
(free joint); folds already made keep their plastic angle (hinge position and plastic
reference set to it), later ones are flat.  The punch (contact radius Ri, as in
:mod:`twin.sim.bendtest`, over the fold's length) starts on the sheet — a press brake's
pinch point, which also keeps a piece whose centre of mass lies off the die from tipping —
goes down by the stroke, holds, retracts; the fold's hinge angle after settling is the
achieved bend angle, and the spring-back emerges from the hinge's elastic unloading.

A mountain fold is made with the piece turned over (about the fold line), as on a brake.
Numerics as in twin/sim/bendtest.py (1 ms, implicitfast, hinge armature, stiff contacts).

Tooling as the piece meets it (physical choices, each needed on fab's plans; measured on
fab's 21-piece synthetic plan, 60 folds, in the plan's order):

* **Sectional tooling**: die and punch are exactly as long as the fold (≥ 50 mm), as a
  press brake's segmented punch and die are assembled for a fold that ends at a junction
  or a notch (a box-and-pan brake's practice).  With tooling 20 mm longer than the fold,
  punch and shoulders also pressed the neighbouring, nearly collinear flap beyond the
  junction and twisted it about its own hinges: loaded angle 1.1–1.5° high.
* **Only the two faces at the fold touch the tooling** (``tooling_contacts="fold"``): the
  rest of the piece hangs from them in the tree of hinges, earlier folds at their plastic
  angles.  Keeping contacts on the other faces, 48° flaps pointing down on a turned-over
  piece rested on the jaws (corrugation folds 0.4–4° off), and faces across a corrugation
  line that starts at the fold's end were pressed at the junction and bent that
  corrugation hinge (a 48° flap 19° short).  Neither happens on a brake set up with
  sectional tooling.
* **Collision geometry of those two faces only over the tooling's footprint** (the die's
  width + 5 mm, the fold's length + 5 mm; masses and inertias of the whole faces): the
  rest of them cannot reach the sectional die or the punch.
* **No slivers in the collision pieces** (:func:`twin.sim.sheet._convex_parts`): a concave
  face (or its footprint piece) is split into convex parts merged from its constrained
  Delaunay triangles.  With the plain triangulation, long slivers (6 × 218 mm on fab's
  multi-die canopy plan) lay under the punch, and MuJoCo's convex collision of the punch's
  capsule with such a 0.5 mm thin sliver prism returned a 6 mm deep contact with a sideways
  normal (377 N in one step): the piece was shoved 10 mm across the die in the first 5 ms,
  a 30 mm flap on U40 slid to the edge of its shoulder, and folds loaded 7–50° off (one
  diverged).  This was also the cause of an earlier 2.2° deep fold with whole faces.
* **The two faces' collision geometry overlaps across the fold line** by
  :data:`FOLD_OVERLAP_M` (0.5 mm; panels of a sheet never collide with each other): with the
  faces ending exactly on the line, the punch's lowest line lay on both faces' vertical end
  faces, and the capsule-vs-prism contact there came out with a horizontal normal on one face
  only (72 N sideways on a 0.5 mm stainless piece on U20): the piece chattered, lifted and
  was thrown 17 mm across the die, and a 4.7° fold loaded 9.5°.  With the overlap the punch
  meets each face's top surface at its tangent point, as the lumped hinge's geometry wants.

With these, all 60 folds of fab's single-die plan loaded within 0.2° of the stroke formula;
now all 60 of its multi-die synthetic plan (U20–U80) within 0.05° and all 186 of the demo's
canopy plan within 0.02° (BENCHMARKS.md).

Where the time goes (benchmarks/bench_sim.py, fab's synthetic plan): per 1 ms step about
6 contacts (the two faces on shoulders and punch), 2–4 Newton iterations, nv = 6 + folds;
collision and constraint solve take about a third each of the 15–35 µs step (a shared
2-core machine: the spread is its load), the Python loop adds < 10 % over raw ``mj_step``
of the same model, building the model (shapely split, MjSpec compile) ~10 ms per fold.
What is numerical: the 1 ms step (2 ms doubles the speed but puts a 0.5 mm aluminium 90°
fold 1.6° short; the plan's ≤ 48° folds were unaffected), ``implicitfast``, the hinge
armature, the stiff contacts, the collision geometry clipped to the tooling's footprint.
The panels' masses, hinge laws, friction and gravity are physical.

What stays approximated: the other faces' contact with the tooling is not checked (a face
that would really hit the die body or the punch holder is not caught here; the cell's
collision check sees the piece flat); the fold line is a lumped hinge (no bend-zone width,
no local deformation at a junction where folds meet); the sheet is placed with the pressed
fold exactly on the die axis, both faces flat on the shoulders.  At a fan apex (fold lines that
meet at a relief notch on the outline, :mod:`twin.fab.relief`) the hinges on diagonal lines fold
their panels as sharp folds about those lines do; a panel bent earlier the other way up hangs
onto the die's top near the apex (``tooling_contacts="all"`` shows it propping the sheet: a
10 deg fold loaded 15.5 deg), which fab plans manual with a die section short of the apex: the
rehearsal's sectional tooling, touching the fold's two faces only, stands for that set-up.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from twin.errors import SimulationError

__all__ = ["PieceFoldResult", "fold_piece", "CLEAR_TILT_DEG", "FOLD_OVERLAP_M"]

#: The two faces' collision geometry reaches this far (m) across the fold line (module docstring).
FOLD_OVERLAP_M = 5e-4

#: With ``tooling_contacts="flat"``: a face (other than the two at the fold being pressed)
#: tilted further than this from the die's plane by earlier folds does not touch the tooling.
CLEAR_TILT_DEG = 20.0


@dataclass(frozen=True)
class PieceFoldResult:
    """Angles in rad (bend angles), force N, times s."""

    loaded_angle: float
    final_angle: float
    punch_force_N: float
    sim_seconds: float
    wall_seconds: float
    mujoco_warnings: int = 0
    #: every fold's bend angle (rad) at the end, in the plan's order (nan: no hinge of its own)
    fold_angles: tuple = ()
    steps: int = 0
    #: the compiled fold model (for a raw ``mj_step`` baseline of the same model)
    model: object = field(default=None, compare=False, repr=False)


def _quat_from_R(R: np.ndarray) -> list[float]:
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q.tolist()


def fold_piece(piece_id: str, outline, material, thickness: float, folds, k: int, stroke: float, tooling,
               done_angles=None, speed: float = 0.01, dt: float = 0.001, sectional: bool = True,
               tooling_contacts: str = "fold", gravity: bool = True) -> PieceFoldResult:
    """Press fold ``k`` of a piece (module docstring).

    ``folds``: the plan's :class:`~twin.records.fab.FoldSpec` list (lines, directions,
    strokes); ``done_angles``: bend angles (rad) already made, per fold (None: flat).
    ``sectional``: die and punch as long as the fold (else 20 mm longer at each end, the
    former model); ``tooling_contacts``: which faces touch die and punch — ``"fold"`` the
    two faces at fold ``k`` (default), ``"flat"`` also faces within :data:`CLEAR_TILT_DEG`
    of the die's plane, ``"all"`` every face; ``gravity``: False carries the piece's weight
    (a diagnosis: does the overhang tip the piece?).
    """
    if tooling_contacts not in ("fold", "flat", "all"):
        raise SimulationError(f"tooling_contacts {tooling_contacts!r}; valid: fold, flat, all")
    import mujoco

    from twin.fab.bending import angle_for_stroke, inside_radius
    from twin.sim.die import JAW_WIDTH, DieParams, die_spec
    from twin.sim.hinge import hinge_params
    from twin.sim.sheet import FoldHinge, piece_spec

    t = float(thickness)
    ri = inside_radius(material, t, tooling)
    hinges = []
    for fs in folds:
        (x0, y0), (x1, y1) = fs.line
        L = max(math.hypot(x1 - x0, y1 - y0), 0.01)
        loaded = angle_for_stroke(max(fs.stroke_m, 1e-4), material, t, tooling)
        hinges.append(FoldHinge(fs.line, fs.direction, hinge_params(material, t, L, max(loaded, 0.02), tooling)))
    fk = folds[k]
    (x0, y0), (x1, y1) = fk.line
    p0, p1 = np.array([x0, y0]), np.array([x1, y1])
    L = float(np.linalg.norm(p1 - p0))
    d = (p1 - p0) / L
    nrm = np.array([-d[1], d[0]])
    mid = (p0 + p1) / 2
    die_len = min(max(L, 0.05), 3.0) if sectional else min(max(L + 0.04, 0.05), 3.0)
    region = None
    if tooling_contacts == "fold":
        # collision geometry of the two faces at the fold only over the tooling's footprint
        # (numerical: the rest of those faces cannot reach the sectional die or the punch)
        hw = tooling.die_v / 2 + JAW_WIDTH + 0.005
        hl = die_len / 2 + 0.005
        c = (p0 + p1) / 2
        region = [tuple(c + sx * hl * d + sy * hw * nrm) for sx, sy in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    spec, pm = piece_spec(piece_id, outline, material, t, hinges, root_point=mid + 0.002 * nrm, name="p",
                          contact_fold=k if tooling_contacts == "fold" else None, contact_region=region,
                          contact_overlap=FOLD_OVERLAP_M if tooling_contacts == "fold" else 0.0)
    if pm.fold_joints[k] is None:
        raise SimulationError(f"piece {piece_id}: fold {k} closes a loop of faces (folds meeting at a junction "
                              "without a relief notch): the tree of lumped hinges has no hinge of its own for it")
    spec.option.timestep = dt
    if not gravity:
        spec.option.gravity = [0.0, 0.0, 0.0]
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    depth = max(tooling.die_depth, stroke + 0.01)
    dp = DieParams(v=tooling.die_v, rd=tooling.die_shoulder_radius, length=die_len,
                   depth=depth, height=depth + 0.03, jaw_width=JAW_WIDTH)
    spec.attach(die_spec(dp), prefix="die/", frame=spec.worldbody.add_frame(pos=[0, 0, 0]))
    # piece frame -> world: fold line on the die's x axis, mid-plane at t/2; mountain: turned over
    flip = fk.direction == "mountain"
    ex = np.array([d[0], d[1], 0.0])
    ey = np.array([nrm[0], nrm[1], 0.0])
    ez = np.array([0.0, 0.0, 1.0])
    R_wp = np.column_stack([ex, ey, ez]).T  # piece -> (fold-aligned) frame
    if flip:
        R_wp = np.diag([1.0, -1.0, -1.0]) @ R_wp
    pos = np.array([0.0, 0.0, t / 2]) - R_wp @ np.array([mid[0], mid[1], 0.0])
    root = spec.body(pm.root_body)
    root.pos = pos.tolist()
    root.quat = _quat_from_R(R_wp)
    z_contact = t + ri
    punch = spec.worldbody.add_body(name="punch", mocap=True, pos=[0, 0, z_contact])
    g = punch.add_geom(name="punch_tip", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[ri, die_len / 2 if sectional else L / 2 + 0.005, 0],
                       quat=[0.7071067811865476, 0, 0.7071067811865476, 0], friction=[0.15, 0.005, 0.0001])
    g.solref = [0.002, 1.0]
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"piece {piece_id}: fold model does not compile: {exc}") from None
    # contact time constants at least two steps (MuJoCo's stability rule)
    model.geom_solref[:, 0] = np.maximum(model.geom_solref[:, 0], 2 * dt)
    data = mujoco.MjData(model)
    for j, name in enumerate(pm.fold_joints):
        if name is None or done_angles is None or done_angles[j] is None or j == k:
            continue
        jid = model.joint(name).id
        # the hinge axis carries the fold's direction (twin.sim.sheet.piece_spec): a positive
        # hinge angle is the fold as pressed, valley or mountain
        data.qpos[model.jnt_qposadr[jid]] = done_angles[j]
        if model.jnt_plasticadr[jid] >= 0:
            data.plastic[model.jnt_plasticadr[jid]] = done_angles[j]
    # tooling contacts (module docstring): faces other than the two at fold k off the tooling
    mujoco.mj_kinematics(model, data)
    jk = model.joint(pm.fold_joints[k]).id
    fold_faces = {model.jnt_bodyid[jk], model.body_parentid[model.jnt_bodyid[jk]]}
    cos_c = math.cos(math.radians(CLEAR_TILT_DEG))
    for b in range(1, model.nbody):
        if tooling_contacts == "all" or b in fold_faces or not model.body(b).name.startswith("p/face_"):
            continue
        if tooling_contacts == "flat" and abs(float(data.xmat[b, 8])) < cos_c:
            gs = np.nonzero(model.geom_bodyid == b)[0]
            model.geom_contype[gs] = 0
            model.geom_conaffinity[gs] = 0
    qa, da = model.jnt_qposadr[jk], model.jnt_dofadr[jk]
    mocap = model.body("punch").mocapid[0]
    z_end = z_contact - stroke
    t_press = max(0.5, 1.875 * stroke / speed)
    phases = [("settle", 0.05), ("press", t_press), ("hold", 0.15), ("retract", 0.3), ("settle2", 0.35)]
    w = tooling.die_v / 2
    kk = ri + tooling.die_shoulder_radius + t
    fsum, nf, loaded, steps = 0.0, 0, 0.0, 0
    t0 = time.perf_counter()
    for name, dur in phases:
        n = int(round(dur / model.opt.timestep))
        for i in range(n):
            s = (i + 1) / n
            sm = s ** 3 * (10 - 15 * s + 6 * s * s)
            if name == "press":
                data.mocap_pos[mocap, 2] = z_contact + (z_end - z_contact) * sm
            elif name == "retract":
                data.mocap_pos[mocap, 2] = z_end + (z_contact + 0.01 - z_end) * sm
            mujoco.mj_step(model, data)
            steps += 1
            if name == "hold" and i >= n // 2:
                a = abs(float(data.qpos[qa])) / 2
                lever = (w - kk * math.sin(a)) / math.cos(a) + ri * math.sin(a)
                fsum += 2 * math.cos(a) * abs(float(data.qfrc_spring[da])) / lever
                nf += 1
        if name == "hold":
            loaded = abs(float(data.qpos[qa]))
    wall = time.perf_counter() - t0
    if not np.all(np.isfinite(data.qpos)):
        raise SimulationError(f"piece {piece_id}: fold {k} simulation diverged")
    angles = tuple(float(data.qpos[model.jnt_qposadr[model.joint(n).id]]) if n else math.nan for n in pm.fold_joints)
    return PieceFoldResult(loaded_angle=loaded, final_angle=abs(float(data.qpos[qa])), punch_force_N=fsum / max(nf, 1),
                           fold_angles=angles, steps=steps, model=model,
                           sim_seconds=steps * model.opt.timestep, wall_seconds=wall,
                           mujoco_warnings=int(sum(w.number for w in data.warning)))
