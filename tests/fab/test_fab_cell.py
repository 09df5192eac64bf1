"""The cell geometry has one place (scenes/fabrication_cell/cell.toml + the end effector model),
read by fab's robot programs and by the MuJoCo cell alike."""

import math

import pytest

from twin.errors import ConfigError
from twin.records.cell import CELL_TOML, CellGeometry, cell_geometry, load_cell, punch_blade_length


def test_fab_frames_come_from_the_cell_file():
    from twin.fab.motion import DEFAULT_CELL, quat_axis
    from twin.fab.robot import R_DIE_M

    g = load_cell()
    assert DEFAULT_CELL.tracking.position == pytest.approx(g.station_position)
    assert DEFAULT_CELL.tracking.quat_wxyz == pytest.approx(quat_axis("z", g.station_yaw))
    assert DEFAULT_CELL.folding.position == pytest.approx(g.die_position)
    assert R_DIE_M == pytest.approx(math.hypot(g.die_position[0], g.die_position[1]))
    assert DEFAULT_CELL.die_length == g.die_length and DEFAULT_CELL.table == g.station_table


def test_sim_layout_reads_the_same_file():
    sim_cell = pytest.importorskip("twin.sim.cell")
    lay = sim_cell.CellLayout()
    g = cell_geometry()
    assert lay.station_pos == g.station_position and lay.die_pos == g.die_position
    assert lay.station_yaw == g.station_yaw and lay.die_yaw == g.die_yaw and lay.robot_pos == g.robot_base
    assert lay.die.length == g.die_length


@pytest.mark.mujoco
def test_punch_blade_length_is_the_compiled_models_edge():
    mujoco = pytest.importorskip("mujoco")
    from twin.records.cell import END_EFFECTOR_XML

    m = mujoco.MjModel.from_xml_path(str(END_EFFECTOR_XML))
    g = m.geom("punch_tip")
    # a capsule's half length is size[1]: the blade edge is twice that
    assert punch_blade_length() == pytest.approx(2 * g.size[1], rel=1e-9)
    assert cell_geometry().punch_blade_m == pytest.approx(2 * g.size[1])


@pytest.mark.mujoco
def test_station_table_is_the_compiled_models_top():
    mujoco = pytest.importorskip("mujoco")
    from twin.records.cell import STATION_XML, station_table

    m = mujoco.MjModel.from_xml_path(str(STATION_XML))
    g = m.geom("table_top")
    x0, y0, x1, y1 = station_table()
    assert (x1 - x0, y1 - y0) == pytest.approx((2 * g.size[0], 2 * g.size[1]))
    assert ((x0 + x1) / 2, (y0 + y1) / 2) == pytest.approx((g.pos[0], g.pos[1]))


def test_round_trip_and_bad_files(tmp_path):
    g = cell_geometry()
    assert CellGeometry.from_dict(g.to_dict()) == g
    bad = tmp_path / "cell.toml"
    bad.write_text(CELL_TOML.read_text().replace("die_position = [-0.05, -0.62, 0.06]", "die_position = [1, 2]"))
    with pytest.raises(ConfigError, match=r"folding_station.*die_position.*three numbers"):
        load_cell(bad)
    bad.write_text("[robot]\nbase_position = [0, 0, 0]\nfloor_z = -0.75\n")
    with pytest.raises(ConfigError, match=r"no \[tracking_station\]"):
        load_cell(bad)
    xml = tmp_path / "ee.xml"
    xml.write_text("<mujoco><worldbody><geom name='x'/></worldbody></mujoco>")
    with pytest.raises(ConfigError, match="punch_tip"):
        punch_blade_length(xml)
