"""``twin fab plan`` on a small form-found solution: the package, hole pairing in 3D, bad input."""

import dataclasses
import json
import math
import shutil
from pathlib import Path

import ezdxf
import numpy as np
import pytest

pytest.importorskip("twin.records.formfind", reason="the design stage's form-finding records are not installed")
from krlparse import parse_dat, run_src
from shapely.geometry import Point, Polygon

from twin.cli import main
from twin.errors import FabricationError
from twin.fab.package import load_sources
from twin.fab.plan import HOLE_PAIR_TOLERANCE, PieceSource, build_plan, joint_geometry, joint_holes
from twin.records import FabPlan, MotionPlan
from twin.records.formfind import FormFound

DATA = Path(__file__).parent / "data"
SOL = DATA / "solution"
STOCK = DATA / "stock.json"


@pytest.fixture(scope="module")
def ff():
    return FormFound.from_json((SOL / "formfound.json").read_text())


@pytest.fixture(scope="module")
def package(tmp_path_factory):
    out = tmp_path_factory.mktemp("fab") / "FAB"
    rc = main(["fab", "plan", str(SOL), "--stock", str(STOCK), "--out", str(out), "--json"])
    assert rc == 0
    return out


def test_package_files(package, ff):
    plan = FabPlan.from_dict(json.loads((package / "plan.json").read_text()))
    assert len(plan.pieces) == len(ff.pieces)
    stock = {p["id"]: p for p in json.loads(STOCK.read_text())["pieces"]}
    for p in plan.pieces:
        # every cut lies inside its stock outline (1 mm cut tolerance)
        assert Polygon(stock[p.piece_id]["outline"]).buffer(1e-3).contains(Polygon(p.cut))
        assert p.metal == stock[p.piece_id]["metal"] and p.marker_id == stock[p.piece_id]["marker_id"]
        doc = ezdxf.readfile(package / "dxf" / f"{p.piece_id}.dxf")
        assert not doc.audit().has_errors
        assert len(doc.modelspace().query('CIRCLE[layer=="DRILL"]')) == len(p.drill)
        name = p.piece_id.replace("-", "_")
        mp = MotionPlan.from_dict(json.loads((package / "krl" / f"{name}.motion.json").read_text()))
        moves, io = run_src((package / "krl" / f"{name}.src").read_text(),
                            parse_dat((package / "krl" / f"{name}.dat").read_text()))
        assert len(moves) == len(mp.moves) and mp.piece_id == p.piece_id
        # one punch per mark, but for marks beyond the arm in every placement (left to the operator)
        hand = next((x for x in mp.notes if x.startswith("marks by hand")), "")
        by_hand = hand.count(" too far)") + hand.count("one more set-up)")
        assert sum(1 for e in io if e == ("out", 2, True)) == len(p.mark) - by_hand
        assert all(x in p.notes for x in mp.notes)  # the motion plan's handling notes are in plan.json
        for f in p.folds:
            assert f.target_angle_rad > 0 and f.compensated_angle_rad > f.target_angle_rad
    assert "<svg" in (package / "cutlist.html").read_text()


def test_holes_pair_across_neighbours(package, ff):
    plan = FabPlan.from_dict(json.loads((package / "plan.json").read_text()))
    asm = json.loads((package / "assembly.json").read_text())
    drill = {p.piece_id: {(round(x, 9), round(y, 9)) for x, y in p.drill} for p in plan.pieces}
    n = 0
    for step in asm["steps"]:
        for j in step["joins"]:
            for b in j["bolts"]:
                n += 1
                assert b["pair_error_mm"] <= HOLE_PAIR_TOLERANCE * 1e3
                assert (round(b["hole"][0], 9), round(b["hole"][1], 9)) in drill[step["piece_id"]]
                assert (round(b["neighbour_hole"][0], 9), round(b["neighbour_hole"][1], 9)) in drill[j["piece_id"]]
    assert n == asm["bolts"] > 0
    # every hole of every piece belongs to a bolt
    assert sum(len(p.drill) for p in plan.pieces) == 2 * n


