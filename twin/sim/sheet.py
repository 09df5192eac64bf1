"""Sheet parts as MuJoCo bodies: rigid panels of real mass joined by elasto-plastic fold hinges.

A piece (outline in its own frame, fold lines) becomes a tree of bodies: the outline is
split along the fold lines into faces (shapely); the face containing the root point (the
gripper position, else the largest face) is the root body with a free joint, every other
face hangs from its neighbour across a fold by a hinge on the fold line whose spring has
the stiffness and plastic threshold of :func:`twin.sim.hinge.hinge_params`
(``springyield``: MuJoCo 4 ideal elasto-plasticity, the plastic reference in
``mjData.plastic``).  Panels are prisms of the sheet thickness (convex mesh per face; a
concave face is split into triangles' convex hull pieces by shapely triangulation), with
the face's real mass and inertia (ρ · area · t; polygon second moments).

Hinge sign: a positive hinge angle is a *valley* fold (the child face rises toward the
piece's +z, the side the punch presses from); a mountain fold is the same with the piece
turned over.  Bend angle = |hinge angle| (0 flat).

Contacts: panel geoms are in the ``collision`` class of the panels' own default
(``sheet``), with stiff contact parameters (solref time constant 2 ms, impedance up to
0.9999) so that a 10 g panel squeezed between punch and die by hundreds of newtons
penetrates only micrometres — a numerical choice documented in twin/sim/bendtest.py.
Arrays: outlines (n, 2) m in the piece frame; positions m; angles rad.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from twin.errors import SimulationError
from twin.records.stock import Material
from twin.sim.hinge import HingeParams

__all__ = ["SHEET_SOLREF", "SHEET_SOLIMP", "Face", "FoldHinge", "PieceModel", "split_faces",
           "strip_spec", "piece_spec", "polygon_inertia"]

#: Contact time constant (s) and damping ratio of sheet contacts (numerical, 2 timesteps).
SHEET_SOLREF = (0.002, 1.0)
#: Contact impedance (d0, dwidth, width m, midpoint, power): stiff, see the module docstring.
SHEET_SOLIMP = (0.9999, 0.9999, 0.0001, 0.5, 2.0)

_RGBA = {"galvanized_steel": (0.72, 0.74, 0.76, 1), "stainless_steel": (0.82, 0.83, 0.85, 1),
         "aluminium": (0.88, 0.89, 0.9, 1), "copper": (0.80, 0.45, 0.25, 1)}


def polygon_inertia(poly: np.ndarray, thickness: float, density: float) -> tuple[float, np.ndarray, np.ndarray]:
    """Mass (kg), centroid (3,) and inertia tensor (3, 3) about the centroid of a prism.

    ``poly`` (n, 2) counter-clockwise, extruded ±t/2 about z = 0.  Green's theorem for the
    area moments; the thickness adds t²/12 per unit mass to I_xx and I_yy.
    """
    x, y = poly[:, 0], poly[:, 1]
    x1, y1 = np.roll(x, -1), np.roll(y, -1)
    cr = x * y1 - x1 * y
    a = cr.sum() / 2
    if a <= 0:
        raise SimulationError("panel polygon has no area or is clockwise")
    cx = ((x + x1) * cr).sum() / (6 * a)
    cy = ((y + y1) * cr).sum() / (6 * a)
    ixx_o = ((y * y + y * y1 + y1 * y1) * cr).sum() / 12  # ∫ y² dA about the origin
    iyy_o = ((x * x + x * x1 + x1 * x1) * cr).sum() / 12
    ixy_o = ((x * y1 + 2 * x * y + 2 * x1 * y1 + x1 * y) * cr).sum() / 24
    syy = ixx_o - a * cy * cy  # about the centroid
    sxx = iyy_o - a * cx * cx
    sxy = ixy_o - a * cx * cy
    m = density * a * thickness
    rho_t = density * thickness
    t2 = thickness * thickness / 12
    inertia = np.array([[rho_t * syy + m * t2, -rho_t * sxy, 0.0],
                        [-rho_t * sxy, rho_t * sxx + m * t2, 0.0],
                        [0.0, 0.0, rho_t * (sxx + syy)]])
    return float(m), np.array([cx, cy, 0.0]), inertia


@dataclass
class Face:
    """One rigid panel: its polygon (n, 2) in the piece frame and its place in the tree."""

    index: int
    polygon: np.ndarray
    parent: int | None = None
    fold: int | None = None  # index of the fold joining it to its parent


@dataclass(frozen=True)
class FoldHinge:
    """A fold as the sheet model needs it: line ((x0, y0), (x1, y1)) in the piece frame (m),
    ``direction`` 'valley' | 'mountain', and the hinge parameters."""

    line: tuple[tuple[float, float], tuple[float, float]]
    direction: str
    hinge: HingeParams


@dataclass
class PieceModel:
    """What :func:`piece_spec` built: body and joint names, per fold the hinge joint name
    and sign (+1 valley, −1 mountain relative to the joint axis), per face its body."""

    root_body: str
    free_joint: str
    face_bodies: list[str]
    fold_joints: list[str | None]
    fold_signs: list[float]
    faces: list[Face] = field(default_factory=list)
    mass: float = 0.0


_SPLIT_CACHE: dict = {}
#: Faces of a split smaller than this (m², 1 mm²) are dropped (:func:`_split_faces`).
_MIN_FACE_AREA = 1e-6


def split_faces(outline: np.ndarray, lines: list[tuple[tuple[float, float], tuple[float, float]]],
                piece: str = "?") -> list[np.ndarray]:
    """:func:`_split_faces`, remembered for the last few outlines (a piece's folds are pressed
    one after another on the same outline and lines: the split is the same each time)."""
    key = (np.asarray(outline, float).round(12).tobytes(),
           tuple((tuple(map(float, p0)), tuple(map(float, p1))) for p0, p1 in lines))
    faces = _SPLIT_CACHE.get(key)
    if faces is None:
        faces = _split_faces(outline, lines, piece)
        if len(_SPLIT_CACHE) >= 32:
            _SPLIT_CACHE.pop(next(iter(_SPLIT_CACHE)))
        _SPLIT_CACHE[key] = faces
    return [f.copy() for f in faces]


def _split_faces(outline: np.ndarray, lines: list[tuple[tuple[float, float], tuple[float, float]]],
                 piece: str = "?") -> list[np.ndarray]:
    """Split a piece outline (n, 2) by fold lines into face polygons (each (k, 2), ccw).

    Each fold segment is extended by 1 mm at both ends and clipped to the outline, so a
    line ending on (or within 1 mm of) the boundary or another fold line cuts cleanly; the
    faces are the polygons of boundary + segments (shapely ``polygonize``), which handles
    fans of fold lines meeting inside the piece.  A fold line outside the outline raises
    :class:`SimulationError` naming the piece and fold.
    """
    import shapely
    from shapely.geometry import LineString, Polygon
    from shapely.ops import polygonize, unary_union

    poly = Polygon(outline)
    if not poly.is_valid or poly.area <= 0:
        raise SimulationError(f"piece {piece}: outline is not a simple polygon with area")
    segs = []
    grown = poly.buffer(1e-7, join_style="mitre")
    for i, (p0, p1) in enumerate(lines):
        p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
        d = p1 - p0
        n = np.linalg.norm(d)
        if n < 1e-9:
            raise SimulationError(f"piece {piece}: fold {i} has zero length")
        d /= n
        seg = LineString([p0 - d * 0.001, p1 + d * 0.001])
        if not poly.buffer(1e-6).contains(LineString([p0, p1]).interpolate(0.5, normalized=True)):
            raise SimulationError(f"piece {piece}: fold {i} line {np.round(p0, 4).tolist()}-{np.round(p1, 4).tolist()} "
                                  "lies outside the outline")
        # snap onto the outline so that an end on the boundary nodes it (polygonize needs noded lines)
        # clipped to the outline grown by 0.1 µm: the segment then *crosses* the boundary, which
        # noding finds robustly (an end computed onto an edge can miss it by rounding, and a
        # line that stops short splits nothing); the dangling 0.1 µm ends are dropped
        segs.append(shapely.snap(seg.intersection(grown), poly.exterior, 1e-6))
    faces = []
    for pc in polygonize(unary_union([poly.exterior] + segs)):
        # slivers under _MIN_FACE_AREA are no panels: where fold lines meet at a relief notch
        # their 1 mm extensions can cut the notch's corner off (0.002-0.06 mm² on fab's plans),
        # and such a face, touching no fold line's middle, would break the tree of hinges
        if pc.area <= _MIN_FACE_AREA or not poly.buffer(1e-9).contains(pc.representative_point()):
            continue
        pc = pc.simplify(1e-9)
        ext = np.asarray(pc.exterior.coords)[:-1]
        if not pc.exterior.is_ccw:
            ext = ext[::-1]
        faces.append(ext)
    return faces


def _sheet_defaults(spec, material: Material):
    import mujoco

    sheet = spec.add_default("sheet", spec.default)
    sheet.geom.solref = list(SHEET_SOLREF)
    sheet.geom.solimp = list(SHEET_SOLIMP)
    sheet.geom.friction = [0.3, 0.005, 0.0001]  # dry steel/aluminium on tool steel, 0.2-0.4
    sheet.geom.rgba = list(_RGBA.get(material.name, (0.7, 0.7, 0.7, 1)))
    sheet.geom.group = 0  # panels collide and are what one sees: visible group
    sheet.geom.condim = 3
    sheet.geom.priority = 1  # the sheet's solref/solimp win in every contact it makes
    # panels of a sheet do not collide with each other (contype 2 & conaffinity 1 = 0) but with
    # everything else (default contype 1 & conaffinity 1): folds never close on themselves here,
    # and panels meeting at a vertex of a fan of folds would otherwise touch
    sheet.geom.contype = 2
    sheet.geom.conaffinity = 1
    return sheet, mujoco


def _add_prism(spec, body, name: str, poly_local: np.ndarray, thickness: float, cls, mujoco, collide: bool = True):
    """Convex prism mesh geom(s) of ``poly_local`` (n, 2) around z = 0 in ``body``."""
    from shapely.geometry import Polygon

    P = Polygon(poly_local).simplify(1e-6)  # repeated and collinear points out
    parts = [P] if abs(P.convex_hull.area - P.area) < 1e-9 * max(P.area, 1e-12) else _convex_parts(P)
    for k, part in enumerate(parts):
        ext = np.asarray(part.exterior.coords)[:-1]
        verts = np.vstack([np.c_[ext, np.full(len(ext), -thickness / 2)], np.c_[ext, np.full(len(ext), thickness / 2)]])
        mname = f"{name}_mesh{k}"
        spec.add_mesh(name=mname, uservert=verts.ravel().tolist())
        g = body.add_geom(default=cls, name=f"{name}_g{k}", type=mujoco.mjtGeom.mjGEOM_MESH, meshname=mname)
        g.mass = 0  # the body's inertia is given explicitly
        if not collide:
            g.contype = 0
            g.conaffinity = 0


#: Convex collision pieces smaller than this (m²) or thinner than _MIN_PART_WIDTH (m) are
#: dropped: a notch of a few tenths of a millimetre in an outline triangulates into slivers
#: MuJoCo cannot hull ("coplanar vertices", "mesh volume is too small").  Collision only;
#: the body's mass and inertia are the face's own.
_MIN_PART_AREA = 1e-7
_MIN_PART_WIDTH = 5e-5
#: Two convex pieces merge when their union's convex hull exceeds it by less than this mean
#: width (m) along the hull's perimeter (a vertex a tenth of a millimetre off a straight
#: edge, common in fab's flat patterns, would otherwise keep a sliver apart); the hull is
#: then the collision piece.
_HULL_TOL = 1e-4


def _fatness(P) -> float:
    """Smallest width / longest extent of a convex polygon, ~ 2·area / diameter² (0: a sliver)."""
    c = np.asarray(P.exterior.coords)[:-1]
    diam = max(np.linalg.norm(c[i] - c[j]) for i in range(len(c)) for j in range(i + 1, len(c)))
    return 2 * P.area / diam ** 2 if diam > 0 else 0.0


def _convex_parts(P):
    """Convex pieces covering the concave polygon ``P``: its constrained Delaunay triangles,
    merged greedily (thinnest first) while the union stays convex (Hertel–Mehlhorn style).

    The merging matters for contact, not only for speed: a concave face's triangulation has
    long slivers (6 × 218 mm on fab's canopy pieces), and MuJoCo's convex collision of the
    punch's capsule against such a 0.5 mm thin sliver prism returned a 6 mm deep contact with
    a sideways normal (377 N in one step): the piece was shoved 10 mm across the die and the
    fold pressed off its line (twin/sim/fold.py).  Merged pieces are as fat as the outline
    allows.
    """
    import shapely
    from shapely.geometry import Polygon

    parts = [Polygon(np.asarray(t.exterior.coords)) for t in shapely.constrained_delaunay_triangles(P).geoms
             if t.area > 0]

    def convex(U) -> bool:  # convex up to _HULL_TOL: the hull stands in for the union
        return U.geom_type == "Polygon" and U.convex_hull.area - U.area <= _HULL_TOL * U.convex_hull.length

    fat = [_fatness(q) for q in parts]
    merged = True
    while merged and len(parts) > 1:
        merged = False
        for i in sorted(range(len(parts)), key=lambda i: fat[i]):
            best, best_f = None, -1.0
            for j in range(len(parts)):
                if j == i or parts[i].intersection(parts[j]).length < 1e-9:
                    continue
                U = parts[i].union(parts[j]).simplify(1e-9)
                if convex(U):
                    fu = _fatness(U)
                    if fu > best_f:
                        best, best_f = j, fu
            if best is not None:
                U = parts[i].union(parts[best]).simplify(1e-9).convex_hull
                keep = [k for k in range(len(parts)) if k not in (i, best)]
                parts, fat = [parts[k] for k in keep] + [U], [fat[k] for k in keep] + [_fatness(U)]
                merged = True
                break
    out = []
    for part in parts:
        if part.area < _MIN_PART_AREA:
            continue
        c = np.asarray(part.exterior.coords)[:-1]
        diam = max(np.linalg.norm(c[i] - c[j]) for i in range(len(c)) for j in range(i + 1, len(c)))
        if 2 * part.area / diam < _MIN_PART_WIDTH:  # about the piece's smallest width
            continue
        out.append(part)
    return out


def strip_spec(material: Material, thickness: float, length: float, flange: float, hinge: HingeParams,
               name: str = "strip"):
    """A test-bend strip: two panels (``flange`` wide each, ``length`` along the fold, x)
    joined by the fold hinge ``<name>/fold`` at y = 0.  The root panel (y < 0) moves in the
    y-z plane (slides ``<name>/y``, ``<name>/z``, hinge ``<name>/rx``), like a strip held
    square by a press brake's back gauge.  Body frames on the fold line at the mid-plane.
    """
    spec = _new_spec(name)
    cls, mujoco = _sheet_defaults(spec, material)
    rho = material.density
    root = spec.worldbody.add_body(name=f"{name}/panel_0")
    root.add_joint(name=f"{name}/y", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 1, 0])
    root.add_joint(name=f"{name}/z", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, 0, 1])
    root.add_joint(name=f"{name}/rx", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[-1, 0, 0])
    child = root.add_body(name=f"{name}/panel_1")
    _hinge_joint(child, f"{name}/fold", [1, 0, 0], hinge, mujoco)
    for body, sgn in ((root, -1.0), (child, 1.0)):
        m = rho * length * flange * thickness
        body.explicitinertial = True
        body.mass = m
        body.ipos = [0, sgn * flange / 2, 0]
        body.inertia = [m * (flange ** 2 + thickness ** 2) / 12, m * (length ** 2 + thickness ** 2) / 12,
                        m * (length ** 2 + flange ** 2) / 12]
        body.add_geom(default=cls, name=f"{body.name}_g", type=mujoco.mjtGeom.mjGEOM_BOX,
                      pos=[0, sgn * flange / 2, 0], size=[length / 2, flange / 2, thickness / 2], mass=0)
    return spec


def _new_spec(name: str):
    import mujoco

    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    return spec


def _hinge_joint(body, name: str, axis, hinge: HingeParams, mujoco):
    j = body.add_joint(name=name, type=mujoco.mjtJoint.mjJNT_HINGE, axis=list(axis))
    j.stiffness = [hinge.stiffness, 0, 0] if _is_vec(j.stiffness) else hinge.stiffness
    j.springyield = hinge.springyield
    j.armature = hinge.armature
    j.damping = [hinge.damping, 0, 0] if _is_vec(j.damping) else hinge.damping
    j.springref = 0.0
    return j


def _is_vec(x) -> bool:
    return hasattr(x, "__len__")


def piece_spec(piece_id: str, outline, material: Material, thickness: float, folds: list[FoldHinge],
               root_point=None, name: str | None = None, contact_fold: int | None = None,
               contact_region=None, contact_overlap: float = 0.0) -> tuple[object, PieceModel]:
    """MJCF (as an ``MjSpec``) of a piece with fold hinges; returns ``(spec, PieceModel)``.

    ``outline`` (n, 2) m, piece frame, ccw; ``folds`` in any order (each must separate two
    faces; two collinear fold segments between the same two faces share one hinge);
    ``root_point`` (2,) selects the root face (default: the largest face).  The
    root body ``<name>/face_<i>`` carries a free joint ``<name>/free`` and its frame is
    the piece frame; child faces' frames sit on their fold line.

    ``contact_fold`` (a fold index): only the two faces at that fold get collision geoms,
    and only within ``contact_region`` ((m, 2) polygon, piece frame; default: the whole
    face) — the other faces are drawn but never collide (:mod:`twin.sim.fold` presses a
    fold on sectional tooling that only those two faces touch).  ``contact_overlap`` (m): the
    two faces' collision geometry reaches that far across the fold line (panels never collide
    with each other), so no face's end stands under the punch's line (:mod:`twin.sim.fold`).
    Masses and inertias are always those of the whole faces.
    """
    spec = _new_spec(name or piece_id)
    nm = name or piece_id
    cls, mujoco = _sheet_defaults(spec, material)
    outline = np.asarray(outline, float)
    faces_poly = split_faces(outline, [f.line for f in folds], piece_id)
    if len(faces_poly) < 2 and folds:
        raise SimulationError(f"piece {piece_id}: the fold lines do not split the outline")
    from shapely.geometry import LineString, Point, Polygon

    shp = [Polygon(p) for p in faces_poly]
    faces = [Face(i, p) for i, p in enumerate(faces_poly)]
    # adjacency: fold k touches the two faces whose boundary contains the line's midpoint
    adj: dict[int, list[tuple[int, int]]] = {i: [] for i in range(len(faces))}
    for k, f in enumerate(folds):
        mid = LineString(f.line).interpolate(0.5, normalized=True)
        touching = [i for i, s in enumerate(shp) if s.exterior.distance(mid) < 1e-6]
        if len(touching) != 2:
            raise SimulationError(f"piece {piece_id}: fold {k} does not separate exactly two faces "
                                  f"(it touches {len(touching)}); fold lines must not cross")
        a, b = touching
        adj[a].append((b, k))
        adj[b].append((a, k))
    if root_point is not None:
        rp = Point(root_point)
        root = min(range(len(shp)), key=lambda i: shp[i].distance(rp))
    else:
        root = max(range(len(shp)), key=lambda i: shp[i].area)
    order, seen = [root], {root}
    while len(order) < len(faces):  # breadth-first spanning tree
        grew = False
        for i in list(order):
            for j, k in adj[i]:
                if j not in seen:
                    faces[j].parent, faces[j].fold = i, k
                    seen.add(j)
                    order.append(j)
                    grew = True
        if not grew:
            raise SimulationError(f"piece {piece_id}: faces are not connected by the fold lines")
    contact_faces: set[int] = set()
    region = None
    if contact_fold is not None:
        contact_faces = {i for i, lst in adj.items() if any(kk == contact_fold for _, kk in lst)}
        if contact_region is not None:
            region = Polygon(np.asarray(contact_region, float))
    bodies: dict[int, object] = {}
    origins: dict[int, np.ndarray] = {}
    fold_joints: list[str | None] = [None] * len(folds)
    fold_signs = [1.0] * len(folds)
    total = 0.0
    for i in order:
        f = faces[i]
        if f.parent is None:
            body = spec.worldbody.add_body(name=f"{nm}/face_{i}")
            body.add_freejoint(name=f"{nm}/free")
            origin = np.zeros(2)
        else:
            fd = folds[f.fold]
            p0, p1 = np.asarray(fd.line[0], float), np.asarray(fd.line[1], float)
            origin = p0
            d = (p1 - p0) / np.linalg.norm(p1 - p0)
            pp = origins[f.parent]
            body = bodies[f.parent].add_body(name=f"{nm}/face_{i}", pos=[*(origin - pp), 0.0])
            # child on the left of d rises for +angle about d (valley); else use -d
            c = Polygon(f.polygon).representative_point()
            left = (d[0] * (c.y - p0[1]) - d[1] * (c.x - p0[0])) > 0
            axis = d if left else -d
            sign = 1.0 if fd.direction == "valley" else -1.0
            if fd.direction not in ("valley", "mountain"):
                raise SimulationError(f"piece {piece_id}: fold {f.fold} direction {fd.direction!r}; "
                                      "valid: valley, mountain")
            jn = f"{nm}/fold_{f.fold}"
            _hinge_joint(body, jn, [*(axis * sign), 0.0], fd.hinge, mujoco)
            fold_joints[f.fold] = jn
            fold_signs[f.fold] = 1.0
        bodies[i], origins[i] = body, origin
        local = f.polygon - origin
        m, com, inertia = polygon_inertia(local, thickness, material.density)
        total += m
        body.explicitinertial = True
        body.mass = m
        body.ipos = com.tolist()
        body.fullinertia = [inertia[0, 0], inertia[1, 1], inertia[2, 2], inertia[0, 1], 0.0, 0.0]
        if contact_fold is None:
            _add_prism(spec, body, f"{nm}/face_{i}", local, thickness, cls, mujoco)
        elif i in contact_faces:
            part = shp[i]
            if contact_overlap > 0:
                part = part.union(LineString(folds[contact_fold].line).buffer(contact_overlap, cap_style="flat"))
            part = part if region is None else part.intersection(region)
            for j, g in enumerate(getattr(part, "geoms", [part])):
                if g.geom_type == "Polygon" and g.area > 1e-8:
                    gp = g.simplify(1e-7)
                    ext = np.asarray(gp.exterior.coords)[:-1]
                    if not gp.exterior.is_ccw:
                        ext = ext[::-1]
                    _add_prism(spec, body, f"{nm}/face_{i}_c{j}", ext - origin, thickness, cls, mujoco)
        else:  # drawn, never colliding
            _add_prism(spec, body, f"{nm}/face_{i}", local, thickness, cls, mujoco, collide=False)
    for k in range(len(folds)):  # a fold whose faces the tree already joins by another fold line
        if fold_joints[k] is None:
            fa = [i for i, lst in adj.items() if any(kk == k for _, kk in lst)]
            for f2 in faces:
                if f2.fold is not None and {f2.index, f2.parent} == set(fa):
                    fold_joints[k] = fold_joints[f2.fold]
    pm = PieceModel(root_body=f"{nm}/face_{root}", free_joint=f"{nm}/free",
                    face_bodies=[f"{nm}/face_{i}" for i in range(len(faces))], fold_joints=fold_joints,
                    fold_signs=fold_signs, faces=faces, mass=total)
    return spec, pm
