"""`report.html` of an evaluation, beside `results.json`: one self-contained file (inline CSS and SVG,
thumbnails as data URIs; nothing fetched, no script), to open from disk. The per-category table with both
success rates and their 95 % Wilson intervals, failures by phase (a bar chart), delta_p against delta_q with
the thresholds (a scatter), and for each episode that did not succeed a key frame at its failure, its reason
and the commands that open its recording."""
from __future__ import annotations

import base64
import html
import math
from collections import Counter
from pathlib import Path

from runtime.assembly_metrics import PAPER_DQ_DEG, STRICT_DP_M, STRICT_DQ_DEG

Z_95 = 1.959964
PHASE_COLOURS = {"pick": "#d95f02", "align": "#7570b3", "assemble": "#e7298a", "cap_close": "#66a61e"}
CSS = """body{font:14px/1.4 sans-serif;margin:24px;color:#222}table{border-collapse:collapse;margin:8px 0}
td,th{border:1px solid #ccc;padding:3px 8px;text-align:right}th{background:#f0f0f0}td.l,th.l{text-align:left}
.fail{display:flex;gap:12px;margin:10px 0;border-top:1px solid #ddd;padding-top:8px}.fail img{width:224px}
code{background:#f4f4f4;padding:1px 4px;font-size:12px}svg text{font:11px sans-serif}"""


def wilson(k: int, n: int, z: float = Z_95) -> tuple[float, float]:
    """The Wilson score interval of k successes in n (0..1): honest at 0/n and n/n, unlike k/n +- z*se."""
    if n == 0:
        return 0.0, 1.0
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return max(0.0, centre - half), min(1.0, centre + half)


def rate_cell(k: int, n: int) -> str:
    lo, hi = wilson(k, n)
    return f"<td>{k}/{n} ({100 * k / n if n else 0:.0f} %)<br><small>{100 * lo:.0f}-{100 * hi:.0f} %</small></td>"


def category_table(rows: list[dict]) -> str:
    groups: dict[str, list[dict]] = {}
    for r in rows:
        groups.setdefault(r["category"], []).append(r)
    lines = ["<table><tr><th class=l>category</th><th>episodes</th><th>paper's metric (95 % interval)</th>"
             "<th>strict (95 % interval)</th><th class=l>failures by phase</th></tr>"]
    for name, group in [*sorted(groups.items()), ("all", rows)]:
        failed = Counter(r["failed_phase"] or r["status"] for r in group if r["status"] != "succeeded")
        lines.append(f"<tr><td class=l>{html.escape(name)}</td><td>{len(group)}</td>"
                     + rate_cell(sum(bool(r["success_paper"]) for r in group), len(group))
                     + rate_cell(sum(bool(r["success_strict"]) for r in group), len(group))
                     + f"<td class=l>{html.escape(', '.join(f'{k} {v}' for k, v in sorted(failed.items())) or '-')}"
                     "</td></tr>")
    return "\n".join(lines) + "</table>"


def phase_bars(rows: list[dict]) -> str:
    """Failures by phase as horizontal bars."""
    counts = Counter(r["failed_phase"] or r["status"] for r in rows if r["status"] != "succeeded")
    if not counts:
        return "<p>No failures.</p>"
    width, bar, left = 520, 22, 90
    top = max(counts.values())
    parts = [f'<svg class="bars" xmlns="http://www.w3.org/2000/svg" width="{width}" height="{bar * len(counts) + 10}">']
    for i, (phase, n) in enumerate(sorted(counts.items(), key=lambda kv: -kv[1])):
        w = (width - left - 40) * n / top
        y = 5 + i * bar
        parts.append(f'<text x="{left - 6}" y="{y + 15}" text-anchor="end">{html.escape(phase)}</text>'
                     f'<rect data-phase="{html.escape(phase)}" data-count="{n}" x="{left}" y="{y + 2}" width="{w:.1f}" '
                     f'height="{bar - 6}" fill="{PHASE_COLOURS.get(phase, "#999")}"/>'
                     f'<text x="{left + w + 4:.1f}" y="{y + 15}">{n}</text>')
    return "".join(parts) + "</svg>"


