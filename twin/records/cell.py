"""The fabrication cell's geometry, one place for the twin (``twin.sim``) and the robot programs (``twin.fab``).

``fab`` may not import ``sim`` (docs/ARCHITECTURE.md), so the numbers both need live here, in
the layer every stage may import:

* station frames, die pose and robot base: ``scenes/fabrication_cell/cell.toml``
  (:data:`CELL_TOML`), read by :func:`load_cell` into a :class:`CellGeometry`;
* the punch blade's length: the end effector model's ``punch_tip`` edge
  (``models/end_effector/end_effector.xml``, :func:`punch_blade_length`), the suction cup's
  diameter (its ``cup`` geom, :func:`cup_diameter`) with the vacuum data below, and the station
  table's extent: the tracking station model's ``table_top`` (:func:`station_table`), so the
  models stay the only place of those numbers.

:func:`cell_geometry` is the cached default.  Frames: world = the robot foot, z up (m, rad).
Only the standard library is used (tomllib, xml.etree).
"""

from __future__ import annotations

import math
import tomllib
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

from twin.errors import ConfigError
from twin.records._base import Record

__all__ = ["CELL_TOML", "END_EFFECTOR_XML", "STATION_XML", "CellGeometry", "load_cell", "cell_geometry",
           "punch_blade_length", "cup_diameter", "station_table", "VACUUM_DP", "SEAL_EFFICIENCY",
           "GRIP_SAFETY_FACTOR"]

#: Working vacuum of a single-stage venturi ejector (Pa), Schmalz catalogue.
VACUUM_DP = 60e3
#: Seal efficiency of a flat NBR cup on smooth sheet (own estimate; models/end_effector/README.md).
SEAL_EFFICIENCY = 0.8
#: Safety factor on the holding force for horizontal handling (Schmalz, load case I/II).
GRIP_SAFETY_FACTOR = 2.0

_ROOT = Path(__file__).resolve().parents[2]
#: The cell's geometry file.
CELL_TOML = _ROOT / "scenes" / "fabrication_cell" / "cell.toml"
#: The end effector model (the punch blade's length is its ``punch_tip`` geom).
END_EFFECTOR_XML = _ROOT / "models" / "end_effector" / "end_effector.xml"
#: The tracking station model (its ``table_top`` geom is the table pieces lie on).
STATION_XML = _ROOT / "models" / "tracking_station" / "tracking_station.xml"


@dataclass(frozen=True)
class CellGeometry(Record):
    """Where the stations stand (world = robot foot, z up; m, rad).

    Attributes:
        robot_base: the robot foot's position in the world, shape (3,) (m).
        floor_z: floor height (m).
        station_position: tracking-station frame origin (the table corner, table top), shape (3,) (m).
        station_yaw: the station frame's rotation about z (rad).
        die_position: die frame origin (on the fold line at the shoulder tops), shape (3,) (m).
        die_yaw: the die frame's rotation about z (rad); the die's x axis is the fold line.
        die_length: length of the dies in the holder along the fold line (m).
        punch_blade_m: length of the punch blade's working edge (m).
        cup_diameter_m: effective diameter of the suction cup (m).
        station_table: the station's table top ``(x0, y0, x1, y1)`` in the station frame (m).
        source: the files the values came from.
    """

    SCHEMA = "twin.cell_geometry/1"

    robot_base: tuple[float, float, float]
    floor_z: float
    station_position: tuple[float, float, float]
    station_yaw: float
    die_position: tuple[float, float, float]
    die_yaw: float
    punch_blade_m: float
    die_length: float = 0.5
    cup_diameter_m: float = 0.040
    station_table: tuple[float, float, float, float] = (0.0, 0.0, 1.2, 0.8)
    source: str = ""

    def relative(self, p: tuple[float, float, float]) -> tuple[float, float, float]:
        """A world point in the robot's base frame (the robot foot is not rotated)."""
        return tuple(float(a - b) for a, b in zip(p, self.robot_base))  # type: ignore[return-value]

    def holding_force(self, vacuum_level: float = 1.0) -> float:
        """Suction holding force F_h = ΔP · A · η · v (N): :data:`VACUUM_DP` on the cup's area,
        :data:`SEAL_EFFICIENCY`, vacuum level ``v`` (1 = nominal)."""
        return VACUUM_DP * math.pi * (self.cup_diameter_m / 2) ** 2 * SEAL_EFFICIENCY * vacuum_level


def _geom(path: Path, what: str, name: str, role: str):
    """The ``<geom name=name>`` element of the ``what`` model at ``path``."""
    try:
        root = ET.parse(path).getroot()
    except (OSError, ET.ParseError) as exc:
        raise ConfigError(f"{path}: cannot read the {what} model ({exc})") from None
    for g in root.iter("geom"):
        if g.get("name") == name:
            return g
    raise ConfigError(f"{path}: no geom named {name} ({role})")


