"""The fabrication package on disk: read a solution directory, write ``FAB/``.

``FAB/`` holds ``plan.json`` (:class:`twin.records.FabPlan`), ``dxf/<piece>.dxf``,
``krl/<NAME>.src`` + ``.dat`` + ``<NAME>.motion.json`` (the :class:`twin.records.MotionPlan` the
program was generated from; NAME is the piece id made a KRL identifier, e.g. ``S00-001`` ->
``S00_001``), ``assembly.json`` and ``cutlist.html``.  The summary names the pieces whose
programs have targets beyond the arm's reach, with how many (:func:`twin.fab.motion.reach_violations`),
how many pieces are laid elsewhere on the station (or marked in two set-ups) so the marker reaches
them, and any marks left to the operator (:func:`twin.fab.poses.marking_layout`); those notes go
into the pieces' ``notes`` in ``plan.json`` too.  Everything is written into a temporary
sibling directory that replaces ``FAB`` only when complete, so a failed command leaves the
previous package (or nothing) behind.
"""

from __future__ import annotations

import dataclasses
import shutil
import tempfile
from pathlib import Path
from typing import TYPE_CHECKING, Any

from twin.errors import FabricationError, RecordError
from twin.fab.plan import Bolt, PieceSource, assembly_record
from twin.records import read_json, write_json_atomic
from twin.records.fab import FabPlan

if TYPE_CHECKING:
    from twin.records.formfind import FormFound

__all__ = ["find_solution", "read_meshgraph", "layout_order", "load_sources", "write_package", "file_stem"]

_USABLE_STATES = ("available", "reserved")


def file_stem(piece_id: str) -> str:
    """A file name for a piece id or placement key (``P001#1/2`` -> ``P001_1_2``)."""
    import re

    return re.sub(r"[^A-Za-z0-9_.\-]", "_", piece_id) or "_"


def find_solution(path: str | Path) -> tuple[Path, FormFound, dict | None]:
    """``(directory, form-found record, layout dict or None)`` of a solution/layout/selection dir.

    Accepts a directory holding ``formfound.json``, or one whose single sub-directory does
    (a selection directory).  Missing files or a foreign schema raise a clear error.
    """
    d = Path(path)
    if not d.is_dir():
        raise FabricationError(f"{d}: not a directory (expected a solution, layout or selection directory)")
    cand = d / "formfound.json"
    if not cand.exists():
        subs = [s for s in sorted(d.iterdir()) if (s / "formfound.json").exists()]
        if len(subs) != 1:
            raise FabricationError(
                f"{d}: incomplete solution directory: no formfound.json"
                + (f" (and {len(subs)} sub-directories have one; name one)" if subs else "")
            )
        d, cand = subs[0], subs[0] / "formfound.json"
    try:
        from twin.records.formfind import FormFound
    except ImportError:  # pragma: no cover - the design stage's record module is missing
        raise FabricationError("cannot read formfound.json: the design stage's records (twin.records.formfind) "
                               "are not installed") from None
    try:
        ff = FormFound.from_dict(read_json(cand))
    except RecordError as exc:
        raise RecordError(f"{cand}: {exc}") from None
    layout = read_json(d / "layout.json") if (d / "layout.json").exists() else None
    return d, ff, layout


def read_meshgraph(d: str | Path) -> dict | None:
    """``DIR/meshgraph.json`` (``twin design layout``) as a dict, or ``None`` when absent."""
    p = Path(d) / "meshgraph.json"
    return read_json(p) if p.exists() else None


def layout_order(layout: dict | None) -> list[str] | None:
    """Placement keys strip by strip, slot by slot (the assembly order), or ``None``."""
    if layout is None:
        return None
    from twin.records.design import Layout

    try:
        lay = Layout.from_dict(layout)
    except RecordError as exc:
        raise RecordError(f"layout.json: {exc}") from None
    return [pp.key for strip in lay.strips for pp in sorted(strip, key=lambda pp: pp.slot)]