def test_pairing_check_catches_a_mismatch(ff):
    # stretch one piece's flat pattern by 1 %: its holes no longer meet the neighbours' in 3D
    p = ff.pieces[0]

    def grow(polys):
        return tuple(tuple((1.01 * x, 1.01 * y) for x, y in f) for f in polys)

    bad = dataclasses.replace(ff, pieces=(dataclasses.replace(p, faces_2d=grow(p.faces_2d), flaps=grow(p.flaps)),)
                              + ff.pieces[1:])
    with pytest.raises(FabricationError, match=r"pieces .* miss each other by \d+\.\d+ mm"):
        joint_holes(bad)


def test_hole_pairs_independent_3d_check(ff):
    # independent of the planner's own check: map each hole through the barycentric
    # interpolation of the triangle of its face it lies in (2D -> 3D), owner flap folded by
    # mirroring isn't needed: the neighbour's hole lies on the neighbour's face, the owner's
    # hole must land within 1 mm of it once the flap is folded onto that face, i.e. within
    # 1 mm of the neighbour hole's 3D point measured in the face plane from the joint edge.
    bolts = joint_holes(ff)
    for b in bolts:
        q = ff.pieces[b.neighbour]
        for f2, f3 in zip(q.faces_2d, q.faces_3d):
            if Polygon(f2).buffer(1e-9).contains(Point(b.neighbour_hole)):
                a2, a3 = np.asarray(f2, float), np.asarray(f3, float)
                # affine least-squares map of the face
                A = np.c_[a2, np.ones(len(a2))]
                M, *_ = np.linalg.lstsq(A, a3, rcond=None)
                x3 = np.r_[b.neighbour_hole, 1.0] @ M
                assert np.linalg.norm(x3 - np.asarray(b.position)) < HOLE_PAIR_TOLERANCE
                break
        else:
            raise AssertionError("neighbour hole is on none of its faces")


def test_build_plan_order_and_sources(ff):
    sources = load_sources(ff, None, STOCK)
    order = [p.piece_id for p in reversed(ff.pieces)]
    plan, _ = build_plan(ff, sources, order)
    assert [p.piece_id for p in sorted(plan.pieces, key=lambda p: p.assembly_index)] == order


def _err(capsys, argv):
    rc = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("twin: error:")
    return err[0]


def test_bad_inputs(tmp_path, capsys):
    out = tmp_path / "FAB"
    empty = tmp_path / "empty"
    empty.mkdir()
    assert "no formfound.json" in _err(capsys, ["fab", "plan", str(empty), "--out", str(out)])
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    d = json.loads((SOL / "formfound.json").read_text())
    d["schema"] = "twin.formfound/99"
    (foreign / "formfound.json").write_text(json.dumps(d))
    assert "twin.formfound/99" in _err(capsys, ["fab", "plan", str(foreign), "--out", str(out)])
    assert "metal and thickness unknown" in _err(capsys, ["fab", "plan", str(SOL), "--out", str(out)])
    assert "out of range" in _err(capsys, ["fab", "plan", str(SOL), "--stock", str(STOCK), "--out", str(out),
                                           "--die-v", "0.1"])
    assert not out.exists()  # nothing half-written


def test_piece_no_longer_available(tmp_path, capsys):
    from twin.stock.inventory import Inventory

    db = str(tmp_path / "twin.db")
    inv = Inventory.open(db)
    inv.import_file(STOCK)
    inv.reserve(["S00-001"], "design-1")
    inv.mark_cut(["S00-001"])
    inv.close()
    msg = _err(capsys, ["fab", "plan", str(SOL), "--db", db, "--out", str(tmp_path / "FAB")])
    assert "piece S00-001: no longer available in the inventory (state cut)" in msg


