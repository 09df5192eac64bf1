"""Surface analysis: span direction, guide curves, strips, and the ideal corrugation depth.

**Ideal corrugation depth (the rule and its source).**  For folded plate structures the
depth should be about 0.10 times the span (M. Ketchum, *Shell Types and Forms*, "Folded
plates": "the depth of the shell should be about 0.10 times the span and the maximum slope
of a plate should not be greater than 40 degrees").  Here:

* effective span ``L_eff``: the mean span-wise guide-curve length ``L`` between two supports;
  for a cantilever (one span-end support) ``L_eff = 2 L``, since the root moment of a
  cantilever, ``q L^2 / 2``, equals the mid-span moment of a simple span ``2 L`` long
  (``q (2L)^2 / 8``);
* ``h_max = 0.10 L_eff * f_q`` with a load factor ``f_q = sqrt(q / 1 kPa)`` clipped to
  [0.75, 1.25]: bending stiffness of a corrugation grows as ``h^2`` (../shared/DESIGN.md), so
  equal deflection under a load ``q`` needs ``h ∝ sqrt(q)``; ``q`` = self-weight of the
  reference sheet + snow + |wind| (this factor is twin's extension of the rule of thumb);
* along the span the depth follows the bending moment, ``h(a) = h_max sqrt(m(a) / m_max)``
  (stiffness ∝ h^2 ∝ m): a cantilever tapers linearly from the support, ``h = h_max (1 - a)``;
  a span between two supports has ``h = 2 h_max sqrt(a (1 - a))``, but never below
  ``f h_max``, ``f`` = the scene's ``[corrugation] depth_floor`` (0 < f <= 1; omitted: no
  floor): ``h = h_max max(2 sqrt(a (1 - a)), f)``; never below ``min_depth``.

**Why a floor at both ends, and f = 0.72 for the doubly curved spans.**  The moment taper is
twin's extension of Ketchum's rule, whose depth is constant along the span (f = 1).  It sees
bending only; toward the supports of a two-support span the shear is largest and the reaction
must be carried into the folds, where shallow flanks cripple and shear-buckle, so folded-plate
practice keeps the depth up toward the supports instead of letting it fall to nothing there.
On a doubly curved span the taper is also not buildable: where the depth changes along the
span a flank's rise changes, so the flank twists, and fold lines across a flank cannot take
that twist.  The square-root taper is steepest at the supports (``dh/da -> inf``); a floor
cuts that part off: at f = 0.72 the depth is constant over the outer 15 % of the span at
each end.  Measured (form-finding fast and settled, grouping seed 0, five random-600 stocks;
vault3 synclastic, saddle anticlastic): with the plain taper the worst fold ends 28-168 deg
off its target, the mean distance to the target is 12-36 mm and 9-22 % of the folds bend
the wrong way; with f = 0.72: vault3 7-19 deg, 7-14 mm, 1-14 %; saddle 4-11 deg, 7-14 mm,
2-11 % (and 31-264 iterations instead of 370-867).  Of the floors tried (0.6-1.0) 0.72 is
the one whose 20 solves all converged (0.7: 19, 0.75: 18, 0.78: 14 of 20; 0.8: 10 of 12;
0.9 and 1.0: 0 of 4 on the bundled stock; each failure is one piece's cut outside its stock
outline, those looked at across a notch of a concave outline: deeper flanks near the
supports are wider and need bigger pieces).  The arch (single-curved: its flanks need no
twist) and the cantilever canopy keep the plain taper (no ``depth_floor`` in their scenes).

The canopy scene (a 1.75–2.25 m cantilever) comes out at about 0.4 m at its support, tapering
outwards.  The reference sheet is 1 mm galvanised steel; :func:`piece_depth_factor` scales
the depth per piece so that E·t·h² stays the same (material-aware folding).

**Strips.**  ``N`` corrugations across the span (the scene's count, or the cross width over
the ideal pitch ``2 h_max / tan(flank angle)``), each split into ``branch`` sub-corrugations
of the same total width when the grouping search branches it, each of those into two
strips (flanks): valley → ridge and ridge → valley.  A strip's required width at a station is
its flank length ``sqrt(w_half_pitch^2 + h^2)``.  Where the stock is too narrow for a deep
flank, the flank is built from ``lanes`` strips side by side (a strip split lengthwise,
``"flat"`` seams between the lanes, lapped and bolted): each lane is ``1/lanes`` of the flank's
width and rise, and the corrugation keeps its full depth — unlike branching, which divides
it.  A corrugation split at a station (:func:`strips_for`'s ``splits``) is built one way up
to the station and another from there on; where the branch count changes there (a branch
transition), the wider part's strips carry a ``transition_length`` (:func:`transition_length`):
the piece meeting the transition keeps that long a face free of fold lines, which the mesh
graph folds into a fan down to the narrower part's cross-section; the narrower part's
strips before the station carry it too, so that their last pieces are no short leftovers.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from twin.constants import GRAVITY
from twin.records.design import DesignScene, GroupingParams, StripSpec

__all__ = ["SurfaceAnalysis", "analyse", "strips_for", "neighbours", "transitions", "split_part", "branch_changes",
           "transition_length", "TRANSITION_RAMP_DEG",
           "seam_offset", "piece_depth_factor", "REFERENCE_SHEET",
           "DEPTH_RULE_SOURCE"]

#: The sheet the strip widths are computed for: (E Pa, t m, density kg/m^3) — 1 mm galvanised steel.
REFERENCE_SHEET = (200e9, 0.001, 7850.0)
DEPTH_RULE_SOURCE = ("Ketchum, Shell Types and Forms, 'Folded plates': depth ≈ 0.10 x span, "
                     "plate slope <= 40 deg; cantilever as a 2L span; h ∝ sqrt(moment) along the span, "
                     "kept >= depth_floor x max between two supports")
_NA, _NB = 41, 81


@dataclass
class SurfaceAnalysis:
    """What the analysis found (arrays over ``a`` stations of the span).

    Attributes:
        a: span parameters sampled, shape (na,).
        span_length: mean guide-curve length along the span (m).
        effective_span: ``L_eff`` of the depth rule (m).
        cantilever: only one span end is supported.
        load: the load ``q`` of the rule (Pa).
        depth: ideal corrugation depth of the reference sheet at ``a`` (m), (na,).
        cross_width: surface width across the span at ``a`` (m), (na,).
        corrugations: the number ``N`` of corrugations.
        b_of_s: cross parameter per fraction of the cross width, (nb,), for seams.
    """

    a: np.ndarray
    span_length: float
    effective_span: float
    cantilever: bool
    load: float
    depth: np.ndarray
    cross_width: np.ndarray
    corrugations: int
    b_of_s: np.ndarray
    notes: dict = field(default_factory=dict)
    b: np.ndarray | None = None
    grid: np.ndarray | None = None  # surface points (na, nb, 3)
    ka: np.ndarray | None = None  # normal curvature along the span (na, nb), 1/m
    along: np.ndarray | None = None  # cumulative arc length along the span (na, nb), m
    across: np.ndarray | None = None  # cumulative arc length across it (na, nb), m
    _strips: dict = field(default_factory=dict, repr=False, compare=False)  # strips_for's memo

    @property
    def support_depth(self) -> float:
        return float(self.depth[0])


def _arc(p: np.ndarray, axis: int) -> np.ndarray:
    """Cumulative arc length along ``axis`` of a point grid (..., 3) -> same shape minus 3."""
    d = np.linalg.norm(np.diff(p, axis=axis), axis=-1)
    c = np.cumsum(d, axis=axis)
    pad = [(0, 0)] * c.ndim
    pad[axis] = (1, 0)
    return np.pad(c, pad)


_GEOMETRY: dict = {}
_ANALYSES: dict = {}
_MEMO_MAX = 8


def _put(memo: dict, key, val):
    if len(memo) >= _MEMO_MAX:
        memo.pop(next(iter(memo)))
    memo[key] = val
    return val


def _frozen(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    for x in arrays:
        x.setflags(write=False)
    return arrays


def _geometry(scene: DesignScene) -> tuple[np.ndarray, ...]:
    """``(a, b, P, along, across, ka)`` of the scene's span surface on the analysis grid
    (read-only arrays, memoised per scene: the generative loop analyses one scene with
    thousands of parameter sets, and the surface evaluation is most of :func:`analyse`)."""
    try:
        return _GEOMETRY[scene]
    except KeyError:
        pass
    except TypeError:  # an unhashable scene: no memo
        return _geometry_of(scene)
    return _put(_GEOMETRY, scene, _geometry_of(scene))


def _geometry_of(scene: DesignScene) -> tuple[np.ndarray, ...]:
    from twin.design.scene import span_surface

    ss = span_surface(scene)
    a = np.linspace(0.0, 1.0, _NA)
    b = np.linspace(0.0, 1.0, _NB)
    A, B = np.meshgrid(a, b, indexing="ij")
    P = ss.points(A, B)  # (na, nb, 3)
    return _frozen(a, b, P, _arc(P, 0), _arc(P, 1), ss.curvatures(A, B)["ka"])


def analyse(scene: DesignScene, params: GroupingParams | None = None) -> SurfaceAnalysis:
    """Span, widths and the ideal depth of ``scene``'s surface (see the module docstring).

    Memoised on the scene and the parameters it reads (``flank_angle``, ``depth_scale``,
    ``corrugations``); the result's arrays are read-only and shared between callers.
    """
    params = params or GroupingParams()
    key = (scene, params.flank_angle, params.depth_scale, params.corrugations)
    try:
        return _ANALYSES[key]
    except KeyError:
        pass
    except TypeError:
        return _analyse(scene, params)
    return _put(_ANALYSES, key, _analyse(scene, params))


def _analyse(scene: DesignScene, params: GroupingParams) -> SurfaceAnalysis:
    a, b, P, along, across, ka = _geometry(scene)
    span_length = float(np.mean(along[-1]))
    ends = ("u0", "u1") if scene.span == "u" else ("v0", "v1")
    n_end = sum(1 for s in {sp.edge for sp in scene.supports} if s in ends)
    cantilever = n_end == 1
    l_eff = 2.0 * span_length if cantilever else span_length
    angle = params.flank_angle if params.flank_angle > 0 else scene.flank_angle
    E, t, rho = REFERENCE_SHEET
    q = (rho * GRAVITY * t / np.cos(angle) if scene.loads.self_weight else 0.0) + scene.loads.snow + abs(scene.loads.wind)
    f_q = float(np.clip(np.sqrt(max(q, 1e-9) / 1000.0), 0.75, 1.25))
    h_max = 0.10 * l_eff * f_q * params.depth_scale
    if cantilever:
        shape = 1.0 - a
    else:
        shape = 2.0 * np.sqrt(np.clip(a * (1.0 - a), 0.0, None))
        if scene.depth_floor > 0.0:
            shape = np.maximum(shape, scene.depth_floor)
    depth = np.maximum(h_max * shape, scene.min_depth)
    cross = across[:, -1]
    if params.corrugations > 0:
        n = params.corrugations
    elif scene.corrugations > 0:
        n = scene.corrugations
    else:
        k = int(np.argmax(depth))
        pitch = 2.0 * depth[k] / np.tan(angle)
        n = max(1, int(round(cross[k] / pitch)))
    mid = across[_NA // 2]
    b_of_s = np.interp(np.linspace(0, 1, _NB), mid / mid[-1], b)
    depth, b_of_s = _frozen(depth, b_of_s)
    return SurfaceAnalysis(a=a, span_length=span_length, effective_span=l_eff, cantilever=cantilever,
                           load=float(q), depth=depth, cross_width=cross, corrugations=n, b_of_s=b_of_s,
                           notes={"h_max": h_max, "load_factor": f_q, "rule": DEPTH_RULE_SOURCE,
                                  "depth_floor": 0.0 if cantilever else scene.depth_floor},
                           b=b, grid=P, ka=ka, along=along, across=across)


def strips_for(scene: DesignScene, an: SurfaceAnalysis, branching: list[int] | tuple[int, ...] | None = None,
               length_tol: float = 0.06, lanes: list[int] | tuple[int, ...] | None = None,
               splits: list | tuple | None = None) -> list[StripSpec]:
    """The strips of the virtual grid for corrugation branch counts ``branching`` (default all 1)
    and lane counts ``lanes`` (default all 1): each flank of corrugation ``c`` is built from
    ``lanes[c]`` strips side by side, ``"flat"`` seams between them, each a ``1/lanes`` share
    of the flank's width and of its rise (the corrugation keeps its full depth).

    ``splits[c]`` (default None each) = ``(a_s, k2, m2)`` splits corrugation ``c`` at span
    parameter ``a_s`` in (0, 1): from there onward it is built as ``k2`` branches of ``m2``
    lanes (before it as ``branching[c]`` x ``lanes[c]``).  Its strips before the split come
    first (``length`` = the split's station on each, ``joined[1]``), then those after it
    (``start`` = that station, ``joined[0]``); strips stay in order of their left seam
    within each part, so a strip's left neighbours are the earlier strips whose right seam
    is its left seam (:func:`neighbours`)."""
    n = an.corrugations
    branching = list(branching or [1] * n)
    lanes = list(lanes or [1] * n)
    splits = list(splits or [None] * n)
    fr = np.linspace(0.0, 1.0, len(an.b_of_s))
    E, t, _ = REFERENCE_SHEET
    specs: list[StripSpec] = []
    # strip boundaries as fractions of the cross width
    bounds: list[tuple] = []  # (s0, s1, parent, sub, side, lane, lanes, branches, part)
    sub = -1
    for c in range(n):
        if splits[c] is None:
            parts = [(branching[c], lanes[c], 0)]
        else:  # -1: before the split station, +1: from it onward
            parts = [(branching[c], lanes[c], -1), (int(splits[c][1]), int(splits[c][2]), 1)]
        base = sub
        for k, m, part in parts:
            for j in range(k):
                for side in (0, 1):
                    for ln in range(m):
                        s0 = (c + (j + (side + ln / m) / 2) / k) / n
                        s1 = (c + (j + (side + (ln + 1) / m) / 2) / k) / n
                        bounds.append((s0, s1, c, base + 1 + j, side, ln, m, k, part))
            sub = max(sub, base + k)
    for idx, (s0, s1, parent, sub_index, side, ln, m, kb, part) in enumerate(bounds):
        geo = an._strips.get((s0, s1, kb, m, side, length_tol))
        if geo is None:
            geo = an._strips[(s0, s1, kb, m, side, length_tol)] = _strip_geometry(an, s0, s1, kb, m, side, length_tol, fr)
        stations, widths, h, b0, b1, long_side = geo
        if s0 <= 1e-12:
            left = "edge"
        elif ln > 0:
            left = "flat"
        else:
            left = "valley" if side == 0 else "ridge"
        if s1 >= 1.0 - 1e-12:
            right = "edge"
        elif ln < m - 1:
            right = "flat"
        else:
            right = "ridge" if side == 0 else "valley"
        start, end, joined, ramp = 0.0, stations[-1], (False, False), 0.0
        if part:
            a_s = splits[parent][0]
            ts = float(np.interp(a_s, an.a, stations))
            if part < 0:
                end, joined = ts, (False, True)
            else:
                start, joined = ts, (True, False)
            k_other = int(splits[parent][1]) if part < 0 else branching[parent]
            if kb != k_other and (kb < k_other or part < 0):
                # a branch split: the wider part's fan face, and any strip's last piece before
                # the station (else the leftover a strip's last slot takes, as short as
                # min_length, carries the transition's distortion: on the canopy its faces
                # turned over), are kept long and free of staggering folds
                h_s = float(np.interp(a_s, an.a, an.depth))
                ramp = transition_length(h_s, min(kb, k_other), max(kb, k_other))
        specs.append(StripSpec(
            index=idx, corrugation=sub_index, side=side, parent=parent, length=end,
            stations=stations, widths=widths, depths=h, seam_b=(b0, b1), seam_kinds=(left, right),
            long_side=long_side, reference_stiffness=E * t, lane=ln, lanes=m, start=start, joined=joined,
            transition_length=ramp,
        ))
    return specs


#: The steepest ramp of a branch transition's fan (deg): the wider part's end face takes a
#: seam from its own ridge height down to the narrower part's valley (or the reverse) over
#: :func:`transition_length`.  Measured with ``max_lanes=1`` (canopy at 6, 8 and 10
#: corrugations, saddle, vault3; fast and settled form-finding; the wide part's rule only):
#: at 45 deg the canopy's fan folds came out bent the other way (fold errors 230-285 deg at
#: 8 and 10 corrugations); at 30 deg all converge and the worst fold error at 10
#: corrugations is 28 deg; at 20 deg the canopy at 10 corrugations has no layout (the
#: pieces meeting a transition must be longer).  ``benchmarks/bench_branching.py`` sweeps it.
TRANSITION_RAMP_DEG = 30.0


def transition_length(depth: float, k_wide: int, k_narrow: int, ramp_deg: float = TRANSITION_RAMP_DEG) -> float:
    """How long (m) the wider part's end face must be at a branch transition of a corrugation
    ``depth`` deep (unbranched, m) from ``k_wide`` to ``k_narrow`` branches: a seam moves
    across the face by at most half of both parts' depths (a ridge of the wide part, ``+h_w /
    2``, that is a valley of the narrow one, ``-h_n / 2``), and no steeper than ``ramp_deg``."""
    dz = 0.5 * (depth / k_wide + depth / k_narrow)
    return float(dz / np.tan(np.radians(ramp_deg)))


def neighbours(specs: list[StripSpec] | tuple[StripSpec, ...]) -> tuple[list[list[int]], list[list[int]]]:
    """``(left, right)``: per strip, the strips across its left (right) seam whose station
    ranges overlap its own, in order of their start — ``[s - 1]`` and ``[s + 1]`` unless a
    corrugation is split at a station."""
    S = len(specs)
    left: list[list[int]] = [[] for _ in range(S)]
    right: list[list[int]] = [[] for _ in range(S)]
    for s in range(S):
        a = specs[s]
        for j in range(S):
            b = specs[j]
            if j != s and abs(b.seam_b[1] - a.seam_b[0]) < 1e-9 and b.start < a.length - 1e-9 and a.start < b.length - 1e-9:
                left[s].append(j)
                right[j].append(s)
    key = lambda j: specs[j].start  # noqa: E731
    return [sorted(x, key=key) for x in left], [sorted(x, key=key) for x in right]


def _strip_geometry(an: SurfaceAnalysis, s0: float, s1: float, kb: int, m: int, side: int, length_tol: float,
                    fr: np.ndarray) -> tuple:
    """``(stations, widths, depths, b0, b1, long_side)`` of the strip between cross-width
    fractions ``s0, s1`` of a corrugation branched ``kb`` times with ``m`` lanes per flank
    (tuples of floats, as :class:`StripSpec` holds them; memoised on ``an`` by the caller)."""
    b0 = float(np.interp(s0, fr, an.b_of_s))
    b1 = float(np.interp(s1, fr, an.b_of_s))
    bm = 0.5 * (b0 + b1)
    stations = _column(an, bm, an.along)
    # half pitch (or its lane share) across the strip: along-surface distance between its seams
    half = _column(an, b1, an.across) - _column(an, b0, an.across)
    h = an.depth / kb
    widths = np.sqrt(half ** 2 + (h / m) ** 2)
    # long side: the ridge edge is offset by +h/2 along the normal, the valley by -h/2
    # (a lane's seams by its share h/m of that); a seam offset d along the normal changes
    # length by -k_a * d per metre.
    ka = _column(an, bm, an.ka)
    ds = np.diff(stations)
    hl = h / m
    dl = float(np.sum(0.5 * (-(ka[1:] * hl[1:]) - (ka[:-1] * hl[:-1])) * ds))  # L_up - L_down
    right_is_up = side == 0  # side 0 rises valley -> ridge left to right
    if abs(dl) <= length_tol / 2:
        long_side = 0
    else:
        up_longer = dl > 0
        long_side = 1 if right_is_up == up_longer else -1
    return (tuple(float(x) for x in stations), tuple(float(x) for x in widths), tuple(float(x) for x in h),
            b0, b1, long_side)


def transitions(specs: list[StripSpec] | tuple[StripSpec, ...]) -> list[tuple[int, int, float, float]]:
    """The transition joints of corrugations split at a station: ``(before, after, b0, b1)``
    per pair of a strip ending at the split (``joined[1]``) and one of the same corrugation
    beginning there (``joined[0]``) whose seams overlap across ``[b0, b1]`` (cross
    parameters); the joint lies at the split station (``specs[before].length`` on the
    before strip's guide curve, ``specs[after].start`` on the after strip's)."""
    out = []
    for i, a in enumerate(specs):
        if not a.joined[1]:
            continue
        for j, b in enumerate(specs):
            if b.joined[0] and b.parent == a.parent:
                lo, hi = max(a.seam_b[0], b.seam_b[0]), min(a.seam_b[1], b.seam_b[1])
                if hi > lo + 1e-12:
                    out.append((i, j, lo, hi))
    return out


def split_part(spec: StripSpec) -> int:
    """Which part of a split corrugation ``spec`` is in: -1 before the split station, +1
    from it onward, 0 not split."""
    return -1 if spec.joined[1] else (1 if spec.joined[0] else 0)


def branch_changes(specs: list[StripSpec] | tuple[StripSpec, ...]) -> dict[int, int]:
    """The corrugations split at a station whose branch count changes there (a depth jump:
    one corrugation into several of the same total width, or the reverse): ``{parent:
    wide part}``, the part (-1 before the split, +1 after it) built from fewer branches,
    whose end faces at the transition take the narrower part's cross-section.  A split that
    changes only the lane count keeps its cross-section and is not in it."""
    count: dict[tuple[int, int], set[int]] = {}
    for sp in specs:
        if split_part(sp):
            count.setdefault((sp.parent, split_part(sp)), set()).add(sp.corrugation)
    out = {}
    for (c, part), subs in count.items():
        other = count.get((c, -part), set())
        if part < 0 and other and len(subs) != len(other):
            out[c] = -1 if len(subs) < len(other) else 1
    return out


def seam_offset(spec: StripSpec, right: bool) -> float:
    """Normal offset of one of ``spec``'s seams as a fraction of the corrugation depth:
    -1/2 at a valley (and at the surface's side edges), +1/2 at a ridge, in between at a
    lane's flat seams (side 0 rises left to right, side 1 falls)."""
    f = (spec.lane + (1 if right else 0)) / max(spec.lanes, 1)
    return -0.5 + f if spec.side == 0 else 0.5 - f


def _column(an: SurfaceAnalysis, b: float, values: np.ndarray | None = None) -> np.ndarray:
    """Linear interpolation of the sampled grid (or ``values``) at cross parameter ``b``."""
    v = an.grid if values is None else values
    j = int(np.clip(np.searchsorted(an.b, b) - 1, 0, len(an.b) - 2))
    w = (b - an.b[j]) / (an.b[j + 1] - an.b[j])
    return (1 - w) * v[:, j] + w * v[:, j + 1]


def piece_depth_factor(E: float, t: float, params_min: float = 0.6, params_max: float = 1.8) -> float:
    """Depth multiplier for a sheet of modulus ``E`` (Pa) and thickness ``t`` (m).

    Bending stiffness of a corrugation per unit width ∝ E·t·h² (../shared/DESIGN.md: a fold
    of depth h multiplies a flat sheet's stiffness by about (h/t)^2), so equal stiffness needs
    ``h / h_ref = sqrt(E_ref t_ref / (E t))``; clipped to ``[params_min, params_max]``.
    """
    E0, t0, _ = REFERENCE_SHEET
    return float(np.clip(np.sqrt(E0 * t0 / (E * t)), params_min, params_max))
