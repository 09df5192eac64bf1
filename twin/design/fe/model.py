"""A linear-elastic shell model: nodes, MITC4 quads with per-face material, supports,
loads and joint springs; sparse assembly and solution.

Units: m, N, Pa, kg.  DOFs are node-major ``(u, v, w, θx, θy, θz)`` in the global frame
(z up).  Gravity acts along −z with :data:`twin.constants.GRAVITY`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import scipy.sparse as sp
import scipy.sparse.linalg as spla

from twin.constants import GRAVITY
from twin.design.fe import mitc4
from twin.errors import EvaluationError

__all__ = ["ShellModel", "ShellSolution", "solve", "solve_cases"]

DOF = 6


@dataclass
class ShellModel:
    """Input of a shell analysis.

    Attributes:
        nodes: (n, 3) coordinates (m).
        quads: (m, 4) node indices, counter-clockwise.
        E, nu, t, rho, yield_strength: (m,) per-element Young's modulus (Pa), Poisson's
            ratio, thickness (m), density (kg/m³), yield strength (Pa).
        fixed: (n, 6) bool, True where a DOF is held (supports).
        nodal_loads: (n, 6) applied nodal forces/moments (N, N·m).
        pressure: (m,) pressure along each element's normal g3 (Pa; wind).
        area_load_z: (m,) vertical load per horizontal projected area (Pa, downwards
            positive; snow / live load).
        self_weight: include ρ·t·g per area, downwards.
        springs: (k, 2) node pairs joined by 6-DOF springs (bolted joints), with
            ``spring_stiffness`` (k, 6): translational (N/m) and rotational (N·m/rad).
        element_group: (m,) int label per element (e.g. the face/piece it belongs to).
        incompatible: membrane enriched with incompatible modes (QM6, see
            :func:`twin.design.fe.mitc4.stiffness`); False: plain MITC4 = OpenSees ShellMITC4.
        bending: ``"mitc4"`` or ``"dkq"`` (discrete Kirchhoff, :mod:`twin.design.fe.dkq`).
        membrane: ``"bilinear"``, ``"qm6"`` or ``"gq12"`` (:mod:`twin.design.fe.gq12`, with
            ``bending="dkq"`` = OpenSees ShellDKGQ); None: from ``incompatible``.  GQ12
            has no drilling penalty: a flat region whose drilling rotations are held
            nowhere (a flat plate on pins, no clamp, no fold, no joint spring) keeps the
            mode of equal drilling rotations — singular, harmless only while no load
            excites it (it carries no strain); hold θz at one node there.
    """

    nodes: np.ndarray
    quads: np.ndarray
    E: np.ndarray
    nu: np.ndarray
    t: np.ndarray
    rho: np.ndarray
    yield_strength: np.ndarray
    fixed: np.ndarray
    nodal_loads: np.ndarray | None = None
    pressure: np.ndarray | None = None
    area_load_z: np.ndarray | None = None
    self_weight: bool = True
    springs: np.ndarray | None = None
    spring_stiffness: np.ndarray | None = None
    element_group: np.ndarray | None = None
    incompatible: bool = False
    bending: str = "mitc4"
    membrane: str | None = None

    def __post_init__(self):
        self.nodes = np.asarray(self.nodes, float)
        self.quads = np.asarray(self.quads, int)
        m = len(self.quads)
        for name in ("E", "nu", "t", "rho", "yield_strength"):
            v = np.broadcast_to(np.asarray(getattr(self, name), float), (m,)).copy()
            setattr(self, name, v)
        self.fixed = np.asarray(self.fixed, bool)
        if self.fixed.shape != (len(self.nodes), DOF):
            raise EvaluationError(f"fixed must have shape ({len(self.nodes)}, 6), got {self.fixed.shape}")
        if not self.fixed.any():
            raise EvaluationError("shell model has no supports: at least one node must be held")
        if m == 0:
            raise EvaluationError("shell model has no elements")
        if np.any(self.t <= 0) or np.any(self.E <= 0):
            bad = int(np.flatnonzero((self.t <= 0) | (self.E <= 0))[0])
            raise EvaluationError(f"element {bad}: thickness {self.t[bad]!r} m and E {self.E[bad]!r} Pa must be > 0")

    @property
    def n_dof(self) -> int:
        return DOF * len(self.nodes)

    def element_dofs(self) -> np.ndarray:
        """(m, 24) global DOF indices of each element."""
        return (self.quads[:, :, None] * DOF + np.arange(DOF)[None, None, :]).reshape(len(self.quads), 24)

    def mass(self) -> float:
        """Total mass of the elements (kg)."""
        _, area, _ = mitc4.shape_area_weights(self.nodes[self.quads])
        return float(np.sum(area * self.t * self.rho))

    def load_vector(self, geometry: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None) -> np.ndarray:
        """(n_dof,) consistent load vector from self-weight, area loads, pressure and nodal loads.

        Args:
            geometry: :func:`twin.design.fe.mitc4.shape_area_weights` of the elements when
                already computed (the load cases of :func:`solve_cases` share it).
        """
        weights, _, normals = geometry if geometry is not None else mitc4.shape_area_weights(self.nodes[self.quads])
        f = np.zeros((len(self.nodes), DOF))
        per_area = np.zeros((len(self.quads), 3))
        if self.self_weight:
            per_area[:, 2] -= self.rho * self.t * GRAVITY
        if self.area_load_z is not None:
            # load per horizontal projected area → per surface area: × |n_z|
            per_area[:, 2] -= np.asarray(self.area_load_z, float) * np.abs(normals[:, 2])
        if self.pressure is not None:
            per_area += np.asarray(self.pressure, float)[:, None] * normals
        contrib = (weights[:, :, None] * per_area[:, None, :]).reshape(-1, 3)  # (m·4, 3)
        q = self.quads.reshape(-1)
        n = len(self.nodes)
        for k in range(3):
            f[:, k] = np.bincount(q, weights=contrib[:, k], minlength=n)
        if self.nodal_loads is not None:
            f += np.asarray(self.nodal_loads, float)
        return f.reshape(-1)

    def element_stiffness(self) -> np.ndarray:
        """(m, 24, 24) global-frame element stiffness matrices."""
        return mitc4.stiffness(self.nodes[self.quads], self.E, self.nu, self.t, incompatible=self.incompatible,
                               bending=self.bending, membrane=self.membrane)

    def stiffness_matrix(self, ke: np.ndarray | None = None) -> sp.csc_matrix:
        """Assembled global stiffness (n_dof, n_dof), sparse CSC."""
        ke = self.element_stiffness() if ke is None else ke
        dofs = self.element_dofs()
        rows = np.repeat(dofs, 24, axis=1).reshape(-1)
        cols = np.tile(dofs, (1, 24)).reshape(-1)
        data = ke.reshape(-1)
        if self.springs is not None and len(self.springs):
            s = np.asarray(self.springs, int)
            k = np.asarray(self.spring_stiffness, float)
            a = s[:, 0:1] * DOF + np.arange(DOF)
            b = s[:, 1:2] * DOF + np.arange(DOF)
            rows = np.concatenate([rows, a.ravel(), b.ravel(), a.ravel(), b.ravel()])
            cols = np.concatenate([cols, a.ravel(), b.ravel(), b.ravel(), a.ravel()])
            data = np.concatenate([data, k.ravel(), k.ravel(), -k.ravel(), -k.ravel()])
        return sp.csc_matrix((data, (rows, cols)), shape=(self.n_dof, self.n_dof))


@dataclass
class ShellSolution:
    """Result of :func:`solve`.

    Attributes:
        displacements: (n, 6) nodal displacements/rotations (m, rad).
        reactions: (n, 6) support reactions (N, N·m), zero at free DOFs.
        von_mises: (m,) larger surface von Mises stress at each element centre (Pa).
        utilisation: (m,) von_mises / yield_strength.
        mass: total mass (kg).
        load_total: (3,) sum of applied forces (N).
    """

    displacements: np.ndarray
    reactions: np.ndarray
    von_mises: np.ndarray
    utilisation: np.ndarray
    mass: float
    load_total: np.ndarray
    extra: dict = field(default_factory=dict)

    @property
    def deflection(self) -> np.ndarray:
        """(n,) magnitude of the nodal translation (m)."""
        return np.linalg.norm(self.displacements[:, :3], axis=1)

    @property
    def max_deflection(self) -> float:
        return float(self.deflection.max())


def _spd_solve(A: sp.spmatrix, b: np.ndarray) -> np.ndarray:
    """Solve the symmetric positive definite system A x = b.

    CHOLMOD's supernodal Cholesky (through cvxopt, a well-kept binding with wheels) is
    about 5x faster than SuperLU here; SuperLU in symmetric mode is the fallback.  A
    matrix that is not positive definite means the structure is a mechanism.
    """
    try:
        import cvxopt
        import cvxopt.cholmod
    except ImportError:  # pragma: no cover - cvxopt is a dependency
        try:
            lu = spla.splu(A.tocsc(), permc_spec="MMD_AT_PLUS_A", diag_pivot_thresh=0.0,
                           options={"SymmetricMode": True})
        except RuntimeError as exc:
            raise EvaluationError(f"shell model is a mechanism (singular stiffness: {exc}); check supports and joints") from None
        return lu.solve(np.asarray(b, float))
    C = A.tocoo()
    low = C.row >= C.col
    C = sp.coo_matrix((C.data[low], (C.row[low], C.col[low])), shape=A.shape)
    M = cvxopt.spmatrix(cvxopt.matrix(C.data), cvxopt.matrix(C.row.astype(np.int64)),
                        cvxopt.matrix(C.col.astype(np.int64)), A.shape)
    B = cvxopt.matrix(np.ascontiguousarray(b, dtype=float))
    try:
        F = cvxopt.cholmod.symbolic(M)
        cvxopt.cholmod.numeric(M, F)
    except ArithmeticError:
        raise EvaluationError("shell model is a mechanism (stiffness not positive definite); check supports and joints") from None
    cvxopt.cholmod.solve(F, B)
    return np.array(B).reshape(b.shape)


class _Pattern:
    """Where each element and spring stiffness entry goes in the lower triangle of the
    free-free stiffness (CSC order), and the CHOLMOD matrix and symbolic factor of that
    pattern.  Depends on the mesh topology, supports and springs only, so it is cached:
    repeated analyses of one mesh (load cases, thickness/material changes, sensitivity
    studies) skip the index work and the ordering.

    Built on node pairs rather than DOF pairs (36× fewer to sort): the distinct node pairs
    (I ≥ J) sorted by (J, I) give each 6 × 6 block its place in column-major order
    without sorting the entries themselves.
    """

    def __init__(self, model: "ShellModel"):
        import cvxopt
        import cvxopt.cholmod

        n = len(model.nodes)
        q = model.quads
        m = len(q)
        # element entries are (e, a, b, r, c) row-major over the 24 × 24; node pairs (a, b)
        Ia = np.repeat(q, 4, axis=1)  # (m, 16): row node of pair (a, b) = a*4 + b
        Ib = np.tile(q, (1, 4))
        spr = np.asarray(model.springs, np.int64).reshape(-1, 2) if model.springs is not None else np.zeros((0, 2), np.int64)
        sa, sb = spr[:, 0], spr[:, 1]
        # spring blocks (a, a), (b, b), (a, b), (b, a): their row/col nodes
        Sr = np.concatenate([sa, sb, sa, sb])
        Sc = np.concatenate([sa, sb, sb, sa])
        rn = np.concatenate([Ia.ravel(), Sr])
        cn = np.concatenate([Ib.ravel(), Sc])
        low = rn >= cn
        key = cn * n + rn
        uk, inv = np.unique(key[low], return_inverse=True)
        pI, pJ = uk % n, uk // n  # distinct lower node pairs, sorted by (J, I)
        npair = len(uk)
        # column-major position of (pair u, r, c) among all candidates: pairs of column node
        # J start at s_J (g_J of them); position = 36·s_J + c·6·g_J + 6·(u − s_J) + r
        g = np.bincount(pJ, minlength=n)
        start = np.concatenate([[0], np.cumsum(g)[:-1]])
        sJ, gJ = start[pJ], g[pJ]
        r = np.arange(6)
        pos = (36 * sJ[:, None, None] + 6 * gJ[:, None, None] * r[None, None, :]
               + 6 * (np.arange(npair) - sJ)[:, None, None] + r[None, :, None]).reshape(-1)  # (pair, r, c)
        rowdof = ((6 * pI)[:, None, None] + r[None, :, None] + 0 * r[None, None, :]).reshape(-1)
        coldof = ((6 * pJ)[:, None, None] + r[None, None, :] + 0 * r[None, :, None]).reshape(-1)
        fixed = model.fixed.reshape(-1)
        keep = ~fixed[rowdof] & ~fixed[coldof] & (rowdof >= coldof)
        kept_csc = np.zeros(36 * npair, bool)
        kept_csc[pos] = keep
        self.nnz = int(np.count_nonzero(kept_csc))
        slot = np.cumsum(kept_csc)[pos] - 1  # candidate → CSC slot (where kept)
        slot[~keep] = self.nnz  # a dummy slot past the end
        # element entries → slots: gather per node pair, then (e, a, b, r, c) → (e, a, r, b, c)
        pair_of = np.full(len(key), npair, np.int64)  # upper pairs → the all-dummy row
        pair_of[low] = inv.reshape(-1)
        slot36 = np.vstack([slot.reshape(npair, 36), np.full((1, 36), self.nnz)])
        self.slots = np.empty(576 * m + 6 * (len(key) - 16 * m), np.int64)
        np.copyto(self.slots[: 576 * m].reshape(m, 4, 6, 4, 6),
                  slot36[pair_of[: 16 * m]].reshape(m, 4, 4, 6, 6).transpose(0, 1, 3, 2, 4))
        # springs: diagonal entries r == c of their four blocks, (block, spring, d)
        self.slots[576 * m:] = slot36[pair_of[16 * m:]][:, 7 * r].reshape(-1)
        self.free = np.flatnonzero(~fixed)
        fidx = np.full(model.n_dof, -1, np.int64)
        fidx[self.free] = np.arange(len(self.free))
        rows = np.empty(self.nnz, np.int64)
        cols = np.empty(self.nnz, np.int64)
        rows[slot[keep]] = fidx[rowdof[keep]]
        cols[slot[keep]] = fidx[coldof[keep]]
        nf = len(self.free)
        self.M = cvxopt.spmatrix(cvxopt.matrix(np.ones(self.nnz)), cvxopt.matrix(rows), cvxopt.matrix(cols), (nf, nf))
        self.F = cvxopt.cholmod.symbolic(self.M)

    def factor_solve(self, data: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Solve K_ff x = b for the entries ``data`` (in :func:`_entry_data` order); b (n_free, k)."""
        import cvxopt
        import cvxopt.cholmod

        self.M.V = cvxopt.matrix(np.bincount(self.slots, weights=data, minlength=self.nnz + 1)[: self.nnz])
        try:
            cvxopt.cholmod.numeric(self.M, self.F)
        except ArithmeticError:
            raise EvaluationError("shell model is a mechanism (stiffness not positive definite); check supports and joints") from None
        B = cvxopt.matrix(np.ascontiguousarray(b, dtype=float))
        cvxopt.cholmod.solve(self.F, B)
        return np.array(B).reshape(b.shape)


