"""``twin demo`` stage ``calibrate``: the virtual test-bend campaign, before the fab stage.

The spring-back table the fabrication plan compensates with comes from the twin's test bends
(``twin sim calibrate``), so this stage runs *before* ``fab``: every metal × 0.5/1/1.5/2 mm
(``--quick``: aluminium and stainless steel at 1 mm) bent to 90° on the die set's
:data:`CALIBRATION_DIE` → ``OUT/sim/springback.json`` (the path the fab stage also looks for
when run on its own in an ``OUT`` of an earlier demo).  Hands
``ctx.state["sim"] = {"springback": path}`` to fab and the rehearsal stage ``sim``.

Why U40: the table is kept per metal as the spring-back ratio over Ri/t (twin/fab/springback.py),
and the 4 thicknesses on one die span a factor 4 in Ri/t.  On U40 that is Ri/t 3–16, the middle
of what the die set U20–U80 makes of the stock (1.6 on U20 at 2 mm … 32 on U80 at 0.5 mm) and
the range of the canopy's 48° corrugation folds on U40.  Calibrated on U20 instead (Ri/t 1.6–8),
a 0.5 mm stainless fold on U40 (Ri/t 16) landed 2.3° short in the rehearsal of fab's 21-piece
synthetic plan; calibrated on U40 the worst of its 60 folds is 0.75° off (BENCHMARKS.md).
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["run", "CALIBRATION_DIE", "METALS", "THICKNESSES"]

#: The die of the cell's set (twin.fab.tooling.DIE_SET) the test bends are made on.
CALIBRATION_DIE = "U40"
METALS = ("galvanized_steel", "stainless_steel", "aluminium", "copper")
THICKNESSES = (0.0005, 0.001, 0.0015, 0.002)


def run(ctx) -> None:
    from twin.fab.tooling import die_named, thickness_range
    from twin.records import write_json_atomic
    from twin.sim.bendtest import calibrate

    out = Path(ctx.out) / "sim"
    out.mkdir(parents=True, exist_ok=True)
    die = die_named(CALIBRATION_DIE)
    metals, ths = list(METALS), list(THICKNESSES)
    if ctx.quick:
        metals, ths = ["aluminium", "stainless_steel"], [0.001]
    lo, hi = thickness_range(die)
    entries = calibrate(metals, [t for t in ths if lo <= t <= hi], tooling=die)
    path = write_json_atomic(out / "springback.json", {
        "source": f"twin demo: virtual test bends to 90 deg on {die.name} (twin/sim/bendtest.py)",
        "tooling": {"die_v": die.die_v, "die_shoulder_radius": die.die_shoulder_radius,
                    "punch_radius": die.punch_radius, "die_depth": die.die_depth},
        "target_angle_deg": 90.0, "entries": [e.to_dict() for e in entries]})
    ctx.results["calibrate"] = {
        "springback_table": str(path),
        "die": die.name,
        "calibrated_cases": len(entries),
        "max_abs_verify_error_deg": round(max(abs(e.verify_error_deg) for e in entries), 3) if entries else None,
        "springback_deg": {e.metal + f"@{e.thickness * 1e3:g}mm": round(e.springback_deg, 2) for e in entries},
    }
    ctx.state.setdefault("sim", {})["springback"] = path
    ctx.log(f"calibrate: {len(entries)} test-bend calibrations on {die.name} -> {path}")
