"""The genome of the generative loop: a vector in [0, 1]^d that drives the grouping search.

Each gene maps linearly onto one knob of :class:`~twin.records.design.GroupingParams`
(:data:`GENES` lists name, low and high).  Three genes set the *candidate order*: each
piece's priority is a weighted sum of its normalised thickness, stiffness E·t and area,
with weights in [-1, 1], so the search can prefer thick, stiff or large pieces (or their
opposites) first.  Decoding is pure and deterministic.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Sequence

import numpy as np

from twin.records import Piece
from twin.records.design import GroupingParams

__all__ = ["GENES", "N_GENES", "decode", "bounds"]

#: (name, low, high): the knob and its range
GENES: tuple[tuple[str, float, float], ...] = (
    ("width_tol", 0.015, 0.05),
    ("length_tol", 0.03, 0.10),
    ("depth_scale", 0.75, 1.3),
    # up to steep webs as in trapezoidal steel decking: the pitch 2h / tan(angle) shrinks, so
    # more, narrower corrugations — the canopy's deflection is governed by its flanks bending
    # across their width (BENCHMARKS.md "Shell FE"): 252 mm at 40 deg, 23 mm at 65 deg
    ("flank_angle", np.radians(32.0), np.radians(68.0)),
    ("w_type", 0.0, 8.0),
    ("w_material", 0.0, 4.0),
    ("w_fit", 0.2, 2.0),
    ("w_length", 0.0, 1.0),
    # the case-IV rule (stiffer sheet toward the support) stays on: the scene asks for it, the
    # loop only chooses how strongly (at 0 the canopy's E·t rose toward the tip, rho +0.42)
    ("w_support", 1.0, 3.0),
    ("prio_thickness", -1.0, 1.0),
    ("prio_stiffness", -1.0, 1.0),
    ("prio_area", -1.0, 1.0),
)
N_GENES = len(GENES)


def bounds() -> tuple[np.ndarray, np.ndarray]:
    """``(xl, xu)``: the genome lives in the unit cube."""
    return np.zeros(N_GENES), np.ones(N_GENES)


_KEYS: dict[int, tuple] = {}


def _piece_measures(pieces: Sequence[Piece]) -> tuple[list[str], np.ndarray] | None:
    """Ids of the pieces of known metal and thickness, and their normalised thickness,
    stiffness E·t and area, (3, P) in [0, 1]; cached per ``pieces`` object (the loop decodes
    hundreds of genomes on one stock)."""
    hit = _KEYS.get(id(pieces))
    if hit is not None and hit[0] is pieces:
        return hit[1]
    from twin.stock.geometry import polygon_area
    from twin.stock.materials import get_material

    known = [p for p in pieces if p.thickness and p.metal in ("galvanized_steel", "stainless_steel", "aluminium", "copper")]
    out = None
    if known:
        t = np.array([p.thickness for p in known])
        et = np.array([get_material(p.metal).youngs_modulus * p.thickness for p in known])
        area = np.array([polygon_area(p.outline) for p in known])

        def norm(a):
            return (a - a.min()) / (np.ptp(a) or 1.0)

        out = ([p.id for p in known], np.stack([norm(t), norm(et), norm(area)]))
    if len(_KEYS) > 8:
        _KEYS.clear()
    _KEYS[id(pieces)] = (pieces, out)
    return out


def decode(x: Sequence[float], pieces: Sequence[Piece], seed: int = 0, base: GroupingParams | None = None) -> GroupingParams:
    """Grouping parameters for genome ``x`` (d,) on ``pieces``."""
    x = np.clip(np.asarray(x, float), 0.0, 1.0)
    if x.shape != (N_GENES,):
        raise ValueError(f"genome has {x.size} genes, expected {N_GENES}")
    v = {name: lo + xi * (hi - lo) for (name, lo, hi), xi in zip(GENES, x)}
    prio: dict[str, float] = {}
    m = _piece_measures(pieces)
    if m is not None:
        ids, (t, et, area) = m
        key = -(v["prio_thickness"] * t + v["prio_stiffness"] * et + v["prio_area"] * area)
        prio = {pid: round(k, 6) for pid, k in zip(ids, key.tolist())}
    base = base or GroupingParams()
    return replace(base, seed=seed, width_tol=v["width_tol"], length_tol=v["length_tol"], depth_scale=v["depth_scale"],
                   flank_angle=v["flank_angle"], w_type=v["w_type"], w_material=v["w_material"], w_fit=v["w_fit"],
                   w_length=v["w_length"], w_support=v["w_support"], priorities=prio)
