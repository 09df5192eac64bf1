"""The grouping search: each rule in isolation, invariants, determinism, the bundled scenes."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from twin.design.analysis import piece_depth_factor
from twin.design.grouping import (Rules, _Options, _Search, build_candidates, check_layout, fold_stations, group,
                                  rules_for, search, slot_options, _spec_arrays, _placed_records)
from twin.design.scene import load_scene
from twin.errors import DesignInfeasible
from twin.records.design import GroupingParams, Layout, StripSpec
from twin.records.stock import Piece
from twin.stock.materials import get_material
from twin.stock.synth import synthesize

ROOT = Path(__file__).resolve().parents[2]


def rect(pid, L, W, metal="galvanized_steel", t=0.001, taper=0.0, skew=0.0):
    """A piece with its main axis along x: ends of width W and W - taper, optional skewed end."""
    out = ((0.0, 0.0), (L, 0.0 + taper / 2), (L + skew, W - taper / 2), (0.0, W))
    return Piece(pid, out, t, metal, "light_grey")


def strip(index=0, length=1.2, width=0.30, long_side=0, depth=1e-6, kinds=("edge", "edge")):
    return StripSpec(index=index, corrugation=0, side=index % 2, parent=0, length=length,
                     stations=(0.0, length), widths=(width, width), depths=(depth, depth),
                     seam_b=(index / 4, (index + 1) / 4), seam_kinds=kinds, long_side=long_side)


RULES = Rules(tol_w=0.02, tol_l=0.05, overlap=0.03, min_len=0.15, max_trim=0.2, width_trim=0.04)


def options(pieces, sp, t=0.0, mode="free", target=0.0, rules=RULES, mirror=True):
    cand = build_candidates(pieces, None, allow_partition=False)
    o = _Options(cand, mirror)
    idx, ell = slot_options(o, sp, _spec_arrays(sp), t, mode, target, replace(rules, allow_mirror=mirror),
                            np.ones(len(cand), bool))
    return cand, o, idx, ell


def test_width_matching_within_tolerance():
    sp = strip(width=0.30)
    pieces = [rect("ok_narrow", 0.5, 0.30 - 0.019), rect("ok_wide", 0.5, 0.30 + 0.039),
              rect("too_narrow", 0.5, 0.30 - 0.021), rect("too_wide", 0.5, 0.30 + 0.041)]
    cand, o, idx, _ = options(pieces, sp)
    got = {cand.keys[o.ci[i]] for i in idx}
    assert got == {"ok_narrow", "ok_wide"}


def test_width_follows_the_pieces_own_fold_depth():
    """Thin aluminium needs a deeper fold (E t h^2 kept), so a wider strip, than 1 mm steel."""
    h = 0.2
    sp = strip(width=np.hypot(0.25, h), depth=h)
    steel = rect("steel", 0.5, float(np.hypot(0.25, h)))
    f = piece_depth_factor(get_material("aluminium").youngs_modulus, 0.0008)
    alu_w = float(np.hypot(0.25, h * f))
    alu_ok = rect("alu_ok", 0.5, alu_w, "aluminium", 0.0008)
    alu_narrow = rect("alu_narrow", 0.5, float(np.hypot(0.25, h)), "aluminium", 0.0008)
    cand, o, idx, _ = options([steel, alu_ok, alu_narrow], sp)
    assert {cand.keys[o.ci[i]] for i in idx} == {"steel", "alu_ok"}
    assert f > 1.4  # E t of 0.8 mm aluminium is 0.28 of 1 mm steel


def test_staggered_slot_ends_at_the_neighbour_mid_point_or_is_trimmed_to_it():
    sp = strip(length=2.0)
    target = 0.40  # the neighbour's mid-point
    pieces = [rect("short", 0.40 + 0.015 - 0.06, 0.30), rect("exact", 0.415, 0.30), rect("long", 0.415 + 0.15, 0.30),
              rect("too_long", 0.415 + 0.25, 0.30)]
    cand, o, idx, ell = options(pieces, sp, 0.0, "stagger", target)
    got = {cand.keys[o.ci[i]]: e for i, e in zip(idx, ell)}
    assert set(got) == {"exact", "long"}  # "short" misses by 6 cm > 5 cm; "too_long" needs > 0.2 m trim
    assert got["long"] == pytest.approx(0.415)  # trimmed so the lap centre sits on the mid-point


def test_mirroring_puts_the_long_side_where_the_arc_wants_it():
    sp = strip(long_side=+1)  # the right long side must be the longer one
    left_long = rect("P", 0.6, 0.30, skew=0.1)  # its left side (y = W) is 0.1 m longer before mirroring
    cand, o, idx, _ = options([left_long], sp, mirror=False)
    ok = [(int(o.rot[i]), int(o.mir[i])) for i in idx]
    assert all(m == 0 for _, m in ok)
    cand, o, idx_m, _ = options([left_long], sp, mirror=True)
    assert len(idx_m) > len(idx) and any(int(o.mir[i]) == 1 for i in idx_m)
    for i in idx_m:  # every accepted orientation has the longer side on the right
        assert o.asym[i] < 0


def test_backtracking_exhausts_and_reports_the_strip():
    sp = [strip(0, length=2.0, kinds=("edge", "edge"))]
    pieces = [rect(f"P{i}", 0.5, 0.30) for i in range(3)]  # 3 x 0.5 m < 2 m
    cand = build_candidates(pieces, None)
    se = _Search(sp, cand, RULES, GroupingParams(improve=False))
    assert not se.run()
    assert se.fail[0] == 0 and se.backtracks > 0
    assert all(len(r) == 0 for r in se.strips)  # everything taken back


def test_backtracking_finds_the_one_sequence_that_fits():
    """Greedy takes the long piece first and gets stuck; backtracking must drop it."""
    sp = [strip(0, length=1.0)]
    pieces = [rect("A", 0.55, 0.30), rect("B", 0.53, 0.30), rect("C", 0.50, 0.30)]
    cand = build_candidates(pieces, None, allow_partition=False)
    se = _Search(sp, cand, replace(RULES, min_len=0.45), GroupingParams(improve=False, w_length=0, w_area=0))
    assert se.run()
    row = se.strips[0]
    assert row[-1].t + row[-1].ell == pytest.approx(1.0)


def test_fold_stations_pair_neighbour_joints():
    assert fold_stations([0.5], [0.52], 0.3, 0.8, False, False) == [(0.5, 0.52)]
    assert fold_stations([], [0.52], 0.3, 0.8, True, False) == [(0.52, 0.52)]
    assert fold_stations([0.9], [0.52], 0.3, 0.8, False, False) == []


@pytest.fixture(scope="module")
def arch_layout():
    sc = load_scene(ROOT / "scenes" / "arch.toml")
    pieces = synthesize("arch-60", 0)
    return sc, pieces, group(sc, pieces, None, GroupingParams(seed=0))


def test_arch_layout_is_valid_and_uses_each_piece_once(arch_layout):
    sc, pieces, L = arch_layout
    cand = build_candidates(pieces, None)
    from twin.design.analysis import analyse
    from twin.design.grouping import rules_for

    assert check_layout(L, rules_for(sc, L.params, analyse(sc).cantilever), cand) == []
    ids = [p.piece_id for p in L.placed() if p.fragment is None]
    assert len(ids) == len(set(ids))
    assert set(L.unused).isdisjoint(p.piece_id for p in L.placed())
    assert len(L.unused) + len({p.piece_id for p in L.placed()}) == len(pieces)


def test_staggering_sets_fold_lines_at_mid_points(arch_layout):
    sc, _, L = arch_layout
    tol = sc.tolerances.length
    n = 0
    for s, row in enumerate(L.strips[:-1]):
        right = L.strips[s + 1]
        joints = [p.start + p.length - sc.tolerances.overlap / 2 for p in right[:-1]]
        for p in row:
            for tl, tr in p.fold_stations:
                assert any(abs(tr - j) < 1e-9 for j in joints)  # a fold where the neighbour's joint meets it
                mid = p.start + p.length / 2
                if 0 < p.slot < len(row) - 1:
                    assert abs(tr - mid) <= tol + 1e-9
                    n += 1
    assert n > 5
    # fold lines in the piece frame run between the piece's long sides
    p = next(p for p in L.placed() if p.fold_lines)
    (x0, y0), (x1, y1) = p.fold_lines[0]
    q = np.asarray(p.quad)
    assert np.linalg.norm(np.array([x0, y0]) - q[0]) < np.linalg.norm(q[3] - q[0]) + 1e-9


def test_interior_pieces_have_one_fold(arch_layout):
    _, _, L = arch_layout
    interior = [p for row in L.strips[1:-1] for p in row[1:-1]]
    assert interior and all(len(p.fold_lines) == 1 for p in interior)


def test_determinism_by_seed(arch_layout):
    sc, pieces, L = arch_layout
    again = group(sc, pieces, None, GroupingParams(seed=0))
    assert again.strips == L.strips and again.unused == L.unused


def test_stock_too_small_names_the_area_deficit():
    sc = load_scene(ROOT / "scenes" / "canopy.toml")
    with pytest.raises(DesignInfeasible, match=r"stock too small.*m\^2.*deficit"):
        group(sc, synthesize("arch-60", 0)[:20], None)


def test_widths_that_do_not_exist_name_the_strip_and_width():
    sc = load_scene(ROOT / "scenes" / "arch.toml")
    narrow = [rect(f"N{i}", 0.6, 0.05) for i in range(300)]
    with pytest.raises(DesignInfeasible, match=r"strip \d+ cannot be filled.*needs width"):
        group(sc, narrow, None, GroupingParams(max_branch=2))


def test_partitionable_pieces_give_two_fragments_used_at_most_once():
    """One thin sheet, two short strips: only its two halves can fill both."""
    sp = [strip(0, length=0.3, kinds=("edge", "valley")), strip(1, length=0.3, kinds=("valley", "edge"))]
    thin = Piece("T", ((0, 0), (0.64, 0), (0.64, 0.30), (0, 0.30)), 0.0005, "aluminium", "white")
    cand = build_candidates([thin], None)
    assert cand.keys == ["T", "T#1/2", "T#2/2"]
    rules = replace(RULES, tol_w=0.05, width_trim=0.3)
    se = _Search(sp, cand, rules, GroupingParams(improve=False))
    assert se.run()
    keys = sorted(cand.keys[se.opts.ci[p.opt]] for row in se.strips for p in row)
    assert keys == ["T#1/2", "T#2/2"]
    whole_only = build_candidates([thin], None, allow_partition=False)
    assert not _Search(sp, whole_only, rules, GroupingParams(improve=False)).run()


@settings(max_examples=8, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n=st.integers(30, 60))
def test_no_piece_is_used_twice(seed, n):
    from twin.design.cpsat import small_instance

    specs, cand, rules, params = small_instance(n, 2, seed % 7, length=1.2)
    se = search(specs, cand, rules, replace(params, seed=seed))
    if not se.ok:
        return
    used_whole, used_frag = set(), set()
    for row in se.strips:
        for pl in row:
            ci = int(se.opts.ci[pl.opt])
            pid, fr = cand.piece_ids[ci], int(cand.frag[ci])
            if fr < 0:
                assert pid not in used_whole and not any(u[0] == pid for u in used_frag)
                used_whole.add(pid)
            else:
                assert pid not in used_whole and (pid, fr) not in used_frag
                used_frag.add((pid, fr))
    L = Layout("x", tuple(tuple(r) for r in _placed_records(se)), tuple(specs))
    assert check_layout(L, rules, cand) == []


def test_case_iv_puts_stiffer_sheets_near_the_support():
    sc = load_scene(ROOT / "scenes" / "canopy.toml")
    pieces = synthesize("canopy-243", 0)
    L = group(sc, pieces, None, GroupingParams(seed=0))
    E = {m: get_material(m).youngs_modulus for m in ("galvanized_steel", "stainless_steel", "aluminium", "copper")}
    near = [E[p.metal] * p.thickness for row in L.strips for p in row if p.start < 0.3 * L.specs[p.strip].length]
    far = [E[p.metal] * p.thickness for row in L.strips for p in row if p.start > 0.6 * L.specs[p.strip].length]
    assert np.median(near) > np.median(far)


@pytest.mark.parametrize("name", ["saddle", "vault3"])
def test_saddle_and_vault_lay_out_from_their_stock(name):
    sc = load_scene(ROOT / "scenes" / f"{name}.toml")
    pieces = synthesize(sc.stock, 0)
    L = group(sc, pieces, None, GroupingParams(seed=0))
    assert all(row for row in L.strips)
    assert all(abs(row[-1].start + row[-1].length - sp.length) < 1e-9 for row, sp in zip(L.strips, L.specs))


def test_fold_depth_is_material_aware(arch_layout):
    _, _, L = arch_layout
    for p in L.placed():
        sp = L.specs[p.strip]
        h_ref = float(np.interp(p.start + p.length / 2, sp.stations, sp.depths))
        f = piece_depth_factor(get_material(p.metal).youngs_modulus, p.thickness)
        assert p.fold_depth == pytest.approx(h_ref * f, rel=1e-9)
    # E t h^2 equal across metals and gauges (up to the factor's clip at 0.6 .. 1.8)
    p = L.placed()[0]
    E = get_material(p.metal).youngs_modulus
    f = piece_depth_factor(E, p.thickness)
    if 0.6 < f < 1.8:
        assert E * p.thickness * f**2 == pytest.approx(200e9 * 0.001, rel=1e-9)


def test_checker_catches_a_piece_used_twice(arch_layout):
    sc, pieces, L = arch_layout
    from twin.design.analysis import analyse
    from twin.design.grouping import rules_for

    first = L.strips[0][0]
    twice = replace(L, strips=((first,) + L.strips[0][1:],) + tuple(L.strips[1:-1]) + ((replace(first, strip=len(L.strips) - 1),) + L.strips[-1][1:],))
    errs = check_layout(twice, rules_for(sc, L.params, analyse(sc).cantilever), build_candidates(pieces, None))
    assert any("already used" in e for e in errs)


# -- lanes: a deep flank built from several narrower strips side by side -------------------

def test_lanes_split_a_flank_keeping_the_corrugation_depth():
    from twin.design.analysis import analyse, seam_offset, strips_for

    sc = load_scene(ROOT / "scenes" / "canopy.toml")
    an = analyse(sc)
    n = an.corrugations
    one = strips_for(sc, an)
    two = strips_for(sc, an, lanes=[2] + [1] * (n - 1))
    assert len(two) == len(one) + 2
    # corrugation 0's first flank is strips 0, 1 now; the lanes share its width and rise
    flank = np.asarray(one[0].widths)
    lane_sum = np.asarray(two[0].widths) + np.asarray(two[1].widths)
    np.testing.assert_allclose(lane_sum, flank, rtol=0.02)
    assert max(two[0].depths) == pytest.approx(max(one[0].depths))  # full depth, unlike branching
    assert [sp.seam_kinds for sp in two[:5]] == [("edge", "flat"), ("flat", "ridge"), ("ridge", "flat"),
                                                 ("flat", "valley"), ("valley", "ridge")]
    assert [(sp.lane, sp.lanes) for sp in two[:5]] == [(0, 2), (1, 2), (0, 2), (1, 2), (0, 1)]
    # seam heights as fractions of the depth: valley -1/2, the flat seam 0, ridge +1/2, back down
    offs = [seam_offset(two[0], False)] + [seam_offset(sp, True) for sp in two[:5]]
    assert offs == pytest.approx([-0.5, 0.0, 0.5, 0.0, -0.5, 0.5])
    # untouched corrugations keep their strips
    assert two[4].widths == one[2].widths and two[4].seam_b == one[2].seam_b


def test_lane_required_width_is_its_share_for_any_depth_factor():
    """A lane of an m-lane flank needs 1/m of the flank's width for a sheet of any fold-depth factor."""
    from twin.design.placement import _req

    h, half = 0.4, 0.5
    flank = strip(width=float(np.hypot(half, h)), depth=h)
    lane = replace(strip(width=float(np.hypot(half, h)) / 2, depth=h), lanes=2)
    for f in (0.6, 1.0, 1.7):
        assert float(_req(_spec_arrays(lane), 0.3, f)) == pytest.approx(float(_req(_spec_arrays(flank), 0.3, f)) / 2)


