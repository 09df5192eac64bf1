"""Scene files: a design problem as TOML, validated into a :class:`DesignScene` record.

Format (SI units; every table but ``[surface]`` and ``[[supports]]`` optional)::

    [scene]
    name = "canopy"
    case = "IV"                      # surface case I-IV of the tectonic rules
    support_rule = "stiff_at_support"  # or "uniform"
    stock = "canopy-243"             # stock preset or stock file (relative to the scene)

    [surface]
    preset = "canopy"                # arch | canopy | saddle | vault3, or:
    # file = "shell.3dm"             # a Rhino file (relative to the scene), with
    # index = 0                      # the index of the NURBS surface / Brep face in it
    span = "u"                       # the parameter the span runs along

    [[supports]]
    edge = "u0"                      # u0 | u1 | v0 | v1
    kind = "linear"                  # linear | curved
    # range = [0.0, 1.0]

    [loads]
    self_weight = true
    snow = 750.0                     # Pa on plan
    wind = 300.0                     # Pa normal to the surface

    [tolerances]                     # m, all > 0
    width = 0.03
    length = 0.06
    overlap = 0.03

    [corrugation]
    count = 0                        # corrugations across the span (0: from the analysis)
    flank_angle_deg = 40.0
    min_depth = 0.06                 # m
    depth_floor = 0.72               # spans supported at both ends only: the depth stays
                                     # >= this fraction of its maximum (0 < x <= 1; omit: no floor)

Every error is a :class:`twin.errors.ConfigError` naming the file, the line where it can be
found, the bad value and what is valid.
"""

from __future__ import annotations

import math
import re
import tomllib
from pathlib import Path
from typing import Any

from twin.errors import ConfigError, DesignError
from twin.records.design import SUPPORT_EDGES, DesignScene, Loads, Support, Tolerances

__all__ = ["load_scene", "parse_scene", "span_surface", "CASES", "SUPPORT_RULES"]

CASES = ("I", "II", "III", "IV")
SUPPORT_RULES = ("uniform", "stiff_at_support")
_TABLES = {
    "scene": {"name", "case", "support_rule", "stock"},
    "surface": {"preset", "file", "index", "span"},
    "supports": {"edge", "kind", "range"},
    "loads": {"self_weight", "snow", "wind"},
    "tolerances": {"width", "length", "overlap"},
    "corrugation": {"count", "flank_angle_deg", "min_depth", "depth_floor"},
}


def _line_of(text: str, table: str, key: str | None = None) -> int | None:
    """1-based line of ``key`` inside ``[table]`` (or of the table header), if found."""
    lines = text.splitlines()
    header = re.compile(r"^\s*\[\[?\s*" + re.escape(table) + r"\s*\]\]?\s*$")
    in_table = False
    for i, line in enumerate(lines, 1):
        if re.match(r"^\s*\[", line):
            in_table = bool(header.match(line))
            if in_table and key is None:
                return i
            continue
        if in_table and key is not None and re.match(r"^\s*" + re.escape(key) + r"\s*=", line):
            return i
    return None


class _Ctx:
    def __init__(self, path: str, text: str):
        self.path = path
        self.text = text

    def err(self, table: str, key: str | None, msg: str) -> ConfigError:
        line = _line_of(self.text, table, key)
        where = f"{self.path}:{line}" if line else self.path
        name = f"{table}.{key}" if key else f"[{table}]"
        return ConfigError(f"{where}: {name}: {msg}")

    def number(self, tab: dict, table: str, key: str, default: float, positive: bool = True,
               allow_zero: bool = False) -> float:
        v = tab.get(key, default)
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
            raise self.err(table, key, f"{v!r} is not a number")
        if positive and (v < 0 or (v == 0 and not allow_zero)):
            valid = "a number >= 0" if allow_zero else "a number > 0"
            raise self.err(table, key, f"{v!r} is invalid; expected {valid}")
        return float(v)


