"""The assembled goal system shared by the projective and the dynamic-relaxation solvers.

For points ``P`` (shape ``(N, 3)``, m) and goal groups (:mod:`.goals`) the total energy is

    E(P) = sum_m w_m || A_m S_m P - p_m(P) ||^2 + sum_groups offset(P) .

The offsets are zero for goals whose ``p`` is a closest point of their constraint set; a
goal with an energy of its own (the fold goals) reports how much that exceeds the first
sum, so that ``2 (K P - G p)`` is exactly the energy's gradient for every goal.

With the projections ``p`` held fixed it is quadratic: ``E = tr(P^T K P) - 2 tr(P^T b) + c``
with the constant sparse ``K = sum w S^T A^T A S`` (``(N, N)``, the same for x, y and z)
and ``b = G p`` where ``G = [S^T A^T w]`` (``(N, sum g r)``) scatters all projections at once.
Anchored points are held exactly: they are removed from the unknowns (Dirichlet), never
pulled by a stiff spring.
"""

from __future__ import annotations

import numpy as np
import scipy.sparse as sp

from twin.design.formfind.goals import GoalGroup
from twin.errors import FormFindingError

__all__ = ["GoalSystem"]


class GoalSystem:
    """Goals on ``n_points`` points, with ``fixed`` point indices held exactly.

    Attributes:
        K: ``(N, N)`` CSR goal matrix.
        G: ``(N, M)`` CSR scatter matrix of all projections (M = total projection rows).
        free: ``(F,)`` indices of the points that move; ``fixed``: ``(C,)`` those that do not.
    """

    def __init__(self, n_points: int, groups: list[GoalGroup], fixed: np.ndarray | None = None) -> None:
        self.n = int(n_points)
        self.groups = [g for g in groups if g.size > 0]
        for g in self.groups:
            if g.idx.min() < 0 or g.idx.max() >= self.n:
                raise FormFindingError(
                    f"goal {g.name}: point index out of range 0..{self.n - 1} "
                    f"(got {int(g.idx.min())}..{int(g.idx.max())})")
            if not np.all(np.isfinite(g.weight)) or np.any(g.weight < 0):
                raise FormFindingError(f"goal {g.name}: weights must be finite and >= 0")
        fixed = np.unique(np.asarray([] if fixed is None else fixed, dtype=np.int64))
        self.fixed = fixed
        mask = np.ones(self.n, dtype=bool)
        mask[fixed] = False
        self.free = np.flatnonzero(mask)
        self.assemble()

    # ------------------------------------------------------------------ assembly
    def assemble(self) -> None:
        """(Re)build ``K`` and ``G`` from the groups' current weights."""
        rows, cols, vals = [], [], []
        grows, gcols, gvals = [], [], []
        offset = 0
        self._slices = []
        for g in self.groups:
            A = g.operator()  # (m, r, k)
            m, r, k = A.shape
            w = g.weight
            AtA = np.einsum("mrk,mrl->mkl", A, A) * w[:, None, None]
            rows.append(np.repeat(g.idx[:, :, None], k, axis=2).ravel())
            cols.append(np.repeat(g.idx[:, None, :], k, axis=1).ravel())
            vals.append(AtA.ravel())
            # G[idx[m, c], offset + m*r + rr] = w_m A[m, rr, c]
            grows.append(np.repeat(g.idx[:, None, :], r, axis=1).ravel())
            gcols.append(np.repeat((offset + np.arange(m * r).reshape(m, r))[:, :, None], k, axis=2).ravel())
            gvals.append((A * w[:, None, None]).ravel())
            self._slices.append(slice(offset, offset + m * r))
            offset += m * r
        self.m_rows = offset
        if rows:
            K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                              shape=(self.n, self.n)).tocsr()
            G = sp.coo_matrix((np.concatenate(gvals), (np.concatenate(grows), np.concatenate(gcols))),
                              shape=(self.n, offset)).tocsr()
        else:
            K = sp.csr_matrix((self.n, self.n))
            G = sp.csr_matrix((self.n, 0))
        K.sum_duplicates()
        self.K = K
        self.G = G
        self.diag = np.asarray(K.diagonal()).copy()
        self.rowabs = np.asarray(abs(K).sum(axis=1)).ravel()
        # column weights of G squared norms: sum w ||p||^2 needs per-row weights
        wrow = np.zeros(offset)
        for g, s in zip(self.groups, self._slices):
            wrow[s] = np.repeat(g.weight, g.operator().shape[1])
        self.wrow = wrow
        F, C = self.free, self.fixed
        self.K_FF = K[F][:, F].tocsc()
        self.K_FC = K[F][:, C] if len(C) else None
        self._assembled = (rows, cols, vals)

    def scaled_K_FF(self, scale: dict[str, float]) -> sp.csc_matrix:
        """``K_FF`` with the groups named in ``scale`` weighted by that factor, (F, F) CSC.

        The projective solver's quasi-Newton metric (:class:`~.projective.ProjectiveSolver`,
        ``h0_scale``); the energy, gradient and ``K`` itself stay as assembled."""
        rows, cols, vals = self._assembled
        if not rows:
            return self.K_FF
        vals = [v * float(scale.get(g.name, 1.0)) for g, v in zip(self.groups, vals)]
        K = sp.coo_matrix((np.concatenate(vals), (np.concatenate(rows), np.concatenate(cols))),
                          shape=(self.n, self.n)).tocsr()
        K.sum_duplicates()
        F = self.free
        return K[F][:, F].tocsc()

    # ------------------------------------------------------------------ evaluation
    def project_energy(self, P: np.ndarray) -> tuple[np.ndarray, float]:
        """All projections stacked, shape ``(M, 3)``, and the sum of the groups' energy
        offsets (:meth:`GoalGroup.project_energy`; 0 where every projection is a closest point)."""
        if not self.groups:
            return np.zeros((0, 3)), 0.0
        parts, off = [], 0.0
        for g in self.groups:
            q, o = g.project_energy(P)
            parts.append(q.reshape(-1, 3))
            off += o
        return np.concatenate(parts, axis=0), off

    def project(self, P: np.ndarray) -> np.ndarray:
        """All projections stacked, shape ``(M, 3)`` (:meth:`project_energy` without the offsets)."""
        return self.project_energy(P)[0]

    def rhs(self, p: np.ndarray) -> np.ndarray:
        """``b = G p``, shape ``(N, 3)``."""
        return self.G @ p

    def energy(self, P: np.ndarray, p: np.ndarray, b: np.ndarray | None = None, offset: float = 0.0) -> float:
        """``sum w ||A S P - p||^2`` (m^2 · weight) plus ``offset``, the goals' own energy
        offsets that :meth:`project_energy` returned with ``p``."""
        return self._energy(P, p, self.rhs(p) if b is None else b, self.K @ P, offset)

    def _energy(self, P: np.ndarray, p: np.ndarray, b: np.ndarray, KP: np.ndarray, offset: float) -> float:
        """The energy from ``b = G p`` and ``K P`` already at hand."""
        return float(np.einsum("nd,nd->", P, KP) - 2.0 * np.einsum("nd,nd->", P, b)
                     + np.einsum("m,md,md->", self.wrow, p, p)) + offset

    def state(self, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """Projections ``p`` (M, 3), ``b = G p`` (N, 3), ``K P`` (N, 3) and the energy at ``P``:
        what both solvers need per iteration, with one product by ``K``."""
        p, off = self.project_energy(P)
        b = self.G @ p
        KP = self.K @ P
        return p, b, KP, self._energy(P, p, b, KP, off)

    def move_of(self, KP: np.ndarray, b: np.ndarray) -> np.ndarray:
        """:meth:`move` from a known ``K P``."""
        F = self.free
        d = self.diag[F]
        return (b - KP)[F] / np.where(d > 0, d, 1.0)[:, None]

    def move(self, P: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Jacobi move ``(b - K P) / diag(K)`` of the free points, shape ``(F, 3)`` (m).

        How far each point would go if it alone satisfied all its goals: the common
        convergence measure of both solvers.
        """
        F = self.free
        r = (b - self.K @ P)[F]
        d = self.diag[F]
        return r / np.where(d > 0, d, 1.0)[:, None]

    def group_residuals(self, P: np.ndarray) -> dict[str, float]:
        """Largest per-member goal distance (m) of each group, by name."""
        out: dict[str, float] = {}
        for g in self.groups:
            r = g.residual(P)
            out[g.name] = max(out.get(g.name, 0.0), float(r.max()) if r.size else 0.0)
        return out
