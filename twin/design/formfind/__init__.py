"""Goal-based form-finding of corrugated shells (the paper's Kangaroo2 step, made faster).

A :class:`FormModel` (3D mesh of folded pieces + their flat patterns + stock outlines +
target surface) becomes goal groups (:mod:`.goals`: planarity, isometry to the flat pattern,
fold angles, mountain/valley, pull to target, smooth corrugation, stock limit with overlap
flaps, edge matching, line ratios, usage) on one point array, solved by

- :class:`ProjectiveSolver` — local-global with a prefactored sparse matrix (SuperLU),
  L-BFGS-accelerated (default, from a metric softer on the hard goals), Anderson-accelerated
  or plain; and
- :class:`DynamicRelaxationSolver` — plain explicit kinetic-damping dynamic relaxation on
  the same goals (the reference);

The projections run compiled (numba, :mod:`.kernels`) with the numpy versions in
:mod:`.goals`/:mod:`.goals2d` as the reference and fallback (``TWIN_FORMFIND_JIT=0``).
:func:`form_find` runs either solver and reports residuals; :func:`to_record` makes the
:class:`twin.records.formfind.FormFound` record; :mod:`.bridge` builds the model from a
:class:`twin.records.design.MeshGraph` and a target surface.
"""

import importlib

_WHERE = {
    "FormModel": "model", "PieceSpec": "model", "Weights": "model", "build": "model",
    "GoalSystem": "system",
    "ProjectiveSolver": "projective", "StopRule": "projective", "SolveResult": "projective",
    "DynamicRelaxationSolver": "dynamic_relaxation",
    "FormResult": "solve", "form_find": "solve", "to_record": "solve", "SOLVERS": "solve",
    "STOPS": "solve", "FAST": "bridge",
    "residuals": "residuals",
    "model_from_graph": "bridge", "form_find_graph": "bridge", "write_formfound": "bridge",
}


def __getattr__(name: str):
    """Import on first use, so ``twin --help`` (which imports :mod:`.cli`) stays light."""
    if name in _WHERE:
        mod = importlib.import_module(f"twin.design.formfind.{_WHERE[name]}")
        return getattr(mod, name)
    raise AttributeError(f"module 'twin.design.formfind' has no attribute {name!r}")


__all__ = [
    "FormModel",
    "PieceSpec",
    "Weights",
    "build",
    "GoalSystem",
    "ProjectiveSolver",
    "DynamicRelaxationSolver",
    "StopRule",
    "SolveResult",
    "FormResult",
    "form_find",
    "to_record",
    "residuals",
    "SOLVERS",
    "STOPS",
    "FAST",
    "model_from_graph",
    "form_find_graph",
    "write_formfound",
]
