"""Fabrication records: tooling, folds, per-piece plans, the fabrication plan, motion plans.

SI units throughout (m, rad, N, s).  Piece-frame coordinates are 2D ``(x, y)`` in m, in the
frame of the piece's stock outline (:class:`twin.records.Piece`).  Angles are *bend angles*:
0 is flat and a fold's angle is its deviation from flat, so over-bending means a larger
angle.  Conversion to mm and degrees happens only at the DXF and KRL edges
(:mod:`twin.fab.dxf`, :mod:`twin.fab.krl`).

Records here:

* :class:`Tooling` — the air-bending die and punch (defaults in :mod:`twin.fab.tooling`).
* :class:`Stroke` — one press of the punch blade along a fold (a fold is pressed in one or
  more strokes, :mod:`twin.fab.strokes`).
* :class:`FoldSpec` — one fold of a piece: line, direction, target and compensated angle,
  stroke, force (the largest per press), its strokes and the robot/manual verdict.
* :class:`PiecePlan` (alias ``FabPiece``) — everything the workshop and robot need for one piece.
* :class:`FabPlan` — all pieces of a selected solution, with the tooling and the robot.
* :class:`MotionPlan` — the robot program of one piece as moves, I/O events and RSI
  segments; :mod:`twin.fab.krl` turns it into KRL, one way only.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from twin.records._base import Record

__all__ = [
    "FOLD_DIRECTIONS",
    "MOVE_KINDS",
    "Tooling",
    "RobotSpec",
    "Stroke",
    "FoldSpec",
    "PiecePlan",
    "FabPiece",
    "FabPlan",
    "Frame",
    "Move",
    "IOEvent",
    "RSISegment",
    "MotionPlan",
]

#: A fold seen from the piece's top face (the face the marker is on): a *valley* fold
#: rises the two faces toward the viewer (the punch presses the top face), a *mountain*
#: fold lowers them (the piece is turned over on the die).
FOLD_DIRECTIONS = ("mountain", "valley")

#: Motion kinds of a :class:`Move`: joint-interpolated or straight-line.
MOVE_KINDS = ("ptp", "lin")


@dataclass(frozen=True)
class Tooling(Record):
    """The air-bending tools: a U/V bottom die and the punch profile on the end effector.

    Attributes:
        die_v: die opening V, the distance between the centres of the two shoulder radii (m).
        die_shoulder_radius: shoulder (entry) radius Rd of the die (m).
        die_depth: depth of the die channel below the shoulder tops (m); the sheet's lowest
            point may travel at most this far.
        punch_radius: nose radius Rp of the punch profile (m).
        name: a label, e.g. ``"U20"``.
        source: where the values come from.
    """

    SCHEMA = "twin.tooling/1"

    die_v: float
    die_shoulder_radius: float
    die_depth: float
    punch_radius: float
    name: str = ""
    source: str = ""


@dataclass(frozen=True)
class RobotSpec(Record):
    """A robot's capabilities as fabrication planning uses them (values in :mod:`twin.fab.robot`).

    Attributes:
        name: model name, e.g. ``"KR 6 R900 sixx"``.
        payload_kg: rated payload (kg).
        reach_m: maximum reach, A1 axis to the wrist-flange centre (m).
        push_capacity_N: largest steady force the TCP may push against the die (N).
        joint_origins: ``(axis, dx, dy, dz)`` offsets of the joint origins along the chain (m).
        joint_limits_rad: ``((lo, hi), ...)`` per axis A1..A6 (rad).
        joint_speed_rad_s: maximum speed per axis A1..A6 (rad/s).
        joint_torque_limits_Nm: the joint torque limits the push capacity was derived from
            (N m, A1..A6; estimates, see :mod:`twin.fab.robot`).
        repeatability_m: pose repeatability (m).
        source: where the values come from.
    """

    SCHEMA = "twin.robot_spec/1"

    name: str
    payload_kg: float
    reach_m: float
    push_capacity_N: float
    joint_origins: tuple[tuple[str, float, float, float], ...] = ()
    joint_limits_rad: tuple[tuple[float, float], ...] = ()
    joint_speed_rad_s: tuple[float, ...] = ()
    joint_torque_limits_Nm: tuple[float, ...] = ()
    repeatability_m: float | None = None
    source: str = ""


@dataclass(frozen=True)
class Stroke(Record):
    """One press of the punch blade along a fold line (:mod:`twin.fab.strokes`).

    Positions are distances along the fold line from its first point ``line[0]`` (m); the
    fold is ``0 .. length_m``.  Every stroke of a fold goes to the fold's ``stroke_m`` depth.

    Attributes:
        s0_m, s1_m: the stretch of the fold this stroke bends (strokes of a fold tile
            ``0 .. length_m`` in the order they are pressed).
        blade_s0_m, blade_s1_m: where the blade's edge lies along the line (``blade_s1_m -
            blade_s0_m`` is the blade's length); beyond ``0 .. length_m`` it hangs past the
            fold's end over no sheet (the plan checks that with the cut outline).
        contact_m: length of sheet under the blade, which the force acts on (m): the
            stretch itself, or the blade's whole length for a stroke inside a long fold.
        force_N: peak bending force of this stroke (N), ``F = C UTS contact t^2 / V``.
    """

    SCHEMA = "twin.stroke/1"

    s0_m: float
    s1_m: float
    blade_s0_m: float
    blade_s1_m: float
    contact_m: float
    force_N: float


@dataclass(frozen=True)
class FoldSpec(Record):
    """One fold of a piece, planned.

    Attributes:
        line: the fold line ``((x0, y0), (x1, y1))`` in the piece frame (m).
        direction: ``"mountain"`` or ``"valley"`` (see :data:`FOLD_DIRECTIONS`).
        target_angle_rad: the bend angle wanted after spring-back (rad).
        compensated_angle_rad: the loaded bend angle the stroke makes, so that the angle
            after spring-back is the target (rad); >= the target.
        stroke_m: punch travel past first contact with the sheet (m).
        force_N: peak bending force (N) of the hardest press: the largest ``force_N`` of
            ``strokes`` (the whole fold's force when there are no strokes: older plans).
        robot_ok: ``True`` when the robot can push the force (every stroke); ``False`` plans a
            manual fold (``manual_reason`` says why).
        inside_radius_m: inside bend radius under load (m).
        springback_rad: predicted spring-back at the compensated angle (rad).
        springback_source: ``"table"`` (calibrated) or ``"elastic"`` (closed-form floor).
        length_m: fold-line length (m).
        k_factor: neutral-fibre position / t (DIN 6935).
        flat_correction_m: real bend's neutral length minus the sharp-fold pattern length (m,
            <= 0); applied: the plan's cut, fold lines and holes are the corrected flat pattern
            (each side moved toward the fold by half of it, :func:`twin.fab.flat.flat_pattern`).
        joint: for the fold of an overlap flap, the neighbour piece it laps onto; else ``None``.
        die: the die of the set the fold is made on (:func:`twin.fab.folds.choose_die`); its
            opening sets the stroke, force and inside radius above.  ``None`` in plans made
            before the die set (the plan's ``tooling`` then).
        die_choice: why that die: ``"robot"`` (the narrowest the robot can push),
            ``"manual: widest that fits"`` (none pushable), ``"manual: no die fits the flanges
            (by hand)"`` (``die`` is ``None``, ``stroke_m`` 0), or ``"given"`` (one die asked for).
        springback_table: the spring-back table the compensation came from (a path, or
            ``"default"`` for the shipped stand-in table); ``springback_source`` says whether
            that table's entries or the elastic floor gave the value.
        strokes: the presses the robot makes along the fold, in order (:class:`Stroke`); for a
            manual fold on a die, the presses the least-force layout would need (a guide).
        manual_reason: why a fold is manual (force per stroke against the robot's capacity on
            the chosen die, and why no wider die fits); ``""`` for a robot fold.
    """

    SCHEMA = "twin.fold/1"

    line: tuple[tuple[float, float], tuple[float, float]]
    direction: str
    target_angle_rad: float
    compensated_angle_rad: float
    stroke_m: float
    force_N: float
    robot_ok: bool
    inside_radius_m: float | None = None
    springback_rad: float | None = None
    springback_source: str = ""
    length_m: float | None = None
    k_factor: float | None = None
    flat_correction_m: float | None = None
    joint: str | None = None
    die: Tooling | None = None
    die_choice: str = ""
    springback_table: str = ""
    strokes: tuple[Stroke, ...] = ()
    manual_reason: str = ""


@dataclass(frozen=True)
class PiecePlan(Record):
    """Fabrication data of one piece, piece-frame coordinates in m.

    Attributes:
        piece_id: the inventory piece.
        metal: materials-library key.
        thickness: sheet thickness (m).
        cut: cut outline, a simple polygon, counter-clockwise, shape (n, 2) (m).
        drill: drill-hole centres, shape (k, 2) (m).
        mark: centre-punch marking points (cut-line corners and drill points), shape (j, 2) (m).
        grip: suction-gripper pose on the piece ``(x, y, yaw)`` (m, m, rad); the cup is round, so
            the motion plan may turn it about its axis for the robot's posture.
        folds: the folds, in the order they are made.
        assembly_index: position of the piece in the assembly sequence (0 first).
        hole_diameter: drill diameter (m), the largest when ``drill_diameters`` differ.
        marker_id: the fiducial marker on the piece, if any.
        marker_pose: ``(x, y, yaw)`` of the marker in the piece frame, if known.
        stock_outline: the piece's original outline, shape (m, 2) (m), for drawings and checks.
        notes: free text (manual folds, warnings).
        drill_diameters: the diameter of each hole of ``drill`` (m), shape (k,), when they differ
            (bolt sizes per joint); empty: every hole is ``hole_diameter``.
        stock_id: the inventory piece this one is cut from when ``piece_id`` is a placement key
            of a fragment (``"P001#1/2"``), else ``None`` (``piece_id`` is the inventory id).
        handling: ``"robot"`` (the cup carries the piece to the die) or ``"operator"`` (it is laid
            on the die by hand for each fold; the robot presses), from the motion plan;
            ``handling_reason`` says why.
        reliefs: relief holes ``(x, y, diameter)`` (m) drilled where fold lines meet on the
            outline (a fan apex, :mod:`twin.fab.relief`): centre-punched (in ``mark``) and drilled
            before the outline is sheared through them; ``cut`` already goes round them.
    """

    SCHEMA = "twin.piece_plan/1"

    piece_id: str
    metal: str
    thickness: float
    cut: tuple[tuple[float, float], ...]
    drill: tuple[tuple[float, float], ...] = ()
    mark: tuple[tuple[float, float], ...] = ()
    grip: tuple[float, float, float] | None = None
    folds: tuple[FoldSpec, ...] = ()
    assembly_index: int = 0
    hole_diameter: float | None = None
    marker_id: int | None = None
    marker_pose: tuple[float, float, float] | None = None
    stock_outline: tuple[tuple[float, float], ...] | None = None
    notes: tuple[str, ...] = ()
    stock_id: str | None = None
    drill_diameters: tuple[float, ...] = ()
    handling: str = "robot"
    handling_reason: str = ""
    reliefs: tuple[tuple[float, float, float], ...] = ()


#: The brief's name for a per-piece plan.
FabPiece = PiecePlan


@dataclass(frozen=True)
class FabPlan(Record):
    """The fabrication plan of a selected solution (``FAB/plan.json``).

    Attributes:
        pieces: one :class:`PiecePlan` per piece, in assembly order.
        tooling: the default die and the punch (the first of ``dies``); each fold names the
            die it is made on (``FoldSpec.die``).
        dies: the die set the folds were chosen from (narrowest first).
        robot: robot model name (:mod:`twin.fab.robot`).
        robot_push_capacity_N: the pushing capacity the robot/manual verdicts used (N).
        springback_table: where the calibrated spring-back table came from (path or ``"default"``).
        source: the solution or layout directory the plan was made from.
        extra: anything else worth keeping (JSON types).
    """

    SCHEMA = "twin.fab_plan/1"

    pieces: tuple[PiecePlan, ...]
    tooling: Tooling
    dies: tuple[Tooling, ...] = ()
    robot: str = ""
    robot_push_capacity_N: float | None = None
    springback_table: str = ""
    source: str = ""
    extra: dict = field(default_factory=dict)

    def piece(self, piece_id: str) -> PiecePlan:
        for p in self.pieces:
            if p.piece_id == piece_id:
                return p
        raise KeyError(piece_id)


@dataclass(frozen=True)
class Frame(Record):
    """A named coordinate frame: a tool (TCP in the flange frame) or a base (in robot_base).

    Attributes:
        index: KRL index (1..16 for tools, 1..32 for bases).
        name: identifier, e.g. ``"PUNCH"`` or ``"TRACKING"`` (KRL name ``TOOL_PUNCH``/``BASE_TRACKING``).
        position: ``(x, y, z)`` (m).
        quat_wxyz: orientation, unit quaternion w-first.
    """

    SCHEMA = "twin.frame/1"

    index: int
    name: str
    position: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)


@dataclass(frozen=True)
class Move(Record):
    """One robot motion.

    Attributes:
        kind: ``"ptp"`` or ``"lin"``.
        tool: index of the :class:`Frame` in ``MotionPlan.tools`` that is the TCP.
        base: index of the :class:`Frame` in ``MotionPlan.bases`` the target is expressed in.
        position: TCP target ``(x, y, z)`` in the base frame (m); ``None`` for an axis move.
        quat_wxyz: TCP orientation in the base frame (w-first); ``None`` for an axis move.
        axes: joint target ``(a1..a6)`` (rad) for a PTP in axis space, else ``None``.
        vel: PTP: fraction of the axis speed limits (0, 1]; LIN: TCP speed (m/s).
        acc: PTP: fraction of the axis acceleration limits (0, 1]; LIN: TCP acceleration (m/s^2).
        name: point name in the .dat (KRL identifier), e.g. ``"XMARK1"``.
        comment: what the move is for (becomes a KRL comment).
        status: KUKA Status S of the target, or ``None`` (keep the current one).
        turn: KUKA Turn T of the target, or ``None``.
    """

    SCHEMA = "twin.move/1"

    kind: str
    tool: int
    base: int
    position: tuple[float, float, float] | None = None
    quat_wxyz: tuple[float, float, float, float] | None = None
    axes: tuple[float, float, float, float, float, float] | None = None
    vel: float = 0.2
    acc: float = 0.5
    name: str = ""
    comment: str = ""
    status: int | None = None
    turn: int | None = None


@dataclass(frozen=True)
class IOEvent(Record):
    """A digital output switched between moves, optionally waiting on an input or a time.

    Attributes:
        after_move: index of the move after which the event happens (-1: before the first).
        output: digital output number (``$OUT[n]``), or ``None`` for a pure wait.
        value: the value set.
        name: signal name, e.g. ``"vacuum"`` or ``"marker"``.
        wait_input: digital input waited for afterwards (``WAIT FOR $IN[n]``), or ``None``.
        wait_input_value: the value waited for.
        dwell_s: time waited afterwards (``WAIT SEC``), 0 for none (s).
    """

    SCHEMA = "twin.io_event/1"

    after_move: int
    output: int | None
    value: bool
    name: str = ""
    wait_input: int | None = None
    wait_input_value: bool = True
    dwell_s: float = 0.0


@dataclass(frozen=True)
class RSISegment(Record):
    """Moves ``first_move..last_move`` (inclusive) run with camera path correction over RSI.

    Attributes:
        first_move, last_move: indices into ``MotionPlan.moves``.
        config: the RSI configuration file the controller loads (e.g. ``"twin_corr.rsix"``).
        mode: ``"relative"`` or ``"absolute"`` corrections (``RSI_ON(#RELATIVE)``).
        movecorr: after the first move of the segment (the approach to the nominal pose), a
            sensor-only motion (``RSI_MOVECORR()``) in which the camera's corrections alone move
            the robot onto the piece's real pose, until the sensor says stop.
        reason: what the camera corrects (e.g. ``"marker pose of piece P001"``).
    """

    SCHEMA = "twin.rsi_segment/1"

    first_move: int
    last_move: int
    config: str = "twin_corr.rsix"
    mode: str = "relative"
    movecorr: bool = False
    reason: str = ""


@dataclass(frozen=True)
class MotionPlan(Record):
    """The robot program of one piece, as data (SI units; KRL is generated from it).

    Attributes:
        name: program name (a KRL identifier, <= 24 characters).
        piece_id: the piece the program handles.
        tools: TCP frames in the flange frame.
        bases: base frames in the robot_base frame.
        moves: the motions, in order.
        io_events: output switches between moves (ordered by ``after_move``).
        rsi_segments: camera-corrected move ranges (non-overlapping).
        home: joint angles of the home pose (rad), the first and last move's target.
        comment: header text (what the program does).
        notes: what the workshop must know beyond the moves: a piece laid elsewhere on the
            station or marked in two set-ups so the arm reaches it, marks left to the operator
            (each with its reason).
        handling: who lays the piece on the die: ``"robot"`` (the cup carries it) or
            ``"operator"`` (the cup cannot: beyond the arm, or too heavy for its force balance;
            the robot presses); ``handling_reason`` says why.
    """

    SCHEMA = "twin.motion_plan/1"

    name: str
    piece_id: str
    tools: tuple[Frame, ...]
    bases: tuple[Frame, ...]
    moves: tuple[Move, ...]
    io_events: tuple[IOEvent, ...] = ()
    rsi_segments: tuple[RSISegment, ...] = ()
    home: tuple[float, float, float, float, float, float] | None = None
    comment: str = ""
    notes: tuple[str, ...] = ()
    handling: str = "robot"
    handling_reason: str = ""
