"""The real evaluator of the generative loop: genome → grouping → mesh graph →
form-finding → structure and metrics, with each candidate's files in its directory.

A :class:`DesignEvaluator` is picklable (it carries paths and numbers only) and loads the
scene and stock lazily once per worker process (:func:`inputs_for`: the stock classified,
the surface tables of the mesh graph and of form-finding built).  A candidate the stock
cannot fill, whose form-finding fails or whose shell cannot be analysed is an infeasible
candidate with the reason; the run goes on.

Per candidate ``RUN/solutions/<id>/`` gets compact JSON: ``layout.json``, ``meshgraph.json``,
``formfound.json``, ``structure.json`` (the evaluation), ``params.json`` (the decoded
grouping parameters); ``formfound.obj`` and pictures are written for the reported solutions
only.  A design met again (another genome, the same layout) is not evaluated again: it
takes the first's result and files (see :meth:`DesignEvaluator._seen`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from twin.design.evaluate import CONSTRAINTS, OBJECTIVES, deflection_limit, evaluate
from twin.design.formfind.bridge import form_find_graph
from twin.design.genome import N_GENES, decode
from twin.design.optimize.archive import Candidate
from twin.records import write_json_atomic
from twin.records._base import compact_json
from twin.records.design import GroupingParams

#: The loop's grouping parameters without station splits (see ``DesignEvaluator.splits``).
_NO_SPLITS = GroupingParams(split_at=())

__all__ = ["DesignEvaluator", "supports_of", "inputs_for", "form_and_evaluate", "refine_solution", "write_json_fast",
           "write_candidate_files", "design_key", "FORMFIND_MODES", "EVALUATION_MODES", "SCREEN_MARGIN", "SETTLED_SCREENED",
           "REFINE_SECONDS"]

#: per process: (scene path, stock, seed) → (DesignInputs, deflection limit)
_CACHE: dict[tuple, tuple] = {}
#: per process: (run's solutions dir, evaluator settings, design key) → its result
#: (``{"files", "ev"}`` or ``{"reason"}``)
_SEEN: dict[tuple, dict] = {}


def write_json_fast(path: Path, data) -> Path:
    """Compact JSON via a temporary file and rename, with the C encoder: about 3× faster
    than :func:`twin.records.write_json_atomic` on a record's ``to_dict()`` (which is
    already JSON types).  Anything that is not JSON-clean (NaN, numpy integers) goes
    through the records' conversion (NaN → null), as there."""
    return _write_text(path, _dumps(data))


def supports_of(graph, scene) -> list[int]:
    """Form-found vertex indices on the supports: the fixed and the sliding anchors."""
    from twin.design.formfind.bridge import model_from_graph

    model, _ = model_from_graph(graph, scene)
    return sorted(set(np.asarray(model.anchors).tolist()) | set(model.slides))


def inputs_for(scene_path: str, stock: str | None = None, seed: int = 0):
    """``(DesignInputs, deflection limit m)``, built once per process: scene, stock and its
    classification, and the per-surface tables (mesh graph grid, form-finding's tabulated
    closest point) warmed, so no candidate pays for them."""
    key = (str(scene_path), stock, seed)
    hit = _CACHE.get(key)
    if hit is None:
        from twin.design.cli import DesignInputs
        from twin.design.formfind.bridge import surface_query
        from twin.design.meshgraph import _surface_of

        inp = DesignInputs(scene_path, stock, seed)
        inp.classifications  # noqa: B018 - classify now, once
        _surface_of(inp.scene)
        surface_query(inp.scene)
        _warm_formfinding(inp)
        hit = _CACHE[key] = (inp, deflection_limit(inp.scene))
    return hit


def _warm_formfinding(inp) -> None:
    """Form-find the scene's default layout for a few iterations, so that form-finding's
    compiled kernels are compiled (cold cache: ~13 s) or loaded before any candidate's time
    budget runs: else a worker's first candidate would stop short of its form, and differ
    from the same genome evaluated later."""
    from twin.errors import TwinError
    from twin.records import GroupingParams

    try:
        _, graph = inp.layout(GroupingParams())
        form_find_graph(graph, inp.scene, mode="fast", max_iter=10)
    except TwinError:  # a stock that cannot fill the default layout: the first candidate compiles
        pass


