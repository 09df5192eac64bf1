"""A printable cut list (one self-contained HTML file) with a drawing per piece.

Each piece gets a page: an inline SVG drawing in the piece frame (stock outline grey, cut
outline red, valley folds green dashed, mountain folds blue dash-dot, drill holes magenta,
centre-punch marks as crosses, the suction cup's place as a dotted circle), the numbers a
workshop needs (metal, thickness, marker, hole diameter, cut-corner coordinates in mm), and
the fold table (order, direction, target and loaded angle, stroke, die, inside radius,
force, robot or manual).
``@media print`` puts one piece per page; the file embeds everything (no external assets).
"""

from __future__ import annotations

import html
import math
import os
from pathlib import Path

from twin.records.fab import FabPlan, PiecePlan
from twin.stock.geometry import polygon_area

__all__ = ["piece_svg", "cutlist_html", "write_cutlist"]

_CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
h1 { font-size: 1.4em; } h2 { font-size: 1.15em; margin-top: 0; }
table { border-collapse: collapse; margin: 0.4em 0 1em 0; font-size: 0.9em; }
td, th { border: 1px solid #bbb; padding: 2px 6px; text-align: right; }
th { background: #eee; } td.l, th.l { text-align: left; }
.piece { page-break-after: always; break-after: page; margin-bottom: 2em; }
.manual { color: #b00; font-weight: bold; }
svg { border: 1px solid #ddd; background: #fff; }
.legend span { margin-right: 1.2em; font-size: 0.85em; }
@media print { body { margin: 0.5cm; } .noprint { display: none; } }
"""


def _e(x: object) -> str:
    return html.escape(str(x))


def piece_svg(piece: PiecePlan, width_px: int = 640) -> str:
    """Inline SVG drawing of ``piece`` (y up, piece frame), scaled to ``width_px``."""
    pts = list(piece.cut) + list(piece.stock_outline or ())
    xs, ys = [p[0] for p in pts], [p[1] for p in pts]
    x0, x1, y0, y1 = min(xs), max(xs), min(ys), max(ys)
    pad = 0.05 * max(x1 - x0, y1 - y0, 1e-3)
    x0, x1, y0, y1 = x0 - pad, x1 + pad, y0 - pad, y1 + pad
    s = width_px / (x1 - x0)
    h = (y1 - y0) * s

    def P(p):
        return f"{(p[0] - x0) * s:.2f},{(y1 - p[1]) * s:.2f}"

    out = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{width_px}" height="{h:.0f}" '
           f'viewBox="0 0 {width_px} {h:.0f}">']
    if piece.stock_outline:
        out.append(f'<polygon points="{" ".join(P(p) for p in piece.stock_outline)}" fill="#f0f0f0" stroke="#999" '
                   f'stroke-width="1"/>')
    out.append(f'<polygon points="{" ".join(P(p) for p in piece.cut)}" fill="#fff7f5" stroke="#d00" stroke-width="2"/>')
    for i, f in enumerate(piece.folds):
        dash, col = ("8,3,2,3", "#0040c0") if f.direction == "mountain" else ("6,4", "#080")
        (a, b) = f.line
        out.append(f'<line x1="{P(a).split(",")[0]}" y1="{P(a).split(",")[1]}" x2="{P(b).split(",")[0]}" '
                   f'y2="{P(b).split(",")[1]}" stroke="{col}" stroke-width="2" stroke-dasharray="{dash}"/>')
        mx, my = (a[0] + b[0]) / 2, (a[1] + b[1]) / 2
        cx, cy = P((mx, my)).split(",")
        out.append(f'<text x="{cx}" y="{cy}" font-size="12" fill="{col}">F{i + 1}</text>')
    dias = piece.drill_diameters or (piece.hole_diameter or 0.0055,) * len(piece.drill)
    for c, d0 in zip(piece.drill, dias):
        cx, cy = P(c).split(",")
        out.append(f'<circle cx="{cx}" cy="{cy}" r="{max(d0 / 2 * s, 2):.2f}" fill="none" stroke="#a0a" '
                   f'stroke-width="1.5"/>')
    for x, y, d in piece.reliefs:
        cx, cy = P((x, y)).split(",")
        out.append(f'<circle cx="{cx}" cy="{cy}" r="{d / 2 * s:.2f}" fill="none" stroke="#a0a" stroke-width="1.5"/>')
    for m in piece.mark:
        cx, cy = (float(v) for v in P(m).split(","))
        out.append(f'<path d="M{cx - 4:.1f},{cy:.1f}h8M{cx:.1f},{cy - 4:.1f}v8" stroke="#088" stroke-width="1"/>')
    if piece.grip is not None:
        cx, cy = P(piece.grip[:2]).split(",")
        out.append(f'<circle cx="{cx}" cy="{cy}" r="{0.02 * s:.2f}" fill="none" stroke="#555" '
                   f'stroke-dasharray="2,2"/>')
    cx = sum(p[0] for p in piece.cut) / len(piece.cut)
    cy = sum(p[1] for p in piece.cut) / len(piece.cut)
    tx, ty = P((cx, cy)).split(",")
    label = piece.piece_id + (f" / marker {piece.marker_id}" if piece.marker_id is not None else "")
    out.append(f'<text x="{tx}" y="{ty}" font-size="16" text-anchor="middle" font-weight="bold">{_e(label)}</text>')
    out.append("</svg>")
    return "".join(out)


def _drill_text(p: PiecePlan) -> str:
    dias = p.drill_diameters or (p.hole_diameter or 0.0,) * len(p.drill)
    count: dict[float, int] = {}
    for d in dias:
        count[round(d * 1e3, 1)] = count.get(round(d * 1e3, 1), 0) + 1
    text = ", ".join(f"{n} × Ø {d:.1f} mm" for d, n in sorted(count.items(), reverse=True)) or "none"
    if p.reliefs:
        text += "; relief " + ", ".join(f"Ø {d * 1e3:.1f} mm at ({x * 1e3:.1f}, {y * 1e3:.1f})"
                                        for x, y, d in p.reliefs)
        text += " (drill, then shear the outline through it)"
    return text


def _piece_section(p: PiecePlan) -> str:
    rows = []
    for i, f in enumerate(p.folds):
        verdict = "robot" if f.robot_ok else '<span class="manual">manual</span>'
        rows.append(
            f"<tr><td>F{i + 1}</td><td class='l'>{_e(f.direction)}</td>"
            f"<td>{math.degrees(f.target_angle_rad):.1f}</td><td>{math.degrees(f.compensated_angle_rad):.2f}</td>"
            f"<td>{f.stroke_m * 1e3:.2f}</td><td class='l'>{_e(f.die.name if f.die else 'by hand')}</td>"
            f"<td>{(f.inside_radius_m or 0) * 1e3:.1f}</td><td>{(f.length_m or 0) * 1e3:.0f}</td>"
            f"<td>{len(f.strokes) or '-'}</td><td>{f.force_N:.0f}</td><td>{verdict}</td>"
            f"<td class='l'>{math.degrees(f.springback_rad or 0):.2f} ({_e(f.springback_source)}, "
            f"{_e(os.path.basename(f.springback_table) or '-')})</td></tr>")
    folds = ("<table><tr><th>fold</th><th class='l'>direction</th><th>target deg</th><th>loaded deg</th>"
             "<th>stroke mm</th><th class='l'>die</th><th>Ri mm</th><th>length mm</th><th>presses</th><th>force N per press</th><th>by</th><th class='l'>spring-back deg (from, table)</th></tr>" + "".join(rows) + "</table>"
             if rows else "<p>no folds</p>")
    corners = ", ".join(f"({x * 1e3:.1f}, {y * 1e3:.1f})" for x, y in p.cut)
    notes = "".join(f"<li>{_e(n)}</li>" for n in p.notes)
    return (
        f'<div class="piece"><h2>{_e(p.piece_id)} — {_e(p.metal.replace("_", " "))}, {p.thickness * 1e3:g} mm'
        f"{'' if p.marker_id is None else f', marker {p.marker_id}'}</h2>"
        f"{piece_svg(p)}"
        f"<table><tr><th class='l'>assembly step</th><td>{p.assembly_index + 1}</td></tr>"
        f"<tr><th class='l'>cut area</th><td>{polygon_area(p.cut) * 1e4:.1f} cm²</td></tr>"
        f"<tr><th class='l'>drill</th><td>{_drill_text(p)}</td></tr>"
        f"<tr><th class='l'>centre-punch marks</th><td>{len(p.mark)}</td></tr></table>"
        f"<p><b>Cut corners (mm, piece frame):</b> {corners}</p>"
        f"{folds}{f'<ul>{notes}</ul>' if notes else ''}</div>"
    )


def cutlist_html(plan: FabPlan, title: str = "Cut list") -> str:
    """The cut list of ``plan`` as one HTML document."""
    pieces = sorted(plan.pieces, key=lambda p: p.assembly_index)
    n_folds = sum(len(p.folds) for p in pieces)
    n_manual = sum(1 for p in pieces for f in p.folds if not f.robot_ok)
    summary = "".join(
        f"<tr><td class='l'>{_e(p.piece_id)}</td><td class='l'>{_e(p.metal)}</td><td>{p.thickness * 1e3:g}</td>"
        f"<td>{'' if p.marker_id is None else p.marker_id}</td><td>{len(p.drill)}</td><td>{len(p.folds)}</td>"
        f"<td>{sum(1 for f in p.folds if not f.robot_ok)}</td><td>{p.assembly_index + 1}</td></tr>"
        for p in pieces)
    t = plan.tooling
    used: dict[str, int] = {}
    for p in pieces:
        for f in p.folds:
            if f.die is not None:
                used[f.die.name] = used.get(f.die.name, 0) + 1
    dies = ", ".join(f"{d.name} (V {d.die_v * 1e3:g} mm, shoulder R {d.die_shoulder_radius * 1e3:g} mm"
                     f"{f', {used[d.name]} folds' if d.name in used else ''})"
                     for d in (plan.dies or (t,)))
    return (
        "<!DOCTYPE html><html><head><meta charset='utf-8'>"
        f"<title>{_e(title)}</title><style>{_CSS}</style></head><body>"
        f"<h1>{_e(title)}</h1>"
        f"<p>{len(pieces)} pieces, {n_folds} folds ({n_manual} manual). Dies: {_e(dies)}; "
        f"punch R {t.punch_radius * 1e3:g} mm; robot "
        f"{_e(plan.robot)} ({(plan.robot_push_capacity_N or 0):.0f} N push). Source: {_e(plan.source)}. "
        f"Spring-back table: {_e(plan.springback_table)}. Cut by hand within the marked corners.</p>"
        "<p class='legend'><span style='color:#d00'>— cut</span><span style='color:#080'>- - valley</span>"
        "<span style='color:#0040c0'>-·- mountain</span><span style='color:#a0a'>○ drill</span>"
        "<span style='color:#088'>+ mark</span><span style='color:#555'>◌ suction cup</span></p>"
        "<table><tr><th class='l'>piece</th><th class='l'>metal</th><th>t mm</th><th>marker</th><th>holes</th>"
        f"<th>folds</th><th>manual</th><th>step</th></tr>{summary}</table>"
        '<div style="page-break-after: always"></div>'
        + "".join(_piece_section(p) for p in pieces)
        + "</body></html>\n"
    )


def write_cutlist(plan: FabPlan, path: str | Path, title: str = "Cut list") -> Path:
    """Write the cut list HTML at ``path`` (temp file + rename)."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.tmp")
    tmp.write_text(cutlist_html(plan, title), encoding="utf-8")
    os.replace(tmp, path)
    return path