def load_sources(ff: FormFound, layout: dict | None = None, stock: str | Path | None = None,
                 db: str | None = None, meshgraph: dict | None = None) -> dict[str, PieceSource]:
    """Metal, thickness, marker and stock outline per placement key / piece id.

    Layout and mesh graph (its per-placement stock outlines) first, then the stock file, then
    the inventory (later sources override earlier ones where they know more).  With ``db``, every piece must exist and still be available
    or reserved; a piece already cut, folded or assembled is refused.
    """
    out: dict[str, dict[str, Any]] = {}
    if layout is not None:
        from twin.records.design import Layout

        try:
            lay = Layout.from_dict(layout)
        except RecordError as exc:
            raise RecordError(f"layout.json: {exc}") from None
        for pp in lay.placed():
            if pp.metal and pp.thickness:
                rec = {"metal": pp.metal, "thickness": pp.thickness}
                out.setdefault(pp.key, {}).update(rec)
                out.setdefault(pp.piece_id, {}).update(rec)
    if meshgraph is not None:
        from twin.records.design import MeshGraph

        try:
            g = MeshGraph.from_dict(meshgraph)
        except RecordError as exc:
            raise RecordError(f"meshgraph.json: {exc}") from None
        for k, key in enumerate(g.pieces):
            rec = {"metal": g.piece_metal[k], "thickness": g.piece_thickness[k]}
            if k < len(g.outlines) and g.outlines[k]:
                rec["outline"] = tuple(tuple(v) for v in g.outlines[k])
            out.setdefault(key, {}).update({kk: v for kk, v in rec.items() if v})
    ids = sorted({p.piece_id for p in ff.pieces})
    stock_pieces = {}
    if stock is not None:
        from twin.stock.io import load_stock

        stock_pieces = {p.id: p for p in load_stock(stock)}
    if db is not None:
        from twin.stock.inventory import Inventory

        inv = Inventory.open(db, create=False)
        try:
            for pid in ids:
                item = inv.get(pid)
                state = getattr(item.state, "value", item.state)
                if state not in _USABLE_STATES:
                    raise FabricationError(f"piece {pid}: no longer available in the inventory (state {state}); "
                                           f"expected {' or '.join(_USABLE_STATES)}")
                stock_pieces[pid] = item.piece
        finally:
            inv.close()
    for pid, pc in stock_pieces.items():
        rec = {"outline": tuple(pc.outline), "marker_id": pc.marker_id,
               "marker_pose": None if pc.marker_pose is None else tuple(pc.marker_pose)}
        if pc.metal and pc.metal != "unknown":
            rec["metal"] = pc.metal
        if pc.thickness:
            rec["thickness"] = pc.thickness
        out.setdefault(pid, {}).update(rec)
    for p in ff.pieces:  # placement keys inherit their stock piece's facts
        if p.key and p.key != p.piece_id and p.piece_id in out:
            out.setdefault(p.key, {})
            for k, v in out[p.piece_id].items():
                out[p.key].setdefault(k, v)
    sources = {}
    for k, rec in out.items():
        if "metal" in rec and "thickness" in rec:
            sources[k] = PieceSource(rec["metal"], float(rec["thickness"]), rec.get("marker_id"),
                                     rec.get("marker_pose"), rec.get("outline"))
    return sources


def write_package(plan: FabPlan, ff: FormFound | None, bolts: list[Bolt], out: str | Path,
                  title: str = "Cut list") -> dict[str, Any]:
    """Write the whole package into ``out`` (replacing it atomically); returns a summary."""
    from twin.fab.cutlist import write_cutlist
    from twin.fab.dxf import write_piece_dxf
    from twin.fab.krl import write_krl
    from twin.fab.motion import motion_plan_for_piece, reach_violations
    from twin.stock.materials import get_material

    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    try:
        n_krl = 0
        out_of_reach, relocated, by_hand = {}, {}, {}
        motions = []
        for p in plan.pieces:
            mp = motion_plan_for_piece(p, get_material(p.metal).density)
            far = reach_violations(mp)
            if far:
                out_of_reach[p.piece_id] = len(far)
            for note in mp.notes:
                if note.startswith("marking: "):
                    relocated[p.piece_id] = note[len("marking: "):]
                elif note.startswith("marks by hand"):
                    by_hand[p.piece_id] = note
            motions.append(mp)
        # the motion plans' handling notes (a piece laid elsewhere on the station, marks by hand) go
        # into the plan too, for the workshop and the rehearsal
        plan = dataclasses.replace(plan, pieces=tuple(
            dataclasses.replace(p, notes=p.notes + tuple(n for n in mp.notes if n not in p.notes),
                                handling=mp.handling, handling_reason=mp.handling_reason)
            for p, mp in zip(plan.pieces, motions)))
        write_json_atomic(tmp / "plan.json", plan.to_dict())
        for p, mp in zip(plan.pieces, motions):
            write_piece_dxf(p, tmp / "dxf" / f"{file_stem(p.piece_id)}.dxf")
            write_krl(mp, tmp / "krl")
            write_json_atomic(tmp / "krl" / f"{mp.name}.motion.json", mp.to_dict())
            n_krl += 1
        write_json_atomic(tmp / "assembly.json", assembly_record(plan, ff, bolts))
        write_cutlist(plan, tmp / "cutlist.html", title)
        if out.exists():
            old = out.with_name(f".{out.name}.old")
            if old.exists():
                shutil.rmtree(old)
            out.rename(old)
            tmp.rename(out)
            shutil.rmtree(old)
        else:
            tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    folds = [f for p in plan.pieces for f in p.folds]
    dies: dict[str, dict[str, int]] = {}
    for f in folds:
        d = dies.setdefault(f.die.name if f.die is not None else "by hand", {"robot": 0, "manual": 0})
        d["robot" if f.robot_ok else "manual"] += 1
    return {
        "pieces": len(plan.pieces),
        "folds": len(folds),
        "robot_folds": sum(f.robot_ok for f in folds),
        "manual_folds": sum(not f.robot_ok for f in folds),
        "dies": dies,
        "bolts": len(bolts),
        "max_hole_pair_error_mm": max((b.error for b in bolts), default=0.0) * 1e3,
        "unbolted_joints": len(plan.extra.get("unbolted_joints", ())),
        "krl_programs": n_krl,
        "out_of_reach": out_of_reach,
        "marking_relocated": len(relocated),
        "marks_by_hand": by_hand,
        "strokes": sum(len(f.strokes) for f in folds if f.robot_ok),
        "out": str(out),
    }
