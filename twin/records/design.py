"""Design records: the scene, the grouping layout (strips of placed pieces) and the mesh graph.

Coordinates and units (SI: m, rad, Pa):

* **Surface parameters** ``(a, b)`` in ``[0, 1]^2``: ``a`` runs along the *span* (from the
  first support, ``a = 0``), ``b`` across it.  :mod:`twin.design.surface` maps a scene's
  ``u``/``v`` onto ``(a, b)`` from the scene's span direction.
* **Strip frame**: a strip is one developable flank of a corrugation (each corrugated arc is
  two strips of mirrored trapezoids).  Position along a strip is its *station* ``t`` in m,
  ``0`` at the span start (support), ``length`` at its far end; across it a strip runs from
  its left seam (``seam_b[0]``) to its right seam (``seam_b[1]``).
* **Piece frame**: the piece's own stock frame (``Piece.outline``), 2D, m.  A placed piece
  lies with its main axis along the strip (``main axis vertical``); ``rotated`` turns it
  by 180 degrees in its plane, ``mirrored`` turns the sheet over (left and right swap).

Stability promise (form-finding, evaluation and fabrication read these): fields are only
ever *added* (with defaults), never renamed or removed, within a schema version.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from twin.records._base import Record

__all__ = [
    "NurbsData",
    "Support",
    "Loads",
    "Tolerances",
    "DesignScene",
    "GroupingParams",
    "StripSpec",
    "PlacedPiece",
    "Layout",
    "FoldEdge",
    "NeighbourEdge",
    "MeshGraph",
    "SUPPORT_EDGES",
    "FOLD_KINDS",
]

#: Surface edges a support can sit on (surface parameters of the scene's NURBS).
SUPPORT_EDGES = ("u0", "u1", "v0", "v1")
#: Fold directions; seen from the side the target surface's normal points to.
FOLD_KINDS = ("mountain", "valley")


@dataclass(frozen=True)
class NurbsData(Record):
    """A NURBS surface as plain data (evaluate with :class:`twin.design.surface.NurbsSurface`).

    Attributes:
        degree: ``(p_u, p_v)``.
        knots_u: clamped knot vector in u, length ``n_u + p_u + 1``.
        knots_v: clamped knot vector in v, length ``n_v + p_v + 1``.
        control_points: shape ``(n_u, n_v, 3)`` (m).
        weights: shape ``(n_u, n_v)``, all > 0 (``None``: all 1, a B-spline).
    """

    SCHEMA = "twin.nurbs/1"

    degree: tuple[int, int]
    knots_u: tuple[float, ...]
    knots_v: tuple[float, ...]
    control_points: tuple[tuple[tuple[float, float, float], ...], ...]
    weights: tuple[tuple[float, ...], ...] | None = None


@dataclass(frozen=True)
class Support(Record):
    """A support (anchor line) on a surface edge.

    Attributes:
        edge: one of :data:`SUPPORT_EDGES` (``"u0"`` is the edge ``u = 0`` ...).
        kind: ``"linear"`` or ``"curved"`` (what the edge looks like; informative).
        range: the part of the edge that is supported, as a parameter interval in [0, 1].
    """

    SCHEMA = "twin.support/1"

    edge: str
    kind: str = "linear"
    range: tuple[float, float] = (0.0, 1.0)


@dataclass(frozen=True)
class Loads(Record):
    """Load case inputs (characteristic values).

    Attributes:
        self_weight: include the sheets' self-weight.
        snow: uniform snow/live load on plan (Pa).
        wind: wind pressure normal to the surface (Pa, + pushes along -normal).
    """

    SCHEMA = "twin.loads/1"

    self_weight: bool = True
    snow: float = 0.0
    wind: float = 0.0


@dataclass(frozen=True)
class Tolerances(Record):
    """Matching tolerances of the grouping search (all > 0, m).

    Attributes:
        width: a piece's end width may differ from the strip's required width by this much.
        length: a joint may lie this far from the neighbour strip's piece mid-point (staggering).
        overlap: length of the folded, bolted lap at a transverse joint (consumed from
            both pieces' lengths together).
    """

    SCHEMA = "twin.tolerances/1"

    width: float = 0.03
    length: float = 0.06
    overlap: float = 0.03


@dataclass(frozen=True)
class DesignScene(Record):
    """A design problem, as read from ``scenes/*.toml`` by :func:`twin.design.scene.load_scene`.

    Attributes:
        name: scene name.
        source: the file it came from ("" when built in code).
        surface: the target surface.
        surface_name: the preset or ``.3dm`` file the surface came from.
        span: ``"u"`` or ``"v"``: the surface parameter the span (corrugations) runs along.
        supports: at least one.
        loads: load case inputs.
        tolerances: matching tolerances.
        stock: stock preset name (``"canopy-243"``) or a stock file path.
        corrugations: number of corrugations across the span (``0``: from the analysis).
        flank_angle: corrugation flank slope against the mid-surface (rad).
        min_depth: smallest corrugation depth (m).
        depth_floor: on a span supported at both ends, the depth never falls below this
            fraction of its maximum (0: no floor, the bending-moment taper down to
            ``min_depth``; see :mod:`twin.design.analysis`).
        case: surface case I-IV of the tectonic rules (``"I"`` .. ``"IV"``).
        support_rule: ``"stiff_at_support"`` (case IV: heavier/stiffer material toward the
            supports) or ``"uniform"``.
    """

    SCHEMA = "twin.design_scene/1"

    name: str
    surface: NurbsData
    supports: tuple[Support, ...]
    span: str = "u"
    loads: Loads = field(default_factory=Loads)
    tolerances: Tolerances = field(default_factory=Tolerances)
    stock: str = ""
    source: str = ""
    surface_name: str = ""
    corrugations: int = 0
    flank_angle: float = 0.6981317007977318  # 40 deg
    min_depth: float = 0.05
    depth_floor: float = 0.0
    case: str = "I"
    support_rule: str = "uniform"


@dataclass(frozen=True)
class GroupingParams(Record):
    """The knobs of the grouping search (the decision variables issue 5's NSGA-II drives).

    Deterministic for ``seed``: the seed only breaks ties (a tiny per-piece jitter) and,
    when ``priorities`` is empty, nothing else.

    Attributes:
        seed: tie-break seed.
        width_tol, length_tol, overlap: override the scene's tolerances when > 0 (m).
        depth_scale: multiplies the analysis' ideal corrugation depth.
        flank_angle: overrides the scene's flank angle when > 0 (rad).
        corrugations: overrides the number of corrugations when > 0.
        w_type: weight of the type rank (trapezoid 0, quad 1, triangle 2, irregular 3).
        w_material: weight of the material class (same metal and thickness as the
            neighbour 0, similar stiffness 1, other 2).
        w_fit: weight of the width misfit (per tolerance).
        w_length: weight of the length misfit (per tolerance).
        w_area: weight of the consumed (type-weighted) stock per covered area, the
            objective's own measure.
        w_support: weight of the case-IV stiffness-toward-support rule.
        priorities: per-piece priority offsets ``{piece_id: value}`` (lower is tried first).
        allow_mirror: pieces may be turned over (the paper's search could not).
        allow_partition: partitionable pieces may be cut into two fragments.
        max_branch: largest number of corrugations one corrugation may branch into.
        max_lanes: largest number of lanes (narrower strips side by side, lengthwise flat
            seams) one flank may be built from; the search tries lanes before branching,
            since lanes keep the corrugation's full depth and branching halves it.  Default 2:
            with 3 lanes of 0.6 mm sheets the form-finding narrowed a tip piece of the canopy
            to a 28 mm end no bolt fits (fabrication floor).
        max_nodes: search node budget until the first full layout (backtracking stops there
            and reports).
        improve: after the first full layout, go on as branch and bound for a cheaper one.
        improve_nodes: node budget of that improvement (deterministic, unlike a time limit).
        beam: how many ranked candidates a slot tries before backtracking further.
        min_length: shortest placed piece (m).
        min_fold_gap: a staggering fold line with an end closer than this to its piece's
            mesh end (the joint station) or to the piece's previous fold line is left out; the
            neighbour's joint then meets the piece at a side vertex (m).  A face that narrow
            turns over in form-finding: a canopy split's 7 mm sliver did, and its flat pattern
            could not be cut.  A flange that short needs the smallest die too, which takes
            10–14 mm.
        max_trim: a staggered piece longer than its slot may be cut shorter by this much (m).
        restarts: searches with different tie-breaks (seed, seed + 1, ...); the cheapest wins.
        restart: which restart this is (set by the search; 0: the plain ranking).
        width_trim: a piece may be wider than required by this much and be cut down (m);
            narrower only by the width tolerance.
        complete: when the ranked search (beam, back-jump and per-strip limits) finds no
            layout, search once more with complete backtracking (every fitting option at
            every slot) before reporting the strips infeasible: within ``max_nodes`` in
            :func:`~twin.design.grouping.search` (fixed strips, small instances), within
            ``complete_nodes`` per corrugation in :func:`~twin.design.grouping.group`.
        complete_nodes: that budget in ``group``; default 0 (off): on the arch 40 % of random
            genomes are infeasible, and 20,000 nodes made each cost 0.7 s instead of 0.04 s
            for 2 rescued in 24 (1,000 nodes: 0.09 s, none rescued).
        split_at: span parameters (0 < a < 1) where a corrugation that no whole-length
            unbranched lane count fills may change its lane count (split at a station: one
            flank strip before, several narrower ones after, or the reverse; the transition
            is a lapped joint across the corrugation; the mesh graph puts the transition
            joint's vertices on every seam it crosses, at the split's span parameter on
            every strip) or, failing that, its branch count (one corrugation into 2 or 3 of
            the same total width, or the reverse, without lanes: the depth changes there
            and the wider part's end faces fold into a fan, see
            :mod:`twin.design.meshgraph`); both before whole-length branching.  Default
            ``(0.25, 0.5, 0.75)``: a split is tried only where no whole-length unbranched
            lane count fills, so the arch, canopy, saddle and vault3 default layouts are
            the same as with ``()`` (bit-identical mesh graphs); the canopy at 8
            corrugations splits two corrugations by lane count and form-finds, and without
            lanes (``max_lanes=1``) at 6 corrugations two by branch count (tests).  ``()``:
            no splits.
        twist_fold: a face whose placement is warped by more than this (m: its largest
            vertex distance from its least-squares plane) gets a diagonal fold in the mesh
            graph, two planar parts along its shorter diagonal (:mod:`twin.design.meshgraph`);
            0: none.  Where the depth changes along the span the placed flanks twist, and fold
            lines across them cannot take a twist: without these folds the canopy's settled
            form gives up a third of its shell to flatten such faces (it keeps 0.67 of it;
            BENCHMARKS.md "how much of the shell the form keeps").  Default 5 mm: the canopy
            keeps 0.86 with 42 more folds in the mesh graph (every face folded: 0.93, 136
            more); 10 mm keeps 0.80, 20 mm 0.70 (session 7's sweep).  ``twin fab plan`` plans
            such pieces (a relief hole where a diagonal and a staggering fold end) and the
            twin rehearses them.  A full record (one with ``"schema"``) written before this
            field existed reads as 0, the layout it was made with.
        """

    SCHEMA = "twin.grouping_params/1"

    seed: int = 0
    width_tol: float = 0.0
    length_tol: float = 0.0
    overlap: float = -1.0
    depth_scale: float = 1.0
    flank_angle: float = 0.0
    corrugations: int = 0
    w_type: float = 0.25
    w_material: float = 0.5
    w_fit: float = 0.2
    w_length: float = 0.2
    w_area: float = 2.0
    w_support: float = 1.5  # 0.5 lost case IV on the canopy once its flanks were built in lanes
    priorities: dict = field(default_factory=dict)
    allow_mirror: bool = True
    allow_partition: bool = True
    max_branch: int = 3
    max_lanes: int = 2
    max_nodes: int = 20000
    improve: bool = True
    improve_nodes: int = 600
    beam: int = 8
    min_length: float = 0.15
    min_fold_gap: float = 0.015
    max_trim: float = 0.25
    restarts: int = 1
    restart: int = 0
    width_trim: float = 0.08
    complete: bool = True
    complete_nodes: int = 0
    split_at: tuple[float, ...] = (0.25, 0.5, 0.75)
    twist_fold: float = 0.005

    @classmethod
    def from_dict(cls, data):
        # records made before twist folds (schema-tagged, no field) were laid out without them
        if isinstance(data, dict) and "schema" in data and "twist_fold" not in data:
            data = {**data, "twist_fold": 0.0}
        return super().from_dict(data)


@dataclass(frozen=True)
class StripSpec(Record):
    """One strip of the virtual grid (one flank of a corrugation), from the surface analysis.

    Attributes:
        index: position across the span, 0-based, left to right (increasing ``b``).
        corrugation: index of the corrugation (after branching) the strip belongs to.
        side: 0 for the first flank of its corrugation, 1 for the second (mirrored).
        parent: index of the unbranched corrugation it came from.
        length: strip length along its guide curve (m).
        stations: stations ``t`` (m), increasing from 0 to ``length``, shape (k,).
        widths: required flank width at each station for the reference sheet (m), (k,).
        depths: ideal corrugation depth at each station (m), (k,).
        seam_b: cross parameters ``(b_left, b_right)`` of its two seams.
        seam_kinds: ``(left, right)``, each ``"edge"`` (free or supported surface edge),
            ``"ridge"``, ``"valley"`` or ``"flat"`` (a lengthwise seam between two lanes of
            one flank: pieces side by side in the flank's plane, lapped and bolted).
        long_side: which long side of a piece must be the longer one on a curved arc
            (-1 left, +1 right, 0 no preference).
        reference_stiffness: E*t of the reference sheet the widths are for (N/m).
        lane: which lane of its flank this strip is, 0-based from the flank's left seam.
        lanes: how many lanes (strips side by side, ``"flat"`` seams between them) build
            the flank; ``widths`` are one lane's (the flank width / ``lanes``), ``depths``
            stay the whole corrugation's.
        start: station where the strip begins (m); ``length`` is where it ends.  Both are 0
            and the guide-curve length except for a corrugation split at a station (its
            strips before the split end there, those after it begin there); ``stations``,
            ``widths`` and ``depths`` always cover the whole guide curve.
        joined: ``(at start, at end)``: that end of the strip is a split's transition
            joint (the pieces on both sides lap across it, lap centred on the station).
        transition_length: at a branch split (its branch count changes at the station,
            :func:`twin.design.analysis.strips_for`), how far from the station the piece
            meeting the transition has no fold line and at least reaches (m): on the wider
            part so that its end face, folded into a fan to meet the narrower part's
            cross-section, ramps gently enough; on the narrower part before the station so
            that its last piece is no short leftover; 0 elsewhere.
    """

    SCHEMA = "twin.strip_spec/1"

    index: int
    corrugation: int
    side: int
    parent: int
    length: float
    stations: tuple[float, ...]
    widths: tuple[float, ...]
    depths: tuple[float, ...]
    seam_b: tuple[float, float]
    seam_kinds: tuple[str, str]
    long_side: int = 0
    reference_stiffness: float = 2.0e8
    lane: int = 0
    lanes: int = 1
    start: float = 0.0
    joined: tuple[bool, bool] = (False, False)
    transition_length: float = 0.0


@dataclass(frozen=True)
class PlacedPiece(Record):
    """A piece (or a fragment of one) placed in a strip.

    Attributes:
        piece_id: the stock piece.
        strip: strip index; ``slot``: position in the strip, 0 at the span start.
        start: station of its lower end (m); ``length``: placed length along the strip (m),
            after trimming the last piece of a strip.
        piece_length: the (fragment's) full length along its main axis (m).
        mirrored: turned over (left and right long sides swapped).
        rotated: turned by 180 degrees in its plane (ends swapped).
        fragment: ``None`` for the whole piece, else ``(k, n)``: fragment k of n along the
            main axis (a partitionable piece cut into pieces).
        widths: the piece's own widths at its lower and upper end as placed (m).
        required_widths: the strip's required widths there for this piece's material (m).
        fold_depth: corrugation depth this piece is folded to (m), material-aware:
            ``h = h_ref * sqrt(E_ref t_ref / (E t))`` so that E*t*h^2 matches the reference.
        fold_lines: transverse fold lines in the *piece frame*, each ``((x0, y0), (x1, y1))``
            (m), from its left long side to its right one (as placed).
        fold_stations: the same fold lines as strip stations ``(t_left, t_right)`` (m):
            where the neighbouring strips' joints meet this piece (staggering).
        quad: the piece-frame corners of the part that is used, in placed order
            ``(lower-left, lower-right, upper-right, upper-left)`` (m); inside the outline.
        metal, thickness: copied from the stock piece.
    """

    SCHEMA = "twin.placed_piece/1"

    piece_id: str
    strip: int
    slot: int
    start: float
    length: float
    piece_length: float
    mirrored: bool = False
    rotated: bool = False
    fragment: tuple[int, int] | None = None
    widths: tuple[float, float] = (0.0, 0.0)
    required_widths: tuple[float, float] = (0.0, 0.0)
    fold_depth: float = 0.0
    fold_lines: tuple[tuple[tuple[float, float], tuple[float, float]], ...] = ()
    fold_stations: tuple[tuple[float, float], ...] = ()
    quad: tuple[tuple[float, float], ...] = ()
    metal: str = ""
    thickness: float = 0.0

    @property
    def key(self) -> str:
        """Unique key of this placement's material: ``"P001"`` or ``"P001#1/2"``."""
        if self.fragment is None:
            return self.piece_id
        return f"{self.piece_id}#{self.fragment[0] + 1}/{self.fragment[1]}"


@dataclass(frozen=True)
class Layout(Record):
    """The grouping result: the matrix of strips and the stock left over.

    ``to_dict()`` is the ``layout.json`` format: ``{"strips": [[{piece_id, mirrored,
    fold_lines, ...}, ...], ...], "unused": [...], ...}``.

    Attributes:
        scene: scene name.
        strips: per strip (left to right) its placed pieces from the span start.
        specs: the strip specifications, same order as ``strips``.
        unused: ids of stock pieces not used at all.
        offcuts: fragments of partitioned pieces left over (``"P001#2/2"``).
        cost: the search objective: consumed stock area weighted by type (m^2).
        stats: numbers about the search (nodes, backtracks, seconds, branching ...).
        params: the :class:`GroupingParams` used.
    """

    SCHEMA = "twin.layout/1"

    scene: str
    strips: tuple[tuple[PlacedPiece, ...], ...]
    specs: tuple[StripSpec, ...]
    unused: tuple[str, ...] = ()
    offcuts: tuple[str, ...] = ()
    cost: float = 0.0
    stats: dict = field(default_factory=dict)
    params: GroupingParams = field(default_factory=GroupingParams)

    def placed(self) -> list[PlacedPiece]:
        """Every placed piece, strip by strip."""
        return [p for strip in self.strips for p in strip]


@dataclass(frozen=True)
class FoldEdge(Record):
    """A fold line inside a piece, between two of its faces.

    Attributes:
        v0, v1: vertex indices (same piece) of the fold line's ends.
        faces: ``(face_a, face_b)``, the two faces it separates (lower, upper).
        kind: ``"mountain"`` or ``"valley"``.
        target_angle: the bend angle the target surface asks for (rad, 0 = flat).
    """

    SCHEMA = "twin.fold_edge/1"

    v0: int
    v1: int
    faces: tuple[int, int]
    kind: str
    target_angle: float = 0.0


@dataclass(frozen=True)
class NeighbourEdge(Record):
    """Two edges of different pieces that meet in the assembly (a joint).

    Attributes:
        a: ``(v0, v1)`` on the first piece; ``b``: ``(w0, w1)`` on the other, with ``v0``
            meeting ``w0`` and ``v1`` meeting ``w1``.
        kind: ``"seam"`` (long sides of neighbouring strips, along a ridge or valley: a folded
            overlap with bolts) or ``"joint"`` (ends of consecutive pieces in a strip: a lap).
        seam: for seams ``"ridge"``, ``"valley"`` or ``"flat"`` (between two lanes of one
            flank), else ``""``.
        overlap: lap length (m).
    """

    SCHEMA = "twin.neighbour_edge/1"

    a: tuple[int, int]
    b: tuple[int, int]
    kind: str
    seam: str = ""
    overlap: float = 0.0


@dataclass(frozen=True)
class MeshGraph(Record):
    """The mesh graph: one face per placed piece segment (n fold lines → n + 1 faces).

    Vertices belong to one piece each (neighbouring sheets have their own, coincident
    vertices; :attr:`neighbour_edges` says which meet).

    Attributes:
        scene: scene name.
        pieces: placement keys (:attr:`PlacedPiece.key`), index ``p``.
        piece_ids: stock piece id per placement, shape (P,).
        piece_metal: metal per placement, (P,); ``piece_thickness`` (m), (P,).
        piece_fold_depth: corrugation depth per placement (m), (P,).
        vertices_2d: shape (V, 2), each in its piece's frame (m).
        vertices_3d: shape (V, 3), initial placement on the corrugated target (m).
        vertex_piece: placement index per vertex, (V,).
        faces: polygons (3+ vertex indices, one piece each), ordered counter-clockwise seen
            from the target surface's normal side in 3D; extra collinear vertices on long
            sides occur where a neighbour's joint meets the piece.
        face_piece: placement index per face, (F,); ``face_strip``: strip per face, (F,).
        fold_edges: folds inside pieces.
        neighbour_edges: seams and joints between pieces.
        anchors: vertex indices on supports.
        outlines: the original stock outline per placement, piece frame (m).
    """

    SCHEMA = "twin.mesh_graph/1"

    scene: str
    pieces: tuple[str, ...]
    piece_ids: tuple[str, ...]
    piece_metal: tuple[str, ...]
    piece_thickness: tuple[float, ...]
    piece_fold_depth: tuple[float, ...]
    vertices_2d: tuple[tuple[float, float], ...]
    vertices_3d: tuple[tuple[float, float, float], ...]
    vertex_piece: tuple[int, ...]
    faces: tuple[tuple[int, ...], ...]
    face_piece: tuple[int, ...]
    face_strip: tuple[int, ...]
    fold_edges: tuple[FoldEdge, ...] = ()
    neighbour_edges: tuple[NeighbourEdge, ...] = ()
    anchors: tuple[int, ...] = ()
    outlines: tuple[tuple[tuple[float, float], ...], ...] = ()
