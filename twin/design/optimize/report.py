"""The run report: ``RUN/pareto.json`` and a self-contained ``RUN/report.html``.

The HTML has the Pareto front (scatter matrix of objectives: all candidates, infeasible
ones, the front), a parallel-coordinates view, and for the best solutions their 2D
grouping, the 3D mesh coloured by deflection, the utilisation and their numbers.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from twin.design.optimize.archive import Archive, Candidate, solution_id
from twin.design.optimize.driver import Preferences, pareto
from twin.design.optimize.refine import fidelity
from twin.records import write_json_atomic

__all__ = ["write_pareto", "write_report", "solution_id", "deflection_figure"]


def write_pareto(run: Path, archive: Archive, preferences: Preferences | None = None,
                 ranked: list[Candidate] | None = None, candidates: list[Candidate] | None = None) -> dict:
    """``pareto.json``: ``{"objectives", "constraints", "evaluated", "feasible", "solutions":
    [{id, rank, objectives, constraints, feasible, dir, genome[, settled]}][, "refined"]}``,
    ranked; ``settled``: the solution evaluated again on its settled form
    (:func:`~twin.design.optimize.refine.refine_front`), ``refined``: how far the loop's fast
    numbers were from those (:func:`~twin.design.optimize.refine.fidelity`).

    ``ranked``: the front as :func:`~twin.design.optimize.driver.pareto` ranked it (ranked
    here when not given); ``candidates``: the archive's rows if already read."""
    objectives = archive.get_meta("objectives")
    cands = archive.candidates() if candidates is None else candidates
    if ranked is None:
        ranked = pareto(archive, objectives, preferences=preferences, candidates=cands)
    out = {
        "objectives": objectives,
        "constraints": archive.get_meta("constraints"),
        "evaluated": len(cands),
        "feasible": sum(c.feasible for c in cands),
        "solutions": [
            {"id": solution_id(c), "rank": i + 1, "objectives": c.objectives, "constraints": c.constraints,
             "feasible": c.feasible, "dir": str(Path(c.files["formfound"]).parent) if c.files.get("formfound") else None,
             "genome": c.genome}
            for i, c in enumerate(ranked)
        ],
    }
    refined = archive.get_meta("refined", {}) or {}
    if refined:
        for sol in out["solutions"]:
            if sol["id"] in refined:
                sol["settled"] = refined[sol["id"]]
        out["refined"] = fidelity(out["solutions"])
    write_json_atomic(run / "pareto.json", out)
    return out


