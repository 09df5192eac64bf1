"""The MITC4 shell solver against theory and against OpenSeesPy."""

import numpy as np
import pytest

from twin.design.fe import ShellModel, solve
from twin.design.fe import mitc4
from twin.design.fe.mesh import corrugated_arch, extrude_section, grid, refine_quads
from twin.errors import EvaluationError

from fe_cases import clamped_at_x0, section_inertia, tip_load

E, NU, T, RHO, FY = 200e9, 0.3, 0.002, 7850.0, 250e6


def test_flat_cantilever_plate_matches_beam_theory():
    L, b, P = 1.0, 0.1, 10.0
    nodes, quads = grid(L, b, 40, 4)
    loads, tip = tip_load(nodes, L, P)
    model = ShellModel(nodes, quads, E, NU, T, RHO, FY, clamped_at_x0(nodes), loads, self_weight=False)
    sol = solve(model)
    beam = P * L**3 / (3 * E * b * T**3 / 12)
    assert sol.displacements[tip, 2].mean() == pytest.approx(-beam, rel=0.02)


def test_folded_channel_matches_its_section_beam_value():
    sec = np.array([[0.0, 0.05], [0.0, 0.0], [0.06, 0.0], [0.06, 0.05]])  # a U channel
    L, P = 1.0, 10.0
    nodes, quads = extrude_section(sec, L, 80, 8)
    loads, tip = tip_load(nodes, L, P)
    model = ShellModel(nodes, quads, E, NU, T, RHO, FY, clamped_at_x0(nodes), loads, self_weight=False)
    sol = solve(model)
    beam = P * L**3 / (3 * E * section_inertia(sec, T))
    assert sol.displacements[tip, 2].mean() == pytest.approx(-beam, rel=0.03)
    # the fold makes the channel about (h/t)^2-times stiffer than the flat sheet it is folded from
    flat = P * L**3 / (3 * E * 0.16 * T**3 / 12)
    assert flat / beam > 100


def test_reactions_balance_loads_and_mass_is_exact():
    nodes, quads = grid(0.5, 0.3, 6, 4)
    model = ShellModel(nodes, quads, E, NU, T, RHO, FY, clamped_at_x0(nodes), area_load_z=np.full(len(quads), 500.0))
    sol = solve(model)
    assert sol.mass == pytest.approx(0.5 * 0.3 * T * RHO)
    np.testing.assert_allclose(sol.reactions[:, :3].sum(axis=0), -sol.load_total, atol=1e-8)
    from twin.constants import GRAVITY

    assert -sol.load_total[2] == pytest.approx(0.15 * (500.0 + RHO * T * GRAVITY))


