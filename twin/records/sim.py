"""Records of the MuJoCo twin: rehearsal verdicts per piece and fold (SI units, angles rad).

``REH/rehearsal.json`` is a :class:`Rehearsal`:
``{"schema": "twin.rehearsal/1", "pieces": [{"piece_id", "verdict": "ok"|"fail", "reasons",
"grip": {"held", "max_slip_m", ...}, "folds": [{"target_angle_rad", "achieved_angle_rad",
"error_deg", ...}], "min_clearance_m", ...}], "real_time_factor", ...}``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from twin.records._base import Record

__all__ = ["GripReport", "FoldReport", "PieceRehearsal", "Rehearsal", "VERDICTS"]

#: Verdicts of a rehearsed piece.
VERDICTS = ("ok", "fail")


@dataclass(frozen=True)
class GripReport(Record):
    """The grip of one piece.

    Attributes:
        held: the sheet stayed on the cup through the transport.
        max_slip_m: largest displacement of the grip point relative to the cup (m).
        vacuum_level: vacuum level used (1 = nominal).
        holding_force_N: the cup's holding force at that level (N).
        balance_utilisation: worst required/available of the closed-form balance with the
            safety factor (≤ 1 passes).
        mass_kg: the sheet's mass (kg).
    """

    SCHEMA = "twin.grip_report/1"

    held: bool
    max_slip_m: float
    vacuum_level: float = 1.0
    holding_force_N: float = 0.0
    balance_utilisation: float = 0.0
    mass_kg: float = 0.0


@dataclass(frozen=True)
class FoldReport(Record):
    """One rehearsed fold: target and achieved bend angles (rad), error (deg), stroke (m),
    simulated punch force (N), whether the robot can push it, and spring-back (rad)."""

    SCHEMA = "twin.fold_report/1"

    target_angle_rad: float
    achieved_angle_rad: float
    error_deg: float
    stroke_m: float = 0.0
    punch_force_N: float = 0.0
    robot_ok: bool = True
    loaded_angle_rad: float = 0.0
    springback_rad: float = 0.0


@dataclass(frozen=True)
class PieceRehearsal(Record):
    """The rehearsal of one piece: verdict and the reasons of a failure, in the order met."""

    SCHEMA = "twin.piece_rehearsal/1"

    piece_id: str
    verdict: str
    reasons: tuple[str, ...] = ()
    grip: GripReport | None = None
    folds: tuple[FoldReport, ...] = ()
    min_clearance_m: float | None = None
    notes: tuple[str, ...] = ()
    pictures: tuple[str, ...] = ()
    video: str | None = None
    #: the steps the plan leaves to the operator, each with the plan's reason (a fold fab
    #: planned manual: force per press beyond the robot, or by hand off the die); the verdict
    #: covers them too (a manual fold is pressed and measured in the twin all the same)
    manual: tuple[str, ...] = ()


@dataclass(frozen=True)
class Rehearsal(Record):
    """All rehearsed pieces of a plan; ``real_time_factor`` = simulated / wall-clock time of
    the physics (grip and fold simulations); ``faults`` as given with ``--inject``."""

    SCHEMA = "twin.rehearsal/1"

    pieces: tuple[PieceRehearsal, ...]
    real_time_factor: float
    plan: str = ""
    faults: tuple[str, ...] = ()
    seed: int = 0
    extra: dict = field(default_factory=dict)
