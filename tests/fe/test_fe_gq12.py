"""DKQ bending + GQ12 membrane (= OpenSees ShellDKGQ): against OpenSeesPy, theory and the
element's own invariants."""

import numpy as np
import pytest

from twin.design.fe import ShellModel, mitc4, solve
from twin.design.fe.mesh import corrugated_arch, extrude_section, grid
from twin.design.structure import build_shell

from fe_cases import clamped_at_x0, section_inertia, tip_load

E, NU, T, RHO, FY = 200e9, 0.3, 0.002, 7850.0, 250e6
DKGQ = dict(bending="dkq", membrane="gq12")


def _opensees(model):
    pytest.importorskip("openseespy")
    from twin.design.fe.opensees import solve_opensees

    return solve_opensees(model, element="ShellDKGQ")


def _rel(a, b):
    return np.abs(a - b).max() / np.abs(b).max()


def test_matches_opensees_shelldkgq_on_a_distorted_plate_in_and_out_of_plane(distorted_plate):
    nodes, quads = distorted_plate
    fixed = clamped_at_x0(nodes)
    loads = np.zeros((len(nodes), 6))
    tip = nodes[:, 0] > 1 - 1e-9
    loads[tip] = [50.0, 100.0, -3.0, 0.0, 0.0, 2.0]  # in-plane shear and tension, out-of-plane, drilling moment
    m = ShellModel(nodes, quads, E, NU, T, RHO, FY, fixed, loads, self_weight=False, **DKGQ)
    ours = solve(m).displacements
    assert _rel(ours, _opensees(m)) < 1e-6
    assert np.abs(ours[:, 5]).max() > 1e-3 * np.abs(ours[:, :2]).max()  # the drilling rotations take part


def test_matches_opensees_shelldkgq_on_a_corrugated_arch():
    nodes, quads, feet = corrugated_arch(n_waves=2, span=2.0, rise=0.5, depth=0.08, wave_width=0.2, nx=12, ns=2)
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[feet] = True
    t = np.where(np.arange(len(quads)) % 3 == 0, 0.001, 0.0015)
    m = ShellModel(nodes, quads, E, NU, t, RHO, FY, fixed, area_load_z=np.full(len(quads), 800.0),
                   pressure=np.full(len(quads), 200.0), **DKGQ)
    assert _rel(solve(m).displacements, _opensees(m)) < 1e-6