def _entry_data(ke: np.ndarray, spring_stiffness: np.ndarray | None) -> np.ndarray:
    """Stiffness entries in :class:`_Pattern` order: the elements' (m, 24, 24) row-major,
    then per block (a, a), (b, b), (a, b), (b, a) the springs' 6 diagonal values (k, 6)."""
    if spring_stiffness is None or not len(spring_stiffness):
        return ke.reshape(-1)
    k = np.asarray(spring_stiffness, float).reshape(-1)
    return np.concatenate([ke.reshape(-1), k, k, -k, -k])


_PATTERNS: dict[bytes, _Pattern] = {}


def _pattern(model: "ShellModel") -> _Pattern:
    import hashlib

    h = hashlib.blake2b(digest_size=16)
    for arr in (np.asarray(model.quads, np.int64), model.fixed,
                np.asarray(model.springs if model.springs is not None else np.zeros((0, 2)), np.int64)):
        h.update(str(arr.shape).encode())
        h.update(np.ascontiguousarray(arr).tobytes())
    h.update(str(len(model.nodes)).encode())
    key = h.digest()
    pat = _PATTERNS.pop(key, None)
    if pat is None:
        pat = _Pattern(model)
    _PATTERNS[key] = pat  # most recent last
    while len(_PATTERNS) > 8:
        _PATTERNS.pop(next(iter(_PATTERNS)))
    return pat


