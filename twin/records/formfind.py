"""Form-finding record: the relaxed 3D shell and, per piece, what is cut and folded.

SI units: m and rad.  Piece-frame coordinates are the stock piece's own 2D frame
(:attr:`twin.records.Piece.outline`); 3D coordinates are the design's world frame.

``FormFound.to_dict()`` is the ``formfound.json`` format::

    {"schema": "twin.formfound/1",
     "residuals": {"max_planarity_mm", "max_target_distance_mm", "mean_target_distance_mm",
                   "boundary_violations", "max_edge_mismatch_mm", ...},
     "pieces": [{"piece_id", "cut_outline", "fold_lines", "faces_3d", ...}],
     "vertices", "faces", "face_piece", ...}

(the nested piece dicts carry no schema tag of their own).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from twin.records._base import Record

__all__ = ["FormFoundPiece", "FormFound", "RESIDUAL_KEYS"]

#: Residual keys every ``formfound.json`` has (mm, counts); more may follow.
RESIDUAL_KEYS = ("max_planarity_mm", "max_target_distance_mm", "mean_target_distance_mm",
                 "boundary_violations", "max_edge_mismatch_mm")


@dataclass(frozen=True)
class FormFoundPiece(Record):
    """One placed piece after form-finding.

    Attributes:
        piece_id: stock piece id.
        key: placement key (``"P001"``, or ``"P001#1/2"`` for a fragment).
        cut_outline: what is cut from the sheet: the flat pattern of the piece's faces plus
            its joint-overlap flaps, CCW, piece frame (m), (k, 2); inside the stock outline.
        fold_lines: fold lines, piece frame (m), each ``((x0, y0), (x1, y1))``.
        fold_kinds: ``"mountain"`` or ``"valley"`` per fold line (seen from the side the
            target surface's normal points to), as form-found: a fold bent against the kind
            the mesh graph assigned it is given as it is bent (the residuals'
            ``mountain_valley_violations`` count those); a flat one keeps its assignment.
        fold_angles: bend angle reached per fold line (rad, 0 flat, > 0), unsigned.
        faces_3d: the piece's faces in 3D (m), each a polygon ``((x, y, z), ...)``.
        faces_2d: the same faces flat, piece frame (m), vertex for vertex.
        flaps: the overlap flaps, each a polygon in the piece frame (m).
    """

    SCHEMA = "twin.formfound_piece/1"

    piece_id: str
    cut_outline: tuple[tuple[float, float], ...]
    fold_lines: tuple[tuple[tuple[float, float], tuple[float, float]], ...]
    faces_3d: tuple[tuple[tuple[float, float, float], ...], ...]
    key: str = ""
    fold_kinds: tuple[str, ...] = ()
    fold_angles: tuple[float, ...] = ()
    faces_2d: tuple[tuple[tuple[float, float], ...], ...] = ()
    flaps: tuple[tuple[tuple[float, float], ...], ...] = ()


@dataclass(frozen=True)
class FormFound(Record):
    """The form-found shell.

    Attributes:
        residuals: the figures of :data:`RESIDUAL_KEYS` (mm / counts) and more
            (``max_isometry_mm``, ``max_fold_angle_error_deg``, ``mountain_valley_violations``,
            ``max_anchor_error_mm``).
        pieces: per placed piece, in mesh-graph order.
        vertices: relaxed 3D vertices (m), (n, 3); shared by neighbouring pieces.
        faces: vertex-index polygons (CCW seen from the target's normal side).
        face_piece: index into :attr:`pieces` per face.
        anchors: vertex indices held exactly at the supports.
        supports: every supported vertex: ``anchors`` and those that may slide along the
            support line (what a structural model should support).
        scene: scene name; solver: ``"projective"`` or ``"dr"``.
        converged: the solver's stop test held; iterations, seconds: its effort.
    """

    SCHEMA = "twin.formfound/1"

    residuals: dict
    pieces: tuple[FormFoundPiece, ...]
    vertices: tuple[tuple[float, float, float], ...] = ()
    faces: tuple[tuple[int, ...], ...] = ()
    face_piece: tuple[int, ...] = ()
    anchors: tuple[int, ...] = ()
    supports: tuple[int, ...] = ()
    scene: str = ""
    solver: str = ""
    converged: bool = False
    iterations: int = 0
    seconds: float = 0.0
    stats: dict = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """The ``formfound.json`` shape (nested pieces without their own schema tag)."""
        out = super().to_dict()
        for p in out["pieces"]:
            p.pop("schema", None)
        return out

    def obj_text(self) -> str:
        """Wavefront OBJ of the 3D shell: one group per piece, polygon faces."""
        lines = [f"# twin form-found shell {self.scene}".rstrip(), f"# solver {self.solver}"]
        lines += [f"v {x:.6f} {y:.6f} {z:.6f}" for x, y, z in self.vertices]
        by_piece: dict[int, list[int]] = {}
        for fi, pc in enumerate(self.face_piece):
            by_piece.setdefault(int(pc), []).append(fi)
        for pc in sorted(by_piece):
            name = self.pieces[pc].key or self.pieces[pc].piece_id
            lines.append(f"g {name.replace(' ', '_')}")
            for fi in by_piece[pc]:
                lines.append("f " + " ".join(str(int(v) + 1) for v in self.faces[fi]))
        return "\n".join(lines) + "\n"

    def write_obj(self, path: str | Path) -> Path:
        """Write :meth:`obj_text` to ``path`` via a temporary file and rename."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(f".{path.name}.tmp")
        tmp.write_text(self.obj_text())
        tmp.replace(path)
        return path
