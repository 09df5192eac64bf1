"""Structural evaluation of a form-found corrugated shell with shell finite elements.

Input is the relaxed 3D mesh as form-finding returns it (vertices, polygon faces, the
piece each face belongs to; neighbouring pieces share the vertices of their joint edges)
with per-piece metal and thickness, the support vertices and the scene's loads.

Element: flat shell quads with discrete-Kirchhoff (DKQ) bending and the GQ12 membrane
with drilling rotations (:mod:`twin.design.fe.dkq`, :mod:`twin.design.fe.gq12`) — the
formulation of OpenSees' ShellDKGQ, which it equals on the same mesh to ~1e-9 (tests).
The faces are thin sheet panels between folds, 2 elements across at refine 1: MITC4's
Reissner–Mindlin bending is rigid on a clamped panel that coarse (its only mode is
transverse shear), DKQ is exact there; the bilinear membrane locks in in-plane bending
of a flank, GQ12 much less (a 2 × 1 in-plane cantilever 0.85 of beam theory, bilinear
+ QM6 modes 0.59).  On the canopy, refine 1 is within ~2 % of refine 8 with DKQ+GQ12
(DKQ+QM6: 10 % under).  ``membrane="qm6"`` is the previous element (bilinear + QM6
incompatible modes + Hughes–Brezzi drilling), ``bending="mitc4", membrane="bilinear"``
plain MITC4 = OpenSees' ShellMITC4.

Meshing: every face polygon is split into quads at its centroid and edge mid-points
(k quads for a k-gon; a non-convex face as triangles fanned from its reflex corner, three
quads each, so every quad is convex), each refined
``refine × refine``; shared fold edges inside a piece
are merged (the fold is continuous sheet).  Each piece gets its own nodes, so the
pieces meet only through the **joint model**:

* A joint (two pieces sharing an edge) is a bolted folded overlap.  Its bolts are smeared
  along the edge as translational springs between the coincident nodes of the two
  pieces: stiffness per bolt from EN 1993-1-8:2005 Table 6.11, component 12 (bolts in
  bearing), ``k = 24·k_b·k_t·d·f_u`` (N/mm with d in mm, f_u in MPa) with
  ``k_t = min(1.5·t/16 mm, 2.5)`` and ``k_b = 1.25`` (end and edge distances of at least
  2·d, as the plan drills them), spread over the bolt spacing.  Rotations are tied by the
  flap's bending between its fold and the bolt line, ``4·D/(lap/2)`` per metre
  (:class:`BoltJoint`), independent of the mesh.
* Support vertices (anchors) are clamped, and so is every FE node on a face edge between
  two support vertices: the shell is bolted to its foundation rail along its whole root.

Deflection is reported two ways.  ``line_deflection_m`` is the largest deflection of the
shell's *structural lines* — mesh vertices shared by two or more faces: fold lines,
ridge/valley seams, joints — the corrugation's load path, which the serviceability limit
is checked against.  ``max_deflection_m`` is the largest of any FE node, including the
middle of wide thin panels and free corners; that local plate bending is computed
linearly, and for deflections many times the sheet thickness a real sheet stiffens by
membrane action that a linear analysis does not have, so it overstates the local value.

Load cases (characteristic, :class:`~twin.records.design.Loads`): ``self_weight``;
``snow`` = self-weight + uniform load on plan; ``wind`` = self-weight + pressure normal
to the surface, pushing down; ``wind_uplift`` = self-weight + the same pressure lifting.  Results per case and the governing values: deflections (per mesh vertex
and max), self-weight mass, utilisation per face (surface von Mises / yield), reactions.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np

from twin.design.fe.mitc4 import _membrane_kind
from twin.design.fe.model import DOF, ShellModel, solve_cases
from twin.errors import EvaluationError
from twin.stock.geometry import vector_areas
from twin.stock.materials import get_material

__all__ = ["BoltJoint", "build_shell", "analyse"]


@dataclass(frozen=True)
class BoltJoint:
    """Joint model parameters: a folded overlap (one piece's flap folded onto the
    neighbour's face) bolted on the flap's centre line, as fab drills it
    (:mod:`twin.fab.plan`: a 15 mm lap takes M3, pitch ≤ 60 mm).

    * translation: bolts in bearing (EN 1993-1-8:2005 Table 6.11, component 12),
      smeared along the joint at ``spacing``;
    * rotation about the joint (and the other two rotations): the flap between its fold
      and the bolt line, lever ``e = lap / 2``, bends like a plate strip clamped under
      the bolts: ``k_φ = 4·D/e`` per metre of joint (N·m/rad/m), D = E·t³/(12(1-ν²)) of the
      thinner sheet.  An upper estimate (between bolts the lap is not clamped); it does
      not depend on the FE mesh.

    Attributes:
        diameter: bolt diameter d (m); M3 by default (the canopy's 15 mm laps).
        spacing: bolt spacing along a joint (m).
        k_b: bearing coefficient (EN 1993-1-8 Table 6.11 note), 1.25 for e >= 2d.
        lap: overlap (flap) width (m).
        rotation_factor: multiplies k_φ (1: the flap estimate; for sensitivity studies).
    """

    diameter: float = 0.003
    spacing: float = 0.06
    k_b: float = 1.25
    lap: float = 0.015
    rotation_factor: float = 1.0

    def bolt_stiffness(self, t: float, fu: float) -> float:
        """Translational stiffness of one bolt (N/m) for sheet thickness t (m) and UTS fu (Pa)."""
        d_mm, t_mm, fu_mpa = self.diameter * 1e3, t * 1e3, fu / 1e6
        k_t = min(1.5 * t_mm / 16.0, 2.5)
        return 24.0 * self.k_b * k_t * d_mm * fu_mpa * 1e3  # N/mm → N/m

    def rotation_stiffness(self, D: float) -> float:
        """Rotational stiffness per metre of joint (N·m/rad/m) for plate stiffness D (N·m)."""
        return self.rotation_factor * 4.0 * D / (0.5 * self.lap)


#: a polygon vertex whose edges turn by less than this (rad) is a point on a straight edge
#: (a T-junction with a neighbouring piece's joint), not a corner of the face
STRAIGHT_TURN = np.radians(20.0)


def _split_face(corners: np.ndarray) -> list[np.ndarray]:
    """A k-gon (k, 3) → quads (each (4, 3)) through its centroid and edge mid-points.

    A vertex where the outline runs on nearly straight (turn < :data:`STRAIGHT_TURN`) is
    a T-junction — the end of a neighbouring piece's joint on this face's edge.  As a
    corner it would make a quad with a 180° angle there (singular at that node; inverted
    once refined), so it takes the place of the mid-point of the straight edge it lies on
    (one per edge).  Returns k' quads, k' the number of real corners.
    """
    k = len(corners)
    c = corners.mean(axis=0)
    straight = np.zeros(k, bool)
    if k > 4:
        for i in range(k):
            a, b = corners[i] - corners[i - 1], corners[(i + 1) % k] - corners[i]
            cosang = a @ b / max(np.linalg.norm(a) * np.linalg.norm(b), 1e-300)
            straight[i] = cosang > np.cos(STRAIGHT_TURN)
        for i in range(k):  # at most one per edge: no two neighbours
            if straight[i] and straight[(i + 1) % k]:
                straight[(i + 1) % k] = False
        if k - straight.sum() < 3:
            straight[:] = False
    idx = np.flatnonzero(~straight)
    kk = len(idx)
    mids = []
    for j in range(kk):
        i0, i1 = idx[j], idx[(j + 1) % kk]
        between = (i1 - i0) % k
        mids.append(corners[(i0 + 1) % k] if between == 2 else 0.5 * (corners[i0] + corners[i1]))
    n = vector_areas(corners)
    turns = _turns(corners[idx], n)
    if np.all(turns > 0):  # the real corners convex: the centroid split is convex
        return [np.array([corners[idx[j]], mids[j], c, mids[j - 1]]) for j in range(kk)]
    # a non-convex face (a dart, a staggered pentagon): whatever the centre, the sub-quad at a
    # reflex corner keeps its reflex angle, so triangles fanned from that corner instead, each
    # split into three quads at its centroid and edge mid-points (the face's edges keep their
    # mid-point nodes: the mesh stays conforming)
    fan = _fan_quads(corners, int(idx[np.flatnonzero(turns <= 0)[0]]))
    if all(_turns(q, n).min() > 0 for q in fan):
        return fan
    return [np.array([corners[idx[j]], mids[j], c, mids[j - 1]]) for j in range(kk)]


def _fan_quads(corners: np.ndarray, r: int) -> list[np.ndarray]:
    """A k-gon (k, 3) as ``3 (k - 2)`` quads: triangles fanned from its corner ``r``, each
    split into three quads at its centroid and edge mid-points."""
    k = len(corners)
    quads = []
    for i in range(1, k - 1):
        a, b, cc = corners[r], corners[(r + i) % k], corners[(r + i + 1) % k]
        g = (a + b + cc) / 3.0
        mab, mbc, mca = 0.5 * (a + b), 0.5 * (b + cc), 0.5 * (cc + a)
        quads += [np.array([a, mab, g, mca]), np.array([b, mbc, g, mab]), np.array([cc, mca, g, mbc])]
    return quads


def _turns(X: np.ndarray, n: np.ndarray) -> np.ndarray:
    """How polygons ``X`` (..., k, 3) turn at each corner about normal ``n`` (..., 3): the
    cross product of the edges into and out of corner i, along ``n``, shape (..., k);
    positive everywhere for a convex polygon running counter-clockwise about ``n``."""
    e = np.roll(X, -1, axis=-2) - X
    return np.einsum("...kd,...d->...k", np.cross(np.roll(e, 1, axis=-2), e), n)


def _split_faces(V: np.ndarray, faces) -> tuple[np.ndarray, np.ndarray]:
    """All faces split by :func:`_split_face`: quads (q, 4, 3) and the face of each (q,),
    in face order.  Triangles and quadrilaterals (no T-junction test below 5 corners) are
    split all at once."""
    k = np.fromiter((len(f) for f in faces), int, len(faces))
    parts, owner, rank = [], [], []
    for kk in (3, 4):
        sel = np.flatnonzero(k == kk)
        if len(sel) == 0:
            continue
        C = V[np.array([faces[f] for f in sel], dtype=int)]  # (n, kk, 3)
        c = C.mean(axis=1, keepdims=True)
        mid = 0.5 * (C + np.roll(C, -1, axis=1))  # mid[j] on edge j → j+1
        Q = np.stack([C, mid, np.broadcast_to(c, C.shape), np.roll(mid, 1, axis=1)], axis=2)  # (n, kk, 4, 3)
        # a non-convex quad (a dart): its centroid split leaves a sub-quad inverted
        ok = (_turns(C, vector_areas(C)) > 0).all(axis=1) if kk == 4 else np.ones(len(sel), bool)
        parts.append(Q[ok].reshape(-1, 4, 3))
        owner.append(np.repeat(sel[ok], kk))
        rank.append(np.tile(np.arange(kk), int(ok.sum())))
        for f in sel[~ok]:
            qs = _split_face(V[list(faces[f])])
            parts.append(np.array(qs))
            owner.append(np.full(len(qs), f))
            rank.append(np.arange(len(qs)))
    for f in np.flatnonzero(k > 4):
        qs = _split_face(V[list(faces[f])])
        parts.append(np.array(qs))
        owner.append(np.full(len(qs), f))
        rank.append(np.arange(len(qs)))
    if np.any(k < 3):
        raise EvaluationError(f"structure: face {int(np.flatnonzero(k < 3)[0])} has fewer than 3 vertices")
    owner_a, rank_a = np.concatenate(owner), np.concatenate(rank)
    order = np.lexsort((rank_a, owner_a))
    return np.concatenate(parts)[order], owner_a[order]


def build_shell(vertices: np.ndarray, faces: Sequence[Sequence[int]], face_piece: Sequence[int],
                piece_metal: Sequence[str], piece_thickness: Sequence[float], anchors: Sequence[int],
                refine: int = 2, joint: BoltJoint = BoltJoint(), incompatible: bool = True,
                bending: str = "dkq", membrane: str | None = "gq12"):
    """The FE model of a form-found shell (without loads).

    The element (see the module docstring): ``bending="dkq"`` (discrete Kirchhoff, thin
    sheet) with ``membrane="gq12"`` (= OpenSees ShellDKGQ); ``"qm6"``/``"bilinear"`` the
    others (``membrane=None``: from ``incompatible``); ``bending="mitc4",
    membrane="bilinear"`` is plain MITC4, OpenSees' ShellMITC4.

    Returns:
        model: :class:`ShellModel` (self-weight on, no other loads yet);
        vertex_node: (n,) an FE node at each mesh vertex (of the first piece using it);
        elem_face: (m,) the mesh face of each FE element.
    """
    V = np.asarray(vertices, float)
    face_piece = np.asarray(face_piece, int)
    if len(faces) == 0:
        raise EvaluationError("structure: the mesh has no faces")
    scale = max(float(np.ptp(V, axis=0).max()), 1e-6)
    from twin.design.fe.mesh import refine_quads

    quads_xyz, elem_face = _split_faces(V, faces)
    elem_piece = face_piece[elem_face]
    # merge nodes within a piece, never across pieces: one lexicographic unique over
    # (piece, rounded position); the nodes come out grouped by piece
    pts = quads_xyz.reshape(-1, 3)
    key = np.column_stack([np.repeat(elem_piece, 4), np.round(pts / (scale * 1e-9)).astype(np.int64)])
    uniq, inv = _unique_rows(key)
    nodes_m = np.zeros((len(uniq), 3))
    nodes_m[inv] = pts
    quads_m = inv.reshape(-1, 4)
    nodes_all, quads_all, face_all, piece_all = [], [], [], []
    if refine <= 1:
        nodes_all, quads_all, face_all, piece_all = [nodes_m], [quads_m], [elem_face], [elem_piece]
    offset = 0
    for p in (np.unique(elem_piece) if refine > 1 else []):
        sel = np.flatnonzero(elem_piece == p)
        pts = quads_xyz[sel].reshape(-1, 3)
        key = np.round(pts / (scale * 1e-9)).astype(np.int64)
        uniq, inv = np.unique(key, axis=0, return_inverse=True)
        nodes_p = np.zeros((len(uniq), 3))
        nodes_p[inv.reshape(-1)] = pts
        n2, q2, parent = refine_quads(nodes_p, inv.reshape(-1, 4), refine)
        nodes_all.append(n2)
        quads_all.append(q2 + offset)
        face_all.append(elem_face[sel][parent])
        piece_all.append(np.full(len(q2), p))
        offset += len(n2)
    nodes = np.vstack(nodes_all)
    quads = np.vstack(quads_all)
    elem_face = np.concatenate(face_all)
    elem_piece = np.concatenate(piece_all)
    _check_elements(nodes[quads], elem_face)
    node_piece = np.empty(len(nodes), int)
    node_piece[quads.reshape(-1)] = np.repeat(elem_piece, 4)
    # materials
    mats = [get_material(m) for m in piece_metal]
    t = np.asarray(piece_thickness, float)[elem_piece]
    E = np.array([mats[p].youngs_modulus for p in elem_piece])
    nu = np.array([mats[p].poisson for p in elem_piece])
    rho = np.array([mats[p].density for p in elem_piece])
    fy = np.array([mats[p].yield_strength for p in elem_piece])
    # coincident nodes: joints between pieces, and the FE node of each mesh vertex
    from scipy.spatial import cKDTree

    tree = cKDTree(nodes)
    tol = scale * 1e-7
    vertex_node = tree.query(V)[1]
    pairs = np.array(sorted(tree.query_pairs(tol)), dtype=int).reshape(-1, 2)
    pairs = pairs[node_piece[pairs[:, 0]] != node_piece[pairs[:, 1]]]
    pairs = _on_joint_edges(pairs, nodes, node_piece, V, faces, face_piece, tol)
    fixed = np.zeros((len(nodes), DOF), bool)
    anchor_set = {int(a) for a in anchors}
    for hits in tree.query_ball_point(V[sorted(anchor_set)], tol) if anchor_set else []:
        fixed[hits] = True
    # a face edge between two support vertices sits on the support rail along its length
    for face in faces:
        for a, b in zip(face, tuple(face[1:]) + tuple(face[:1])):
            if int(a) in anchor_set and int(b) in anchor_set:
                fixed[_on_segment(nodes, V[a], V[b], tol)] = True
    if not fixed.any():
        raise EvaluationError("structure: no support vertices (anchors) in the mesh; the scene needs supports")
    springs, kvals = _joint_springs(nodes, quads, pairs, node_piece, elem_piece, piece_metal, piece_thickness, mats, joint)
    model = ShellModel(nodes, quads, E, nu, t, rho, fy, fixed, springs=springs, spring_stiffness=kvals,
                       element_group=elem_face, incompatible=incompatible, bending=bending,
                       membrane=membrane)
    return model, vertex_node, elem_face


def _unique_rows(key: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``np.unique(key, axis=0, return_inverse=True)`` for an (n, k) integer array (the
    same rows in the same lexicographic order, inverse (n,)), by one ``lexsort``: about
    4× faster than the structured-dtype sort ``np.unique`` does along an axis."""
    order = np.lexsort(key.T[::-1])
    srt = key[order]
    new = np.empty(len(key), bool)
    new[:1] = True
    np.any(srt[1:] != srt[:-1], axis=1, out=new[1:])
    inv = np.empty(len(key), np.int64)
    inv[order] = np.cumsum(new) - 1
    return srt[new], inv


def _on_joint_edges(pairs, nodes, node_piece, V, faces, face_piece, tol) -> np.ndarray:
    """Keep the coincident node pairs that lie on an edge the two pieces share (a bolted
    joint).  Pieces that only touch at a corner are not joined: fab bolts joints along
    shared edges only, and a single node spring would be a point connection whose
    stiffness fades with mesh refinement (logarithmic singularity of a point-held plate)."""
    if len(pairs) == 0:
        return pairs
    # every face edge (lo, hi) with its face's piece; the distinct (edge, piece) rows, sorted
    k = np.fromiter((len(face) for face in faces), np.int64, len(faces))
    A0 = np.fromiter((v for face in faces for v in face), np.int64, int(k.sum()))
    first = np.cumsum(k) - k
    B0 = np.roll(A0, -1)
    B0[first + k - 1] = A0[first]
    ep = _unique_rows(np.column_stack([np.minimum(A0, B0), np.maximum(A0, B0),
                                       np.repeat(np.asarray(face_piece, np.int64), k)]))[0]
    # edges of two or more pieces: each pair of their pieces (a < b) shares the edge
    start = np.flatnonzero(np.r_[True, np.any(ep[1:, :2] != ep[:-1, :2], axis=1)])
    cnt = np.diff(np.r_[start, len(ep)])
    rows = []
    for s0, c in zip(start[cnt > 1].tolist(), cnt[cnt > 1].tolist()):
        e, ps = (int(ep[s0, 0]), int(ep[s0, 1])), ep[s0:s0 + c, 2].tolist()
        rows += [(ps[i], ps[j], *e) for i in range(c) for j in range(i + 1, c)]
    if not rows:
        return pairs[:0]
    # join each node pair with the edges its two pieces share (sorted by piece-pair key;
    # the order of a pair's edges does not matter: a pair is kept when any of them holds it)
    R = np.array(rows, dtype=np.int64)
    P = int(max(node_piece.max(), R[:, :2].max())) + 1
    ekey = R[:, 0] * P + R[:, 1]
    eab = R[:, 2:].astype(int)
    o = np.argsort(ekey, kind="stable")
    ekey, eab = ekey[o], eab[o]
    pp = np.sort(np.column_stack([node_piece[pairs[:, 0]], node_piece[pairs[:, 1]]]), axis=1)
    pkey = pp[:, 0].astype(np.int64) * P + pp[:, 1]
    lo = np.searchsorted(ekey, pkey, "left")
    cnt = np.searchsorted(ekey, pkey, "right") - lo
    ip = np.repeat(np.arange(len(pairs)), cnt)
    ie = lo[ip] + (np.arange(len(ip)) - np.repeat(np.cumsum(cnt) - cnt, cnt))
    Pn = nodes[pairs[ip, 0]]
    A = V[eab[ie, 0]]
    D = V[eab[ie, 1]] - A
    s = np.clip(np.einsum("kd,kd->k", Pn - A, D) / np.maximum(np.einsum("kd,kd->k", D, D), 1e-300), 0.0, 1.0)
    hit = np.linalg.norm(Pn - (A + s[:, None] * D), axis=1) <= tol
    keep = np.bincount(ip[hit], minlength=len(pairs)) > 0
    return pairs[keep]


def _on_segment(P: np.ndarray, a: np.ndarray, b: np.ndarray, tol: float) -> np.ndarray:
    """Indices of points (n, 3) within ``tol`` of the segment a–b."""
    d = b - a
    L2 = float(d @ d) or 1e-300
    s = np.clip((P - a) @ d / L2, 0.0, 1.0)
    return np.flatnonzero(np.linalg.norm(P - (a + s[:, None] * d), axis=1) <= tol)


def _line_vertices(faces) -> np.ndarray:
    """Mesh vertices on the shell's structural lines: shared by two or more faces (fold
    lines, ridge/valley seams and joints), where the corrugation carries its load."""
    v, c = np.unique(np.fromiter((int(v) for f in faces for v in f), np.int64), return_counts=True)
    return v[c >= 2].astype(int)


def _check_elements(quads_xyz: np.ndarray, elem_face: np.ndarray) -> None:
    """Refuse faces that fold over themselves (a non-positive Jacobian anywhere in a quad)."""
    from twin.design.fe import mitc4

    _, xl = mitc4.element_frames(quads_xyz)
    bad = np.zeros(len(quads_xyz), bool)
    for xi, eta in mitc4.GAUSS:
        _, dn = mitc4._shape(xi, eta)
        J = mitc4._jacobians(xl, dn)
        bad |= (J[:, 0, 0] * J[:, 1, 1] - J[:, 0, 1] * J[:, 1, 0]) <= 0
    if bad.any():
        faces = sorted(set(elem_face[bad].tolist()))
        raise EvaluationError(f"structure: face(s) {faces[:5]} of the form-found mesh fold over themselves "
                              "(self-intersecting or inverted polygons); the shell cannot be analysed")


def _joint_springs(nodes, quads, pairs, node_piece, elem_piece, piece_metal, piece_thickness, mats, joint: BoltJoint):
    if len(pairs) == 0:
        return np.zeros((0, 2), int), np.zeros((0, DOF))
    # tributary length of a joint node: half the distance to its joint neighbours on the same piece
    trib = np.zeros(len(nodes))
    on_joint = np.zeros(len(nodes), bool)
    on_joint[pairs.ravel()] = True
    edges = np.concatenate([quads[:, [0, 1]], quads[:, [1, 2]], quads[:, [2, 3]], quads[:, [3, 0]]])
    edges = edges[on_joint[edges[:, 0]] & on_joint[edges[:, 1]]]
    edges = np.unique(np.sort(edges, axis=1), axis=0)
    lengths = np.linalg.norm(nodes[edges[:, 0]] - nodes[edges[:, 1]], axis=1)
    np.add.at(trib, edges[:, 0], 0.5 * lengths)
    np.add.at(trib, edges[:, 1], 0.5 * lengths)
    P = len(piece_thickness)
    kt_p = np.array([joint.bolt_stiffness(piece_thickness[p], mats[p].uts) for p in range(P)])
    D_p = np.array([mats[p].youngs_modulus * piece_thickness[p] ** 3 / (12 * (1 - mats[p].poisson ** 2))
                    for p in range(P)])
    pa, pb = node_piece[pairs[:, 0]], node_piece[pairs[:, 1]]
    L = np.maximum(np.minimum(trib[pairs[:, 0]], trib[pairs[:, 1]]), 1e-4)
    k = np.empty((len(pairs), DOF))
    k[:, :3] = (np.minimum(kt_p[pa], kt_p[pb]) * L / joint.spacing)[:, None]
    k[:, 3:] = (joint.rotation_stiffness(np.minimum(D_p[pa], D_p[pb])) * L)[:, None]
    return pairs, k


def _face_edges(faces) -> np.ndarray:
    """(E, 2) every face's edges (a < b), one row per face side (shared edges repeat)."""
    flat = np.fromiter((int(v) for f in faces for v in f), np.int64)
    k = np.fromiter((len(f) for f in faces), np.int64, len(faces))
    nxt = np.arange(len(flat)) + 1
    nxt[np.cumsum(k) - 1] = np.cumsum(k) - k  # each face closes on its first vertex
    return np.sort(np.column_stack([flat, flat[nxt]]), axis=1) if len(flat) else np.zeros((0, 2), np.int64)


def _free_boundary_vertices(faces, anchors) -> np.ndarray:
    """Vertices on the mesh boundary (edges of one face only) that are not supports:
    the shell's free edges (side edges and tip of a cantilever)."""
    e, c = np.unique(_face_edges(faces), axis=0, return_counts=True)
    return np.setdiff1d(np.unique(e[c == 1]), np.asarray(list(anchors), dtype=np.int64))


def analyse(vertices, faces, face_piece, piece_metal, piece_thickness, anchors, loads, refine: int = 2,
            joint: BoltJoint = BoltJoint(), panels: bool = False, incompatible: bool = True,
            bending: str = "dkq", membrane: str | None = "gq12") -> dict:
    """Deflections, mass, utilisation and reactions of a form-found shell under the scene's loads.

    Args:
        vertices (n, 3), faces, face_piece (F,), piece_metal/piece_thickness (P,), anchors:
            the form-found mesh (m) and its supports.
        loads: :class:`twin.records.design.Loads`.
        incompatible, bending, membrane: the element (:func:`build_shell`).
        panels: add ``panels``, the local check of every flat panel (flank between folds)
            as a large-deflection plate strip (:func:`twin.design.fe.panel.panel_check`).
    Returns:
        a JSON-able dict (``structure.json``): ``cases`` {name: {line_deflection_m,
        max_deflection_m, max_utilisation, reaction_total_N}}, ``governing`` case (largest
        line deflection), ``line_deflection_m``, ``line_deflection_free_edge_m`` /
        ``line_deflection_interior_m`` (the structural lines on the free edges — side edges,
        tip — and the others, governing case), ``max_deflection_m`` (any FE node),
        ``vertex_deflection_m`` (n,), ``face_utilisation`` (F,), ``mass_kg``,
        ``reactions_N`` (per anchor vertex, governing case), ``fe`` mesh sizes.
    """
    model, vertex_node, elem_face = build_shell(vertices, faces, face_piece, piece_metal, piece_thickness,
                                                anchors, refine, joint, incompatible, bending, membrane)
    m = len(model.quads)
    cases = {"self_weight": dict()}
    if loads.snow:
        cases["snow"] = dict(area_load_z=np.full(m, float(loads.snow)))
    if loads.wind:
        # wind pushes along -normal of the target side (the face normal g3 points "up");
        # a canopy also takes it as suction from below (EN 1991-1-4 §7.3: net pressure
        # coefficients of canopy roofs have both signs): the uplift case
        cases["wind"] = dict(pressure=np.full(m, -float(loads.wind)))
        cases["wind_uplift"] = dict(pressure=np.full(m, float(loads.wind)))
    sols = solve_cases(model, cases, self_weight=bool(loads.self_weight))
    F = len(faces)
    lines = _line_vertices(faces)
    out_cases = {}
    gov, gov_d = None, -1.0
    for name, sol in sols.items():
        d_line = float(sol.deflection[vertex_node[lines]].max()) if len(lines) else sol.max_deflection
        out_cases[name] = {
            "line_deflection_m": d_line,
            "max_deflection_m": sol.max_deflection,
            "max_utilisation": float(sol.utilisation.max()),
            "reaction_total_N": sol.reactions[:, :3].sum(axis=0).tolist(),
        }
        if d_line > gov_d:
            gov, gov_d = name, d_line
    sol = sols[gov]
    util = np.zeros(F)
    np.maximum.at(util, elem_face, np.max([s.utilisation for s in sols.values()], axis=0))
    from scipy.spatial import cKDTree

    near = cKDTree(model.nodes).query_ball_point(np.asarray(vertices, float)[list(anchors)], 1e-9) if len(anchors) else []
    anchor_react = [sol.reactions[hits, :3].sum(axis=0).tolist() for hits in near]
    on_free = np.isin(lines, _free_boundary_vertices(faces, anchors))
    d_lines = sol.deflection[vertex_node[lines]] if len(lines) else np.zeros(0)
    split = {"line_deflection_free_edge_m": float(d_lines[on_free].max()) if on_free.any() else 0.0,
             "line_deflection_interior_m": float(d_lines[~on_free].max()) if (~on_free).any() else 0.0}
    if panels:
        from twin.design.fe.panel import panel_check

        mats = [get_material(mname) for mname in piece_metal]
        split["panels"] = panel_check(
            vertices, faces, face_piece, np.array([mm.youngs_modulus for mm in mats]),
            np.array([mm.poisson for mm in mats]), np.asarray(piece_thickness, float),
            np.array([mm.density for mm in mats]), np.array([mm.yield_strength for mm in mats]),
            float(loads.snow or 0.0), float(loads.wind or 0.0), bool(loads.self_weight))
    return {
        "cases": out_cases,
        "governing": gov,
        "line_deflection_m": gov_d,
        "max_deflection_m": max(c["max_deflection_m"] for c in out_cases.values()),
        "vertex_deflection_m": sol.deflection[vertex_node].tolist(),
        "face_utilisation": util.tolist(),
        "max_utilisation": float(util.max()),
        "mass_kg": sol.mass,
        "reactions_N": anchor_react,
        "fe": {"nodes": len(model.nodes), "quads": m, "joint_springs": int(len(model.springs)), "refine": refine,
               "element": f"{bending}+{_membrane_kind(membrane, incompatible)}"},
    } | split