def test_replaces_previous_package(tmp_path, capsys):
    out = tmp_path / "FAB"
    out.mkdir()
    (out / "stale.txt").write_text("old")
    assert main(["fab", "plan", str(SOL), "--stock", str(STOCK), "--out", str(out)]) == 0
    assert not (out / "stale.txt").exists() and (out / "plan.json").exists()
    assert not [p for p in tmp_path.iterdir() if p.name.startswith(".")]


def test_layout_gives_metal_and_assembly_order(tmp_path, ff):
    from twin.records import Layout, PlacedPiece

    stock = {p["id"]: p for p in json.loads(STOCK.read_text())["pieces"]}
    ids = [p.piece_id for p in ff.pieces]
    # two strips, listed in reverse so the order is the layout's, not the form-finding's
    strips = (tuple(PlacedPiece(pid, 0, k, 0.0, 1.0, 1.0, metal=stock[pid]["metal"], thickness=stock[pid]["thickness"])
                    for k, pid in enumerate(reversed(ids[:5]))),
              tuple(PlacedPiece(pid, 1, k, 0.0, 1.0, 1.0, metal=stock[pid]["metal"], thickness=stock[pid]["thickness"])
                    for k, pid in enumerate(reversed(ids[5:]))))
    sol = tmp_path / "sol"
    sol.mkdir()
    shutil.copy(SOL / "formfound.json", sol / "formfound.json")
    (sol / "layout.json").write_text(Layout("fixture", strips, ()).to_json())
    out = tmp_path / "FAB"
    assert main(["fab", "plan", str(tmp_path), "--out", str(out)]) == 0  # a selection dir: one solution inside
    plan = FabPlan.from_json((out / "plan.json").read_text())
    got = [p.piece_id for p in sorted(plan.pieces, key=lambda p: p.assembly_index)]
    assert got == list(reversed(ids[:5])) + list(reversed(ids[5:]))
    assert all(p.metal == stock[p.piece_id]["metal"] for p in plan.pieces)
    assert all(p.stock_outline is None for p in plan.pieces)  # no stock given: no outline check


def test_fragment_keys(tmp_path, ff):
    # a placement key of a fragment ("P#1/2") names the plan's piece; the stock id stays the piece's
    p0 = ff.pieces[0]
    frag = dataclasses.replace(ff, pieces=(dataclasses.replace(p0, key=f"{p0.piece_id}#1/2"),) + ff.pieces[1:])
    plan, bolts = build_plan(frag, load_sources(frag, None, STOCK))
    piece = plan.pieces[0]
    assert piece.piece_id == f"{p0.piece_id}#1/2" and piece.stock_id == p0.piece_id
    assert piece.metal == json.loads(STOCK.read_text())["pieces"][0]["metal"]
    from twin.fab.package import write_package

    write_package(plan, frag, bolts, tmp_path / "FAB")
    assert (tmp_path / "FAB" / "dxf" / f"{p0.piece_id}_1_2.dxf").exists()
    assert (tmp_path / "FAB" / "krl" / f"{p0.piece_id.replace('-', '_')}_1_2.src").exists()


def _two_squares(angle):
    """P: the unit square at z = 0 (flap on its x = 1 edge); Q: a unit square hinged on that
    edge, turned up toward +z (P's normal side) by ``angle``."""
    from twin.records.formfind import FormFoundPiece

    c, s = math.cos(angle), math.sin(angle)
    p2 = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    p3 = ((0.0, 0.0, 0.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), (0.0, 1.0, 0.0))
    q2 = ((0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0))
    q3 = ((1.0, 0.0, 0.0), (1.0 + c, 0.0, s), (1.0 + c, 1.0, s), (1.0, 1.0, 0.0))
    flap = ((1.0, 0.0), (1.0, 1.0), (1.03, 0.97), (1.03, 0.03))
    P = FormFoundPiece("P", p2[:2] + ((1.03, 0.03), (1.03, 0.97)) + p2[2:], (), (p3,), key="P", faces_2d=(p2,),
                       flaps=(flap,))
    Q = FormFoundPiece("Q", q2, (), (q3,), key="Q", faces_2d=(q2,))
    return FormFound(residuals={}, pieces=(P, Q))