@pytest.fixture(scope="module")
def canopy_layouts():
    sc = load_scene(ROOT / "scenes" / "canopy.toml")
    pieces = synthesize("canopy-243", 0)
    lanes = group(sc, pieces, None, GroupingParams(seed=0))
    branch_only = group(sc, pieces, None, GroupingParams(seed=0, max_lanes=1))
    return sc, pieces, lanes, branch_only


def test_canopy_keeps_the_ideal_depth_at_its_support(canopy_layouts):
    """canopy-243 is mostly narrower than the 0.6 m flanks at the support: lanes, not branching."""
    from twin.design.analysis import analyse
    from twin.design.grouping import rules_for

    sc, pieces, L, B = canopy_layouts
    an = analyse(sc)
    assert 0.35 < an.support_depth < 0.45
    assert L.stats["built_support_depth"] == pytest.approx(an.support_depth, rel=1e-6)
    full = [b == 1 for b in L.stats["branching"]]
    assert sum(full) >= an.corrugations - 1 and max(L.stats["lanes"]) > 1  # at most one branched
    depth0 = {sp.parent: sp.depths[0] for sp in L.specs}
    assert all(depth0[c] == pytest.approx(an.support_depth) for c in range(an.corrugations) if full[c])
    assert check_layout(L, rules_for(sc, L.params, an.cantilever), build_candidates(pieces, None)) == []
    # pieces at the support are folded to (their material's share of) the full depth
    root = [p.fold_depth / piece_depth_factor(get_material(p.metal).youngs_modulus, p.thickness)
            for row, sp in zip(L.strips, L.specs) for p in row[:1] if full[sp.parent]]
    assert min(root) > 0.6 * an.support_depth
    # without lanes the same stock forces branching and a much shallower corrugation
    assert max(B.stats["branching"]) > 1 and max(B.stats["lanes"]) == 1
    assert B.stats["built_support_depth"] < 0.6 * L.stats["built_support_depth"]
    assert sum(B.stats["branching"]) > sum(L.stats["branching"])


