"""The fabrication plan of a form-found solution: ``FAB/plan.json``, DXF, KRL, assembly, cut list.

Input: a solution or layout directory with ``formfound.json`` (:class:`twin.records.FormFound`)
and, for each piece's metal and thickness, ``layout.json`` (:class:`twin.records.Layout`) or a
stock file / the inventory (which also give the stock outline and the marker).

Per piece (piece frame, m):

* cut = the form-found cut outline (faces + overlap flaps), checked inside the stock outline;
* folds = the form-found fold lines with their bend angles; mountain/valley are turned from
  the form-finder's view (the target surface's normal side) into the piece's top-face view
  (the face the piece frame looks at from +z; a piece whose pattern faces run clockwise lies
  the other way up, and its folds swap);
* drill = bolt holes of the folded overlaps, per joint the largest bolt of the series its lap
  width takes (EN 1993-1-3 edge distance 1.5 d0 plus the cut tolerance, :func:`twin.fab.piece.bolt_for_lap`):
  on each overlap flap, on the flap's centre line
  (half the flap width from its fold edge), spaced like :func:`twin.fab.piece.drill_row`, rows
  staggered on alternate joints; the neighbour gets the matching holes in its face;
* every hole pair is checked in 3D: the owner's flap is mapped through its face's rigid
  2D->3D transform and folded about the joint edge onto the neighbour's face plane, the
  neighbour's hole through its face's transform; they must meet within
  :data:`HOLE_PAIR_TOLERANCE` (1 mm), else :class:`FabricationError` names both pieces;
* the flap folds: a folded overlap is bent along the flap's edge by the angle between the two
  pieces' faces at the joint (the flap turned from its own face's plane onto the neighbour's),
  planned like any fold (``FoldSpec.joint`` names the neighbour);
* marks, grip, fold plans: :func:`twin.fab.piece.plan_piece`, which also corrects the flat
  pattern for the bend allowance (:func:`twin.fab.flat.flat_pattern`): cut, fold lines and
  holes are drawn where they must be cut so that, bent with the real inside radius, the faces
  land on the design's; the 3D hole check above is done on the sharp-fold (design) geometry,
  which the corrected pattern reproduces after bending, and the bolts carry the corrected holes.

Assembly: pieces in layout order (strip by strip, slot by slot); each step lists the pieces it
joins that are already in place and the bolts of each joint.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from twin.errors import FabricationError
from twin.fab.piece import BOLT_SERIES, HOLE_DIAMETER, MAX_PITCH, bolt_for_lap, min_edge_distance, plan_piece
from twin.fab.springback import SpringbackTable, default_table
from twin.fab.tooling import DIE_SET
from twin.records.fab import FabPlan, RobotSpec, Tooling
from twin.stock.geometry import vector_areas

if TYPE_CHECKING:  # the design stage's record; imported where it is used
    from twin.records.formfind import FormFound, FormFoundPiece

__all__ = ["HOLE_PAIR_TOLERANCE", "DEVELOP_TOLERANCE", "PieceSource", "Bolt", "FlapFold", "joint_holes",
           "joint_geometry", "check_pattern_develops", "build_plan", "assembly_record"]

#: Drill holes of a joint must meet within this distance after folding (m).
HOLE_PAIR_TOLERANCE = 0.001
#: A face's flat pattern and its 3D face may differ by this much per edge (m) before the
#: solution is refused as not converged (:func:`check_pattern_develops`); within it, the joints'
#: holes are still checked to :data:`HOLE_PAIR_TOLERANCE`.  5 mm: five times the shear-cut
#: tolerance the plan accounts for — a free edge that far off is a shape error, not a cut error.
DEVELOP_TOLERANCE = 0.005

_VTOL = 1e-6
#: Holes stay this much further from the ends of the stretch where they keep their edge
#: distance (m): room for the flat-pattern correction's jog at oblique flap ends.
_END_MARGIN = 0.0005


@dataclass(frozen=True)
class PieceSource:
    """What the plan needs to know about a stock piece beyond the form-finding (SI units)."""

    metal: str
    thickness: float
    marker_id: int | None = None
    marker_pose: tuple[float, float, float] | None = None
    outline: tuple[tuple[float, float], ...] | None = None


@dataclass(frozen=True)
class Bolt:
    """One bolt: the hole on the flap owner and on the neighbour (piece frames), its 3D place."""

    owner: int
    neighbour: int
    owner_hole: tuple[float, float]
    neighbour_hole: tuple[float, float]
    position: tuple[float, float, float]
    error: float
    diameter: float = HOLE_DIAMETER
    bolt: str = "M5"


def _kabsch_2d3d(p2: np.ndarray, p3: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rigid ``x3 = R @ [x2, 0] + c`` best fitting the points (least squares), R (3, 3), c (3,)."""
    a = np.c_[p2, np.zeros(len(p2))]
    ca, cb = a.mean(0), p3.mean(0)
    h = (a - ca).T @ (p3 - cb)
    u, _, vt = np.linalg.svd(h)
    d = np.sign(np.linalg.det(vt.T @ u.T)) or 1.0
    r = vt.T @ np.diag([1.0, 1.0, d]) @ u.T
    return r, cb - r @ ca


