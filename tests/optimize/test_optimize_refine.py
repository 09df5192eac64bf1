"""The front refined on its settled form (twin.design.optimize.refine): each refined number is
the settled evaluation of that genome, the archive keeps them, pareto.json and the report
show them beside the loop's, and the fidelity summary is what the rows say."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

from twin.design.optimize.archive import Archive, solution_id
from twin.design.optimize.refine import fidelity, refine_front

ROOT = Path(__file__).resolve().parents[2]
ARCH = str(ROOT / "scenes" / "arch.toml")


def test_refined_numbers_are_the_settled_evaluation_of_the_genome(small_run, tmp_path):
    from twin.design.optimize.evaluator import DesignEvaluator

    out, a, ev, front = small_run
    got = refine_front(out, a, ev, front, top=2)
    assert sorted(got) == sorted(solution_id(c) for c in front[:2])
    ref = DesignEvaluator(ARCH, seed=0, formfind="settled")
    for c in front[:2]:
        r = got[solution_id(c)]
        want = ref(np.asarray(c.genome), tmp_path / solution_id(c))  # evaluated afresh, elsewhere
        assert r["feasible"] == want.feasible
        for k, v in want.objectives.items():
            assert r["objectives"][k] == pytest.approx(v, rel=1e-12)
        d = Path(r["dir"])
        assert d.parent == out / "settled" and (d / "formfound.json").exists()
        fast = json.loads(Path(c.files["formfound"]).read_text())
        settled = json.loads((d / "formfound.json").read_text())
        assert settled["iterations"] > fast["iterations"]  # the settled form, not the loop's
    # kept in the archive (reopened), and not evaluated again
    again = Archive(out / "archive.sqlite", create=False)
    assert again.get_meta("refined") == got
    stamp = {p: p.stat().st_mtime_ns for p in (out / "settled").rglob("structure.json")}
    assert refine_front(out, again, ev, front, top=2) == got
    assert {p: p.stat().st_mtime_ns for p in (out / "settled").rglob("structure.json")} == stamp


def test_pareto_and_report_show_both_and_the_fidelity_is_the_rows(small_run):
    from twin.design.optimize.report import write_report

    out, a, ev, front = small_run
    refine_front(out, a, ev, front, top=2)
    write_report(out, a, ranked=front)
    par = json.loads((out / "pareto.json").read_text())
    with_settled = [s for s in par["solutions"] if "settled" in s]
    refined = {solution_id(c) for c in front[:2]}
    assert with_settled and {s["id"] for s in with_settled} == {s["id"] for s in par["solutions"]} & refined
    assert par["refined"] == fidelity(par["solutions"])
    rel = [abs(s["settled"]["objectives"]["deflection_mm"] - s["objectives"]["deflection_mm"])
           / abs(s["objectives"]["deflection_mm"]) for s in with_settled]
    assert par["refined"]["objectives"]["deflection_mm"]["max_rel"] == pytest.approx(max(rel))
    html = (out / "report.html").read_text()
    assert "deflection_mm settled" in html and "Fidelity: fast and settled forms" in html


def test_fidelity_summary_by_hand():
    rows = [
        {"feasible": True, "objectives": {"d": 10.0, "w": 1.0}, "settled": {"feasible": False, "objectives": {"d": 15.0, "w": 1.0}}},
        {"feasible": True, "objectives": {"d": 4.0, "w": 2.0}, "settled": {"feasible": True, "objectives": {"d": 3.0, "w": 2.2}}},
        {"feasible": False, "objectives": {"d": 8.0, "w": 0.0}, "settled": {"feasible": True, "objectives": {"d": math.inf, "w": 5.0}}},
        {"feasible": True, "objectives": {"d": 1.0, "w": 1.0}, "settled": {"feasible": False, "objectives": None,
                                                                           "reason": "settled evaluation failed"}},
        {"feasible": True, "objectives": {"d": 2.0, "w": 1.0}},  # not refined
    ]
    f = fidelity(rows)
    assert f["refined"] == 4 and f["feasible_fast"] == 3 and f["feasible_settled"] == 2
    assert f["objectives"]["d"] == {"median_rel": pytest.approx(0.375), "max_rel": pytest.approx(0.5)}  # 0.5, 0.25
    assert f["objectives"]["w"] == {"median_rel": pytest.approx(0.05), "max_rel": pytest.approx(0.1)}  # 0, 0.1 (w=0 left out)
    assert fidelity([]) == {"refined": 0, "feasible_fast": 0, "feasible_settled": 0, "objectives": {}}


def test_a_failed_settled_evaluation_is_that_solutions_reason(small_run, tmp_path, monkeypatch):
    import shutil

    from twin.design.optimize import evaluator as E

    out, a, ev, front = small_run
    run2 = tmp_path / "copy"
    shutil.copytree(out, run2)
    b = Archive(run2 / "archive.sqlite", create=False)
    b.set_meta("refined", {})

    def boom(self, x, workdir):
        raise RuntimeError("no form")

    monkeypatch.setattr(E.DesignEvaluator, "__call__", boom)
    got = refine_front(run2, b, ev, front, top=1)
    (r,) = got.values()
    assert not r["feasible"] and r["objectives"] is None and "RuntimeError: no form" in r["reason"]