def test_lanes_stagger_against_each_other(canopy_layouts):
    """Neighbouring lanes are strips like any others: their joints never meet in a cross."""
    _, _, L, _ = canopy_layouts
    ov = L.params.overlap if L.params.overlap >= 0 else 0.03
    for s in range(1, len(L.specs)):
        if L.specs[s].seam_kinds[0] != "flat":
            continue
        left = [p.start + p.length - ov / 2 for p in L.strips[s - 1][:-1]]
        right = [p.start + p.length - ov / 2 for p in L.strips[s][:-1]]
        assert all(min(abs(a - b) for a in left) > 0.05 for b in right)


def test_strongly_oblique_ends_are_cut_back_to_the_skew_limit():
    """A parallelogram whose ends are 0.2 m oblique along its axis is used only where the
    skew is at most SKEW_MAX (the strips' joints are square); a slightly oblique one as is."""
    from shapely.geometry import Point, Polygon

    from twin.design.placement import SKEW_MAX

    steep = Piece("steep", ((0.0, 0.0), (0.8, 0.0), (1.0, 0.3), (0.2, 0.3)), 0.001, "galvanized_steel", "light_grey")
    mild = Piece("mild", ((0.0, 0.0), (0.8, 0.0), (0.85, 0.3), (0.05, 0.3)), 0.001, "galvanized_steel", "light_grey")
    cand = build_candidates([steep, mild], None, allow_partition=False)
    for i, p in enumerate((steep, mild)):
        q = cand.quad[i]
        ax = 0.5 * (q[2] + q[3]) - 0.5 * (q[0] + q[1])
        ax /= np.linalg.norm(ax)
        skew = max(abs(float((q[1] - q[0]) @ ax)), abs(float((q[2] - q[3]) @ ax)))
        assert skew <= SKEW_MAX + 1e-9
        assert all(Polygon(p.outline).buffer(1e-9).contains(Point(c)) for c in q)
    assert cand.length[0] < 0.8 - 0.05  # the steep one lost its oblique tips
    assert cand.length[1] == pytest.approx(0.8, abs=0.01)  # the mild one kept its length