def deflection_figure(formfound: dict, structure: dict, title: str = ""):
    """3D view of the form-found mesh, faces coloured by their vertices' mean deflection (mm)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from twin.design.cli import mesh3d_figure

    d = np.asarray(structure["structure"]["vertex_deflection_m"], float) * 1e3
    faces = formfound["faces"]
    val = np.array([d[list(f)].mean() for f in faces])
    cmap = plt.get_cmap("viridis")
    norm = matplotlib.colors.Normalize(vmin=0, vmax=max(val.max(), 1e-9))
    return mesh3d_figure(formfound["vertices"], faces, cmap(norm(val)), title, figsize=(6, 4.5), linewidth=0.2,
                         colorbar=(matplotlib.cm.ScalarMappable(norm=norm, cmap=cmap), "deflection, mm"))


def _layout_figure(sol_dir: Path):
    from twin.design.cli import plot_layout
    from twin.records.design import Layout, MeshGraph

    layout = Layout.from_dict(json.loads((sol_dir / "layout.json").read_text()))
    graph = MeshGraph.from_dict(json.loads((sol_dir / "meshgraph.json").read_text()))
    path = sol_dir / "layout.png"
    if not path.exists():
        plot_layout(layout, graph, path)
    return path


def _mesh_file(sol_dir: Path) -> None:
    """``formfound.obj`` of a reported solution (the loop writes JSON only per candidate)."""
    from twin.records.formfind import FormFound

    if not (sol_dir / "formfound.obj").exists():
        FormFound.from_dict(json.loads((sol_dir / "formfound.json").read_text())).write_obj(sol_dir / "formfound.obj")


def write_report(run: Path, archive: Archive, top: int = 5, preferences: Preferences | None = None,
                 ranked: list[Candidate] | None = None) -> Path:
    """Write ``RUN/pareto.json`` and ``RUN/report.html`` (figures embedded), and for the
    ``top`` solutions their pictures (``layout.png``) and ``formfound.obj``.  ``ranked``:
    the front already ranked by :func:`~twin.design.optimize.driver.pareto` (else ranked here)."""
    from twin.report.html import figure_uri, page, png_data_uri, table, write_page
    from twin.report.pareto import parallel_coordinates_figure, pareto_figure

    run = Path(run)
    cands = archive.candidates()
    par = write_pareto(run, archive, preferences, ranked=ranked, candidates=cands)
    names = par["objectives"]
    finite = [c for c in cands if all(np.isfinite(c.objectives[k]) for k in names)]
    sections = []
    summary = [["evaluated", par["evaluated"]], ["feasible", par["feasible"]], ["on the front", len(par["solutions"])]]
    phases = archive.get_meta("phases", [])
    if phases:
        cfg = phases[-1]["config"]
        summary += [["algorithm", cfg["algorithm"]], ["population × generations", f"{cfg['pop']} × {cfg['gen']}"],
                    ["seed", cfg["seed"]], ["phases (preference changes)", len(phases)]]
    sections.append(("Run", table(["", ""], summary)))
    if finite:
        F = np.array([[c.objectives[k] for k in names] for c in finite])
        feas = np.array([c.feasible for c in finite])
        front = [s for s in par["solutions"]]
        FF = np.array([[s["objectives"][k] for k in names] for s in front]) if front else np.zeros((0, len(names)))
        sections.append(("Pareto front", f'<img class="fig" src="{figure_uri(pareto_figure(F, FF, names, feas, np.arange(min(top, len(FF)))))}">'))
        if len(FF) >= 1:
            sections.append(("Objectives, parallel coordinates",
                             f'<img class="fig" src="{figure_uri(parallel_coordinates_figure(FF, names, [s["id"] for s in front]))}">'))
    first = names[0] if names else ""

    def settled(s):
        st = s.get("settled")
        if not st:
            return ["", ""]
        v = (st.get("objectives") or {}).get(first)
        return ["" if v is None else v, "yes" if st["feasible"] else "no"]

    rows = [[s["rank"], s["id"], *[s["objectives"][k] for k in names], "yes" if s["feasible"] else "no", *settled(s)]
            for s in par["solutions"]]
    if not rows:  # nothing feasible: show the least violating candidates
        worst = sorted(finite, key=lambda c: max(c.constraints.values()))[:top]
        rows = [["-", solution_id(c), *[c.objectives[k] for k in names], "no", "", ""] for c in worst]
    sections.append(("Ranking", table(["rank", "id", *names, "feasible", f"{first} settled", "feasible settled"], rows)))
    if par.get("refined", {}).get("objectives"):
        fd = par["refined"]
        sections.append(("Fidelity: fast and settled forms", table(
            ["objective", "median |settled − fast| / fast", "largest"],
            [[k, f"{v['median_rel']:.1%}", f"{v['max_rel']:.1%}"] for k, v in fd["objectives"].items()])
            + f"<p>The loop evaluates each candidate on its fast form; the {fd['refined']} best were evaluated again "
              f"on their settled form (the one selection and fabrication use): feasible {fd['feasible_fast']} fast, "
              f"{fd['feasible_settled']} settled.</p>"))
    cards = []
    for s in par["solutions"][:top]:
        if not s["dir"]:
            continue
        d = Path(s["dir"])
        try:
            ff = json.loads((d / "formfound.json").read_text())
            st = json.loads((d / "structure.json").read_text())
            lay = _layout_figure(d)
            _mesh_file(d)
        except (OSError, ValueError, KeyError):
            continue
        numbers = table(["", ""], [[k, v] for k, v in s["objectives"].items()]
                        + [["mass kg", st["structure"]["mass_kg"]], ["max utilisation", st["structure"]["max_utilisation"]],
                           ["deflection limit mm", st["structure"]["deflection_limit_m"] * 1e3]])
        cards.append(f'<div class="card"><b>{s["id"]}</b> (rank {s["rank"]})<br>'
                     f'<img src="{png_data_uri(lay)}"><img src="{figure_uri(deflection_figure(ff, st, s["id"]))}">{numbers}'
                     f'<div class="muted">{d}</div></div>')
    if cards:
        sections.append(("Best solutions", '<div class="grid">' + "".join(cards) + "</div>"))
    sections.append(("Select", "<p>Pick a solution with <code>twin design select RUN ID --out SEL</code>; it reserves the "
                               "solution's pieces in the inventory and copies its files to SEL.</p>"))
    return write_page(run / "report.html", page(f"twin design run: {run.name}", sections, subtitle=str(run)))