def _rotate_about(x: np.ndarray, a: np.ndarray, axis: np.ndarray, ang: float) -> np.ndarray:
    k = axis / np.linalg.norm(axis)
    v = x - a
    return a + v * math.cos(ang) + np.cross(k, v) * math.sin(ang) + k * (k @ v) * (1 - math.cos(ang))


def _edge_key(p, q) -> tuple:
    r = lambda x: tuple(round(float(c), 6) for c in x)  # noqa: E731
    return tuple(sorted((r(p), r(q))))


def _line_intervals(poly, origin, direction, length: float) -> list[tuple[float, float]]:
    """Parameter intervals ``[s0, s1]`` of ``origin + s direction``, ``0 <= s <= length``, inside ``poly``."""
    from shapely.geometry import LineString

    if poly.is_empty:
        return []
    seg = LineString([tuple(origin), tuple(origin + length * direction)])
    inter = poly.intersection(seg)
    out = []
    for g in getattr(inter, "geoms", [inter]):
        if g.is_empty or g.geom_type != "LineString":
            continue
        ss = [float((np.asarray(c) - origin) @ direction) for c in g.coords]
        out.append((min(ss), max(ss)))
    return out


def _lap_offsets(width: float, emin: float) -> list[float]:
    """Distances from the joint edge to try for the hole line: the lap's centre first, then
    toward either edge (as far as the edge distance ``emin`` allows)."""
    lo, hi = emin, width - emin
    if hi < lo:
        return [0.5 * width]
    mid = 0.5 * width
    return [mid] + [mid + f * (x - mid) for x in (lo, hi) for f in (0.5, 1.0)]


def _intersect_intervals(a, b) -> list[tuple[float, float]]:
    out = []
    for a0, a1 in a:
        for b0, b1 in b:
            lo, hi = max(a0, b0), min(a1, b1)
            if hi >= lo:
                out.append((lo, hi))
    return out


def _find_face_edge(piece: FormFoundPiece, a2, b2) -> tuple[int, int, int] | None:
    """(face, i, j) of the face edge of ``piece`` between 2D points a2 and b2 (either order)."""
    for fi, f in enumerate(piece.faces_2d):
        n = len(f)
        for i in range(n):
            j = (i + 1) % n
            for x, y in ((i, j), (j, i)):
                if math.dist(f[x], a2) < 1e-5 and math.dist(f[y], b2) < 1e-5:
                    return fi, x, y
    return None


