"""Polygon helpers against shapely (an independent GEOS implementation) and hand values."""

from __future__ import annotations

import math

import numpy as np
import pytest
import shapely
from hypothesis import given, settings
from hypothesis import strategies as st

from twin.errors import StockError
from twin.stock import geometry as geo

SQUARE = [(0, 0), (1, 0), (1, 1), (0, 1)]
L_SHAPE = [(0, 0), (1, 0), (1, 0.3), (0.3, 0.3), (0.3, 1), (0, 1)]


def rot(points, th, shift=(0.0, 0.0)):
    c, s = math.cos(th), math.sin(th)
    p = np.asarray(points, float)
    return p @ np.array([[c, s], [-s, c]]) + shift


@st.composite
def star_polygons(draw, min_n=3, max_n=9):
    """Simple polygons, star-shaped about the origin (convex or concave), CCW, metres."""
    n = draw(st.integers(min_n, max_n))
    gaps = np.array(draw(st.lists(st.floats(0.2, 1.0), min_size=n, max_size=n)))
    ang = np.cumsum(gaps) / gaps.sum() * 2 * math.pi
    r = np.array(draw(st.lists(st.floats(0.15, 1.0), min_size=n, max_size=n)))
    return np.stack([r * np.cos(ang), r * np.sin(ang)], axis=1)


def test_area_and_orientation():
    assert geo.signed_area(SQUARE) == pytest.approx(1.0)
    assert geo.signed_area(SQUARE[::-1]) == pytest.approx(-1.0)
    assert geo.polygon_area(L_SHAPE) == pytest.approx(1 - 0.7 * 0.7)
    assert geo.is_ccw(SQUARE) and not geo.is_ccw(SQUARE[::-1])
    assert geo.is_ccw(geo.orient_ccw(SQUARE[::-1]))
    # a repeated closing vertex is dropped
    assert len(geo.as_array(SQUARE + [SQUARE[0]])) == 4


def test_simple_and_convex():
    assert geo.is_simple(SQUARE)
    assert not geo.is_simple([(0, 0), (1, 1), (1, 0), (0, 1)])          # bow tie
    assert not geo.is_simple([(0, 0), (1, 0)])
    assert not geo.is_simple([(0, 0), (1, 0), (2, 0)])                  # zero area
    assert geo.is_convex(SQUARE)
    assert geo.is_convex([(0, 0), (0.5, 0), (1, 0), (1, 1), (0, 1)])    # collinear vertex
    assert not geo.is_convex(L_SHAPE)


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.lists(st.tuples(st.floats(-1.1, 1.1), st.floats(-1.1, 1.1)), min_size=1, max_size=30))
def test_points_in_polygon_matches_shapely(poly, pts):
    pts = np.array(pts)
    P = shapely.Polygon(poly)
    ours = geo.points_in_polygon(pts, poly)
    d = shapely.distance(shapely.points(pts), P.boundary)
    clear = d > 1e-9                                                    # boundary points are ambiguous
    ref = shapely.contains_xy(P, pts[:, 0], pts[:, 1])
    assert np.array_equal(ours[clear], ref[clear])


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.lists(st.floats(-1.0, 1.0), min_size=8, max_size=8))
def test_quads_inside_matches_shapely(poly, xy):
    # a convex CCW quad: the hull of four points, when it has four corners
    pts = np.array(xy).reshape(4, 2)
    hull = geo.convex_hull(pts)
    if len(hull) != 4:
        return
    P = shapely.Polygon(poly)
    Q = shapely.Polygon(hull)
    # the test shrinks Q by the tolerance: a sliver thinner than that (hypothesis found a hull
    # 1e-121 m thin) is judged by its centroid alone, which is the contract, not an error
    if Q.area / max(Q.length, 1e-300) < 1e-9:
        return
    ours = bool(geo.quads_inside(hull[None], poly, 1e-12)[0])
    if P.buffer(-1e-7).contains(Q):
        assert ours
    if not P.buffer(1e-7).contains(Q):
        assert not ours


def test_quads_inside_shared_edges_and_reflex_vertex():
    # the L's own arm shares three edges with the outline: inside
    arm = np.array([[0, 0], [1, 0], [1, 0.3], [0, 0.3]], float)
    assert geo.quads_inside(arm[None], L_SHAPE, 1e-9)[0]
    # pushed 1 mm over the reflex corner: outside
    over = arm + [[0, 0], [0, 0], [0, 0.001], [0, 0.001]]
    assert not geo.quads_inside(over[None], L_SHAPE, 1e-9)[0]
    # a quad wholly outside the outline, no edges crossing
    far = arm + [5.0, 5.0]
    assert not geo.quads_inside(far[None], L_SHAPE, 1e-9)[0]


@settings(max_examples=40, deadline=None)
@given(st.floats(0.2, 2.0), st.floats(0.05, 0.19), st.floats(-math.pi, math.pi), st.floats(-3, 3), st.floats(-3, 3))
def test_min_area_frame_of_rotated_rectangle(L, W, th, dx, dy):
    rect = rot([(0, 0), (L, 0), (L, W), (0, W)], th, (dx, dy))
    centre, axes, ext = geo.min_area_frame(rect)
    assert ext == pytest.approx([L, W], rel=1e-9, abs=1e-12)
    assert abs(abs(axes[0] @ [math.cos(th), math.sin(th)]) - 1.0) < 1e-9
    assert centre == pytest.approx(rect.mean(axis=0), abs=1e-9)
    ax = geo.main_axis(rect)
    assert ax[0] > 0 or (ax[0] == 0 and ax[1] > 0)
    assert np.hypot(*ax) == pytest.approx(1.0)


