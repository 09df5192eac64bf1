"""Small arch runs shared by the optimize tests (each module builds its own)."""

from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
ARCH = str(ROOT / "scenes" / "arch.toml")


def _arch_run(tmp_path_factory, formfind: str, pop: int, gen: int):
    """A seed-0 arch run in ``formfind`` mode with the meta ``twin design run`` leaves:
    ``(run dir, archive, evaluator, every feasible candidate ranked)``."""
    from twin.design.optimize.driver import RunConfig, pareto, run
    from twin.design.optimize.evaluator import DesignEvaluator

    out = tmp_path_factory.mktemp(formfind) / "arch"
    ev = DesignEvaluator(ARCH, seed=0, formfind=formfind)
    a = run(ev, out, RunConfig(pop=pop, gen=gen, seed=0), workers=1)
    a.set_meta("evaluator", {"scene_path": ARCH, "stock": None, "seed": 0, "formfind_seconds": None,
                             "formfind": formfind})
    return out, a, ev, pareto(a, all_ranks=True)  # refine_front takes any ranked list


@pytest.fixture(scope="module")
def small_run(tmp_path_factory):
    """A fast run (pop 8 × 2 generations): its front is the one refinement is for."""
    run = _arch_run(tmp_path_factory, "fast", 8, 2)
    assert len(run[3]) >= 2, "a small arch run has feasible candidates"
    return run


@pytest.fixture(scope="module")
def screened_run(tmp_path_factory):
    """A screened run (the loop's default mode; pop 4 × 1 generation)."""
    return _arch_run(tmp_path_factory, "screen", 4, 1)