@dataclass(frozen=True)
class FlapFold:
    """The fold that lays an overlap flap of piece ``piece`` onto ``neighbour``'s face.

    ``line`` is the flap's edge on the piece (piece frame, m), ``angle`` the bend angle (rad),
    ``toward_normal``: the flap turns toward the target surface's normal side (a valley seen
    from there)."""

    piece: int
    neighbour: int
    line: tuple[tuple[float, float], tuple[float, float]]
    angle: float
    toward_normal: bool


def _normal(poly3) -> np.ndarray:
    """Unit normal of a 3D polygon (Newell), pointing to the side it runs counter-clockwise from."""
    n = vector_areas(np.asarray(poly3, float))
    return n / (np.linalg.norm(n) or 1.0)


def joint_holes(ff: FormFound, d0: float | None = None) -> list[Bolt]:
    """The bolts of every overlap flap of ``ff``, paired and checked in 3D (module docstring)."""
    return joint_geometry(ff, d0)[0]


def joint_geometry(ff: FormFound, d0: float | None = None,
                   unbolted: list | None = None) -> tuple[list[Bolt], list[FlapFold]]:
    """Bolts (paired and checked in 3D) and flap folds of every overlap flap of ``ff``.

    ``d0``: one hole diameter for every joint (m); ``None`` gives each joint the largest bolt of
    :data:`twin.fab.piece.BOLT_SERIES` its lap width takes (:func:`twin.fab.piece.bolt_for_lap`).
    Holes go on the lap's centre line, or on a line nearer either edge of the lap where the
    centre line has no room (tapered flaps, acute corners of the neighbour's face).  A lap too
    narrow for any bolt, or a joint where no hole fits, raises FabricationError naming both
    pieces — or, with ``unbolted`` a list, is appended to it as ``(piece, neighbour, reason)``
    (a joint is never left without bolts silently)."""
    from shapely.geometry import Polygon

    flap_folds: list[FlapFold] = []
    edge_owner: dict[tuple, list[tuple[int, int, int, int]]] = {}
    for pc, p in enumerate(ff.pieces):
        for fi, f3 in enumerate(p.faces_3d):
            n = len(f3)
            for i in range(n):
                edge_owner.setdefault(_edge_key(f3[i], f3[(i + 1) % n]), []).append((pc, fi, i, (i + 1) % n))
    bolts: list[Bolt] = []
    joint_no = 0
    for pc, p in enumerate(ff.pieces):
        for flap in p.flaps:
            if len(flap) < 4:
                continue
            a2, b2 = np.asarray(flap[0], float), np.asarray(flap[1], float)
            hit = _find_face_edge(p, a2, b2)
            if hit is None:
                raise FabricationError(f"piece {p.piece_id}: overlap flap edge {flap[0]}-{flap[1]} is on none of its faces")
            fi, i, j = hit
            A, B = np.asarray(p.faces_3d[fi][i], float), np.asarray(p.faces_3d[fi][j], float)
            others = [o for o in edge_owner.get(_edge_key(A, B), []) if o[0] != pc]
            if not others:
                continue  # a flap on a free edge: nothing to bolt to
            qc, qf, qi, qj = others[0]
            q = ff.pieces[qc]
            # the neighbour's face edge, oriented A -> B
            qa, qb = (qi, qj) if math.dist(q.faces_3d[qf][qi], A) < 1e-5 else (qj, qi)
            a_q, b_q = np.asarray(q.faces_2d[qf][qa], float), np.asarray(q.faces_2d[qf][qb], float)
            # flap side in P's pattern and face side in Q's pattern
            L = float(np.linalg.norm(b2 - a2))
            t2 = (b2 - a2) / L
            n2 = np.array([-t2[1], t2[0]])
            flap_c = np.mean(np.asarray(flap, float), axis=0)
            if (flap_c - a2) @ n2 < 0:
                n2 = -n2
            width = max(abs((np.asarray(v, float) - a2) @ n2) for v in flap)
            Lq = float(np.linalg.norm(b_q - a_q))
            tq = (b_q - a_q) / Lq
            nq = np.array([-tq[1], tq[0]])
            qc2 = np.mean(np.asarray(q.faces_2d[qf], float), axis=0)
            if (qc2 - a_q) @ nq < 0:
                nq = -nq
            if d0 is None:
                pick = bolt_for_lap(width)
                if pick is None:
                    need = 2 * min_edge_distance(BOLT_SERIES[-1][0])
                    msg = (f"pieces {p.piece_id} and {q.piece_id}: their overlap flap is {width * 1e3:.1f} mm wide; "
                           f"the smallest bolt ({BOLT_SERIES[-1][1]}, {BOLT_SERIES[-1][0] * 1e3:g} mm hole) needs "
                           f">= {need * 1e3:.1f} mm (1.5 d0 + the cut tolerance each side)")
                    if unbolted is None:
                        raise FabricationError(msg)
                    unbolted.append((p.key or p.piece_id, q.key or q.piece_id, msg))
                    pick = BOLT_SERIES[-1]
                dj, bname = pick
            else:
                dj, bname = d0, next((nm for dd, nm in BOLT_SERIES if abs(dd - d0) < 1e-9), f"{d0 * 1e3:g} mm")
            # stations along the edge (same physical distance from the A end on both sheets):
            # spread over the stretch of the lap's centre line where the hole keeps its edge
            # distance on both the flap and the neighbour's face
            flap_poly = Polygon(flap).buffer(-min_edge_distance(dj) + 1e-9)
            q_poly = Polygon(q.faces_2d[qf]).buffer(-min_edge_distance(dj) + 1e-9)
            emin = min_edge_distance(dj)
            best: tuple[float, float, float] | None = None  # (offset across the lap, s0, s1)
            for off in _lap_offsets(width, emin):
                ok_s = _intersect_intervals(_line_intervals(flap_poly, a2 + off * n2, t2, L),
                                            _line_intervals(q_poly, a_q + off * nq, tq, L))
                ok_s = [(lo + _END_MARGIN, hi - _END_MARGIN) for lo, hi in ok_s if hi - lo >= 2 * _END_MARGIN]
                if ok_s:
                    s0, s1 = max(ok_s, key=lambda iv: iv[1] - iv[0])
                    if best is None or s1 - s0 > best[2] - best[1] + MAX_PITCH / 2:
                        best = (off, s0, s1)
            ss: list[float] = []
            off = best[0] if best else 0.5 * width
            if best is not None:
                _, s0, s1 = best
                span = s1 - s0
                k = max(1, math.ceil(span / MAX_PITCH)) if span > 1e-6 else 0
                if k == 0:
                    ss = [0.5 * (s0 + s1)]
                elif joint_no % 2:
                    ss = [s0 + (m + 0.5) * span / k for m in range(k)]
                else:
                    ss = [s0 + m * span / k for m in range(k + 1)]
            joint_no += 1
            placed = 0
            # transforms: P's face (the flap is coplanar with it before folding), Q's face
            rp, cp = _kabsch_2d3d(np.asarray(p.faces_2d[fi], float), np.asarray(p.faces_3d[fi], float))
            rq, cq = _kabsch_2d3d(np.asarray(q.faces_2d[qf], float), np.asarray(q.faces_3d[qf], float))
            axis = B - A
            u_flap = rp @ np.r_[n2, 0.0]
            u_q = rq @ np.r_[nq, 0.0]
            k_ax = axis / np.linalg.norm(axis)
            u_flap -= k_ax * (k_ax @ u_flap)
            u_q -= k_ax * (k_ax @ u_q)
            ang = math.atan2(k_ax @ np.cross(u_flap, u_q), u_flap @ u_q)
            if abs(ang) > 1e-6:
                flap_folds.append(FlapFold(pc, qc, ((float(a2[0]), float(a2[1])), (float(b2[0]), float(b2[1]))),
                                           abs(ang), bool(u_q @ _normal(p.faces_3d[fi]) > 0)))
            for s in ss:
                hp = a2 + s * t2 + off * n2
                hq = a_q + s * tq + off * nq
                xp = _rotate_about(rp @ np.r_[hp, 0.0] + cp, A, axis, ang)
                xq = rq @ np.r_[hq, 0.0] + cq
                err = float(np.linalg.norm(xp - xq))
                if err > HOLE_PAIR_TOLERANCE:
                    off = max(_edge_mismatch(p, fi), _edge_mismatch(q, qf))
                    raise FabricationError(
                        f"pieces {p.piece_id} and {q.piece_id}: drill holes of their joint miss each other by "
                        f"{err * 1e3:.2f} mm after folding (at most {HOLE_PAIR_TOLERANCE * 1e3:g} mm); "
                        f"the form-found patterns do not match along the joint"
                        + (f" (their faces' flat patterns differ from the 3D faces by up to {off * 1e3:.1f} mm "
                           f"per edge: the form-finding has not converged there)" if off > HOLE_PAIR_TOLERANCE else "")
                    )
                bolts.append(Bolt(pc, qc, (float(hp[0]), float(hp[1])), (float(hq[0]), float(hq[1])),
                                  tuple(float(v) for v in 0.5 * (xp + xq)), err, dj, bname))
                placed += 1
            if not placed:
                msg = (f"pieces {p.piece_id} and {q.piece_id}: no {bname} hole of their {L * 1e3:.0f} mm joint keeps "
                       f"{min_edge_distance(dj) * 1e3:.2f} mm from the flap's and the neighbour face's edges")
                if unbolted is None:
                    raise FabricationError(msg)
                if not any(u[2] == msg for u in unbolted):
                    unbolted.append((p.key or p.piece_id, q.key or q.piece_id, msg))
    return bolts, flap_folds


