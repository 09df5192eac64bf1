"""Waste, fabrication and similarity metrics on hand-computed tiny layouts."""

import numpy as np
import pytest

from twin.design.metrics import TimeModel, cut_edges, fabrication, similarity, support_trend, waste
from twin.records import Piece

SQUARE = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))


def _piece(pid, outline=SQUARE):
    return Piece(pid, outline, 0.001, "aluminium", "white")


def test_waste_of_a_half_used_square_and_an_unused_one():
    stock = {"A": _piece("A"), "B": _piece("B", ((0, 0), (2, 0), (2, 1), (0, 1)))}
    cut = [[(0, 0), (0.5, 0), (0.5, 1), (0, 1)]]
    w = waste({"A": cut}, stock, unused=["B"])
    assert w["offcut_area"] == pytest.approx(0.5)
    assert w["used_area"] == pytest.approx(0.5)
    assert w["unused_area"] == pytest.approx(2.0)
    assert w["waste_ratio"] == pytest.approx(0.5)


def test_cut_edges_are_the_edges_inside_the_sheet():
    cut = np.array([(0, 0), (0.5, 0), (0.5, 1), (0, 1)], float)
    edges = cut_edges(cut, np.array(SQUARE))
    assert len(edges) == 1  # only x = 0.5 is a shear cut; the other three are sheet edges
    a, b = edges[0]
    assert a[0] == pytest.approx(0.5) and b[0] == pytest.approx(0.5)
    # a triangle cut from the square: the diagonal is the one cut
    assert len(cut_edges(np.array([(0, 0), (1, 0), (1, 1)], float), np.array(SQUARE))) == 1


def test_fabrication_counts_and_time_by_hand():
    stock = {"A": _piece("A")}
    cuts = {"A": [np.array([(0, 0), (0.5, 0), (0.5, 1), (0, 1)], float)]}
    m = TimeModel()
    f = fabrication(cuts, stock, n_folds=2, n_manual_folds=1, n_holes=4, n_bolts=2, model=m)
    assert (f["cuts"], f["folds"], f["holes"], f["marks"]) == (1, 2, 4, 2 * 1 + 4)
    assert f["cut_length_m"] == pytest.approx(1.0)
    robot = 6 * m.mark_point + 2 * m.fold
    manual = m.locate + m.cut_setup + 1.0 * m.cut_per_m + 4 * m.drill + 2 * m.bolt + m.manual_fold
    assert f["time_robot_s"] == pytest.approx(robot)
    assert f["time_total_s"] == pytest.approx(robot + manual)


def test_similarity_to_a_plane():
    def plane(p):
        q = np.array(p, float)
        q[:, 2] = 0.0
        return q

    pts = np.array([[0, 0, 0.01], [1, 0, -0.03], [0, 1, 0.0]])
    s = similarity(pts, plane, target_samples=np.array([[5.0, 0, 0]]))
    assert s["mean_m"] == pytest.approx(0.04 / 3)
    assert s["max_m"] == pytest.approx(0.03)
    assert s["hausdorff_m"] == pytest.approx(np.hypot(4.0, 0.03))  # the far sample to (1, 0, -0.03)


def _tapered_corrugation(nx=10, waves=3, L=2.0, pitch=0.4, h0=0.4, h1=0.08):
    """A triangle-wave corrugated cantilever along x, support line at x = 0, depth h0 at
    the support tapering linearly to h1 at the tip; one piece per row of faces."""
    xs = np.linspace(0.0, L, nx + 1)
    ny = 2 * waves + 1
    ys = np.linspace(0.0, waves * pitch, ny)
    h = h0 + (h1 - h0) * xs / L
    V = np.array([[x, y, (j % 2) * hx] for x, hx in zip(xs, h) for j, y in enumerate(ys)])
    idx = np.arange(len(V)).reshape(nx + 1, ny)
    faces = [(idx[i, j], idx[i + 1, j], idx[i + 1, j + 1], idx[i, j + 1]) for i in range(nx) for j in range(ny - 1)]
    face_piece = [i for i in range(nx) for _ in range(ny - 1)]
    return V, faces, face_piece, list(idx[0]), xs, h


def test_support_trend_of_a_tapered_corrugation_with_thinner_sheets_toward_the_tip():
    V, faces, fp, sup, xs, h = _tapered_corrugation()
    t = np.linspace(0.002, 0.0005, 10)  # piece i: row i, thinner away from the support
    r = support_trend(V, faces, fp, ["galvanized_steel"] * 10, t, sup, bins=5)
    d = np.array(r["depth_m"])
    # each band holds 2-3 vertex rows; its peak-to-peak depth lies between their depths
    edges = np.linspace(0, 2.0, 6)
    for k in range(5):
        rows = (xs >= edges[k] - 1e-9) & (xs <= edges[k + 1] + 1e-9)
        assert h[rows].min() - 0.02 <= d[k] <= h[rows].max() + 0.02
    assert np.all(np.diff(d) < 0)
    assert r["spearman"]["depth"] == pytest.approx(-1.0)
    assert r["spearman"]["Et"] == pytest.approx(-1.0)
    assert r["spearman"]["Eth2"] == pytest.approx(-1.0)
    from twin.stock.materials import get_material

    et = np.array(r["Et_N_per_m"]) / get_material("galvanized_steel").youngs_modulus
    assert t[1] < et[0] < t[0] and t[-1] < et[-1] < t[-2]  # area-weighted means of the band's two rows


def test_support_trend_sees_stiffness_rising_away_from_the_support_and_no_depth_on_a_flat_plate():
    V, faces, fp, sup, _, _ = _tapered_corrugation(h0=0.0, h1=0.0)
    t = np.linspace(0.0005, 0.002, 10)
    r = support_trend(V, faces, fp, ["aluminium"] * 10, t, sup, bins=4)
    assert max(r["depth_m"]) < 1e-9
    assert np.isnan(r["spearman"]["depth"])
    assert r["spearman"]["Et"] == pytest.approx(1.0)


def test_support_trend_needs_supports():
    from twin.errors import EvaluationError

    V, faces, fp, _, _, _ = _tapered_corrugation()
    with pytest.raises(EvaluationError, match="support"):
        support_trend(V, faces, fp, ["aluminium"] * 10, [0.001] * 10, [])
