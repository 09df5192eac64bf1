"""The ``calibrate`` and ``sim`` stages of ``twin demo`` (quick): a calibration table made before
``fab`` (which compensates with it) and a rehearsed piece."""

from __future__ import annotations

import json

import pytest

pytestmark = [pytest.mark.mujoco, pytest.mark.render]


def test_calibrate_runs_before_fab_in_the_demo():
    from twin.demo import STAGES

    names = [n for n, _ in STAGES]
    assert names.index("calibrate") < names.index("fab") < names.index("sim")


def test_calibrate_and_sim_stages_quick(tmp_path):
    from twin.demo import DemoContext
    from twin.fab.springback import SpringbackTable
    from twin.sim import calibrate_demo, demo

    ctx = DemoContext(out=tmp_path, db=str(tmp_path / "twin.db"), quick=True)
    calibrate_demo.run(ctx)
    res = ctx.results["calibrate"]
    assert res["calibrated_cases"] == 2 and res["max_abs_verify_error_deg"] <= 0.5
    table = SpringbackTable.load(ctx.state["sim"]["springback"])
    assert len(table.entries) == 2 and abs(table.tooling.die_v - 0.04) < 1e-12  # on U40
    demo.run(ctx)  # no fab stage: the bundled two-piece plan
    reh = json.loads(ctx.state["sim"]["rehearsal"].read_text())
    assert reh["pieces"][0]["verdict"] == "ok", reh["pieces"][0]["reasons"]
    assert all((tmp_path / "sim" / "REH" / p).exists() for p in reh["pieces"][0]["pictures"])


def test_fab_stage_compensates_with_the_calibrated_table(tmp_path):
    pytest.importorskip("twin.design.formfind.solve")
    from twin.demo import DemoContext
    from twin.fab import demo as fab_demo
    from twin.sim import calibrate_demo

    ctx = DemoContext(out=tmp_path, db=str(tmp_path / "twin.db"), quick=True)
    calibrate_demo.run(ctx)
    fab_demo.run(ctx)
    path = str(ctx.state["sim"]["springback"])
    folds = [f for p in ctx.state["fab"]["plan"].pieces for f in p.folds]
    # the calibrated metals' folds compensate with the table's entries; the others fall back
    cal = [f for p in ctx.state["fab"]["plan"].pieces for f in p.folds if p.metal in ("aluminium", "stainless_steel")]
    assert folds and cal and all(f.springback_table == path for f in cal)
