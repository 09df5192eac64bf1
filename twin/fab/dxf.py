"""DXF drawing of one piece (ezdxf), in millimetres.

One file per piece, the piece frame's origin at the drawing origin, x right, y up, seen from
the piece's top face (the one that carries the marker).  Layers:

==============  ======  =====================================================================
layer           colour  content
==============  ======  =====================================================================
CUT             red     the cut outline: one closed LWPOLYLINE
FOLD_MOUNTAIN   blue    mountain fold lines: LINE, linetype DASHDOT
FOLD_VALLEY     green   valley fold lines: LINE, linetype DASHED
DRILL           magenta drill holes: CIRCLE of the hole radius at each centre, and the relief
                        holes at fan apexes (drilled before the outline is sheared through them)
MARK            cyan    centre-punch points: POINT
LABEL           white   TEXT with the piece id and the marker id (and fold angles)
==============  ======  =====================================================================

``$INSUNITS`` is 4 (mm).  The file is written to a temporary name and renamed, after an ezdxf
audit that must report no errors.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

from twin.errors import FabricationError
from twin.records.fab import PiecePlan

__all__ = ["LAYERS", "write_piece_dxf", "piece_dxf_document"]

#: name -> (ACI colour, linetype)
LAYERS = {
    "CUT": (1, "Continuous"),
    "FOLD_MOUNTAIN": (5, "DASHDOT"),
    "FOLD_VALLEY": (3, "DASHED"),
    "DRILL": (6, "Continuous"),
    "MARK": (4, "Continuous"),
    "LABEL": (7, "Continuous"),
}

_M_TO_MM = 1000.0


def _mm(p) -> tuple[float, float]:
    return (float(p[0]) * _M_TO_MM, float(p[1]) * _M_TO_MM)


def piece_dxf_document(piece: PiecePlan):
    """An ezdxf document of ``piece`` (see the module docstring for layers and units)."""
    import ezdxf
    from ezdxf import units

    if len(piece.cut) < 3:
        raise FabricationError(f"piece {piece.piece_id}: cut outline has {len(piece.cut)} points; expected >= 3")
    doc = ezdxf.new("R2010", setup=["linetypes"])
    doc.units = units.MM
    doc.header["$MEASUREMENT"] = 1  # metric
    doc.header["$PDMODE"] = 35  # points drawn as a circled cross, visible in any viewer
    doc.header["$PDSIZE"] = 2.0
    for name, (colour, ltype) in LAYERS.items():
        doc.layers.add(name, color=colour, linetype=ltype)
    msp = doc.modelspace()
    xs = [p[0] for p in piece.cut]
    ys = [p[1] for p in piece.cut]
    size_mm = min(max(xs) - min(xs), max(ys) - min(ys)) * _M_TO_MM
    h_label = min(40.0, max(6.0, 0.06 * size_mm))  # text scales with the piece, 6..40 mm
    msp.add_lwpolyline([_mm(p) for p in piece.cut], close=True, dxfattribs={"layer": "CUT"})
    for i, f in enumerate(piece.folds):
        layer = "FOLD_MOUNTAIN" if f.direction == "mountain" else "FOLD_VALLEY"
        a, b = _mm(f.line[0]), _mm(f.line[1])
        msp.add_line(a, b, dxfattribs={"layer": layer})
        mid = ((a[0] + b[0]) / 2, (a[1] + b[1]) / 2)
        ang = math.degrees(math.atan2(b[1] - a[1], b[0] - a[0]))
        if ang > 90 or ang <= -90:
            ang -= 180 if ang > 0 else -180
        note = f"F{i + 1} {'M' if f.direction == 'mountain' else 'V'} {math.degrees(f.target_angle_rad):.1f}"
        msp.add_text(note, height=h_label / 2, rotation=ang,
                     dxfattribs={"layer": "LABEL"}).set_placement(mid, align=_align("BOTTOM_CENTER"))
    from twin.fab.piece import HOLE_DIAMETER

    dias = piece.drill_diameters or (piece.hole_diameter or HOLE_DIAMETER,) * len(piece.drill)
    for c, d0 in zip(piece.drill, dias):
        msp.add_circle(_mm(c), d0 / 2 * _M_TO_MM, dxfattribs={"layer": "DRILL"})
    for x, y, d in piece.reliefs:
        msp.add_circle(_mm((x, y)), d / 2 * _M_TO_MM, dxfattribs={"layer": "DRILL"})
    for m in piece.mark:
        msp.add_point(_mm(m), dxfattribs={"layer": "MARK"})
    cx, cy = _centroid([_mm(p) for p in piece.cut])
    label = f"{piece.piece_id}"
    label2 = f"marker {piece.marker_id}" if piece.marker_id is not None else "marker -"
    msp.add_text(label, height=h_label, dxfattribs={"layer": "LABEL"}).set_placement((cx, cy + 1.0), align=_align("BOTTOM_CENTER"))
    msp.add_text(label2, height=h_label * 2 / 3, dxfattribs={"layer": "LABEL"}).set_placement((cx, cy - 1.0), align=_align("TOP_CENTER"))
    return doc


def _align(name: str):
    from ezdxf.enums import TextEntityAlignment

    return getattr(TextEntityAlignment, name)


def _centroid(pts: list[tuple[float, float]]) -> tuple[float, float]:
    a = cx = cy = 0.0
    n = len(pts)
    for i in range(n):
        x0, y0 = pts[i]
        x1, y1 = pts[(i + 1) % n]
        cr = x0 * y1 - x1 * y0
        a += cr
        cx += (x0 + x1) * cr
        cy += (y0 + y1) * cr
    if abs(a) < 1e-12:
        return (sum(p[0] for p in pts) / n, sum(p[1] for p in pts) / n)
    return (cx / (3 * a), cy / (3 * a))


def write_piece_dxf(piece: PiecePlan, path: str | Path) -> Path:
    """Write ``piece`` as a DXF file (mm) at ``path`` via a temporary file and rename.

    Raises :class:`FabricationError` when ezdxf's audit finds errors (nothing is written).
    """
    doc = piece_dxf_document(piece)
    auditor = doc.audit()
    if auditor.has_errors:
        raise FabricationError(f"piece {piece.piece_id}: DXF audit found {len(auditor.errors)} error(s)")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    doc.saveas(tmp)
    os.replace(tmp, path)
    return path
