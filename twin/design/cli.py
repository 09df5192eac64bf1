"""``twin design layout``: grouping search + mesh graph for a scene, written to a directory.

``twin design layout --scene scenes/canopy.toml [--stock FILE_OR_DB_OR_PRESET] [--seed 0]
[--params PARAMS.json] --out DIR`` writes

* ``DIR/layout.json`` — the :class:`twin.records.Layout` (``{"strips": [[{"piece_id",
  "mirrored", "fold_lines", ...}]], "unused": [...], ...}``, piece-frame m; ``fold_lines``
  are the staggering's, across the piece);
* ``DIR/meshgraph.json`` — the :class:`twin.records.MeshGraph`: its ``fold_edges`` are every
  fold, a branch transition's diagonal fan folds too (and ``formfound.json``'s pieces'
  ``fold_lines``, as form-found);
* ``DIR/layout.png`` — the unrolled strips, pieces coloured by metal, the mesh graph's fold
  lines red (mountain) / blue dashed (valley), mirrored pieces hatched;
* ``DIR/meshgraph3d.png`` — the mesh graph's initial 3D placement;
* when the form-finding package offers the hook ``twin.design.formfind.write_formfound(graph,
  scene, pieces) -> writer`` (it form-finds, raising :class:`twin.errors.FormFindingError` on
  failure, and returns ``writer(out_dir) -> list of file names`` that writes
  ``formfound.json`` and ``formfound.obj``): those files and ``formfound.png`` (3D view).

Every file is written only after the whole computation succeeded, each atomically.
"""

from __future__ import annotations

import argparse
import importlib
import json
from pathlib import Path

__all__ = ["register", "load_pieces", "DesignInputs", "plot_layout", "mesh3d_figure", "plot_mesh3d", "run_layout"]

METAL_COLOURS = {"galvanized_steel": "#9aa5ad", "stainless_steel": "#d6dbe0", "aluminium": "#c3d4e8",
                 "copper": "#c87533"}


def load_pieces(spec: str, seed: int = 0, base: Path | None = None):
    """Pieces and classifications from a stock file, a preset name or an inventory database.

    Returns ``(pieces, classifications or None)``; an inventory gives its available pieces
    with their stored classifications.
    """
    from twin.errors import ConfigError

    p = Path(spec)
    if p.suffix.lower() in (".json", ".csv"):
        from twin.stock.io import load_stock

        if not p.is_absolute() and not p.exists() and base is not None and (base / p).exists():
            p = base / p
        return load_stock(p), None
    from twin.stock import synth

    if spec in synth.PRESETS or spec.startswith("random-"):
        return synth.synthesize(spec, seed), None
    if "://" in spec or p.suffix.lower() in (".db", ".sqlite", ".sqlite3") or p.exists():
        from twin.stock.inventory import Inventory

        with Inventory.open(spec, create=False) as inv:
            items = inv.query(state="available")
        pieces = [it.piece for it in items]
        cls = [it.classification for it in items]
        return pieces, (cls if all(c is not None for c in cls) else None)
    raise ConfigError(f"--stock {spec!r}: not a stock file (.json/.csv), a database or a preset; "
                      f"valid presets are {', '.join(n for n in synth.PRESETS if n != 'random-N')}, random-N")


class DesignInputs:
    """A scene and its stock, loaded once: everything a grouping + mesh graph run on it needs.

    The one place the chain scene → stock → grouping → mesh graph is written
    (``twin design layout``, the generative loop's evaluator, the selection's refinement
    and ``twin evaluate`` all go through it).  Classifying the stock costs about 0.2 s
    (canopy-243): it happens once, on first use, not per grouping.

    Attributes:
        scene_path: the scene TOML; scene: the :class:`DesignScene`.
        spec: the stock as given (file, inventory or preset; default the scene's).
        pieces: the stock pieces; by_id: id → piece; outlines: id → outline (m).
    Raises:
        ConfigError: the scene names no stock and none is given; the stock spec is unknown.
    """

    def __init__(self, scene_path: str | Path, stock: str | None = None, seed: int = 0):
        from twin.design.scene import load_scene
        from twin.errors import ConfigError

        self.scene_path = str(scene_path)
        self.scene = load_scene(scene_path)
        self.spec = stock or self.scene.stock
        if not self.spec:
            raise ConfigError(f"{scene_path}: the scene names no stock; give --stock FILE_OR_DB_OR_PRESET")
        self.pieces, self._cls = load_pieces(self.spec, seed, Path(scene_path).parent)
        self.by_id = {p.id: p for p in self.pieces}
        self.outlines = {p.id: p.outline for p in self.pieces}

    @property
    def classifications(self):
        """The stock's classifications (the inventory's stored ones, else computed once)."""
        if self._cls is None:
            from twin.stock.classify import classify_many

            self._cls = classify_many(list(self.pieces))
        return self._cls

    def layout(self, params):
        """Grouping search and mesh graph for ``params``: ``(Layout, MeshGraph)``.

        Raises:
            DesignInfeasible: the stock cannot fill the surface with these parameters.
        """
        from twin.design.grouping import group
        from twin.design.meshgraph import build_mesh_graph

        layout = group(self.scene, self.pieces, self.classifications, params)
        return layout, build_mesh_graph(layout, self.scene, self.outlines)


