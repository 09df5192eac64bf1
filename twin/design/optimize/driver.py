"""The generative loop: a pymoo ``Problem`` over the grouping space, NSGA-II (or another
algorithm) with every candidate archived as it is evaluated, parallel evaluation with
processes or on a Dask cluster, designer preferences, and resume.

Determinism: the algorithm is seeded; each candidate's evaluation depends only on its
genome (the evaluator derives any seed it needs from the genome and the run seed);
results are gathered by index, so the run is the same for any worker count and any
completion order.

Resume: the algorithm is replayed from the same seed; every genome it asks for that the
archive already holds is taken from the archive instead of being evaluated, so a killed
run continues where it stopped.  A *phase* is one algorithm run; continuing with changed
preferences starts a new phase in the same archive whose first population is the best of
the archive under the new preferences (stored in the archive, so that phase too replays).
"""

from __future__ import annotations

import time
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from twin.design.optimize.archive import Archive, Candidate
from twin.errors import EvaluationError

__all__ = ["Evaluator", "Preferences", "RunConfig", "run", "pareto", "FAIL"]

#: objective/constraint value given to the algorithm for a failed evaluation
FAIL = 1e30

ALGORITHMS = ("nsga2", "rnsga2", "nsga3", "moead")


class Evaluator(Protocol):
    """What the loop evaluates; must be picklable (it runs in worker processes).

    Attributes:
        objectives: names of the minimised objectives.
        constraints: names of the constraints (``<= 0`` satisfied).
        xl, xu: (d,) bounds of the decision vector.
    """

    objectives: tuple[str, ...]
    constraints: tuple[str, ...]
    xl: np.ndarray
    xu: np.ndarray

    def __call__(self, x: np.ndarray, workdir: Path) -> Candidate: ...


@dataclass
class Preferences:
    """The designer's preferences.

    Attributes:
        weights: objective name → weight (relative importance; R-NSGA-II's weighted
            distance to the reference points).
        ref_points: reference points (objective name → aspired value); the search
            concentrates near them (R-NSGA-II, Deb & Sundar 2006).
        roi: region of interest, objective name → ``[lo, hi]``; solutions outside are
            penalised as constraint violations.
        epsilon: R-NSGA-II niche size in normalised objective space.
    """

    weights: dict[str, float] = field(default_factory=dict)
    ref_points: list[dict[str, float]] = field(default_factory=list)
    roi: dict[str, list[float]] = field(default_factory=dict)
    epsilon: float = 0.05

    def active(self) -> bool:
        return bool(self.weights or self.ref_points or self.roi)


@dataclass
class RunConfig:
    pop: int = 48
    gen: int = 20
    seed: int = 0
    algorithm: str = "nsga2"
    preferences: Preferences = field(default_factory=Preferences)

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict[str, Any]) -> "RunConfig":
        d = dict(d)
        d["preferences"] = Preferences(**d.get("preferences", {}))
        return cls(**d)


def _make_algorithm(cfg: RunConfig, objectives: tuple[str, ...], sampling=None, ideal=None):
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.operators.sampling.rnd import FloatRandomSampling

    sampling = FloatRandomSampling() if sampling is None else sampling
    prefs = cfg.preferences
    name = cfg.algorithm
    if name not in ALGORITHMS:
        raise EvaluationError(f"unknown algorithm {name!r}; valid: {', '.join(ALGORITHMS)}")
    if name == "nsga2" and (prefs.ref_points or prefs.weights):
        name = "rnsga2"
    if name == "nsga2":
        return NSGA2(pop_size=cfg.pop, sampling=sampling, eliminate_duplicates=True)
    if name == "rnsga2":
        from pymoo.algorithms.moo.rnsga2 import RNSGA2

        refs = prefs.ref_points or [{k: (ideal or {}).get(k, 0.0) for k in objectives}]
        R = np.array([[r.get(k, (ideal or {}).get(k, 0.0)) for k in objectives] for r in refs], float)
        w = np.array([prefs.weights.get(k, 1.0) for k in objectives], float)
        w = w / w.sum()
        return RNSGA2(ref_points=R, pop_size=cfg.pop, epsilon=prefs.epsilon, weights=w,
                      normalization="front", sampling=sampling, eliminate_duplicates=True)
    if name == "nsga3":
        from pymoo.algorithms.moo.nsga3 import NSGA3
        from pymoo.util.ref_dirs import get_reference_directions

        dirs = get_reference_directions("energy", len(objectives), cfg.pop, seed=cfg.seed)
        return NSGA3(ref_dirs=dirs, pop_size=cfg.pop, sampling=sampling)
    from pymoo.algorithms.moo.moead import MOEAD
    from pymoo.util.ref_dirs import get_reference_directions

    dirs = get_reference_directions("energy", len(objectives), cfg.pop, seed=cfg.seed)
    return MOEAD(ref_dirs=dirs, n_neighbors=min(15, cfg.pop - 1), sampling=sampling)


