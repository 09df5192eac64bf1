"""Non-structural evaluation criteria: material waste, fabrication complexity and time,
similarity to the target surface; and how corrugation depth and sheet stiffness run
with the distance from the support (:func:`support_trend`).

Units: m, m², s.  Inputs are records: the :class:`~twin.records.design.Layout` (which
pieces are used, and how), the stock pieces (their real outlines), the cut outlines that
form-finding produced (piece frame) and the relaxed 3D mesh.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Mapping, Sequence

import numpy as np

from twin.records import Piece
from twin.stock.geometry import polygon_area, vector_areas

__all__ = ["TimeModel", "waste", "cut_edges", "fabrication", "similarity", "support_trend"]


@dataclass(frozen=True)
class TimeModel:
    """Fabrication time model (s), per operation.  Values are workshop estimates for the
    cell the method describes (a KUKA KR 6 with one end effector; manual shear cutting
    and drilling), stated here so they can be changed and argued with:

    * ``locate``: put the piece on the tracking station and read its marker (manual
      handling, ~1 min per piece).
    * ``mark_point``: robot approach, centre-punch stroke and retract per marked point
      (~3 s at ≈0.5 m/s between nearby points).
    * ``fold``: robot grip, transfer to the die, fold stroke and release per fold
      (~40 s: two transfers of ~1.5 m at reduced speed with a sheet on the cup, one
      stroke at 10 mm/s).
    * ``manual_fold``: a fold beyond the robot's force done on a press brake (~90 s).
    * ``cut_setup`` + ``cut_per_m``: one straight shear cut (positioning ~30 s) plus
      ~20 s per metre of cut.
    * ``drill``: one bolt hole with a hand drill including positioning (~25 s).
    * ``bolt``: inserting and tightening one bolt in assembly (~40 s).
    """

    locate: float = 60.0
    mark_point: float = 3.0
    fold: float = 40.0
    manual_fold: float = 90.0
    cut_setup: float = 30.0
    cut_per_m: float = 20.0
    drill: float = 25.0
    bolt: float = 40.0


def waste(used: Mapping[str, Sequence[Sequence[Sequence[float]]]], stock: Mapping[str, Piece],
          unused: Sequence[str]) -> dict[str, float]:
    """Material waste.

    Args:
        used: stock piece id → the cut outlines taken from it (piece frame, m), one per
            placement (a partitioned piece has several).
        stock: the stock pieces by id (their real outlines).
        unused: ids of stock pieces not used at all.
    Returns:
        ``offcut_area`` (m², outline area of used pieces not in any cut outline),
        ``used_area`` (m², the cut outlines), ``unused_area`` (m², untouched stock),
        ``waste_ratio`` = offcut / outline area of the used pieces.
    """
    offcut = used_area = outline_area = 0.0
    for pid, cuts in used.items():
        a_out = _outline_area(stock[pid].outline)
        a_cut = sum(polygon_area(c) for c in cuts)
        outline_area += a_out
        used_area += a_cut
        offcut += max(a_out - a_cut, 0.0)
    unused_area = sum(_outline_area(stock[p].outline) for p in unused)
    return {
        "offcut_area": offcut,
        "used_area": used_area,
        "unused_area": unused_area,
        "waste_ratio": offcut / outline_area if outline_area > 0 else 0.0,
    }


#: id(outline tuple) → (the tuple, its area): a stock piece's area, once per process (the
#: loop rates hundreds of candidates on the same stock; tuples are immutable)
_AREAS: dict[int, tuple] = {}


def _outline_area(outline) -> float:
    """:func:`polygon_area` of a stock outline, remembered for immutable (tuple) outlines."""
    if type(outline) is not tuple:
        return polygon_area(outline)
    hit = _AREAS.get(id(outline))
    if hit is None or hit[0] is not outline:
        if len(_AREAS) > 65536:
            _AREAS.clear()
        hit = _AREAS[id(outline)] = (outline, polygon_area(outline))
    return hit[1]


def cut_edges(cut: np.ndarray, outline: np.ndarray, tol: float = 1e-3) -> list[tuple[np.ndarray, np.ndarray]]:
    """The edges of a cut outline that are not on the stock outline (the shear cuts).

    An edge counts as "on the outline" when both its ends and its mid-point lie within
    ``tol`` (m) of the outline's boundary.
    """
    from shapely.geometry import LinearRing

    return _cut_edges(np.asarray(cut, float), LinearRing(np.asarray(outline, float)), tol)


def _cut_edges(cut: np.ndarray, ring, tol: float) -> list[tuple[np.ndarray, np.ndarray]]:
    """:func:`cut_edges` on a prepared ``LinearRing``: all ends and mid-points in one
    vectorised distance call (the same GEOS distance as point by point)."""
    import shapely

    nxt = np.roll(cut, -1, axis=0)
    d = nxt - cut
    long_ = np.sqrt(d[:, 0] * d[:, 0] + d[:, 1] * d[:, 1]) >= tol  # (n,)
    dist = shapely.distance(ring, shapely.points(np.concatenate([cut, nxt, 0.5 * (cut + nxt)])))
    on = (dist <= tol).reshape(3, -1).all(axis=0)
    return [(cut[i], nxt[i]) for i in np.flatnonzero(long_ & ~on)]


def fabrication(cuts: Mapping[str, Sequence[np.ndarray]], stock: Mapping[str, Piece], n_folds: int,
                n_manual_folds: int, n_holes: int, n_bolts: int, n_marks: int | None = None,
                model: TimeModel = TimeModel()) -> dict[str, float]:
    """Fabrication complexity and estimated time.

    Args:
        cuts: stock piece id → cut outlines (piece frame, m) taken from it.
        stock: stock pieces by id.
        n_folds: robot folds; ``n_manual_folds``: folds beyond the robot (press brake).
        n_holes: bolt holes (each drilled once per sheet); ``n_bolts``: bolts in assembly.
        n_marks: centre-punch marks (default: two per cut edge + one per hole).
        model: the time model.
    Returns:
        counts (``pieces``, ``cuts``, ``cut_length_m``, ``folds``, ``manual_folds``,
        ``holes``, ``bolts``, ``marks``) and times (``time_robot_s``, ``time_manual_s``,
        ``time_total_s``) with the time model used.
    """
    from shapely.geometry import LinearRing

    n_cuts, cut_len = 0, 0.0
    for pid, outlines in cuts.items():
        ring = LinearRing(np.asarray(stock[pid].outline, float))
        for c in outlines:
            edges = _cut_edges(np.asarray(c, float), ring, 1e-3)
            n_cuts += len(edges)
            cut_len += sum(float(np.linalg.norm(b - a)) for a, b in edges)
    n_pieces = sum(len(v) for v in cuts.values())
    marks = 2 * n_cuts + n_holes if n_marks is None else n_marks
    robot = marks * model.mark_point + n_folds * model.fold
    manual = (
        n_pieces * model.locate
        + n_cuts * model.cut_setup
        + cut_len * model.cut_per_m
        + n_holes * model.drill
        + n_bolts * model.bolt
        + n_manual_folds * model.manual_fold
    )
    return {
        "pieces": n_pieces,
        "cuts": n_cuts,
        "cut_length_m": cut_len,
        "folds": n_folds,
        "manual_folds": n_manual_folds,
        "holes": n_holes,
        "bolts": n_bolts,
        "marks": marks,
        "time_robot_s": robot,
        "time_manual_s": manual,
        "time_total_s": robot + manual,
        "time_model": asdict(model),
    }


def similarity(points: np.ndarray, closest_point, target_samples: np.ndarray | None = None) -> dict[str, float]:
    """Deviation of a relaxed mesh from the target surface.

    Args:
        points: (n, 3) points of the relaxed mesh (m) — vertices, or denser samples.
        closest_point: callable ``(n, 3) → (n, 3)`` closest points on the target surface.
        target_samples: (k, 3) points sampled on the target (m); when given, the
            symmetric Hausdorff distance is computed (mesh → surface and surface → mesh).
    Returns:
        ``mean_m``, ``max_m`` (one-sided, mesh → surface) and ``hausdorff_m``.
    """
    points = np.asarray(points, float)
    d = np.linalg.norm(points - closest_point(points), axis=1)
    out = {"mean_m": float(d.mean()), "max_m": float(d.max()), "hausdorff_m": float(d.max())}
    if target_samples is not None and len(target_samples):
        from scipy.spatial import cKDTree

        back, _ = cKDTree(points).query(np.asarray(target_samples, float))
        out["hausdorff_m"] = float(max(d.max(), back.max()))
    return out


def _distance_to_polyline(P: np.ndarray, line: np.ndarray) -> np.ndarray:
    """Distance (n,) of points P (n, 3) to the polyline ``line`` (k, 3) (one point: to it)."""
    if len(line) == 1:
        return np.linalg.norm(P - line[0], axis=1)
    best = np.full(len(P), np.inf)
    for a, b in zip(line[:-1], line[1:]):
        d = b - a
        s = np.clip((P - a) @ d / max(float(d @ d), 1e-300), 0.0, 1.0)
        best = np.minimum(best, np.linalg.norm(P - (a + s[:, None] * d), axis=1))
    return best


def _order_support(S: np.ndarray) -> np.ndarray:
    """Support points (k, 3) in order along the support line (its principal direction)."""
    if len(S) < 3:
        return S
    c = S - S.mean(axis=0)
    axis = np.linalg.svd(c, full_matrices=False)[2][0]
    return S[np.argsort(c @ axis)]


def support_trend(vertices: np.ndarray, faces: Sequence[Sequence[int]], face_piece: Sequence[int],
                  piece_metal: Sequence[str], piece_thickness: Sequence[float], supports: Sequence[int],
                  bins: int = 8) -> dict:
    """Built corrugation depth and sheet stiffness against the distance from the support.

    The issue's design intent for a cantilever — the corrugation deepens toward the
    support and the heavier/stiffer sheets sit near it — made measurable.

    * distance: of each mesh vertex / face centroid to the support line (the polyline
      through the support vertices, in their order along the line), m;
    * depth of a distance band (``bins`` equal bands from 0 to the largest distance): the
      heights of the band's vertices (ridges, valleys, seams) along the band's mean face
      normal, less their least-squares plane in the two in-plane coordinates; depth =
      max − min (peak to peak, m).  Curvature of the surface across the band counts as
      depth too (it adds to the section's lever arm as the corrugation does);
    * per face: membrane stiffness E·t (N/m), mass per area ρ·t (kg/m²) and the beam
      measure E·t·h² (N·m, h the depth of the face's band);
    * trend statistic: Spearman's rank correlation ρ with the distance (scipy) — over the
      bands for the depth, over the faces (each counted once) for the others.  ρ = −1: falls
      monotonically away from the support (the intent); +1: rises; near 0: no trend.

    Args:
        vertices (n, 3) m, faces, face_piece (F,): the form-found mesh; piece_metal,
            piece_thickness (P,) (m): per piece; supports: vertex indices on the support.
    Returns:
        dict: ``distance_m``, ``depth_m``, ``Et_N_per_m``, ``mass_kg_per_m2``, ``Eth2_Nm``
        (per band: band centre, depth, area-weighted means of the faces whose centroid is
        in the band; NaN for an empty band) and ``spearman`` {``depth``, ``Et``, ``mass``,
        ``Eth2``} (NaN where a quantity is constant), ``bins``.
    """
    from scipy.stats import spearmanr

    from twin.errors import EvaluationError
    from twin.stock.materials import get_material

    V = np.asarray(vertices, float)
    if len(supports) == 0:
        raise EvaluationError("support_trend: no support vertices given")
    if bins < 2:
        raise EvaluationError(f"support_trend: bins must be >= 2, got {bins}")
    line = _order_support(V[list(supports)])
    dv = _distance_to_polyline(V, line)
    edges = np.linspace(0.0, float(dv.max()) * (1 + 1e-9), bins + 1)
    centre = 0.5 * (edges[:-1] + edges[1:])
    face_piece = np.asarray(face_piece, int)
    cen = np.array([V[list(f)].mean(axis=0) for f in faces])
    vec_area = np.array([vector_areas(V[list(f)]) for f in faces])  # (F, 3), |.| = area
    area = np.linalg.norm(vec_area, axis=1)
    df = _distance_to_polyline(cen, line)
    band_f = np.clip(np.searchsorted(edges, df, side="right") - 1, 0, bins - 1)
    depth = np.full(bins, np.nan)
    band_v = np.clip(np.searchsorted(edges, dv, side="right") - 1, 0, bins - 1)
    for k in range(bins):
        P = V[band_v == k]
        nv = vec_area[band_f == k]
        if len(P) < 4 or len(nv) == 0:
            continue
        # the band's mean surface: normal = mean face normal (the faces are wound alike),
        # then the heights along it less their least-squares plane in the in-plane coordinates
        n = nv.sum(axis=0)
        n /= max(np.linalg.norm(n), 1e-300)
        a = np.cross(n, [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0])
        a /= np.linalg.norm(a)
        b = np.cross(n, a)
        c = P - P.mean(axis=0)
        A = np.column_stack([np.ones(len(P)), c @ a, c @ b])
        hgt = c @ n
        res = hgt - A @ np.linalg.lstsq(A, hgt, rcond=None)[0]
        depth[k] = float(res.max() - res.min())
    mats = {m: get_material(m) for m in set(piece_metal)}
    E = np.array([mats[piece_metal[p]].youngs_modulus for p in face_piece])
    rho = np.array([mats[piece_metal[p]].density for p in face_piece])
    t = np.asarray(piece_thickness, float)[face_piece]
    h_f = np.nan_to_num(depth, nan=0.0)[band_f]
    per_face = {"Et": E * t, "mass": rho * t, "Eth2": E * t * h_f**2}
    out = {"bins": bins, "distance_m": centre.tolist(), "depth_m": depth.tolist()}
    names = {"Et": "Et_N_per_m", "mass": "mass_kg_per_m2", "Eth2": "Eth2_Nm"}
    for key, vals in per_face.items():
        band = np.full(bins, np.nan)
        for k in range(bins):
            s = band_f == k
            if s.any():
                band[k] = float(np.sum(vals[s] * area[s]) / np.sum(area[s]))
        out[names[key]] = band.tolist()

    def rho_of(x, y):
        ok = np.isfinite(x) & np.isfinite(y)
        if ok.sum() < 3 or np.ptp(y[ok]) == 0 or np.ptp(x[ok]) == 0:
            return float("nan")
        return float(spearmanr(x[ok], y[ok])[0])

    out["spearman"] = {"depth": rho_of(centre, depth), **{k: rho_of(df, v) for k, v in per_face.items()}}
    return out


