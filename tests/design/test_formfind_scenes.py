"""Every scene preset form-finds to the thresholds in both modes (the default weights were
chosen for this; see twin.design.formfind.model.Weights).  ~20 s for four layouts and
eight solves: the guard on that choice.

The folds are checked too, against what each scene family reaches (grouping seed 0, both
modes, measured 2026-12-12): the largest fold error 4-24 degrees (the arch's fast form the
roughest), the 90th percentile at most 13.5, the settled median at most 2.2; the share bent
the other way 0-18 % fast, 0-10 % settled.  Vault and saddle span between supports at both
ends: without their depth floor (``[corrugation] depth_floor``, twin.design.analysis) the
flanks twist and the largest error was 57-103 degrees, so the bound on it guards the floor
too.  The bounds leave room for solver changes (the largest error is a handful of folds
and moves with them; the bulk does not)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[2]

#: a fold bent the other way by less than this (degrees) is no fold: spread over a 20 mm bend
#: zone, 1 degree is a curvature of 0.87 /m, a third of what 1 mm of S235 steel takes
#: elastically (2 f_y / (E t) = 2.35 /m).  The canopy's settled form with twist folds bends
#: one twist diagonal (placed 4.7 degrees mountain) 0.5 degrees the other way.
ELASTIC_DEG = 1.0

# scene: share of folds at most bent the other way (both modes; measured: arch 18 %,
# canopy 5 %, vault3 12 %, saddle 2 %)
WRONG_WAY = {"arch": 0.25, "canopy": 0.10, "vault3": 0.18, "saddle": 0.08}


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
        assert err.max() < 40.0, (name, mode, err.max())
        assert np.percentile(err, 90) <= 16.0, (name, mode, np.percentile(err, 90))
        assert rec.residuals["mountain_valley_violations"] <= max_wrong * len(folds), (name, mode, rec.residuals)
        if mode == "settled":
            assert np.median(err) <= 3.0, (name, np.median(err))
            if name in ("arch", "canopy"):  # no fold bent the other way but by a sheet's elastic give
                assert np.all(th * np.array([f.sign for f in folds]) > -np.radians(ELASTIC_DEG)), (name, mode)
                assert rec.residuals["mountain_valley_violations"] <= 0.02 * len(folds), (name, rec.residuals)