def _floats(g, attr: str, default: str = "") -> list[float]:
    """The numbers of attribute ``attr`` of element ``g`` ([] when one is not a number)."""
    try:
        return [float(x) for x in (g.get(attr) or default).split()]
    except ValueError:
        return []


def station_table(path: str | Path = STATION_XML) -> tuple[float, float, float, float]:
    """``(x0, y0, x1, y1)`` (m, station frame) of the tracking station's ``table_top`` box."""
    path = Path(path)
    g = _geom(path, "tracking station", "table_top", "the station's table")
    pos, size = _floats(g, "pos", "0 0 0"), _floats(g, "size")
    if len(pos) == 3 and len(size) == 3 and size[0] > 0 and size[1] > 0:
        return (pos[0] - size[0], pos[1] - size[1], pos[0] + size[0], pos[1] + size[1])
    raise ConfigError(f"{path}: geom table_top has pos={g.get('pos')!r} size={g.get('size')!r}; "
                      "expected a box (three numbers each)")


def punch_blade_length(path: str | Path = END_EFFECTOR_XML) -> float:
    """Length (m) of the punch's working edge: the ``punch_tip`` capsule of the end effector model."""
    path = Path(path)
    g = _geom(path, "end effector", "punch_tip", "the punch blade's edge")
    v = _floats(g, "fromto")
    if len(v) == 6 and math.dist(v[:3], v[3:]) > 0:
        return math.dist(v[:3], v[3:])
    raise ConfigError(f"{path}: geom punch_tip has fromto={g.get('fromto')!r}; expected six numbers "
                      "spanning the blade's edge")


def cup_diameter(path: str | Path = END_EFFECTOR_XML) -> float:
    """Diameter (m) of the suction cup: twice the radius of the end effector model's ``cup`` cylinder."""
    path = Path(path)
    g = _geom(path, "end effector", "cup", "the suction cup")
    size = _floats(g, "size")
    if g.get("type") == "cylinder" and len(size) == 2 and size[0] > 0:
        return 2.0 * size[0]
    raise ConfigError(f"{path}: geom cup has type={g.get('type')!r} size={g.get('size')!r}; expected a "
                      "cylinder (radius, half-height)")


def _vec3(tab: dict, key: str, where: str) -> tuple[float, float, float]:
    v = tab.get(key)
    if not (isinstance(v, list) and len(v) == 3 and all(isinstance(x, (int, float)) and math.isfinite(x) for x in v)):
        raise ConfigError(f"{where}: {key} = {v!r}; expected three numbers (m)")
    return (float(v[0]), float(v[1]), float(v[2]))


def _num(tab: dict, key: str, where: str) -> float:
    v = tab.get(key)
    if not (isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)):
        raise ConfigError(f"{where}: {key} = {v!r}; expected a number")
    return float(v)


def load_cell(path: str | Path = CELL_TOML, end_effector: str | Path = END_EFFECTOR_XML,
              station: str | Path = STATION_XML) -> CellGeometry:
    """The :class:`CellGeometry` of a cell file (format: ``scenes/fabrication_cell/cell.toml``).

    Raises :class:`twin.errors.ConfigError` naming the file, table and key of a missing or bad value.
    """
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text())
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read the cell file ({exc})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{path}: not valid TOML ({exc})") from None
    tabs = {}
    for name in ("robot", "tracking_station", "folding_station"):
        t = data.get(name)
        if not isinstance(t, dict):
            raise ConfigError(f"{path}: no [{name}] table; expected [robot], [tracking_station], [folding_station]")
        tabs[name] = t
    r, s, f = tabs["robot"], tabs["tracking_station"], tabs["folding_station"]
    return CellGeometry(
        robot_base=_vec3(r, "base_position", f"{path} [robot]"),
        floor_z=_num(r, "floor_z", f"{path} [robot]"),
        station_position=_vec3(s, "position", f"{path} [tracking_station]"),
        station_yaw=math.radians(_num(s, "yaw_deg", f"{path} [tracking_station]")),
        die_position=_vec3(f, "die_position", f"{path} [folding_station]"),
        die_yaw=math.radians(_num(f, "die_yaw_deg", f"{path} [folding_station]")),
        die_length=_num(f, "die_length", f"{path} [folding_station]"),
        punch_blade_m=punch_blade_length(end_effector),
        cup_diameter_m=cup_diameter(end_effector),
        station_table=station_table(station),
        source=f"{path.name}; punch blade, cup: {Path(end_effector).name} geoms punch_tip, cup; table: "
               f"{Path(station).name} geom table_top",
    )


@lru_cache(maxsize=1)
def cell_geometry() -> CellGeometry:
    """The cell of :data:`CELL_TOML` and :data:`END_EFFECTOR_XML` (read once)."""
    return load_cell()
