"""Plastic hinges and virtual test bends: the hinge against the analytic elastic–perfectly-
plastic moment–rotation curve, the loaded angle against the air-bending stroke formula,
spring-back after calibration inside the published shop ranges, compensated folds within
±0.5°, determinism, and the table the fab stage reads."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

pytestmark = pytest.mark.mujoco


def _hinge_rig(k: float, yield_rad: float):
    """One panel on a plastic hinge, turned by a very stiff position servo (no contacts, no gravity)."""
    import mujoco

    xml = f"""<mujoco><compiler angle="radian"/><option timestep="0.001" gravity="0 0 0" integrator="implicitfast"/>
      <worldbody><body name="p"><joint name="h" type="hinge" axis="1 0 0" stiffness="{k}" springyield="{yield_rad}"
        armature="0.01" damping="0"/><geom type="box" size="0.05 0.02 0.0005" pos="0 0.02 0" mass="0.01"/></body></worldbody>
      <actuator><position joint="h" kp="{500 * k}" dampratio="1"/></actuator></mujoco>"""
    m = mujoco.MjModel.from_xml_string(xml)
    return m, mujoco.MjData(m)


def test_plastic_hinge_follows_elastic_perfectly_plastic_curve():
    """Load to 6 θ_y, unload to −2 θ_y, reload: M(θ) = k (θ − θ_p), |M| ≤ M_h, θ_p updated on yield."""
    import mujoco

    from twin.sim.hinge import hinge_params
    from twin.stock.materials import get_material

    hp = hinge_params(get_material("aluminium"), 0.001, 0.05, math.radians(90), hardening=False)
    assert math.isclose(hp.yield_moment, 193e6 * 0.05 * 0.001 ** 2 / 4)       # M_p = σ_y L t² / 4
    assert math.isclose(hp.first_yield_moment, 193e6 * 0.05 * 0.001 ** 2 / 6)  # M_y = σ_y L t² / 6
    k, ty = hp.stiffness, hp.springyield
    m, d = _hinge_rig(k, ty)
    path = np.concatenate([np.linspace(0, 6 * ty, 400), np.linspace(6 * ty, -2 * ty, 500), np.linspace(-2 * ty, 3 * ty, 300)])
    theta_p = 0.0  # analytic plastic rotation (return mapping of the EPP model)
    worst = 0.0
    for target in path:
        d.ctrl[0] = target
        for _ in range(3):
            mujoco.mj_step(m, d)
        th = float(d.qpos[0])
        trial = k * (th - theta_p)
        if abs(trial) > hp.yield_moment:
            theta_p = th - math.copysign(hp.yield_moment, trial) / k
        m_ref = k * (th - theta_p)
        m_sim = -float(d.qfrc_spring[0])
        worst = max(worst, abs(m_sim - m_ref))
    assert worst < 1e-2 * hp.yield_moment  # qfrc_spring lags qpos by one 1 ms step
    # the permanent set after unloading from 6 θ_y to -2 θ_y and reloading to 3 θ_y
    assert math.isclose(float(d.plastic[0]), theta_p, rel_tol=1e-3, abs_tol=1e-6)


@pytest.mark.parametrize("metal,t,angle_deg", [("galvanized_steel", 0.0005, 60), ("stainless_steel", 0.001, 90),
                                               ("aluminium", 0.0015, 120), ("copper", 0.002, 90)])
def test_loaded_angle_follows_stroke_formula(metal, t, angle_deg):
    from twin.fab.bending import stroke_for_angle
    from twin.sim.bendtest import bend_test
    from twin.stock.materials import get_material

    stroke = stroke_for_angle(math.radians(angle_deg), get_material(metal), t)
    r = bend_test(metal, t, stroke)
    assert r.mujoco_warnings == 0
    assert abs(r.loaded_angle_deg - angle_deg) < 1.0
    assert r.springback_deg > 0 and r.final_angle_deg < r.loaded_angle_deg
    # the spring-back that emerges from contact and release is the hinge's M_h / k (± friction, gravity)
    assert abs(r.springback_deg - r.hinge_springback_deg) < 0.2


def test_punch_force_order_of_shop_formula():
    """Simulated force within 0.4-1.0 x the shop formula F = C·UTS·L·t²/V (which includes friction and coining)."""
    from twin.fab.bending import stroke_for_angle
    from twin.fab.force import bending_force
    from twin.sim.bendtest import bend_test
    from twin.stock.materials import get_material

    for metal in ("galvanized_steel", "stainless_steel"):
        mat = get_material(metal)
        r = bend_test(metal, 0.001, stroke_for_angle(math.radians(90), mat, 0.001), length=0.05)
        ratio = r.punch_force_N / bending_force(mat, 0.001, 0.05, 0.02)
        assert 0.4 < ratio < 1.0, ratio


def test_calibration_campaign_all_metals_and_thicknesses():
    """After calibration: spring-back inside the shop ranges, compensated folds within ±0.5°."""
    from twin.sim.bendtest import calibrate
    from twin.sim.hinge import SHOP_SPRINGBACK_RANGES_DEG

    metals = ["galvanized_steel", "stainless_steel", "aluminium", "copper"]
    entries = calibrate(metals, [0.0005, 0.001, 0.0015, 0.002])
    assert len(entries) == 16
    for e in entries:
        lo, hi = SHOP_SPRINGBACK_RANGES_DEG[e.metal]
        assert lo <= e.springback_deg <= hi, e
        assert abs(e.verify_error_deg) <= 0.5, e
        assert e.stroke_m > 0


def test_bend_test_is_deterministic():
    from twin.sim.bendtest import bend_test

    a = bend_test("copper", 0.001, 0.007)
    b = bend_test("copper", 0.001, 0.007)
    assert (a.loaded_angle_deg, a.final_angle_deg, a.punch_force_N) == (b.loaded_angle_deg, b.final_angle_deg,
                                                                        b.punch_force_N)


def test_calibrate_cli_writes_a_table_fab_reads(tmp_path):
    from twin.cli import main
    from twin.fab.springback import SpringbackTable

    out = tmp_path / "springback.json"
    assert main(["sim", "calibrate", "--metals", "aluminium", "--thicknesses", "0.001", "--out", str(out)]) == 0
    data = json.loads(out.read_text())
    e = data["entries"][0]
    assert {"metal", "thickness", "stroke_m", "springback_deg", "verify_error_deg"} <= set(e)
    table = SpringbackTable.load(out)
    assert table.entries[0].metal == "aluminium" and table.tooling.die_v == data["tooling"]["die_v"]


def test_bend_test_cli_json_and_bad_input(capsys):
    from twin.cli import main

    assert main(["sim", "bend-test", "--metal", "aluminium", "--thickness", "0.001", "--stroke", "0.006", "--json"]) == 0
    r = json.loads(capsys.readouterr().out)
    assert {"loaded_angle_deg", "final_angle_deg", "springback_deg", "punch_force_N"} <= set(r)
    assert main(["sim", "bend-test", "--metal", "tin", "--thickness", "0.001", "--stroke", "0.006"]) == 2
    assert "tin" in capsys.readouterr().err


def test_whole_piece_fold_agrees_with_the_strip_and_keeps_earlier_folds():
    """A two-fold piece on the die: fold 0 then fold 1 (fold 0 kept); each lands where the strip does."""
    from twin.fab.bending import stroke_for_angle
    from twin.fab.tooling import DEFAULT_TOOLING
    from twin.records.fab import FoldSpec
    from twin.sim.bendtest import bend_test
    from twin.sim.fold import fold_piece
    from twin.stock.materials import get_material

    mat = get_material("aluminium")
    t = 0.001
    s = stroke_for_angle(math.radians(75), mat, t)
    folds = [FoldSpec(line=((0.0, y), (0.2, y)), direction="valley", target_angle_rad=math.radians(70),
                      compensated_angle_rad=math.radians(75), stroke_m=s, force_N=0.0, robot_ok=False)
             for y in (0.05, 0.12)]
    outline = [(0, 0), (0.2, 0), (0.2, 0.17), (0, 0.17)]
    r0 = fold_piece("X", outline, mat, t, folds, 0, s, DEFAULT_TOOLING)
    r1 = fold_piece("X", outline, mat, t, folds, 1, s, DEFAULT_TOOLING, done_angles=[r0.final_angle, None])
    strip = bend_test("aluminium", t, s, DEFAULT_TOOLING, length=0.2)
    for r in (r0, r1):
        assert abs(math.degrees(r.loaded_angle) - 75.0) < 1.0
        assert abs(math.degrees(r.final_angle) - strip.final_angle_deg) < 0.3
        assert abs(r.punch_force_N / strip.punch_force_N - 1) < 0.05


# fab's synthetic piece S00-000 (0.5 mm galvanized): two 48 deg valley flaps meeting at a notch,
# two 5 deg mountain corrugations from the junction and the flap's end — a fan of folds
_S00_CUT = [(0.17483, -0.00125), (0.21722, 0.00037), (0.25964, 0.00098), (0.36922, 0.11374), (0.36862, 0.15616),
            (0.25653, 0.26261), (0.13922, 0.3637), (1e-05, 0.1942), (0.00321, 0.15189), (0.06806, 0.09617),
            (0.11036, 0.09937), (0.11198, 0.05698)]
_S00_FOLDS = [(((1e-05, 0.1942), (0.11036, 0.09937)), "valley", 0.004076),
              (((0.11036, 0.09937), (0.21722, 0.00037)), "valley", 0.004079),
              (((0.11036, 0.09937), (0.25653, 0.26261)), "mountain", 0.000458),
              (((0.21722, 0.00037), (0.36862, 0.15616)), "mountain", 0.000431)]


def _press_in_order(limit=None, **kw):
    from twin.fab.bending import angle_for_stroke
    from twin.fab.tooling import DEFAULT_TOOLING
    from twin.records.fab import FoldSpec
    from twin.sim.fold import fold_piece
    from twin.stock.materials import get_material

    mat = get_material("galvanized_steel")
    t = 0.0005
    folds = [FoldSpec(line=ln, direction=d, target_angle_rad=0.0, compensated_angle_rad=0.0, stroke_m=s, force_N=0.0,
                      robot_ok=True) for ln, d, s in _S00_FOLDS]
    done, off, kept = [None] * 4, [], []
    for k, fs in enumerate(folds[:limit]):
        r = fold_piece("S00-000", _S00_CUT, mat, t, folds, k, fs.stroke_m, DEFAULT_TOOLING, done_angles=done, **kw)
        assert r.mujoco_warnings == 0, f"fold {k}: MuJoCo warnings"
        off.append(math.degrees(r.loaded_angle - angle_for_stroke(fs.stroke_m, mat, t, DEFAULT_TOOLING)))
        kept.append([math.degrees(r.fold_angles[j] - done[j]) for j in range(k) if done[j] is not None])
        done[k] = r.final_angle
    return off, kept


def test_fan_of_folds_and_turned_over_flaps_seat_like_a_strip():
    """Every fold of a fan-junction piece, in the plan's order, the piece as it is (flaps folded,
    turned over for the mountain folds): loaded angle within 0.5 deg of the stroke formula, and
    the earlier folds keep their angle and direction (within 0.2 deg) while the next is pressed."""
    off, kept = _press_in_order()
    assert all(abs(o) < 0.5 for o in off), off
    assert all(abs(x) < 0.2 for ks in kept for x in ks), kept


def test_long_tooling_without_clearance_does_not_seat():
    """The reference for the test above: tooling 20 mm longer than the fold and formed flaps in
    contact (the previous model) press the neighbouring flap or rest the flaps on the jaws."""
    # the first two folds already show it; pressing on, the old model's fourth fold goes unstable
    off, _ = _press_in_order(limit=2, sectional=False, tooling_contacts="all")
    assert max(abs(o) for o in off) > 0.5, off


def test_fold_ending_on_a_slanted_edge_splits_the_outline():
    """Fold lines whose ends were computed onto a slanted edge (rounding puts them a hair off
    it) still split the outline into two faces (fab's outlines with relief notches do this)."""
    from twin.sim.sheet import split_faces

    rng = np.random.default_rng(3)
    outline = [(0.0, 0.0), (0.3, 0.1), (0.3, 0.4), (0.0, 0.3)]
    for _ in range(20):
        s0, s1 = rng.uniform(0.05, 0.95, 2)
        a = (0.3 * s0, 0.1 * s0)                      # on the slanted bottom edge
        b = (0.3 * s1, 0.3 + 0.1 * s1)                # on the slanted top edge
        faces = split_faces(np.array(outline), [(a, b)], "X")
        assert len(faces) == 2


def test_outline_with_relief_notches_compiles():
    """fab's cut outlines carry sub-millimetre relief notches and repeated points at fold ends;
    the sheet's collision meshes drop the slivers their triangulation makes (MuJoCo cannot
    hull them) and the model compiles with the whole outline's mass."""
    from twin.sim.sheet import piece_spec
    from twin.stock.materials import get_material

    cut = [(0.05388173837307506, 0.004997111285557029),
           (0.09578796250537518, 0.0001351631676916914),
           (0.0958928030729071, 2.8025376408139017e-06),
           (0.0958927969270929, 2.7974623591869663e-06),
           (0.09599344575171659, -0.00012427111571785307),
           (0.13799476162692495, -0.004132011285557029),
           (0.2608375616269249, 0.09730968871444298),
           (0.26486753537162133, 0.13954401355755855),
           (0.264867689160893, 0.1395441405584474),
           (0.17446221052932934, 0.2536958873108874),
           (3.0088925155002338e-05, 0.1210289429114051),
           (0.00013298648004484828, 0.12089903532394597),
           (-0.004728961626924942, 0.07899281128555702)]
    mat = get_material("copper")
    spec, pm = piece_spec("S01-003", cut, mat, 0.0005, [])
    model = spec.compile()
    from shapely.geometry import Polygon

    assert abs(model.body_mass.sum() - mat.density * Polygon(cut).area * 0.0005) < 1e-9


def test_springback_on_wider_dies_grows_with_ri_over_t_and_keeps_the_elastic_order():
    """On the die set (U20-U80) the calibrated hinge's spring-back ratio rises with Ri/t and
    stays on the order of the closed-form elastic theory (Gardiner; fab's floor) where the
    reference's Ri/t span ends: thin sheet on a wide die springs back more, as physics says."""
    from twin.fab.bending import inside_radius
    from twin.fab.springback import elastic_springback
    from twin.fab.tooling import DIE_SET, thickness_range
    from twin.sim.hinge import hinge_params
    from twin.stock.materials import get_material

    loaded = math.radians(50.0)
    for metal in ("galvanized_steel", "stainless_steel", "aluminium", "copper"):
        mat = get_material(metal)
        pts = []
        for die in DIE_SET:
            lo, hi = thickness_range(die)
            for t in (0.0005, 0.001, 0.0015, 0.002):
                if not lo <= t <= hi:
                    continue
                ri = inside_radius(mat, t, die)
                sb = hinge_params(mat, t, 0.1, loaded, die).springback
                el = elastic_springback(loaded, mat, t, ri)
                assert sb >= 0.85 * el, (metal, die.name, t, math.degrees(sb), math.degrees(el))
                pts.append((ri / t, sb / loaded))
        pts.sort()
        ratios = [r for _, r in pts]
        assert all(b >= a - 1e-9 for a, b in zip(ratios, ratios[1:])), (metal, pts)
        assert ratios[-1] > 2 * ratios[0]  # over Ri/t 1.6 .. 32 the ratio more than doubles
