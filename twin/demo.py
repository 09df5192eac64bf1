"""``twin demo``: the main job, every stage that exists, on the bundled defaults.

Stages run in order and share a :class:`DemoContext`; each stage lives in its own
package as ``twin/<stage>/demo.py`` with a ``run(ctx)`` function, and is listed in
:data:`STAGES`.  Everything is written under ``--out`` (default ``./out``), the inventory
into ``OUT/twin.db`` unless ``--db`` is given.  ``--quick`` shrinks every stage for tests.
"""

from __future__ import annotations

import argparse
import importlib
import json
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

__all__ = ["DemoContext", "STAGES", "register", "run_demo"]

#: ``(name, module)`` of each demo stage, in pipeline order.
STAGES: list[tuple[str, str]] = [
    ("stock", "twin.stock.demo"),
    ("vision", "twin.vision.demo"),
    ("design", "twin.design.demo"),
    ("optimise", "twin.design.optimize.demo"),
    ("calibrate", "twin.sim.calibrate_demo"),  # spring-back test bends: fab compensates with them
    ("fab", "twin.fab.demo"),
    ("comms", "twin.comms.demo"),
    ("sim", "twin.sim.demo"),
]


@dataclass
class DemoContext:
    """What the demo stages share.

    Attributes:
        out: output directory (created).
        db: inventory database URL or path.
        seed: seed for every stochastic stage.
        quick: small sizes (tests, smoke runs).
        results: per-stage summaries, written to ``OUT/summary.json``.
        state: objects later stages need (stock file paths, layouts, plans ...).
    """

    out: Path
    db: str
    seed: int = 0
    quick: bool = False
    results: dict[str, Any] = field(default_factory=dict)
    state: dict[str, Any] = field(default_factory=dict)

    def log(self, msg: str) -> None:
        print(f"[demo] {msg}", flush=True)


def run_demo(out: Path, db: str | None = None, seed: int = 0, quick: bool = False,
             only: list[str] | None = None) -> DemoContext:
    from twin.records import write_json_atomic

    out.mkdir(parents=True, exist_ok=True)
    ctx = DemoContext(out=out, db=db or str(out / "twin.db"), seed=seed, quick=quick)
    for name, module in STAGES:
        if only and name not in only:
            continue
        t0 = time.perf_counter()
        ctx.log(f"stage {name} ...")
        importlib.import_module(module).run(ctx)
        dt = time.perf_counter() - t0
        ctx.results.setdefault(name, {})["seconds"] = round(dt, 3)
        ctx.log(f"stage {name} done in {dt:.1f} s")
    write_json_atomic(out / "summary.json", ctx.results)
    ctx.log(f"summary: {out / 'summary.json'}")
    return ctx


def _cmd_demo(args: argparse.Namespace) -> int:
    db = args.db if getattr(args, "db_given", False) else None
    ctx = run_demo(Path(args.out), db=db, seed=args.seed, quick=args.quick,
                   only=args.stages.split(",") if args.stages else None)
    print(json.dumps({k: v for k, v in ctx.results.items()}, indent=1))
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    from twin.cli import common

    p = sub.add_parser("demo", parents=[common()], help="run every stage on the bundled defaults, writing into ./out")
    p.add_argument("--out", default="out", help="output directory (default: ./out)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--quick", action="store_true", help="small sizes (smoke test)")
    p.add_argument("--stages", default=None, help="comma-separated subset of stages: " + ",".join(n for n, _ in STAGES))
    p.set_defaults(func=_cmd_demo)
