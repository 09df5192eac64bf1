"""Selection reuses the run's settled form (twin.design.optimize.evaluator.refine_solution with
refine.settled_of): a solution refine_front evaluated on its settled form (a fast run), or a
screened run's candidate evaluated on its settled form in the loop, is not form-found again,
and its selection's files are those of form-finding it again, number for number."""

import json
import shutil
from pathlib import Path

import pytest

from twin.design.optimize.archive import solution_id
from twin.design.optimize.evaluator import SETTLED_SCREENED, refine_solution
from twin.design.optimize.refine import refine_front, settled_of
from twin.records import to_jsonable

ROOT = Path(__file__).resolve().parents[2]
ARCH = str(ROOT / "scenes" / "arch.toml")


def _dir(c) -> Path:
    """A candidate's files in the run (``RUN/solutions/<id>/``, or an earlier same design's)."""
    return Path(c.files["formfound"]).parent


@pytest.fixture(scope="module")
def settled_runs(small_run, screened_run):
    """Per mode, ``(run, archive, [(id, candidate)])``: the fast run's front's best two refined,
    the screened run's candidates the loop evaluated on their settled form."""
    out, a, ev, front = small_run
    refine_front(out, a, ev, front, top=2)
    sout, sa, _, _ = screened_run
    screened = [c for c in sa.candidates() if c.files.get("structure")
                and json.loads(Path(c.files["structure"]).read_text())["form"] == SETTLED_SCREENED]
    assert len(screened) >= 2, "a tiny screened arch run settles candidates"
    return {"fast": (out, a, [(solution_id(c), c) for c in front[:2]]),
            "screen": (sout, sa, [(solution_id(c), c) for c in screened[:2]])}


def _copy(c, dst: Path) -> Path:
    shutil.copytree(_dir(c), dst)
    return dst


def _no_formfinding(monkeypatch):
    import twin.design.formfind.bridge as B
    import twin.design.optimize.evaluator as E

    def boom(*a, **k):
        raise AssertionError("form-found again")

    monkeypatch.setattr(E, "form_find_graph", boom)
    monkeypatch.setattr(B, "form_find_graph", boom)


@pytest.mark.parametrize("mode", ["fast", "screen"])
def test_reused_settled_form_gives_the_files_of_form_finding_again(settled_runs, mode, tmp_path):
    out, a, cands = settled_runs[mode]
    for sid, c in cands:
        kw = settled_of(a, sid, _dir(c))
        assert kw["settled"] == (out / "settled" / sid if mode == "fast" else _dir(c)) and kw["budget"] is None
        again = _copy(c, tmp_path / f"{sid}-again")
        reuse = _copy(c, tmp_path / f"{sid}-reuse")
        ev_again = refine_solution(again, ARCH, seed=0)  # form-found again
        ev_reuse = refine_solution(reuse, ARCH, seed=0, **kw)
        assert ev_again["refined"]["mode"] == "settled" and "support_trend" in ev_again
        assert "panels" in ev_again["structure"]
        st = [json.loads((d / "structure.json").read_text()) for d in (again, reuse)]
        assert st[0] == st[1] and st[1] == to_jsonable(ev_reuse)  # every number identical (NaN: null)
        ff = [json.loads((d / "formfound.json").read_text()) for d in (again, reuse)]
        assert ff[0].pop("seconds") > 0 and ff[1].pop("seconds") > 0  # the one timing field
        assert ff[0] == ff[1]
        assert (again / "formfound.obj").read_bytes() == (reuse / "formfound.obj").read_bytes()
        # the settled form the run stored, and its numbers
        stored = kw["settled"]
        assert ff[1] == {k: v for k, v in json.loads((stored / "formfound.json").read_text()).items() if k != "seconds"}
        assert st[1]["objectives"] == json.loads((stored / "structure.json").read_text())["objectives"]
        if mode == "fast":  # not the loop's fast form
            assert ff[1]["iterations"] > json.loads(Path(c.files["formfound"]).read_text())["iterations"]


@pytest.mark.parametrize("mode", ["fast", "screen"])
def test_the_reuse_path_does_not_form_find(settled_runs, mode, tmp_path, monkeypatch):
    out, a, cands = settled_runs[mode]
    sid, c = cands[0]
    _no_formfinding(monkeypatch)
    ev = refine_solution(_copy(c, tmp_path / "reuse"), ARCH, seed=0, **settled_of(a, sid, _dir(c)))
    assert ev["refined"]["mode"] == "settled" and "support_trend" in ev
    # the patch bites: without the run's settled form, the selection form-finds
    with pytest.raises(AssertionError, match="form-found again"):
        refine_solution(_copy(c, tmp_path / "plain"), ARCH, seed=0)


def test_a_settled_form_it_cannot_vouch_for_is_found_again(settled_runs, tmp_path, monkeypatch):
    out, a, cands = settled_runs["fast"]
    (sid, c), (sid1, c1) = cands
    kw = settled_of(a, sid, _dir(c))
    took = json.loads((kw["settled"] / "formfound.json").read_text())["seconds"]
    other = settled_of(a, sid1, _dir(c1))["settled"]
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
            refine_solution(_copy(c, tmp_path / f"c{k}"), ARCH, seed=0, **extra, **secs)
    assert settled_of(a, "c9999") == {}
    assert settled_of(a, "c9999", _dir(c)) == {}  # a fast run's own files are of the fast form


def test_settled_of_names_only_a_settled_form_that_exists(tmp_path):
    class Meta:  # the archive's meta, as refine_front and twin design run leave it
        def __init__(self, **m):
            self.m = m

        def get_meta(self, key, default=None):
            return self.m.get(key, default)

    refined = {"c0001": {"dir": "/r/settled/c0001", "feasible": True},
               "c0002": {"dir": None, "feasible": False, "reason": "settled evaluation failed: ..."}}
    conf = {"formfind_seconds": 2.0, "formfind": "fast"}
    own = tmp_path / "solutions" / "p0g000i000"
    own.mkdir(parents=True)
    assert settled_of(Meta(refined=refined, evaluator=conf), "c0001", own) == {"settled": Path("/r/settled/c0001"),
                                                                               "budget": 2.0}
    for sid in ("c0002", "c0003"):  # failed, not refined: a fast run's own files are fast
        assert settled_of(Meta(refined=refined, evaluator=conf), sid, own) == {}
    assert settled_of(Meta(evaluator={k: v for k, v in conf.items() if k != "formfind"}), "c0003", own) == {}
    # a screened run: its candidate's own files, where they are of its settled form
    scr = Meta(evaluator={**conf, "formfind": "screen"})
    assert settled_of(scr, "c0001", own) == {}  # no structure.json
    (own / "structure.json").write_text('{"form": "settled (scr')
    assert settled_of(scr, "c0001", own) == {}  # unreadable
    (own / "structure.json").write_text(json.dumps({"form": "fast (screened out)"}))
    assert settled_of(scr, "c0001", own) == {}
    (own / "structure.json").write_text(json.dumps({"form": SETTLED_SCREENED}))
    assert settled_of(scr, "c0001", own) == {"settled": own, "budget": 2.0}
    assert settled_of(scr, "c0001") == {}  # no directory given
    # a settled run: every candidate's own files
    assert settled_of(Meta(evaluator={"formfind": "settled"}), "c0001", own) == {"settled": own, "budget": None}