#: the form-finding modes' iteration caps
FORMFIND_MODES = {"fast": 600, "settled": 3000}
#: the loop's evaluation modes: one of the form-finding modes, or ``"screen"`` (fast, then
#: settled for the candidates that come near feasible, see :data:`SCREEN_MARGIN`)
EVALUATION_MODES = ("fast", "settled", "screen")
#: ``"screen"`` evaluates a candidate again on its settled form when no constraint of its fast
#: evaluation is violated by more than this (constraints are ``<= 0`` when met; 0.5: the
#: deflection up to 1.5× its limit, no cut outside its stock).  The fast form's deflection is
#: off the settled one's both ways (BENCHMARKS.md "Loop fidelity"), so the margin reaches
#: into the fast-infeasible candidates too.
SCREEN_MARGIN = 0.5
#: a screened candidate's ``structure.json`` ``"form"`` when its files are of its settled form
SETTLED_SCREENED = "settled (screened)"


@dataclass
class DesignEvaluator:
    """Evaluates genomes on one scene and stock.

    Attributes:
        scene_path: scene TOML; stock: stock file, inventory or preset (default: the scene's).
        seed: run seed (grouping tie-breaks).
        formfind_seconds: wall-clock budget of a candidate's form-finding (s); ``None``
            (default): the iteration cap alone (600 fast-mode iterations, ~1 s), so a
            candidate's result does not depend on the machine's load (a wall-clock stop
            made the same genome end differently on a busy machine).
        formfind: ``"screen"`` (default: fast, then settled for every candidate within
            :data:`SCREEN_MARGIN` of feasible, whose evaluation is then the settled one),
            ``"fast"`` (stop once the thresholds hold, ~0.1 s per canopy candidate) or
            ``"settled"`` (to the goals' equilibrium, ~0.5 s).  The fast form is less relaxed,
            and the FE deflection moves with it: on 12 steep canopy genomes a median 36 %
            (up to 5×) off the settled form's (BENCHMARKS.md "Loop fidelity"), so
            ``"settled"`` and ``"screen"`` rank the structure on the form that would be
            built.  On a 48 × 20 canopy run at the end of session 4: screen 3 min 30 s, 149
            feasible; fast 3 min 27 s, 94 feasible on their fast forms (of the best 8, 7 on
            their settled forms; 1 on an earlier tree); settled 3 min 48 s, 238, but ~0.5 s
            per candidate, over issue 5's 0.25 s median (screen keeps the fast median).  A
            screened candidate's ``structure.json`` says which form it is of (``"form"``).
        splits: let the grouping split a corrugation's lane count at a station
            (``GroupingParams.split_at``, on in ``twin design layout``).  Off by default in
            the loop: on the canopy it costs ~10–50 ms per candidate (tried on every genome
            that no whole-length lane count fills) and rescued 2 of 24 random genomes,
            neither of which form-found inside the fast budget (BENCHMARKS.md).
        twist_fold: every candidate's ``GroupingParams.twist_fold`` (m; default the grouping's,
            5 mm; 0: none): a diagonal fold in each face its placement warps beyond it, so
            that the form keeps its shell (the canopy's contracts to ~0.70 without;
            BENCHMARKS.md "how much of the shell the form keeps").
        write_files: write each candidate's layout/meshgraph/formfound/structure/params
            JSON (compact); pictures and ``formfound.obj`` are written for the reported
            solutions only (:func:`twin.design.optimize.report.write_report`).
    """

    scene_path: str
    stock: str | None = None
    seed: int = 0
    formfind_seconds: float | None = None
    formfind: str = "screen"
    splits: bool = False
    twist_fold: float = GroupingParams.twist_fold
    write_files: bool = True
    objectives: tuple[str, ...] = OBJECTIVES
    constraints: tuple[str, ...] = CONSTRAINTS
    xl: np.ndarray = field(default_factory=lambda: np.zeros(N_GENES))
    xu: np.ndarray = field(default_factory=lambda: np.ones(N_GENES))

    def __post_init__(self) -> None:
        from twin.errors import ConfigError

        if self.formfind not in EVALUATION_MODES:
            raise ConfigError(f"form-finding mode {self.formfind!r} is not one of {', '.join(EVALUATION_MODES)}")
        if not (isinstance(self.twist_fold, (int, float)) and self.twist_fold >= 0):
            raise ConfigError(f"twist fold {self.twist_fold!r} m: must be >= 0 (0 for none)")

    def context(self):
        """``(DesignInputs, deflection limit)`` of this process (built on first use)."""
        return inputs_for(self.scene_path, self.stock, self.seed)

    def __call__(self, x: np.ndarray, workdir: Path) -> Candidate:
        inp, limit = self.context()
        base = replace(GroupingParams() if self.splits else _NO_SPLITS, twist_fold=float(self.twist_fold))
        params = decode(x, inp.pieces, seed=self.seed, base=base)
        t0 = time.perf_counter()
        layout, graph = inp.layout(params)
        graph_json = compact_json(graph)
        key = design_key(graph_json, layout.unused)
        seen = self._seen(key, Path(workdir))
        if seen is not None:  # the same design as an earlier candidate: its result, no physics again
            return self._candidate(x, seen, time.perf_counter() - t0)
        try:
            ff, ev = self._evaluate(inp, limit, layout, graph, "settled" if self.formfind == "settled" else "fast")
            if self.formfind == "screen" and max(ev["constraints"].values(), default=0.0) <= SCREEN_MARGIN:
                ff, ev = self._evaluate(inp, limit, layout, graph, "settled")
                ev["form"] = SETTLED_SCREENED
            elif self.formfind == "screen":
                ev["form"] = "fast (screened out)"
        except Exception as exc:  # recorded for the design's repeats, then handled as any failure
            self._remember(key, Path(workdir), {"reason": f"{type(exc).__name__}: {exc}"})
            raise
        t2 = time.perf_counter()
        files = write_candidate_files(Path(workdir), layout, graph_json, ff, ev, params) if self.write_files else {}
        self._remember(key, Path(workdir), {"files": files, "ev": ev})
        return self._candidate(x, {"files": files, "ev": ev}, t2 - t0)

    def _evaluate(self, inp, limit, layout, graph, mode: str):
        """``(FormFound, evaluation)`` of a layout on its ``mode`` form."""
        return form_and_evaluate(inp, layout, graph, mode, max_seconds=self.formfind_seconds, limit=limit)

    def _candidate(self, x, res: dict, seconds: float) -> Candidate:
        genome = [float(v) for v in x]
        if "reason" in res:  # what _safe_eval makes of the failure
            return Candidate(genome, {k: float("inf") for k in self.objectives},
                             {k: float("inf") for k in self.constraints}, False, reason=res["reason"], seconds=seconds)
        ev = res["ev"]
        return Candidate(genome=genome, objectives=dict(ev["objectives"]), constraints=dict(ev["constraints"]),
                         feasible=bool(ev["feasible"]), files=dict(res["files"]),
                         reason="" if ev["feasible"] else "constraints: " + ", ".join(
                             k for k, v in ev["constraints"].items() if v > 0),
                         seconds=seconds)

    # -- repeated designs -------------------------------------------------------------
    # Different genomes often give the same layout (the grouping is discrete), and
    # form-finding and FE are deterministic functions of the mesh graph, so a design is
    # evaluated once per run: this process remembers it, and other workers find it in
    # ``<solutions>/.designs/<key>.json`` (written after the design's files).
    def _memo_key(self, key: str, workdir: Path) -> tuple:
        return (str(workdir.parent), self.scene_path, self.stock, self.seed, self.formfind_seconds, self.formfind, key)

    def _seen(self, key: str, workdir: Path) -> dict | None:
        hit = _SEEN.get(self._memo_key(key, workdir))
        if hit is None and self.write_files:
            p = self._index(key, workdir)
            if p.exists():
                import json

                try:
                    hit = json.loads(p.read_text())
                    if "files" in hit:
                        hit["ev"] = json.loads(Path(hit["files"]["structure"]).read_text())
                except (OSError, ValueError, KeyError):
                    return None
        if hit is not None and "files" in hit and not all(Path(f).exists() for f in hit["files"].values()):
            return None
        return hit

    def _remember(self, key: str, workdir: Path, res: dict) -> None:
        if len(_SEEN) > 4096:
            _SEEN.clear()
        _SEEN[self._memo_key(key, workdir)] = res
        if self.write_files:
            write_json_fast(self._index(key, workdir), {k: v for k, v in res.items() if k != "ev"})

    def _index(self, key: str, workdir: Path) -> Path:
        """The run's on-disk entry for a design (per form-finding mode: a fast result is no settled one)."""
        return workdir.parent / ".designs" / (f"{key}.json" if self.formfind == "fast" else f"{key}.{self.formfind}.json")