def plot_layout(layout, graph, path: Path, title: str = "") -> Path:
    """The 2D layout picture (PNG): strips side by side, unrolled, pieces coloured by metal,
    with the graph's fold lines (staggering and a branch transition's fan) when it is given."""
    import cv2
    import matplotlib
    import numpy as np

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.patches import Polygon

    specs = layout.specs
    widths = [max(sp.widths) for sp in specs]
    x0 = [0.0]
    for w in widths[:-1]:
        x0.append(x0[-1] + w + 0.04)
    fig_w = min(24.0, 2.0 + 1.6 * sum(widths) + 0.2 * len(specs))
    fig_h = min(16.0, 2.0 + 2.2 * max(sp.length for sp in specs))
    fig, ax = plt.subplots(figsize=(fig_w, fig_h), dpi=90)
    folds_of: dict[int, list] = {}  # piece -> its fold edges (staggering and a transition's fan)
    if graph is not None:
        for f in graph.fold_edges:
            folds_of.setdefault(graph.vertex_piece[f.v0], []).append(f)
    keys = list(graph.pieces) if graph is not None else []
    for s, row in enumerate(layout.strips):
        cx = x0[s] + widths[s] / 2
        for p in row:
            w0, w1 = p.required_widths
            y0, y1 = p.start, p.start + p.length
            poly = [(cx - w0 / 2, y0), (cx + w0 / 2, y0), (cx + w1 / 2, y1), (cx - w1 / 2, y1)]
            ax.add_patch(Polygon(poly, closed=True, fc=METAL_COLOURS.get(p.metal, "#eeeeee"), ec="k", lw=0.6,
                                 hatch="//" if p.mirrored else None, alpha=0.9))
            ax.text(cx, 0.5 * (y0 + y1), p.key, ha="center", va="center", fontsize=5, rotation=90)
            pi = keys.index(p.key) if p.key in keys else None
            if pi is not None:  # the graph's folds, from the piece frame into the picture's trapezoid
                H = cv2.getPerspectiveTransform(np.asarray(p.quad, np.float32), np.asarray(poly, np.float32))
                lines = [(np.asarray([graph.vertices_2d[f.v0], graph.vertices_2d[f.v1]], float), f.kind)
                         for f in folds_of.get(pi, [])]
                lines = [(cv2.perspectiveTransform(ab[None].astype(np.float64), H)[0], k) for ab, k in lines]
            else:
                lines = []
                for tl, tr in p.fold_stations:
                    fl = (tl - y0) / max(p.length, 1e-9)
                    fr = (tr - y0) / max(p.length, 1e-9)
                    wl = (1 - fl) * w0 + fl * w1
                    wr = (1 - fr) * w0 + fr * w1
                    lines.append((np.array([[cx - wl / 2, tl], [cx + wr / 2, tr]]), "mountain"))
            for ab, kind in lines:
                ax.plot(ab[:, 0], ab[:, 1], color="red" if kind == "mountain" else "blue",
                        ls="-" if kind == "mountain" else "--", lw=1.0)
        ax.text(cx, -0.08, f"{s}", ha="center", va="top", fontsize=6)
    for m, c in METAL_COLOURS.items():
        ax.plot([], [], "s", color=c, label=m.replace("_", " "))
    ax.plot([], [], "r-", label="mountain fold")
    ax.plot([], [], "b--", label="valley fold")
    ax.legend(loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=7, framealpha=0.9)
    ax.set_xlim(-0.1, x0[-1] + widths[-1] + 0.1)
    ax.set_ylim(-0.2, max(sp.length for sp in specs) + 0.1)
    ax.set_aspect("equal")
    ax.set_xlabel("strips (unrolled flanks), m")
    ax.set_ylabel("station along the span from the support, m")
    ax.set_title(title or f"{layout.scene}: {len(layout.placed())} pieces in {len(specs)} strips, "
                 f"cost {layout.cost:.2f} m², unused {len(layout.unused)}", fontsize=9)
    fig.tight_layout()
    return _save_figure(fig, path)