def scatter(rows: list[dict]) -> str:
    """delta_p (log scale, cm) against delta_q (deg); the strict thresholds and the paper's angle as lines
    (the paper's distance threshold is half each object's size, so it differs per episode)."""
    points = [r for r in rows if r.get("delta_p_m") is not None and r.get("delta_q_deg") is not None]
    if not points:
        return "<p>No assembly metrics.</p>"
    w, h, m = 520, 320, 45
    lo, hi = -1.0, 2.0  # log10 cm: 1 mm .. 1 m
    q_max = 180.0

    def x(dp_m: float) -> float:
        return m + (w - 2 * m) * (min(max(math.log10(max(dp_m * 100, 1e-3)), lo), hi) - lo) / (hi - lo)

    def y(dq: float) -> float:
        return h - m + (2 * m - h) * min(dq, q_max) / q_max

    parts = [f'<svg class="scatter" xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}">',
             f'<rect x="{m}" y="{m}" width="{w - 2 * m}" height="{h - 2 * m}" fill="none" stroke="#999"/>']
    for cm in (0.1, 1, 10, 100):
        parts.append(f'<text x="{x(cm / 100):.1f}" y="{h - m + 14}" text-anchor="middle">{cm:g} cm</text>')
    for deg in (0, 30, 90, 180):
        parts.append(f'<text x="{m - 4}" y="{y(deg) + 4:.1f}" text-anchor="end">{deg}°</text>')
    parts += [f'<line class="threshold" x1="{x(STRICT_DP_M):.1f}" y1="{m}" x2="{x(STRICT_DP_M):.1f}" y2="{h - m}" '
              'stroke="#1b9e77" stroke-dasharray="4"/>',
              f'<line class="threshold" x1="{m}" y1="{y(STRICT_DQ_DEG):.1f}" x2="{w - m}" y2="{y(STRICT_DQ_DEG):.1f}" '
              'stroke="#1b9e77" stroke-dasharray="4"/>',
              f'<line class="threshold" x1="{m}" y1="{y(PAPER_DQ_DEG):.1f}" x2="{w - m}" y2="{y(PAPER_DQ_DEG):.1f}" '
              'stroke="#d95f02" stroke-dasharray="2"/>',
              f'<text x="{w - m}" y="{y(PAPER_DQ_DEG) - 4:.1f}" text-anchor="end" fill="#d95f02">paper: 30°</text>',
              f'<text x="{x(STRICT_DP_M) + 4:.1f}" y="{m + 12}" fill="#1b9e77">strict: 1 cm, 10°</text>',
              f'<text x="{w / 2}" y="{h - 8}" text-anchor="middle">delta_p</text>',
              f'<text x="12" y="{h / 2}" transform="rotate(-90 12 {h / 2})" text-anchor="middle">delta_q</text>']
    for r in points:
        colour = "#1b9e77" if r["success_paper"] else "#d62728"
        tip = html.escape(f"seed {r['seed']} {r['category']} {r['instance']}: {r['delta_p_m'] * 100:.1f} cm, "
                          f"{r['delta_q_deg']:.1f} deg")
        parts.append(f'<circle cx="{x(r["delta_p_m"]):.1f}" cy="{y(r["delta_q_deg"]):.1f}" r="4" fill="{colour}" '
                     f'fill-opacity="0.75"><title>{tip}</title></circle>')
    return "".join(parts) + "</svg>"


def thumbnail(run_dir: str) -> str:
    """The camera at the failure, as a data URI ('' when the episode left no readable recording)."""
    from runtime.review.analysis import review
    from runtime.review.frames import image_at
    from runtime.review.recording import RecordingError, load_run

    try:
        run = load_run(Path(run_dir))
    except RecordingError:
        return ""
    r = review(run)
    image = image_at(run.images(), r.failure.time if r.failure else r.sim_time)
    if image is None:
        return ""
    return f"data:{image.media_type};base64,{base64.b64encode(image.data).decode()}"


def failure_entries(rows: list[dict], out: Path) -> str:
    parts = []
    for r in rows:
        if r["status"] == "succeeded":
            continue
        run_dir = r.get("run_dir") or ""
        has_recording = bool(run_dir) and (Path(run_dir) / "recording.rrd").is_file()
        src = thumbnail(run_dir) if has_recording else ""
        picture = f'<img alt="failure frame" src="{src}">' if src else "<div>(no recording)</div>"
        metrics = (f"{r['delta_p_m'] * 100:.1f} cm / {r['delta_q_deg']:.1f} deg apart; "
                   if r.get("delta_p_m") is not None else "")
        commands = ""
        if has_recording:
            rrd = Path(run_dir) / "recording.rrd"
            link = html.escape(str(rrd.relative_to(out)) if rrd.is_relative_to(out) else rrd.as_uri())
            commands = (f'<br><code>runtime review {html.escape(run_dir)} --open</code>'
                        f'<br><code>.venv/bin/rerun {html.escape(str(rrd))}</code> (<a href="{link}">recording</a>)')
        parts.append(f'<div class="fail" data-seed="{r["seed"]}">{picture}<div><b>seed {r["seed"]}: '
                     f'{html.escape(r["category"])} {r["instance"]}</b> — {html.escape(r["status"])} in '
                     f'{html.escape(str(r.get("failed_phase") or r.get("failed_state") or "-"))}<br>'
                     f'{html.escape(metrics)}{html.escape(r.get("reason") or "")}{commands}</div></div>')
    return "\n".join(parts) or "<p>Every episode succeeded.</p>"


def write_report(out: Path, rows: list[dict], summary: dict) -> Path:
    out = Path(out).resolve()
    n = len(rows)
    header = (f"{n} episode(s) of split {html.escape(str(summary.get('split')))}, config "
              f"<code>{html.escape(str(summary.get('config')))}</code>"
              + "".join(f" <code>--set {html.escape(o)}</code>" for o in summary.get("overrides", [])))
    page = f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>Evaluation report</title><style>{CSS}</style></head>
<body><h1>Evaluation report</h1><p>{header}</p>
<h2>Success by category</h2>{category_table(rows)}
<h2>Failures by phase</h2>{phase_bars(rows)}
<h2>delta_p against delta_q</h2>{scatter(rows)}
<p><small>green: assembled by the paper's metric; red: not. Lines: strict (1 cm, 10°), the paper's 30°; its
distance threshold is half each object's size.</small></p>
<h2>Episodes that did not succeed</h2>{failure_entries(rows, out)}
</body></html>
"""
    path = out / "report.html"
    path.write_text(page)
    return path
