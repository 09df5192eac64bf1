"""Plain explicit dynamic relaxation for the same goals: the reference solver.

Particles with fictitious lumped masses move under the goal forces
``f = G p(P) - K P`` (minus the energy gradient of :class:`GoalSystem`, the same goals and
projections the projective solver uses) by explicit leapfrog steps with unit time step and
*kinetic damping*: every time the total kinetic energy passes a peak, all velocities are
reset to zero (Barnes 1999, "Form finding and analysis of tension structures by dynamic
relaxation", Int. J. Space Structures 14(2); Day 1965).  Masses follow Barnes' rule for
stability, ``m_i = s · sum_j |K_ij|`` (Gershgorin bound on the stiffness, safety ``s``), so no
linear system is ever solved — as in Kangaroo2's particle-spring solver.
"""

from __future__ import annotations

import time

import numpy as np

from twin.design.formfind.projective import SolveResult, StopRule
from twin.design.formfind.system import GoalSystem

__all__ = ["DynamicRelaxationSolver"]


class DynamicRelaxationSolver:
    """Explicit kinetic-damping dynamic relaxation on a :class:`GoalSystem`.

    Args:
        system: the assembled goals (anchored points do not move).
        mass_safety: ``s`` in ``m_i = s · sum_j |K_ij|``; 0.5 is stable for leapfrog with
            unit time step (``lambda_max(M^-1 K) <= 2 < 4``).
    """

    def __init__(self, system: GoalSystem, mass_safety: float = 0.5) -> None:
        self.sys = system
        r = system.rowabs[system.free]
        self.mass = np.maximum(mass_safety * r, 1e-300)[:, None]

    def solve(self, P0: np.ndarray, stop: StopRule | None = None) -> SolveResult:
        """Relax from ``P0`` (N, 3) until ``stop`` says converged or a cap is hit."""
        stop = stop or StopRule(max_iter=200000)
        s = self.sys
        F = s.free
        t0 = time.perf_counter()
        x = np.array(P0, dtype=float, copy=True)
        v = np.zeros((F.size, 3))
        ke_prev = 0.0
        it = 0
        converged = False
        p, b, KP, E = s.state(x)
        mv = float(np.abs(s.move_of(KP, b)).max()) if F.size else 0.0
        hist = [(0, E, mv)]
        energies = [E]
        while it < stop.max_iter:
            it += 1
            force = (b - KP)[F]
            v += force / self.mass
            ke = float(np.einsum("nd,nd,n->", v, v, self.mass[:, 0]))
            if ke < ke_prev:  # kinetic-energy peak passed: stop all particles
                v[:] = 0.0
                ke = 0.0
            ke_prev = ke
            x[F] += v
            p, b, KP, E = s.state(x)  # goal forces, Jacobi move and energy share one K x
            mv = float(np.abs(s.move_of(KP, b)).max()) if F.size else 0.0
            energies.append(E)
            if it % 10 == 0:
                hist.append((it, E, mv))
            if stop.done(it, mv, energies, x):
                converged = True
                break
            if stop.max_seconds is not None and it % 20 == 0 and time.perf_counter() - t0 > stop.max_seconds:
                break
        return SolveResult(P=x, iterations=it, converged=converged, seconds=time.perf_counter() - t0,
                           energy=E, max_move=mv, history=hist, factorisations=0)
