"""Demo stage ``design``: lay out the arch and the canopy from their stocks.

For each of ``scenes/arch.toml`` (stock ``arch-60``) and ``scenes/canopy.toml`` (stock
``canopy-243``): the grouping search, the mesh graph and the layout picture under
``OUT/design/<scene>/`` (and form-finding when that package offers its hook, see
:mod:`twin.design.cli`; with ``--quick`` only the arch is form-found).  Later stages find ``ctx.state["design"][<scene>]`` =
``{"layout": Layout, "graph": MeshGraph, "scene": DesignScene, "dir": Path}``.

The layouts have twist folds (``GroupingParams.twist_fold``, 5 mm: a diagonal fold in every
face the placement warps beyond it).  Without ``--quick`` the canopy is also laid out without
them into ``OUT/design/canopy-no-twist/``, and the log says how much of its shell each form
keeps (``shell_area_ratio``): without them the form contracts (BENCHMARKS.md "how much of the
shell the form keeps").  Later stages use the default layouts.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["run", "SCENES"]

SCENES = ("arch", "canopy")


def run(ctx) -> None:
    from twin.design.cli import run_layout
    from twin.records import Layout, MeshGraph, read_json
    from twin.design.scene import load_scene
    from twin.errors import FormFindingError

    root = Path(__file__).resolve().parents[2] / "scenes"
    res, state = {}, {}
    for name in SCENES:
        out = ctx.out / "design" / name
        try:
            # --quick: form-find the small arch only (the canopy's form-finding takes seconds)
            summary = run_layout(root / f"{name}.toml", out, None, ctx.seed, formfind=not ctx.quick or name == "arch")
        except FormFindingError as exc:  # keep the layout; say why there is no 3D form
            summary = run_layout(root / f"{name}.toml", out, None, ctx.seed, formfind=False)
            summary["formfind_error"] = str(exc)
        res[name] = summary
        state[name] = {"layout": Layout.from_dict(read_json(out / "layout.json")),
                       "graph": MeshGraph.from_dict(read_json(out / "meshgraph.json")),
                       "scene": load_scene(root / f"{name}.toml"), "dir": out}
        ctx.log(f"design {name}: {summary['placed']} pieces in {summary['strips']} strips, "
                f"{summary['seconds']:.2f} s, branching {summary['branching']}")
    if not ctx.quick:  # the canopy without twist folds, beside the default
        from twin.records import GroupingParams

        flat = run_layout(root / "canopy.toml", ctx.out / "design" / "canopy-no-twist", None, ctx.seed,
                          params=GroupingParams(twist_fold=0.0))
        res["canopy-no-twist"] = flat
        kept = [r.get("residuals", {}).get("shell_area_ratio") for r in (res["canopy"], flat)]
        if None not in kept:
            ctx.log(f"design canopy: the form keeps {kept[0]:.2f} of its shell with twist folds "
                    f"({GroupingParams.twist_fold * 1e3:g} mm, {res['canopy']['mesh']['folds'] - flat['mesh']['folds']} "
                    f"folds more); {kept[1]:.2f} without -> {ctx.out / 'design' / 'canopy-no-twist'}")
    ctx.results["design"] = res
    ctx.state["design"] = state
