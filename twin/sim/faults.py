"""Faults injected into a rehearsal to test the rehearsal itself (``twin rehearse --inject``).

``pose-error=0.005`` (m, the located pose off by that much), ``weak-vacuum=0.3`` (vacuum
level 0..1), ``wrong-stroke=+0.002`` (m added to every fold's stroke), ``missing-piece`` (the
first rehearsed piece is not on the table), ``unreachable`` (the first rehearsed piece lies
at the table's far corner).  Each must be caught and named by :mod:`twin.sim.rehearse`.
"""

from __future__ import annotations

from dataclasses import dataclass

from twin.errors import ConfigError

__all__ = ["Faults", "parse_faults"]


@dataclass
class Faults:
    pose_error: float = 0.0
    weak_vacuum: float | None = None
    wrong_stroke: float = 0.0
    missing_piece: bool = False
    unreachable: bool = False
    given: tuple[str, ...] = ()


def parse_faults(items) -> Faults:
    """``["pose-error=0.005", "weak-vacuum=0.3", "wrong-stroke=+0.002", "missing-piece", "unreachable"]``."""
    f = Faults(given=tuple(items))
    for it in items:
        for part in str(it).split(","):
            part = part.strip()
            if not part:
                continue
            key, _, val = part.partition("=")
            try:
                if key == "pose-error":
                    f.pose_error = float(val)
                    ok = 0 <= f.pose_error <= 0.5
                elif key == "weak-vacuum":
                    f.weak_vacuum = float(val)
                    ok = 0 <= f.weak_vacuum <= 1
                elif key == "wrong-stroke":
                    f.wrong_stroke = float(val)
                    ok = abs(f.wrong_stroke) <= 0.02
                elif key in ("missing-piece", "unreachable") and not val:
                    setattr(f, key.replace("-", "_"), True)
                    ok = True
                else:
                    raise ValueError
            except ValueError:
                raise ConfigError(f"--inject {part!r}: unknown fault; valid: pose-error=M, weak-vacuum=LEVEL (0..1), "
                                  "wrong-stroke=+M, missing-piece, unreachable") from None
            if not ok:
                raise ConfigError(f"--inject {part!r}: value out of range (pose-error 0..0.5 m, weak-vacuum 0..1, "
                                  "wrong-stroke within ±0.02 m)")
    return f
