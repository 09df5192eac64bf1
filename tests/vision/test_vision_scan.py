"""Scan round trip: render stock at the station, scan it back, compare with the truth."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from twin.errors import ScanError
from twin.records import Piece
from twin.vision.camera import load_camera
from twin.vision.scan import SideInfo, load_side_file, scan_image
from twin.vision.station import Placement, layout_pieces, load_station

import vision_testdata

pytestmark = pytest.mark.render


@pytest.fixture(scope="module")
def station():
    from twin.vision.render import StationRenderer

    cam, st = load_camera(), load_station()
    r = StationRenderer(cam, st)
    yield cam, st, r
    r.close()


def _vertex_errors(scanned: np.ndarray, truth: np.ndarray) -> np.ndarray:
    d = np.linalg.norm(scanned[:, None, :] - truth[None, :, :], axis=2)
    return np.concatenate([d.min(axis=1), d.min(axis=0)])


def test_scan_round_trip(station):
    from twin.vision.render import view_polygon
    from twin.stock.validate import validate_pieces

    cam, st, r = station
    ps = vision_testdata.pieces(10, seed=7)
    placed, _ = layout_pieces(ps, st, np.random.default_rng(7), view=view_polygon(cam))
    img, truth = r.render(placed, seed=1)
    side = {p.marker_id: SideInfo(metal=p.metal, thickness=p.thickness) for p in ps}
    scanned, warns = scan_image(img, cam, "f.png", side)
    assert not [w for w in warns if "border" not in w]
    tm = {p.marker_id: p for p in truth.pieces}
    assert sorted(p.marker_id for p in scanned) == sorted(tm)
    errs = []
    for p in scanned:
        t = tm[p.marker_id]
        st_out = np.array(p.scan["outline_station"])
        assert len(st_out) == len(t.outline_station)           # same polygon, vertex for vertex
        errs.append(_vertex_errors(st_out, np.array(t.outline_station)))
        assert p.colour == t.colour
        assert (p.metal, p.thickness) == (t.metal, t.thickness)
        # piece frame = marker frame: the truth outline expressed in the marker frame
        x, y, _, yaw = t.marker_pose_station
        R = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]])
        local_truth = (np.array(t.outline_station) - [x, y]) @ R.T
        assert np.max(_vertex_errors(np.array(p.outline), local_truth)) < 1.5e-3
        assert p.marker_pose == (0.0, 0.0, 0.0)
    errs = np.concatenate(errs)
    assert np.percentile(errs, 95) < 1.0e-3
    # what the stock stage accepts
    validate_pieces(scanned)


def test_unknown_properties_without_side_file(station):
    cam, st, r = station
    p = vision_testdata.pieces(1, seed=2)[0]
    img, _ = r.render([Placement(p, 0.45, 0.3, 0.2)], seed=0)
    scanned, _ = scan_image(img, cam, "f.png")
    assert len(scanned) == 1
    assert scanned[0].metal == "unknown" and scanned[0].thickness is None
    assert scanned[0].scan["image"] == "f.png"


def test_touching_sheets_are_an_error_naming_the_markers(station):
    cam, st, r = station
    a = Piece(id="A", outline=((0, 0), (0.2, 0), (0.2, 0.15), (0, 0.15)), thickness=0.001, metal="copper",
              colour="white", marker_id=5, marker_pose=(0.1, 0.075, 0.0))
    b = Piece(id="B", outline=a.outline, thickness=0.001, metal="copper", colour="white", marker_id=9,
              marker_pose=(0.1, 0.075, 0.0))
    img, _ = r.render([Placement(a, 0.3, 0.3, 0.0), Placement(b, 0.5, 0.3, 0.0)], seed=0)
    with pytest.raises(ScanError, match=r"touch.png: markers 5 and 9 lie on one outline"):
        scan_image(img, cam, "touch.png")


def test_side_files(tmp_path):
    (tmp_path / "s.json").write_text(json.dumps({"17": {"metal": "copper", "thickness": 0.001}}))
    assert load_side_file(tmp_path / "s.json")[17] == SideInfo(metal="copper", thickness=0.001)
    (tmp_path / "s.csv").write_text("marker_id,metal,thickness_mm\n17,aluminium,1.5\n")
    assert load_side_file(tmp_path / "s.csv")[17] == SideInfo(metal="aluminium", thickness=0.0015)
    (tmp_path / "bad.csv").write_text("marker_id,metal,thickness_mm\n17,unobtainium,1.5\n")
    with pytest.raises(ScanError, match=r"bad.csv:2: metal 'unobtainium'"):
        load_side_file(tmp_path / "bad.csv")
    (tmp_path / "mm.json").write_text(json.dumps({"3": {"thickness": 1.5}}))
    with pytest.raises(ScanError, match="implausible"):
        load_side_file(tmp_path / "mm.json")


def test_scan_and_recognise_through_a_distorting_lens():
    from dataclasses import replace

    from twin.vision.recognise import recognise
    from twin.vision.render import StationRenderer, view_polygon

    cam = replace(load_camera(), dist=(-0.1, 0.02, 0.0, 0.0, 0.0))
    st = load_station()
    ps = vision_testdata.pieces(6, seed=11)
    placed, _ = layout_pieces(ps, st, np.random.default_rng(11), view=view_polygon(cam))
    with StationRenderer(cam, st) as r:
        img, truth = r.render(placed, seed=2)
    side = {p.marker_id: SideInfo(thickness=p.thickness) for p in ps}
    scanned, _ = scan_image(img, cam, "lens.png", side)
    tm = {p.marker_id: p for p in truth.pieces}
    assert sorted(p.marker_id for p in scanned) == sorted(tm)
    errs = np.concatenate([_vertex_errors(np.array(p.scan["outline_station"]), np.array(tm[p.marker_id].outline_station))
                           for p in scanned])
    assert np.percentile(errs, 95) < 1.0e-3
    det = recognise(img, cam, thickness=lambda m: tm[m].thickness)
    for m in det.markers:
        x, y, _, _ = tm[m.marker_id].marker_pose_station
        assert math.hypot(m.position_m[0] - x, m.position_m[1] - y) < 0.25e-3
