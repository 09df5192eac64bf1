"""``twin fab bend`` and ``twin fab springback add`` end to end."""

import json
import math

import pytest

from twin.cli import main
from twin.fab.bending import stroke_for_angle
from twin.fab.force import bending_force
from twin.fab.tooling import make_tooling
from twin.stock.materials import get_material


def test_bend_json(capsys):
    rc = main(["fab", "bend", "--metal", "stainless_steel", "--thickness", "0.001", "--angle-deg", "90",
               "--length", "0.2", "--die-v", "0.008", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    for k in ("stroke_m", "loaded_angle_deg", "springback_deg", "inside_radius_m", "force_N", "robot_ok"):
        assert k in out
    ss = get_material("stainless_steel")
    tool = make_tooling(die_v=0.008)
    assert out["loaded_angle_deg"] - out["springback_deg"] == pytest.approx(90.0, abs=1e-6)
    assert out["stroke_m"] == pytest.approx(stroke_for_angle(math.radians(out["loaded_angle_deg"]), ss, 0.001, tool))
    # 200 mm is longer than the 120 mm punch blade: two presses of 100 mm, the force per press
    assert [s["contact_m"] for s in out["strokes"]] == pytest.approx([0.1, 0.1])
    assert out["force_N"] == pytest.approx(bending_force(ss, 0.001, 0.1, 0.008))
    assert out["force_N"] == pytest.approx(8395.625)
    assert out["fold_force_N"] == pytest.approx(bending_force(ss, 0.001, 0.2, 0.008))
    assert "> robot capacity" in out["manual_reason"]
    assert out["robot_ok"] is False
    assert out["inside_radius_m"] == pytest.approx(0.0016)


def test_bend_robot_ok_with_capacity(capsys):
    rc = main(["fab", "bend", "--metal", "aluminium", "--thickness", "0.0005", "--angle-deg", "45",
               "--length", "0.05", "--robot-capacity", "1000", "--json"])
    assert rc == 0
    assert json.loads(capsys.readouterr().out)["robot_ok"] is True


@pytest.mark.parametrize("argv, needle", [
    (["--metal", "steel", "--thickness", "0.001", "--angle-deg", "90", "--length", "0.2"], "unknown metal 'steel'"),
    (["--metal", "copper", "--thickness", "1.5", "--angle-deg", "90", "--length", "0.2"], "millimetres given as metres"),
    (["--metal", "copper", "--thickness", "0.001", "--angle-deg", "175", "--length", "0.2"], "out of range"),
    (["--metal", "copper", "--thickness", "0.001", "--angle-deg", "x", "--length", "0.2"], "'x' is not a number"),
    (["--metal", "copper", "--thickness", "-1", "--angle-deg", "90", "--length", "0.2"], "must be > 0"),
    (["--metal", "copper", "--thickness", "0.001", "--angle-deg", "90"], "required: --length"),
    (["--metal", "copper", "--thickness", "0.001", "--angle-deg", "90", "--length", "0.2", "--nope"], "unrecognized"),
    (["--metal", "copper", "--thickness", "0.001", "--angle-deg", "90", "--length", "0.2", "--die-v", "0.003"],
     "out of range for die opening V = 3 mm"),
])
def test_bend_bad_args_one_line_exit_2(capsys, argv, needle):
    try:
        rc = main(["fab", "bend", *argv])
    except SystemExit as exc:
        rc = exc.code
    assert rc == 2
    cap = capsys.readouterr()
    assert cap.out == ""
    lines = cap.err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("twin: error:")
    assert needle in lines[0]


def test_springback_add(tmp_path, capsys):
    table = tmp_path / "sb.json"
    for angle in ("85", "40"):
        rc = main(["fab", "springback", "add", str(table), "--metal", "copper", "--thickness", "0.001",
                   "--stroke", "0.008" if angle == "85" else "0.0035", "--measured-angle-deg", angle])
        assert rc == 0
    data = json.loads(table.read_text())
    assert len(data["entries"]) == 2 and all(e["springback_deg"] > 0 for e in data["entries"])
    # an impossible measurement leaves the file unchanged
    before = table.read_text()
    rc = main(["fab", "springback", "add", str(table), "--metal", "copper", "--thickness", "0.001",
               "--stroke", "0.003", "--measured-angle-deg", "120"])
    assert rc == 2 and table.read_text() == before
    # the table is used by bend
    capsys.readouterr()
    rc = main(["fab", "bend", "--metal", "copper", "--thickness", "0.001", "--angle-deg", "85", "--length", "0.1",
               "--springback-table", str(table), "--die-v", "0.02", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert out["stroke_m"] == pytest.approx(0.008, rel=1e-6)


def test_krl_from_motion_plan(tmp_path, capsys):
    import dataclasses

    from fabfixtures import sample_piece

    from twin.fab.krl import generate_krl
    from twin.fab.motion import motion_plan_for_piece
    from twin.records import write_json_atomic

    mp = motion_plan_for_piece(sample_piece(), 2680.0)
    path = write_json_atomic(tmp_path / "mp.json", mp.to_dict())
    assert main(["fab", "krl", str(path), "--out", str(tmp_path / "krl")]) == 0
    src, dat = generate_krl(mp)
    assert (tmp_path / "krl" / "P001.src").read_text() == src and (tmp_path / "krl" / "P001.dat").read_text() == dat
    bad = tmp_path / "bad.json"
    bad.write_text(json.dumps(dataclasses.replace(mp, name="9x").to_dict()))
    capsys.readouterr()
    assert main(["fab", "krl", str(bad), "--out", str(tmp_path / "k2")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "not a KRL identifier" in err[0]
    assert not (tmp_path / "k2").exists() or not list((tmp_path / "k2").iterdir())
