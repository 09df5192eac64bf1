"""Shell finite elements for the structural evaluation of corrugated shells.

:mod:`twin.design.fe.mitc4` is the flat-shell element (vectorised, 6 DOF/node) with its
bending choices — MITC4 (Reissner–Mindlin) or DKQ (:mod:`twin.design.fe.dkq`, discrete
Kirchhoff) — and membrane choices — bilinear, bilinear + QM6 modes, or GQ12 with
drilling rotations (:mod:`twin.design.fe.gq12`); :mod:`twin.design.fe.model` the model,
assembly (stiffness pattern cached per mesh topology) and sparse Cholesky solution,
:mod:`twin.design.fe.mesh` structured meshing helpers, :mod:`twin.design.fe.panel` the
large-deflection strip of a flat panel, and :mod:`twin.design.fe.opensees` the same
model solved by OpenSeesPy — the trusted reference: ShellMITC4 equals MITC4 + bilinear,
ShellDKGQ equals DKQ + GQ12 (the structural evaluation's element).
"""

from twin.design.fe.model import ShellModel, ShellSolution, solve

__all__ = ["ShellModel", "ShellSolution", "solve"]
