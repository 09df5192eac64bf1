"""``twin design run/resume/show/select`` and ``twin evaluate`` end to end on the arch (tiny run)."""

import json
from pathlib import Path

import pytest

from twin.cli import main

ROOT = Path(__file__).resolve().parents[2]
ARCH = str(ROOT / "scenes" / "arch.toml")


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("run") / "arch"
    rc = main(["design", "run", "--scene", ARCH, "--pop", "6", "--gen", "2", "--seed", "1", "--workers", "1",
               "--formfind-seconds", "2", "--formfind", "fast", "--out", str(out)])
    assert rc == 0
    return out


def test_run_writes_archive_pareto_solutions_and_report(tiny_run):
    par = json.loads((tiny_run / "pareto.json").read_text())
    assert par["objectives"] == ["deflection_mm", "waste_m2", "fab_time_h", "deviation_mm"]
    assert par["evaluated"] >= 6
    assert par["solutions"], "a tiny arch run has feasible solutions"
    sol = par["solutions"][0]
    d = Path(sol["dir"])
    for f in ("layout.json", "formfound.json", "structure.json", "meshgraph.json", "formfound.obj", "layout.png"):
        assert (d / f).exists()
    # mesh files and pictures are written for the reported solutions only, JSON for all
    reported = {Path(s["dir"]) for s in par["solutions"][:5]}
    others = [p for p in (tiny_run / "solutions").iterdir() if p not in reported and (p / "formfound.json").exists()]
    assert all(not (p / "formfound.obj").exists() and not (p / "layout.png").exists() for p in others)
    st = json.loads((d / "structure.json").read_text())
    assert st["objectives"] == pytest.approx(sol["objectives"])
    html = (tiny_run / "report.html").read_text()
    assert html.count("data:image/png;base64,") >= 3 and "Pareto front" in html
    # the front's best (up to --refine's default 8) evaluated again on their settled form
    from twin.design.optimize.refine import DEFAULT_TOP

    n = min(DEFAULT_TOP, len(par["solutions"]))
    assert all("settled" in s for s in par["solutions"][:n]) and not any("settled" in s for s in par["solutions"][n:])
    assert par["refined"]["refined"] == n and "deflection_mm settled" in html


def test_show_select_and_evaluate(tiny_run, tmp_path, capsys, db_url):
    assert main(["design", "show", str(tiny_run), "--json", "--top", "2"]) == 0
    shown = json.loads(capsys.readouterr().out)
    best = shown["solutions"][0]["id"]
    # select into an inventory that holds the arch stock: the solution's pieces get reserved
    from twin.stock.inventory import Inventory
    from twin.stock.synth import synthesize

    with Inventory.open(db_url) as inv:
        inv.add_pieces(synthesize("arch-60", 0))
    sel = tmp_path / "sel"
    assert main(["design", "select", str(tiny_run), best, "--out", str(sel), "--db", db_url]) == 0
    info = json.loads((sel / "selection.json").read_text())
    with Inventory.open(db_url) as inv:
        states = {inv.get(p).state.value for p in info["pieces"]}
    assert states == {"reserved"}
    # the selection was refined (form-found again to the settled state) and re-evaluated,
    # or keeps the loop's form with the reason the refinement failed
    refined = json.loads((sel / "structure.json").read_text())
    assert refined["refined"]["mode"] == "settled" or "failed" in refined["refined"]["reason"]
    if refined["refined"]["mode"] == "settled" and shown["solutions"][0].get("settled", {}).get("objectives"):
        # the selection's refinement and the front's are the same settled evaluation
        assert refined["objectives"]["deflection_mm"] == pytest.approx(
            shown["solutions"][0]["settled"]["objectives"]["deflection_mm"], rel=1e-9)
    capsys.readouterr()
    assert main(["evaluate", str(sel), "--scene", ARCH]) == 0
    ev = json.loads(capsys.readouterr().out)
    assert ev["deflection_mm"] == pytest.approx(refined["objectives"]["deflection_mm"], rel=1e-6)


