"""Form-finding on cases with known answers; projective vs dynamic relaxation; determinism."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from twin.design.formfind.goals import signed_fold_angle
from twin.design.formfind.model import FormModel, PieceSpec, Weights, build
from twin.design.formfind.residuals import planarity
from twin.design.formfind.solve import form_find, to_record
from twin.design.formfind.synthetic import Cylinder, Sphere, corrugated_strips
from twin.errors import FormFindingError


def _plane(x):
    q = x.copy()
    q[:, 2] = 0.0
    n = np.zeros_like(x)
    n[:, 2] = 1.0
    return q, n


def _flat_patch(nx=4, ny=3, h=0.2, noise=0.0, seed=0):
    """A flat grid of quads, two faces per piece (one fold at 0°), one side anchored."""
    rng = np.random.default_rng(seed)
    xs, ys = np.arange(nx + 1) * h, np.arange(ny + 1) * h
    V = np.array([(x, y, 0.0) for y in ys for x in xs])

    def vid(i, j):
        return j * (nx + 1) + i

    faces, fpc, pats, pieces = [], [], [], []
    for j in range(ny):
        for i in range(0, nx, 2):
            pc = len(pieces)
            pieces.append(PieceSpec(piece_id=f"P{pc}", outline=np.array(
                [[-0.05, -0.05], [2 * h + 0.05, -0.05], [2 * h + 0.05, h + 0.05], [-0.05, h + 0.05]])))
            for di in (0, 1):
                f = (vid(i + di, j), vid(i + di + 1, j), vid(i + di + 1, j + 1), vid(i + di, j + 1))
                faces.append(f)
                fpc.append(pc)
                pats.append(V[list(f), :2] - V[vid(i, j), :2])
    X = V.copy()
    anchors = [vid(0, j) for j in range(ny + 1)]
    if noise:
        free = np.setdiff1d(np.arange(len(V)), anchors)
        X[free, 2] += rng.normal(0, noise, len(free))
    return FormModel(vertices=X, faces=tuple(faces), face_piece=np.array(fpc), pieces=pieces, pattern=pats,
                     anchors=np.array(anchors), closest_point=_plane, weights=Weights())


def _single_fold(target_deg, w=0.3, L=0.2):
    """One piece of two faces sharing a fold; face A anchored; start flat."""
    V = np.array([[0, 0, 0], [L, 0, 0], [2 * L, 0, 0], [0, w, 0], [L, w, 0], [2 * L, w, 0]], float)
    faces = ((0, 1, 4, 3), (1, 2, 5, 4))
    pats = [V[list(f), :2] for f in faces]
    outline = np.array([[-0.01, -0.01], [2 * L + 0.01, -0.01], [2 * L + 0.01, w + 0.01], [-0.01, w + 0.01]])
    return FormModel(vertices=V, faces=faces, face_piece=np.array([0, 0]),
                     pieces=[PieceSpec("F1", outline)], pattern=pats, anchors=np.array([0, 1, 3, 4]),
                     fold_angles={(1, 4): np.radians(target_deg)}, weights=Weights(fold_angle=1.0))


def test_planar_patch_stays_planar():
    m = _flat_patch()
    r = form_find(m)
    assert r.converged
    assert r.residuals["max_planarity_mm"] < 1e-9
    np.testing.assert_allclose(r.vertices, m.vertices, atol=1e-9)  # nothing had to move
    assert r.residuals["boundary_violations"] == 0
    # nothing to give up: the shell and its cut patterns keep their area
    assert abs(r.residuals["shell_area_ratio"] - 1.0) < 1e-9 and abs(r.residuals["usage_ratio"] - 1.0) < 1e-9


def test_perturbed_patch_returns_to_the_plane():
    m = _flat_patch(noise=0.01, seed=3)
    r = form_find(m, move_tol=1e-8)
    assert r.converged
    assert r.residuals["max_planarity_mm"] < 1e-3
    assert r.residuals["max_target_distance_mm"] < 1e-2
    assert r.residuals["max_isometry_mm"] < 1e-2


@pytest.mark.parametrize("solver", ["projective", "dr"])
@pytest.mark.parametrize("target", [45.0, -60.0])
def test_single_fold_reaches_target_angle(solver, target):
    m = _single_fold(target)
    # start slightly folded the right way so the fold has a direction to go
    m.vertices[[2, 5], 2] = -0.01 * np.sign(target)
    r = form_find(m, solver=solver, move_tol=1e-9)
    assert r.converged
    X = r.vertices
    th = np.degrees(signed_fold_angle(X[[1]], X[[4]], X[[0]], X[[2]])[0])
    assert th == pytest.approx(target, abs=1e-3)
    assert r.residuals["max_isometry_mm"] < 1e-3  # the sheet did not stretch
    assert r.residuals["max_planarity_mm"] < 1e-3
    assert r.residuals["max_fold_angle_error_deg"] < 1e-3


def test_pull_to_surface_converges_on_a_cylinder():
    # a corrugated arch on a cylinder has an exact answer: planar trapezoids, on target
    m = corrugated_strips(Cylinder(2.5), n_strips=6, n_stations=8, b_range=(0.0, 0.9), slack=(1.6, 2.0),
                          weights=Weights(smooth=0.0), noise=0.004, seed=1)
    before = build(m)
    d0 = np.linalg.norm(m.vertices - (m.closest_point(m.vertices)[0]
                                      + m.offsets[:, None] * m.closest_point(m.vertices)[1]), axis=1)
    assert d0.max() > 5e-3  # the start is off target
    r = form_find(m, move_tol=3e-8, max_iter=3000)
    assert r.converged
    assert r.residuals["max_target_distance_mm"] < 0.05
    assert r.residuals["max_planarity_mm"] < 0.01
    assert r.residuals["max_isometry_mm"] < 0.02
    assert len(before.folds) > 0


@pytest.mark.parametrize("solver", ["projective", "dr"])
def test_anchors_hold_exactly(solver):
    m = corrugated_strips(Sphere(4.0), n_strips=4, n_stations=6, b_range=(-0.1, 0.1), noise=0.005, seed=2)
    r = form_find(m, solver=solver)
    a = m.anchors
    assert np.array_equal(r.vertices[a], m.vertices[a])
    assert r.residuals["max_anchor_error_mm"] == 0.0


def test_projective_and_dr_agree():
    m = corrugated_strips(Sphere(3.0), n_strips=3, n_stations=4, b_range=(-0.08, 0.08), a_range=(0.3, 0.6),
                          noise=0.003, seed=4)
    # tight enough that both stop within 0.1 % of the minimum (3e-7 left either 0.7-1.5 %
    # above it, by how far along the flat soft modes each had crept)
    a = form_find(m, solver="projective", move_tol=1e-8, max_iter=3000)
    b = form_find(m, solver="dr", move_tol=1e-8, max_iter=20000)
    assert a.converged and b.converged
    # the same equilibrium: energies within 0.1 %, points within 2 mm (the landscape is
    # flat along the soft goals, so equal energy pins positions only loosely)
    assert abs(a.result.energy - b.result.energy) <= 1e-3 * b.result.energy
    assert np.abs(a.P - b.P).max() < 2e-3
    assert a.iterations < b.iterations
    # on a stiff problem with one answer they agree to a few micrometres (the pattern's
    # in-plane position is held only by the weak usage goal, 1/5000 of the sheet goals)
    f1 = _single_fold(50.0)
    f1.vertices[[2, 5], 2] = -0.01
    f2 = _single_fold(50.0)
    f2.vertices[[2, 5], 2] = -0.01
    pa = form_find(f1, solver="projective", move_tol=1e-9, energy_rtol=0.0).P
    pb = form_find(f2, solver="dr", move_tol=1e-9, energy_rtol=0.0).P
    assert np.abs(pa - pb).max() < 2e-5
    # the 3D vertices: 0.9 um with Jacobi eigenvectors in the planarity kernel, 1.7 um with the
    # closed-form ones (round-off-level paths; the projective energy then 6e-14 against 3.6e-13)
    assert np.abs(pa[:6] - pb[:6]).max() < 2.5e-6


def test_stock_limit_binds_and_holds():
    # slack below the overlap width: the flaps only fit if the pattern shrinks
    m = corrugated_strips(Sphere(4.0), n_strips=6, n_stations=6, b_range=(-0.15, 0.15), slack=(0.3, 0.9),
                          overlap=0.02, seed=5)
    b = build(m)
    from twin.design.formfind.residuals import residuals

    assert residuals(b, b.P0)["boundary_violations"] > 0  # the start violates
    r = form_find(m)
    assert r.converged
    assert r.residuals["boundary_violations"] == 0
    assert r.residuals["max_planarity_mm"] <= 0.5


def test_determinism():
    m1 = corrugated_strips(Sphere(4.0), n_strips=4, n_stations=6, b_range=(-0.1, 0.1), noise=0.005, seed=7)
    m2 = corrugated_strips(Sphere(4.0), n_strips=4, n_stations=6, b_range=(-0.1, 0.1), noise=0.005, seed=7)
    r1, r2 = form_find(m1), form_find(m2)
    assert np.array_equal(r1.P, r2.P)
    d1, d2 = to_record(r1).to_dict(), to_record(r2).to_dict()
    d1.pop("seconds"), d2.pop("seconds")
    assert d1 == d2
    m3 = corrugated_strips(Sphere(4.0), n_strips=4, n_stations=6, b_range=(-0.1, 0.1), noise=0.005, seed=8)
    assert not np.array_equal(form_find(m3).P, r1.P)


def test_planarity_residual_measures_a_known_twist():
    X = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.004], [0, 1, 0]], float)
    # best plane leaves ±0.001 at every vertex of this twisted unit quad
    assert planarity(X, [(0, 1, 2, 3)])[0] == pytest.approx(0.001, rel=1e-5)


def test_bad_models_are_refused():
    m = _single_fold(30.0)
    m.faces = ((0, 1, 4, 3), (1, 2, 9, 4))
    with pytest.raises(FormFindingError, match="face 1"):
        build(m)
    with pytest.raises(FormFindingError, match="solver"):
        form_find(_single_fold(30.0), solver="newton")


def test_softer_start_metric_changes_the_path_not_the_answer():
    """L-BFGS's initial Hessian (hard goals x h0_scale) only preconditions: the same minimum."""
    from twin.design.formfind.projective import ProjectiveSolver, StopRule
    from twin.design.formfind.system import GoalSystem

    m = corrugated_strips(Sphere(3.0), n_strips=3, n_stations=4, b_range=(-0.08, 0.08), a_range=(0.3, 0.6),
                          noise=0.003, seed=4)
    b = build(m)
    out = {}
    for h in (1.0, 0.3):
        s = GoalSystem(len(b.P0), b.groups, fixed=b.fixed)
        r = ProjectiveSolver(s, h0_scale=h).solve(b.P0, StopRule(move_tol=2e-8, max_iter=5000))
        assert r.converged
        out[h] = r
    assert abs(out[1.0].energy - out[0.3].energy) <= 1e-3 * out[1.0].energy  # as DR and projective agree
    # equal energy pins positions only loosely along the flat soft modes (0.2 mm here)
    assert np.abs(out[1.0].P[: b.n3] - out[0.3].P[: b.n3]).max() < 1e-3
    with pytest.raises(ValueError, match="h0_scale"):
        ProjectiveSolver(GoalSystem(len(b.P0), b.groups, fixed=b.fixed), h0_scale=0.0)


