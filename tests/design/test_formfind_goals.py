"""Form-finding goals: each projection lands on its constraint set, or (the goals with an energy
of their own) its gradient is that energy's (independent checks)."""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import Point, Polygon

from twin.design.formfind import goals as G


def _rot(rng):
    q, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    return q * np.sign(np.linalg.det(q))


def test_planarity_projection_is_planar_and_idempotent():
    rng = np.random.default_rng(0)
    P = rng.normal(size=(40, 3))
    g = G.Planarity(idx=np.arange(40).reshape(10, 4), weight=1.0)
    p = g.project(P)  # centred targets
    for q in p:
        s = np.linalg.svd(q - q.mean(0), compute_uv=False)
        assert s[2] < 1e-12 * s[0]
    # points already planar project onto themselves (centred)
    Q = np.concatenate([np.c_[rng.normal(size=(4, 2)), np.zeros(4)] @ _rot(rng).T for _ in range(10)])
    np.testing.assert_allclose(g.project(Q), g.apply(Q), atol=1e-12)


def test_isometry_keeps_a_rigid_image():
    rng = np.random.default_rng(1)
    U = rng.normal(size=(4, 2))
    R = _rot(rng)
    X = np.c_[U, np.zeros(4)] @ R.T + rng.normal(size=3)
    P = np.vstack([X, np.c_[U, np.zeros(4)]])
    g = G.Isometry(idx=[np.arange(8)], weight=1.0)
    np.testing.assert_allclose(g.project(P), g.apply(P), atol=1e-12)
    # a stretched face is pulled to a shape isometric to the consensus pattern
    P2 = P.copy()
    P2[:4] *= 1.1
    p = g.project(P2)[0]
    dX = np.linalg.norm(p[:4, None] - p[None, :4], axis=2)
    dU = np.linalg.norm(p[4:, None] - p[None, 4:], axis=2)
    np.testing.assert_allclose(dX, dU, atol=1e-12)
    assert np.all(p[4:, 2] == 0.0)


def _fold(theta_deg, rng, ha=1.0, hb=1.0, sa=0.5, sb=0.5):
    """A fold (i, j, a, b): hinge along x of length 1, wing a at height ``ha`` over +y, wing
    b at height ``hb`` bent down by ``theta``; a random rigid motion."""
    th = np.radians(theta_deg)
    X = np.array([[0, 0, 0], [1, 0, 0], [sa, ha, 0], [sb, -hb * np.cos(th), -hb * np.sin(th)]])
    return X @ _rot(rng).T + rng.normal(size=3)


def test_fold_gradient_matches_finite_differences():
    rng = np.random.default_rng(2)
    X = np.stack([_fold(t, rng, *rng.uniform(0.1, 1.0, 2), *rng.uniform(-0.3, 1.3, 2))
                  for t in rng.uniform(-150, 150, 30)])
    th, gr = G.fold_gradient(X)
    np.testing.assert_allclose(th, G.signed_fold_angle(X[:, 0], X[:, 1], X[:, 2], X[:, 3]), atol=1e-12)
    h = 1e-6
    for p in range(4):
        for c in range(3):
            Xp, Xm = X.copy(), X.copy()
            Xp[:, p, c] += h
            Xm[:, p, c] -= h
            fd = (G.fold_gradient(Xp)[0] - G.fold_gradient(Xm)[0]) / (2 * h)
            np.testing.assert_allclose(gr[:, p, c], fd, atol=1e-6 * np.abs(gr).max())
    np.testing.assert_allclose(gr.sum(axis=1), 0.0, atol=1e-12)  # a translation does not bend


