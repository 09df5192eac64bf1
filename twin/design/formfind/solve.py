"""Form-find a :class:`~.model.FormModel`: build goals, solve, escalate the stock limit, report.

Both solvers stop on the same test: the goals are in equilibrium (the largest Jacobi move
of any point is at most ``move_tol``, or the energy has stopped falling: ``energy_rtol``).
Converged means the residual thresholds then hold (max face non-planarity ≤
``planarity_tol``, every pattern point and flap corner inside its stock outline, no face's
flat pattern tangled: :func:`.residuals.tangled_faces`).  If a
settled solve leaves a piece outside its outline, the ``inside`` goals of that piece are
made ten times stronger; if a face is not planar enough, isometry and planarity three times
stronger; and the solve goes on (the projective solver then refactorises its matrix: the
only time it does), at most ``max_escalations`` times (5: vault3's settled solve needs 4,
each of the later ones a few pieces and 7-35 iterations).  A piece whose pattern has every
point inside but a cut edge across its outline's notch (a reflex corner inside the pattern,
which no vertex goal sees) escalates too: its solver region loses the notch's side
(:func:`_notch_cuts`), so the edge is pulled in past the corner.  With ``stall`` the fast mode also
escalates on a stall (:class:`StallWatch`) instead of waiting for the run to settle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from twin.design.formfind.dynamic_relaxation import DynamicRelaxationSolver
from twin.design.formfind.model import Built, FormModel, build
from twin.design.formfind.projective import ProjectiveSolver, SolveResult, StopRule
from twin.design.formfind.residuals import (concave_pieces, exact_violations, fast_check, outside_distance,
                                            planarity, residuals, tangled_faces)
from twin.design.formfind.system import GoalSystem
from twin.errors import FormFindingError
from twin.stock.geometry import face_groups

if TYPE_CHECKING:
    from twin.records.formfind import FormFound

__all__ = ["FormResult", "form_find", "warm_kernels", "to_record", "StallWatch", "outside_distance", "SOLVERS", "STOPS"]

SOLVERS = ("projective", "dr")
STOPS = ("settled", "residual")


@dataclass
class FormResult:
    """A form-finding outcome.

    Attributes:
        built: the solver view of the model; ``P``: final points (N, 3), m.
        result: the last solver run; ``iterations``/``seconds``: over all runs.
        residuals: :func:`.residuals.residuals` of ``P``.
        converged: the stop test held at the end.
        escalations: times the stock-limit goals were strengthened; ``stalls``: of them,
            those the fast mode's stall test called early (:class:`StallWatch`).
    """

    built: Built
    P: np.ndarray
    result: SolveResult
    residuals: dict
    solver: str
    converged: bool
    iterations: int
    seconds: float
    escalations: int = 0
    stalls: int = 0

    @property
    def vertices(self) -> np.ndarray:
        """Relaxed 3D vertices (n, 3), m."""
        return self.P[: self.built.n3]


#: the fast mode's line search: (smallest step, drop the L-BFGS memory when it is reached);
#: see :attr:`ProjectiveSolver.ls_min_step`
FAST_LINE_SEARCH = (1.0 / 16.0, True)
#: a stall test for the fast mode (window in checks, shrink ratio), see :class:`StallWatch`;
#: opt-in (``form_find(..., stall=FAST_STALL)``): it saves iterations on stalled shells but
#: stops them less relaxed, and the generative loop's FE deflection moves with how relaxed
#: the form is (BENCHMARKS.md "Loop fidelity"), so the loop's fast mode does not use it
FAST_STALL = (8, 0.8)


#: whether this process has run the compiled kernels (:func:`warm_kernels`)
_WARM: dict[str, bool] = {}


def warm_kernels(model: FormModel) -> None:
    """Run ``model``'s goals, solver steps and residual tests once, untimed, the first time a
    process form-finds under a wall-clock budget (the models the mesh graph bridge makes all
    have the same goal types, so the same kernels; checking each model's would cost a build,
    ~4 ms, per budgeted solve).

    numba compiles the kernels (:mod:`.kernels`) on first use, or loads them from its cache:
    7.5-13 s CPU on a fresh clone, ~2 s with the cache written (BENCHMARKS.md "Form-finding").
    Inside a solve's ``max_seconds`` that first use stopped the form short (the first
    ``twin design layout`` of a clone, 5 s budget, did not converge), so the answer depended
    on the cache's state.  The throwaway solve has its own goals and closest-point history
    (:func:`.model.build`), so no later result depends on it."""
    from twin.design.formfind.goals import jit

    if _WARM.get("done") or jit() is None:
        return
    _WARM["done"] = True
    built = build(model)
    system = GoalSystem(len(built.P0), built.groups, fixed=built.fixed)
    P = ProjectiveSolver(system).solve(built.P0, StopRule(move_tol=0.0, max_iter=2)).P
    # the stop test's kernels: the residuals run them all (planarity, the vertex and polygon
    # tests, tangled patterns) but the distance outside, which needs points out: every pattern
    # point moved 1 m
    for Q in (P, P + np.where(np.arange(len(P))[:, None] >= built.n3, 1.0, 0.0)):
        outside_distance(built, Q, np.flatnonzero(~fast_check(built, Q)).tolist())
        residuals(built, Q, exact_boundary=True)


def form_find(model: FormModel, solver: str = "projective", planarity_tol: float = 0.5e-3,
              move_tol: float = 1e-5, energy_rtol: float = 1e-4, max_iter: int | None = None, max_seconds: float | None = None,
              method: str = "lbfgs", memory: int = 8, max_escalations: int = 5,
              exact_residuals: bool = True, stop: str = "settled", check_every: int = 5,
              stall: tuple[int, float] | None = None) -> FormResult:
    """Form-find ``model`` with ``solver`` (``"projective"`` or ``"dr"``).

    Args:
        planarity_tol: largest face non-planarity for convergence (m).
        move_tol: equilibrium tolerance (m), see :meth:`GoalSystem.move`; or
        energy_rtol: the energy fell by less than this (relative) over the last 20
            iterations (200 for DR, whose energy is not monotone); 0 turns it off.
        max_iter: iteration cap per run (default 3000 projective, 500000 DR).
        max_seconds: wall-clock cap over all runs (s).
        method: the projective solver's iteration (``"lbfgs"``, ``"anderson"``, ``"plain"``,
            see :class:`ProjectiveSolver`); ``memory`` its history length.
        stop: ``"settled"`` (default: iterate to equilibrium, then judge the thresholds) or
            ``"residual"`` (also test the thresholds every ``check_every`` iterations and
            stop as soon as they hold: the fast mode for the generative loop; the same
            thresholds, so ``converged`` means the same, only the unspent energy drift
            — target distance, fairness — differs).
        stall: a stall test for the fast mode, ``(checks, ratio)`` (:class:`StallWatch`,
            e.g. :data:`FAST_STALL`; default ``None``: off): a flat shell with the same pieces just outside, not getting in,
            ends the run early and escalates them then, instead of once the run settles.
    """
    if solver not in SOLVERS:
        raise FormFindingError(f"solver {solver!r} is not one of {', '.join(SOLVERS)}")
    if stop not in STOPS:
        raise FormFindingError(f"stop {stop!r} is not one of {', '.join(STOPS)}")
    if max_seconds is not None:
        warm_kernels(model)  # before the clock: compiling is no part of the budget
    t0 = time.perf_counter()
    built = build(model)
    system = GoalSystem(len(built.P0), built.groups, fixed=built.fixed)
    faces = [tuple(f) for f in model.faces]
    fgroups = face_groups(faces)

    concave = concave_pieces(built)

    watch: StallWatch | None = None  # the fast mode's, per run

    def ok(P: np.ndarray) -> bool:
        # cheap tests first; the exact polygon test (what the residuals report) gates the end:
        # the vertex test is exact for convex outlines, so only concave ones need it here
        if not planarity(P, faces, fgroups).max(initial=0.0) <= planarity_tol:
            if watch is not None:
                watch.update(None)
            return False
        out = np.flatnonzero(~fast_check(built, P)).tolist()
        if not out:
            if watch is not None:
                watch.update(None)
            # every cut inside: the form is done when no face's flat pattern is tangled either
            return not exact_violations(built, P, concave) and not tangled_faces(built, P).size
        # flat, some point outside: a stall (the same pieces, not getting in) ends the run
        # early, and the escalation below strengthens their stock limit (the polygon test
        # alone, an edge across a concave outline's notch, is no stall: the stronger
        # vertex goals would not move that edge)
        return watch is not None and watch.update(out, outside_distance(built, P, out))

    cap = max_iter or (3000 if solver == "projective" else 500000)
    eng = ProjectiveSolver(system, method=method, memory=memory) if solver == "projective" else DynamicRelaxationSolver(system)
    if solver == "projective" and stop == "residual":  # the fast mode gives up a failing line search early
        eng.ls_min_step, eng.ls_reset = FAST_LINE_SEARCH
    P = built.P0
    its = 0
    esc = 0
    stalls = 0
    while True:
        left = None if max_seconds is None else max(0.0, max_seconds - (time.perf_counter() - t0))
        # settle first (or, stop="residual", as soon as they hold); the residual thresholds
        # are judged when the run ends
        early = stop == "residual"
        watch = StallWatch(*stall) if early and stall and esc < max_escalations else None
        res = eng.solve(P, StopRule(move_tol=move_tol, check=ok if early else None, max_iter=max(1, cap - its),
                                    max_seconds=left, energy_rtol=energy_rtol, early=early,
                                    check_every=check_every, window=20 if solver == "projective" else 200))
        P = res.P
        its += res.iterations
        stalls += int(watch is not None and watch.stalled)
        inside = fast_check(built, P)
        vertices_in = bool(inside.all())
        inside[exact_violations(built, P, [k for k in concave if inside[k]])] = False
        flat = planarity(P, faces, fgroups).max(initial=0.0) <= planarity_tol
        # (flat with every vertex inside, only a concave outline's polygon test failing: a
        # cut edge across the outline's notch, which stronger vertex goals would not move;
        # the solver's region of such a piece loses the notch's side, see _notch_cuts)
        notched = _notch_cuts(built, P, np.flatnonzero(~inside)) if (
            flat and vertices_in and not inside.all() and esc < max_escalations) else set()
        if (inside.all() and flat) or (flat and vertices_in and not notched) or esc >= max_escalations or \
                its >= cap or (left is not None and left <= 0):
            break
        esc += 1
        _strengthen(built, system, set(np.flatnonzero(~inside).tolist()), sheet=not flat)
        if solver == "projective":
            eng._factorise()
        else:
            eng = DynamicRelaxationSolver(system)
    # converged: the solver stopped on its test (not a cap) and the thresholds hold, judged
    # with the exact polygon test whatever ``exact_residuals`` says
    conv = bool(res.converged and inside.all() and flat and not tangled_faces(built, P).size)
    return FormResult(built=built, P=P, result=res, residuals=residuals(built, P, exact_boundary=exact_residuals),
                      solver=solver, converged=conv, iterations=its, seconds=time.perf_counter() - t0,
                      escalations=esc, stalls=stalls)


class StallWatch:
    """The fast mode's stall test, fed at every residual check that finds the shell flat.

    A steep canopy's shell is often flat long before its last pieces are inside: 1-3 pieces
    sit 0.1-2 mm outside their outlines, held there by the sheet goals, for 200-300
    iterations until the run settles; one escalation then gets them in at once
    (BENCHMARKS.md, "Steep-web genomes").  Stalled: the last ``checks`` checks all found
    the shell flat with one piece outside in every one of them, and the smallest
    violation of the later half is at least ``ratio`` times the smallest of the earlier
    half (not getting in).  Iteration-based (the checks come every ``check_every``
    iterations), so deterministic.

    Args:
        checks: window length (checks); ``ratio``: the shrink that counts as progress.
    """

    def __init__(self, checks: int = 8, ratio: float = 0.8) -> None:
        self.checks = max(2, int(checks))
        self.ratio = float(ratio)
        self.hist: list[tuple[set, float]] = []
        self.stalled = False

    def update(self, outside: list[int] | None, distance: float = 0.0) -> bool:
        """One check: ``outside`` the pieces outside (``None``: the shell is not flat),
        ``distance`` their largest violation (m).  Returns whether the run has stalled."""
        if not outside:
            self.hist.clear()
            return False
        self.hist.append((set(outside), float(distance)))
        w = self.checks
        if len(self.hist) < w:
            return False
        win = self.hist[-w:]
        if not set.intersection(*(o for o, _ in win)):
            return False
        d = [x for _, x in win]
        self.stalled = min(d[w // 2:]) >= self.ratio * min(d[: w // 2])
        return self.stalled


def _notch_cuts(built: Built, P: np.ndarray, pieces) -> set[int]:
    """Cut a notch out of the solver's allowed region of each of ``pieces`` whose flat
    pattern at ``P`` (N, 3) holds a reflex corner of its stock outline: a cut edge runs across
    the notch although both its ends are inside, and the vertex goals cannot see it.  The
    region keeps the side of the line through the corner (moved the piece's safety margin
    inward) parallel to the pattern's boundary edge nearest the corner, the side the pattern
    lies on: the edge's ends are then outside the region and the inside goals pull the edge
    in past the corner (for a convex pattern the strip it loses is only as deep as the
    corner sat inside).  The pieces whose region changed; the stock outline the residuals
    test against stays as it was."""
    from shapely.geometry import Point, Polygon

    from twin.design.formfind.goals2d import Regions

    regs = built.regions
    polys = list(regs.polygons)
    changed: set[int] = set()
    for pc in (int(k) for k in pieces):
        cyc = built.boundary[pc]
        n = int(built.check_regions.n_reflex[pc])
        if len(cyc) < 3 or n == 0:
            continue
        B = P[cyc, :2]
        body = Polygon(B)
        if not body.is_valid:
            continue
        region = Polygon(polys[pc])
        margin = float(built.model.pieces[pc].margin)
        ab = np.roll(B, -1, axis=0) - B  # the pattern's boundary edges B[i] -> B[i + 1]
        ab2 = np.maximum(np.einsum("ij,ij->i", ab, ab), 1e-300)
        centroid = np.asarray(body.centroid.coords[0])
        L = 10.0 * (np.ptp(np.vstack([B, polys[pc]]), axis=0).max() + 1.0)
        for c in built.check_regions.reflex[pc, :n]:
            if not body.contains(Point(c)):
                continue
            t = np.clip(np.einsum("ij,ij->i", c - B, ab) / ab2, 0, 1)
            e = int(np.argmin(np.linalg.norm(B + t[:, None] * ab - c, axis=1)))
            u = ab[e] / np.linalg.norm(ab[e])
            inward = np.array([-u[1], u[0]])  # left of the edge; toward the pattern's centroid
            if np.dot(centroid - c, inward) < 0:
                inward = -inward
            o = c + margin * inward
            half = Polygon([o - L * u, o + L * u, o + L * u + L * inward, o - L * u + L * inward])
            cut = region.intersection(half)
            if cut.geom_type == "MultiPolygon":
                cut = max(cut.geoms, key=lambda g: g.intersection(body).area)
            if cut.geom_type != "Polygon" or cut.is_empty or cut.area < 0.5 * body.area:
                continue
            region = cut.simplify(0.0)
            changed.add(pc)
        if pc in changed:
            polys[pc] = np.asarray(region.exterior.coords)[:-1]
    if changed:
        new = Regions(polys)
        for g in built.groups:
            if getattr(g, "regions", None) is regs:
                g.regions = new
        built.regions = new
    return changed


def _strengthen(built: Built, system: GoalSystem, pieces: set[int], sheet: bool = False) -> None:
    """Ten times stronger stock-limit goals on ``pieces`` — and their faces' isometry with
    them: the sheet is as hard a limit as its stock, so the soft goals give way, not the
    metal (stock goals alone, ×100 after two escalations against isometry's 15, stretched a
    canopy piece's pattern 9.3 mm) — and with ``sheet`` three times stronger isometry and
    planarity everywhere; reassembles the system."""
    owner = np.zeros(len(built.P0), dtype=np.int64) - 1
    for k, pp in enumerate(built.piece_points):
        owner[np.asarray(pp)] = k
    for g in system.groups:
        if g.name in ("inside", "flap_inside") and pieces:
            m = np.isin(owner[g.idx[:, 0]], list(pieces))
            g.weight[m] *= 10.0
        if g.name == "isometry" and pieces:  # a face's last point is one of its pattern points
            g.weight[np.isin(owner[g.idx[:, -1]], list(pieces))] *= 10.0
        if sheet and g.name in ("isometry", "planarity"):
            g.weight *= 3.0
    system.assemble()


def to_record(res: FormResult, scene: str = "", keys: list[str] | None = None,
              piece_ids: list[str] | None = None) -> "FormFound":
    """The :class:`~twin.records.formfind.FormFound` record of a result.

    ``keys``/``piece_ids``: placement keys and stock ids per piece (default: the model's
    ``piece_id`` for both).
    """
    import shapely

    from twin.design.formfind.residuals import cut_polygons, flap_corners
    from twin.records.formfind import FormFound, FormFoundPiece

    b, P = res.built, res.P
    m = b.model
    # each piece's cut outline: its polygon (the largest part of a multi-polygon) without
    # holes, counter-clockwise, as coordinate rows (all pieces in one call each)
    cuts = [c if c.geom_type == "Polygon" else max(c.geoms, key=lambda g: g.area) for c in cut_polygons(b, P)]
    ring, which = shapely.get_coordinates(shapely.orient_polygons(shapely.polygons(shapely.get_exterior_ring(cuts))),
                                          return_index=True)
    ends = np.cumsum(np.bincount(which, minlength=len(cuts))).tolist()
    ring = ring.tolist()
    fp = np.asarray(m.face_piece)
    folds_by_piece: dict[int, list] = {}
    from twin.design.formfind.goals import signed_fold_angle

    if b.folds:  # all fold angles in one call
        fi4 = np.array([[f.i, f.j, f.a, f.b] for f in b.folds])
        ths = signed_fold_angle(P[fi4[:, 0]], P[fi4[:, 1]], P[fi4[:, 2]], P[fi4[:, 3]]).tolist()
        for f, th in zip(b.folds, ths):
            folds_by_piece.setdefault(f.piece, []).append((f, th))
    pv = b.point_vertex.tolist()
    key_pt = {(pc, pv[p - b.n3]): p for pc, pts in enumerate(b.piece_points) for p in pts}

    def r2(xy):
        return tuple((round(x, 7), round(y, 7)) for x, y in xy)

    PL = P.tolist()  # rounded point rows, each made once
    R2 = [(round(x, 7), round(y, 7)) for x, y, _ in PL]
    R3 = [(round(x, 7), round(y, 7), round(z, 7)) for x, y, z in PL[: b.n3]]
    flaps = [r2(c) for c in flap_corners(b, P).tolist()]  # piece by piece, in flap_edges order
    nflap = np.cumsum([0] + [len(lst) for lst in b.flap_edges]).tolist()
    faces_of = np.split(np.argsort(fp, kind="stable"), np.cumsum(np.bincount(fp, minlength=len(m.pieces)))[:-1])

    pieces = []
    for pc, ps in enumerate(m.pieces):
        fis = faces_of[pc].tolist()
        fl, kinds, angs = [], [], []
        for f, th in folds_by_piece.get(pc, []):
            a, c = key_pt[(pc, f.i)], key_pt[(pc, f.j)]
            fl.append((R2[a], R2[c]))
            # the kind the fold is bent to (what fabrication must make), the assigned one
            # where it is flat; a fold bent against its assignment is a m/v violation
            sign = np.sign(th) if abs(th) > 1e-9 else (f.sign or 1.0)
            kinds.append("mountain" if sign > 0 else "valley")
            angs.append(round(abs(th), 9))
        pieces.append(FormFoundPiece(
            piece_id=(piece_ids[pc] if piece_ids else ps.piece_id),
            key=(keys[pc] if keys else ps.piece_id),
            cut_outline=r2(ring[(ends[pc - 1] if pc else 0):ends[pc] - 1]),
            fold_lines=tuple(fl), fold_kinds=tuple(kinds), fold_angles=tuple(angs),
            faces_3d=tuple(tuple(R3[v] for v in m.faces[fi]) for fi in fis),
            faces_2d=tuple(tuple(R2[v] for v in b.face_pat[fi]) for fi in fis),
            flaps=tuple(flaps[nflap[pc]:nflap[pc + 1]]),
        ))
    resid = {k: v for k, v in res.residuals.items()}
    return FormFound(
        residuals=resid, pieces=tuple(pieces),
        vertices=tuple(R3),
        faces=tuple(tuple(int(v) for v in f) for f in m.faces),
        face_piece=tuple(int(x) for x in fp), anchors=tuple(int(x) for x in b.fixed),
        supports=tuple(sorted(set(int(x) for x in b.fixed) | set(int(v) for v in m.slides))),
        scene=scene, solver=res.solver, converged=bool(res.converged), iterations=int(res.iterations),
        seconds=float(res.seconds), stats={"escalations": res.escalations,
                                           "factorisations": res.result.factorisations})
