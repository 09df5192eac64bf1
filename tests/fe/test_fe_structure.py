"""Structural evaluation of face meshes: meshing, joints between pieces, load cases."""

import numpy as np
import pytest

from twin.design.fe import ShellModel, solve
from twin.design.fe.mesh import extrude_section
from twin.design.fe.model import solve_cases
from twin.design.structure import BoltJoint, analyse, build_shell
from twin.records.design import Loads

from fe_cases import clamped_at_x0


def folded_plate_faces(n_pieces: int, length=1.2, nx=6):
    """A V-folded cantilever plate (x along the span) cut into n_pieces along x; vertices
    on the joint lines are shared between pieces, as the form-found mesh has them."""
    sec = np.array([[0.0, 0.0], [0.05, 0.04], [0.1, 0.0]])
    nodes, quads = extrude_section(sec, length, nx, 1)
    per = nx // n_pieces
    face_piece = np.array([min((q // 2) // per, n_pieces - 1) for q in range(len(quads))])
    anchors = np.flatnonzero(nodes[:, 0] < 1e-9)
    return nodes, [tuple(q) for q in quads], face_piece, anchors


def test_load_cases_share_one_factorisation_and_superpose():
    nodes, quads = extrude_section(np.array([[0.0, 0.0], [0.05, 0.04], [0.1, 0.0]]), 1.0, 10, 2)
    fixed = clamped_at_x0(nodes)
    m = ShellModel(nodes, quads, 70e9, 0.33, 0.001, 2680, 193e6, fixed)
    q = np.full(len(quads), 400.0)
    cases = solve_cases(m, {"sw": {}, "snow_only": {"area_load_z": q}, "both": {"area_load_z": q}},
                        self_weight=None)
    np.testing.assert_allclose(cases["both"].displacements, cases["snow_only"].displacements, rtol=1e-10)
    import dataclasses

    only = solve(dataclasses.replace(m, self_weight=False, area_load_z=q))
    sw = solve(m)
    np.testing.assert_allclose(cases["both"].displacements, only.displacements + sw.displacements, atol=1e-12)


def test_one_piece_mesh_equals_the_plain_shell_model():
    nodes, faces, _, anchors = folded_plate_faces(1)
    res = analyse(nodes, faces, np.zeros(len(faces), int), ["aluminium"], [0.001], anchors, Loads(snow=500.0), refine=2)
    assert res["fe"]["joint_springs"] == 0
    assert res["governing"] == "snow"
    # mass: area of the folded sheet × t × ρ
    width = 2 * np.hypot(0.05, 0.04)
    assert res["mass_kg"] == pytest.approx(1.2 * width * 0.001 * 2680, rel=1e-9)
    # reactions carry the whole load
    Rz = res["cases"]["snow"]["reaction_total_N"][2]
    from twin.constants import GRAVITY

    assert Rz == pytest.approx(res["mass_kg"] * GRAVITY + 500.0 * 1.2 * 0.1, rel=1e-6)


def test_bolted_joints_are_softer_than_the_whole_sheet_and_converge_to_it_when_rigid():
    nodes, faces, fp1, anchors = folded_plate_faces(1)
    _, _, fp3, _ = folded_plate_faces(3)
    args = (["aluminium"] * 3, [0.001] * 3, anchors, Loads(snow=500.0))
    whole = analyse(nodes, faces, fp1, *args, refine=2)
    jointed = analyse(nodes, faces, fp3, *args, refine=2)
    assert jointed["fe"]["joint_springs"] > 0
    assert whole["max_deflection_m"] < jointed["max_deflection_m"]
    # bolts 1000x closer and a 1000x stiffer flap: the pieces act as one sheet again
    rigid = analyse(nodes, faces, fp3, *args, refine=2, joint=BoltJoint(spacing=6e-5, rotation_factor=1e3))
    assert rigid["max_deflection_m"] == pytest.approx(whole["max_deflection_m"], rel=0.02)
    # loose bolts (1/1000 of the stiffness): much softer, so the joint model matters
    soft = analyse(nodes, faces, fp3, *args, refine=2, joint=BoltJoint(spacing=60.0))
    assert soft["max_deflection_m"] > 2 * jointed["max_deflection_m"]


def test_bolt_stiffness_follows_en1993_table_6_11():
    # M6 in 1 mm sheet, fu = 330 MPa: k = 24 * 1.25 * (1.5*1/16) * 6 * 330 N/mm
    k = BoltJoint(diameter=0.006).bolt_stiffness(0.001, 330e6)
    assert k == pytest.approx(24 * 1.25 * (1.5 / 16) * 6 * 330 * 1e3)


def test_joint_rotation_stiffness_is_the_flap_strip_and_independent_of_the_mesh():
    # 4 D / e with e = lap / 2: 1 mm aluminium, 15 mm lap
    D = 70e9 * 0.001**3 / (12 * (1 - 0.33**2))
    assert BoltJoint().rotation_stiffness(D) == pytest.approx(4 * D / 0.0075)
    nodes, faces, _, anchors = folded_plate_faces(3)
    fp3 = folded_plate_faces(3)[2]
    from twin.design.structure import build_shell

    per_m = []
    for r in (1, 2, 4):
        model, _, _ = build_shell(nodes, faces, fp3, ["aluminium"] * 3, [0.001] * 3, anchors, refine=r)
        # total rotational stiffness of the joints (sum over node pairs) per metre of joint line
        per_m.append(model.spring_stiffness[:, 3].sum())
    assert per_m[0] == pytest.approx(per_m[1], rel=1e-9) and per_m[1] == pytest.approx(per_m[2], rel=1e-9)


def test_shell_without_supports_is_an_error():
    nodes, faces, fp, _ = folded_plate_faces(1)
    from twin.errors import EvaluationError

    with pytest.raises(EvaluationError, match="support"):
        build_shell(nodes, faces, fp, ["copper"], [0.001], anchors=[])


def test_line_deflection_is_taken_on_shared_vertices_only():
    nodes, faces, fp, anchors = folded_plate_faces(3)
    res = analyse(nodes, faces, fp, ["aluminium"] * 3, [0.001] * 3, anchors, Loads(snow=500.0), refine=2)
    from twin.design.structure import _line_vertices

    lines = _line_vertices(faces)
    d = np.array(res["vertex_deflection_m"])
    assert res["line_deflection_m"] == pytest.approx(d[lines].max())
    # the free corners at the tip are not on a structural line, and panels bulge past the lines
    assert res["line_deflection_m"] <= res["max_deflection_m"]
    tip_corners = [i for i in range(len(nodes)) if i not in set(lines.tolist())]
    assert tip_corners


def test_line_deflection_splits_into_free_edges_and_interior_lines_and_panels_are_the_flanks():
    nodes, faces, fp, anchors = folded_plate_faces(1)
    res = analyse(nodes, faces, fp, ["aluminium"], [0.001], anchors, Loads(snow=500.0), refine=2, panels=True)
    assert res["line_deflection_m"] == pytest.approx(max(res["line_deflection_free_edge_m"],
                                                         res["line_deflection_interior_m"]))
    # a cantilever: its tip (a free edge) moves most; the ridge line inside less
    assert res["line_deflection_free_edge_m"] > res["line_deflection_interior_m"] > 0
    p = res["panels"]
    assert p["panels"] == 2  # the two flanks of the V (77° apart), each one flat panel
    assert p["max_width_m"] == pytest.approx(np.hypot(0.05, 0.04), rel=1e-6)
    assert p["max_membrane_m"] <= p["max_linear_m"]


def test_wind_acts_both_ways_and_uplift_is_resisted_by_the_weight():
    from twin.constants import GRAVITY

    nodes, faces, fp, anchors = folded_plate_faces(1)
    res = analyse(nodes, faces, fp, ["aluminium"], [0.001], anchors, Loads(wind=300.0), refine=2)
    down, up = res["cases"]["wind"], res["cases"]["wind_uplift"]
    plan = 1.2 * 0.1  # the V's projected area
    w = res["mass_kg"] * GRAVITY
    assert down["reaction_total_N"][2] == pytest.approx(w + 300.0 * plan, rel=1e-6)
    assert up["reaction_total_N"][2] == pytest.approx(w - 300.0 * plan, rel=1e-6)


def test_cached_pattern_solver_equals_the_assembled_matrix_solver():
    """solve_cases (stiffness pattern cached per topology, reactions from element matrices)
    against the plainly assembled sparse matrix, on a jointed model; then the same
    topology with other thicknesses reuses the pattern and still agrees."""
    import dataclasses

    from twin.design.fe import model as fem

    nodes, faces, fp3, anchors = folded_plate_faces(3)
    model, _, _ = build_shell(nodes, faces, fp3, ["aluminium"] * 3, [0.001, 0.0008, 0.0012], anchors, refine=2)
    assert len(model.springs) > 0
    cases = {"sw": {}, "snow": {"area_load_z": np.full(len(model.quads), 500.0)},
             "wind": {"pressure": np.full(len(model.quads), 300.0)}}
    for t_scale in (1.0, 1.7):
        m = dataclasses.replace(model, t=model.t * t_scale)
        fast = solve_cases(m, cases)
        ref = fem._solve_cases_scipy(m, cases)
        for name in cases:
            a, b = fast[name], ref[name]
            np.testing.assert_allclose(a.displacements, b.displacements, rtol=0, atol=1e-7 * np.abs(b.displacements).max())
            np.testing.assert_allclose(a.reactions, b.reactions, rtol=0, atol=1e-7 * np.abs(b.reactions).max())
            np.testing.assert_allclose(a.von_mises, b.von_mises, rtol=1e-6, atol=1e-7 * b.von_mises.max())
            assert a.mass == pytest.approx(b.mass, rel=1e-12)
    # the lower triangle the pattern fills equals the assembled free-free stiffness
    pat = fem._pattern(model)
    ke = model.element_stiffness()
    vals = np.bincount(pat.slots, weights=fem._entry_data(ke, model.spring_stiffness), minlength=pat.nnz + 1)[: pat.nnz]
    import scipy.sparse as sp

    A = sp.coo_matrix((vals, (np.array(pat.M.I).ravel(), np.array(pat.M.J).ravel())), shape=pat.M.size).toarray()
    K = model.stiffness_matrix(ke)
    ref = np.tril(K[pat.free][:, pat.free].toarray())
    assert np.abs(A - ref).max() <= 1e-12 * np.abs(ref).max()


def _polygon_area(X, n):
    return 0.5 * float(sum(np.cross(X[i], X[(i + 1) % len(X)]) @ n for i in range(len(X))))


def test_non_convex_faces_mesh_into_convex_quads():
    """A dart quad and a pentagon with a reflex corner (faces the loop's forms have): every
    FE quad convex (a positive Jacobian, which the centroid split could not give them), the
    quads tile the face (areas add up) and each face edge keeps its mid-point node."""
    from twin.design.structure import _split_faces, _turns
    from twin.stock.geometry import vector_areas

    def _quads_convex(Q):
        return (_turns(Q, vector_areas(Q)) > 0).all(axis=-1)

    dart = np.array([[0.0, 0.0, 0.0], [0.4, 0.1, 0.0], [0.1, 0.12, 0.0], [0.05, 0.5, 0.0]])  # reflex at 2
    penta = np.array([[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [0.5, 0.4, 0.0], [0.3, 0.1, 0.0], [0.0, 0.4, 0.0]])
    R = np.linalg.qr(np.random.default_rng(3).normal(size=(3, 3)))[0]  # in a tilted plane
    for X in (dart, penta):
        V = X @ R.T + np.array([1.0, 2.0, 3.0])
        n = R @ np.array([0.0, 0.0, 1.0])
        centroid_split = np.stack([np.stack([V[j], 0.5 * (V[j] + V[(j + 1) % len(V)]), V.mean(0),
                                             0.5 * (V[j - 1] + V[j])]) for j in range(len(V))])
        assert not _quads_convex(centroid_split).all()  # the old split inverts one
        Q, owner = _split_faces(V, [tuple(range(len(V)))])
        assert _quads_convex(Q).all() and (owner == 0).all()
        assert sum(_polygon_area(q, n) for q in Q) == pytest.approx(_polygon_area(V, n), rel=1e-12)
        nodes = Q.reshape(-1, 3)
        for j in range(len(V)):
            mid = 0.5 * (V[j] + V[(j + 1) % len(V)])
            assert np.min(np.linalg.norm(nodes - mid, axis=1)) < 1e-12
