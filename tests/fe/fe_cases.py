"""Boundary conditions and beam-theory values the shell-FE tests share."""

import numpy as np


def clamped_at_x0(nodes):
    """All six DOFs fixed at the nodes on x = 0, (N, 6) bool."""
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[nodes[:, 0] < 1e-9] = True
    return fixed


def tip_load(nodes, x, P):
    """A downward load ``P`` (N) shared by the nodes at ``x``: ``(loads (N, 6), tip node indices)``."""
    loads = np.zeros((len(nodes), 6))
    tip = np.flatnonzero(np.abs(nodes[:, 0] - x) < 1e-9)
    loads[tip, 2] = -P / len(tip)
    return loads, tip


def section_inertia(sec, t):
    """Second moment of area (m^4) of a thin folded section about its horizontal centroid axis."""
    segs = list(zip(sec[:-1], sec[1:]))
    lengths = [np.linalg.norm(b - a) for a, b in segs]
    zc = sum(l * (a[1] + b[1]) / 2 for l, (a, b) in zip(lengths, segs)) / sum(lengths)
    inertia = 0.0
    for l, (a, b) in zip(lengths, segs):
        dz = b[1] - a[1]
        zm = (a[1] + b[1]) / 2
        inertia += t * l * dz**2 / 12 + t * l * (zm - zc) ** 2 + t**3 * l * (1 - (dz / l) ** 2) / 12
    return inertia
