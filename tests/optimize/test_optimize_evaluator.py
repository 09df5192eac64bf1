"""The loop's evaluator: one DesignInputs chain, per-process caches that change no result,
fast candidate files."""

import json
from pathlib import Path

import numpy as np
import pytest

from twin.design.cli import DesignInputs
from twin.design.genome import N_GENES, decode
from twin.design.grouping import group
from twin.design.meshgraph import build_mesh_graph
from twin.design.scene import load_scene
from twin.errors import ConfigError, TwinError
from twin.records import write_json_atomic
from twin.stock.synth import synthesize

ROOT = Path(__file__).resolve().parents[2]
ARCH = ROOT / "scenes" / "arch.toml"


def test_design_inputs_classify_once_and_give_the_direct_chain(monkeypatch):
    import twin.stock.classify as cl

    calls = []
    real = cl.classify_many
    monkeypatch.setattr(cl, "classify_many", lambda pieces, *a, **k: calls.append(len(pieces)) or real(pieces, *a, **k))
    inp = DesignInputs(ARCH)
    assert inp.spec == "arch-60" and len(inp.pieces) == 60 and not calls  # lazy
    rng = np.random.default_rng(4)
    made = []
    for _ in range(6):
        params = decode(rng.random(N_GENES), inp.pieces, seed=0)
        try:
            made.append((params, *inp.layout(params)))
        except TwinError:
            continue
    assert len(made) >= 2 and len(calls) == 1  # classified once, on first use
    pieces = synthesize("arch-60", 0)
    sc = load_scene(ARCH)
    for params, layout, graph in made:
        # the chain written out by hand (the grouping classifies a bare stock itself)
        ref = group(sc, pieces, None, params)
        assert layout.strips == ref.strips and layout.cost == pytest.approx(ref.cost, abs=1e-12)
        assert graph == build_mesh_graph(ref, sc, {p.id: p.outline for p in pieces})


def test_a_scene_without_stock_is_refused_naming_it(tmp_path):
    text = "\n".join(line for line in ARCH.read_text().splitlines() if not line.startswith("stock"))
    p = tmp_path / "nostock.toml"
    p.write_text(text)
    with pytest.raises(ConfigError, match="nostock.toml.*names no stock"):
        DesignInputs(p)


def _evaluate_all(ev, X, root):
    out = []
    for i, x in enumerate(X):
        try:
            c = ev(x, root / f"c{i}")
            out.append((c.feasible, c.objectives, c.constraints, c.reason))
        except TwinError as exc:
            out.append(f"{type(exc).__name__}: {exc}")
    return out


def _clear_caches():
    import twin.design.genome as gm
    import twin.design.meshgraph as mg
    from twin.design.optimize import evaluator as E

    E._CACHE.clear(), E._SEEN.clear(), mg._SURF.clear(), gm._KEYS.clear()


def test_evaluator_results_do_not_depend_on_the_caches(tmp_path):
    """Cold (every per-process table rebuilt) and warm evaluations of the same genomes agree
    exactly, in a fresh run directory each time (no repeated-design index to find)."""
    from twin.design.optimize import evaluator as E

    ev = E.DesignEvaluator(str(ARCH), seed=0, formfind_seconds=30.0)
    X = np.random.default_rng(7).random((2, N_GENES))
    _clear_caches()
    first = _evaluate_all(ev, X, tmp_path / "a")
    assert any(not isinstance(r, str) for r in first)
    E._SEEN.clear()
    assert _evaluate_all(ev, X, tmp_path / "b") == first  # tables kept
    _clear_caches()
    assert _evaluate_all(ev, X, tmp_path / "c") == first  # rebuilt
    d = next(p for p in (tmp_path / "c").iterdir() if p.name != ".designs")
    assert {f.name for f in d.iterdir()} == {"layout.json", "meshgraph.json", "formfound.json",
                                             "structure.json", "params.json"}


def test_a_repeated_design_is_evaluated_once_per_run(tmp_path):
    """Two genomes that give the same layout: the second takes the first's result and files
    (in this process, and in another worker through the run's index), and evaluating the
    design afresh gives the same numbers."""
    from twin.design.optimize import evaluator as E

    ev = E.DesignEvaluator(str(ARCH), seed=0, formfind_seconds=30.0)
    rng = np.random.default_rng(11)
    for _ in range(16):
        x = rng.random(N_GENES)
        try:
            a = ev(x, tmp_path / "run" / "c0")
            break
        except TwinError:
            continue
    else:
        pytest.fail("no arch genome the grouping could fill")
    y = x.copy()
    y[0] += 1e-12  # another genome, the same design (width tolerance changes by 4e-14 m)
    b = ev(y, tmp_path / "run" / "c1")
    assert b.genome != a.genome and b.objectives == a.objectives and b.constraints == a.constraints
    assert b.files == a.files and not (tmp_path / "run" / "c1").exists()
    assert b.seconds < a.seconds
    E._SEEN.clear()  # another worker: it finds the design in the run's index
    y[0] += 1e-12
    c = ev(y, tmp_path / "run" / "c2")
    assert c.files == a.files and c.objectives == a.objectives
    fresh = ev(y, tmp_path / "other" / "c0")  # another run directory: evaluated again, same numbers
    assert fresh.files["structure"] != a.files["structure"] and fresh.objectives == a.objectives