def test_unknown_solution_and_foreign_archive_are_one_line_errors(tiny_run, tmp_path, capsys):
    assert main(["design", "select", str(tiny_run), "c9999", "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "c9999" in err and "valid ids" in err and not (tmp_path / "x").exists()
    (tmp_path / "bad").mkdir()
    (tmp_path / "bad" / "archive.sqlite").write_text("garbage")
    assert main(["design", "show", str(tmp_path / "bad")]) == 2
    assert "not a twin archive" in capsys.readouterr().err


def test_show_prints_the_settled_column(tiny_run, capsys):
    assert main(["design", "show", str(tiny_run)]) == 0
    text = capsys.readouterr().out
    assert "deflection_mm settled" in text and "off the settled one by a median" in text


def test_a_screened_run_needs_no_refinement(tmp_path, capsys, db_url, monkeypatch):
    """``--formfind screen``: every candidate's structure.json names its form, the front is of
    settled forms (nothing to refine, and selecting one does not form-find it again), and a run
    made before modes resumes as fast."""
    out = tmp_path / "r"
    assert main(["design", "run", "--scene", ARCH, "--pop", "6", "--gen", "1", "--seed", "1", "--workers", "1",
                 "--formfind", "screen", "--out", str(out)]) == 0
    par = json.loads((out / "pareto.json").read_text())
    forms = {json.loads(p.read_text()).get("form") for p in (out / "solutions").glob("*/structure.json")}
    assert forms and forms <= {"settled (screened)", "fast (screened out)"}
    assert "refined" not in par and not (out / "settled").exists()
    for s in par["solutions"]:
        assert json.loads((Path(s["dir"]) / "structure.json").read_text())["form"] == "settled (screened)"
    import twin.design.optimize.evaluator as E
    from twin.stock.inventory import Inventory
    from twin.stock.synth import synthesize

    with Inventory.open(db_url) as inv:
        inv.add_pieces(synthesize("arch-60", 0))
    best = par["solutions"][0]
    with monkeypatch.context() as m:
        m.setattr(E, "form_find_graph", lambda *a, **k: pytest.fail("form-found again"))
        assert main(["design", "select", str(out), best["id"], "--out", str(tmp_path / "sel"), "--db", db_url]) == 0
    refined = json.loads((tmp_path / "sel" / "structure.json").read_text())
    assert refined["refined"]["mode"] == "settled" and "support_trend" in refined
    assert refined["objectives"] == json.loads((Path(best["dir"]) / "structure.json").read_text())["objectives"]
    from twin.design.optimize.archive import Archive
    from twin.design.optimize.cli import _evaluator_from

    a = Archive(out / "archive.sqlite", create=False)
    conf = a.get_meta("evaluator")
    assert conf["formfind"] == "screen" and _evaluator_from(out)[1].formfind == "screen"
    a.set_meta("evaluator", {k: v for k, v in conf.items() if k != "formfind"})  # as a session-2 run wrote it
    assert _evaluator_from(out)[1].formfind == "fast"
    # a run made before twist folds (session 5 and earlier) resumes without them; this one has the default
    from twin.records import GroupingParams

    assert conf["twist_fold"] == GroupingParams.twist_fold > 0 and _evaluator_from(out)[1].twist_fold == conf["twist_fold"]
    a.set_meta("evaluator", {k: v for k, v in conf.items() if k != "twist_fold"})
    assert _evaluator_from(out)[1].twist_fold == 0.0


def test_bad_refine_count_is_a_one_line_error(tmp_path, capsys):
    rc = main(["design", "run", "--scene", ARCH, "--pop", "4", "--gen", "1", "--refine", "-1", "--out", str(tmp_path / "r")])
    assert rc == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--refine -1" in err and not (tmp_path / "r").exists()


def test_bad_preference_names_the_objectives(tmp_path, capsys):
    rc = main(["design", "run", "--scene", ARCH, "--pop", "4", "--gen", "1", "--weights", "beauty=1",
               "--out", str(tmp_path / "r")])
    assert rc == 2
    assert "beauty" in capsys.readouterr().err