def form_and_evaluate(inp, layout, graph, mode: str = "settled", ff=None, max_seconds: float | None = None,
                      limit=None, **kw) -> tuple:
    """``(FormFound, evaluation)`` of a layout on its ``mode`` form: the loop's candidates,
    :func:`~.refine.refine_front`'s settled forms and :func:`refine_solution` all go through here.

    Args:
        inp: :class:`twin.design.cli.DesignInputs` (scene, stock by id).
        layout, graph: the candidate's :class:`~twin.records.design.Layout` and mesh graph.
        mode: form-finding mode, a key of :data:`FORMFIND_MODES` (its iteration cap).
        ff: a :class:`~twin.records.formfind.FormFound` of this graph in ``mode`` found before
            (read back from its ``formfound.json``): evaluated as it is, not form-found again.
        max_seconds: form-finding's wall-clock budget (s; ``None``: the iteration cap alone).
        limit: precomputed deflection limit (:func:`~twin.design.evaluate.deflection_limit`).
        kw: more of :func:`~twin.design.evaluate.evaluate`'s options (``trend``, ``panels``).
    """
    if ff is None:
        ff, _ = form_find_graph(graph, inp.scene, mode=mode, max_iter=FORMFIND_MODES[mode], max_seconds=max_seconds)
    return ff, evaluate(inp.scene, inp.by_id, layout, ff, limit=limit, supports=list(ff.supports) or list(ff.anchors),
                        **kw)