#: a steep-web canopy genome (flank angle gene 0.956) whose fast solve failed its line
#: searches again and again before the fold goals' energy was made their own (143
#: iterations, 407 energy evaluations, 3 escalations, not converged)
STEEP = [0.376, 0.707, 0.342, 0.956, 0.231, 0.871, 0.505, 0.725, 0.535, 0.316, 0.494, 0.05]


@pytest.fixture(scope="module")
def steep_state():
    """The steep canopy genome's model after 40 fast-mode iterations (where the line searches
    failed): ``(built, system, points)``."""
    from twin.design.cli import DesignInputs
    from twin.design.formfind.bridge import FAST, model_from_graph
    from twin.design.formfind.system import GoalSystem
    from twin.design.genome import decode

    inp = DesignInputs(Path(__file__).resolve().parents[2] / "scenes" / "canopy.toml")
    _, graph = inp.layout(decode(np.array(STEEP), inp.pieces))
    model, _ = model_from_graph(graph, inp.scene, margin=FAST["margin"])
    r = form_find(model, stop="residual", max_iter=40, max_escalations=0)
    return r.built, GoalSystem(len(r.P), r.built.groups, fixed=r.built.fixed), r.P


def test_every_goal_gradient_is_its_energys_at_a_steep_state(steep_state):
    """At a state where the old fold projection's gradient pointed uphill: each goal group's
    gradient ``2 (K P - G p)`` against a central difference of its energy, along random
    directions and along the plain (local-global) step; and that step descends."""
    from twin.design.formfind.projective import ProjectiveSolver
    from twin.design.formfind.system import GoalSystem

    b, system, P = steep_state
    F = system.free
    eng = ProjectiveSolver(system)
    _, bb, KP, E = system.state(P)
    g = (KP - bb)[F]
    D0 = np.zeros_like(P)
    D0[F] = -eng._apply_Kinv(g)
    rng = np.random.default_rng(0)
    dirs = [D0 / np.abs(D0).max()]
    for _ in range(3):
        D = np.zeros_like(P)
        D[F] = rng.normal(size=(len(F), 3))
        D[b.n3:, 2] = 0.0  # the pattern stays in its plane
        dirs.append(D / np.abs(D).max())
    # 10 um along each direction: the group energy is a difference of large quadratic terms
    # (P.KP - 2 P.b + w p^2), so a shorter step loses digits to cancellation (at 1 um a
    # flap group's derivative of 2.4e-4 read 0.3 % off, at 0.1 um 3 %)
    h = 1e-5
    for grp in system.groups:
        s = GoalSystem(len(P), [grp], fixed=b.fixed)
        _, bg, KPg, Eg = s.state(P)
        for D in dirs:
            an = 2.0 * float(np.sum((KPg - bg) * D))
            fd = (s.state(P + h * D)[3] - s.state(P - h * D)[3]) / (2 * h)
            # the pull's closest point comes from a bilinear table whose interpolated tangents
            # are not the derivatives of its interpolated points: 0.5-3 % off here
            tol = 5e-2 if grp.name == "pull" else 1e-3
            assert abs(an - fd) <= tol * max(abs(an), abs(fd)) + 1e-9 * Eg, (grp.name, an, fd)
    # the plain step descends: its directional derivative is negative and so is the change
    assert float(np.sum(g * D0[F])) < 0
    assert system.state(P + 1e-3 * D0)[3] < E


