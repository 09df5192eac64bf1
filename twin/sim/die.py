"""The U-profile air-bending die, generated with :class:`mujoco.MjSpec` from its parameters.

Die frame (``die``): origin on the fold line, at the height of the shoulder tops (the
lower face of a flat sheet lying on the die is at z = 0); x along the die (the fold
line), y across the opening, z up.  The opening ``v`` is measured between the centres of
the two shoulder radii, the convention of the air-bending stroke formula
``y = (V/2) tan a - (Rp + Rd + t)(sec a - 1)`` (twin/fab/bending.py, ../shared/DESIGN.md).

Geometry (all m): two shoulders are capsules of radius ``rd`` along x at
``(y, z) = (±v/2, -rd)``; jaws are boxes below and outside them; the channel between the
jaws is ``depth`` deep; a base plate carries both.  Contact geoms are in the
``collision`` class (group 3), look-alike geoms in ``visual`` (group 2), Menagerie style.

``python -m twin.sim.die [--v V] [--rd RD] [--length L]`` rewrites
``models/air_bending_die/air_bending_die.xml`` from the defaults.
"""

from __future__ import annotations

import argparse
from dataclasses import dataclass
from pathlib import Path

from twin.errors import SimulationError
from twin.fab.relief import JAW_WIDTH  # each jaw's width outside its shoulder (m), DieParams' default

__all__ = ["DieParams", "die_spec", "write_die_model", "DIE_MODEL_DIR", "JAW_WIDTH"]

DIE_MODEL_DIR = Path(__file__).resolve().parents[2] / "models" / "air_bending_die"

#: Tool steel (e.g. 42CrMo4), kg/m^3 — the die's mass only matters for its inertia display.
_STEEL_DENSITY = 7850.0


@dataclass(frozen=True)
class DieParams:
    """Parameters of the U die (m).

    Attributes:
        v: die opening, between the shoulder-radius centres (m); 4 mm .. 100 mm.
        rd: shoulder radius (m); press-brake dies for thin sheet use 0.5-3 mm.
        length: die length along the fold line (m).
        depth: channel depth below the shoulder tops (m); must exceed the punch travel.
        jaw_width: width of each jaw outside its shoulder (m).
        height: total height of the die above its foot (m).
    """

    v: float = 0.016
    rd: float = 0.002
    length: float = 0.5
    depth: float = 0.03
    jaw_width: float = JAW_WIDTH
    height: float = 0.06

    def check(self) -> "DieParams":
        if not (0.004 <= self.v <= 0.1):
            raise SimulationError(f"die opening v = {self.v!r} m is out of range; valid: 0.004 .. 0.1 m")
        if not (0.0002 <= self.rd <= 0.25 * self.v):
            raise SimulationError(
                f"die shoulder radius rd = {self.rd!r} m is invalid for v = {self.v} m; valid: 0.0002 .. {0.25 * self.v:.4g} m")
        if not (0.05 <= self.length <= 3.0):
            raise SimulationError(f"die length = {self.length!r} m is out of range; valid: 0.05 .. 3 m")
        if not (self.rd < self.depth < self.height - 0.005):
            raise SimulationError(
                f"die depth = {self.depth!r} m must lie between rd = {self.rd} m and height - 5 mm = {self.height - 0.005} m")
        return self


def die_spec(params: DieParams | None = None, name: str = "air_bending_die"):
    """An :class:`mujoco.MjSpec` of the die alone (its root body ``die`` on the world body).

    The die is fixed (no joint); attach it into a scene with ``frame.attach_body`` or
    ``spec.attach``.  Site ``die`` marks the die frame; site ``die_foot`` its foot.
    """
    import mujoco

    p = (params or DieParams()).check()
    spec = mujoco.MjSpec()
    spec.modelname = name
    spec.compiler.degree = False
    spec.compiler.autolimits = True
    vis = spec.add_default("visual", spec.default)
    vis.geom.contype = 0
    vis.geom.conaffinity = 0
    vis.geom.group = 2
    vis.geom.density = 0
    vis.geom.rgba = [0.35, 0.37, 0.4, 1]
    col = spec.add_default("collision", spec.default)
    col.geom.group = 3
    col.geom.friction = [0.15, 0.005, 0.0001]  # lubricated steel on steel, ISO 8295-type values ~0.1-0.2
    col.geom.rgba = [0.5, 0.5, 0.5, 0.3]

    body = spec.worldbody.add_body(name="die")
    body.add_site(name="die", pos=[0, 0, 0], size=[0.003, 0, 0])
    body.add_site(name="die_foot", pos=[0, 0, -p.height], size=[0.003, 0, 0])
    half_l = p.length / 2

    def box(center, half, cls):
        g = body.add_geom(default=cls, type=mujoco.mjtGeom.mjGEOM_BOX, pos=list(center), size=list(half))
        if cls is col:
            g.mass = 8 * half[0] * half[1] * half[2] * _STEEL_DENSITY
        return g

    for side in (-1.0, 1.0):
        yc = side * p.v / 2
        for cls in (vis, col):
            g = body.add_geom(default=cls, type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[p.rd, half_l, 0],
                              pos=[0, yc, -p.rd], quat=[0.7071067811865476, 0, 0.7071067811865476, 0])
            if cls is col:
                g.name = f"shoulder_{'neg' if side < 0 else 'pos'}"
                g.mass = 3.14159 * p.rd ** 2 * p.length * _STEEL_DENSITY
            # inner strip under the shoulder radius (top at z = -rd)
            box([0, side * (p.v / 2 - p.rd / 2), -(p.rd + p.depth) / 2],
                [half_l, p.rd / 2, (p.depth - p.rd) / 2], cls)
            # outer jaw block outside the shoulder (top at z = -rd; the capsule reaches z = 0)
            box([0, side * (p.v / 2 + p.jaw_width / 2), -(p.depth + p.rd) / 2],
                [half_l, p.jaw_width / 2, (p.depth - p.rd) / 2], cls)
    # base plate under jaws and channel
    width = p.v + 2 * p.jaw_width
    base_h = p.height - p.depth
    for cls in (vis, col):
        box([0, 0, -p.depth - base_h / 2], [half_l, width / 2, base_h / 2], cls)
    return spec


def write_die_model(params: DieParams | None = None, out_dir: Path = DIE_MODEL_DIR) -> Path:
    """Write ``air_bending_die.xml`` (the die alone) into ``out_dir``; returns its path."""
    spec = die_spec(params)
    xml = spec.to_xml()
    p = params or DieParams()
    header = (f"<!-- Generated by twin.sim.die (python -m twin.sim.die): U die, opening V = {p.v} m between\n"
              f"     shoulder-radius centres, shoulder radius Rd = {p.rd} m, length {p.length} m.  Edit the\n"
              f"     parameters, not this file.  Sources: models/air_bending_die/README.md -->\n")
    out = Path(out_dir) / "air_bending_die.xml"
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.name + ".tmp")
    tmp.write_text(header + xml)
    tmp.replace(out)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m twin.sim.die", description=__doc__.split("\n")[0])
    ap.add_argument("--v", type=float, default=DieParams.v)
    ap.add_argument("--rd", type=float, default=DieParams.rd)
    ap.add_argument("--length", type=float, default=DieParams.length)
    a = ap.parse_args(argv)
    print(write_die_model(DieParams(v=a.v, rd=a.rd, length=a.length)))
    return 0


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