def _edge_mismatch(p: FormFoundPiece, fi: int) -> float:
    """Largest |flat - 3D| edge length of face ``fi`` of ``p`` (m)."""
    f2, f3 = p.faces_2d[fi], p.faces_3d[fi]
    n = len(f2)
    return max((abs(math.dist(f2[k], f2[(k + 1) % n]) - math.dist(f3[k], f3[(k + 1) % n])) for k in range(n)),
               default=0.0)


def check_pattern_develops(ff: FormFound, tol: float = DEVELOP_TOLERANCE) -> None:
    """Refuse a form-found solution whose flat patterns do not develop its 3D faces.

    Each face's 2D pattern (what is cut) must be congruent with its 3D face (what is assembled):
    edge for edge the same length within ``tol`` (m, :data:`DEVELOP_TOLERANCE`).  A form-finding
    that stopped short of convergence leaves them apart; nothing cut from such a pattern fits,
    so :class:`FabricationError` names the worst piece, face and edge with both lengths and how
    many edges are off.  (Joints are held to the tighter hole-pairing tolerance separately.)"""
    bad = []
    for p in ff.pieces:
        for fi, (f2, f3) in enumerate(zip(p.faces_2d, p.faces_3d)):
            n = len(f2)
            if len(f3) != n:
                raise FabricationError(f"piece {p.piece_id}: face {fi + 1} has {n} corners in its flat pattern but "
                                       f"{len(f3)} in 3D; the form-found solution is inconsistent")
            for k in range(n):
                l2 = math.dist(f2[k], f2[(k + 1) % n])
                l3 = math.dist(f3[k], f3[(k + 1) % n])
                if abs(l2 - l3) > tol:
                    bad.append((abs(l2 - l3), p.piece_id, fi, k, l2, l3))
    if bad:
        e, pid, fi, k, l2, l3 = max(bad)
        pieces = len({b[1] for b in bad})
        raise FabricationError(
            f"piece {pid}: face {fi + 1}, edge {k + 1} is {l2 * 1e3:.1f} mm in the flat pattern but {l3 * 1e3:.1f} mm in "
            f"the form-found 3D shape ({len(bad)} edges of {pieces} pieces differ by more than {tol * 1e3:g} mm): the "
            f"form-finding's 2D patterns do not develop its 3D faces (not converged), so the cut pieces would not "
            f"fit; form-find the solution again (settled mode) or choose another one")