class _Pool:
    """Evaluation backend: in-process, a process pool, or a Dask cluster."""

    def __init__(self, evaluator: Evaluator, workers: int, scheduler: str | None):
        self.evaluator = evaluator
        self.client = None
        self.pool = None
        if scheduler:
            try:
                from dask.distributed import Client

                self.client = Client(scheduler, timeout="5s")
            except (OSError, TimeoutError) as exc:
                raise EvaluationError(f"cannot reach the Dask scheduler at {scheduler}: {exc}") from None
            self.remote_eval = self.client.scatter(evaluator, broadcast=True)
        elif workers > 1:
            import multiprocessing as mp

            self.pool = ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("spawn"),
                                            initializer=_init_worker, initargs=(evaluator,))

    def submit(self, x: np.ndarray, workdir: Path):
        if self.client is not None:
            return self.client.submit(_safe_eval, self.remote_eval, x, workdir, pure=False)
        if self.pool is not None:
            return self.pool.submit(_safe_eval, self.evaluator, x, workdir)
        return _Done(_safe_eval(self.evaluator, x, workdir))

    def wait_any(self, futures):
        if self.client is not None:
            from dask.distributed import wait as dwait

            res = dwait(futures, return_when="FIRST_COMPLETED")
            return res.done
        if self.pool is not None:
            done, _ = wait(futures, return_when=FIRST_COMPLETED)
            return done
        return set(futures)

    def close(self):
        if self.pool is not None:
            self.pool.shutdown(cancel_futures=True)
        if self.client is not None:
            self.client.close()


class _Done:
    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


def _init_worker(evaluator: Evaluator) -> None:
    """A worker's set-up when it starts (the evaluator's ``context()``, if it has one: scene,
    stock, tables), so it runs beside the others' and not inside a candidate's time.  A
    failure here is left for the candidates to meet and record."""
    setup = getattr(evaluator, "context", None)
    if setup is not None:
        try:
            setup()
        except Exception:  # noqa: BLE001 - each candidate then fails with this reason
            pass


def _safe_eval(evaluator: Evaluator, x: np.ndarray, workdir: Path) -> Candidate:
    """Evaluate; a failure becomes an infeasible candidate with its reason, never a crash."""
    t0 = time.perf_counter()
    try:
        cand = evaluator(np.asarray(x, float), workdir)
    except Exception as exc:  # noqa: BLE001 - any failure of one candidate is recorded, the run goes on
        cand = Candidate(
            genome=[float(v) for v in x],
            objectives={k: float("inf") for k in evaluator.objectives},
            constraints={k: float("inf") for k in evaluator.constraints},
            feasible=False,
            reason=f"{type(exc).__name__}: {exc}",
        )
    cand.seconds = time.perf_counter() - t0
    return cand


def _make_problem(evaluator: Evaluator, batch_eval, roi: dict[str, list[float]]):
    """A pymoo problem over the evaluator's decision space (vectorised ``_evaluate``).

    The constraints are the evaluator's, plus one per region-of-interest bound
    (``max(lo - f, f - hi) <= 0``), which is how a region of interest steers the search.
    """
    from pymoo.core.problem import Problem

    n_con = len(evaluator.constraints) + len(roi)

    class TwinProblem(Problem):
        def __init__(self):
            super().__init__(n_var=len(evaluator.xl), n_obj=len(evaluator.objectives),
                             n_ieq_constr=n_con, xl=evaluator.xl, xu=evaluator.xu)

        def _evaluate(self, X, out, *args, **kwargs):
            cands = batch_eval(X)
            out["F"] = np.array([[_num(c.objectives.get(k)) for k in evaluator.objectives] for c in cands])
            if n_con:
                G = [[_num(c.constraints.get(k)) for k in evaluator.constraints]
                     + [_num(max(lo - c.objectives.get(k, np.inf), c.objectives.get(k, np.inf) - hi))
                        for k, (lo, hi) in roi.items()] for c in cands]
                out["G"] = np.array(G, float)

    return TwinProblem()


