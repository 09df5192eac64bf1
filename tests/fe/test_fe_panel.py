"""The large-deflection strip (local panel check) against plate theory and OpenSees."""

import numpy as np
import pytest

from twin.design.fe import ShellModel, solve
from twin.design.fe.mesh import grid
from twin.design.fe.panel import _shape, strip_bending
from twin.errors import EvaluationError

E, NU = 200e9, 0.3


@pytest.mark.parametrize("edges,coef,mcoef", [("clamped", 1.0, 1 / 12), ("simply_supported", 5.0, 1 / 8)])
def test_small_load_or_movable_edges_is_linear_plate_theory(edges, coef, mcoef):
    b, t, q = 0.3, 0.002, 500.0
    D = E * t**3 / (12 * (1 - NU**2))
    mov = strip_bending(q, b, t, E, NU, edges, "movable")
    assert mov["w_m"] == pytest.approx(coef * q * b**4 / (384 * D), rel=1e-9)
    assert mov["stress_Pa"] == pytest.approx(6 * mcoef * q * b**2 / t**2, rel=1e-9)
    # a deflection far below the thickness: membrane action negligible
    tiny = strip_bending(1e-3 * q, b, t, E, NU, edges, "immovable")
    assert tiny["w_m"] == pytest.approx(tiny["w_linear_m"], rel=1e-3)


@pytest.mark.parametrize("edges", ["clamped", "simply_supported"])
def test_thin_sheet_with_immovable_edges_is_a_membrane(edges):
    # 0.5 mm x 0.6 m flank, 0.5 kPa: w/t >> 1; string: S^3 = C q^2 b^2 / 24, w = q b^2 / (8 S)
    b, t, q = 0.6, 0.0005, 500.0
    C = E * t / (1 - NU**2)
    S = (C * q**2 * b**2 / 24) ** (1 / 3)
    r = strip_bending(q, b, t, E, NU, edges, "immovable")
    assert r["w_m"] == pytest.approx(q * b**2 / (8 * S), rel=0.05 if edges == "clamped" else 0.01)
    assert r["w_m"] < r["w_linear_m"] / 20
    assert r["tension_N_per_m"] == pytest.approx(S, rel=0.1)


@pytest.mark.parametrize("edges", ["clamped", "simply_supported"])
def test_closed_form_solves_the_beam_column_equation_and_its_boundary_conditions(edges):
    b, t, q = 0.4, 0.001, 800.0
    r = strip_bending(q, b, t, E, NU, edges, "immovable")
    D = E * t**3 / (12 * (1 - NU**2))
    S = r["tension_N_per_m"]
    x = np.linspace(0, b, 4001)
    w = _shape(S, q, b, D, edges, x)
    h = x[1] - x[0]
    d2 = np.gradient(np.gradient(w, h), h)
    d4 = np.gradient(np.gradient(d2, h), h)
    inner = slice(200, -200)
    np.testing.assert_allclose(D * d4[inner] - S * d2[inner], q, rtol=2e-3)
    assert abs(w[0]) < 1e-12 and abs(w[-1]) < 1e-12
    if edges == "clamped":
        assert abs(w[1] / h) < 0.01 * 4 * r["w_m"] / b  # flat at the edge (a parabola's slope: 4 w / b)
    # the tension is the stretch of the deflected strip (edges immovable)
    stretch = E * t / (1 - NU**2) / (2 * b) * np.trapezoid(np.gradient(w, h) ** 2, x)
    assert stretch == pytest.approx(S, rel=1e-3)


def test_strip_matches_a_geometrically_nonlinear_shell_analysis():
    """OpenSees ASDShellQ4 (corotational), a 4:1 plate clamped on its long edges."""
    pytest.importorskip("openseespy")
    from twin.design.fe.opensees import solve_opensees

    t, b, q = 0.001, 0.3, 2000.0
    nodes, quads = grid(4 * b, b, 24, 10)
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[(nodes[:, 1] < 1e-9) | (nodes[:, 1] > b - 1e-9)] = True
    m = ShellModel(nodes, quads, E, NU, t, 7850, 250e6, fixed, self_weight=False, area_load_z=np.full(len(quads), q))
    mid = np.argmin(np.linalg.norm(nodes - [2 * b, b / 2, 0], axis=1))
    u = solve_opensees(m, nonlinear=True, steps=8)
    r = strip_bending(q, b, t, E, NU, "clamped", "immovable")
    assert -u[mid, 2] == pytest.approx(r["w_m"], rel=0.02)
    assert r["w_m"] < 0.6 * r["w_linear_m"]  # membrane action halves it here
    lin = solve(m).displacements[mid, 2]
    assert -lin == pytest.approx(r["w_linear_m"], rel=0.05)


def test_bad_strip_input_is_refused():
    with pytest.raises(EvaluationError, match="edges"):
        strip_bending(500, 0.3, 0.001, E, NU, edges="free")
    with pytest.raises(EvaluationError, match="b"):
        strip_bending(500, -0.3, 0.001, E, NU)
