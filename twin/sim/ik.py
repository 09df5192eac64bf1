"""Inverse kinematics: damped least squares on MuJoCo site Jacobians, inside joint limits.

Own code rather than mink: the robot is one serial 6-axis chain with one target frame,
where a 60-line DLS loop with step clamping, limit clamping and restarts is exact enough
(1e-5 m, 1e-4 rad), dependency-free and deterministic; mink (QP over many tasks) would
add a solver dependency for no gain here.

Method (Wampler 1986; Buss, "Introduction to inverse kinematics with Jacobian transpose,
pseudoinverse and damped least squares methods", 2004): error e = [p* - p; log(q* q^-1)],
step dq = J^T (J J^T + λ² I)^-1 e with the orientation rows weighted by ``rot_weight``
(m/rad), λ adaptive (small near the solution), steps clamped to 0.2 rad, q clamped to
the limits after every step; restarts from the seeds given when an attempt stalls.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twin.errors import SimulationError

__all__ = ["IKError", "IKResult", "solve_ik", "quat_error"]


class IKError(SimulationError):
    """No joint configuration inside the limits reaches the target (unreachable pose)."""


@dataclass(frozen=True)
class IKResult:
    """Outcome of :func:`solve_ik`: ``q`` (6,) rad, position error (m), rotation error (rad)."""

    q: np.ndarray
    pos_err: float
    rot_err: float
    iterations: int
    converged: bool


def quat_error(q_target: np.ndarray, q_current: np.ndarray) -> np.ndarray:
    """Rotation vector (3,) rad, world frame, that turns ``q_current`` into ``q_target`` (wxyz)."""
    import mujoco

    res = np.zeros(3)
    # mju_subQuat: qb * quat(res) = qa, res in qb's local frame -> rotate to world
    mujoco.mju_subQuat(res, np.asarray(q_target, float), np.asarray(q_current, float))
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, np.asarray(q_current, float))
    return rot.reshape(3, 3) @ res


def solve_ik(model, data, site_id: int, qadr: np.ndarray, dofadr: np.ndarray, lower: np.ndarray,
             upper: np.ndarray, pos, quat=None, seeds=(), tol_pos: float = 1e-5, tol_rot: float = 1e-4,
             max_iter: int = 150, rot_weight: float = 0.3) -> IKResult:
    """Joint angles (rad) that put site ``site_id`` at ``pos`` (3,) m with orientation ``quat`` (4,) wxyz.

    ``data`` is a scratch :class:`mujoco.MjData` (its qpos is overwritten); ``qadr``/``dofadr``
    index the six robot joints in qpos/qvel; ``seeds`` are start configurations (n, 6),
    tried in order.  ``quat=None`` solves position only.  Returns the best attempt; check
    :attr:`IKResult.converged` (or use :meth:`twin.sim.robot.Robot.ik`, which raises).
    """
    import mujoco

    pos = np.asarray(pos, float).reshape(3)
    if quat is not None:
        quat = np.asarray(quat, float).reshape(4)
        n = np.linalg.norm(quat)
        if not np.isfinite(n) or n < 1e-9:
            raise IKError(f"target quaternion {quat.tolist()} is not a rotation (norm {n:.3g})")
        quat = quat / n
    if not np.all(np.isfinite(pos)):
        raise IKError(f"target position {pos.tolist()} is not finite")
    jacp = np.zeros((3, model.nv))
    jacr = np.zeros((3, model.nv))
    best: IKResult | None = None
    for seed in seeds:
        q = np.clip(np.asarray(seed, float).copy(), lower, upper)
        lam = 1e-2
        it = 0
        for it in range(1, max_iter + 1):
            data.qpos[qadr] = q
            mujoco.mj_kinematics(model, data)
            mujoco.mj_comPos(model, data)
            p = data.site_xpos[site_id]
            ep = pos - p
            if quat is not None:
                cur = np.zeros(4)
                mujoco.mju_mat2Quat(cur, data.site_xmat[site_id])
                er = quat_error(quat, cur)
            else:
                er = np.zeros(3)
            pe, re = float(np.linalg.norm(ep)), float(np.linalg.norm(er))
            if pe < tol_pos and re < tol_rot:
                break
            mujoco.mj_jacSite(model, data, jacp, jacr, site_id)
            if quat is not None:
                J = np.vstack([jacp[:, dofadr], rot_weight * jacr[:, dofadr]])
                e = np.concatenate([ep, rot_weight * er])
            else:
                J = jacp[:, dofadr]
                e = ep
            lam = 1e-4 if np.linalg.norm(e) < 1e-3 else 1e-2
            dq = J.T @ np.linalg.solve(J @ J.T + lam ** 2 * np.eye(J.shape[0]), e)
            m = np.max(np.abs(dq))
            if m > 0.2:
                dq *= 0.2 / m
            q = np.clip(q + dq, lower, upper)
        data.qpos[qadr] = q
        mujoco.mj_kinematics(model, data)
        p = data.site_xpos[site_id]
        pe = float(np.linalg.norm(pos - p))
        if quat is not None:
            cur = np.zeros(4)
            mujoco.mju_mat2Quat(cur, data.site_xmat[site_id])
            re = float(np.linalg.norm(quat_error(quat, cur)))
        else:
            re = 0.0
        res = IKResult(q=q.copy(), pos_err=pe, rot_err=re, iterations=it,
                       converged=bool(pe < tol_pos * 10 and re < tol_rot * 10))
        if best is None or (res.converged and not best.converged) or (
                res.converged == best.converged and pe + re < best.pos_err + best.rot_err):
            best = res
        if res.converged:
            break
    if best is None:
        raise IKError("no IK seed given")
    return best