def test_matches_opensees_shelldkgq_on_a_jointed_folded_plate():
    # three pieces of a V-folded cantilever joined by the bolt springs of the structural model
    sec = np.array([[0.0, 0.0], [0.05, 0.04], [0.1, 0.0]])
    V, quads = extrude_section(sec, 1.2, 6, 1)
    fp = np.array([min((q // 2) // 2, 2) for q in range(len(quads))])
    model, _, _ = build_shell(V, [tuple(q) for q in quads], fp, ["aluminium"] * 3, [0.001, 0.0008, 0.0012],
                              np.flatnonzero(V[:, 0] < 1e-9), refine=2, membrane="gq12")
    model.area_load_z = np.full(len(model.quads), 500.0)
    assert len(model.springs) > 0
    assert _rel(solve(model).displacements, _opensees(model)) < 1e-6


def test_folded_channel_against_its_section_beam_value_and_opensees():
    sec = np.array([[0.0, 0.05], [0.0, 0.0], [0.06, 0.0], [0.06, 0.05]])
    L, P = 1.0, 10.0
    nodes, quads = extrude_section(sec, L, 40, 4)
    loads, tip = tip_load(nodes, L, P)
    m = ShellModel(nodes, quads, E, NU, T, RHO, FY, clamped_at_x0(nodes), loads, self_weight=False, **DKGQ)
    u = solve(m).displacements
    assert u[tip, 2].mean() == pytest.approx(-P * L**3 / (3 * E * section_inertia(sec, T)), rel=0.03)
    assert _rel(u, _opensees(m)) < 1e-6


def test_cantilever_plate_against_beam_theory():
    L, b, P = 1.0, 0.1, 10.0
    nodes, quads = grid(L, b, 20, 2)
    loads, tip = tip_load(nodes, L, P)
    sol = solve(ShellModel(nodes, quads, E, NU, T, RHO, FY, clamped_at_x0(nodes), loads, self_weight=False, **DKGQ))
    assert sol.displacements[tip, 2].mean() == pytest.approx(-P * L**3 / (3 * E * b * T**3 / 12), rel=0.02)


def test_membrane_patch_test_on_a_distorted_mesh():
    """Displacement patch test: the boundary nodes of a distorted 2 x 2 patch follow a
    constant-strain field (drilling rotations 0, its rotation), the interior node is
    free: it takes that field and every element has that stress.  (GQ12's drilling
    fields do work at the boundary: a traction needs drilling moments at the boundary
    nodes for the load patch test, which the models here and OpenSees leave out.)"""
    nodes, quads = grid(1.0, 1.0, 2, 2)
    nodes[4, :2] += [0.13, -0.08]
    eps = np.array([1e-5, -3e-6, 4e-6])  # εx, εy, γxy
    exact = np.zeros((len(nodes), 6))
    exact[:, 0] = eps[0] * nodes[:, 0] + 0.5 * eps[2] * nodes[:, 1]
    exact[:, 1] = eps[1] * nodes[:, 1] + 0.5 * eps[2] * nodes[:, 0]
    m = ShellModel(nodes, quads, E, NU, T, RHO, FY, np.ones((len(nodes), 6), bool), **DKGQ)
    K = m.stiffness_matrix().toarray()
    free = np.arange(24, 30)  # node 4: the interior node
    bound = np.setdiff1d(np.arange(m.n_dof), free)
    u = exact.reshape(-1).copy()
    u[free] = np.linalg.solve(K[np.ix_(free, free)], -K[np.ix_(free, bound)] @ u[bound])
    np.testing.assert_allclose(u[free], exact[4], atol=1e-12 * np.abs(exact).max())
    N = mitc4.centre_stresses(nodes[quads], u[m.element_dofs()], m.E, m.nu, m.t, **DKGQ)["N"]
    R, _ = mitc4.element_frames(nodes[quads])
    D = E * T / (1 - NU**2) * np.array([[1, NU, 0], [NU, 1, 0], [0, 0, (1 - NU) / 2]])
    Ng = D @ eps  # global (x, y) membrane forces; rotate into each element's frame
    for e in range(len(quads)):
        c, s = R[e, 0, 0], R[e, 0, 1]
        nx = c * c * Ng[0] + s * s * Ng[1] + 2 * c * s * Ng[2]
        ny = s * s * Ng[0] + c * c * Ng[1] - 2 * c * s * Ng[2]
        nxy = -c * s * Ng[0] + c * s * Ng[1] + (c * c - s * s) * Ng[2]
        np.testing.assert_allclose(N[e], [nx, ny, nxy], rtol=1e-6, atol=1e-9 * np.abs(Ng).max())


def test_rigid_body_motions_cost_no_energy_and_one_drilling_mode_is_spurious():
    sec = np.array([[0.0, 0.0], [0.05, 0.04], [0.1, 0.0]])
    nodes, quads = extrude_section(sec, 0.2, 2, 2)
    nodes = nodes @ np.array([[0.8, 0.6, 0.0], [-0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
    K = ShellModel(nodes, quads, E, NU, T, RHO, FY, np.ones((len(nodes), 6), bool), **DKGQ).stiffness_matrix().toarray()
    w, c = np.array([0.3, -0.2, 0.5]), np.array([0.01, 0.02, 0.1])
    u = np.zeros((len(nodes), 6))
    u[:, :3] = c + np.cross(w, nodes)
    u[:, 3:] = w
    assert np.abs(K @ u.reshape(-1)).max() < 1e-6 * np.abs(K).max() * np.abs(u).max()
    # a single element: 6 rigid-body modes + equal drilling rotations at rest (GQ12 has no
    # drilling penalty, as ShellDKGQ); the folded patch above couples it away: 6 zero modes
    one = np.array([[[0.0, 0.0, 0.0], [1.0, 0.1, 0.0], [1.2, 0.9, 0.0], [-0.1, 1.0, 0.0]]])
    ke = mitc4.stiffness(one, np.array([E]), np.array([NU]), np.array([T]), **DKGQ)[0]
    lam = np.linalg.eigvalsh(ke)
    assert np.sum(lam < 1e-12 * lam.max()) == 7
    assert np.sort(lam)[7] > 1e-9 * lam.max()
    lam = np.linalg.eigvalsh(K)
    assert np.sum(lam < 1e-12 * lam.max()) == 6


def test_gq12_bends_in_plane_better_than_qm6_on_coarse_meshes():
    """A deep in-plane cantilever (L = 1, h = 0.2) against Timoshenko's beam."""
    L, h, t, P = 1.0, 0.2, 0.01, 1000.0
    beam = P * L**3 / (3 * E * t * h**3 / 12) + P * L / (5 / 6 * E / (2 * (1 + NU)) * t * h)
    r = {}
    for nx, ny, skew in ((2, 1, 0.0), (4, 1, 0.25), (40, 8, 0.0)):
        nodes, quads = grid(L, h, nx, ny)
        inner = (nodes[:, 0] > 1e-9) & (nodes[:, 0] < L - 1e-9)
        nodes[inner, 0] += np.where(nodes[inner, 1] > h / 2, 1, -1) * skew * L / nx
        fixed = clamped_at_x0(nodes)
        fixed[:, 2:5] = True
        loads = np.zeros((len(nodes), 6))
        tip = np.flatnonzero(np.abs(nodes[:, 0] - L) < 1e-9)
        loads[tip, 1] = P / len(tip)
        for mem in ("qm6", "gq12"):
            m = ShellModel(nodes, quads, E, NU, t, RHO, FY, fixed, loads, self_weight=False, bending="dkq", membrane=mem)
            r[(nx, mem)] = solve(m).displacements[tip, 1].mean() / beam
    assert r[(2, "qm6")] < 0.65 < 0.8 < r[(2, "gq12")] <= 1.0
    assert r[(4, "qm6")] < 0.8 < 0.9 < r[(4, "gq12")] <= 1.0  # distorted
    assert r[(40, "gq12")] == pytest.approx(1.0, abs=0.01)
    assert r[(40, "qm6")] == pytest.approx(1.0, abs=0.01)


def test_unknown_membrane_is_refused():
    nodes, quads = grid(1, 1, 1, 1)
    fixed = np.zeros((4, 6), bool)
    fixed[0] = True
    with pytest.raises(ValueError, match="membrane"):
        ShellModel(nodes, quads, E, NU, T, RHO, FY, fixed, membrane="gq9").stiffness_matrix()