def solve(model: ShellModel) -> ShellSolution:
    """Linear static solution of ``model`` (sparse Cholesky)."""
    return solve_cases(model, {"case": {}})["case"]


def solve_cases(model: ShellModel, cases: dict[str, dict], self_weight: bool | None = None) -> dict[str, ShellSolution]:
    """Solve several load cases with one factorisation.

    Args:
        model: the shell; its own loads are the base of every case.
        cases: name → overrides of the model's load fields (``nodal_loads``,
            ``pressure``, ``area_load_z``), e.g. ``{"snow": {"area_load_z": q}}``.
        self_weight: overrides ``model.self_weight`` for all cases when given.
    Returns:
        name → :class:`ShellSolution`.
    """
    import dataclasses

    try:
        import cvxopt  # noqa: F401
    except ImportError:  # pragma: no cover - cvxopt is a dependency
        return _solve_cases_scipy(model, cases, self_weight)
    ke, S = mitc4.stiffness(model.nodes[model.quads], model.E, model.nu, model.t, incompatible=model.incompatible,
                            bending=model.bending, membrane=model.membrane, centre=True)
    has_springs = model.springs is not None and len(model.springs)
    data = _entry_data(ke, model.spring_stiffness if has_springs else None)
    pat = _pattern(model)
    xyz = model.nodes[model.quads]
    geometry = mitc4.shape_area_weights(xyz)
    names = list(cases)
    F = np.empty((model.n_dof, len(names)))
    for c, name in enumerate(names):
        over = dict(cases[name]) | ({} if self_weight is None else {"self_weight": self_weight})
        m = dataclasses.replace(model, **over) if over else model
        F[:, c] = m.load_vector(geometry)
    U = np.zeros_like(F)
    U[pat.free] = pat.factor_solve(data, F[pat.free]).reshape(len(pat.free), len(names))
    if not np.all(np.isfinite(U)):
        raise EvaluationError("shell solution is not finite; the model is unstable (check supports and joints)")
    # K·u from the element matrices (and springs): the reactions at the held DOFs
    dofs = model.element_dofs()
    Ue = U[dofs]  # (m, 24, cases)
    KUe = ke @ Ue  # (m, 24, cases)
    KU = np.stack([np.bincount(dofs.reshape(-1), weights=KUe[:, :, c].reshape(-1), minlength=model.n_dof)
                   for c in range(len(names))], axis=1)
    if has_springs:
        k = np.asarray(model.spring_stiffness, float).reshape(-1)
        s = np.asarray(model.springs, int)
        a = (s[:, 0:1] * DOF + np.arange(DOF)).ravel()
        b = (s[:, 1:2] * DOF + np.arange(DOF)).ravel()
        d = k[:, None] * (U[a] - U[b])
        np.add.at(KU, a, d)
        np.add.at(KU, b, -d)
    NM = S @ Ue  # (m, 6, cases): centre resultants
    vm = mitc4.surface_von_mises(NM[:, :3], NM[:, 3:], model.t)  # (m, cases)
    mass = float(np.sum(geometry[1] * model.t * model.rho))
    fixed = model.fixed.reshape(-1)
    out = {}
    for c, name in enumerate(names):
        out[name] = ShellSolution(
            displacements=U[:, c].reshape(-1, DOF).copy(),
            reactions=np.where(fixed, KU[:, c] - F[:, c], 0.0).reshape(-1, DOF),
            von_mises=vm[:, c].copy(),
            utilisation=vm[:, c] / model.yield_strength,
            mass=mass,
            load_total=F[:, c].reshape(-1, DOF)[:, :3].sum(axis=0),
            extra={"N": NM[:, :3, c].copy(), "M": NM[:, 3:, c].copy()},
        )
    return out


