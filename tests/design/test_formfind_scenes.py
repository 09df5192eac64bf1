"""Every scene preset form-finds to the thresholds in both modes (the default weights were
chosen for this; see twin.design.formfind.model.Weights).  ~20 s for four layouts and
eight solves: the guard on that choice."""

from __future__ import annotations

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", ["arch", "canopy", "vault3", "saddle"])
def test_every_scene_converges_fast_and_settled(name):
    from twin.design.cli import load_pieces
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.formfind.residuals import exact_violations, planarity
    from twin.design.grouping import group
    from twin.design.meshgraph import build_mesh_graph
    from twin.design.scene import load_scene
    from twin.records import GroupingParams

    scene = load_scene(ROOT / "scenes" / f"{name}.toml")
    pieces, cls = load_pieces(scene.stock, 0, ROOT / "scenes")
    layout = group(scene, pieces, cls, GroupingParams(seed=0))
    graph = build_mesh_graph(layout, scene, {p.id: p.outline for p in pieces})
    for mode in ("fast", "settled"):
        rec, res = form_find_graph(graph, scene, mode=mode, max_iter=1500, max_seconds=60.0)
        assert rec.converged, (name, mode, rec.residuals)
        faces = [tuple(f) for f in res.built.model.faces]
        assert planarity(res.P, faces).max() <= 0.5e-3
        assert exact_violations(res.built, res.P) == []
