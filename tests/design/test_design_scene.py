"""Scene TOML files: the bundled scenes load; bad input is one clear ConfigError naming file and line."""

from pathlib import Path

import pytest

from twin.design.analysis import analyse, strips_for
from twin.design.scene import load_scene, parse_scene
from twin.errors import ConfigError

ROOT = Path(__file__).resolve().parents[2]
GOOD = """
[scene]
name = "t"
case = "IV"
stock = "canopy-243"

[surface]
preset = "canopy"
span = "u"

[[supports]]
edge = "u0"

[loads]
snow = 500.0

[tolerances]
width = 0.03
length = 0.06
overlap = 0.03
"""


@pytest.mark.parametrize("name", ["arch", "canopy", "saddle", "vault3"])
def test_bundled_scenes_load(name):
    s = load_scene(ROOT / "scenes" / f"{name}.toml")
    assert s.name == name and s.supports and s.tolerances.width > 0


def test_case_iv_defaults_to_stiff_at_support():
    s = parse_scene(GOOD, "t.toml")
    assert s.support_rule == "stiff_at_support" and s.loads.snow == 500.0


@pytest.mark.parametrize("text, match", [
    (GOOD.replace('span = "u"', 'span = "u'), r"t.toml:\d+: malformed TOML"),
    (GOOD.replace('preset = "canopy"', 'preset = "dome"'), r"t.toml:\d+: surface.preset: unknown surface preset 'dome'"),
    (GOOD.replace('[[supports]]\nedge = "u0"\n', ''), "no supports"),
    (GOOD.replace("width = 0.03", "width = 0.0"), r"t.toml:\d+: tolerances.width: 0.0 is invalid; expected a number > 0"),
    (GOOD.replace("length = 0.06", "length = -0.06"), r"tolerances.length: -0.06 is invalid"),
    (GOOD.replace('edge = "u0"', 'edge = "x0"'), r"supports.edge: 'x0' is invalid; valid edges are u0, u1, v0, v1"),
    (GOOD.replace('edge = "u0"', 'edge = "v0"'), r"no support at a span end"),
    (GOOD.replace("snow = 500.0", "snow = \"lots\""), r"loads.snow: 'lots' is not a number"),
    (GOOD.replace("[loads]", "[loadz]"), r"unknown table"),
    (GOOD.replace('case = "IV"', 'case = "V"'), r"scene.case: 'V' is not a surface case"),
])
def test_bad_scenes_name_file_line_value_and_what_is_valid(text, match):
    with pytest.raises(ConfigError, match=match):
        parse_scene(text, "t.toml")


TWO_ENDS = GOOD.replace('[[supports]]\nedge = "u0"\n', '[[supports]]\nedge = "u0"\n\n[[supports]]\nedge = "u1"\n')


def test_depth_floor_is_read_on_a_span_supported_at_both_ends():
    assert parse_scene(TWO_ENDS + "\n[corrugation]\ndepth_floor = 0.75\n", "t.toml").depth_floor == 0.75
    assert parse_scene(TWO_ENDS + "\n[corrugation]\ndepth_floor = 1\n", "t.toml").depth_floor == 1.0
    assert parse_scene(TWO_ENDS, "t.toml").depth_floor == 0.0  # omitted: no floor


@pytest.mark.parametrize("value, match", [
    ("0.0", r"t.toml:\d+: corrugation.depth_floor: 0.0 is invalid; expected a fraction of the maximum depth, 0 < depth_floor <= 1"),
    ("-0.5", r"t.toml:\d+: corrugation.depth_floor: -0.5 is invalid; expected .* 0 < depth_floor <= 1"),
    ("1.2", r"t.toml:\d+: corrugation.depth_floor: 1.2 is invalid; expected .* 0 < depth_floor <= 1"),
    ("75", r"corrugation.depth_floor: 75.0 is invalid"),
    ('"high"', r"t.toml:\d+: corrugation.depth_floor: 'high' is not a number"),
    ("true", r"corrugation.depth_floor: True is not a number"),
])
def test_bad_depth_floor_names_file_line_value_and_what_is_valid(value, match):
    with pytest.raises(ConfigError, match=match):
        parse_scene(TWO_ENDS + f"\n[corrugation]\ndepth_floor = {value}\n", "t.toml")


def test_depth_floor_on_a_cantilever_is_refused():
    with pytest.raises(ConfigError, match=r"t.toml:\d+: corrugation.depth_floor: 0.75: a depth floor applies to a span "
                                          r"supported at both ends; this span 'u' has a support on only one of u0, u1"):
        parse_scene(GOOD + "\n[corrugation]\ndepth_floor = 0.75\n", "t.toml")


def test_missing_scene_file(tmp_path):
    with pytest.raises(ConfigError, match="no such scene file"):
        load_scene(tmp_path / "x.toml")


def test_canopy_depth_rule_near_0_4_m_at_support_tapering_outwards():
    s = load_scene(ROOT / "scenes" / "canopy.toml")
    an = analyse(s)
    assert an.cantilever
    assert 0.35 <= an.support_depth <= 0.45
    assert all(a >= b for a, b in zip(an.depth, an.depth[1:]))  # tapers
    assert an.depth[-1] < 0.5 * an.depth[0]
    # rule: 0.10 x 2L x load factor at the support
    assert an.support_depth == pytest.approx(0.10 * 2 * an.span_length * an.notes["load_factor"], rel=1e-9)


def test_arch_depth_peaks_mid_span_and_strips_mirror():
    s = load_scene(ROOT / "scenes" / "arch.toml")
    an = analyse(s)
    assert not an.cantilever
    k = len(an.depth) // 2
    assert an.depth[k] == max(an.depth) and an.depth[0] == s.min_depth
    specs = strips_for(s, an)
    assert len(specs) == 2 * an.corrugations
    # the two flanks of a corrugation are mirror images: opposite long sides, same widths
    a, b = specs[0], specs[1]
    assert a.long_side == -b.long_side != 0
    assert a.widths == pytest.approx(b.widths, rel=1e-6)
    assert [sp.seam_kinds for sp in specs[:3]] == [("edge", "ridge"), ("ridge", "valley"), ("valley", "ridge")]


def test_branching_keeps_the_total_width():
    s = load_scene(ROOT / "scenes" / "canopy.toml")
    an = analyse(s)
    one = strips_for(s, an, [1] * an.corrugations)
    two = strips_for(s, an, [2] + [1] * (an.corrugations - 1))
    assert len(two) == len(one) + 2
    assert two[0].seam_b[0] == one[0].seam_b[0] and two[3].seam_b[1] == pytest.approx(one[1].seam_b[1])
    assert max(two[0].depths) == pytest.approx(max(one[0].depths) / 2)