def _num(v) -> float:
    return FAIL if v is None or not np.isfinite(v) else float(v)


def run(evaluator: Evaluator, out: Path, cfg: RunConfig | None = None, workers: int = 1,
        scheduler: str | None = None, resume: bool = False, new_preferences: Preferences | None = None,
        on_generation=None) -> Archive:
    """Run (or resume, or continue with new preferences) the generative loop.

    Args:
        evaluator: what each candidate is evaluated with.
        out: run directory; ``out/archive.sqlite`` is the archive, ``out/solutions/<n>/``
            each candidate's working directory.
        cfg: run configuration (required for a new run; read from the archive on resume).
        workers: parallel evaluation processes (1: in-process).
        scheduler: ``tcp://HOST:PORT`` of a Dask scheduler (overrides ``workers``).
        resume: continue the archive's last phase.
        new_preferences: start a new phase with these preferences, seeded from the archive.
        on_generation: callback ``(gen, n_gen, n_evaluated)`` after every generation.
    Returns:
        the archive.
    """
    from pymoo.core.evaluator import Evaluator as PymooEvaluator
    from pymoo.core.population import Population

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    archive = Archive(out / "archive.sqlite", create=not resume and new_preferences is None)
    phases = archive.get_meta("phases", [])
    if resume or new_preferences is not None:
        if not phases:
            raise EvaluationError(f"{out}: the archive holds no run to resume")
        names = archive.get_meta("objectives")
        if list(names) != list(evaluator.objectives):
            raise EvaluationError(f"{out}: archive objectives {names} differ from the evaluator's {list(evaluator.objectives)}")
    if new_preferences is not None:
        base = RunConfig.from_dict(phases[-1]["config"])
        base.preferences = new_preferences
        base.seed = base.seed + len(phases)
        X0 = _seed_population(archive, evaluator, base)
        phases.append({"config": base.to_dict(), "initial": X0.tolist()})
        archive.set_meta("phases", phases)
    elif not resume:
        if cfg is None:
            raise EvaluationError("a new run needs a RunConfig")
        if phases:
            raise EvaluationError(f"{out}: an archive already exists; use resume")
        archive.set_meta("objectives", list(evaluator.objectives))
        archive.set_meta("constraints", list(evaluator.constraints))
        phases = [{"config": cfg.to_dict(), "initial": None}]
        archive.set_meta("phases", phases)
    phase_no = len(phases) - 1
    phase = phases[-1]
    cfg = RunConfig.from_dict(phase["config"])
    roi = cfg.preferences.roi
    pool = _Pool(evaluator, workers, scheduler)
    gen_box = {"gen": 0}

    def batch_eval(X: np.ndarray) -> list[Candidate]:
        results: list[Candidate | None] = [None] * len(X)
        pending = {}
        for i, x in enumerate(X):
            hit = archive.lookup(x)
            if hit is not None:
                results[i] = hit
            else:
                wd = out / "solutions" / f"p{phase_no}g{gen_box['gen']:03d}i{i:03d}"
                pending[pool.submit(x, wd)] = i
        while pending:
            for fut in pool.wait_any(list(pending)):
                i = pending.pop(fut)
                try:
                    cand = fut.result()
                except Exception as exc:  # noqa: BLE001 - a dead worker fails its candidate only
                    cand = Candidate([float(v) for v in X[i]], {k: float("inf") for k in evaluator.objectives},
                                     {k: float("inf") for k in evaluator.constraints}, False, f"worker failed: {exc}")
                cand.gen, cand.idx = gen_box["gen"], i
                results[i] = archive.add(cand)
        return results  # type: ignore[return-value]

    problem = _make_problem(evaluator, batch_eval, roi)
    sampling = None
    if phase.get("initial"):
        sampling = Population.new(X=np.array(phase["initial"], float))
    ideal = _ideal(archive, evaluator) if cfg.preferences.active() else None
    algorithm = _make_algorithm(cfg, evaluator.objectives, sampling=sampling, ideal=ideal)
    algorithm.setup(problem, termination=("n_gen", cfg.gen), seed=cfg.seed, verbose=False)
    peval = PymooEvaluator()
    try:
        while algorithm.has_next():
            pop = algorithm.ask()
            peval.eval(problem, pop)
            algorithm.tell(infills=pop)
            gen_box["gen"] += 1
            if on_generation is not None:
                on_generation(gen_box["gen"], cfg.gen, len(archive))
    finally:
        pool.close()
    archive.set_meta(f"phase{phase_no}_done", True)
    return archive