def _solve_cases_scipy(model: ShellModel, cases: dict[str, dict], self_weight: bool | None = None) -> dict[str, ShellSolution]:
    """:func:`solve_cases` without cvxopt: SuperLU on the assembled matrix (slower)."""
    import dataclasses

    K = model.stiffness_matrix()
    fixed = model.fixed.reshape(-1)
    free = np.flatnonzero(~fixed)
    Kff = K[free][:, free]
    loads = {}
    for name, over in cases.items():
        m = dataclasses.replace(model, **over, **({} if self_weight is None else {"self_weight": self_weight}))
        loads[name] = m.load_vector()
    names = list(loads)
    U = _spd_solve(Kff, np.column_stack([loads[n][free] for n in names]))
    U = U.reshape(len(free), len(names))
    mass = model.mass()
    out = {}
    for k, name in enumerate(names):
        u = np.zeros(model.n_dof)
        u[free] = U[:, k]
        if not np.all(np.isfinite(u)):
            raise EvaluationError("shell solution is not finite; the model is unstable (check supports and joints)")
        f = loads[name]
        r = K @ u - f
        st = mitc4.centre_stresses(model.nodes[model.quads], u[model.element_dofs()], model.E, model.nu, model.t,
                                   bending=model.bending,
                                   membrane=mitc4._membrane_kind(model.membrane, model.incompatible))
        vm = st["von_mises"]
        out[name] = ShellSolution(
            displacements=u.reshape(-1, DOF),
            reactions=np.where(fixed, r, 0.0).reshape(-1, DOF),
            von_mises=vm,
            utilisation=vm / model.yield_strength,
            mass=mass,
            load_total=f.reshape(-1, DOF)[:, :3].sum(axis=0),
            extra={"N": st["N"], "M": st["M"]},
        )
    return out