def _top_face_up(p: FormFoundPiece) -> bool:
    """True when the piece's pattern faces run counter-clockwise (top face = normal side)."""
    if not p.faces_2d:
        return True
    f = p.faces_2d[0]
    a = sum(f[i][0] * f[(i + 1) % len(f)][1] - f[(i + 1) % len(f)][0] * f[i][1] for i in range(len(f)))
    return a >= 0


def build_plan(ff: FormFound, sources: dict[str, PieceSource], order: Sequence[str] | None = None,
               robot: RobotSpec | None = None, tooling: Tooling | None = None,
               table: SpringbackTable | None = None, source: str = "",
               dies: Sequence[Tooling] | None = None) -> tuple[FabPlan, list[Bolt]]:
    """The :class:`FabPlan` of ``ff`` and its bolts.

    Args:
        ff: the form-found solution.
        sources: per piece id (or placement key) its metal, thickness, marker, stock outline.
        order: placement keys / piece ids in assembly order (default: ``ff.pieces`` order).
        robot, tooling, table: the cell (defaults: KR 6 R900 sixx, the shipped table); ``tooling``
            one die for every fold, else each fold's die is chosen from ``dies`` (default the
            cell's die set :data:`twin.fab.tooling.DIE_SET`).

    Raises:
        FabricationError: flat patterns that do not develop the 3D faces
            (:func:`check_pattern_develops`), a piece without metal/thickness, a fold the die
            cannot make, a cut outside its stock outline, holes that do not pair (each names the piece).
    """
    from twin.fab.robot import kr6_r900_sixx

    robot = robot or kr6_r900_sixx()
    table = table or default_table()
    if not ff.pieces:
        raise FabricationError("the form-found solution has no pieces")
    check_pattern_develops(ff)
    unbolted: list[tuple[str, str, str]] = []
    bolts, flap_folds = joint_geometry(ff, unbolted=unbolted)
    flaps_of: dict[int, list[FlapFold]] = {}
    for ffold in flap_folds:
        flaps_of.setdefault(ffold.piece, []).append(ffold)
    holes: dict[int, list[tuple[float, float]]] = {}
    dias: dict[int, list[float]] = {}
    slot: list[tuple[int, int]] = []  # per bolt: its index in the owner's and the neighbour's hole list
    for b in bolts:
        holes.setdefault(b.owner, []).append(b.owner_hole)
        holes.setdefault(b.neighbour, []).append(b.neighbour_hole)
        dias.setdefault(b.owner, []).append(b.diameter)
        dias.setdefault(b.neighbour, []).append(b.diameter)
        slot.append((len(holes[b.owner]) - 1, len(holes[b.neighbour]) - 1))
    drilled: dict[int, tuple[tuple[float, float], ...]] = {}
    keys = [p.key or p.piece_id for p in ff.pieces]
    rank = {k: i for i, k in enumerate(order)} if order else {}
    idx = sorted(range(len(ff.pieces)), key=lambda i: (rank.get(keys[i], rank.get(ff.pieces[i].piece_id, 10**9)), i))
    pieces = []
    for step, i in enumerate(idx):
        p = ff.pieces[i]
        src = sources.get(keys[i]) or sources.get(p.piece_id)
        if src is None:
            raise FabricationError(f"piece {p.piece_id}: metal and thickness unknown (not in the layout, "
                                   f"stock file or inventory given)")
        up = _top_face_up(p)
        kinds = p.fold_kinds or ("valley",) * len(p.fold_lines)
        folds = []
        for line, kind, ang in zip(p.fold_lines, kinds, p.fold_angles or (0.0,) * len(p.fold_lines)):
            if ang <= 1e-6:
                continue  # a fold line the form-finding left flat: nothing to bend
            if not up:
                kind = "valley" if kind == "mountain" else "mountain"
            folds.append((line, kind, float(ang)))
        joints = {}
        for ffold in flaps_of.get(i, []):
            kind = "valley" if ffold.toward_normal else "mountain"
            if not up:
                kind = "valley" if kind == "mountain" else "mountain"
            folds.append((ffold.line, kind, ffold.angle))
            joints[len(folds) - 1] = keys[ffold.neighbour]
        pid = p.key or p.piece_id
        pieces.append(dataclasses.replace(plan_piece(
            pid, src.metal, src.thickness, p.cut_outline, folds, drill=holes.get(i, []),
            assembly_index=step, marker_id=src.marker_id, marker_pose=src.marker_pose,
            stock_outline=src.outline, robot=robot, tooling=tooling, table=table, joints=joints, dies=dies,
            drill_diameters=dias.get(i, []),
        ), stock_id=p.piece_id if pid != p.piece_id else None))
        drilled[i] = pieces[-1].drill  # the flat-pattern-corrected holes, in the order given
    # the bolts' holes as drilled (flat pattern corrected for the bend allowance)
    bolts = [dataclasses.replace(b, owner_hole=drilled[b.owner][so], neighbour_hole=drilled[b.neighbour][sn])
             for b, (so, sn) in zip(bolts, slot)]
    die_set = (tooling,) if tooling is not None else tuple(dies or DIE_SET)
    plan = FabPlan(
        pieces=tuple(pieces), tooling=die_set[0], dies=die_set, robot=robot.name, robot_push_capacity_N=robot.push_capacity_N,
        springback_table=table.path or "given", source=source,
        extra={"bolts": len(bolts), "max_hole_pair_error_mm": max((b.error for b in bolts), default=0.0) * 1e3,
               "unbolted_joints": [{"piece_id": a, "neighbour": b, "reason": r} for a, b, r in unbolted],
               "form_found_residuals": dict(ff.residuals)},
    )
    return plan, bolts