def test_write_json_fast_matches_the_careful_writer(tmp_path):
    from twin.design.optimize.evaluator import write_json_fast

    data = {"a": [1.5, 2, {"b": "c"}], "t": (0.1, 0.2), "x": 1e-300}
    write_json_fast(tmp_path / "f.json", data)
    write_json_atomic(tmp_path / "s.json", data)
    assert json.loads((tmp_path / "f.json").read_text()) == json.loads((tmp_path / "s.json").read_text())
    assert not list(tmp_path.glob(".*tmp"))
    # NaN and numpy integers are not JSON-clean: the careful writer's conversion applies
    write_json_fast(tmp_path / "n.json", {"v": float("nan"), "i": np.int64(3), "arr": np.arange(2)})
    assert json.loads((tmp_path / "n.json").read_text()) == {"v": None, "i": 3, "arr": [0, 1]}


def test_settled_mode_evaluates_the_settled_form(tmp_path):
    """``formfind="settled"``: the candidate's structure is the FE of the form at the goals'
    equilibrium (the one refinement and fabrication use), not of the fast mode's first form
    that meets the thresholds; an unknown mode is refused naming it."""
    from twin.design.evaluate import evaluate
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.optimize import evaluator as E

    with pytest.raises(ConfigError, match="'relaxed' is not one of fast, settled, screen"):
        E.DesignEvaluator(str(ARCH), formfind="relaxed")
    ev = E.DesignEvaluator(str(ARCH), seed=0, formfind="settled")
    fast = E.DesignEvaluator(str(ARCH), seed=0, formfind="fast")
    inp, limit = ev.context()
    x = np.full(N_GENES, 0.5)
    c = ev(x, tmp_path / "settled" / "c0")
    f = fast(x, tmp_path / "fast" / "c0")
    rec_s = json.loads(Path(c.files["formfound"]).read_text())
    rec_f = json.loads(Path(f.files["formfound"]).read_text())
    assert rec_s["iterations"] > rec_f["iterations"]
    layout, graph = inp.layout(decode(x, inp.pieces, seed=0, base=E._NO_SPLITS))
    ff, _ = form_find_graph(graph, inp.scene, mode="settled", max_iter=3000)
    want = evaluate(inp.scene, inp.by_id, layout, ff, limit=limit, supports=list(ff.supports) or list(ff.anchors))
    assert c.objectives["deflection_mm"] == pytest.approx(want["objectives"]["deflection_mm"], rel=1e-12)


def test_screen_mode_settles_what_comes_near_feasible(tmp_path, monkeypatch):
    """``formfind="screen"``: a candidate within SCREEN_MARGIN of feasible on its fast form
    gets the settled form's evaluation (the same numbers as the settled mode's), one further
    off keeps the fast evaluation; structure.json says which."""
    from twin.design.optimize import evaluator as E

    x = np.full(N_GENES, 0.5)
    fast = E.DesignEvaluator(str(ARCH), seed=0, formfind="fast")(x, tmp_path / "fast" / "c0")
    settled = E.DesignEvaluator(str(ARCH), seed=0, formfind="settled")(x, tmp_path / "settled" / "c0")
    assert max(fast.constraints.values()) <= E.SCREEN_MARGIN  # this genome comes near feasible
    scr = E.DesignEvaluator(str(ARCH), seed=0, formfind="screen")
    a = scr(x, tmp_path / "screen" / "c0")
    assert a.objectives == pytest.approx(settled.objectives, rel=1e-12) and a.feasible == settled.feasible
    assert json.loads(Path(a.files["structure"]).read_text())["form"] == "settled (screened)"
    assert a.objectives != pytest.approx(fast.objectives, rel=1e-6)  # the forms differ, so the check bites
    monkeypatch.setattr(E, "SCREEN_MARGIN", -10.0)  # nothing is near enough now
    b = scr(x, tmp_path / "screen2" / "c0")
    assert b.objectives == pytest.approx(fast.objectives, rel=1e-12)
    assert json.loads(Path(b.files["structure"]).read_text())["form"] == "fast (screened out)"


def test_twist_folds_reach_every_candidate(tmp_path):
    """``DesignEvaluator(twist_fold=...)`` gives each candidate's grouping parameters the
    threshold (by default the grouping's, 5 mm): the same genome's design has the same
    placements and more folds than with 0, its files say so; a negative threshold is refused
    naming the value."""
    from twin.design.optimize import evaluator as E
    from twin.records import GroupingParams, read_json

    x = np.full(N_GENES, 0.5)
    assert E.DesignEvaluator(str(ARCH)).twist_fold == GroupingParams.twist_fold == 0.005
    plain = E.DesignEvaluator(str(ARCH), seed=0, formfind="fast", twist_fold=0.0)(x, tmp_path / "a")
    twisted = E.DesignEvaluator(str(ARCH), seed=0, formfind="fast")(x, tmp_path / "b")
    g0, g1 = (read_json(Path(c.files["meshgraph"])) for c in (plain, twisted))
    assert len(g1["fold_edges"]) > len(g0["fold_edges"]) and g1["pieces"] == g0["pieces"]
    assert read_json(Path(twisted.files["params"]))["twist_fold"] == 0.005
    s0, s1 = (read_json(Path(c.files["structure"]))["similarity"]["shell_area_ratio"] for c in (plain, twisted))
    assert s1 >= s0
    with pytest.raises(ConfigError, match="twist fold -0.1"):
        E.DesignEvaluator(str(ARCH), twist_fold=-0.1)