def write_candidate_files(wd: Path, layout, graph_json: str, ff, ev: dict, params) -> dict[str, str]:
    """A candidate's compact JSON files in ``wd``: ``layout``, ``meshgraph`` (its text,
    :func:`twin.records.compact_json` of the graph), ``formfound``, ``structure`` (the
    evaluation) and ``params``; returns name → path.  The records go through
    :func:`twin.records.compact_json` (the same text as their ``to_dict()``, ~3× faster)."""
    texts = {"layout": compact_json(layout), "meshgraph": graph_json,
             "formfound": compact_json(ff, bare=("pieces",)), "structure": _dumps(ev),
             "params": compact_json(params)}
    return {k: str(_write_text(wd / f"{k}.json", t)) for k, t in texts.items()}


def design_key(graph_json: str, unused) -> str:
    """What a candidate's evaluation depends on beyond the scene and stock: its mesh graph
    (JSON text; it fixes the form-finding) and the unused stock (waste)."""
    import hashlib

    return hashlib.sha1((graph_json + "\n" + ",".join(sorted(unused))).encode()).hexdigest()


def _dumps(data) -> str:
    """Compact JSON text (C encoder); what is not JSON-clean goes through the records' conversion."""
    import json

    try:
        return json.dumps(data, separators=(",", ":"), allow_nan=False)
    except (TypeError, ValueError):
        from twin.records import to_jsonable

        return json.dumps(to_jsonable(data), separators=(",", ":"))


def _write_text(path: Path, text: str) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(text + "\n")
    tmp.replace(path)
    return path


