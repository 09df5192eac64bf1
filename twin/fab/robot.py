"""The robot's capabilities as fabrication planning uses them — the one place of the push capacity.

KUKA KR 6 R900 sixx (KR AGILUS), published data (KUKA *Specification KR AGILUS sixx*;
../shared/DESIGN.md): payload 6 kg, maximum reach 901 mm, pose repeatability +-0.03 mm;
joint origins (m) A1 z 0.400, A2 x 0.025, A3 x 0.455, A4 z 0.035, A5 x 0.420, A6 x 0.080;
limits (deg) A1 +-170, A2 -190..45, A3 -120..156, A4 +-185, A5 +-120, A6 +-350;
speeds (deg/s) 360, 300, 360, 381, 388, 615.

Pushing capacity (derived; a parameter)
---------------------------------------
KUKA publishes neither a pushing force nor motor torques for the AGILUS.  The figure here is
the *static TCP force within the joint torque limits the twin's MuJoCo model assumes*
(models/kuka_kr6_r900_sixx/README.md: 400 N m on A1-A3, 40 N m on A4-A6, gravity
compensated inside those limits), at the folding station, so fabrication planning and the
twin's rehearsal (``twin.sim.robot.Robot.push_capacity``) agree.

Statics.  The punch presses straight down at the die axis, the punch (on the flange axis)
vertical.  The force's line of action then passes through the wrist centre, so A4-A6 carry
no moment of it and A1 (vertical axis) none either; A2 and A3 carry ``F`` times their
horizontal distance to the die axis.  The die lies ``r_die = |(-0.05, -0.62)| = 0.622 m``
from A1 (the folding frame of :data:`twin.fab.motion.DEFAULT_CELL`), so A2's lever is
``r_die - x_A2 = 0.597 m`` and A3's about 0.23 m (A3 sits 0.455 m up the arm, raised ~36 deg).
Each joint also holds the arm's weight: at the folding pose (A2 ~ -36 deg, A3 ~ 98 deg) the
arm and end effector load A2 with ``tau_g = 78 N m`` (the model's link masses, README: upper
arm 10 kg with its centre ~0.18 m out, forearm + wrist + tool ~13 kg at ~0.45 m:
``(10 * 0.18 + 13 * 0.45) * 9.81 = 75 N m`` by hand) and A3 with ~3 N m.  So

    F_push = min over A2, A3 of (tau_max - tau_g) / lever = (400 - 78) / 0.597 = 539 N  (A2 decides).

tests/fab/test_fab_vs_twin.py checks this against ``Robot.push_capacity`` of the MuJoCo cell at
the folding pose (540 N there).

The assumption, stated: the controller may spend the joints' full torque (the model's
estimated limits, about 2.7 times what A2 needs to hold the stretched arm with 6 kg) on a
slow, seconds-long stroke.  What the payload rating alone *guarantees* is lower: A2 must at
least hold the stretched arm plus 6 kg at full reach, 146 N m with the model's masses, which
leaves ``(146 - 78) / 0.597 = 114 N`` at the die (:data:`RATED_PUSH_N`, ``--robot-capacity 114``
plans with it).  The research's KR AGILUS folded 0.5-1.5 mm sheet robotically (only 2 mm was
folded by hand), which points to the higher figure.  Replace :data:`KR6_TORQUE_LIMITS_NM` /
the result when the real cell's drive data are known; a fold needing more is *manual*.

KR 10 R1100 sixx: payload 10 kg, reach 1101 mm, A3 x 0.560, A5 x 0.515 (otherwise as KR 6);
the same torque limits, its longer, heavier arm loading A2 with ~103 N m at the folding pose
(the KR 6's 78 N m scaled by arm length 1.23 and mass 1.08): (400 - 103) / 0.597 = 497 N.
"""

from __future__ import annotations

import math

from twin.records.cell import cell_geometry
from twin.records.fab import RobotSpec

__all__ = ["KR6_TORQUE_LIMITS_NM", "R_DIE_M", "RATED_PUSH_N", "push_capacity_from_torques", "kr6_r900_sixx",
           "kr10_r1100_sixx", "ROBOTS", "get_robot"]