def _ideal(archive: Archive, evaluator: Evaluator) -> dict[str, float]:
    feas = [c for c in archive.candidates() if c.feasible]
    if not feas:
        return {k: 0.0 for k in evaluator.objectives}
    return {k: min(c.objectives[k] for c in feas) for k in evaluator.objectives}


def _seed_population(archive: Archive, evaluator: Evaluator, cfg: RunConfig) -> np.ndarray:
    """The first population of a new phase: the best archive members under ``cfg``'s preferences."""
    ranked = pareto(archive, evaluator.objectives, preferences=cfg.preferences, all_ranks=True)
    X = [c.genome for c in ranked][: cfg.pop]
    rng = np.random.default_rng(cfg.seed)
    while len(X) < cfg.pop:
        X.append(list(rng.uniform(evaluator.xl, evaluator.xu)))
    return np.array(X, float)


def pareto(archive: Archive, objectives: tuple[str, ...] | list[str] | None = None,
           preferences: Preferences | None = None, all_ranks: bool = False,
           candidates: list[Candidate] | None = None) -> list[Candidate]:
    """Feasible candidates ranked: non-dominated fronts, then (within a front) preference
    distance when preferences are given, else crowding distance (most spread first).
    With a region of interest, candidates inside it rank before all others.

    Returns only the first front (of the region of interest, if any) unless ``all_ranks``.
    ``candidates``: the archive's rows if the caller has read them already.
    """
    objectives = list(objectives or archive.get_meta("objectives"))
    feas = [c for c in (archive.candidates() if candidates is None else candidates) if c.feasible]
    roi = preferences.roi if preferences is not None else {}

    def inside(c: Candidate) -> bool:
        return all(lo <= c.objectives.get(k, np.inf) <= hi for k, (lo, hi) in roi.items())

    groups = [[c for c in feas if inside(c)], [c for c in feas if not inside(c)]] if roi else [feas]
    out: list[Candidate] = []
    for group in groups:
        ranked = _rank(group, objectives, preferences, all_ranks)
        out.extend(ranked)
        if out and not all_ranks:
            break
    return out


def _rank(feas: list[Candidate], objectives: list[str], preferences: Preferences | None,
          all_ranks: bool) -> list[Candidate]:
    from pymoo.operators.survival.rank_and_crowding.metrics import calc_crowding_distance
    from pymoo.util.nds.non_dominated_sorting import NonDominatedSorting

    if not feas:
        return []
    # candidates whose objectives coincide (different genomes, same design) count once
    seen: set[tuple] = set()
    uniq = []
    for c in feas:
        key = tuple(round(float(c.objectives[k]), 9) for k in objectives)
        if key not in seen:
            seen.add(key)
            uniq.append(c)
    feas = uniq
    F = np.array([[c.objectives[k] for k in objectives] for c in feas], float)
    fronts = NonDominatedSorting().do(F)
    lo, hi = F.min(axis=0), F.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    out: list[Candidate] = []
    for front in fronts:
        front = np.asarray(front)
        if preferences is not None and (preferences.weights or preferences.ref_points):
            w = np.array([preferences.weights.get(k, 1.0) for k in objectives], float)
            Fn = (F[front] - lo) / span
            if preferences.ref_points:
                R = (np.array([[r.get(k, lo[j]) for j, k in enumerate(objectives)] for r in preferences.ref_points]) - lo) / span
                key = np.min(np.sqrt((((Fn[:, None, :] - R[None]) ** 2) * w).sum(-1)), axis=1)
            else:
                key = (Fn * w).sum(axis=1)
            order = np.argsort(key, kind="stable")
        else:
            cd = calc_crowding_distance(F[front]) if len(front) > 2 else np.full(len(front), np.inf)
            order = np.argsort(-cd, kind="stable")
        out.extend(feas[i] for i in front[order])
        if not all_ranks:
            break
    return out
