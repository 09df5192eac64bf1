"""The front refined: the loop's best candidates evaluated again on their settled form.

The loop evaluates every candidate on its *fast* form: form-finding stops as soon as the
residual thresholds hold (~0.1 s per canopy candidate).  The FE deflection moves with how
relaxed the form is: on 12 steep canopy genomes it was a median 36 % (up to 5×) off the
deflection of the form at the goals' equilibrium (BENCHMARKS.md "Loop fidelity").  So the
solutions the designer chooses among are evaluated once more, on the *settled* form, the one
that selection, fabrication and the twin use (:data:`~.evaluator.FORMFIND_MODES`, ~0.5 s
each): :func:`refine_front`.

Where things go: ``RUN/settled/<solution id>/`` gets the candidate's files from the settled
evaluation.  The archive's meta ``refined`` keeps, per solution id, ``{"objectives",
"constraints", "feasible", "reason", "dir"}``.  :func:`~.report.write_pareto` puts them
beside the loop's numbers (``"settled"`` per solution) together with :func:`fidelity`, which
says how far the fast numbers were off.  The search itself, and the front's membership and
order, stay the loop's.  Selecting a refined solution (``twin design select``, the demo) takes
its settled form from there instead of form-finding it again, and so does selecting a
screened or settled run's candidate from its own files where those are of its settled form
(:func:`settled_of`, :func:`~.evaluator.refine_solution`).
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

import numpy as np

from twin.design.optimize.archive import Archive, Candidate, solution_id
from twin.design.optimize.evaluator import SETTLED_SCREENED

__all__ = ["refine_front", "refines", "settled_of", "fidelity", "DEFAULT_TOP"]

#: how many of the ranked front :func:`refine_front` evaluates again by default
#: (``twin design run --refine N``): ~0.5 s each on the canopy
DEFAULT_TOP = 8


def refines(evaluator) -> bool:
    """Whether a loop run with ``evaluator`` has a front to refine: only a fast run's is of
    fast forms (a screened run evaluates whatever comes near feasible on its settled form, a
    settled run everything)."""
    return evaluator.formfind == "fast"


def refine_front(run: Path, archive: Archive, evaluator, ranked: list[Candidate], top: int = DEFAULT_TOP,
                 progress=None) -> dict[str, dict]:
    """Evaluate the first ``top`` of ``ranked`` (the front as :func:`~.driver.pareto` ranks
    it) again with ``evaluator`` in the settled form-finding mode, into
    ``run/settled/<id>/``, and store the results in the archive's meta ``refined``.

    Nothing is evaluated for a run whose front is settled already (:func:`refines`).  A
    solution refined before (same archive, e.g. a resumed run) is not evaluated again.  A
    settled evaluation that fails is stored as infeasible with its reason, and the others go
    on.  ``progress``: optional callback ``(done, total)``.

    Returns:
        ``{solution id: {"objectives", "constraints", "feasible", "reason", "dir"}}`` of all
        refined solutions of the archive.
    """
    run = Path(run)
    refined: dict[str, dict] = dict(archive.get_meta("refined", {}) or {})
    settled = dataclasses.replace(evaluator, formfind="settled")
    todo = [c for c in ranked[: max(0, int(top))] if solution_id(c) not in refined] if refines(evaluator) else []
    for k, c in enumerate(todo):
        sid = solution_id(c)
        wd = run / "settled" / sid
        try:
            s = settled(np.asarray(c.genome, float), wd)
            rec = {"objectives": dict(s.objectives), "constraints": dict(s.constraints), "feasible": bool(s.feasible),
                   "reason": s.reason, "dir": str(Path(s.files["formfound"]).parent) if s.files.get("formfound") else None}
        except Exception as exc:  # noqa: BLE001 - one failed refinement is that solution's, not the run's
            rec = {"objectives": None, "constraints": None, "feasible": False,
                   "reason": f"settled evaluation failed: {type(exc).__name__}: {exc}", "dir": None}
        refined[sid] = rec
        archive.set_meta("refined", refined)  # one transaction per solution: an interrupted refinement keeps what it did
        if progress is not None:
            progress(k + 1, len(todo))
    return refined


def settled_of(archive: Archive, sid: str, sol_dir: Path | None = None) -> dict:
    """:func:`~.evaluator.refine_solution`'s keywords to take solution ``sid``'s settled form
    from the run instead of form-finding it again: ``{"settled": dir, "budget": the run's
    form-finding budget (s) or None}``.  ``dir`` is :func:`refine_front`'s
    ``RUN/settled/<id>/`` where it refined ``sid`` (a fast run), else ``sol_dir`` (the
    candidate's own files, ``RUN/solutions/<id>/``) where those are of its settled form: a
    screened run's candidate whose ``structure.json`` ``"form"`` is
    :data:`~.evaluator.SETTLED_SCREENED`, any candidate of a settled run.  ``{}`` when the run
    has no settled form of it (not refined, its refinement failed, screened out, no ``sol_dir``)."""
    conf = archive.get_meta("evaluator", {}) or {}
    d = ((archive.get_meta("refined", {}) or {}).get(sid) or {}).get("dir")
    if not d and sol_dir is not None and _stored_form_settled(Path(sol_dir), conf.get("formfind", "fast")):
        d = sol_dir
    return {"settled": Path(d), "budget": conf.get("formfind_seconds")} if d else {}


def _stored_form_settled(sol_dir: Path, formfind: str) -> bool:
    """Whether a candidate's files in ``sol_dir``, of a run in evaluation mode ``formfind``
    (:data:`~.evaluator.EVALUATION_MODES`), are of its settled form."""
    if formfind != "screen":
        return formfind == "settled"
    try:
        return json.loads((sol_dir / "structure.json").read_text()).get("form") == SETTLED_SCREENED
    except (OSError, ValueError):  # gone or unreadable: not known to be settled
        return False


def fidelity(solutions: list[dict]) -> dict:
    """How far the loop's fast numbers were from the settled ones, over the solutions
    (``pareto.json`` rows) that have ``"settled"``.

    Returns:
        ``{"refined": n, "feasible_fast": n, "feasible_settled": n, "objectives": {name:
        {"median_rel", "max_rel"}}}``; ``rel = |settled - fast| / |fast|`` per solution and
        objective (pairs where either value is not finite, or fast is 0, left out).
    """
    rows = [s for s in solutions if s.get("settled") and s["settled"].get("objectives")]
    out: dict = {"refined": len([s for s in solutions if s.get("settled")]),
                 "feasible_fast": sum(bool(s["feasible"]) for s in solutions if s.get("settled")),
                 "feasible_settled": sum(bool(s["settled"]["feasible"]) for s in solutions if s.get("settled")),
                 "objectives": {}}
    names = list(rows[0]["objectives"]) if rows else []
    for name in names:
        rel = []
        for s in rows:
            f, g = s["objectives"].get(name), s["settled"]["objectives"].get(name)
            if f is None or g is None or not (np.isfinite(f) and np.isfinite(g)) or f == 0:
                continue
            rel.append(abs(g - f) / abs(f))
        if rel:
            out["objectives"][name] = {"median_rel": float(np.median(rel)), "max_rel": float(np.max(rel))}
    return out