def test_flap_fold_of_a_hinged_pair():
    ff2 = _two_squares(math.radians(30))
    bolts, flaps = joint_geometry(ff2)
    assert len(flaps) == 1
    f = flaps[0]
    assert math.degrees(f.angle) == pytest.approx(30.0, abs=1e-9) and f.toward_normal
    # exact geometry: the holes meet exactly; they sit mid-flap, 15 mm in from the edge
    assert bolts and max(b.error for b in bolts) < 1e-9
    for b in bolts:
        assert b.owner_hole[0] == pytest.approx(1.015) and b.neighbour_hole[0] == pytest.approx(0.015)
        x = np.asarray(b.position)
        assert x[0] == pytest.approx(1 + 0.015 * math.cos(math.radians(30)))
        assert x[2] == pytest.approx(0.015 * math.sin(math.radians(30)))
    plan, _ = build_plan(ff2, {"P": PieceSource("aluminium", 0.001), "Q": PieceSource("aluminium", 0.001)})
    pf = plan.piece("P").folds
    assert len(pf) == 1 and pf[0].joint == "Q" and pf[0].direction == "valley"
    assert math.degrees(pf[0].target_angle_rad) == pytest.approx(30.0)
    # turned the other way (down, away from the normal side): a mountain fold
    down, _ = build_plan(_two_squares(math.radians(-30)), {"P": PieceSource("aluminium", 0.001),
                                                          "Q": PieceSource("aluminium", 0.001)})
    assert down.piece("P").folds[0].direction == "mountain"


def test_meshgraph_gives_outlines_and_metal(ff):
    from twin.records import MeshGraph

    stock = json.loads(STOCK.read_text())["pieces"]
    keys = tuple(p["id"] for p in stock)
    g = MeshGraph("fixture", keys, keys, tuple(p["metal"] for p in stock), tuple(p["thickness"] for p in stock),
                  (0.09,) * len(stock), (), (), (), (), (), (),
                  outlines=tuple(tuple(tuple(v) for v in p["outline"]) for p in stock))
    sources = load_sources(ff, None, None, None, g.to_dict())
    assert set(sources) >= set(keys)
    s0 = sources[keys[0]]
    assert s0.metal == stock[0]["metal"] and s0.outline == tuple(tuple(v) for v in stock[0]["outline"])
    plan, _ = build_plan(ff, sources)
    assert all(p.stock_outline is not None for p in plan.pieces)  # the cut-in-stock check ran


def test_pattern_that_does_not_develop_its_3d_faces_is_refused(ff):
    """A form-finding that stopped short leaves flat patterns and 3D faces apart (canopy seed 2 at
    one stage: 350 edges off by up to 112 mm, reported as holes missing by 34 mm): refused up front,
    naming the worst piece, face and edge."""
    import dataclasses

    from twin.fab.plan import check_pattern_develops

    check_pattern_develops(ff)  # the fixture develops (within 5 mm; its joints pair within 1 mm)
    p = ff.pieces[0]
    f2 = [list(v) for v in p.faces_2d[0]]
    f2[1] = [f2[1][0] + 0.008, f2[1][1]]  # one corner of the flat pattern 8 mm off
    check_pattern_develops(dataclasses.replace(ff, pieces=(dataclasses.replace(
        p, faces_2d=(tuple(map(tuple, f2)),) + p.faces_2d[1:]),) + ff.pieces[1:]), tol=0.01)  # within 10 mm
    bad = dataclasses.replace(ff, pieces=(dataclasses.replace(p, faces_2d=(tuple(map(tuple, f2)),) + p.faces_2d[1:]),)
                              + ff.pieces[1:])
    with pytest.raises(FabricationError, match=rf"piece {p.piece_id}: face 1, edge [12] is .* mm in the flat pattern "
                                               r"but .* mm in the form-found 3D shape \(2 edges of 1 pieces "
                                               r"differ by more than 5 mm"):
        check_pattern_develops(bad)
