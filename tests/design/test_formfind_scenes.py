"""Every scene preset form-finds to the thresholds in both modes (the default weights were
chosen for this; see twin.design.formfind.model.Weights).  ~20 s for four layouts and
eight solves: the guard on that choice.

The folds are checked too.  On the cantilever canopy and the arch they end near their
targets.  Vault and saddle span between supports at both ends with a corrugation that is
shallow at both (the depth rule of twin.design.analysis): there the flanks must twist,
which fold lines across them cannot do, and nothing is free to relax it, so form-finding
over-bends a few folds near the supports and some end bent the other way (measured,
grouping seed 0, both modes, two solver versions: 20-24 % of folds the other way; the
largest error 26-103 degrees, a handful of folds at the supports whose share of the twist
moves with any change to the solver; with a constant depth instead it is 5-7 degrees).
So the bounds are on the bulk (90th percentile and median error, measured at most 14.3
and 3.1 degrees), on the share bent the other way, and on no fold being folded over."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

# scene: share of folds at most bent the other way (both modes; measured: arch 21 %,
# canopy 9 %, vault3 20 %, saddle 22 %)
WRONG_WAY = {"arch": 0.25, "canopy": 0.15, "vault3": 0.25, "saddle": 0.25}


@pytest.mark.parametrize("name", ["arch", "canopy", "vault3", "saddle"])
def test_every_scene_converges_fast_and_settled(name):
    from twin.design.cli import load_pieces
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.formfind.goals import signed_fold_angle
    from twin.design.formfind.residuals import exact_violations, planarity
    from twin.design.grouping import group
    from twin.design.meshgraph import build_mesh_graph
    from twin.design.scene import load_scene
    from twin.records import GroupingParams

    scene = load_scene(ROOT / "scenes" / f"{name}.toml")
    pieces, cls = load_pieces(scene.stock, 0, ROOT / "scenes")
    layout = group(scene, pieces, cls, GroupingParams(seed=0))
    graph = build_mesh_graph(layout, scene, {p.id: p.outline for p in pieces})
    max_wrong = WRONG_WAY[name]
    for mode in ("fast", "settled"):
        rec, res = form_find_graph(graph, scene, mode=mode, max_iter=1500, max_seconds=60.0)
        assert rec.converged, (name, mode, rec.residuals)
        faces = [tuple(f) for f in res.built.model.faces]
        assert planarity(res.P, faces).max() <= 0.5e-3
        assert exact_violations(res.built, res.P) == []
        # folds: each one's bend against its target (the residual's measure, per fold)
        folds = res.built.folds
        idx = np.array([[f.i, f.j, f.a, f.b] for f in folds])
        th = signed_fold_angle(*(res.P[idx[:, k]] for k in range(4)))
        tgt = np.array([f.target for f in folds])
        err = np.degrees(np.abs(th - tgt))
        assert len(folds) == len(graph.fold_edges)
        assert err.max() == pytest.approx(rec.residuals["max_fold_angle_error_deg"], abs=1e-6)
        assert err.max() < 150.0, (name, mode, err.max())  # no fold folded over
        assert np.percentile(err, 90) <= 16.0, (name, mode, np.percentile(err, 90))
        assert rec.residuals["mountain_valley_violations"] <= max_wrong * len(folds), (name, mode, rec.residuals)
        if mode == "settled":
            assert np.median(err) <= 3.5, (name, np.median(err))
            if name in ("arch", "canopy"):
                assert rec.residuals["mountain_valley_violations"] == 0