def assembly_record(plan: FabPlan, ff: FormFound | None, bolts: list[Bolt]) -> dict[str, Any]:
    """``FAB/assembly.json``: steps in order, each with the earlier pieces it joins and the bolts."""
    keys = [p.key or p.piece_id for p in ff.pieces] if ff is not None else []
    step_of = {p.piece_id: p.assembly_index for p in plan.pieces}
    steps = []
    for p in sorted(plan.pieces, key=lambda p: p.assembly_index):
        joins: dict[str, list] = {}
        for b in bolts:
            a, c = keys[b.owner], keys[b.neighbour]
            if p.piece_id not in (a, c):
                continue
            other = c if a == p.piece_id else a
            if step_of.get(other, 10**9) >= p.assembly_index:
                continue  # listed at the later piece's step
            mine, theirs = (b.owner_hole, b.neighbour_hole) if a == p.piece_id else (b.neighbour_hole, b.owner_hole)
            joins.setdefault(other, []).append({"hole": list(mine), "neighbour_hole": list(theirs),
                                                "position": list(b.position), "pair_error_mm": b.error * 1e3,
                                                "bolt": b.bolt, "hole_diameter_m": b.diameter,
                                                "flap_on": a})
        steps.append({"index": p.assembly_index, "piece_id": p.piece_id,
                      "joins": [{"piece_id": k, "bolts": v} for k, v in joins.items()]})
    sizes: dict[str, int] = {}
    for b in bolts:
        sizes[b.bolt] = sizes.get(b.bolt, 0) + 1
    return {"schema": "twin.assembly/1",
            "bolt": "ISO 4017 hexagon head screws with washers and nuts in EN 20273 medium-series holes "
                    "(M5 5.5 mm, M4 4.5 mm, M3 3.4 mm), per joint the largest its lap takes",
            "bolt_sizes": sizes, "bolts": len(bolts), "steps": steps}
