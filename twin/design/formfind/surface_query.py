"""Closest-point queries on a NURBS target surface (for the pull-to-surface goal).

:class:`SurfaceProjector` answers ``closest_point(points (n, 3)) -> (points (n, 3), unit
normals (n, 3))`` by Gauss-Newton on ``|S(u, v) - x|^2`` over the normalised parameters
``(u, v) in [0, 1]^2`` (clamped at the surface's edges), started from the nearest sample of
a parameter grid (k-d tree) and, on repeated queries of the same point set, warm-started
from the previous answer — form-finding asks once per iteration for points that move
little, so two steps per call suffice.
"""

from __future__ import annotations

import numpy as np
from scipy.spatial import cKDTree

__all__ = ["SurfaceProjector"]


def _kernels():
    from twin.design.formfind.goals import jit

    return jit()


class SurfaceProjector:
    """Closest points on ``surface`` (a :class:`twin.design.surface.NurbsSurface`).

    Args:
        surface: anything with ``derivatives(u, v) -> {"S", "Su", "Sv", ...}`` on [0, 1]^2.
        grid: samples per parameter direction of the start grid.
        steps: most Gauss-Newton steps per warm-started call (cold calls take ``4 * steps``);
            a call stops early once no parameter moves more than ``tol`` — the answer must
            not depend on the call history, or the solver's line search sees a noisy energy.
    """

    def __init__(self, surface, grid: int = 64, steps: int = 3, tol: float = 1e-8, table: int = 257) -> None:
        self.surface = surface
        t = np.linspace(0.0, 1.0, grid)
        U, V = np.meshgrid(t, t, indexing="ij")
        self._uv = np.stack([U.ravel(), V.ravel()], axis=1)
        self._tree = cKDTree(surface.derivatives(U.ravel(), V.ravel())["S"])
        # point and first derivatives tabulated once on a fine grid, bilinearly interpolated
        # (error ~ h^2 |S''| / 8: a few µm for 257 samples on a few-metre surface)
        self.table = int(table)
        if self.table > 1:
            tt = np.linspace(0.0, 1.0, self.table)
            TU, TV = np.meshgrid(tt, tt, indexing="ij")
            d = surface.derivatives(TU, TV)
            self._tab = np.concatenate([d["S"], d["Su"], d["Sv"]], axis=-1)  # (T, T, 9)
        self.steps = int(steps)
        self.tol = float(tol)
        self._last: np.ndarray | None = None

    def parameters(self, x: np.ndarray, exact: bool = False) -> np.ndarray:
        """Parameters ``(u, v)`` (n, 2) of the closest points of ``x`` (n, 3)."""
        x = np.asarray(x, dtype=float)
        warm = self._last is not None and len(self._last) == len(x) and not exact
        if warm:
            uv = self._last.copy()
            steps = self.steps
        else:
            _, k = self._tree.query(x)
            uv = self._uv[k].copy()
            steps = 4 * self.steps if not exact else 20
        K = _kernels() if self.table > 1 else None
        if K is not None:  # compiled: each point stops on its own once it moves <= tol
            K.surface_gn(np.ascontiguousarray(x), uv, self._tab, steps, self.tol)
            self._last = uv
            return uv
        for _ in range(steps):
            S, Su, Sv = self._eval(uv)
            r = x - S
            a = np.sum(Su * Su, 1)
            b = np.sum(Su * Sv, 1)
            c = np.sum(Sv * Sv, 1)
            gu = np.sum(Su * r, 1)
            gv = np.sum(Sv * r, 1)
            det = a * c - b * b
            det = np.where(np.abs(det) > 1e-300, det, 1e-300)
            du = (c * gu - b * gv) / det
            dv = (a * gv - b * gu) / det
            # projected Newton at the edges, as the compiled kernel (kernels.surface_gn)
            u0, v0 = uv[:, 0], uv[:, 1]
            hold_u = ((u0 <= 0.0) & (du < 0.0)) | ((u0 >= 1.0) & (du > 0.0))
            hold_v = ((v0 <= 0.0) & (dv < 0.0)) | ((v0 >= 1.0) & (dv > 0.0))
            only_u, only_v = hold_u & ~hold_v, hold_v & ~hold_u
            du, dv = (np.where(hold_u, 0.0, np.where(only_v, gu / np.where(a > 1e-300, a, np.inf), du)),
                      np.where(hold_v, 0.0, np.where(only_u, gv / np.where(c > 1e-300, c, np.inf), dv)))
            new_u = np.clip(uv[:, 0] + du, 0.0, 1.0)
            new_v = np.clip(uv[:, 1] + dv, 0.0, 1.0)
            moved = max(float(np.abs(new_u - uv[:, 0]).max()), float(np.abs(new_v - uv[:, 1]).max()))
            uv[:, 0], uv[:, 1] = new_u, new_v
            if moved <= self.tol:
                break
        self._last = uv
        return uv

    def fresh(self) -> "SurfaceProjector":
        """A projector sharing this one's start grid and table but with no warm-start
        history (answers then depend only on the points asked, never on earlier calls)."""
        other = object.__new__(SurfaceProjector)
        other.__dict__.update(self.__dict__)
        other._last = None
        return other

    def _eval(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``S, Su, Sv`` at parameters (n, 2): from the table, or exactly without one."""
        if self.table <= 1:
            d = self.surface.derivatives(uv[:, 0], uv[:, 1])
            return d["S"], d["Su"], d["Sv"]
        m = self.table - 1
        fu, fv = uv[:, 0] * m, uv[:, 1] * m
        i = np.minimum(fu.astype(np.int64), m - 1)
        j = np.minimum(fv.astype(np.int64), m - 1)
        a, b = (fu - i)[:, None], (fv - j)[:, None]
        T = self._tab
        val = ((1 - a) * (1 - b) * T[i, j] + a * (1 - b) * T[i + 1, j]
               + (1 - a) * b * T[i, j + 1] + a * b * T[i + 1, j + 1])
        return val[:, 0:3], val[:, 3:6], val[:, 6:9]

    def __call__(self, x: np.ndarray, exact: bool = False) -> tuple[np.ndarray, np.ndarray]:
        """Closest points and unit normals (n, 3) each."""
        uv = self.parameters(x, exact=exact)
        K = _kernels() if self.table > 1 else None
        if K is not None:
            return K.surface_eval(uv, self._tab)
        S, Su, Sv = self._eval(uv)
        n = np.cross(Su, Sv)
        n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        return S, n

    closest_point = __call__