def test_escalation_keeps_the_sheet_from_stretching():
    """The canopy solution whose settled form once came out 9.3 mm stretched (two
    escalations made its stock goals 100× stronger against isometry's 15): an escalated
    piece's isometry is strengthened with its stock goals, so the form stays developable."""
    from twin.design.formfind.solve import _strengthen
    from twin.design.formfind.system import GoalSystem

    m = corrugated_strips(Sphere(4.0), n_strips=6, n_stations=6, b_range=(-0.15, 0.15), slack=(0.3, 0.9),
                          overlap=0.02, seed=5)
    b = build(m)
    system = GoalSystem(len(b.P0), b.groups, fixed=b.fixed)
    iso = next(g for g in system.groups if g.name == "isometry")
    ins = next(g for g in system.groups if g.name == "inside")
    w_iso, w_in = iso.weight.copy(), ins.weight.copy()
    _strengthen(b, system, {0})
    owner = {p: k for k, pp in enumerate(b.piece_points) for p in pp}
    mine = np.array([owner[int(p)] == 0 for p in iso.idx[:, -1]])
    assert mine.any() and not mine.all()
    assert np.allclose(iso.weight[mine], 10 * w_iso[mine]) and np.allclose(iso.weight[~mine], w_iso[~mine])
    assert (ins.weight > w_in).any()
    r = form_find(m)
    assert r.converged and r.residuals["max_isometry_mm"] <= 1.0, r.residuals
