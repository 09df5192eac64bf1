"""The design's joint-bend residual (the loop's ``joint_bend`` constraint) against what
fabrication computes for the same flaps: the bend each overlap flap needs to lie on its
neighbour (twin.fab.plan.joint_geometry, from the pieces' own frames)."""

import math
from pathlib import Path

import numpy as np
import pytest

from twin.design.cli import DesignInputs
from twin.design.evaluate import MAX_JOINT_BEND_DEG
from twin.design.formfind.bridge import form_find_graph
from twin.fab.plan import joint_geometry
from twin.records import GroupingParams

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize("scene", ["arch", "canopy"])
def test_joint_bend_residual_is_fabs_flap_bend(scene):
    inp = DesignInputs(ROOT / "scenes" / f"{scene}.toml", seed=0)
    _, graph = inp.layout(GroupingParams(seed=0))
    ff, _ = form_find_graph(graph, inp.scene, mode="settled")
    _, folds = joint_geometry(ff, unbolted=[])
    assert folds, "the shell has lapped joints"
    fab_max = max(math.degrees(f.angle) for f in folds)
    assert ff.residuals["max_joint_bend_deg"] == pytest.approx(fab_max, abs=1.0)  # faces planar to 0.5 mm
    assert fab_max < MAX_JOINT_BEND_DEG  # the bundled scenes' layouts are buildable


def test_the_joint_bend_limit_keeps_the_smallest_bolts_edge_distance():
    """MAX_JOINT_BEND_DEG restates fab's flap rule: a 15 mm flap (the scenes' 30 mm overlap)
    bent on the U20 die's inside radius keeps, beyond its bend zone, the edge distance of the
    smallest bolt at the limit (and no longer some way past it)."""
    from twin.fab.piece import BOLT_SERIES, min_edge_distance
    from twin.fab.tooling import DIE_SET

    ri = min(d.die_v for d in DIE_SET) * 0.16  # U20: Ri = 0.16 V (DESIGN.md's air-bending rule)
    d0 = min(d for d, _ in BOLT_SERIES)
    need = min_edge_distance(d0) + d0 / 2  # edge distance, and the hole clear of the bend zone

    def flat(theta_deg, t):
        return 0.015 - (ri + t / 2) * math.tan(math.radians(theta_deg) / 2)

    for t in (0.0008, 0.001):
        assert flat(MAX_JOINT_BEND_DEG, t) >= need
        assert flat(MAX_JOINT_BEND_DEG + 15.0, t) < need
    assert np.isclose(ri, 0.0032)
