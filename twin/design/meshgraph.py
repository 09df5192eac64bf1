"""The mesh graph: each placed piece segment ↔ one mesh face, with folds, joints and anchors.

From a :class:`Layout` (the grouping's matrix) and its scene:

* a piece with n fold lines gives n + 1 faces (polygons, one piece each);
* the mesh boundary of a piece along its strip is at its *joint stations*, the centres of
  the laps with its neighbours in the strip (``end - overlap/2``): consecutive pieces share
  the joint line and :class:`NeighbourEdge` ``kind="joint"`` carries the lap length (the
  folded overlap with bolts lies outside the faces, in the piece's margin);
* along a seam (ridge or valley between two strips) each side has a vertex wherever either
  side has a joint (staggering: the neighbour's joint meets this piece at a fold line or a
  side vertex), so the seam edges pair up one to one (``kind="seam"``);
* vertices carry their piece-frame 2D position (on the sides of the piece's used inscribed
  quad, by station) and an initial 3D placement on the target surface, offset along its
  normal by ±depth/2 (ridges +, valleys and free edges -; a flat seam between two lanes of
  one flank at its share of the rise) so the corrugation is there from the start;
* fold lines inside a piece follow the span curvature: convex seen from the normal side is
  a mountain; the target bend angle is |k_a| times the distance between the face centres
  (k_a signed by the surface normal, so a span that sags away from the normal side - arch,
  vault, saddle along its span - folds in mountains).  :func:`fold_bends` measures the
  bend the placement itself has at each fold, between the two faces' mean planes: about
  cos(flank tilt) times the target (a fold line takes only the turn about itself), and of
  the kind's sign at every fold of 5° or more on every scene preset (of 3° or more: all
  but one of 230 on vault3 and saddle, grouping seed 0).  Where the depth changes along
  the span (between two supports, shallow at both) the placed flanks twist - their rise
  changes, and no fold line across them can turn about the span direction - so a face
  has no single plane there: read from one corner of each face, as a hinge goal does at
  the start, a fold of a few degrees can look bent either way.  That twist comes from
  the depth profile, not from the folds; form-finding has to take it up (the fold-angle
  residuals in ``tests/design/test_formfind_scenes.py``);
* a corrugation split at a station (the grouping's ``split_at``: its lane count changes
  there) joins across a *transition joint*: strips are paired by seam, not by index
  (:func:`twin.design.analysis.neighbours`), and the wider piece's end edge gets a vertex
  at each inner seam of the narrower strips, one joint edge per part
  (:func:`twin.design.analysis.transitions`); a split lies at one span parameter a_s but at
  a different station on each strip's guide curve (strips differ in length), so every
  vertex at a split's station — a strip's transition end, or the vertex a neighbour's
  transition end puts on a strip beside it, at that strip's own station of a_s — is placed
  at a_s with the depth averaged over all strips on its seam there, and pairs across the
  seam by the split, not by station: both sides of each transition joint coincide;
* a split that changes the branch count (a *branch transition*: one corrugation into k2 of
  the same total width, or the reverse) changes the cross-section there: the vertices at
  the station take the narrower part's (its depth, its ridges and valleys: a ridge of the
  wide part may run on as a valley), and the wider piece's end face, whose end edge now has
  a vertex at each of the narrower part's seams, is cut by diagonal folds into a fan from
  its far corner on the flank's valley side (:func:`_fan`): triangles between the end
  edge's vertices plus the rest of the face on each side, each planar where the whole face
  cannot be (two planar faces that share a seam and start from collinear edges are
  coplanar, so the narrower part could never fold from a straight edge).  A fan fold's kind
  and target angle are the bend the placement gives it (:func:`fold_bends`); the grouping
  keeps staggering fold lines out of that face for ``StripSpec.transition_length`` so that it
  ramps gently;
* with ``GroupingParams.twist_fold`` > 0, a face whose placement is warped by more than that
  (the flank's twist where the depth changes along the span) is cut along its shorter 3D
  diagonal into two parts with a fold between them (:func:`_twist`, the fans'
  :func:`_split_faces`; its kind and target the bend the placement gives it): what lets
  the canopy's form keep its shell instead of shrinking its faces flat (BENCHMARKS.md
  "how much of the shell the form keeps");
* anchors are the vertices on supported surface edges.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from twin.records.design import DesignScene, FoldEdge, Layout, MeshGraph, NeighbourEdge

__all__ = ["build_mesh_graph", "mesh_summary", "fold_bends"]


_SURF: dict[int, tuple] = {}


def _surface_of(scene: DesignScene) -> tuple:
    """Per scene (cached on the object: the loop builds hundreds of graphs on one scene):
    its span surface, the analysis grid's points (N, 3) m and unit normals (N, 3), and a
    k-d tree over the points.  None of it depends on the grouping parameters."""
    hit = _SURF.get(id(scene))
    if hit is not None and hit[0] is scene:
        return hit[1:]
    from scipy.spatial import cKDTree

    from twin.design.analysis import analyse
    from twin.design.scene import span_surface

    ss = span_surface(scene)
    an = analyse(scene)  # a, b and the grid are the same for every GroupingParams
    AA, BB = np.meshgrid(an.a, an.b, indexing="ij")
    grid = np.asarray(an.grid, float).reshape(-1, 3)
    normals = np.asarray(ss.normals(AA, BB), float).reshape(-1, 3)
    if len(_SURF) > 8:
        _SURF.clear()
    _SURF[id(scene)] = (scene, ss, np.asarray(an.a, float), cKDTree(grid), normals)
    return _SURF[id(scene)][1:]


def build_mesh_graph(layout: Layout, scene: DesignScene, outlines: dict[str, tuple] | None = None) -> MeshGraph:
    """The :class:`MeshGraph` of ``layout`` on ``scene`` (``outlines``: piece id → stock outline)."""
    from twin.design.analysis import branch_changes, neighbours, seam_offset, split_part, transitions

    ss, a_grid, tree, n_grid = _surface_of(scene)
    specs = layout.specs
    ov = layout.params.overlap if layout.params.overlap >= 0 else scene.tolerances.overlap
    S = len(specs)
    stations = [np.asarray(sp.stations, float) for sp in specs]
    depths = [np.asarray(sp.depths, float) for sp in specs]
    seam_b = [specs[j - 1].seam_b[1] if j > 0 else specs[0].seam_b[0] for j in range(S + 1)]
    seam_z = [seam_offset(specs[j - 1], True) if j > 0 else seam_offset(specs[0], False) for j in range(S + 1)]

    # joint stations per strip (lap centres), and each piece's mesh extent
    joints = [[p.start + p.length - ov / 2 for p in row[:-1]] for row in layout.strips]
    lefts, rights = neighbours(specs)
    plain = all(lefts[k] == ([k - 1] if k else []) for k in range(S))
    # a split's transition joints are joints on the neighbouring strips' seams too
    tends = [([sp.start] if sp.joined[0] else []) + ([sp.length] if sp.joined[1] else []) for sp in specs]
    side_j = [[sorted(j for o in nb for j in joints[o] + tends[o]) for nb in (lefts[s], rights[s])] for s in range(S)]
    # a split's station is one span parameter a_s, but a different station on each strip's
    # guide curve: a neighbour's transition end meets a strip at that strip's own station of a_s
    a_split: dict[int, float] = {}
    if not plain:
        for k, sp in enumerate(specs):
            if (sp.joined[0] or sp.joined[1]) and sp.parent not in a_split:
                t_end = sp.length if sp.joined[1] else sp.start
                a_split[sp.parent] = float(np.interp(t_end, stations[k], a_grid))
        side_j = [[sorted([j for o in nb for j in joints[o]]
                          + sorted({float(np.interp(a_split[specs[o].parent], a_grid, stations[s]))
                                    for o in nb if any(specs[o].joined)}))
                   for nb in (lefts[s], rights[s])] for s in range(S)]
    a_cuts = sorted(a_split.values())
    wide = branch_changes(specs)  # corrugations whose branch count changes at their split

    def _wide(k: int, a: float) -> bool:  # strip k is on the wider (fewer branches) side of its split at a
        return wide.get(specs[k].parent, 0) == split_part(specs[k]) != 0 and a_split[specs[k].parent] == a
    ext = []
    for s, row in enumerate(layout.strips):
        e = []
        for k, p in enumerate(row):
            lo = specs[s].start if k == 0 else joints[s][k - 1]
            hi = specs[s].length if k == len(row) - 1 else joints[s][k]
            e.append((lo, hi))
        ext.append(e)

    v2: list[tuple[float, float]] = []
    v_tau: list[float] = []  # station of each vertex along its strip
    v_seam: list[int] = []  # the seam (0..S) each vertex lies on
    v_own: list[int] = []  # the strip it belongs to
    vp: list[int] = []
    faces, face_piece, face_strip = [], [], []
    fold_rows: list[tuple] = []
    keys, pids, metals, thick, depth, outl = [], [], [], [], [], []
    side_verts: dict[tuple[int, int], list[tuple[float, int, int]]] = {}  # (strip, side) -> (tau, v, piece)
    ends: dict[tuple[int, int], tuple[int, int, int, int]] = {}  # (strip, slot) -> (ll, lr, ul, ur)
    supported = {sp.edge: sp.range for sp in scene.supports}

    for s, row in enumerate(layout.strips):
        sp = specs[s]
        nbr = side_j[s]
        for k, p in enumerate(row):
            pi = len(keys)
            keys.append(p.key)
            pids.append(p.piece_id)
            metals.append(p.metal)
            thick.append(p.thickness)
            depth.append(p.fold_depth)
            outl.append(tuple(outlines.get(p.piece_id, ())) if outlines else ())
            lo, hi = ext[s][k]
            q = p.quad  # used part: LL, LR, UR, UL over [start, start+length]
            plen = max(p.length, 1e-12)
            ends_2d = ((q[0], q[3]), (q[1], q[2]))

            fl = [(tl, tr) for tl, tr in p.fold_stations if lo + 1e-6 < tl < hi - 1e-6 and lo + 1e-6 < tr < hi - 1e-6]
            st = []
            for side in (0, 1):
                taus = {lo, hi}
                taus.update(f[side] for f in fl)
                if plain:
                    taus.update(j for j in nbr[side] if lo + 1e-6 < j < hi - 1e-6)
                else:  # a neighbour's split station, mapped to this strip, may be a fold's to ~1e-16
                    for j in nbr[side]:
                        if lo + 1e-6 < j < hi - 1e-6 and all(abs(j - x) > 1e-7 for x in taus):
                            taus.add(j)
                st.append(sorted(taus))
            vid: dict[tuple[int, float], int] = {}
            for side in (0, 1):
                (x0, y0), (x1, y1) = ends_2d[side]
                sv = side_verts.setdefault((s, side), [])
                for tau in st[side]:
                    f = (tau - p.start) / plen
                    vi = len(v2)
                    vid[side, tau] = vi
                    v2.append((float(x0 + f * (x1 - x0)), float(y0 + f * (y1 - y0))))
                    v_tau.append(tau)
                    v_seam.append(s + side)
                    v_own.append(s)
                    vp.append(pi)
                    sv.append((tau, vi, pi))
            ends[s, k] = (vid[0, lo], vid[1, lo], vid[0, hi], vid[1, hi])
            cuts = [(lo, lo)] + fl + [(hi, hi)]
            f0 = len(faces)
            for j in range(len(cuts) - 1):
                (al, ar), (bl, br) = cuts[j], cuts[j + 1]
                right = [vid[1, t] for t in st[1] if ar - 1e-9 <= t <= br + 1e-9]
                left = [vid[0, t] for t in st[0] if al - 1e-9 <= t <= bl + 1e-9][::-1]
                faces.append(tuple(right + left))  # CCW in the placed frame (x across, y along)
                face_piece.append(pi)
                face_strip.append(s)
            for j, (tl, tr) in enumerate(fl):
                c_lo = 0.5 * (cuts[j][0] + cuts[j][1] + tl + tr) / 2
                c_hi = 0.5 * (tl + tr + cuts[j + 2][0] + cuts[j + 2][1]) / 2
                fold_rows.append((vid[0, tl], vid[1, tr], f0 + j, s, 0.5 * (tl + tr),
                                  0.5 * (sp.seam_b[0] + sp.seam_b[1]), c_hi - c_lo))

    # each vertex on its seam: span parameter and depth are the means over the strips
    # beside the seam (clamped to the span ends at the owner strip's ends), batched per seam
    tau = np.asarray(v_tau, float)
    seam = np.asarray(v_seam, int)
    own = np.asarray(v_own, int)
    A = np.empty(len(tau))
    B = np.empty(len(tau))
    Z = np.empty(len(tau))
    for j in (range(S + 1) if plain else ()):
        m = seam == j
        if not m.any():
            continue
        t = tau[m]
        side = [k for k in (j - 1, j) if 0 <= k < S]
        a = np.mean([np.interp(t, stations[k], a_grid) for k in side], axis=0)
        h = np.mean([np.interp(t, stations[k], depths[k]) for k in side], axis=0)
        a = np.where(t <= 1e-9, 0.0, a)
        length = np.array([specs[o].length for o in own[m]])
        a = np.where((t > 1e-9) & (t >= length - 1e-9), 1.0, a)
        A[m], B[m], Z[m] = a, seam_b[j], h * seam_z[j]
    vkey: list = [round(float(x), 6) for x in tau]  # what pairs a vertex with its twin across a seam
    if not plain:  # a split: each vertex on its own strip's seam, beside the strip across it at its station
        for v in range(len(tau)):
            s, side, t = int(own[v]), int(seam[v] - own[v]), float(tau[v])
            cut = [c for c, a_s in enumerate(a_cuts) if abs(t - np.interp(a_s, a_grid, stations[s])) < 1e-7]
            if cut:  # at a split's station: every strip on this seam there places it alike
                a = a_cuts[cut[0]]
                b = specs[s].seam_b[side]
                grp = [k for k in range(S) if min(abs(specs[k].seam_b[0] - b), abs(specs[k].seam_b[1] - b)) < 1e-9
                       and specs[k].start - 1e-7 <= np.interp(a, a_grid, stations[k]) <= specs[k].length + 1e-7]
                # a branch transition takes the narrower part's cross-section (its depth and
                # seam kinds): the wider part's end faces fold into a fan to meet it
                grp = [k for k in grp if not _wide(k, a)] or grp
                ref, right = s, side == 1
                if _wide(s, a):
                    ref = next(k for k in grp if specs[k].parent == specs[s].parent)
                    right = abs(specs[ref].seam_b[1] - b) < 1e-9
                h = float(np.mean([np.interp(a, a_grid, depths[k]) for k in grp]))
                A[v], B[v], Z[v] = a, b, h * seam_offset(specs[ref], right)
                vkey[v] = ("split", cut[0])
                continue
            across = [o for o in (lefts[s] if side == 0 else rights[s])
                      if specs[o].start - 1e-9 <= t <= specs[o].length + 1e-9][:1]
            ks = [s] + across
            a = float(np.mean([np.interp(t, stations[k], a_grid) for k in ks]))
            h = float(np.mean([np.interp(t, stations[k], depths[k]) for k in ks]))
            if t <= 1e-9:
                a = 0.0
            elif t >= stations[s][-1] - 1e-9:
                a = 1.0
            A[v], B[v], Z[v] = a, specs[s].seam_b[side], h * seam_offset(specs[s], side == 1)
    V3 = ss.points(A, B) + ss.normals(A, B) * Z[:, None] if len(tau) else np.zeros((0, 3))

    # a split's transition joints: where one strip before the split meets several after it
    # (or the reverse), the wider piece's end edge gets a vertex at each inner seam of the
    # narrower ones (placed where their corner is), and each part is a joint of its own
    tjoints: list[tuple[tuple[int, int], tuple[int, int]]] = []
    diagonals: list[tuple[int, int, int]] = []  # a branch transition's fan folds (P, t, first face)
    if not plain:
        V3 = [tuple(x) for x in V3.tolist()]
        reg: dict = {}
        by_before: dict[int, list] = {}
        for i, j, lo_b, hi_b in transitions(specs):
            by_before.setdefault(i, []).append((j, lo_b, hi_b))
        by_after: dict[int, list] = {}
        for i, lst in by_before.items():
            for j, lo_b, hi_b in lst:
                by_after.setdefault(j, []).append((i, lo_b, hi_b))
        for i, lst in by_before.items():
            kb = len(layout.strips[i]) - 1
            ul, ur = ends[i, kb][2], ends[i, kb][3]
            for j, lo_b, hi_b in lst:
                ll, lr = ends[j, 0][0], ends[j, 0][1]
                # the joint's two ends on each side: a strip's own corner, or a new vertex on
                # the other side's edge where this side's corner is
                pa = [ul, ur]
                pb = [ll, lr]
                for side, bb in ((0, lo_b), (1, hi_b)):
                    if abs(bb - specs[i].seam_b[side]) > 1e-12:  # inside the before piece's end edge
                        pa[side] = _edge_vertex(v2, v_tau, vp, V3, faces, face_piece, ul, ur, bb, specs[i].seam_b,
                                                pb[side], True, reg)
                    if abs(bb - specs[j].seam_b[side]) > 1e-12:  # inside the after piece's start edge
                        pb[side] = _edge_vertex(v2, v_tau, vp, V3, faces, face_piece, ll, lr, bb, specs[j].seam_b,
                                                pa[side], False, reg)
                tjoints.append(((pa[0], pa[1]), (pb[0], pb[1])))
        V3 = np.asarray(V3, float)
        if wide:
            fans = {}
            for (va, vb), pts in reg.items():
                s = int(v_own[va])
                if _wide(s, a_split[specs[s].parent]):
                    chain = [v for _, v in sorted(pts)]
                    fi = next(f for f, face in enumerate(faces) if face_piece[f] == vp[va] and va in face and vb in face)
                    fans[fi] = _fan(faces[fi], chain, specs[s].side, split_part(specs[s]) < 0, v_seam, v_own, v_tau)
            faces, face_piece, face_strip, fold_rows, diagonals = _split_faces(faces, face_piece, face_strip,
                                                                              fold_rows, fans)

    if layout.params.twist_fold > 0:  # warped faces fold along a diagonal (after the fans, not in them)
        from twin.stock.geometry import face_groups, plane_deviation

        V3 = np.asarray(V3, float)
        fanned = {f + k for p_, t_, f in diagonals for k in (0, 1)}
        warp = np.zeros(len(faces))
        for fis, idx in face_groups(faces, min_k=3):
            warp[fis] = plane_deviation(V3[idx])
        v2a, taua = np.asarray(v2, float), np.asarray(v_tau, float)
        twists = {fi: _twist(face, v2a, V3, taua)
                  for fi, face in enumerate(faces) if fi not in fanned and warp[fi] > layout.params.twist_fold}
        twists = {fi: parts for fi, parts in twists.items() if parts is not None}
        if twists:
            extra = np.array([len(twists.get(fi, (0,))) - 1 for fi in range(len(faces))])
            keep = np.arange(len(faces)) + np.concatenate([[0], np.cumsum(extra)[:-1]])  # old face -> its new index
            diagonals = [(p_, t_, int(keep[f])) for p_, t_, f in diagonals]  # fan parts are never split
            faces, face_piece, face_strip, fold_rows, more = _split_faces(faces, face_piece, face_strip, fold_rows,
                                                                         twists)
            diagonals = diagonals + more

    folds: list[FoldEdge] = []
    if fold_rows:
        fa = np.array([np.interp(r[4], stations[r[3]], a_grid) for r in fold_rows])
        fb = np.array([r[5] for r in fold_rows])
        ka = ss.curvatures(fa, fb)["ka"]
        for r, k in zip(fold_rows, ka):
            folds.append(FoldEdge(v0=r[0], v1=r[1], faces=(r[2], r[2] + 1), kind="mountain" if k < 0 else "valley",
                                  target_angle=float(abs(k) * r[6])))

    # orient every face counter-clockwise seen from the target surface's normal side: the
    # face's area vector against the normal at the nearest analysis grid point
    if faces:
        fidx = np.repeat(np.arange(len(faces)), [len(f) for f in faces])
        cur = np.fromiter((v for f in faces for v in f), int, len(fidx))
        nxt = np.fromiter((v for f in faces for v in f[1:] + f[:1]), int, len(fidx))
        cnt = np.bincount(fidx, minlength=len(faces)).astype(float)
        cen = np.stack([np.bincount(fidx, V3[cur, d], len(faces)) for d in range(3)], axis=1) / cnt[:, None]
        cr = np.cross(V3[cur] - cen[fidx], V3[nxt] - cen[fidx])
        n = np.stack([np.bincount(fidx, cr[:, d], len(faces)) for d in range(3)], axis=1)
        _, near = tree.query(cen)
        flip = np.einsum("ij,ij->i", n, n_grid[near]) < 0
        faces = [tuple(f[::-1]) if fl_ else f for f, fl_ in zip(faces, flip)]

    nb: list[NeighbourEdge] = []
    for s, row in enumerate(layout.strips):
        for k in range(len(row) - 1):
            a_ = ends[s, k]
            b_ = ends[s, k + 1]
            nb.append(NeighbourEdge(a=(a_[2], a_[3]), b=(b_[0], b_[1]), kind="joint", overlap=float(ov)))
    for ta, tb_ in tjoints:
        nb.append(NeighbourEdge(a=ta, b=tb_, kind="joint", overlap=float(ov)))
    pairs = [(s, s + 1) for s in range(S - 1)] if plain else [(s, j) for s in range(S) for j in rights[s]]
    for s, s2 in pairs:
        right = sorted(side_verts.get((s, 1), []))
        left = sorted(side_verts.get((s2, 0), []))
        seg_r = {(vkey[x[1]], vkey[y[1]]): (x[1], y[1]) for x, y in zip(right, right[1:]) if x[2] == y[2]}
        kind = specs[s].seam_kinds[1]
        for x, y in zip(left, left[1:]):
            if x[2] != y[2]:
                continue
            key = (vkey[x[1]], vkey[y[1]])
            if key in seg_r:
                nb.append(NeighbourEdge(a=seg_r[key], b=(x[1], y[1]), kind="seam", seam=kind, overlap=float(ov)))

    anchors: set[int] = set()
    if len(tau):
        U, W = ss.uv(A, B)
        U, W = np.asarray(U, float), np.asarray(W, float)
        for edge, (lo, hi) in supported.items():
            on, along = {"u0": (U, W), "u1": (1 - U, W), "v0": (W, U), "v1": (1 - W, U)}[edge]
            hit = (np.abs(on) < 1e-9) & (along >= lo - 1e-9) & (along <= hi + 1e-9)
            anchors.update(np.flatnonzero(hit).tolist())

    g = MeshGraph(
        scene=scene.name, pieces=tuple(keys), piece_ids=tuple(pids), piece_metal=tuple(metals),
        piece_thickness=tuple(thick), piece_fold_depth=tuple(depth), vertices_2d=tuple(v2),
        vertices_3d=tuple(map(tuple, V3.tolist())), vertex_piece=tuple(vp), faces=tuple(faces),
        face_piece=tuple(face_piece), face_strip=tuple(face_strip), fold_edges=tuple(folds),
        neighbour_edges=tuple(nb), anchors=tuple(sorted(anchors)), outlines=tuple(outl),
    )
    if diagonals:  # a fan's folds: the kind and angle of the bend the placement gives them
        g = replace(g, fold_edges=g.fold_edges + tuple(FoldEdge(v0=p, v1=t, faces=(f, f + 1), kind="mountain")
                                                       for p, t, f in diagonals))
        th = fold_bends(g)[len(folds):]
        g = replace(g, fold_edges=tuple(folds) + tuple(
            replace(fe, kind="mountain" if b >= 0 else "valley", target_angle=float(abs(b)))
            for fe, b in zip(g.fold_edges[len(folds):], th)))
    return g


def _twist(face: tuple, v2: np.ndarray, V3: np.ndarray, v_tau: np.ndarray) -> list[tuple] | None:
    """A warped face's two parts along its shorter 3D diagonal, the part with the lower end
    edge (smaller stations ``v_tau``) first and the other starting at a diagonal end (what
    :func:`_split_faces` expects), or ``None`` where the face has not four corners (in its
    piece-frame outline ``v2`` (V, 2): collinear side vertices are no corners)."""
    k = len(face)
    P = v2[list(face)]
    u, w = P - np.roll(P, 1, axis=0), np.roll(P, -1, axis=0) - P
    turn = np.abs(u[:, 0] * w[:, 1] - u[:, 1] * w[:, 0])
    c = np.flatnonzero(turn > 1e-9 * np.linalg.norm(u, axis=1) * np.linalg.norm(w, axis=1)).tolist()
    if len(c) != 4:
        return None
    low = min(range(4), key=lambda i: v_tau[face[c[i]]] + v_tau[face[c[(i + 1) % 4]]])
    ca, cb, cc, cd = (c[(low + i) % 4] for i in range(4))  # ca-cb the lower end edge, cc-cd the upper

    def path(i, j):  # face vertices from corner index i to j, going forward
        return [face[(i + t) % k] for t in range((j - i) % k + 1)]

    if np.linalg.norm(V3[face[ca]] - V3[face[cc]]) <= np.linalg.norm(V3[face[cb]] - V3[face[cd]]):
        return [tuple(path(ca, cc)), tuple(path(cc, ca))]
    return [tuple(path(cd, cb)), tuple(path(cb, cd))]


def _fan(face: tuple, chain: list[int], side: int, at_end: bool, v_seam, v_own, v_tau) -> list[tuple]:
    """The sub-faces (in fold order) a branch transition cuts the wider piece's face ``face``
    into: a fan of diagonal folds from its far corner ``P`` on the flank's lower seam (the
    left one for ``side`` 0, the right one for side 1; "far": at the other end from the
    transition, which is the face's end edge ``chain`` (left to right, with a vertex at every
    seam of the narrower part) if ``at_end``, else its start edge) to every vertex of
    ``chain`` but the corner on P's side.  Triangles between the chain's vertices, and the
    rest of the face on each side: each part is planar where the face as a whole cannot be
    (the chain's vertices lie at the narrower part's ridges and valleys).  Ordered so that
    the part holding the face's far edge (``P`` to the other far corner, the piece's previous
    fold or joint) is first if ``at_end`` and last otherwise, consecutive parts sharing one
    diagonal (the face's folds to its neighbours stay between consecutive faces)."""
    n0 = len(v_seam)

    def far(sd: int) -> int:
        vs = [v for v in face if v < n0 and v_seam[v] - v_own[v] == sd]
        return (min if at_end else max)(vs, key=lambda v: v_tau[v])

    P, Q = far(side), far(1 - side)
    k = face.index(P)
    cyc = list(face[k:] + face[:k])
    targets = set(chain[1:] if side == 0 else chain[:-1])
    cuts = sorted(cyc.index(t) for t in targets if 1 < cyc.index(t) < len(cyc) - 1)
    bounds = [1] + cuts + [len(cyc) - 1]
    parts = [tuple([P] + cyc[lo:hi + 1]) for lo, hi in zip(bounds, bounds[1:])]
    if (Q == cyc[-1]) == at_end:
        parts = parts[::-1]
    return parts


def _split_faces(faces, face_piece, face_strip, fold_rows, fans: dict) -> tuple:
    """Faces with each face ``fi`` of ``fans`` replaced by its parts (in place, in order),
    the fold rows' face indices moved with them, and the fans' diagonal folds ``(P, t,
    first face)``, one per pair of consecutive parts."""
    nf, npc, nst, start, count, diagonals = [], [], [], [], [], []
    for fi, face in enumerate(faces):
        parts = fans.get(fi, [face])
        start.append(len(nf))
        count.append(len(parts))
        for j, part in enumerate(parts):
            if j:
                (t,) = set(part) & set(parts[j - 1]) - {part[0]}
                diagonals.append((part[0], t, len(nf) - 1))
            nf.append(tuple(part))
            npc.append(face_piece[fi])
            nst.append(face_strip[fi])
    rows = [(r[0], r[1], start[r[2]] + count[r[2]] - 1, *r[3:]) for r in fold_rows]
    return nf, npc, nst, rows, diagonals


def _edge_vertex(v2, v_tau, vp, V3, faces, face_piece, va, vb, b, seam_b, twin, top: bool, reg: dict) -> int:
    """A vertex on the end edge ``va``-``vb`` of a piece at cross parameter ``b`` (its seams
    at ``seam_b``), at the 3D position of vertex ``twin`` (the corner it meets), put into
    the piece's face with that edge (between the edge's vertices already there); ``reg``
    remembers the vertices made per edge, so each is made once."""
    f = (b - seam_b[0]) / (seam_b[1] - seam_b[0])
    pts = reg.setdefault((va, vb), [(0.0, va), (1.0, vb)])
    for g, v in pts:
        if abs(g - f) < 1e-9:
            return v
    lo = max((p for p in pts if p[0] < f), key=lambda p: p[0])[1]
    hi = min((p for p in pts if p[0] > f), key=lambda p: p[0])[1]
    x = (1 - f) * np.asarray(v2[va]) + f * np.asarray(v2[vb])
    vi = len(v2)
    v2.append((float(x[0]), float(x[1])))
    v_tau.append(v_tau[va])
    vp.append(vp[va])
    V3.append(V3[twin])
    pts.append((f, vi))
    for fi, face in enumerate(faces):
        n = len(face)
        for q in range(n):
            if {face[q], face[(q + 1) % n]} == {lo, hi}:
                faces[fi] = face[:q + 1] + (vi,) + face[q + 1:]
                return vi
    raise ValueError(f"no face has the edge {lo}-{hi}")


def fold_bends(g: MeshGraph) -> np.ndarray:
    """Signed bend (rad, + mountain) of each of ``g.fold_edges`` in the graph's own initial
    placement, shape (F,).

    The dihedral about the fold line between its two faces' mean planes (Newell normals of
    the faces as oriented in the graph: counter-clockwise seen from the target's normal
    side), positive where the second face turns away from the first one's normal, i.e. the
    fold is convex seen from the normal side (the sign convention of
    :func:`twin.design.formfind.goals.signed_fold_angle`).  Only the turn about the fold
    line counts: the rest of the rotation between the two planes (the flank's twist where
    the depth changes along the span, its in-plane turn on a curved span) is no bend.
    """
    from twin.stock.geometry import face_groups, vector_areas

    if not g.fold_edges:
        return np.zeros(0)
    V = np.asarray(g.vertices_3d, dtype=float)
    nrm = np.zeros((len(g.faces), 3))
    cen = np.zeros((len(g.faces), 3))
    for fis, idx in face_groups(g.faces, min_k=3):
        P = V[idx]
        nrm[fis] = vector_areas(P)
        cen[fis] = P.mean(axis=1)
    nrm /= np.linalg.norm(nrm, axis=1, keepdims=True)
    i = np.array([fe.v0 for fe in g.fold_edges])
    j = np.array([fe.v1 for fe in g.fold_edges])
    fa = np.array([fe.faces[0] for fe in g.fold_edges])
    fb = np.array([fe.faces[1] for fe in g.fold_edges])
    na, nb = nrm[fa], nrm[fb]
    e = V[j] - V[i]
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    # orient the hinge counter-clockwise along face a: a lies left of it seen from a's normal
    e *= np.where(np.einsum("ij,ij->i", np.cross(na, e), cen[fa] - V[i]) < 0, -1.0, 1.0)[:, None]
    pa = na - np.einsum("ij,ij->i", na, e)[:, None] * e
    pb = nb - np.einsum("ij,ij->i", nb, e)[:, None] * e
    return np.arctan2(np.einsum("ij,ij->i", np.cross(pa, pb), e), np.einsum("ij,ij->i", pa, pb))


def mesh_summary(g: MeshGraph) -> dict:
    """Counts of a mesh graph (for summaries and tests)."""
    return {"pieces": len(g.pieces), "vertices": len(g.vertices_2d), "faces": len(g.faces),
            "folds": len(g.fold_edges), "joints": sum(e.kind == "joint" for e in g.neighbour_edges),
            "seams": sum(e.kind == "seam" for e in g.neighbour_edges), "anchors": len(g.anchors)}
