"""DXF files read back with ezdxf: layers, geometry in mm, labels, zero audit errors."""


import ezdxf
import pytest
from fabfixtures import sample_piece

from twin.fab.dxf import LAYERS, write_piece_dxf


def test_dxf_layers_geometry_and_audit(tmp_path):
    p = sample_piece()
    path = write_piece_dxf(p, tmp_path / "dxf" / "P001.dxf")
    assert not list(path.parent.glob(".*.tmp"))
    doc = ezdxf.readfile(path)
    assert not doc.audit().has_errors
    assert doc.header["$INSUNITS"] == 4  # mm
    assert set(LAYERS) <= {layer.dxf.name for layer in doc.layers}
    msp = doc.modelspace()

    cut = msp.query('LWPOLYLINE[layer=="CUT"]')
    assert len(cut) == 1 and cut[0].closed
    pts = [c for v in cut[0].get_points() for c in v[:2]]
    assert pts == pytest.approx([c * 1000 for xy in p.cut for c in xy])

    valley = msp.query('LINE[layer=="FOLD_VALLEY"]')
    mountain = msp.query('LINE[layer=="FOLD_MOUNTAIN"]')
    assert len(valley) == 1 and len(mountain) == 1
    v = next(f for f in p.folds if f.direction == "valley")
    assert (valley[0].dxf.start.x, valley[0].dxf.start.y) == pytest.approx((v.line[0][0] * 1000, v.line[0][1] * 1000))
    assert (valley[0].dxf.end.x, valley[0].dxf.end.y) == pytest.approx((v.line[1][0] * 1000, v.line[1][1] * 1000))

    holes = msp.query('CIRCLE[layer=="DRILL"]')
    assert len(holes) == len(p.drill)
    assert all(c.dxf.radius == pytest.approx(p.hole_diameter * 500) for c in holes)
    assert sorted((round(c.dxf.center.x, 6), round(c.dxf.center.y, 6)) for c in holes) == \
        sorted((round(x * 1000, 6), round(y * 1000, 6)) for x, y in p.drill)

    marks = msp.query('POINT[layer=="MARK"]')
    assert len(marks) == len(p.mark)

    texts = [t.dxf.text for t in msp.query('TEXT[layer=="LABEL"]')]
    assert "P001" in texts and "marker 17" in texts
    # folds numbered in the order they are made: the 30 deg mountain fold first
    assert any(t.startswith("F1 M 30.0") for t in texts) and any(t.startswith("F2 V 40.0") for t in texts)
    # nothing outside the listed layers
    assert {e.dxf.layer for e in msp} <= set(LAYERS)


def test_dxf_without_marker_or_folds(tmp_path):
    p = sample_piece(folds=(), joint_edges=(), marker_id=None)
    doc = ezdxf.readfile(write_piece_dxf(p, tmp_path / "x.dxf"))
    assert not doc.audit().has_errors
    texts = [t.dxf.text for t in doc.modelspace().query("TEXT")]
    assert "marker -" in texts
    assert len(doc.modelspace().query("LINE")) == 0