@pytest.mark.parametrize("jit", [True, False])
@pytest.mark.parametrize("target_deg", [-90.0, -10.0, 0.0, 35.0, 120.0])
def test_fold_angle_step_is_gauss_newton_onto_the_target(target_deg, jit):
    """The fold goal's point is a Gauss-Newton step onto its target angle (plus a second-order
    term): moving there again and again reaches the target, quadratically once near, with
    the wings at unequal heights and off the hinge's middle."""
    G.set_jit(jit)
    try:
        rng = np.random.default_rng(2)
        X = _fold(20.0, rng, ha=0.6, hb=0.25, sa=0.2, sb=0.7)
        g = G.FoldAngle(idx=[[0, 1, 2, 3]], weight=1.0, angle=np.radians(target_deg))
        assert np.degrees(g.current(X))[0] == pytest.approx(20.0, abs=1e-9)  # B bends down: mountain
        err = [abs(20.0 - target_deg)]
        for _ in range(12):
            X = g.project(X)[0] + X.mean(axis=0)
            err.append(abs(np.degrees(g.current(X))[0] - target_deg))
        assert all(b < a for a, b in zip(err, err[1:]) if a > 1e-9)
        assert err[4] < 1e-3 * err[0] and err[-1] < 1e-8  # quadratic near the target
    finally:
        G.set_jit(True)


def test_fold_energy_is_the_squared_distance_to_the_target_set():
    """``w delta^2 / |grad theta|^2`` against the true closest point (SLSQP), for small errors."""
    from scipy.optimize import minimize

    rng = np.random.default_rng(7)
    X = _fold(25.0, rng, ha=0.5, hb=0.2, sa=0.1, sb=0.8)
    for err_deg in (1.0, 0.1):
        target = np.radians(25.0 - err_deg)
        g = G.FoldAngle(idx=[[0, 1, 2, 3]], weight=1.0, angle=target)
        p, off = g.project_energy(X)
        E = float(np.sum((X - X.mean(0) - p[0]) ** 2)) + off

        def angle(y):
            y = y.reshape(4, 1, 3)
            return G.signed_fold_angle(y[0], y[1], y[2], y[3])[0] - target

        r = minimize(lambda y: float(np.sum((y - X.ravel()) ** 2)), X.ravel(), method="SLSQP",
                     constraints=[{"type": "eq", "fun": angle}], options={"ftol": 1e-16, "maxiter": 200})
        assert r.success
        assert E == pytest.approx(r.fun, rel=0.05 * err_deg)  # first order in the error


def _fd_consistent(group, P, mask=None, seed=0):
    """Largest relative gap between ``2 (K P - G p)`` and a central difference of the
    energy, along random directions (``mask`` (N, 3) zeroes components)."""
    from twin.design.formfind.system import GoalSystem

    s = GoalSystem(len(P), [group])
    _, b, KP, _ = s.state(P)
    grad = 2.0 * (KP - b)
    rng = np.random.default_rng(seed)
    gap = 0.0
    for _ in range(6):
        D = rng.normal(size=P.shape) * (1.0 if mask is None else mask)
        h = 1e-6
        fd = (s.state(P + h * D)[3] - s.state(P - h * D)[3]) / (2 * h)
        an = float(np.sum(grad * D))
        gap = max(gap, abs(fd - an) / max(abs(fd), abs(an), 1e-12))
    return gap


@pytest.mark.parametrize("jit", [True, False])
def test_fold_and_flap_gradients_are_their_energies(jit):
    """The goals whose energy is their own: the solver's gradient matches the energy's."""
    G.set_jit(jit)
    try:
        rng = np.random.default_rng(11)
        n = 40
        X = np.stack([_fold(t, rng, *rng.uniform(0.1, 1.0, 2)) for t in rng.uniform(-120, 120, n)])
        P = X.reshape(-1, 3)
        idx = np.arange(4 * n).reshape(n, 4)
        fa = G.FoldAngle(idx=idx, weight=rng.uniform(0.5, 2, n), angle=rng.uniform(-1, 1, n))
        mv = G.MountainValley(idx=idx, weight=1.0, sign=rng.choice([-1.0, 1.0], n))
        assert _fd_consistent(fa, P) < 1e-6
        assert _fd_consistent(mv, P) < 1e-6
        reg = G.Regions([np.array([[0, 0], [1, 0], [1.2, 0.8], [0.5, 0.5], [0, 1]], float)])
        A = np.c_[rng.uniform(0, 1.2, (2 * n, 2)), np.zeros(2 * n)]
        f = G.FlapInside(idx=np.arange(2 * n).reshape(n, 2), weight=1.0, regions=reg, region=np.zeros(n, int),
                         width=rng.uniform(0.02, 0.3, n), side=rng.choice([-1.0, 1.0], n))
        assert f.project_energy(A)[1] != 0.0  # some corners outside: the energy is its own
        assert _fd_consistent(f, A, mask=np.array([1.0, 1.0, 0.0])) < 1e-6
    finally:
        G.set_jit(True)