def _split_stock():
    """Wide sheets (one flank of a 1-corrugation arch) for about half its length, half-width
    sheets (two lanes) for about half: no whole-length lane count can be filled."""
    wide = [rect(f"W{i}", L, 0.43) for i, L in enumerate([0.5, 0.6, 0.55, 0.65, 0.5, 0.6])]
    narrow = [rect(f"N{i}", L, 0.215) for i, L in enumerate([0.3, 0.35, 0.4, 0.45, 0.5, 0.55, 0.6] * 2)]
    return wide + narrow


def test_split_at_a_station_fills_what_no_whole_length_lane_count_can():
    from twin.design.analysis import analyse

    sc = load_scene(ROOT / "scenes" / "arch.toml")
    pieces = _split_stock()
    base = GroupingParams(corrugations=1, allow_partition=False, split_at=())
    with pytest.raises(DesignInfeasible, match="corrugation 0 cannot be filled"):
        group(sc, pieces, None, base)
    params = replace(base, split_at=(0.25, 0.5, 0.75))
    L = group(sc, pieces, None, params)
    rules = rules_for(sc, params, analyse(sc, params).cantilever)
    assert check_layout(L, rules, build_candidates(pieces, None, False)) == []
    a_s, k2, m2 = L.stats["splits"][0]
    before = [s for s, sp in enumerate(L.specs) if sp.joined == (False, True)]
    after = [s for s, sp in enumerate(L.specs) if sp.joined == (True, False)]
    assert len(before) == 2 * L.stats["lanes"][0] and len(after) == 2 * m2 and len(L.specs) == len(before) + len(after)
    ts = {round(L.specs[s].length, 9) for s in before} | {round(L.specs[s].start, 9) for s in after}
    assert len(ts) == 1  # one transition station (the same span parameter on every strip)
    t_split = ts.pop()
    for s in before:  # the last piece laps across the transition: ends half an overlap beyond it
        p = L.strips[s][-1]
        assert p.start + p.length == pytest.approx(t_split + rules.overlap / 2)
    for s in after:
        assert L.strips[s][0].start == pytest.approx(t_split - rules.overlap / 2)
    # the wide sheets where the flank is one strip, the narrow ones where it is in lanes
    one = before if L.stats["lanes"][0] == 1 else after
    assert {p.piece_id[0] for s in one for p in L.strips[s]} == {"W"}
    assert {p.piece_id[0] for s in set(before + after) - set(one) for p in L.strips[s]} == {"N"}
    # the branch count stays: the corrugation depth is the same on both sides of the joint
    d = [float(np.interp(t_split, L.specs[s].stations, L.specs[s].depths)) for s in before + after]
    assert max(d) - min(d) < 1e-12
    # the transition joint is no fold line; other neighbour joints still are
    for s in before + after:
        for p in L.strips[s]:
            assert all(abs(tl - t_split) > 1e-6 and abs(tr - t_split) > 1e-6 for tl, tr in p.fold_stations)
    assert sum(len(p.fold_stations) for p in L.placed()) > 0
    assert type(L).from_dict(L.to_dict()).specs == L.specs
    assert group(sc, pieces, None, params).strips == L.strips  # deterministic


