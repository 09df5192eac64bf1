"""``twin design layout``: files written, bad input one line and exit 2, nothing half-written."""

import json
from pathlib import Path

import pytest

from twin.cli import main
from twin.records import Layout, MeshGraph, read_json

ROOT = Path(__file__).resolve().parents[2]


def test_layout_writes_matrix_mesh_graph_and_picture(tmp_path, capsys):
    out = tmp_path / "lo"
    rc = main(["design", "layout", "--scene", str(ROOT / "scenes" / "arch.toml"), "--seed", "0", "--out", str(out),
               "--no-formfind"])
    assert rc == 0
    data = read_json(out / "layout.json")
    assert {"strips", "unused"} <= set(data)
    first = data["strips"][0][0]
    assert {"piece_id", "mirrored", "fold_lines"} <= set(first)
    L = Layout.from_dict(data)
    G = MeshGraph.from_dict(read_json(out / "meshgraph.json"))
    assert len(G.pieces) == len(L.placed())
    assert (out / "layout.png").stat().st_size > 10_000
    summary = json.loads(capsys.readouterr().out)
    assert summary["placed"] == len(L.placed())


def test_stock_file_option(tmp_path):
    from twin.stock.io import save_stock
    from twin.stock.synth import synthesize

    stock = save_stock(synthesize("arch-60", 3), tmp_path / "stock.json")
    rc = main(["design", "layout", "--scene", str(ROOT / "scenes" / "arch.toml"), "--stock", str(stock),
               "--out", str(tmp_path / "o"), "--no-formfind"])
    assert rc == 0 and (tmp_path / "o" / "layout.json").exists()


BAD = [
    ("malformed", 'name = "x\n', "malformed TOML"),
    ("preset", '[surface]\npreset = "dome"\n[[supports]]\nedge = "u0"\n', "unknown surface preset 'dome'"),
    ("supports", '[surface]\npreset = "arch"\n', "no supports"),
    ("tolerance", '[surface]\npreset = "arch"\n[[supports]]\nedge = "u0"\n[tolerances]\nwidth = 0\n',
     "tolerances.width: 0 is invalid"),
]