def _save_figure(fig, path: Path) -> Path:
    """Write a matplotlib figure as PNG via a temporary file and rename; closes the figure."""
    import matplotlib.pyplot as plt

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp.png")
    fig.savefig(tmp)
    plt.close(fig)
    tmp.replace(path)
    return path


def mesh3d_figure(vertices, faces, facecolors, title: str = "", colorbar=None, figsize=(8, 6), linewidth=0.3):
    """A 3D view of a mesh (matplotlib figure): equal axes, the one camera every picture uses.

    Args:
        vertices: (V, 3) m; faces: polygons (vertex indices).
        facecolors: one colour per face (any matplotlib colour, e.g. RGBA rows).
        colorbar: ``(ScalarMappable, label)`` to draw a colour bar, or None.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    V = np.asarray(vertices, dtype=float)
    fig = plt.figure(figsize=figsize, dpi=100)
    ax = fig.add_subplot(111, projection="3d")
    # autolim=False: the limits are set below; matplotlib 3.11 pads ragged faces (quads and
    # pentagons) with np.empty and autoscales over the padding too, so the axis limits were
    # now and then garbage (inf: "Axis limits cannot be NaN or Inf", a flaky CI failure)
    ax.add_collection3d(Poly3DCollection([V[list(f)] for f in faces], facecolors=list(facecolors),
                                         edgecolors="k", linewidths=linewidth, alpha=0.95), autolim=False)
    lo, hi = V.min(0), V.max(0)
    c, r = 0.5 * (lo + hi), 0.5 * float(np.max(hi - lo))
    ax.set_xlim(c[0] - r, c[0] + r)
    ax.set_ylim(c[1] - r, c[1] + r)
    ax.set_zlim(c[2] - r, c[2] + r)
    ax.view_init(elev=28, azim=-60)
    ax.set_xlabel("x, m")
    ax.set_ylabel("y, m")
    ax.set_zlabel("z, m")
    if colorbar is not None:
        fig.colorbar(colorbar[0], ax=ax, shrink=0.6, pad=0.12, label=colorbar[1])
    ax.set_title(title, fontsize=9)
    return fig


def plot_mesh3d(vertices, faces, face_metal, path: Path, title: str = "") -> Path:
    """A 3D view (PNG) of a mesh: faces coloured by metal, edges drawn."""
    return _save_figure(mesh3d_figure(vertices, faces, [METAL_COLOURS.get(m, "#dddddd") for m in face_metal], title),
                        path)


def run_layout(scene_path: str | Path, out: str | Path, stock: str | None = None, seed: int = 0,
               params=None, formfind: bool = True) -> dict:
    """Lay out ``scene_path`` into ``out``; returns a JSON-able summary (see the module docstring)."""
    from dataclasses import replace

    from twin.design.meshgraph import mesh_summary
    from twin.records import GroupingParams, write_json_atomic

    inp = DesignInputs(scene_path, stock, seed)
    scene, pieces, spec = inp.scene, inp.pieces, inp.spec
    layout, graph = inp.layout(replace(params or GroupingParams(), seed=seed))
    out = Path(out)
    summary = {"scene": scene.name, "stock": spec, "pieces_in_stock": len(pieces), "placed": len(layout.placed()),
               "unused": len(layout.unused), "cost_m2": round(layout.cost, 4), "strips": len(layout.specs),
               **{k: layout.stats[k] for k in ("branching", "seconds", "nodes", "support_depth")},
               "mesh": mesh_summary(graph)}
    ff = None
    if formfind:
        ff = _try_formfind(graph, scene, pieces)
    write_json_atomic(out / "layout.json", layout.to_dict())
    write_json_atomic(out / "meshgraph.json", graph.to_dict())
    plot_layout(layout, graph, out / "layout.png")
    face_metal = [graph.piece_metal[p] for p in graph.face_piece]
    plot_mesh3d(graph.vertices_3d, graph.faces, face_metal, out / "meshgraph3d.png",
                f"{scene.name}: mesh graph, initial placement on the corrugated target")
    files = ["layout.json", "meshgraph.json", "layout.png", "meshgraph3d.png"]
    if ff is not None:
        files += ff(out)
        rec = getattr(ff, "record", None)
        if rec is not None and rec.faces:
            metals = [graph.piece_metal[graph.pieces.index(rec.pieces[i].key)] if rec.pieces[i].key in graph.pieces
                      else "" for i in rec.face_piece]
            plot_mesh3d(rec.vertices, rec.faces, metals, out / "formfound.png",
                        f"{scene.name}: form-found shell")
            files.append("formfound.png")
            summary["residuals"] = rec.residuals
        summary["formfound"] = True
    else:
        summary["formfound"] = False
    summary["files"] = files
    return summary


def _try_formfind(graph, scene, pieces):
    """Form-finding hook: ``twin.design.formfind.write_formfound`` when that package offers it."""
    hook = None
    for mod in ("twin.design.formfind.bridge", "twin.design.formfind"):
        try:
            hook = getattr(importlib.import_module(mod), "write_formfound", None)
        except ImportError:
            continue
        if hook is not None:
            break
    if hook is None:
        return None
    return hook(graph, scene, pieces)  # form-finds now; the returned writer writes the files


#: the grouping parameters a params file may not set outside these ranges: (name, lowest,
#: lowest allowed too, what is valid); the rest are weights, tie-breaks and switches
_PARAM_RANGES = (("corrugations", 0, True, "0 (the scene's) or more"), ("max_branch", 1, True, ">= 1"),
                 ("max_lanes", 1, True, ">= 1"), ("max_nodes", 1, True, ">= 1"), ("beam", 1, True, ">= 1"),
                 ("restarts", 1, True, ">= 1"), ("improve_nodes", 0, True, ">= 0"),
                 ("complete_nodes", 0, True, ">= 0"), ("depth_scale", 0.0, False, "> 0"),
                 ("min_length", 0.0, False, "> 0 m"), ("min_fold_gap", 0.0, True, ">= 0 m"),
                 ("max_trim", 0.0, True, ">= 0 m"), ("width_trim", 0.0, True, ">= 0 m"),
                 ("twist_fold", 0.0, True, ">= 0 m, 0 for off"), ("width_tol", 0.0, True, ">= 0 m, 0 for the scene's"),
                 ("length_tol", 0.0, True, ">= 0 m, 0 for the scene's"), ("flank_angle", 0.0, True, ">= 0 rad, 0 for the scene's"))


def params_error(params) -> str:
    """What is wrong with a :class:`~twin.records.GroupingParams` read from a file, in one
    phrase naming the field, its value and what is valid, or ``""``."""
    import math

    for name, lo, inclusive, valid in _PARAM_RANGES:
        v = getattr(params, name)
        if not (isinstance(v, (int, float)) and math.isfinite(v) and (v >= lo if inclusive else v > lo)):
            return f"{name}: {v!r} is invalid (must be {valid})"
    for a in params.split_at:
        if not (isinstance(a, (int, float)) and 0.0 < a < 1.0):
            return f"split_at: {a!r} is invalid (span parameters strictly between 0 and 1)"
    return ""


def _cmd_layout(args: argparse.Namespace) -> int:
    from twin.records import GroupingParams

    from twin.errors import ConfigError, RecordError

    params = GroupingParams()
    if args.params:
        from twin.records import read_json

        try:
            params = GroupingParams.from_dict(read_json(args.params))
        except RecordError as exc:
            msg = str(exc)
            raise RecordError(msg if msg.startswith(str(args.params)) else f"{args.params}: {msg}") from None
        bad = params_error(params)
        if bad:
            raise ConfigError(f"{args.params}: {bad}")
    seed = params.seed if args.seed is None else args.seed
    summary = run_layout(args.scene, args.out, args.stock, seed, params, formfind=not args.no_formfind)
    print(json.dumps(summary, indent=1))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from twin.cli import common

    p = sub.add_parser("design", help="target surfaces, grouping search, mesh graph")
    p.set_defaults(func=None, _parser=p)
    dsub = p.add_subparsers(dest="design_command", metavar="COMMAND")
    q = dsub.add_parser("layout", parents=[common()], help="group stock pieces onto a scene's surface")
    q.add_argument("--scene", required=True, help="scene TOML (scenes/canopy.toml)")
    q.add_argument("--stock", default=None, help="stock file (.json/.csv), inventory database, or preset (default: the scene's)")
    q.add_argument("--seed", type=int, default=None, help="search seed (default: the params file's, else 0)")
    q.add_argument("--params", default=None, help="GroupingParams JSON (the search's knobs)")
    q.add_argument("--no-formfind", action="store_true", help="grouping and mesh graph only")
    q.add_argument("--out", required=True, help="output directory")
    q.set_defaults(func=_cmd_layout)
    global DESIGN_SUBPARSERS
    DESIGN_SUBPARSERS = dsub


#: The ``twin design`` subparsers (other design modules may add commands after register()).
DESIGN_SUBPARSERS = None
