"""Virtual test bends and the spring-back calibration campaign (the paper's manual test bends).

One test bend: a strip (default 50 mm along the fold, flanges V + 10 mm) lies on the U die
(:mod:`twin.sim.die`, the fab stage's :class:`~twin.records.fab.Tooling`); the punch comes
down to ``stroke`` past first contact, holds, retracts; the hinge angle under load is the
*loaded* angle, after release and settling the *final* angle; spring-back = loaded − final;
the punch force (N, for the strip's length; force ∝ length) is the quasi-static force of
the hold from the flange's moment balance about the bend apex (:func:`_punch_force`).

Geometry that makes the stroke formula hold.  In air bending the sheet does not wrap the
punch nose: it forms its own inside radius Ri = max(Rp, f·V) (twin/fab/bending.py).  The
rigid-panel model lumps the bend zone into the hinge, so the arc the flanges are tangent
to is carried by the punch contact: the punch's contact capsule has radius Ri.  The
flanges' faces are then tangent to the shoulder circles (Rd) and to that arc exactly as
the derivation of y = (V/2) tan a − (Ri + Rd + t)(sec a − 1) assumes; the loaded angle
*emerges* from contact (the hinge yields until the flanges rest on both), and its
deviation from the formula is the contact penetration (micrometres, see below).

Physical: the hinge (stiffness, plastic threshold, calibrated bend-zone length —
twin/sim/hinge.py), the panels' masses (ρ L w t), gravity, friction (sheet on tool steel
0.3, die 0.15).  Numerical: timestep 1 ms with ``implicitfast``; hinge armature and
damping (natural frequency 150 rad/s, ratio 0.5 — quasi-static since the punch moves over
≥ 0.5 s); stiff sheet contacts (solref 2 ms, impedance up to 0.9999: a 10 g panel under
a few hundred newtons penetrates ~µm; without them the loaded angle would be off by
degrees); the punch is a mocap body moved on a minimum-jerk profile (a press with a
stiff ram), so the stroke is exact and the force is read from the contacts.

Calibration (``twin sim calibrate``): per metal and thickness, the paper's loop — bend with
a stroke, measure the final angle, adjust the stroke, repeat until the final angle is
within ``tol`` (0.5°) of the target (90°) — starting from the formula's stroke for the
target (no compensation), then a secant update on the measured angles.  A fresh
verification bend at the found stroke gives ``verify_error_deg``.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np

from twin.errors import SimulationError
from twin.records.fab import Tooling

__all__ = ["BendResult", "bend_test", "calibrate", "CalibrationEntry", "build_bend_model"]


@dataclass(frozen=True)
class BendResult:
    """Outcome of one virtual test bend (angles in degrees, as the CLI reports them)."""

    metal: str
    thickness: float
    stroke_m: float
    loaded_angle_deg: float
    final_angle_deg: float
    springback_deg: float
    punch_force_N: float
    formula_loaded_angle_deg: float
    hinge_springback_deg: float
    sim_seconds: float
    wall_seconds: float
    steps: int
    mujoco_warnings: int = 0

    def to_json(self) -> dict:
        return asdict(self)


def _tooling(tooling: Tooling | None) -> Tooling:
    from twin.fab.tooling import DEFAULT_TOOLING

    return tooling or DEFAULT_TOOLING


def build_bend_model(material, thickness: float, stroke: float, tooling: Tooling | None = None,
                     length: float = 0.05, calibrated: bool = True, hardening: bool = True):
    """Compile the test-bend model; returns ``(model, info dict)``."""
    import mujoco

    from twin.fab.bending import angle_for_stroke, inside_radius
    from twin.sim.die import DieParams, die_spec
    from twin.sim.hinge import hinge_params
    from twin.sim.sheet import strip_spec

    tl = _tooling(tooling)
    ri = inside_radius(material, thickness, tl)
    try:
        loaded = angle_for_stroke(stroke, material, thickness, tl)
    except Exception as exc:  # FabricationError: stroke beyond the die's curve
        raise SimulationError(f"stroke {stroke * 1e3:.3f} mm: {exc}") from None
    if loaded <= 0.01:
        raise SimulationError(f"stroke {stroke!r} m bends less than 0.6 deg; expected a stroke of a few mm")
    hinge = hinge_params(material, thickness, length, loaded, tl, calibrated=calibrated, hardening=hardening)
    flange = tl.die_v + 0.01
    depth = max(tl.die_depth, stroke + 0.01)
    dp = DieParams(v=tl.die_v, rd=tl.die_shoulder_radius, length=length + 0.04, depth=depth, height=depth + 0.03)
    spec = strip_spec(material, thickness, length, flange, hinge)
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.option.noslip_iterations = 0
    frame = spec.worldbody.add_frame(pos=[0, 0, 0])
    spec.attach(die_spec(dp), prefix="die/", frame=frame)
    # the strip's root body starts on the die: mid-plane at z = t/2
    spec.body("strip/panel_0").pos = [0, 0, thickness / 2]
    punch = spec.worldbody.add_body(name="punch", mocap=True, pos=[0, 0, thickness + ri + 0.0005])
    g = punch.add_geom(name="punch_tip", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[ri, length / 2 + 0.01, 0],
                       quat=[0.7071067811865476, 0, 0.7071067811865476, 0], friction=[0.15, 0.005, 0.0001],
                       rgba=[0.4, 0.4, 0.45, 1])
    g.solref = [0.002, 1.0]
    punch.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, pos=[0, 0, ri + 0.03], size=[length / 2 + 0.01, 0.003, 0.03],
                   contype=0, conaffinity=0, rgba=[0.4, 0.4, 0.45, 1])
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"test-bend model does not compile: {exc}") from None
    return model, {"hinge": hinge, "inside_radius": ri, "formula_loaded": loaded, "flange": flange}


def bend_test(metal: str, thickness: float, stroke: float, tooling: Tooling | None = None, length: float = 0.05,
              calibrated: bool = True, hardening: bool = True, speed: float = 0.01) -> BendResult:
    """Run one virtual test bend (module docstring).  ``speed``: punch speed (m/s)."""
    import time

    import mujoco

    from twin.stock.materials import get_material

    mat = get_material(metal)
    _check_inputs(metal, thickness, stroke, length)
    model, info = build_bend_model(mat, thickness, stroke, tooling, length, calibrated, hardening)
    data = mujoco.MjData(model)
    fold = model.joint("strip/fold")
    fq = model.jnt_qposadr[fold.id]
    fdof = model.jnt_dofadr[fold.id]
    tl = _tooling(tooling)
    mocap = model.body("punch").mocapid[0]
    ri = info["inside_radius"]
    z_contact = thickness + ri
    z0 = z_contact + 0.0005
    z_end = z_contact - stroke
    dt = model.opt.timestep
    t_press = max(0.5, 1.875 * (z0 - z_end) / speed)
    phases = [("settle", 0.1), ("press", t_press), ("hold", 0.15), ("retract", 0.3), ("settle2", 0.35)]
    fsum, nf = 0.0, 0
    loaded = None
    steps = 0
    t_wall = time.perf_counter()
    for name, dur in phases:
        n = int(round(dur / dt))
        for k in range(n):
            s = (k + 1) / n
            if name == "press":
                sm = s ** 3 * (10 - 15 * s + 6 * s * s)
                data.mocap_pos[mocap, 2] = z0 + (z_end - z0) * sm
            elif name == "retract":
                sm = s ** 3 * (10 - 15 * s + 6 * s * s)
                data.mocap_pos[mocap, 2] = z_end + (z0 + 0.01 - z_end) * sm
            mujoco.mj_step(model, data)
            steps += 1
            if name == "hold" and k >= n // 2:  # quasi-static: the second half of the hold
                fsum += _punch_force(data, fq, fdof, tl.die_v / 2, ri + tl.die_shoulder_radius + thickness, ri)
                nf += 1
        if name == "hold":
            loaded = abs(float(data.qpos[fq]))
    wall = time.perf_counter() - t_wall
    final = abs(float(data.qpos[fq]))
    if not np.all(np.isfinite(data.qpos)):
        raise SimulationError(f"test bend of {metal} {thickness * 1e3:g} mm diverged")
    return BendResult(metal=metal, thickness=thickness, stroke_m=stroke, loaded_angle_deg=math.degrees(loaded),
                      final_angle_deg=math.degrees(final), springback_deg=math.degrees(loaded - final),
                      punch_force_N=fsum / max(nf, 1), formula_loaded_angle_deg=math.degrees(info["formula_loaded"]),
                      hinge_springback_deg=math.degrees(info["hinge"].springback), sim_seconds=steps * dt,
                      wall_seconds=wall, steps=steps, mujoco_warnings=int(sum(w.number for w in data.warning)))


def _punch_force(data, fq: int, fdof: int, half_v: float, k: float, ri: float) -> float:
    """Punch force (N) from the flange's moment balance about the bend apex.

    With flange angle a the flange's faces touch the shoulder at S and the bend arc at T;
    along the flange |ST| = (V/2 − K sin a) / cos a (K = Ri + Rd + t, from the stroke
    formula's geometry).  The punch nose pushes at the arc's apex, Ri·sin a beyond T, so
    the flange lever is |ST| + Ri sin a and F = 2 cos(a) M / lever with M the simulated
    hinge moment.  (The contact capsule of radius Ri itself pushes at T; its contact
    forces would overstate F by lever / |ST|.)
    """
    a = abs(float(data.qpos[fq])) / 2
    m = abs(float(data.qfrc_spring[fdof]))
    lever = (half_v - k * math.sin(a)) / math.cos(a) + ri * math.sin(a)
    return 2 * math.cos(a) * m / lever if lever > 0 else float("nan")


def _check_inputs(metal: str, thickness: float, stroke: float, length: float) -> None:
    for name, v, lo, hi in (("thickness", thickness, 1e-4, 0.01), ("stroke", stroke, 1e-5, 0.1),
                            ("length", length, 0.005, 2.0)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and lo <= v <= hi):
            raise SimulationError(f"{name} = {v!r} m is out of range; valid: {lo:g} .. {hi:g} m")


@dataclass(frozen=True)
class CalibrationEntry:
    """One row of ``springback.json`` (what twin.fab.springback.SpringbackTable reads)."""

    metal: str
    thickness: float
    stroke_m: float
    springback_deg: float
    verify_error_deg: float
    iterations: int
    loaded_angle_deg: float
    final_angle_deg: float
    calibration_factor: float
    source: str = "twin sim calibrate (virtual test bends)"

    def to_dict(self) -> dict:
        return asdict(self)


def calibrate(metals, thicknesses, target_deg: float = 90.0, tol_deg: float = 0.5, tooling: Tooling | None = None,
              length: float = 0.05, max_iter: int = 8, progress=None) -> list[CalibrationEntry]:
    """The test-bend campaign: for each metal × thickness find the stroke whose final angle is
    within ``tol_deg`` of ``target_deg`` (module docstring).  Raises :class:`SimulationError`
    naming the case when it does not converge in ``max_iter`` bends."""
    from twin.fab.bending import stroke_for_angle
    from twin.sim.hinge import calibration_factor
    from twin.stock.materials import get_material

    tl = _tooling(tooling)
    target = math.radians(target_deg)
    out = []
    cases = [(m, t) for m in metals for t in thicknesses]
    it_cases = progress(cases) if progress else cases
    for metal, t in it_cases:
        mat = get_material(metal)
        s0 = stroke_for_angle(target, mat, t, tl)
        s = s0
        hist: list[tuple[float, float]] = []
        res = None
        for it in range(1, max_iter + 1):
            res = bend_test(metal, t, s, tl, length)
            err = target_deg - res.final_angle_deg
            hist.append((s, res.final_angle_deg))
            if abs(err) < 0.25 * tol_deg:
                break
            if len(hist) >= 2 and abs(hist[-1][1] - hist[-2][1]) > 1e-6:
                slope = (hist[-1][0] - hist[-2][0]) / (hist[-1][1] - hist[-2][1])  # m per deg
            else:  # first step: the formula's local slope
                slope = (stroke_for_angle(target + 0.01, mat, t, tl) - s0) / math.degrees(0.01)
            s = s + slope * err
        if res is None or abs(target_deg - res.final_angle_deg) > tol_deg:
            raise SimulationError(f"calibration of {metal} {t * 1e3:g} mm did not converge within {max_iter} "
                                  f"test bends (last final angle {res.final_angle_deg:.2f} deg, target {target_deg})")
        ver = bend_test(metal, t, s if abs(target_deg - res.final_angle_deg) >= 0.25 * tol_deg else res.stroke_m,
                        tl, length)
        out.append(CalibrationEntry(metal=metal, thickness=t, stroke_m=ver.stroke_m, springback_deg=ver.springback_deg,
                                    verify_error_deg=ver.final_angle_deg - target_deg, iterations=len(hist),
                                    loaded_angle_deg=ver.loaded_angle_deg, final_angle_deg=ver.final_angle_deg,
                                    calibration_factor=calibration_factor(mat, t, tl)))
    return out