def test_min_area_frame_matches_shapely_oriented_envelope():
    rng = np.random.default_rng(1)
    for _ in range(20):
        pts = rng.normal(size=(9, 2)) * [1.0, 0.4]
        _, _, ext = geo.min_area_frame(pts)
        env = shapely.oriented_envelope(shapely.MultiPoint(pts))
        assert ext[0] * ext[1] == pytest.approx(env.area, rel=1e-9)


def _marker_square(x, y, yaw, size):
    h = size / 2
    c, s = math.cos(yaw), math.sin(yaw)
    return shapely.Polygon(np.array([[-h, -h], [h, -h], [h, h], [-h, h]]) @ np.array([[c, s], [-s, c]]) + [x, y])


@pytest.mark.parametrize("outline", [
    [(0, 0), (0.8, 0), (0.8, 0.3), (0, 0.3)],
    L_SHAPE,
    [(0, 0), (0.5, 0), (0.1, 0.3)],
    rot([(0, 0), (0.6, 0), (0.6, 0.09), (0, 0.09)], 0.7, (2, 1)),     # narrow strip, turned
])
def test_place_marker_fits_with_margin(outline):
    x, y, yaw = geo.place_marker(outline, size=0.06, margin=0.01)
    sq = _marker_square(x, y, yaw, 0.06)
    P = shapely.Polygon(outline)
    assert P.buffer(-0.01 + 1e-9).contains(sq)
    ax = geo.main_axis(outline)
    assert abs(math.cos(yaw) * ax[0] + math.sin(yaw) * ax[1]) == pytest.approx(1.0)


def test_place_marker_prefers_clearance():
    # a long rectangle: the marker sits at its centre
    x, y, _ = geo.place_marker([(0, 0), (1, 0), (1, 0.4), (0, 0.4)])
    assert y == pytest.approx(0.2, abs=1e-3)
    assert x == pytest.approx(0.5, abs=0.04)                            # mid-strip, not at an end


def test_place_marker_too_small_names_piece():
    with pytest.raises(StockError, match=r"piece P7: sheet too small for a 60 mm marker"):
        geo.place_marker([(0, 0), (0.07, 0), (0.07, 0.07), (0, 0.07)], piece_id="P7")
    with pytest.raises(StockError, match="too small"):
        geo.place_marker([(0, 0), (1.0, 0), (1.0, 0.07), (0, 0.07)])   # 70 mm strip, 10 mm margins


@settings(max_examples=60, deadline=None)
@given(star_polygons(), st.lists(st.floats(0.0, 1.0), min_size=2, max_size=2))
def test_chords_inside_matches_shapely(poly, ts):
    # chords between two boundary points, the case the inscribed-quad search asks about
    pq = geo.PolygonQuery(poly, 1e-12)
    P = shapely.Polygon(poly)
    ring = P.exterior
    p = np.array(ring.interpolate(ts[0], normalized=True).coords[0])
    q = np.array(ring.interpolate(ts[1], normalized=True).coords[0])
    if np.hypot(*(p - q)) < 1e-6:
        return
    ours = bool(pq.chords_inside(p[None], q[None])[0])
    inner = shapely.LineString([p + 1e-6 * (q - p), q - 1e-6 * (q - p)])
    if P.covers(inner):
        assert ours
    samples = shapely.points(p + np.linspace(0, 1, 101)[:, None] * (q - p))
    if shapely.distance(samples, P).max() > 1e-6:                    # a part lies clearly outside
        assert not ours


def test_chord_along_an_edge_and_through_a_reflex_vertex():
    pq = geo.PolygonQuery(L_SHAPE, 1e-9)
    p = np.array([[0.0, 0.0], [1.0, 0.3], [0.0, 0.3], [1.0, 0.3]])
    q = np.array([[1.0, 0.0], [0.0, 0.3], [0.3, 1.0], [0.3, 1.0]])
    # along the bottom edge; through the reflex corner along y = 0.3; from (0, 0.3) to the
    # top of the inner arm (inside); across the notch (outside)
    assert pq.chords_inside(p, q).tolist() == [True, True, True, False]


def test_quads_inside_judges_a_sliver_thinner_than_the_tolerance_by_its_centroid():
    """The containment test shrinks the quad by ``tol``: a quad thinner than that has no
    interior left for an outline edge to enter, so its centroid decides (hypothesis found
    such a hull, 1e-121 m thin, reaching out of a triangle).  As thick as a micrometre, the
    same quad pokes out and is outside."""
    tri = np.array([[-0.5, 0.866025404], [-0.5, -0.866025404], [1.0, 0.0]])
    for thick, inside in ((1e-121, True), (1e-6, False)):
        q = np.array([[-1.0, 0.0], [0.0, 0.0], [1.0, 1e-3 * thick], [0.0, thick]])
        hull = geo.convex_hull(q)
        assert len(hull) == 4
        assert bool(geo.quads_inside(hull[None], tri, 1e-12)[0]) is inside