def parse_scene(text: str, path: str = "<scene>", base: Path | None = None) -> DesignScene:
    """Validate scene TOML ``text`` into a :class:`DesignScene` (see the module docstring)."""
    from twin.design.surface import load_3dm, preset

    ctx = _Ctx(path, text)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        m = re.search(r"line (\d+)", str(exc))
        where = f"{path}:{m.group(1)}" if m else path
        raise ConfigError(f"{where}: malformed TOML: {exc}") from None
    for key in data:
        if key not in _TABLES:
            raise ctx.err(key, None, f"unknown table; valid tables are {', '.join(sorted(_TABLES))}")
    for table, allowed in _TABLES.items():
        entries = data.get(table, {})
        entries = entries if isinstance(entries, list) else [entries]
        for e in entries:
            if not isinstance(e, dict):
                raise ctx.err(table, None, "must be a table")
            for k in e:
                if k not in allowed:
                    raise ctx.err(table, k, f"unknown key; valid keys are {', '.join(sorted(allowed))}")

    sc = data.get("scene", {})
    name = sc.get("name", Path(path).stem)
    if not isinstance(name, str) or not name:
        raise ctx.err("scene", "name", f"{name!r} must be a non-empty string")
    case = sc.get("case", "I")
    if case not in CASES:
        raise ctx.err("scene", "case", f"{case!r} is not a surface case; valid cases are {', '.join(CASES)}")
    rule = sc.get("support_rule", "stiff_at_support" if case == "IV" else "uniform")
    if rule not in SUPPORT_RULES:
        raise ctx.err("scene", "support_rule", f"{rule!r} is invalid; valid rules are {', '.join(SUPPORT_RULES)}")
    stock = sc.get("stock", "")
    if not isinstance(stock, str):
        raise ctx.err("scene", "stock", f"{stock!r} must be a preset name or a file path")
    if stock and base is not None and ("/" in stock or stock.endswith((".json", ".csv"))):
        stock = str((base / stock).resolve()) if not Path(stock).is_absolute() else stock

    if "surface" not in data:
        raise ConfigError(f"{path}: missing [surface] table (preset = one of arch, canopy, saddle, vault3, or file = \"x.3dm\")")
    srf = data["surface"]
    span = srf.get("span", "u")
    if span not in ("u", "v"):
        raise ctx.err("surface", "span", f"{span!r} is invalid; expected \"u\" or \"v\"")
    if ("preset" in srf) == ("file" in srf):
        raise ctx.err("surface", None, "give exactly one of preset = NAME or file = \"x.3dm\"")
    try:
        if "preset" in srf:
            surface_name = str(srf["preset"])
            nurbs = preset(surface_name)
        else:
            f = Path(str(srf["file"]))
            if not f.is_absolute() and base is not None:
                f = base / f
            idx = srf.get("index", 0)
            if not isinstance(idx, int) or isinstance(idx, bool) or idx < 0:
                raise ctx.err("surface", "index", f"{idx!r} must be an integer >= 0")
            surface_name = str(f)
            nurbs = load_3dm(f, idx)
    except DesignError as exc:
        if isinstance(exc, ConfigError):
            raise
        key = "preset" if "preset" in srf else "file"
        raise ctx.err("surface", key, str(exc)) from None

    sup = data.get("supports", [])
    if not isinstance(sup, list) or not sup:
        raise ConfigError(
            f"{path}: the surface has no supports; add at least one [[supports]] table with edge = one of {', '.join(SUPPORT_EDGES)}"
        )
    supports = []
    for s in sup:
        edge = s.get("edge")
        if edge not in SUPPORT_EDGES:
            raise ctx.err("supports", "edge", f"{edge!r} is invalid; valid edges are {', '.join(SUPPORT_EDGES)}")
        kind = s.get("kind", "linear")
        if kind not in ("linear", "curved"):
            raise ctx.err("supports", "kind", f"{kind!r} is invalid; expected \"linear\" or \"curved\"")
        rng = s.get("range", [0.0, 1.0])
        if (not isinstance(rng, list) or len(rng) != 2 or not all(isinstance(x, (int, float)) for x in rng)
                or not 0 <= rng[0] < rng[1] <= 1):
            raise ctx.err("supports", "range", f"{rng!r} is invalid; expected [lo, hi] with 0 <= lo < hi <= 1")
        supports.append(Support(edge=edge, kind=kind, range=(float(rng[0]), float(rng[1]))))
    ends = {"u": ("u0", "u1"), "v": ("v0", "v1")}[span]
    if not any(s.edge in ends for s in supports):
        raise ctx.err("supports", "edge", f"no support at a span end; the span {span!r} needs one on {ends[0]} or {ends[1]}")

    ld = data.get("loads", {})
    sw = ld.get("self_weight", True)
    if not isinstance(sw, bool):
        raise ctx.err("loads", "self_weight", f"{sw!r} must be true or false")
    loads = Loads(self_weight=sw, snow=ctx.number(ld, "loads", "snow", 0.0, allow_zero=True),
                  wind=ctx.number(ld, "loads", "wind", 0.0, positive=False))

    tl = data.get("tolerances", {})
    tol = Tolerances(width=ctx.number(tl, "tolerances", "width", 0.03),
                     length=ctx.number(tl, "tolerances", "length", 0.06),
                     overlap=ctx.number(tl, "tolerances", "overlap", 0.03, allow_zero=True))
    for k in ("width", "length", "overlap"):
        if getattr(tol, k) > 1.0:
            raise ctx.err("tolerances", k, f"{getattr(tol, k)!r} m is implausible; expected metres (e.g. 0.03)")

    cg = data.get("corrugation", {})
    count = cg.get("count", 0)
    if not isinstance(count, int) or isinstance(count, bool) or count < 0:
        raise ctx.err("corrugation", "count", f"{count!r} must be an integer >= 0 (0: from the analysis)")
    angle = ctx.number(cg, "corrugation", "flank_angle_deg", 40.0)
    if not 5.0 <= angle <= 70.0:
        raise ctx.err("corrugation", "flank_angle_deg", f"{angle!r} is invalid; expected 5 to 70 degrees")
    min_depth = ctx.number(cg, "corrugation", "min_depth", 0.05)
    depth_floor = 0.0
    if "depth_floor" in cg:
        depth_floor = ctx.number(cg, "corrugation", "depth_floor", 0.0, positive=False)
        if not 0.0 < depth_floor <= 1.0:
            raise ctx.err("corrugation", "depth_floor", f"{depth_floor!r} is invalid; expected a fraction of the "
                          "maximum depth, 0 < depth_floor <= 1 (omit it for no floor)")
        if sum(1 for e in {s.edge for s in supports} if e in ends) < 2:
            raise ctx.err("corrugation", "depth_floor", f"{depth_floor!r}: a depth floor applies to a span supported "
                          f"at both ends; this span {span!r} has a support on only one of {ends[0]}, {ends[1]} "
                          "(a cantilever tapers from its support: omit depth_floor)")

    return DesignScene(
        name=name, surface=nurbs, supports=tuple(supports), span=span, loads=loads, tolerances=tol,
        stock=stock, source=path, surface_name=surface_name, corrugations=count,
        flank_angle=math.radians(angle), min_depth=min_depth, depth_floor=depth_floor, case=case, support_rule=rule,
    )


def load_scene(path: str | Path) -> DesignScene:
    """Read and validate a scene file (``scenes/canopy.toml``)."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"{path}: no such scene file") from None
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read scene file ({exc.strerror})") from None
    return parse_scene(text, str(path), base=path.parent)


def span_surface(scene: DesignScene) -> Any:
    """The scene's surface as a :class:`twin.design.surface.SpanSurface` (span from a support)."""
    from twin.design.surface import NurbsSurface, SpanSurface

    start, end = ("u0", "u1") if scene.span == "u" else ("v0", "v1")
    edges = {s.edge for s in scene.supports}
    flip = end in edges and start not in edges
    return SpanSurface(NurbsSurface(scene.surface, scene.surface_name), scene.span, flip)

