"""The scorecard's pages: ``scorecard.md`` (the table, for a paper or a pull request) and
``report.html`` (one self-contained page: the table coloured by verdict with the better law of
each row marked, the figures of the worst cells, the command, versions and seeds; every figure
and script inside the file, nothing fetched).
"""

from __future__ import annotations

import base64
import html
import io
import math
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from auv_ftc_ros.apps.campaign.runner import kept_errors
from auv_ftc_ros.apps.scorecard.battery import STATS
from auv_ftc_ros.apps.scorecard.judge import FAIL, NOT_RUN, PASS, rank_key

WORST_CELLS = 3  # cells whose error figure the report shows
_UNITS = {s.key: s.unit for s in STATS}
_LABELS = {s.key: s.label for s in STATS}
_MARK = {PASS: "✓", FAIL: "✗", NOT_RUN: "–"}


def number(stat: str, value: Any) -> str:
    """A cell number as the tables show it: ``inf`` as ``∞``, none as ``—``."""
    if value is None:
        return "—"
    v = float(value)
    if math.isinf(v):
        return "∞"
    unit = _UNITS[stat]
    if unit == "%":
        return f"{v:.1f} %"
    if abs(v) >= 100:
        text = f"{v:,.0f}".replace(",", " ")
    elif abs(v) >= 1:
        text = f"{v:.2f}"
    else:
        text = f"{v:.3g}"
    return f"{text} {unit}"


def caveats(card: Mapping[str, Any]) -> list[str]:
    """What the card is not: the quick tier, a partial card."""
    out = []
    if card["tier"] == "quick":
        out.append("quick tier: fewer starts and shorter runs, a first look, not the verdict")
    if len(card["cells"]) < card["battery_cells"]:
        out.append(
            f"partial card: {len(card['cells'])} of the battery's {card['battery_cells']} cells"
        )
    return out


def _runs(n: int | None) -> str:
    return "no runs" if n is None else f"{n} run" + ("" if n == 1 else "s")


def _bound_text(bound: Mapping[str, Any]) -> str:
    """``≥ 90`` of a bound of ``scorecard.json`` (an envelope's or a check's)."""
    return f"{'≥' if bound['bound'] == 'min' else '≤'} {bound['threshold']:g}"


def _summary(result: Mapping[str, Any]) -> str:
    """``✓ 100.0 % · 0.052 m`` (verdict, converged, median RMS) or ``– not run``."""
    if result["verdict"] == NOT_RUN:
        return "– not run"
    s = result["stats"]
    return (
        f"{_MARK[result['verdict']]} {number('converged_pct', s['converged_pct'])} · "
        f"{number('rms_m_p50', s['rms_m_p50'])}"
    )


# --- markdown ------------------------------------------------------------------------------


def write_markdown(card: Mapping[str, Any], path: Path) -> None:
    """``scorecard.md``: the verdict table (one row per cell, one column per law), then each
    cell's envelope, notes and the provenance.
    """
    laws = card["controllers"]
    lines = [
        f"# auv-ftc scorecard {card['battery']['name']}: {card['controller']}"
        + "".join(f" ({c})" for c in caveats(card)),
        "",
        f"`{card['command']}`",
        "",
        "Each entry: verdict against the cell's envelope, share of runs converged, median RMS "
        "error; **bold** marks the better law of the row (docs/scorecard.md).",
        "",
        "| cell | " + " | ".join(laws) + " |",
        "|---|" + "---|" * len(laws),
    ]
    for cell in card["cells"]:
        entries = []
        for law in laws:
            text = _summary(cell["results"][law])
            entries.append(f"**{text}**" if law in cell["better"] else text)
        lines.append(f"| {cell['name']} | " + " | ".join(entries) + " |")
    lines += ["", "| law | pass | fail | not run |", "|---|---|---|---|"]
    for law, t in card["totals"].items():
        lines.append(f"| {law} | {t[PASS]} | {t[FAIL]} | {t[NOT_RUN]} |")
    lines += ["", "## Cells", ""]
    for cell in card["cells"]:
        bounds = ", ".join(f"{_LABELS[b['stat']]} {_bound_text(b)}" for b in cell["envelope"])
        lines.append(
            f"- **{cell['name']}**: {cell['why']} {_runs(cell['runs'])}, seed {cell['seed']}, "
            f"{cell['duration_s']} s, converged = within {cell['converge_tol_m']} m over "
            f"{cell['converge_window_s']} s. Envelope: {bounds or 'none'}."
        )
        for law in laws:
            for note in cell["results"][law].get("notes", []):
                lines.append(f"  - {law}: {note}")
    prov = card["provenance"]
    lines += [
        "",
        f"Battery `{card['battery']['name']}` sha256 `{card['battery']['sha256']}`; "
        f"packages {prov['packages']}; git {prov['git']}; Python {prov['python']}, "
        f"numpy {prov['numpy']}; controllers {prov['controllers']}.",
        "",
    ]
    path.write_text("\n".join(lines))


