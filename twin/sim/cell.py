"""The fabrication cell, composed with :class:`mujoco.MjSpec` (attach with name prefixes).

World layout (m, world frame = robot foot ``robot_base``, z up; the robot stands on a
plinth whose top is level with the table tops at z = 0; the floor is at z = -0.75):

===================  ==========================================================================
part                 placement
===================  ==========================================================================
robot (``robot/``)   KUKA KR 6 R900 sixx at the origin (models/kuka_kr6_r900_sixx)
end effector         ``ee/`` attached at ``robot/attachment_site`` (models/end_effector)
tracking station     ``station/``: station frame at (0.30, 0.60, 0), station x = world -y, station
                     y = world +x; the 1.2 x 0.8 m table covers x 0.30..1.10, y -0.60..0.60;
                     camera 1.2 m above the table centre, pose from
                     scenes/tracking_station/camera.json when that file exists
folding station      ``die/``: U die (twin.sim.die) on a 0.7 x 0.35 m table; die frame at
                     (-0.05, -0.62, 0.06), fold line along world x
===================  ==========================================================================

``python -m twin.sim.cell`` writes scenes/fabrication_cell/scene.xml (the composed scene,
loadable in ``python -m mujoco.viewer --mjcf scenes/fabrication_cell/scene.xml``).
"""

from __future__ import annotations

import argparse
import json
import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from twin.errors import SimulationError
from twin.records.cell import cell_geometry
from twin.sim.die import DieParams, die_spec

__all__ = [
    "ROOT", "MODELS", "ROBOT_XML", "ROBOT_KR10_XML", "EE_XML", "STATION_XML", "CELL_SCENE", "CAMERA_JSON",
    "CellLayout", "camera_from_json", "cell_spec", "compile_cell", "write_cell_scene",
]

ROOT = Path(__file__).resolve().parents[2]
MODELS = ROOT / "models"
ROBOT_XML = MODELS / "kuka_kr6_r900_sixx" / "kuka_kr6_r900_sixx.xml"
ROBOT_KR10_XML = MODELS / "kuka_kr6_r900_sixx" / "kuka_kr10_r1100_sixx.xml"
EE_XML = MODELS / "end_effector" / "end_effector.xml"
STATION_XML = MODELS / "tracking_station" / "tracking_station.xml"
CELL_SCENE = ROOT / "scenes" / "fabrication_cell" / "scene.xml"
CAMERA_JSON = ROOT / "scenes" / "tracking_station" / "camera.json"


def _quat_z(yaw: float) -> list[float]:
    return [math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)]


@dataclass(frozen=True)
class CellLayout:
    """Where the stations stand (world frame, m / rad).  Defaults: the cell's geometry file
    scenes/fabrication_cell/cell.toml (:func:`twin.records.cell.cell_geometry`, which fab's
    robot programs read too), i.e. the table in the module doc."""

    station_pos: tuple[float, float, float] = cell_geometry().station_position
    station_yaw: float = cell_geometry().station_yaw
    die_pos: tuple[float, float, float] = cell_geometry().die_position
    die_yaw: float = cell_geometry().die_yaw
    die: DieParams = field(default_factory=lambda: DieParams(length=cell_geometry().die_length))
    floor_z: float = cell_geometry().floor_z
    robot_pos: tuple[float, float, float] = cell_geometry().robot_base


def camera_from_json(path: str | Path = CAMERA_JSON) -> dict | None:
    """The station camera as MuJoCo wants it, from the vision stage's camera file.

    Returns ``{"pos": (3,), "quat": (4,) wxyz MuJoCo convention, "fovy_deg", "resolution"}``
    or ``None`` when the file does not exist.  The file's ``pose_station_camera`` is in the
    OpenCV convention (x right, y down, z forward); MuJoCo cameras look along -z with +y
    up, i.e. the OpenCV frame turned 180 deg about its x axis: q_mj = q_cv * (0, 1, 0, 0).
    """
    path = Path(path)
    if not path.exists():
        return None
    try:
        cam = json.loads(path.read_text())
        pose = cam["pose_station_camera"]
        pos = np.asarray(pose["position"], float).reshape(3)
        q = np.asarray(pose["quaternion_wxyz"], float).reshape(4)
        K = np.asarray(cam["K"], float).reshape(3, 3)
        h = int(cam["height"])
        w = int(cam["width"])
    except (KeyError, ValueError, TypeError, json.JSONDecodeError) as exc:
        raise SimulationError(f"{path}: not a camera file the cell can use ({exc}); expected width, height, K, "
                              "pose_station_camera {position, quaternion_wxyz}") from None
    import mujoco

    qmj = np.zeros(4)
    mujoco.mju_mulQuat(qmj, q / np.linalg.norm(q), np.array([0.0, 1.0, 0.0, 0.0]))
    fovy = math.degrees(2 * math.atan(h / (2 * K[1, 1])))
    return {"pos": pos, "quat": qmj, "fovy_deg": fovy, "resolution": (w, h)}


