"""Bridge: MeshGraph + target surface → form-finding model → solve → FormFound.

:class:`~twin.records.design.MeshGraph` gives every piece its own vertices (2D in the piece
frame, 3D on the corrugated target) and says which edges of neighbouring pieces meet
(:class:`~twin.records.design.NeighbourEdge`).  The bridge

* merges the vertices that meet into shared 3D vertices (union-find over the paired edge
  ends), so the shell is one conforming mesh while every piece keeps its own flat pattern;
* takes each piece's pattern from ``vertices_2d`` and its stock outline from ``outlines``;
* turns fold edges into fold-angle goals (mountain +, valley -, target from the graph) and
  seams into mountain/valley goals (ridges mountains, valleys valleys);
* reads each vertex's corrugation offset (ridge ``+h/2``, valley ``-h/2``) from its initial
  placement, so the pull goal aims the shell's mid-surface at the target;
* gives the laps their flaps: a joint (piece ends in a strip) is a lap whose length is
  shared, ``overlap/2`` on each piece (the mesh graph puts the joint line at the lap's
  centre); a seam (ridge/valley between strips) is a one-sided folded lap of width
  ``seam_flap`` on the piece of the lower strip (default 0: the grouping's widths reserve no
  seam material; pass the scene's overlap to ask for it);
* chains seam edges into the ridge and valley lines the smooth-corrugation goal straightens.

:func:`write_formfound` is the hook ``twin design layout`` calls.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import scipy.sparse as sp
from scipy.sparse.csgraph import connected_components

from twin.design.formfind.model import FormModel, PieceSpec, Weights
from twin.design.formfind.solve import FormResult, form_find, to_record
from twin.errors import FormFindingError
from twin.records.design import MeshGraph
from twin.records.formfind import FormFound

__all__ = ["model_from_graph", "form_find_graph", "write_formfound", "surface_query"]


def surface_query(scene_or_surface):
    """A closest-point query for a :class:`DesignScene`, a ``NurbsSurface`` or a callable."""
    from twin.design.formfind.surface_query import SurfaceProjector

    if callable(scene_or_surface) and not hasattr(scene_or_surface, "derivatives"):
        return scene_or_surface
    if hasattr(scene_or_surface, "closest_point") and not hasattr(scene_or_surface, "derivatives"):
        return scene_or_surface.closest_point
    surf = scene_or_surface
    if hasattr(surf, "surface") and hasattr(surf, "supports"):  # a DesignScene
        return _projector_for(surf.surface).fresh()
    if hasattr(surf, "surface") and hasattr(surf.surface, "derivatives"):  # a SpanSurface
        surf = surf.surface
    if hasattr(surf, "data"):  # a NurbsSurface: share the table of its data
        return _projector_for(surf.data).fresh()
    return SurfaceProjector(surf)


_PROJECTORS: dict = {}


def _projector_for(data):
    """One tabulated projector per NURBS surface (the table takes ~0.3 s to build; the
    generative loop form-finds hundreds of candidates on one surface)."""
    from twin.design.formfind.surface_query import SurfaceProjector
    from twin.design.surface import NurbsSurface

    try:
        key = hash(data)
    except TypeError:
        return SurfaceProjector(NurbsSurface(data))
    hit = _PROJECTORS.get(key)
    if hit is None or hit[0] != data:
        if len(_PROJECTORS) > 8:
            _PROJECTORS.clear()
        hit = (data, SurfaceProjector(NurbsSurface(data)))
        _PROJECTORS[key] = hit
    return hit[1]


def model_from_graph(graph: MeshGraph, target=None, weights: Weights | None = None,
                     seam_flap: float = 0.0, margin: float = 2e-4, supports: str = "slide") -> tuple[FormModel, dict]:
    """The :class:`FormModel` of ``graph`` pulled to ``target`` (scene, surface or query).

    ``supports``: ``"fixed"`` holds every anchor exactly; ``"slide"`` (default) holds the
    anchor nearest the middle of each support exactly and lets the others slide along the
    support line — the pieces' widths come from the stock, not from the target, so their
    corners cannot all sit at the target's points without stretching sheet.

    Returns the model and ``info``: ``{"vertex_of": (V,) merged 3D vertex per graph vertex,
    "keys", "piece_ids"}``.
    """
    V = len(graph.vertices_2d)
    if len(graph.vertices_3d) != V or len(graph.vertex_piece) != V:
        raise FormFindingError(f"mesh graph {graph.scene!r}: vertices_2d/3d/vertex_piece lengths differ")
    if not graph.faces:
        raise FormFindingError(f"mesh graph {graph.scene!r}: no faces")
    npc = len(graph.pieces)
    if len(graph.outlines) != npc or any(len(o) < 3 for o in graph.outlines):
        bad = [graph.pieces[k] for k in range(npc) if k >= len(graph.outlines) or len(graph.outlines[k]) < 3]
        raise FormFindingError(f"mesh graph {graph.scene!r}: piece(s) {bad[:5]} have no stock outline")
    X2 = np.asarray(graph.vertices_2d, dtype=float)
    X3 = np.asarray(graph.vertices_3d, dtype=float)
    vp = np.asarray(graph.vertex_piece, dtype=np.int64)
    ea = np.array([v for e in graph.neighbour_edges for v in e.a], dtype=np.int64)
    eb = np.array([w for e in graph.neighbour_edges for w in e.b], dtype=np.int64)
    if len(ea) != len(eb) or np.any((ea < 0) | (ea >= V) | (eb < 0) | (eb >= V)):
        for e in graph.neighbour_edges:
            if len(e.a) != len(e.b) or not all(0 <= v < V for v in (*e.a, *e.b)):
                raise FormFindingError(f"mesh graph {graph.scene!r}: neighbour edge {e.a}-{e.b} out of range")
    # vertices that meet, merged: each named by the smallest graph vertex it merges
    _, comp = connected_components(sp.coo_matrix((np.ones(len(ea)), (ea, eb)), shape=(V, V)), directed=False)
    first = np.full(V, V, dtype=np.int64)
    np.minimum.at(first, comp, np.arange(V))
    roots = first[comp]
    uniq, vertex_of = np.unique(roots, return_inverse=True)
    n3 = len(uniq)
    X = np.zeros((n3, 3))
    cnt = np.zeros(n3)
    np.add.at(X, vertex_of, X3)
    np.add.at(cnt, vertex_of, 1.0)
    X /= cnt[:, None]
    gap = float(np.max(np.linalg.norm(X3 - X[vertex_of], axis=1)))
    if gap > 1e-3:
        raise FormFindingError(f"mesh graph {graph.scene!r}: vertices that meet are {gap * 1e3:.1f} mm apart "
                               "in the initial placement (expected coincident)")
    fp = np.asarray(graph.face_piece, dtype=np.int64)
    flat = np.array([v for f in graph.faces for v in f], dtype=np.int64)
    flen = [len(f) for f in graph.faces]
    mixed = np.flatnonzero(np.repeat(fp, flen) != vp[flat])
    if mixed.size:
        fi = int(np.searchsorted(np.cumsum(flen), mixed[0], side="right"))
        raise FormFindingError(f"mesh graph {graph.scene!r}: face {fi} mixes vertices of several pieces")
    cut = np.cumsum(flen)[:-1]
    merged = vertex_of[flat].tolist()
    faces = [tuple(merged[s - k:s]) for s, k in zip(np.cumsum(flen).tolist(), flen)]
    pattern = np.split(X2[flat], cut)
    pieces = [PieceSpec(piece_id=graph.pieces[k], outline=np.asarray(graph.outlines[k], dtype=float), margin=margin)
              for k in range(npc)]
    vo = vertex_of.tolist()
    vpl = vp.tolist()
    fold_angles = {}
    for fe in graph.fold_edges:
        i, j = vo[fe.v0], vo[fe.v1]
        sgn = 1.0 if fe.kind == "mountain" else -1.0
        fold_angles[(i, j)] = sgn * float(fe.target_angle)
    fold_signs, joint_overlap, flap_side = {}, {}, {}
    seam_edges: list[tuple[int, int]] = []
    for e in graph.neighbour_edges:
        i, j = vo[e.a[0]], vo[e.a[1]]
        if e.kind == "joint":
            joint_overlap[(i, j)] = 0.5 * float(e.overlap)
            flap_side[(i, j)] = -1
        else:
            joint_overlap[(i, j)] = float(seam_flap)
            flap_side[(i, j)] = vpl[e.a[0]]
            seam_edges.append((i, j))
    anchors = np.unique(vertex_of[np.asarray(graph.anchors, dtype=np.int64)]) if graph.anchors else np.zeros(0, int)
    slides = {}
    if supports == "slide" and len(anchors) >= 3:
        anchors, slides = _slide_supports(X, anchors)
    elif supports not in ("slide", "fixed"):
        raise FormFindingError(f"supports {supports!r} is not one of 'slide', 'fixed'")
    cp = surface_query(target) if target is not None else None
    offsets = None
    if cp is not None:
        q, n = cp(X)
        offsets = np.sum((X - q) * n, axis=1)
    model = FormModel(vertices=X, faces=tuple(faces), face_piece=fp, pieces=pieces, pattern=pattern,
                      anchors=anchors, closest_point=cp, offsets=offsets, fold_angles=fold_angles,
                      fold_signs=fold_signs, polylines=_chains(seam_edges), flap_side=flap_side,
                      joint_overlap=joint_overlap, slides=slides, weights=weights or Weights())
    return model, {"vertex_of": vertex_of, "keys": list(graph.pieces), "piece_ids": list(graph.piece_ids)}


def _slide_supports(X: np.ndarray, anchors: np.ndarray, gap: float = 0.25) -> tuple[np.ndarray, dict]:
    """Split anchors into support lines (chains along their principal direction, broken at
    gaps wider than ``gap`` × the line's extent); keep the middle one of each fixed, the
    others slide along the local line tangent."""
    P = X[anchors]
    c = P.mean(axis=0)
    _, _, vt = np.linalg.svd(P - c)
    t = (P - c) @ vt[0]
    order = np.argsort(t)
    a = anchors[order]
    ts = t[order]
    ext = max(float(ts[-1] - ts[0]), 1e-9)
    breaks = np.flatnonzero(np.diff(ts) > gap * ext) + 1
    fixed, slides = [], {}
    for seg in np.split(np.arange(len(a)), breaks):
        if len(seg) < 3:
            fixed.extend(a[seg].tolist())
            continue
        mid = seg[len(seg) // 2]
        fixed.append(int(a[mid]))
        for k in seg:
            if k == mid:
                continue
            lo, hi = max(seg[0], k - 1), min(seg[-1], k + 1)
            d = X[a[hi]] - X[a[lo]]
            slides[int(a[k])] = d / max(np.linalg.norm(d), 1e-300)
    return np.array(sorted(fixed), dtype=np.int64), slides


def _chains(edges: list[tuple[int, int]]) -> list[list[int]]:
    """Maximal vertex chains of an edge set where inner vertices have degree 2."""
    adj: dict[int, list[int]] = {}
    for a, b in edges:
        adj.setdefault(a, []).append(b)
        adj.setdefault(b, []).append(a)
    seen: set[tuple[int, int]] = set()
    out = []
    starts = [v for v in sorted(adj) if len(adj[v]) != 2] + sorted(adj)
    for s in starts:
        for nb in sorted(adj[s]):
            if (min(s, nb), max(s, nb)) in seen:
                continue
            chain = [s, nb]
            seen.add((min(s, nb), max(s, nb)))
            while len(adj[chain[-1]]) == 2:
                nxt = [w for w in adj[chain[-1]] if (min(chain[-1], w), max(chain[-1], w)) not in seen]
                if not nxt:
                    break
                seen.add((min(chain[-1], nxt[0]), max(chain[-1], nxt[0])))
                chain.append(nxt[0])
            if len(chain) >= 3:
                out.append(chain)
    return out


FAST = {"stop": "residual", "margin": 2e-3}
"""The fast mode's settings: stop as soon as the residual thresholds hold (checked every 5
iterations), with a 2 mm safety inset so the soft outline goals land inside early."""


def form_find_graph(graph: MeshGraph, target=None, solver: str = "projective", weights: Weights | None = None,
                    seam_flap: float = 0.0, mode: str = "settled", margin: float | None = None,
                    **kw) -> tuple[FormFound, FormResult]:
    """Form-find a mesh graph on its target; returns the record and the raw result.

    ``mode``: ``"settled"`` (default: to equilibrium, then the thresholds) or ``"fast"``
    (:data:`FAST`: stop once max planarity <= 0.5 mm and every cut is inside its outline —
    for the generative loop, e.g. ``form_find_graph(g, scene, mode="fast", max_seconds=0.25)``;
    ``rec.converged`` is False when the budget ran out first).  ``margin``: the solver's
    safety inset (m; default 0.2 mm settled, 2 mm fast); ``kw`` go to :func:`.solve.form_find`.
    """
    if mode not in ("settled", "fast"):
        raise FormFindingError(f"mode {mode!r} is not one of settled, fast")
    if mode == "fast":
        kw.setdefault("stop", FAST["stop"])
        margin = FAST["margin"] if margin is None else margin
    model, info = model_from_graph(graph, target, weights=weights, seam_flap=seam_flap,
                                   margin=2e-4 if margin is None else margin)
    res = form_find(model, solver=solver, **kw)
    rec = to_record(res, scene=graph.scene, keys=info["keys"], piece_ids=info["piece_ids"])
    return rec, res



def write_formfound(graph: MeshGraph, scene, pieces=None, solver: str = "projective", **kw):
    """Hook for ``twin design layout``: form-find now, return ``writer(out_dir) -> [file names]``.

    The writer puts ``formfound.json`` (:meth:`FormFound.to_dict`) and ``formfound.obj`` in
    ``out_dir``; form-finding errors are raised here, before anything is written.  Budget
    by default: 600 iterations or 5 s (``max_iter``, ``max_seconds``); the record says
    whether it converged.
    """
    from twin.records import write_json_atomic

    kw.setdefault("max_iter", 600)
    kw.setdefault("max_seconds", 5.0)
    rec, _ = form_find_graph(graph, scene, solver=solver, **kw)

    def writer(out) -> list[str]:
        out = Path(out)
        write_json_atomic(out / "formfound.json", rec.to_dict())
        rec.write_obj(out / "formfound.obj")
        return ["formfound.json", "formfound.obj"]

    writer.record = rec  # type: ignore[attr-defined]
    return writer