# --- figures -------------------------------------------------------------------------------


def _png(fig: Any) -> str:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=90)
    return base64.b64encode(buf.getvalue()).decode("ascii")


def worst_cells(card: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    """The judged law's worst cells, by the ranking of the better law (:func:`judge.rank_key`)
    from its low end: failed first, then fewer converged, then a larger median RMS error (at
    most :data:`WORST_CELLS`; cells it did not run are left out).
    """
    law = card["controller"]
    ran = [c for c in card["cells"] if c["results"][law]["verdict"] != NOT_RUN]
    return sorted(ran, key=lambda c: rank_key(c["results"][law]))[:WORST_CELLS]


def figures(card: Mapping[str, Any], out: Path) -> list[tuple[str, str]]:
    """``(caption, base64 PNG)``: the share converged of every cell and law, and the error of
    each law's worst run in the judged law's worst cells (the series the chunks kept).
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    laws = card["controllers"]
    cells = card["cells"]
    shown: list[tuple[str, str]] = []
    fig, ax = plt.subplots(figsize=(8.0, 0.32 * len(cells) * len(laws) + 1.2))
    height = 0.8 / len(laws)
    for j, law in enumerate(laws):
        ys = [i + j * height for i in range(len(cells))]
        vals = [
            c["results"][law]["stats"]["converged_pct"]
            if c["results"][law]["verdict"] != NOT_RUN
            else 0.0
            for c in cells
        ]
        ax.barh(ys, vals, height=height, label=law)
    ax.set_yticks([i + 0.4 - height / 2 for i in range(len(cells))], [c["name"] for c in cells])
    ax.invert_yaxis()
    ax.set_xlabel("runs converged (%)")
    ax.set_xlim(0, 100)
    ax.legend(loc="lower right", fontsize=8)
    fig.tight_layout()
    shown.append(
        ("Share of runs converged, per cell and law (a law that did not run: 0).", _png(fig))
    )
    plt.close(fig)
    for cell in worst_cells(card):
        fig, ax = plt.subplots(figsize=(8.0, 3.2))
        drawn = False
        for law in laws:
            r = cell["results"][law]
            run = r.get("worst_run")
            if r["verdict"] == NOT_RUN or run is None:
                continue
            kept = kept_errors(out / "cells" / cell["name"] / law, [run])
            if run not in kept:
                continue
            t, e = kept[run]
            ax.semilogy(t, e, lw=0.9, label=f"{law} (run {run})")
            drawn = True
        tol = cell["converge_tol_m"]
        window = cell["converge_window_s"]
        ax.axhline(tol, color="k", ls="--", lw=0.8, label=f"tolerance {tol:g} m")
        ax.axvspan(window[0], window[1], color="0.9", zorder=0)
        ax.set_xlabel("t (s)")
        ax.set_ylabel("tracking error (m)")
        ax.set_title(f"{cell['name']}: each law's worst run")
        if drawn:
            ax.legend(fontsize=8)
        fig.tight_layout()
        shown.append(
            (
                f"{cell['name']}: {cell['why']} The tracking error of each law's worst run "
                f"(largest error in the window, shaded); converged = below the dashed line "
                f"over the whole window.",
                _png(fig),
            )
        )
        plt.close(fig)
    return shown


# --- html ----------------------------------------------------------------------------------

_CSS = """
body { font-family: sans-serif; margin: 1.5em; color: #222; }
table { border-collapse: collapse; font-size: 0.85em; }
th, td { border: 1px solid #bbb; padding: 0.3em 0.5em; vertical-align: top; }
thead th { background: #eee; position: sticky; top: 0; }
td.pass { background: #dff3df; } td.fail { background: #f8dcdc; } td.not-run { background: #eee; }
td.better { outline: 3px solid #2a7; outline-offset: -3px; }
.verdict { font-weight: bold; } .star { color: #2a7; }
table.stats td, table.stats th { border: none; padding: 0 0.4em 0 0; font-size: 0.95em; }
.ok { color: #176317; } .bad { color: #a01010; font-weight: bold; }
.notes { margin: 0.2em 0 0 1em; padding: 0; color: #555; }
figure { margin: 1em 0; } img { max-width: 100%; border: 1px solid #ccc; }
code { background: #f4f4f4; padding: 0.1em 0.3em; }
"""

# the only script: a filter for the rows the judged law failed (no external code)
_SCRIPT = """
document.getElementById('only-failed').addEventListener('change', function (event) {
  var rows = document.querySelectorAll('#scorecard > tbody > tr');
  for (var i = 0; i < rows.length; i++) {
    var failed = rows[i].getAttribute('data-judged') !== 'pass';
    rows[i].style.display = (event.target.checked && !failed) ? 'none' : '';
  }
});
"""


def _law_cell(law: str, result: Mapping[str, Any], is_better: bool) -> str:
    verdict = result["verdict"]
    classes = [verdict.replace(" ", "-")] + (["better"] if is_better else [])
    star = (
        ' <span class="star" title="the better law of this row">★ better</span>'
        if is_better
        else ""
    )
    parts = [
        f'<td class="{" ".join(classes)}" data-law="{html.escape(law)}" '
        f'data-verdict="{html.escape(verdict)}">',
        f'<div class="verdict">{_MARK[verdict]} {html.escape(verdict.upper())}{star}</div>',
    ]
    if verdict != NOT_RUN:
        bounds = {c["stat"]: c for c in result["checks"]}
        parts.append('<table class="stats">')
        for stat in STATS:
            value = result["stats"].get(stat.key)
            check = bounds.get(stat.key)
            bound = ""
            if check is not None:
                cls = "ok" if check["pass"] else "bad"
                bound = f' <span class="{cls}">({html.escape(_bound_text(check))})</span>'
            parts.append(
                f"<tr><th>{html.escape(stat.label)}</th>"
                f"<td>{html.escape(number(stat.key, value))}{bound}</td></tr>"
            )
        parts.append("</table>")
        parts.append(
            f"<div>{_runs(result['runs'])}: {result['converged']} converged, "
            f"{result['diverged']} diverged, {result['refused']} refused; "
            f"{result['engine']} engine</div>"
        )
    notes = result.get("notes", [])
    if notes:
        parts.append(
            '<ul class="notes">' + "".join(f"<li>{html.escape(n)}</li>" for n in notes) + "</ul>"
        )
    parts.append("</td>")
    return "".join(parts)


def write_html(card: Mapping[str, Any], out: Path, path: Path) -> None:
    """``report.html`` (see the module docstring)."""
    laws = card["controllers"]
    judged = card["controller"]
    title = f"auv-ftc scorecard {card['battery']['name']}: {judged}"
    head = "".join(f"<th>{html.escape(law)}</th>" for law in laws)
    body = []
    for cell in card["cells"]:
        defn = (
            f"{html.escape(cell['why'])}<br><small>scenario {html.escape(str(cell['scenario']))}, "
            f"{_runs(cell['runs'])}, seed {cell['seed']}, {cell['duration_s']} s; converged = "
            f"within {cell['converge_tol_m']} m over {cell['converge_window_s']} s</small>"
        )
        tds = "".join(_law_cell(law, cell["results"][law], law in cell["better"]) for law in laws)
        body.append(
            f'<tr data-cell="{html.escape(cell["name"])}" '
            f'data-judged="{html.escape(cell["results"][judged]["verdict"])}">'
            f"<th>{html.escape(cell['name'])}</th><td>{defn}</td>{tds}</tr>"
        )
    totals = "".join(
        f"<li><b>{html.escape(law)}</b>: {t[PASS]} pass, {t[FAIL]} fail, {t[NOT_RUN]} not run</li>"
        for law, t in card["totals"].items()
    )
    figs = "".join(
        f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
        f"<figcaption>{html.escape(caption)}</figcaption></figure>"
        for caption, data in figures(card, out)
    )
    prov, bat, esc = card["provenance"], card["battery"], html.escape
    provenance = [
        f"battery {esc(bat['name'])} ({esc(bat['file'])}), "
        f"sha256 <code>{esc(bat['sha256'])}</code>",
        f"packages: {esc(str(prov['packages']))}; git {esc(str(prov['git']))}",
        f"Python {esc(prov['python'])}, numpy {esc(prov['numpy'])}",
        f"controllers: {esc(str(prov['controllers']))}",
        "seeds: " + esc(", ".join(f"{c['name']} {c['seed']}" for c in card["cells"])),
    ]
    quick = "".join(f"<p><b>{html.escape(c)}</b></p>" for c in caveats(card))
    page = f"""<!doctype html>
<html lang="en"><head><meta charset="utf-8">
<title>{html.escape(title)}</title>
<style>{_CSS}</style></head>
<body>
<h1>{html.escape(title)}</h1>
{quick}
<p>{html.escape(card["battery"]["description"])}</p>
<p>Command: <code>{html.escape(card["command"])}</code></p>
<ul>{totals}</ul>
<p>Each law's entry: its verdict against the cell's envelope (bounds in brackets beside their
numbers, red when missed), its numbers over the cell's runs, and notes; ★ marks the better law
of the row (passed, then more runs converged, then a smaller median RMS error).</p>
<label><input type="checkbox" id="only-failed">
only the cells {html.escape(judged)} did not pass</label>
<table id="scorecard"><thead><tr><th>cell</th><th>condition</th>{head}</tr></thead>
<tbody>{"".join(body)}</tbody></table>
<h2>Figures</h2>
{figs}
<h2>Provenance</h2>
<ul>{"".join(f"<li>{p}</li>" for p in provenance)}</ul>
<script>{_SCRIPT}</script>
</body></html>
"""
    path.write_text(page)


def write_reports(card: Mapping[str, Any], out: Path) -> None:
    """``scorecard.md`` and ``report.html`` in ``out``."""
    write_markdown(card, out / "scorecard.md")
    write_html(card, out, out / "report.html")
