"""The canopy demonstrator end to end (slow): ``twin design layout`` then ``twin fab plan``; the
floors checked on what was written: cuts inside the stock outlines, every bolt's holes within
1 mm in 3D, DXF audit clean, every joint bolted."""

import json
import math

import pytest

pytestmark = pytest.mark.slow


def test_canopy_fabrication_floors(tmp_path, capsys):
    pytest.importorskip("twin.design.cli")
    import ezdxf
    from shapely.geometry import Polygon

    from twin.cli import main

    lay = tmp_path / "canopy"
    assert main(["design", "layout", "--scene", "scenes/canopy.toml", "--seed", "0", "--out", str(lay),
                 "--quiet"]) == 0
    if not (lay / "formfound.json").exists():
        pytest.skip("the design engine wrote no formfound.json")
    out = tmp_path / "FAB"
    capsys.readouterr()
    assert main(["fab", "plan", str(lay), "--out", str(out), "--json"]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["out_of_reach"] == {}  # every motion target within the arm (placements searched)
    plan = json.loads((out / "plan.json").read_text())
    asm = json.loads((out / "assembly.json").read_text())
    assert plan["extra"]["unbolted_joints"] == []
    for p in plan["pieces"]:
        assert Polygon(p["stock_outline"]).buffer(1e-3).contains(Polygon(p["cut"]))
        assert not ezdxf.readfile(out / "dxf" / f"{p['piece_id'].replace('#', '_').replace('/', '_')}.dxf"
                                  ).audit().has_errors
    errs = [b["pair_error_mm"] for st in asm["steps"] for j in st["joins"] for b in j["bolts"]]
    assert len(errs) == asm["bolts"] > 0 and max(errs) <= 1.0
    folds = [f for p in plan["pieces"] for f in p["folds"]]
    assert any(f["robot_ok"] for f in folds if not f["joint"])  # the die set makes some robotic
    # the presses: they tile each robot fold, each within the robot's capacity; force_N is the hardest
    cap = plan["robot_push_capacity_N"]
    for f in folds:
        if not f["robot_ok"]:
            assert f["manual_reason"]
            continue
        st = f["strokes"]
        (x0, y0), (x1, y1) = f["line"]
        assert st and st[0]["s0_m"] == 0.0 and abs(st[-1]["s1_m"] - math.hypot(x1 - x0, y1 - y0)) < 1e-6
        assert all(abs(a["s1_m"] - b["s0_m"]) < 1e-12 for a, b in zip(st, st[1:]))
        assert max(x["force_N"] for x in st) == f["force_N"] <= cap
