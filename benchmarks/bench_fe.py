"""Shell FE benchmark: twin's vectorised shell solver against OpenSeesPy.

Solves a corrugated arch of about 2,000 quads (self-weight + 0.8 kPa snow) with both
solvers in the same run, for both element pairs: plain MITC4 against ShellMITC4 and
DKQ + GQ12 (the structural evaluation's element) against ShellDKGQ; prints the time of
each (median of repeats; twin's with the stiffness pattern built afresh each time, as
for a new candidate mesh), their ratio, and the largest difference in displacement
relative to the largest displacement.

    .venv/bin/python benchmarks/bench_fe.py [--quads 2000] [--repeat 5]

With ``--canopy DIR`` (a ``twin design layout`` directory) and ``--scene``, the structural
diagnosis of that form-found shell instead: FE time per candidate (refine 1, CPU), the
structural-line deflection at refine 1..4 with the observed order of convergence, the
corrugation as a beam (section EI(x) sliced from the mesh, cantilever by double
integration), the widest flat panel as a large-deflection strip, sensitivities (sheets
thicker, rigid joints) and the support trend (depth and stiffness against distance).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np

from twin.design.fe import ShellModel, solve
from twin.design.fe.mesh import corrugated_arch
from twin.design.fe.opensees import solve_opensees


def build(target_quads: int, **element) -> ShellModel:
    n_waves = 6
    ns = 2
    across = n_waves * 4 * ns
    nx = max(4, round(target_quads / across))
    nodes, quads, feet = corrugated_arch(n_waves=n_waves, span=3.0, rise=0.8, depth=0.1, wave_width=0.2, nx=nx, ns=ns)
    fixed = np.zeros((len(nodes), 6), bool)
    fixed[feet] = True
    t = np.where(np.arange(len(quads)) % 3 == 0, 0.001, 0.0015)
    return ShellModel(nodes, quads, 200e9, 0.3, t, 7850.0, 250e6, fixed, area_load_z=np.full(len(quads), 800.0), **element)


def fresh(fn):
    """fn with twin's per-topology stiffness-pattern cache emptied first (a new mesh)."""
    from twin.design.fe.model import _PATTERNS

    def run():
        _PATTERNS.clear()
        return fn()

    return run


def timed(fn, repeat):
    """Result, median wall time and median CPU time of this process (s)."""
    out, times, cpu = None, [], []
    for _ in range(repeat):
        t0, c0 = time.perf_counter(), time.process_time()
        out = fn()
        times.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return out, statistics.median(times), statistics.median(cpu)


def _sections(V, F, fp, Ep, tp, rho, xs):
    """Per station x (the canopy's span runs along x from its support): EI (N·m²), width
    (m) and mass per length (kg/m) of the mesh's cross-section (polyline, per-piece E·t)."""
    out = []
    for x0 in xs:
        segs = []
        for f, face in enumerate(F):
            P = V[list(face)]
            s = P[:, 0] - x0
            pts = [P[i] + (P[(i + 1) % len(P)] - P[i]) * s[i] / (s[i] - s[(i + 1) % len(P)])
                   for i in range(len(P)) if (s[i] <= 0 < s[(i + 1) % len(P)]) or (s[(i + 1) % len(P)] <= 0 < s[i])]
            if len(pts) == 2:
                segs.append((pts[0], pts[1], fp[f]))
        if not segs:
            out.append((x0, np.nan, 0.0, 0.0))
            continue
        L = np.array([np.hypot(*(b - a)[1:]) for a, b, _ in segs])
        zm = np.array([(a[2] + b[2]) / 2 for a, b, _ in segs])
        dz = np.array([b[2] - a[2] for a, b, _ in segs])
        p = np.array([q for _, _, q in segs])
        Et = Ep[p] * tp[p]
        zc = (Et * L * zm).sum() / (Et * L).sum()
        ys = np.concatenate([[a[1], b[1]] for a, b, _ in segs])
        out.append((x0, float((Et * L * ((zm - zc) ** 2 + dz**2 / 12)).sum()), float(np.ptp(ys)),
                    float((rho[p] * tp[p] * L).sum())))
    return np.array(out)


