"""twin.fab: fabrication data — bending physics, per-piece plans, DXF, KRL, cut list.

Modules (import the one you need; none imports anything heavy at module level):

* :mod:`twin.fab.tooling` — the die set (U20/U40/U60/U80) and punch, air-bend radius factors (one place each)
* :mod:`twin.fab.bending` — stroke <-> bend angle, inside radius, K-factor, bend allowance, die limits
* :mod:`twin.fab.springback` — elastic floor, calibrated table (JSON), compensation
* :mod:`twin.fab.force` — bending force; :mod:`twin.fab.robot` — robot capabilities (the push capacity, derived)
* :mod:`twin.fab.strokes` — the presses of the punch blade along a fold, the force of each
* :mod:`twin.fab.folds` — one fold planned, its die chosen (:func:`~twin.fab.folds.plan_fold`, ``choose_die``)
* :mod:`twin.fab.piece` — per-piece plan: drill rows, bolt sizes, marks, grip, folds, flat-pattern correction
  (:mod:`twin.fab.flat`); :mod:`twin.fab.relief` — fans of folds meeting on the outline: the relief hole,
  the die's clearance beside them
* :mod:`twin.fab.plan` — plan of a form-found solution: joints, flap folds, hole pairing in 3D
* :mod:`twin.fab.motion` — motion plan of a piece; :mod:`twin.fab.poses` — pose math, the arm's reach,
  marking placements; :mod:`twin.fab.krl` — KRL from a motion plan
* :mod:`twin.fab.dxf`, :mod:`twin.fab.cutlist` — drawings; :mod:`twin.fab.package` — ``FAB/`` on disk
* :mod:`twin.fab.cli` — ``twin fab bend|plan|springback``; :mod:`twin.fab.demo` — the demo stage
"""

__all__ = ["tooling", "bending", "springback", "force", "robot", "strokes", "folds", "piece", "flat", "relief", "plan",
           "motion", "poses", "krl", "dxf", "cutlist", "package", "cli", "demo"]