def test_fold_sign_is_intrinsic():
    X = np.array([[0, 0, 0], [1, 0, 0], [2, 0, -0.3], [0, 1, 0], [1, 1, 0], [2, 1, -0.3]], float)
    a = G.signed_fold_angle(X[[1]], X[[4]], X[[0]], X[[2]])  # face A = (0,1,4,3)
    b = G.signed_fold_angle(X[[4]], X[[1]], X[[5]], X[[3]])  # face B = (1,2,5,4) seen first
    assert a[0] > 0 and a[0] == pytest.approx(b[0], abs=1e-12)
    assert a[0] == pytest.approx(np.arctan2(0.3, 1.0), abs=1e-12)


def test_mountain_valley_only_acts_when_violated():
    X = np.array([[0, 0, 0], [1, 0, 0], [0.5, 1, 0], [0.5, -1, -0.2]])
    ok = G.MountainValley(idx=[[0, 1, 2, 3]], weight=1.0, sign=1.0)
    np.testing.assert_allclose(ok.project(X), ok.apply(X), atol=1e-12)
    assert ok.project_energy(X)[1] == 0.0
    bad = G.MountainValley(idx=[[0, 1, 2, 3]], weight=1.0, sign=-1.0)
    for _ in range(6):  # Gauss-Newton steps onto flat, then it stops acting
        X = bad.project(X)[0] + X.mean(axis=0)
    th = G.signed_fold_angle(X[[0]], X[[1]], X[[2]], X[[3]])[0]
    assert -np.radians(0.5) < th <= 0.0  # at most a small overshoot into the allowed side
    assert bad.project_energy(X)[1] == 0.0


def test_straightness_projects_onto_a_line():
    rng = np.random.default_rng(3)
    P = rng.normal(size=(9, 3))
    g = G.Straightness(idx=np.arange(9).reshape(3, 3), weight=1.0)
    for q in g.project(P):
        s = np.linalg.svd(q, compute_uv=False)
        assert s[1] < 1e-12 * s[0]


def test_regions_against_shapely():
    rng = np.random.default_rng(4)
    polys = [np.array([[0, 0], [2, 0], [2, 1], [1, 0.4], [0, 1]]), np.array([[0, 0], [1, 0], [0, 1]])]
    reg = G.Regions(polys)
    q = rng.uniform(-0.5, 2.5, size=(400, 2))
    r = rng.integers(0, 2, size=400)
    inside = reg.contains(q, r)
    c, d = reg.closest_boundary(q, r)
    for k in range(400):
        sp = Polygon(polys[r[k]])
        assert inside[k] == sp.contains(Point(q[k]))
        assert d[k] == pytest.approx(sp.exterior.distance(Point(q[k])), abs=1e-12)
        assert sp.exterior.distance(Point(c[k])) < 1e-12


def test_inside_region_and_flap_projection():
    reg = G.Regions([np.array([[0, 0], [1, 0], [1, 1], [0, 1]], float)])
    P = np.array([[0.5, 0.5, 0], [1.3, 0.5, 0], [0.5, 0.9, 0], [0.2, 0.9, 0]])
    g = G.InsideRegion(idx=[[0], [1]], weight=1.0, regions=reg, region=np.array([0, 0]))
    p = g.project(P)
    np.testing.assert_allclose(p[:, 0], [[0.5, 0.5, 0], [1.0, 0.5, 0]])
    # flap of width 0.2 on edge 2→3 (pointing +y: left of a→b going -x is -y, so side -1)
    f = G.FlapInside(idx=[[2, 3]], weight=1.0, regions=reg, region=np.array([0]), width=0.2, side=-1.0)
    ca, cb = f.corners(P[[2], :2], P[[3], :2])
    assert ca[0, 1] == pytest.approx(1.1) and cb[0, 1] == pytest.approx(1.1)
    p = f.project(P)[0]
    np.testing.assert_allclose(p[:, 1], [0.8, 0.8], atol=1e-12)  # edge shifted down by 0.1