def canopy(a) -> None:
    from pathlib import Path

    from scipy.integrate import cumulative_trapezoid

    from twin.design.cli import load_pieces
    from twin.design.evaluate import deflection_limit
    from twin.design.fe.panel import strip_bending
    from twin.design.metrics import support_trend
    from twin.design.scene import load_scene
    from twin.design.structure import BoltJoint, analyse
    from twin.records import read_json
    from twin.records.formfind import FormFound
    from twin.stock.materials import get_material

    d = Path(a.canopy)
    ff = FormFound.from_dict(read_json(d / "formfound.json"))
    scene = load_scene(a.scene)
    pieces, _ = load_pieces(scene.stock, 0, Path(a.scene).parent)
    stock = {p.id: p for p in pieces}
    V, F, fp = np.asarray(ff.vertices, float), ff.faces, np.asarray(ff.face_piece, int)
    metal = [stock[p.piece_id].metal for p in ff.pieces]
    thick = np.array([stock[p.piece_id].thickness for p in ff.pieces])
    sup = list(ff.supports) or list(ff.anchors)
    lim, rule = deflection_limit(scene)
    mats = [get_material(m) for m in metal]
    Ep = np.array([m.youngs_modulus for m in mats])
    rho = np.array([m.density for m in mats])
    run = lambda r=1, t=thick, **kw: analyse(V, F, fp, metal, list(t), sup, scene.loads, refine=r,  # noqa: E731
                                             **({"membrane": a.membrane} | kw))
    run()
    print(f"{d}: {len(ff.pieces)} pieces, {len(F)} faces; limit {lim * 1e3:.1f} mm ({rule})")
    for label, fn in (("new mesh", fresh(run)), ("same mesh again", run)):
        times = []
        for _ in range(a.repeat):
            t0 = time.process_time()
            fn()
            times.append(time.process_time() - t0)
        print(f"FE + {len(run()['cases'])} load cases, refine 1, {label}: {statistics.median(times) * 1e3:.0f} ms CPU "
              f"(median of {a.repeat})")
    from twin.design.fe.model import solve_cases
    from twin.design.structure import build_shell

    for r in (1, 2):
        model, _, _ = build_shell(V, F, fp, metal, list(thick), sup, refine=r)
        model.area_load_z = np.full(len(model.quads), float(scene.loads.snow or 0.0))
        u = solve_cases(model, {"snow": {}})["snow"].displacements
        ref = solve_opensees(model, element="ShellDKGQ")
        print(f"refine {r}: twin DKQ+GQ12 vs OpenSees ShellDKGQ on the same mesh (snow + self-weight): max |u| "
              f"{np.abs(u[:, :3]).max() * 1e3:.2f} / {np.abs(ref[:, :3]).max() * 1e3:.2f} mm, largest difference "
              f"{np.abs(u - ref).max() / np.abs(ref).max():.1e} of the largest (all 6 DOFs)")
    f = []
    for r in a.refine:
        res = run(r)
        f.append(res["line_deflection_m"])
        print(f"refine {r}: {res['fe']['quads']:5d} quads  line {res['line_deflection_m'] * 1e3:7.1f} mm "
              f"(free edges {res['line_deflection_free_edge_m'] * 1e3:.1f}, interior {res['line_deflection_interior_m'] * 1e3:.1f})"
              f"  any node {res['max_deflection_m'] * 1e3:.1f}  utilisation {res['max_utilisation']:.2f}  [{res['governing']}]")
    if list(a.refine) == [1, 2, 3, 4]:
        from scipy.optimize import brentq

        g = lambda p: (f[2] - f[1]) / (f[3] - f[2]) - (2**-p - 3**-p) / (3**-p - 4**-p)  # noqa: E731
        try:
            p = brentq(g, 0.1, 6.0)
            print(f"observed order (refine 2-4) p = {p:.2f}; extrapolated {(f[3] + (f[3] - f[2]) / (3**-p - 4**-p) * 4**-p) * 1e3:.1f} mm")
        except ValueError:
            print("observed order: not monotone")
    # the corrugation as a beam: cantilever along x, load per length q(x) = snow·width + weight
    span = float(V[:, 0].max())
    xs = np.linspace(0.02 * span, 0.98 * span, 40)
    sec = _sections(V, F, fp, Ep, thick, rho, xs)
    x = np.linspace(0, span, 400)
    EI = np.interp(x, sec[:, 0], np.nan_to_num(sec[:, 1], nan=1e-9))
    q = (scene.loads.snow or 0.0) * np.interp(x, sec[:, 0], sec[:, 2]) + 9.81 * np.interp(x, sec[:, 0], sec[:, 3])
    M = np.array([np.trapezoid(q[i:] * (x[i:] - x[i]), x[i:]) for i in range(len(x))])
    w = cumulative_trapezoid(cumulative_trapezoid(M / EI, x, initial=0), x, initial=0)
    print(f"beam theory (section EI {sec[0, 1]:.2e} at the support → {sec[-1, 1]:.2e} N·m² at the tip): "
          f"tip {w[-1] * 1e3:.2f} mm, root moment {M[0]:.0f} N·m")
    res = run(1, panels=True)
    gp = res["panels"]["governing"]
    m = mats[min((int(fp[k]) for k in gp["faces"]), key=lambda i: thick[i])]
    lin = strip_bending(gp["q_Pa"], gp["width_m"], gp["thickness_m"], m.youngs_modulus, m.poisson, "clamped", "movable")
    ss = strip_bending(gp["q_Pa"], gp["width_m"], gp["thickness_m"], m.youngs_modulus, m.poisson, "simply_supported", "movable")
    mem = strip_bending(gp["q_Pa"], gp["width_m"], gp["thickness_m"], m.youngs_modulus, m.poisson, "clamped", "immovable")
    print(f"widest flat panel {gp['width_m']:.2f} m × {gp['thickness_m'] * 1e3:.1f} mm, q {gp['q_Pa']:.0f} Pa: strip "
          f"clamped {lin['w_m'] * 1e3:.1f} mm, simply supported {ss['w_m'] * 1e3:.1f} mm (linear), clamped with immovable "
          f"edges {mem['w_m'] * 1e3:.2f} mm (membrane, S {mem['tension_N_per_m']:.0f} N/m); {res['panels']['panels']} panels")
    for k in (2, 3):
        print(f"sheets ×{k}: line {run(1, thick * k)['line_deflection_m'] * 1e3:.1f} mm")
    print(f"rigid joints: line {run(1, joint=BoltJoint(spacing=6e-5, rotation_factor=1e3))['line_deflection_m'] * 1e3:.1f} mm")
    tr = support_trend(V, F, fp, metal, thick, sup)
    print("support trend: distance", np.round(tr["distance_m"], 2).tolist())
    print("  depth m", np.round(tr["depth_m"], 3).tolist())
    print("  E·t MN/m", np.round(np.array(tr["Et_N_per_m"]) / 1e6, 0).tolist())
    print("  Spearman rho", {k: round(v, 2) for k, v in tr["spearman"].items()})


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--quads", type=int, default=2000)
    ap.add_argument("--repeat", type=int, default=5)
    ap.add_argument("--canopy", default=None, help="a layout directory (formfound.json): the structural diagnosis")
    ap.add_argument("--scene", default="scenes/canopy.toml")
    ap.add_argument("--refine", type=int, nargs="+", default=[1, 2, 3, 4], help="canopy: refinements to compare")
    ap.add_argument("--membrane", default="gq12", choices=["gq12", "qm6", "bilinear"], help="canopy: membrane with DKQ bending")
    a = ap.parse_args()
    if a.canopy:
        canopy(a)
        return
    for label, element, ref_name in (("MITC4", dict(bending="mitc4", membrane="bilinear"), "ShellMITC4"),
                                     ("DKQ+GQ12", dict(bending="dkq", membrane="gq12"), "ShellDKGQ")):
        model = build(a.quads, **element)
        ours, t_ours, c_ours = timed(fresh(lambda: solve(model)), a.repeat)
        ref, t_ref, c_ref = timed(lambda: solve_opensees(model, element=ref_name), max(1, a.repeat // 2))
        scale = np.abs(ref[:, :3]).max()
        diff = np.abs(ours.displacements[:, :3] - ref[:, :3]).max() / scale
        diff6 = np.abs(ours.displacements - ref).max() / np.abs(ref).max()
        print(f"quads {len(model.quads)}  nodes {len(model.nodes)}  dofs {model.n_dof}")
        print(f"twin {label} solve (assembly + factorisation + stresses): {t_ours * 1e3:.0f} ms wall, {c_ours * 1e3:.0f} ms CPU (median of {a.repeat})")
        print(f"OpenSeesPy {ref_name} (model build + solve):            {t_ref * 1e3:.0f} ms wall, {c_ref * 1e3:.0f} ms CPU")
        print(f"speed ratio OpenSees / twin: {t_ref / t_ours:.1f}x")
        print(f"max |u_twin - u_opensees| / max |u|: translations {diff:.2e}, all 6 DOFs {diff6:.2e}   "
              f"max deflection {ours.max_deflection * 1e3:.3f} mm")


if __name__ == "__main__":
    main()
