"""The vacuum grip's force balance: the one check the motion plan (twin.fab.motion) and the
twin's grip rehearsal (twin.sim.grip) both apply.

For a cup on top of a horizontal sheet of mass m carried with peak vertical acceleration
a_z (up positive) and horizontal acceleration a_h (Schmalz, *Vacuum Technology* catalogue,
load cases I and II; safety factor S, 2 for horizontal handling), holding force F_h
(:meth:`twin.records.cell.CellGeometry.holding_force`):

* pull-off:  F_h ≥ S · m (g + a_z)
* slip:      μ (F_h − m (g + a_z)) ≥ S · m · a_h           (μ = 0.5, NBR cup on dry sheet)
* peel:      (F_h − m (g + a_z)) · r_cup ≥ S · m (g + a_z) · d   (d = horizontal offset of the
                                                            centre of mass from the cup; the sheet
                                                            tips the cup about its rim)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from twin.constants import GRAVITY
from twin.records.cell import GRIP_SAFETY_FACTOR, cell_geometry

__all__ = ["CUP_FRICTION", "GripBalance", "force_balance"]

#: Friction coefficient cup/sheet, dry (Schmalz: 0.5 dry, 0.1-0.2 oily).
CUP_FRICTION = 0.5


@dataclass(frozen=True)
class GripBalance:
    """The force balance: ``held`` and the three utilisations (required / available; ≤ 1 holds)."""

    held: bool
    pull_off: float
    slip: float
    peel: float
    reasons: tuple[str, ...] = ()


def force_balance(mass: float, a_z: float, a_h: float, holding: float, com_offset: float = 0.0,
                  mu: float = CUP_FRICTION, safety: float = GRIP_SAFETY_FACTOR) -> GripBalance:
    """Check a grip (module docstring).  SI: kg, m/s², N, m."""
    w = mass * (GRAVITY + max(a_z, -GRAVITY))
    pull = safety * w / holding if holding > 0 else math.inf
    spare = holding - w
    slip = (safety * mass * a_h / (mu * spare)) if spare > 0 else (math.inf if a_h > 0 else (0.0 if spare == 0 else math.inf))
    peel = (safety * w * com_offset / (spare * cell_geometry().cup_diameter_m / 2) if spare > 0
            else (0.0 if com_offset == 0 else math.inf))
    reasons = []
    if pull > 1:
        reasons.append(f"grip drop: vacuum holds {holding:.1f} N < {safety:g} x {w:.1f} N (weight x (g + a_z) x S)")
    if slip > 1:
        reasons.append(f"grip slip: friction {mu:g} x {max(spare, 0):.1f} N < {safety:g} x {mass * a_h:.1f} N (m a_h x S)")
    if peel > 1:
        reasons.append(f"grip peel: centre of mass {com_offset * 1000:.0f} mm off the cup")
    return GripBalance(held=not reasons, pull_off=pull, slip=slip, peel=peel, reasons=tuple(reasons))
