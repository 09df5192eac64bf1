"""The reference solver: the same :class:`ShellModel` solved by OpenSeesPy.

OpenSees' ``ShellMITC4`` and ``ShellDKGQ`` with an ``ElasticMembranePlateSection`` are
trusted, independently written implementations of twin's MITC4 (``bending="mitc4",
membrane="bilinear"``) and DKQ + GQ12 (``bending="dkq", membrane="gq12"``) elements;
twin's own solver is checked against them in the tests and the benchmark.  OpenSeesPy is a
test/benchmark dependency only (the ``test`` extra).
"""

from __future__ import annotations

import numpy as np

from twin.design.fe.model import DOF, ShellModel

__all__ = ["solve_opensees"]

_VERBOSE = False


def solve_opensees(model: ShellModel, element: str = "ShellMITC4", nonlinear: bool = False, steps: int = 10,
                   tol: float = 1e-6, max_iter: int = 100, rigid_joints: bool = False) -> np.ndarray:
    """Nodal displacements (n, 6) of ``model`` computed by OpenSeesPy.

    Args:
        element: ``"ShellMITC4"`` or ``"ShellDKGQ"`` (the elements twin's solver implements) or
            ``"ASDShellQ4"`` (an independent formulation by ASDEA, which also has a
            corotational large-displacement kinematics).
        nonlinear: geometrically nonlinear analysis (ASDShellQ4 ``-corotational``,
            full Newton, the load applied in ``steps`` equal increments); the zero-length
            joint springs act in the global axes (their relative motion stays small).
            Captures membrane action of thin sheet at deflections of many thicknesses.
        rigid_joints: join the spring node pairs by ``equalDOF`` instead (all six DOFs).
    Raises:
        RuntimeError: the analysis did not converge (at the load fraction reached).
    """
    import openseespy.opensees as ops

    if nonlinear and element != "ShellNLDKGQ":
        element = "ASDShellQ4"

    ops.wipe()
    ops.model("basic", "-ndm", 3, "-ndf", 6)
    for i, (x, y, z) in enumerate(model.nodes):
        ops.node(i + 1, float(x), float(y), float(z))
    for i, row in enumerate(model.fixed):
        if row.any():
            ops.fix(i + 1, *[int(v) for v in row])
    # one section per distinct material/thickness
    sections: dict[tuple, int] = {}
    for e, q in enumerate(model.quads):
        key = (model.E[e], model.nu[e], model.t[e], model.rho[e])
        if key not in sections:
            sections[key] = len(sections) + 1
            ops.section("ElasticMembranePlateSection", sections[key], *map(float, key))
        extra = ["-corotational"] if nonlinear and element == "ASDShellQ4" else []
        ops.element(element, e + 1, *[int(n) + 1 for n in q], sections[key], *extra)
    if rigid_joints and model.springs is not None and len(model.springs):
        for a, b in model.springs:
            ops.equalDOF(int(a) + 1, int(b) + 1, 1, 2, 3, 4, 5, 6)
    elif model.springs is not None and len(model.springs):
        for k, ((a, b), kk) in enumerate(zip(model.springs, model.spring_stiffness)):
            mats = []
            for d in range(DOF):
                tag = 100000 + k * DOF + d
                ops.uniaxialMaterial("Elastic", tag, float(kk[d]))
                mats.append(tag)
            ops.element("zeroLength", 500000 + k, int(a) + 1, int(b) + 1, "-mat", *mats, "-dir", 1, 2, 3, 4, 5, 6)
    ops.timeSeries("Linear" if nonlinear else "Constant", 1)  # load factor ramps with the steps
    ops.pattern("Plain", 1, 1)
    f = model.load_vector().reshape(-1, DOF)
    for i, row in enumerate(f):
        if np.any(row != 0):
            ops.load(i + 1, *map(float, row))
    ops.system("UmfPack" if nonlinear else "SparseGeneral")
    ops.numberer("RCM")
    ops.constraints("Transformation" if rigid_joints else "Plain")
    if nonlinear:
        ops.test("NormDispIncr", tol, max_iter, 2 if _VERBOSE else 0)
        ops.algorithm("KrylovNewton")
        ops.integrator("LoadControl", 1.0 / steps)
        ops.analysis("Static")
        for k in range(steps):
            if ops.analyze(1) != 0:
                ops.wipe()
                raise RuntimeError(f"OpenSees nonlinear analysis did not converge at load fraction {(k + 1) / steps:.2f}")
    else:
        ops.algorithm("Linear")
        ops.integrator("LoadControl", 1.0)
        ops.analysis("Static")
        if ops.analyze(1) != 0:
            raise RuntimeError("OpenSees analysis failed")
    u = np.array([ops.nodeDisp(i + 1) for i in range(len(model.nodes))])
    ops.wipe()
    return u

