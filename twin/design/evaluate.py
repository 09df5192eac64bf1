"""Rate one form-found candidate: structure, waste, fabrication, similarity.

:func:`evaluate` takes the records of one candidate (scene, stock, layout, form-found
shell) and returns ``structure.json``'s content plus the objectives and constraints the
generative loop uses.  Everything is SI; objective names carry their unit.

Objectives (all minimised), :data:`OBJECTIVES`:

* ``deflection_mm`` — governing deflection of the shell's structural lines (folds, seams,
  joints) under the scene's load cases (:mod:`twin.design.structure`);
* ``waste_m2`` — offcut area of the used pieces (their real outlines minus what is cut);
* ``fab_time_h`` — estimated fabrication time (:class:`twin.design.metrics.TimeModel`);
* ``deviation_mm`` — mean distance of the shell to its target.

Constraints (``<= 0`` satisfied), :data:`CONSTRAINTS`:

* ``deflection_limit`` — deflection / limit − 1, the limit being span/200, or span/180
  for a cantilever (the span being the cantilever's length);
* ``utilisation`` — max surface von Mises / yield − 1;
* ``boundary`` — cut outlines outside their stock outline (count);
* ``planarity`` — max face non-planarity / 0.5 mm − 1 (form-finding converged);
* ``joint_bend`` — the largest bend a lapped joint's overlap flap needs (the angle between
  the two pieces' faces there, ``max_joint_bend_deg``) / :data:`MAX_JOINT_BEND_DEG` − 1.
"""

from __future__ import annotations

from typing import Mapping

import numpy as np

from twin.design import metrics
from twin.design.structure import BoltJoint, analyse
from twin.records import Piece
from twin.records.design import DesignScene, Layout

__all__ = ["OBJECTIVES", "CONSTRAINTS", "MAX_JOINT_BEND_DEG", "deflection_limit", "evaluate"]

OBJECTIVES = ("deflection_mm", "waste_m2", "fab_time_h", "deviation_mm")
CONSTRAINTS = ("deflection_limit", "utilisation", "boundary", "planarity", "joint_bend")

#: The steepest bend a joint's overlap flap can take and still hold its bolts (degrees).
#: Fabrication's rule (:mod:`twin.fab.piece`, restated here because the design stage does
#: not import fab): what stays flat beyond the bend zone, ``w - (Ri + t/2) tan(theta/2)``,
#: must keep the smallest bolt's edge distance, 7.8 mm for M3 in a 3.4 mm hole.  A
#: ``w = overlap / 2 = 15 mm`` flap bent on the die set's smallest inside radius,
#: ``Ri = 3.2 mm`` (U20), reaches that at 126-127 deg for 0.8-1 mm sheet; 120 leaves a
#: margin.  A canopy candidate whose shell folded back 152 deg at one joint (every other
#: joint at 46 deg or less) passed every other constraint, and fabrication refused it.
MAX_JOINT_BEND_DEG = 120.0

#: bolts per metre of joint edge (the joint model's bolt spacing)
BOLTS_PER_JOINT_M = 1.0 / BoltJoint().spacing


def deflection_limit(scene: DesignScene) -> tuple[float, str]:
    """Allowed deflection (m) and the rule: span/200, or span/180 for a cantilever."""
    from twin.design.analysis import analyse as analyse_surface

    an = analyse_surface(scene)
    if an.cantilever:
        return an.span_length / 180.0, f"cantilever span/180 (span {an.span_length:.2f} m)"
    return an.span_length / 200.0, f"span/200 (span {an.span_length:.2f} m)"