def test_line_ratio_is_linear():
    g = G.LineRatio(idx=[[0, 1, 2]], weight=1.0, ratio=0.25)
    P = np.array([[0, 0, 0], [1, 0, 0], [4, 0, 0]], float)
    np.testing.assert_allclose(g.apply(P), 0.0, atol=1e-12)
    assert g.residual(P + np.array([[0, 0, 0], [0, 1, 0], [0, 0, 0]]))[0] == pytest.approx(1.0)


def test_edge_match_equalises_lengths():
    P = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [0, 3, 0]], float)
    g = G.EdgeMatch(idx=[[0, 1, 2, 3]], weight=1.0)
    p = g.project(P)[0]
    assert 2 * np.linalg.norm(p[0]) == pytest.approx(1.5) and 2 * np.linalg.norm(p[2]) == pytest.approx(1.5)


def test_closed_form_eigvec_and_polar_match_lapack():
    rng = np.random.default_rng(5)
    X = rng.normal(size=(500, 4, 3)) * [1, 1, 0.01]
    C = X - X.mean(1, keepdims=True)
    cov = C.transpose(0, 2, 1) @ C
    _, v = np.linalg.eigh(cov)
    assert np.abs(np.abs(np.sum(G.sym3_eigvec(cov, "min") * v[:, :, 0], 1)) - 1).max() < 1e-10
    assert np.abs(np.abs(np.sum(G.sym3_eigvec(cov, "max") * v[:, :, 2], 1)) - 1).max() < 1e-10
    M = rng.normal(size=(500, 3, 2))
    u, _, vt = np.linalg.svd(M, full_matrices=False)
    np.testing.assert_allclose(G._polar32(M), u @ vt, atol=1e-10)


@pytest.mark.parametrize("jit", [True, False])
def test_flap_keeps_off_a_concave_notch(jit):
    """A flap whose four corners are inside an L-shaped outline can still cover its notch
    corner: the goal then has energy (the corner's squared depth), its gradient is that
    energy's, and following its projection moves the flap off the notch."""
    from shapely.geometry import Polygon

    G.set_jit(jit)
    try:
        L_shape = np.array([[0, 0], [1, 0], [1, 0.45], [0.5, 0.45], [0.5, 1], [0, 1]], float)
        reg = G.Regions([L_shape])
        assert reg.n_reflex[0] == 1 and np.allclose(reg.reflex[0, 0], [0.5, 0.45])
        # edge along x at y = 0.43, flap 30 mm up: its outer corners (0.32, 0.46) and
        # (0.495, 0.46) are inside, the notch corner (0.5, 0.45) lies under the flap,
        # nearest its chamfered side
        P = np.array([[0.29, 0.43, 0.0], [0.525, 0.43, 0.0]])
        f = G.FlapInside(idx=[[0, 1]], weight=1.0, regions=reg, region=np.array([0]), width=0.03, side=1.0)
        ca, cb = f.corners(P[[0], :2], P[[1], :2])
        assert reg.contains(np.vstack([ca, cb]), np.array([0, 0])).all()
        p, off = f.project_energy(P)
        E = float(np.sum((P - p[0]) ** 2)) + off
        depth = (0.03 * (0.235 - 0.21) - 0.03 * 0.02) / np.hypot(0.03, 0.03)  # to the chamfer line
        assert E == pytest.approx(depth**2, rel=1e-9)
        assert _fd_consistent(f, P, mask=np.array([1.0, 1.0, 0.0])) < 1e-6
        for _ in range(20):
            P = f.project(P)[0]
        q, off = f.project_energy(P)
        assert float(np.sum((P - q[0]) ** 2)) + off < 1e-12
        ca, cb = f.corners(P[[0], :2], P[[1], :2])
        flap = Polygon([P[0, :2], P[1, :2], cb[0], ca[0]])
        assert not flap.buffer(-1e-7).contains(Point(0.5, 0.45))
    finally:
        G.set_jit(True)