def test_split_transition_joints_pair_the_strips_across_the_station():
    from twin.design.analysis import analyse, neighbours, strips_for, transitions

    sc = load_scene(ROOT / "scenes" / "arch.toml")
    p = GroupingParams(corrugations=1)
    specs = strips_for(sc, analyse(sc, p), [1], 0.06, [1], [(0.5, 1, 2)])
    tr = transitions(specs)
    # each flank strip before the split meets the two lanes of its flank after it, seam to seam
    assert [(i, j) for i, j, _, _ in tr] == [(0, 2), (0, 3), (1, 4), (1, 5)]
    assert all(abs((hi - lo) - (specs[j].seam_b[1] - specs[j].seam_b[0])) < 1e-12 for _, j, lo, hi in tr)
    left, right = neighbours(specs)
    assert left == [[], [0], [], [2], [3], [4]] and right[0] == [1] and right[3] == [4]


def test_complete_backtracking_finds_what_the_ranked_beam_cuts_off():
    """Beam 1 and a priority that ranks A first: A leaves 0.33 m no piece can end (a 0.2 m
    piece would end within min_len of the strip end), so the ranked search fails; the
    complete pass tries every option and finds B, C, A."""
    sp = [strip(0, length=1.0, width=0.15)]
    pieces = [rect("A", 0.70, 0.15), rect("B", 0.20, 0.15), rect("C", 0.20, 0.15)]
    cand = build_candidates(pieces, None, allow_partition=False)
    params = GroupingParams(improve=False, beam=1, priorities={"A": -100.0}, complete=False)
    se = _Search(sp, cand, RULES, params)
    assert not se.run()
    se = _Search(sp, cand, RULES, params)
    assert se.run(complete=True)
    order = [cand.keys[se.opts.ci[p.opt]] for p in se.strips[0]]
    assert order[-1] == "A" and sorted(order) == ["A", "B", "C"]
    assert not search(sp, cand, RULES, params).ok
    assert search(sp, cand, RULES, replace(params, complete=True)).ok