def cell_spec(layout: CellLayout | None = None, robot_xml: Path = ROBOT_XML, camera_json: Path | None = CAMERA_JSON):
    """The composed cell as an :class:`mujoco.MjSpec` (not compiled).

    Name prefixes: ``robot/`` (joints ``robot/a1`` .. ``robot/a6``, actuators the same,
    site ``robot/attachment_site``), ``ee/`` (sites ``ee/tcp_punch``, ``ee/tcp_suction``,
    ``ee/tcp_marker``, actuator ``ee/vacuum``, sensors ``ee/ft_force``, ``ee/ft_torque``),
    ``station/`` (camera ``station/station_camera``, site ``station/station``), ``die/``
    (site ``die/die``, geoms ``die/shoulder_neg``, ``die/shoulder_pos``).
    """
    import mujoco

    lay = layout or CellLayout()
    spec = mujoco.MjSpec()
    spec.modelname = "fabrication_cell"
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    spec.option.timestep = 0.001
    spec.option.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
    spec.visual.global_.azimuth = 140
    spec.visual.global_.elevation = -25
    spec.stat.center = [0.3, 0.0, 0.2]
    spec.stat.extent = 1.6
    spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D, builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER,
                     rgb1=[0.2, 0.3, 0.4], rgb2=[0.1, 0.2, 0.3], width=300, height=300,
                     mark=mujoco.mjtMark.mjMARK_EDGE, markrgb=[0.8, 0.8, 0.8])
    spec.add_material(name="grid", textures=["", "grid"], texrepeat=[5, 5], texuniform=True, reflectance=0.1)
    wb = spec.worldbody
    wb.add_light(name="sun", pos=[0, 0, 2.5], dir=[0, 0, -1], type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL)
    wb.add_geom(name="floor", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[0, 0, 0.05], pos=[0, 0, lay.floor_z],
                material="grid")
    # robot plinth (steel box 0.4 x 0.4 m) and the folding-station table, both top at z = 0
    ph = -lay.floor_z / 2
    wb.add_geom(name="plinth", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.2, 0.2, ph], pos=[0, 0, -ph],
                rgba=[0.25, 0.25, 0.28, 1])
    dx, dy, dz = lay.die_pos
    fold_table_top = dz - lay.die.height
    th = (fold_table_top - lay.floor_z) / 2
    wb.add_geom(name="fold_table", type=mujoco.mjtGeom.mjGEOM_BOX, size=[0.35, 0.175, th],
                pos=[dx, dy, fold_table_top - th], rgba=[0.6, 0.6, 0.62, 1])

    robot = mujoco.MjSpec.from_file(str(robot_xml))
    ee = mujoco.MjSpec.from_file(str(EE_XML))
    station = mujoco.MjSpec.from_file(str(STATION_XML))
    die = die_spec(lay.die)

    frame = wb.add_frame(pos=list(lay.robot_pos))
    spec.attach(robot, prefix="robot/", frame=frame)
    site = spec.site("robot/attachment_site")
    spec.attach(ee, prefix="ee/", site=site)
    sframe = wb.add_frame(pos=list(lay.station_pos), quat=_quat_z(lay.station_yaw))
    spec.attach(station, prefix="station/", frame=sframe)
    dframe = wb.add_frame(pos=list(lay.die_pos), quat=_quat_z(lay.die_yaw))
    spec.attach(die, prefix="die/", frame=dframe)

    cam = camera_from_json(camera_json) if camera_json is not None else None
    if cam is not None:
        c = spec.camera("station/station_camera")
        c.pos = list(cam["pos"])
        c.quat = list(cam["quat"])
        c.fovy = cam["fovy_deg"]
        c.resolution = list(cam["resolution"])
    # keyframe for the whole cell: the robot's home pose
    key = spec.key("robot/home") if hasattr(spec, "key") else None
    if key is not None:
        key.name = "home"
    return spec


def compile_cell(layout: CellLayout | None = None, **kw):
    """Compile :func:`cell_spec`; returns ``(spec, model)``."""
    spec = cell_spec(layout, **kw)
    try:
        model = spec.compile()
    except ValueError as exc:
        raise SimulationError(f"fabrication cell does not compile: {exc}") from None
    return spec, model


def write_cell_scene(path: Path = CELL_SCENE, layout: CellLayout | None = None) -> Path:
    """Write the composed cell as one MJCF file (via a temporary file and rename)."""
    spec, _ = compile_cell(layout)
    xml = spec.to_xml()
    header = ("<!-- Generated by twin.sim.cell (python -m twin.sim.cell): KR 6 R900 sixx + end effector +\n"
              "     tracking station + folding station, composed with MjSpec.attach.  Edit the models\n"
              "     and twin/sim/cell.py, not this file. -->\n")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name("." + path.name + ".tmp")
    tmp.write_text(header + xml)
    tmp.replace(path)
    return path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m twin.sim.cell", description="write scenes/fabrication_cell/scene.xml")
    ap.add_argument("--out", default=str(CELL_SCENE))
    a = ap.parse_args(argv)
    print(write_cell_scene(Path(a.out)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
