"""Selection reuses the front's refinement (twin.design.optimize.evaluator.refine_solution with
refine.settled_of): a solution refine_front evaluated on its settled form is not form-found
again, and its selection's files are those of form-finding it again, number for number."""

import json
import shutil
from pathlib import Path

import pytest

from twin.design.optimize.archive import solution_id
from twin.design.optimize.evaluator import refine_solution
from twin.design.optimize.refine import refine_front, settled_of
from twin.records import to_jsonable

ROOT = Path(__file__).resolve().parents[2]
ARCH = str(ROOT / "scenes" / "arch.toml")


@pytest.fixture(scope="module")
def refined_run(tmp_path_factory):
    """A tiny fast arch run whose first two candidates with files were refined: ``(run, archive, [ids])``."""
    from twin.design.optimize.driver import RunConfig, run
    from twin.design.optimize.evaluator import DesignEvaluator

    out = tmp_path_factory.mktemp("reuse") / "arch"
    ev = DesignEvaluator(ARCH, seed=0, formfind="fast")  # only a fast run's front is refined
    a = run(ev, out, RunConfig(pop=4, gen=1, seed=0), workers=1)
    a.set_meta("evaluator", {"scene_path": ARCH, "stock": None, "seed": 0, "formfind_seconds": None, "formfind": "fast"})
    cands = [c for c in a.candidates() if c.files.get("formfound")][:2]
    assert len(cands) == 2, "a tiny arch run form-finds candidates"
    refine_front(out, a, ev, cands, top=2)
    return out, a, [solution_id(c) for c in cands], cands


def _copy(c, dst: Path) -> Path:
    shutil.copytree(Path(c.files["formfound"]).parent, dst)
    return dst


def _no_formfinding(monkeypatch):
    import twin.design.formfind.bridge as B
    import twin.design.optimize.evaluator as E

    def boom(*a, **k):
        raise AssertionError("form-found again")

    monkeypatch.setattr(E, "form_find_graph", boom)
    monkeypatch.setattr(B, "form_find_graph", boom)


def test_reused_settled_form_gives_the_files_of_form_finding_again(refined_run, tmp_path):
    out, a, sids, cands = refined_run
    for sid, c in zip(sids, cands):
        kw = settled_of(a, sid)
        assert kw["settled"].parent == out / "settled" and kw["budget"] is None
        again = _copy(c, tmp_path / f"{sid}-again")
        reuse = _copy(c, tmp_path / f"{sid}-reuse")
        ev_again = refine_solution(again, ARCH, seed=0)  # today's path: form-found again
        ev_reuse = refine_solution(reuse, ARCH, seed=0, **kw)
        assert ev_again["refined"]["mode"] == "settled" and "support_trend" in ev_again
        assert "panels" in ev_again["structure"]
        st = [json.loads((d / "structure.json").read_text()) for d in (again, reuse)]
        assert st[0] == st[1] and st[1] == to_jsonable(ev_reuse)  # every number identical (NaN: null)
        ff = [json.loads((d / "formfound.json").read_text()) for d in (again, reuse)]
        assert ff[0].pop("seconds") > 0 and ff[1].pop("seconds") > 0  # the one timing field
        assert ff[0] == ff[1]
        assert (again / "formfound.obj").read_bytes() == (reuse / "formfound.obj").read_bytes()
        # the settled form, not the loop's fast one, and what the front's refinement stored
        fast = json.loads(Path(c.files["formfound"]).read_text())
        assert ff[1]["iterations"] > fast["iterations"]
        assert st[1]["objectives"] == a.get_meta("refined")[sid]["objectives"]


def test_the_reuse_path_does_not_form_find(refined_run, tmp_path, monkeypatch):
    out, a, sids, cands = refined_run
    _no_formfinding(monkeypatch)
    ev = refine_solution(_copy(cands[0], tmp_path / "reuse"), ARCH, seed=0, **settled_of(a, sids[0]))
    assert ev["refined"]["mode"] == "settled" and "support_trend" in ev
    # the patch bites: without the front's settled form, the selection form-finds
    with pytest.raises(AssertionError, match="form-found again"):
        refine_solution(_copy(cands[0], tmp_path / "plain"), ARCH, seed=0)


def test_a_settled_form_it_cannot_vouch_for_is_found_again(refined_run, tmp_path, monkeypatch):
    out, a, sids, cands = refined_run
    kw = settled_of(a, sids[0])
    took = json.loads((kw["settled"] / "formfound.json").read_text())["seconds"]
    other = settled_of(a, sids[1])["settled"]
    assert (other / "meshgraph.json").read_bytes() != (kw["settled"] / "meshgraph.json").read_bytes()
    broken = tmp_path / "broken"
    shutil.copytree(kw["settled"], broken)
    (broken / "formfound.json").write_text('{"schema": "twin.formfound/1", "resid')
    _no_formfinding(monkeypatch)
    bad = [
        {**kw, "settled": broken},  # an unreadable record
        {**kw, "budget": took * 0.999},  # its clock may have stopped it
        {**kw, "settled": other},  # another design's form (another mesh graph)
        {**kw, "settled": tmp_path / "gone"},
        {**kw, "budget": None},  # refine_solution's own budget: form-found again past it
    ]
    for k, extra in enumerate(bad):
        secs = {"max_seconds": took * 0.999} if k == len(bad) - 1 else {}
        with pytest.raises(AssertionError, match="form-found again"):
            refine_solution(_copy(cands[0], tmp_path / f"c{k}"), ARCH, seed=0, **extra, **secs)
    assert settled_of(a, "c9999") == {}


def test_settled_of_names_only_a_settled_evaluation_that_exists():
    class Meta:  # the archive's meta, as refine_front and twin design run leave it
        def __init__(self, **m):
            self.m = m

        def get_meta(self, key, default=None):
            return self.m.get(key, default)

    refined = {"c0001": {"dir": "/r/settled/c0001", "feasible": True},
               "c0002": {"dir": None, "feasible": False, "reason": "settled evaluation failed: ..."}}
    conf = {"formfind_seconds": 2.0}
    assert settled_of(Meta(refined=refined, evaluator=conf), "c0001") == {"settled": Path("/r/settled/c0001"),
                                                                          "budget": 2.0}
    assert settled_of(Meta(refined=refined, evaluator=conf), "c0002") == {}
    assert settled_of(Meta(refined=refined, evaluator=conf), "c0003") == {}
    assert settled_of(Meta(), "c0001") == {}  # a screened or settled run: nothing refined
