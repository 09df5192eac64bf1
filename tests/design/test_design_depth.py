"""The depth rule's floor on spans supported at both ends (twin.design.analysis, module
docstring): the profile in isolation, the cantilever untouched, and vault3 / saddle — the
doubly curved two-support scenes that set ``[corrugation] depth_floor = 0.72`` — form-finding
converged with their folds near target.

Measured on the bundled stock (random-600 seed 0), grouping seed 0, solver at c629e4d,
fast / settled:
  plain taper (no floor): vault3 max fold error 60.5 / 56.6 deg, mean target distance
  21.4 / 20.6 mm, 28 / 31 of 153 folds the wrong way; saddle 102.9 / 94.3 deg,
  27.4 / 27.0 mm, 37 / 37 of 165.
  floor 0.72:             vault3 16.5 / 15.3 deg, 8.4 / 6.7 mm, 19 / 16 of 157;
                          saddle 7.6 / 4.1 deg, 12.2 / 8.6 mm, 2 / 2 of 120.
(On four more stocks: vault3 up to 19.1 deg and 13.8 mm, saddle 11.3 deg and 14.1 mm; plain
taper 28-168 deg, 12-36 mm.)  The bounds below sit between the two, with room for solver
changes: max fold error 25 deg, mean target distance 15 mm, at most 15 % of the folds the
wrong way (the plain taper: 18-22 % on this stock)."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from twin.design.analysis import analyse
from twin.design.scene import load_scene

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("name", ["vault3", "saddle"])
def test_two_support_depth_never_below_the_floor_and_follows_the_moment_above_it(name):
    s = load_scene(ROOT / "scenes" / f"{name}.toml")
    assert s.depth_floor == 0.72
    an = analyse(s)
    plain = analyse(dataclasses.replace(s, depth_floor=0.0))
    assert not an.cantilever
    h_max = an.notes["h_max"]
    assert h_max == plain.notes["h_max"]
    f = s.depth_floor
    assert an.depth.min() >= f * h_max - 1e-12
    assert an.depth[0] == pytest.approx(f * h_max) and an.depth[-1] == pytest.approx(f * h_max)
    assert an.depth.max() == pytest.approx(h_max)
    # the plain taper falls to min_depth at the supports ...
    assert plain.depth[0] == s.min_depth == plain.depth[-1]
    # ... and above the floor the floored profile is the plain one: h_max 2 sqrt(a (1 - a))
    a_f = (1 - np.sqrt(1 - f * f)) / 2  # where the taper meets the floor
    mid = (an.a > a_f + 1e-9) & (an.a < 1 - a_f - 1e-9)
    outer = (an.a < a_f - 1e-9) | (an.a > 1 - a_f + 1e-9)
    assert mid.any() and outer.any()
    np.testing.assert_array_equal(an.depth[mid], plain.depth[mid])
    np.testing.assert_allclose(an.depth[mid], 2 * h_max * np.sqrt(an.a[mid] * (1 - an.a[mid])), rtol=1e-12)
    np.testing.assert_allclose(an.depth[outer], f * h_max, rtol=1e-12)


def test_floor_one_is_ketchums_constant_depth():
    s = dataclasses.replace(load_scene(ROOT / "scenes" / "vault3.toml"), depth_floor=1.0)
    an = analyse(s)
    np.testing.assert_allclose(an.depth, an.notes["h_max"], rtol=1e-12)
    assert an.notes["h_max"] == pytest.approx(0.10 * an.span_length * an.notes["load_factor"], rel=1e-12)


def test_cantilever_ignores_a_floor_and_keeps_its_taper():
    s = load_scene(ROOT / "scenes" / "canopy.toml")
    assert s.depth_floor == 0.0
    an = analyse(s)
    floored = analyse(dataclasses.replace(s, depth_floor=0.75))  # only in code: a scene file is refused
    np.testing.assert_array_equal(floored.depth, an.depth)
    assert floored.notes["depth_floor"] == 0.0
    assert 0.35 <= an.support_depth <= 0.45 and an.depth[-1] < 0.5 * an.depth[0]


def test_arch_has_no_floor_by_default():
    s = load_scene(ROOT / "scenes" / "arch.toml")
    an = analyse(s)
    assert s.depth_floor == 0.0 and an.depth[0] == s.min_depth == an.depth[-1]


@pytest.mark.parametrize("name", ["vault3", "saddle"])
def test_floored_two_support_spans_form_find_with_folds_near_target(name):
    from twin.design.cli import DesignInputs
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.formfind.residuals import exact_violations, planarity
    from twin.records import GroupingParams

    inp = DesignInputs(ROOT / "scenes" / f"{name}.toml", seed=0)
    _, graph = inp.layout(GroupingParams(seed=0))
    for mode in ("fast", "settled"):
        rec, res = form_find_graph(graph, inp.scene, mode=mode, max_iter=1500, max_seconds=60.0)
        r = rec.residuals
        assert rec.converged, (name, mode, r)
        faces = [tuple(f) for f in res.built.model.faces]
        assert planarity(res.P, faces).max() <= 0.5e-3
        assert exact_violations(res.built, res.P) == [] and r["boundary_violations"] == 0
        assert r["max_fold_angle_error_deg"] <= 25.0, (name, mode, r)
        assert r["mean_target_distance_mm"] <= 15.0, (name, mode, r)
        assert r["mountain_valley_violations"] <= 0.15 * len(res.built.folds), (name, mode, r)


@pytest.mark.slow
@pytest.mark.parametrize("name", ["vault3", "saddle"])
def test_the_floor_beats_the_plain_taper(name):
    """Same stock, seed and solver: the floored depth's worst fold error is under half the
    plain taper's, and its mean target distance lower (measured 57-103 -> 4-17 deg)."""
    from twin.design.cli import load_pieces
    from twin.design.formfind.bridge import form_find_graph
    from twin.design.grouping import group
    from twin.design.meshgraph import build_mesh_graph
    from twin.records import GroupingParams

    s = load_scene(ROOT / "scenes" / f"{name}.toml")
    pieces, cls = load_pieces(s.stock, 0, ROOT / "scenes")
    out = {}
    for floor in (0.0, s.depth_floor):
        sc = dataclasses.replace(s, depth_floor=floor)
        layout = group(sc, pieces, cls, GroupingParams(seed=0))
        graph = build_mesh_graph(layout, sc, {p.id: p.outline for p in pieces})
        rec, _ = form_find_graph(graph, sc, mode="settled", max_iter=1500, max_seconds=60.0)
        out[floor] = rec.residuals
    plain, floored = out[0.0], out[s.depth_floor]
    assert floored["max_fold_angle_error_deg"] < 0.5 * plain["max_fold_angle_error_deg"], out
    assert floored["mean_target_distance_mm"] < plain["mean_target_distance_mm"], out