#: :func:`refine_solution`'s wall-clock budget of the settled form-finding (s)
REFINE_SECONDS = 20.0


def refine_solution(sol_dir: Path, scene_path: str, stock: str | None = None, seed: int = 0,
                    max_seconds: float = REFINE_SECONDS, settled: Path | None = None,
                    budget: float | None = None) -> dict:
    """The refinement step after selection: the chosen candidate on its settled form,
    re-evaluated with the local panel check and the support trend (corrugation depth and
    sheet stiffness against the distance from the support,
    :func:`twin.design.metrics.support_trend`), rewriting its ``formfound.json``/``.obj`` and
    ``structure.json`` (each via a temporary file and rename).  Returns the new evaluation.

    The settled form is taken from ``settled`` when that holds one of the same design (the
    run's settled form of it, found by :func:`~.refine.settled_of`: a fast run's
    :func:`~.refine.refine_front` ``RUN/settled/<id>/``, a screened or settled run's
    ``RUN/solutions/<id>/``; the same ``meshgraph.json``) that no clock stopped: it took
    less than ``budget`` (the wall-clock budget it was form-found with; ``None``: none) and
    than ``max_seconds``.  Else the candidate is form-found again in the settled mode (the
    same iteration cap, :data:`FORMFIND_MODES`, ``max_seconds`` of wall clock).  Either way
    the numbers are the same: form-finding is deterministic without a clock, and the
    evaluation runs on the form alone.  Taking it halves the step (CPU, median of a tiny
    run's refined solutions: canopy 0.80 → 0.40 s, arch 0.22 → 0.13 s; a screened run's
    settled candidates: canopy 0.80-1.06 → 0.42-0.59 s, arch 0.12-0.20 → 0.09-0.14 s; what is
    left is the inputs, the evaluation with its panel check, and the writes).  A settled form-finding or
    evaluation that fails keeps the loop's form and says why (``structure.json``'s ``refined``).
    """
    from twin.design.cli import DesignInputs
    from twin.errors import TwinError
    from twin.records import read_json
    from twin.records.design import Layout, MeshGraph

    sol_dir = Path(sol_dir)
    inp = DesignInputs(scene_path, stock, seed)
    layout = Layout.from_dict(read_json(sol_dir / "layout.json"))
    graph = MeshGraph.from_dict(read_json(sol_dir / "meshgraph.json"))
    found = _settled_form(sol_dir, settled, budget, max_seconds)
    try:
        ff, ev = form_and_evaluate(inp, layout, graph, "settled", ff=found, max_seconds=max_seconds, trend=True, panels=True)
    except TwinError as exc:  # keep the loop's (fast) form, and say why
        ev = read_json(sol_dir / "structure.json")
        ev["refined"] = {"mode": "fast", "reason": f"settled form-finding failed: {exc}"}
        write_json_atomic(sol_dir / "structure.json", ev)
        return ev
    ev["refined"] = {"mode": "settled", "converged": ff.converged, "iterations": ff.iterations}
    write_json_atomic(sol_dir / "formfound.json", ff.to_dict())
    ff.write_obj(sol_dir / "formfound.obj")
    write_json_atomic(sol_dir / "structure.json", ev)
    return ev


def _settled_form(sol_dir: Path, settled: Path | None, budget: float | None, max_seconds: float):
    """The FormFound record in ``settled/formfound.json`` when :func:`refine_solution` may take
    it for ``sol_dir``'s design (see there), else ``None``."""
    if settled is None:
        return None
    from twin.errors import RecordError
    from twin.records import read_json
    from twin.records.formfind import FormFound

    settled = Path(settled)
    try:
        if (settled / "meshgraph.json").read_bytes() != (sol_dir / "meshgraph.json").read_bytes():
            return None
        ff = FormFound.from_dict(read_json(settled / "formfound.json"))
    except (OSError, RecordError):  # gone or unreadable: form-find again
        return None
    return ff if ff.seconds < min(max_seconds, float("inf") if budget is None else budget) else None
