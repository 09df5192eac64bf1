"""Projective (local-global) goal solver with a prefactored sparse system.

Each iteration: the *local* step projects every goal group onto its constraint set (one
vectorised call per goal type, :mod:`.goals`); the *global* step solves

    (K_FF + eps I) P_F = G_F p - K_FC P_C + eps P_F^(old)

for the free points, the same matrix for x, y and z, factorised once with SuperLU
(``scipy.sparse.linalg.splu``) and reused for every iteration; it is refactorised only when
the goal weights change (:meth:`ProjectiveSolver.set_weights`).  The tiny proximal term
``eps`` keeps the matrix definite when a point is touched by no absolute goal; it does not
move the fixed point.  For goals whose projection is a closest point the iteration never
increases the energy (Bouaziz et al. 2014, "Projective Dynamics", SIGGRAPH; ShapeOp); the
fold and flap goals have an energy of their own (:mod:`.goals`), for which the gradient
``2 (K P - G p)`` is still exactly the energy's, so the L-BFGS line search below keeps
every step descending.  Optional Anderson acceleration with the energy
safeguard of Peng et al. 2018 ("Anderson acceleration for geometry optimization and
physics simulation", SIGGRAPH) cuts the iteration count several-fold.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from twin.design.formfind.goals import jit
from twin.design.formfind.system import GoalSystem

__all__ = ["SolveResult", "StopRule", "ProjectiveSolver"]


@dataclass
class StopRule:
    """When a solve is converged.

    Attributes:
        move_tol: largest Jacobi move of any free point (m) — see :meth:`GoalSystem.move`.
        energy_rtol, window: or the energy's relative drop over ``window`` iterations is at
            most this (0: off) — the slow, soft modes of a large shell settle long after
            every residual that matters has.
        check: extra test on the points, e.g. residual thresholds (``None``: none).
        check_every: evaluate ``check`` every this many iterations (it may be costly).
        max_iter: iteration cap.
        max_seconds: wall-clock cap (s), ``None`` for none.
        early: run ``check`` (when due) also before equilibrium and stop as soon as it holds:
            the residual thresholds are met, the remaining energy drift is left unspent.
    """

    move_tol: float = 1e-5
    check: Callable[[np.ndarray], bool] | None = None
    check_every: int = 5
    max_iter: int = 2000
    max_seconds: float | None = None
    energy_rtol: float = 0.0
    window: int = 20
    early: bool = False
    _last: int = -(10**9)

    def done(self, it: int, mv: float, energies: list[float], x: np.ndarray) -> bool:
        """The common stop test of both solvers at iteration ``it`` with points ``x``.

        Default: settled, and then ``check`` holds.  With ``early``: ``check`` holds (tested
        every ``check_every`` iterations), or settled (whatever ``check`` says: the caller
        judges the thresholds then and may strengthen goals)."""
        settled = self.settled(it, mv, energies)
        if self.check is None:
            return settled
        if self.early:
            return settled or (self.due(it) and bool(self.check(x)))
        return settled and self.due(it) and bool(self.check(x))

    def settled(self, it: int, mv: float, energies: list[float]) -> bool:
        """Equilibrium: the Jacobi move is below ``move_tol``, or the energy fell by less than
        ``energy_rtol`` (relative) over the last ``window`` iterations."""
        if mv <= self.move_tol:
            return True
        if self.energy_rtol > 0 and len(energies) > self.window:
            e0, e1 = energies[-self.window - 1], energies[-1]
            return e0 - e1 <= self.energy_rtol * max(abs(e1), 1e-300)
        return False

    def due(self, it: int) -> bool:
        """Whether ``check`` may run at iteration ``it`` (at most every ``check_every``)."""
        if it - self._last >= self.check_every:
            self._last = it
            return True
        return False


@dataclass
class SolveResult:
    """Outcome of a solve: points ``P`` (N, 3), iterations, converged, wall seconds, history."""

    P: np.ndarray
    iterations: int
    converged: bool
    seconds: float
    energy: float
    max_move: float
    history: list[tuple[int, float, float]] = field(default_factory=list)  # (it, energy, move)
    factorisations: int = 0


def _first(K, q, S, Y, rho, order, alpha) -> None:
    """L-BFGS first loop (newest pair first), compiled or numpy; see :mod:`.kernels`."""
    if K is not None:
        K.lbfgs_first(q, S, Y, rho, order, alpha)
        return
    for i in order[::-1]:
        alpha[i] = rho[i] * float(np.dot(S[i], q))
        q -= alpha[i] * Y[i]


def _second(K, r, S, Y, rho, order, alpha) -> None:
    """L-BFGS second loop (oldest pair first)."""
    if K is not None:
        K.lbfgs_second(r, S, Y, rho, order, alpha)
        return
    for i in order:
        r += (alpha[i] - rho[i] * float(np.dot(Y[i], r))) * S[i]


class ProjectiveSolver:
    """Local-global solver for a :class:`GoalSystem`.

    Args:
        system: the assembled goals.
        method: ``"lbfgs"`` (default: quasi-Newton with the prefactored matrix as initial
            Hessian), ``"anderson"`` (local-global with Anderson acceleration) or ``"plain"``
            (the textbook local-global iteration).
        memory: L-BFGS memory / Anderson window.
        eps: proximal weight relative to the mean diagonal of ``K``.
    """

    METHODS = ("lbfgs", "anderson", "plain")
    #: the hard goals (sheet does not stretch, stays flat, inside its stock, on its support)
    HARD = ("isometry", "planarity", "edge_match", "slide", "inside", "flap_inside")
    #: a backtracking search that halves below this step gives up on the quasi-Newton
    #: direction: the memory is dropped and the search starts again along the plain
    #: metric's step ``-H0^-1 g`` (a descent direction whenever the gradient is the energy's,
    #: which every goal now guarantees, see :mod:`.goals`); if that fails too, its last step
    #: is taken and, with ``ls_reset``, the memory dropped.  The fast mode
    #: (``form_find(stop="residual")``) uses 1/16 with the reset, the settled mode 1e-4.
    ls_min_step = 1e-4
    ls_reset = False

    def __init__(self, system: GoalSystem, method: str = "lbfgs", memory: int = 8, eps: float = 1e-6,
                 anderson: int | None = None, h0_scale: float = 0.3) -> None:
        self.sys = system
        if anderson is not None:  # backwards-compatible spelling
            method, memory = ("anderson", anderson) if anderson > 0 else ("plain", 0)
        if method not in self.METHODS:
            raise ValueError(f"method {method!r} is not one of {self.METHODS}")
        if not 0.0 < h0_scale <= 1.0:
            raise ValueError(f"h0_scale {h0_scale!r} must be in (0, 1]")
        self.method = method
        self.memory = int(memory)
        self.anderson = self.memory if method == "anderson" else 0
        self.eps_rel = float(eps)
        self.h0_scale = float(h0_scale) if method == "lbfgs" else 1.0
        self.factorisations = 0
        self.restarts = 0  # line searches restarted along the plain step
        self._factorise()

    def _factorise(self) -> None:
        """Factorise the metric: ``K_FF + eps I`` (local-global), or for L-BFGS its initial
        Hessian ``H0``, ``K_FF`` with the :attr:`HARD` goals' weights times ``h0_scale``.

        Why softer: ``K`` holds every goal stiff in all directions of its operator, but a
        hard goal's energy is stiff only across its constraint set (a planar face may
        tilt, an isometric face may rotate, freely); along the set, where the soft goals
        (target, fold angles, fairness) move the shell, ``K`` overstates the curvature by
        ~w_hard / w_soft and every quasi-Newton step starts too short.  Measured on the
        canopy: 0.3 cuts the iterations to the residual thresholds by ~40 % at the same
        residuals; 0.1 overshoots across the sets (more line-search halvings)."""
        K = self.sys.K_FF
        nF = K.shape[0]
        d = self.sys.diag[self.sys.free]
        self.eps = self.eps_rel * (float(d.mean()) if d.size else 1.0)
        if nF == 0:
            self._lu = None
            return
        if self.h0_scale != 1.0:
            K = self.sys.scaled_K_FF({name: self.h0_scale for name in self.HARD})
        M = (K + self.eps * sp.identity(nF, format="csc")).tocsc()
        self._lu = spla.splu(M, permc_spec="COLAMD")
        self.factorisations += 1

    def set_weights(self, name: str, weights: np.ndarray | float, mask: np.ndarray | None = None) -> None:
        """Change the weights of every group called ``name`` (optionally only members ``mask``),
        then reassemble and refactorise."""
        for g in self.sys.groups:
            if g.name == name:
                if mask is None:
                    g.weight[:] = weights
                else:
                    g.weight[mask] = weights
        self.sys.assemble()
        self._factorise()

    # ------------------------------------------------------------------ one step
    def _global(self, P: np.ndarray, b: np.ndarray) -> np.ndarray:
        s = self.sys
        F = s.free
        rhs = b[F] + self.eps * P[F]
        if s.K_FC is not None:
            rhs = rhs - s.K_FC @ P[s.fixed]
        out = P.copy()
        if self._lu is not None:
            out[F] = self._lu.solve(np.ascontiguousarray(rhs))
        return out

    def _apply_Kinv(self, r: np.ndarray) -> np.ndarray:
        """``(H0 + eps I)^-1 r`` for ``r`` of shape (F, 3), with the cached factorisation
        (``H0 = K_FF`` unless ``h0_scale`` < 1, see :meth:`_factorise`)."""
        return self._lu.solve(np.ascontiguousarray(r))

    def solve(self, P0: np.ndarray, stop: StopRule | None = None) -> SolveResult:
        """Iterate from ``P0`` (N, 3) until ``stop`` says converged or a cap is hit."""
        if self.method == "lbfgs":
            return self._solve_lbfgs(P0, stop or StopRule())
        return self._solve_anderson(P0, stop or StopRule())

    def _solve_lbfgs(self, P0: np.ndarray, stop: StopRule) -> SolveResult:
        """L-BFGS on the projective energy with the prefactored goal matrix as initial Hessian.

        The energy ``E(P) = sum w ||A S P - p(P)||^2`` has the gradient ``2 (K P - G p(P))``
        (the gradient of a squared distance to a set is twice the offset to its projection;
        the goals with an energy of their own choose ``p`` so that it holds for them too,
        checked against finite differences in ``tests/design/test_formfind_goals.py``),
        so a step of length one along ``-K^-1 grad / 2`` *is* the local-global step (with
        ``h0_scale`` < 1 the start metric is softer on the hard goals, see
        :meth:`_factorise`); the two-loop recursion adds curvature learned from the last ``memory`` steps, which is
        what the plain iteration lacks in its slow, soft modes (Liu, Bouaziz & Kavan 2017,
        "Quasi-Newton methods for real-time simulation of hyperelastic materials", ACM TOG
        36(3)).  A backtracking Armijo line search keeps every step descending.
        """
        s = self.sys
        t0 = time.perf_counter()
        F = s.free
        x = np.array(P0, dtype=float, copy=True)
        if F.size == 0 or self._lu is None:
            return SolveResult(P=x, iterations=0, converged=True, seconds=0.0, energy=0.0, max_move=0.0)
        dF = s.diag[F]
        inv_d = (1.0 / np.where(dF > 0, dF, 1.0))[:, None]

        def evaluate(xx: np.ndarray):
            _, b, KP, E = s.state(xx)
            g = (KP - b)[F]  # half the gradient on the free points
            return E, g, b

        E, g, b = evaluate(x)
        mv = float(np.abs(g * inv_d).max())  # the Jacobi move, see GoalSystem.move
        hist = [(0, E, mv)]
        energies = [E]
        m = max(1, self.memory)
        n = g.size
        # curvature pairs in ring buffers; ``order``: their slots, oldest first
        S = np.zeros((m, n))
        Y = np.zeros((m, n))
        rho = np.zeros(m)
        alpha = np.zeros(m)
        order: list[int] = []
        K = jit()
        converged = False
        it = 0
        xF = x[F]
        while it < stop.max_iter:
            it += 1
            # two-loop recursion with the initial Hessian H0 (see _factorise)
            q = g.ravel().copy()
            o = np.array(order, dtype=np.int64)
            if len(o):
                _first(K, q, S, Y, rho, o, alpha)
            r = self._apply_Kinv(q.reshape(-1, 3)).ravel()
            if len(o):
                _second(K, r, S, Y, rho, o, alpha)
            d = -r
            gd = float(np.dot(g.ravel(), d))
            if not gd < 0:  # not a descent direction: restart from the plain step
                order.clear()
                d = -self._apply_Kinv(g).ravel()
                gd = float(np.dot(g.ravel(), d))
            d3 = d.reshape(-1, 3)
            step = 1.0
            while True:
                xnF = xF + step * d3
                xn = x.copy()
                xn[F] = xnF
                En, gn, bn = evaluate(xn)
                if En <= E + 1e-4 * 2.0 * step * gd:
                    break
                if step < self.ls_min_step:
                    if order:  # the curvature pairs misled it: search along the plain step
                        order.clear()
                        d = -self._apply_Kinv(g).ravel()
                        gd = float(np.dot(g.ravel(), d))
                        d3 = d.reshape(-1, 3)
                        step = 1.0
                        self.restarts += 1
                        continue
                    if self.ls_reset:
                        order.clear()
                    break
                step *= 0.5
            sv = (xnF - xF).ravel()
            yv = (gn - g).ravel()
            sy = float(np.dot(sv, yv))
            if sy > 1e-30:
                slot = len(order) if len(order) < m else order.pop(0)
                S[slot] = sv
                Y[slot] = yv
                rho[slot] = 1.0 / sy
                order.append(slot)
            x, xF, E, g = xn, xnF, En, gn
            mv = float(np.abs(g * inv_d).max())
            hist.append((it, E, mv))
            energies.append(E)
            if stop.done(it, mv, energies, x):
                converged = True
                break
            if stop.max_seconds is not None and time.perf_counter() - t0 > stop.max_seconds:
                break
        return SolveResult(P=x, iterations=it, converged=converged, seconds=time.perf_counter() - t0,
                           energy=E, max_move=mv, history=hist, factorisations=self.factorisations)

    def _solve_anderson(self, P0: np.ndarray, stop: StopRule) -> SolveResult:
        """Plain local-global iterations, optionally Anderson-accelerated (``anderson > 0``)."""
        s = self.sys
        t0 = time.perf_counter()
        F = s.free
        x = np.array(P0, dtype=float, copy=True)
        p, off = s.project_energy(x)
        b = s.rhs(p)
        E = s.energy(x, p, b, off)
        mv = float(np.abs(s.move(x, b)).max()) if F.size else 0.0
        hist = [(0, E, mv)]
        energies = [E]
        g = self._global(x, b)
        m = self.anderson
        dG: list[np.ndarray] = []
        dF: list[np.ndarray] = []
        g_prev = f_prev = None
        converged = False
        it = 0
        while it < stop.max_iter:
            it += 1
            # ---- candidate next point: plain step g, or its Anderson extrapolation
            gf = g[F].ravel()
            f = gf - x[F].ravel()
            cand = g
            if m > 0 and g_prev is not None:
                dG.append(gf - g_prev)
                dF.append(f - f_prev)
                if len(dG) > m:
                    dG.pop(0)
                    dF.pop(0)
                Fm = np.stack(dF, axis=1)
                try:
                    theta, *_ = np.linalg.lstsq(Fm, f, rcond=None)
                    xa = gf - np.stack(dG, axis=1) @ theta
                    cand = x.copy()
                    cand[F] = xa.reshape(-1, 3)
                except np.linalg.LinAlgError:
                    cand = g
            g_prev, f_prev = gf, f
            pc, oc = s.project_energy(cand)
            bc = s.rhs(pc)
            Ec = s.energy(cand, pc, bc, oc)
            if cand is not g and not (Ec <= E):  # safeguard: fall back to the plain step
                cand = g
                pc, oc = s.project_energy(cand)
                bc = s.rhs(pc)
                Ec = s.energy(cand, pc, bc, oc)
                dG.clear()
                dF.clear()
                g_prev = f_prev = None
            x, p, b, E = cand, pc, bc, Ec
            mv = float(np.abs(s.move(x, b)).max()) if F.size else 0.0
            hist.append((it, E, mv))
            energies.append(E)
            if stop.done(it, mv, energies, x):
                converged = True
                break
            if stop.max_seconds is not None and time.perf_counter() - t0 > stop.max_seconds:
                break
            g = self._global(x, b)
        return SolveResult(P=x, iterations=it, converged=converged, seconds=time.perf_counter() - t0,
                           energy=E, max_move=mv, history=hist, factorisations=self.factorisations)