#: Joint torque limits (N m, A1..A6) the MuJoCo model assumes (models/kuka_kr6_r900_sixx/README.md).
KR6_TORQUE_LIMITS_NM = (400.0, 400.0, 400.0, 40.0, 40.0, 40.0)
#: Horizontal distance of the die axis from A1 (m): the folding station of the cell file
#: (scenes/fabrication_cell/cell.toml, :func:`twin.records.cell.cell_geometry`).
R_DIE_M = math.hypot(*cell_geometry().relative(cell_geometry().die_position)[:2])
_X_A2 = 0.025
#: Gravity torque on A2 (N m) of arm + end effector at the folding pose (module docstring).
_TAU_G_A2 = {"kr6": 78.0, "kr10": 103.0}
#: The payload-rating lower bound at the die (N): (146 - 78) N m / 0.597 m.
RATED_PUSH_N = (146.0 - 78.0) / (R_DIE_M - _X_A2)


def push_capacity_from_torques(torque_limit_Nm: float, gravity_torque_Nm: float, r_push_m: float = R_DIE_M,
                               x_a2: float = _X_A2) -> float:
    """Static vertical push (N) at horizontal distance ``r_push_m`` from A1 that A2 allows:
    ``(tau_max - tau_g) / (r_push - x_A2)`` (module docstring; A2 decides at the folding station)."""
    return (torque_limit_Nm - gravity_torque_Nm) / (r_push_m - x_a2)


_LIMITS_DEG = ((-170, 170), (-190, 45), (-120, 156), (-185, 185), (-120, 120), (-350, 350))
_SPEEDS_DEG = (360, 300, 360, 381, 388, 615)


def _spec(name: str, key: str, payload: float, reach: float, a3: float, a5: float, capacity: float | None) -> RobotSpec:
    derived = push_capacity_from_torques(KR6_TORQUE_LIMITS_NM[1], _TAU_G_A2[key])
    return RobotSpec(
        name=name,
        payload_kg=payload,
        reach_m=reach,
        push_capacity_N=capacity if capacity is not None else derived,
        joint_origins=(("A1", 0.0, 0.0, 0.400), ("A2", 0.025, 0.0, 0.0), ("A3", a3, 0.0, 0.0),
                       ("A4", 0.0, 0.0, 0.035), ("A5", a5, 0.0, 0.0), ("A6", 0.080, 0.0, 0.0)),
        joint_limits_rad=tuple((math.radians(lo), math.radians(hi)) for lo, hi in _LIMITS_DEG),
        joint_speed_rad_s=tuple(math.radians(v) for v in _SPEEDS_DEG),
        joint_torque_limits_Nm=KR6_TORQUE_LIMITS_NM,
        repeatability_m=3e-5,
        source=("KUKA Specification KR AGILUS sixx; push capacity: static force within the twin model's joint "
                "torque limits at the folding station (twin.fab.robot)" if capacity is None else
                "KUKA Specification KR AGILUS sixx; push capacity given by the user"),
    )


def kr6_r900_sixx(push_capacity_N: float | None = None) -> RobotSpec:
    """KR 6 R900 sixx; ``push_capacity_N`` overrides the derived 539 N."""
    return _spec("KR 6 R900 sixx", "kr6", 6.0, 0.901, 0.455, 0.420, push_capacity_N)


def kr10_r1100_sixx(push_capacity_N: float | None = None) -> RobotSpec:
    """KR 10 R1100 sixx; ``push_capacity_N`` overrides the derived 497 N."""
    return _spec("KR 10 R1100 sixx", "kr10", 10.0, 1.101, 0.560, 0.515, push_capacity_N)


ROBOTS = {"kr6_r900_sixx": kr6_r900_sixx, "kr10_r1100_sixx": kr10_r1100_sixx}


def get_robot(name: str = "kr6_r900_sixx", push_capacity_N: float | None = None) -> RobotSpec:
    """A robot by key; unknown keys raise :class:`twin.errors.ConfigError` listing the valid ones."""
    from twin.errors import ConfigError

    try:
        return ROBOTS[name](push_capacity_N)
    except KeyError:
        raise ConfigError(f"unknown robot {name!r}; valid robots are {', '.join(ROBOTS)}") from None
