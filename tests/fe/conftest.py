"""Shared meshes of the shell-FE tests."""

import numpy as np
import pytest

from twin.design.fe.mesh import grid


@pytest.fixture
def distorted_plate():
    """A 1.0 x 0.8 m plate of 6 x 5 quads, inner nodes moved in-plane by up to 4 cm (seed 0):
    ``(nodes (N, 3) m, quads)``, a fresh copy per test."""
    nodes, quads = grid(1.0, 0.8, 6, 5)
    rng = np.random.default_rng(0)
    inner = (nodes[:, 0] > 1e-9) & (nodes[:, 0] < 1 - 1e-9) & (nodes[:, 1] > 1e-9) & (nodes[:, 1] < 0.8 - 1e-9)
    nodes[inner, :2] += rng.uniform(-0.04, 0.04, (inner.sum(), 2))
    return nodes, quads