@pytest.mark.parametrize("name, text, msg", BAD)
def test_bad_scene_is_one_line_and_exit_2(tmp_path, capsys, name, text, msg):
    scene = tmp_path / f"{name}.toml"
    scene.write_text(text)
    out = tmp_path / "out"
    rc = main(["design", "layout", "--scene", str(scene), "--stock", "arch-60", "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith("twin: error: ") and msg in err[0]
    assert str(scene) in err[0]
    assert not out.exists()


def test_stock_too_small_is_exit_2_naming_the_deficit(tmp_path, capsys):
    from twin.stock.io import save_stock
    from twin.stock.synth import synthesize

    stock = save_stock(synthesize("arch-60", 0)[:5], tmp_path / "small.json")
    out = tmp_path / "out"
    rc = main(["design", "layout", "--scene", str(ROOT / "scenes" / "canopy.toml"), "--stock", str(stock),
               "--out", str(out)])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and "stock too small" in err[0] and "deficit" in err[0]
    assert not out.exists()


def test_unknown_stock_preset(tmp_path, capsys):
    rc = main(["design", "layout", "--scene", str(ROOT / "scenes" / "arch.toml"), "--stock", "nonsense-7",
               "--out", str(tmp_path / "o")])
    assert rc == 2 and "nonsense-7" in capsys.readouterr().err


def test_stock_from_the_inventory_uses_available_pieces_only(tmp_path):
    from twin.stock.inventory import Inventory
    from twin.stock.synth import synthesize

    db = tmp_path / "twin.db"
    pieces = synthesize("arch-60", 0)
    with Inventory.open(db) as inv:
        inv.add_pieces(pieces)
        inv.reserve([pieces[0].id, pieces[1].id], "other-design")
    out = tmp_path / "o"
    rc = main(["design", "layout", "--scene", str(ROOT / "scenes" / "arch.toml"), "--stock", str(db),
               "--out", str(out), "--no-formfind"])
    assert rc == 0
    L = Layout.from_dict(read_json(out / "layout.json"))
    used = {p.piece_id for p in L.placed()} | set(L.unused)
    assert pieces[0].id not in used and pieces[1].id not in used and len(used) == len(pieces) - 2


def test_demo_stage_hands_layouts_to_later_stages(tmp_path):
    from twin.demo import DemoContext
    from twin.design import demo

    ctx = DemoContext(out=tmp_path, db=str(tmp_path / "twin.db"), quick=True)
    demo.run(ctx)
    for name in ("arch", "canopy"):
        st = ctx.state["design"][name]
        assert (st["dir"] / "layout.json").exists() and st["layout"].placed()
        assert len(st["graph"].pieces) == len(st["layout"].placed())
        assert ctx.results["design"][name]["placed"] == len(st["layout"].placed())


def test_demo_stage_shows_the_canopy_without_twist_folds_beside_the_default(tmp_path):
    """Without --quick the stage also lays out the canopy without twist folds: the default
    (twist-folded) form keeps more of its shell, and later stages get the default layouts."""
    from twin.demo import DemoContext
    from twin.design import demo

    ctx = DemoContext(out=tmp_path, db=str(tmp_path / "twin.db"), quick=False)
    demo.run(ctx)
    tw, flat = ctx.results["design"]["canopy"], ctx.results["design"]["canopy-no-twist"]
    assert tw["mesh"]["folds"] > flat["mesh"]["folds"] and tw["placed"] == flat["placed"]
    assert tw["residuals"]["shell_area_ratio"] > flat["residuals"]["shell_area_ratio"] + 0.1
    assert (tmp_path / "design" / "canopy-no-twist" / "formfound.json").exists()
    assert set(ctx.state["design"]) == {"arch", "canopy"}


def test_the_3d_picture_of_mixed_face_sizes_has_its_own_limits(monkeypatch):
    """matplotlib pads ragged faces (quads with pentagons) with ``np.empty`` and its autoscale
    read the padding: with whatever memory held, now and then the limits overflowed to
    infinity (a flaky CI failure). ``np.empty`` may return anything; here float arrays come
    full of the largest float, and the picture's limits are still its own (the old code
    raised here)."""
    import numpy as np

    from twin.design.cli import mesh3d_figure

    empty = np.empty

    def dirty(*a, **k):
        x = empty(*a, **k)
        if x.dtype.kind == "f":
            x.fill(np.finfo(x.dtype).max)
        return x

    monkeypatch.setattr(np, "empty", dirty)
    V = np.array([[0, 0, 0], [1, 0, 0], [1, 1, 0.2], [0, 1, 0], [2, 0, 0], [2, 1, 0.1], [1.5, 1.5, 0.3]], float)
    fig = mesh3d_figure(V, [(0, 1, 2, 3), (1, 4, 5, 6, 2)] * 20, ["#888888"] * 40)
    ax = fig.axes[0]
    for lim, c in zip((ax.get_xlim(), ax.get_ylim(), ax.get_zlim()), (1.0, 0.75, 0.15)):
        assert np.all(np.isfinite(lim)) and abs(0.5 * sum(lim) - c) < 1e-9


BAD_PARAMS = [({"max_lanes": -3}, "max_lanes: -3 is invalid (must be >= 1)"),
              ({"twist_fold": -0.01}, "twist_fold: -0.01 is invalid"),
              ({"min_length": 0}, "min_length: 0.0 is invalid (must be > 0 m)"),
              ({"split_at": [0.5, 1.2]}, "split_at: 1.2 is invalid"),
              ({"depth_scale": float("nan")}, "depth_scale: nan is invalid")]


@pytest.mark.parametrize("values, msg", BAD_PARAMS)
def test_bad_params_file_is_one_line_and_exit_2(tmp_path, capsys, values, msg):
    """A params file's value outside its range: one line naming the file, the field, the value
    and what is valid; exit 2; nothing written."""
    pf = tmp_path / "params.json"
    pf.write_text(json.dumps(values))
    out = tmp_path / "out"
    rc = main(["design", "layout", "--scene", str(ROOT / "scenes" / "arch.toml"), "--params", str(pf),
               "--out", str(out), "--no-formfind"])
    err = capsys.readouterr().err.strip().splitlines()
    assert rc == 2 and len(err) == 1 and err[0].startswith(f"twin: error: {pf}: ") and msg in err[0]
    assert not out.exists()


def test_params_ranges_accept_the_defaults_and_the_genomes():
    """Every value the loop's genome decodes to, and the defaults, pass the params check."""
    import numpy as np

    from twin.design.cli import params_error
    from twin.design.genome import N_GENES, decode
    from twin.records import GroupingParams
    from twin.stock.synth import synthesize

    assert params_error(GroupingParams()) == ""
    pieces = synthesize("arch-60", 0)
    rng = np.random.default_rng(0)
    for x in [np.zeros(N_GENES), np.ones(N_GENES)] + [rng.random(N_GENES) for _ in range(20)]:
        assert params_error(decode(x, pieces, seed=0)) == ""