def test_rigid_body_motions_cost_no_energy_on_a_folded_patch():
    # flat facets meeting at a fold; (warped facets lose this exactly, as every flat
    # shell element does: form-found faces are planar to <= 0.5 mm)
    sec = np.array([[0.0, 0.0], [0.05, 0.04], [0.1, 0.0]])
    nodes, quads = extrude_section(sec, 0.2, 2, 2)
    nodes = nodes @ np.array([[0.8, 0.6, 0.0], [-0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])  # off-axis
    K = ShellModel(nodes, quads, E, NU, T, RHO, FY, np.ones((len(nodes), 6), bool)).stiffness_matrix().toarray()
    w = np.array([0.3, -0.2, 0.5])  # small rotation vector
    c = np.array([0.01, 0.02, 0.1])
    u = np.zeros((len(nodes), 6))
    u[:, :3] = c + np.cross(w, nodes)
    u[:, 3:] = w
    f = K @ u.reshape(-1)
    assert np.abs(f).max() < 1e-6 * np.abs(K).max() * np.abs(u).max()


@pytest.mark.parametrize("incompatible", [False, True])
def test_membrane_patch_test_on_distorted_mesh(incompatible):
    nodes, quads = grid(1.0, 1.0, 2, 2)
    nodes[4, :2] += [0.13, -0.08]  # move the interior node
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[:, 2:5] = True  # in-plane problem
    left = nodes[:, 0] < 1e-9
    fixed[left, 0] = True
    fixed[0, 1] = True
    loads = np.zeros((len(nodes), 6))
    sx = 1e6  # Pa
    right = np.flatnonzero(nodes[:, 0] > 1 - 1e-9)
    loads[right, 0] = sx * T * np.array([0.25, 0.5, 0.25])[np.argsort(np.argsort(nodes[right, 1]))]
    sol = solve(ShellModel(nodes, quads, E, NU, T, RHO, FY, fixed, loads, self_weight=False, incompatible=incompatible))
    # uniaxial stress: von Mises equals sx in every element, whatever its local frame
    # (with the incompatible modes too: QM6's centre-Jacobian derivatives pass the patch test)
    np.testing.assert_allclose(sol.von_mises, sx, rtol=1e-6)
    np.testing.assert_allclose(sol.displacements[right, 0], sx / E, rtol=1e-6)


def test_incompatible_modes_remove_the_membrane_locking_of_in_plane_bending():
    """A deep in-plane cantilever (L = 1, h = 0.2) on 4 x 1 elements against Timoshenko's
    beam: plain bilinear membrane 0.54 of it (parasitic shear), with QM6 modes >= 0.85;
    both converge to it on 40 x 8."""
    L, h, t, P = 1.0, 0.2, 0.01, 1000.0
    beam = P * L**3 / (3 * E * t * h**3 / 12) + P * L / (5 / 6 * E / (2 * (1 + NU)) * t * h)
    ratios = {}
    for nx, ny in ((4, 1), (40, 8)):
        nodes, quads = grid(L, h, nx, ny)
        fixed = clamped_at_x0(nodes)
        fixed[:, 2:5] = True  # plane stress
        loads = np.zeros((len(nodes), 6))
        tip = np.flatnonzero(np.abs(nodes[:, 0] - L) < 1e-9)
        loads[tip, 1] = P / len(tip)
        for inc in (False, True):
            m = ShellModel(nodes, quads, E, NU, t, RHO, FY, fixed, loads, self_weight=False, incompatible=inc)
            ratios[(nx, inc)] = solve(m).displacements[tip, 1].mean() / beam
    assert ratios[(4, False)] < 0.6 < 0.85 <= ratios[(4, True)] <= 1.0
    assert ratios[(40, False)] == pytest.approx(1.0, abs=0.02)
    assert ratios[(40, True)] == pytest.approx(1.0, abs=0.02)


def test_model_without_supports_is_refused():
    nodes, quads = grid(1, 1, 1, 1)
    with pytest.raises(EvaluationError, match="no supports"):
        ShellModel(nodes, quads, E, NU, T, RHO, FY, np.zeros((4, 6), bool))


def test_refinement_keeps_geometry_and_merges_nodes():
    nodes, quads = extrude_section(np.array([[0, 0], [0.1, 0.05], [0.2, 0]]), 0.3, 2, 1)
    n2, q2, parent = refine_quads(nodes, quads, 3)
    assert len(q2) == 9 * len(quads)
    assert len(n2) == (2 * 3 + 1) * (2 * 3 + 1)
    _, a0, _ = mitc4.shape_area_weights(nodes[quads])
    _, a1, _ = mitc4.shape_area_weights(n2[q2])
    assert a1.sum() == pytest.approx(a0.sum())
    np.testing.assert_allclose(np.bincount(parent, a1), a0)


def test_own_solver_matches_opensees_on_a_corrugated_shell():
    from twin.design.fe.opensees import solve_opensees  # the test extra installs OpenSeesPy

    nodes, quads, feet = corrugated_arch()
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[feet] = True
    t = np.where(np.arange(len(quads)) % 2 == 0, 0.001, 0.0015)
    model = ShellModel(nodes, quads, E, NU, t, RHO, FY, fixed, area_load_z=np.full(len(quads), 800.0))
    ours = solve(model).displacements
    ref = solve_opensees(model)
    scale = np.abs(ref[:, :3]).max()
    assert scale > 1e-6
    assert np.abs(ours[:, :3] - ref[:, :3]).max() <= 0.03 * scale
    assert np.abs(ours[:, :3]).max() == pytest.approx(scale, rel=0.03)


def test_mechanism_is_reported_not_returned():
    nodes, quads = grid(1.0, 0.2, 4, 1)
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[0, :3] = True  # one pinned corner: the plate can still spin about it
    with pytest.raises(EvaluationError, match="mechanism"):
        solve(ShellModel(nodes, quads, E, NU, T, RHO, FY, fixed))


# --- discrete Kirchhoff bending (DKQ), the element the structural evaluation uses --------------


def test_dkq_bends_a_clamped_panel_two_elements_wide_exactly_where_mitc4_is_rigid():
    from twin.design.fe.panel import strip_bending

    b, t, q = 0.3, 0.0006, 500.0
    exact = strip_bending(q, b, t, E, NU, "clamped", "movable")["w_m"]
    out = {}
    for bending in ("mitc4", "dkq"):
        nodes, quads = grid(1.2, b, 8, 2)
        fixed = np.zeros((len(nodes), 6), bool)
        fixed[(nodes[:, 1] < 1e-9) | (nodes[:, 1] > b - 1e-9)] = True
        m = ShellModel(nodes, quads, E, NU, t, RHO, FY, fixed, self_weight=False,
                       area_load_z=np.full(len(quads), q), bending=bending)
        mid = np.argmin(np.linalg.norm(nodes - [0.6, b / 2, 0], axis=1))
        out[bending] = -solve(m).displacements[mid, 2] / exact
    assert out["mitc4"] < 0.01  # only transverse shear left: locked
    assert out["dkq"] == pytest.approx(1.0, abs=0.002)


def test_dkq_matches_opensees_shelldkgq_on_a_distorted_plate(distorted_plate):
    pytest.importorskip("openseespy")
    from twin.design.fe.opensees import solve_opensees

    nodes, quads = distorted_plate
    fixed = clamped_at_x0(nodes)
    fixed[nodes[:, 1] < 1e-9, 2] = True
    m = ShellModel(nodes, quads, E, NU, T, RHO, FY, fixed, self_weight=False,
                   area_load_z=np.full(len(quads), 500.0), bending="dkq")
    ours = solve(m).displacements[:, 2]
    ref = solve_opensees(m, element="ShellDKGQ")[:, 2]
    assert np.abs(ours - ref).max() < 1e-9 * np.abs(ref).max()


def test_dkq_cantilever_plate_and_folded_channel_against_beam_theory():
    L, b, P = 1.0, 0.1, 10.0
    nodes, quads = grid(L, b, 20, 2)
    loads, tip = tip_load(nodes, L, P)
    sol = solve(ShellModel(nodes, quads, E, NU, T, RHO, FY, clamped_at_x0(nodes), loads, self_weight=False,
                           bending="dkq"))
    assert sol.displacements[tip, 2].mean() == pytest.approx(-P * L**3 / (3 * E * b * T**3 / 12), rel=0.02)
    sec = np.array([[0.0, 0.05], [0.0, 0.0], [0.06, 0.0], [0.06, 0.05]])
    nodes, quads = extrude_section(sec, L, 40, 4)
    loads, tip = tip_load(nodes, L, P)
    sol = solve(ShellModel(nodes, quads, E, NU, T, RHO, FY, clamped_at_x0(nodes), loads, self_weight=False,
                           bending="dkq", incompatible=True))
    assert sol.displacements[tip, 2].mean() == pytest.approx(-P * L**3 / (3 * E * section_inertia(sec, T)), rel=0.03)


@pytest.mark.parametrize("incompatible", [False, True])
def test_dkq_rigid_body_motions_cost_no_energy_on_a_folded_patch(incompatible):
    sec = np.array([[0.0, 0.0], [0.05, 0.04], [0.1, 0.0]])
    nodes, quads = extrude_section(sec, 0.2, 2, 2)
    nodes = nodes @ np.array([[0.8, 0.6, 0.0], [-0.6, 0.8, 0.0], [0.0, 0.0, 1.0]])
    K = ShellModel(nodes, quads, E, NU, T, RHO, FY, np.ones((len(nodes), 6), bool), bending="dkq",
                   incompatible=incompatible).stiffness_matrix().toarray()
    w, c = np.array([0.3, -0.2, 0.5]), np.array([0.01, 0.02, 0.1])
    u = np.zeros((len(nodes), 6))
    u[:, :3] = c + np.cross(w, nodes)
    u[:, 3:] = w
    assert np.abs(K @ u.reshape(-1)).max() < 1e-6 * np.abs(K).max() * np.abs(u).max()


def test_dkq_constant_curvature_patch_test():
    # a uniform edge moment on a distorted patch clamped on the other side (ν = 0, so the
    # clamp is compatible with cylindrical bending): constant curvature, M everywhere
    nodes, quads = grid(1.0, 1.0, 2, 2)
    nodes[4, :2] += [0.13, -0.08]
    Mx = 5.0  # N·m/m
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[nodes[:, 0] < 1e-9, :] = True
    loads = np.zeros((len(nodes), 6))
    right = np.flatnonzero(nodes[:, 0] > 1 - 1e-9)
    loads[right, 4] = -Mx * np.array([0.25, 0.5, 0.25])[np.argsort(np.argsort(nodes[right, 1]))]
    sol = solve(ShellModel(nodes, quads, E, 0.0, T, RHO, FY, fixed, loads, self_weight=False, bending="dkq"))
    D = E * T**3 / 12
    np.testing.assert_allclose(np.abs(sol.displacements[:, 2]), Mx * nodes[:, 0] ** 2 / (2 * D), rtol=1e-6, atol=1e-12)
    M = sol.extra["M"]  # element frames: the distorted elements' axes are turned; compare the principal moment
    principal = np.abs(0.5 * (M[:, 0] + M[:, 1])) + np.hypot(0.5 * (M[:, 0] - M[:, 1]), M[:, 2])
    np.testing.assert_allclose(principal, Mx, rtol=1e-6)