def test_stock_memo_follows_the_stock_content():
    from twin.design.grouping import _candidates, _classified, _stock_key

    pieces = [rect("A", 0.70, 0.30), rect("B", 0.50, 0.30)]
    k = _stock_key(pieces)
    cls = _classified(pieces, k)
    assert _classified(list(pieces), _stock_key(list(pieces))) is cls  # same content: memo hit
    c1 = _candidates(pieces, cls, True, k)
    assert not c1.thickness.flags.writeable  # shared between calls: read-only
    thicker = [pieces[0], replace(pieces[1], thickness=0.002)]  # same ids, other sheet
    c2 = _candidates(thicker, _classified(thicker, _stock_key(thicker)), True, _stock_key(thicker))
    assert c2 is not c1 and c2.thickness.max() == pytest.approx(0.002)


def test_group_complete_pass_runs_within_its_budget_and_still_reports():
    sc = load_scene(ROOT / "scenes" / "arch.toml")
    base = GroupingParams(corrugations=1, allow_partition=False, split_at=())  # infeasible without splits
    msgs = []
    for nodes in (0, 400):
        with pytest.raises(DesignInfeasible) as e:
            group(sc, _split_stock(), None, replace(base, complete_nodes=nodes))
        msgs.append(str(e.value))
    att = [int(m.split(" attempts")[0].rsplit("(", 1)[1]) for m in msgs]
    assert att[1] > att[0]  # the complete pass tried configurations of its own


