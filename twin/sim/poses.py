"""Tool poses for the rehearsal: rotations, a down-pointing tool frame, IK with the checks.

:func:`_reach` solves the IK of a TCP pose and appends what stands in the way (unreachable,
joint limit, collision) to a list of reasons; the rehearsal steps (:mod:`twin.sim.rehearse`,
:mod:`twin.sim.rehearse_fold`) share it.  Positions m, angles rad, quaternions (w, x, y, z).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from twin.sim.rehearse import _Ctx

__all__ = ["_rz", "_quat_z", "_quat_mat", "_down_quat", "_seed", "_reach", "_yaw_candidates"]


def _rz(yaw: float) -> np.ndarray:
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _quat_z(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


def _quat_mat(q) -> np.ndarray:
    import mujoco

    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, np.asarray(q, float))
    return R.reshape(3, 3)


def _down_quat(phi: float) -> np.ndarray:
    """Quaternion of a tool frame pointing down (z = −world z) with x at world yaw ``phi``."""
    import mujoco

    c, s = math.cos(phi), math.sin(phi)
    R = np.array([[c, s, 0.0], [s, -c, 0.0], [0.0, 0.0, -1.0]])
    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, R.ravel())
    return q


def _seed(robot, p) -> np.ndarray:
    q = robot.home.copy()
    q[0] = -math.atan2(p[1], p[0])  # A1 turns about -z
    return q


def _reach(ctx: _Ctx, tcp: str, pos, quat, what: str, reasons: list, q0=None):
    """IK for ``tcp`` at the pose; appends reasons and returns q or None."""
    from twin.sim.ik import IKError

    r = ctx.robot
    r.set_tcp(tcp)
    try:
        q = r.ik(pos, quat, _seed(r, pos) if q0 is None else q0)
    except IKError as exc:
        reasons.append(f"unreachable: {what}: {exc}")
        return None
    lim = r.limit_violations(q)
    if lim:
        reasons.append(f"joint limit: {what}: {lim[0]}")
        return None
    hits = r.collisions(q)
    if hits:
        a, b, d = hits[0]
        reasons.append(f"collision: {what}: {a} with {b} ({-d * 1000:.1f} mm)")
    ctx.poses.append(q)
    return q


def _yaw_candidates(p) -> list[float]:
    """Tool yaws to try for a down-pointing side tool at ``p``: radial first, then turned."""
    phi = math.atan2(p[1], p[0])
    return [phi + d for d in (0.0, math.pi / 2, -math.pi / 2, math.pi, math.pi / 4, -math.pi / 4)]