def evaluate(scene: DesignScene, stock: Mapping[str, Piece], layout: Layout, formfound, refine: int = 1,
             robot_force_ok=None, limit: tuple[float, str] | None = None, supports=None,
             trend: bool = False, panels: bool = False) -> dict:
    """Evaluate one candidate.

    Args:
        scene: the design problem (supports, loads).
        stock: stock pieces by id (real outlines, metal, thickness).
        layout: the grouping result (which pieces, unused stock).
        formfound: :class:`twin.records.formfind.FormFound` (relaxed mesh, cut outlines).
        refine: FE refinement of each face quarter (1: every face polygon split into k
            quads at its centroid).
        robot_force_ok: optional callable ``(metal, thickness, fold_length) -> bool``;
            folds it rejects count as manual.
        limit: precomputed :func:`deflection_limit`.
        supports: vertex indices held by the supports (default: ``formfound.supports``,
            the fixed and the sliding anchors; else ``formfound.anchors``).
        trend: also return ``support_trend`` (:func:`twin.design.metrics.support_trend`:
            corrugation depth and sheet stiffness against the distance from the support,
            with Spearman's ρ); ~15 ms, meant for selected solutions and reports.
        panels: add the local panel check to ``structure`` (``structure.panels``:
            :func:`twin.design.fe.panel.panel_check`); ~0.1 s.
    Returns:
        dict with ``structure`` (see :func:`twin.design.structure.analyse`), ``waste``,
        ``fabrication``, ``similarity``, ``objectives`` and ``constraints``.
    """
    ff = formfound
    pieces = ff.pieces
    metal = [stock[p.piece_id].metal for p in pieces]
    thick = [stock[p.piece_id].thickness for p in pieces]
    if supports is None:
        supports = tuple(getattr(ff, "supports", ())) or ff.anchors
    st = analyse(np.asarray(ff.vertices, float), ff.faces, np.asarray(ff.face_piece, int), metal, thick,
                 list(supports), scene.loads, refine=refine, panels=panels)
    # waste and fabrication from the real outlines and the cut outlines
    used: dict[str, list] = {}
    for p in pieces:
        used.setdefault(p.piece_id, []).append(np.asarray(p.cut_outline, float))
    w = metrics.waste(used, stock, layout.unused)
    n_folds = n_manual = 0
    for p in pieces:
        for (a, b) in p.fold_lines:
            L = float(np.hypot(b[0] - a[0], b[1] - a[1]))
            ok = True if robot_force_ok is None else robot_force_ok(stock[p.piece_id].metal, stock[p.piece_id].thickness, L)
            n_folds += ok
            n_manual += not ok
    joint_len = _joint_length(ff)
    n_bolts = int(np.ceil(joint_len * BOLTS_PER_JOINT_M))
    fab = metrics.fabrication(used, stock, n_folds=n_folds, n_manual_folds=n_manual, n_holes=2 * n_bolts, n_bolts=n_bolts)
    res = ff.residuals
    # distance along the normal, and how much of the placed shell the form kept (a shell that
    # contracts along its target stays near it: BENCHMARKS.md "how much of the shell the form keeps")
    sim = {"mean_m": res.get("mean_target_distance_mm", float("nan")) / 1e3,
           "max_m": res.get("max_target_distance_mm", float("nan")) / 1e3,
           "shell_area_ratio": res.get("shell_area_ratio", float("nan")),
           "usage_ratio": res.get("usage_ratio", float("nan"))}
    lim, rule = limit or deflection_limit(scene)
    objectives = {
        "deflection_mm": st["line_deflection_m"] * 1e3,
        "waste_m2": w["offcut_area"],
        "fab_time_h": fab["time_total_s"] / 3600.0,
        "deviation_mm": sim["mean_m"] * 1e3,
    }
    constraints = {
        "deflection_limit": st["line_deflection_m"] / lim - 1.0,
        "utilisation": st["max_utilisation"] - 1.0,
        "boundary": float(res.get("boundary_violations", 0)),
        "planarity": res.get("max_planarity_mm", 0.0) / 0.5 - 1.0,
        "joint_bend": res.get("max_joint_bend_deg", 0.0) / MAX_JOINT_BEND_DEG - 1.0,
    }
    out = {
        "structure": st | {"deflection_limit_m": lim, "deflection_rule": rule},
        "waste": w,
        "fabrication": fab,
        "similarity": sim,
        "objectives": objectives,
        "constraints": constraints,
        "feasible": all(v <= 0 for v in constraints.values()),
    }
    if trend:
        out["support_trend"] = metrics.support_trend(np.asarray(ff.vertices, float), ff.faces, ff.face_piece,
                                                     metal, thick, list(supports))
    return out


def _joint_length(ff) -> float:
    """Total length of edges shared by faces of two different pieces (the bolted joints), m."""
    V = np.asarray(ff.vertices, float)
    faces = ff.faces
    if not len(faces):
        return 0.0
    # every face edge (a, b) with its piece, in face order; an edge is a joint when its
    # occurrences carry more than one piece; summed in first-occurrence order (as a dict would)
    A = np.fromiter((v for face in faces for v in face), np.int64)
    k = np.fromiter((len(face) for face in faces), np.int64, len(faces))
    first = np.cumsum(k) - k
    B = np.roll(A, -1)
    B[first + k - 1] = A[first]
    P = np.repeat(np.asarray(ff.face_piece, np.int64), k)
    lo, hi = np.minimum(A, B), np.maximum(A, B)
    key = lo * (len(V) + 1) + hi
    uk, idx, inv = np.unique(key, return_index=True, return_inverse=True)
    pmin = np.full(len(uk), np.iinfo(np.int64).max)
    pmax = np.full(len(uk), np.iinfo(np.int64).min)
    np.minimum.at(pmin, inv.ravel(), P)
    np.maximum.at(pmax, inv.ravel(), P)
    joint = np.flatnonzero(pmax > pmin)
    occ = np.sort(idx[joint])
    return float(sum(np.linalg.norm(V[a] - V[b]) for a, b in zip(lo[occ].tolist(), hi[occ].tolist())))