def test_sliver_folds_are_left_out():
    """A staggering fold line with an end closer than min_fold_gap to the piece's mesh end or
    to the previous fold kept is left out; the others stay, in order."""
    from twin.design.placement import spaced_folds

    fst = [(0.010, 0.030), (0.10, 0.12), (0.105, 0.20), (0.40, 0.41), (0.80, 0.79), (0.99, 0.95)]
    assert spaced_folds(fst, 0.0, 1.0, 0.015) == [(0.10, 0.12), (0.40, 0.41), (0.80, 0.79)]
    assert spaced_folds(fst, 0.0, 1.0, 0.0) == fst[:2] + fst[2:]  # gap 0: all kept
    # on the placed records: no fold of the default canopy, nor of a split canopy, is that close
    from twin.design.cli import DesignInputs

    inp = DesignInputs(Path(__file__).resolve().parents[2] / "scenes" / "canopy.toml", seed=0)
    for params in (GroupingParams(seed=0), GroupingParams(seed=0, corrugations=8, split_at=(0.25, 0.5, 0.75))):
        L, _ = inp.layout(params)
        ov = inp.scene.tolerances.overlap
        for row in L.strips:
            for k, p in enumerate(row):
                m0 = p.start + (ov / 2 if k > 0 else 0.0)
                m1 = p.start + p.length - (ov / 2 if k < len(row) - 1 else 0.0)
                for tl, tr in p.fold_stations:
                    assert min(tl, tr) - m0 >= params.min_fold_gap - 1e-12
                    assert m1 - max(tl, tr) >= params.min_fold_gap - 1e-12
