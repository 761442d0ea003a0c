"""The report's web pages: static HTML that opens from disk, no server and no script.

* ``OUT/index.html``: every paper's verdicts at a glance.
* ``OUT/PAPER.html``: each row, the paper's value beside ours with the verdict and the
  rule, then each run with its command, provenance, plots and video.
* ``RUN/report.html``: one run's page (``locomotor run ... --report`` writes it too): its
  provenance, the rows it measures, plots, video, config and metrics.
"""

from __future__ import annotations

import html
from collections.abc import Iterable, Sequence
from pathlib import Path
from typing import Any

from locomotor.reproduce.claims import PaperClaims
from locomotor.reproduce.judge import RowResult
from locomotor.reproduce.provenance import PROVENANCE_FILE, read_json
from locomotor.reproduce.rules import AGREES, DEVIATES, NOT_BUILT, VERDICTS, format_value

_CSS = """
body { font-family: system-ui, sans-serif; margin: 2em auto; max-width: 72em; color: #222;
       line-height: 1.4; padding: 0 1em; }
table { border-collapse: collapse; margin: 1em 0; }
table.rows { width: 100%; } table.rows td:first-child { width: 34%; }
th, td { border: 1px solid #ccc; padding: 0.3em 0.6em; text-align: left; vertical-align: top; }
th { background: #f3f3f3; }
td.agrees { background: #dff3df; } td.deviates { background: #f9dcdc; }
td.not-built { background: #eee; color: #555; }
.meta { color: #555; font-size: 0.9em; }
figure { display: inline-block; margin: 0.5em; } figure img { max-width: 34em; }
video { max-width: 48em; display: block; margin: 0.5em 0; }
code { background: #f6f6f6; padding: 0 0.2em; }
"""

VIDEO = "video.mp4"


def _esc(value: Any) -> str:
    return html.escape(str(value), quote=True)


def _page(title: str, body: str) -> str:
    return (f'<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
            f'<title>{_esc(title)}</title>\n<style>{_CSS}</style>\n</head>\n<body>\n'
            f"{body}\n</body>\n</html>\n")


def _css_class(verdict: str) -> str:
    return verdict.replace(" ", "-")


def _table(header: Sequence[str], rows: Iterable[Sequence[str]], css: str = "") -> str:
    """An HTML table; cells are HTML already (escape before)."""
    head = "".join(f"<th>{_esc(h)}</th>" for h in header)
    body = "\n".join("<tr>" + "".join(row) + "</tr>" for row in rows)
    klass = f' class="{css}"' if css else ""
    return f"<table{klass}>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table>"


def _td(text: str, css: str = "", raw: bool = False) -> str:
    klass = f' class="{css}"' if css else ""
    return f"<td{klass}>{text if raw else _esc(text)}</td>"


def provenance_line(provenance: dict[str, Any] | None) -> str:
    """Commit, date, machine and wall time of a run, in one line of text."""
    if not isinstance(provenance, dict):
        return "provenance not recorded"
    code = provenance.get("code", {})
    commit = code.get("commit")
    version = (f"commit {commit[:10]}" + (" with local edits" if code.get("edited") else "")
               if commit else f"locomotor {code.get('version', '?')} (no git checkout)")
    machine = provenance.get("machine", {})
    wall = provenance.get("wall_seconds")
    wall_text = f"{wall:.1f} s of wall time" if isinstance(wall, int | float) else "wall time ?"
    return (f"{version}, code {str(code.get('hash', '?'))[:12]}; {provenance.get('started', '?')}"
            f"; {machine.get('cpu', '?')}, {machine.get('cores', '?')} cores, "
            f"{machine.get('host', '?')}; MuJoCo {machine.get('mujoco', '?')}; {wall_text}")


def media(folder: Path, prefix: str) -> str:
    """The run's plots as inline images and its video as a player (paths from ``prefix``)."""
    parts = []
    for image in sorted(folder.glob("*.png")):
        parts.append(f'<figure><img src="{_esc(prefix + image.name)}" alt="{_esc(image.stem)}">'
                     f"<figcaption>{_esc(image.name)}</figcaption></figure>")
    if (folder / VIDEO).exists():
        parts.append(f'<video controls preload="metadata"><source src="{_esc(prefix + VIDEO)}" '
                     'type="video/mp4">Your browser cannot play MP4 video.</video>')
    return "\n".join(parts) if parts else "<p>No plots or video.</p>"


def _flatten(value: Any, prefix: str = "") -> list[tuple[str, str]]:
    """Dotted keys and shown values of nested JSON (long lists summarised)."""
    if isinstance(value, dict):
        return [row for key, inner in value.items()
                for row in _flatten(inner, f"{prefix}.{key}" if prefix else str(key))]
    if isinstance(value, list):
        if len(value) <= 8 and all(not isinstance(v, dict | list) for v in value):
            return [(prefix, ", ".join(format_value(v) for v in value) or "(none)")]
        return [(prefix, f"{len(value)} values (in the JSON file)")]
    return [(prefix, format_value(value))]


def rows_table(rows: Sequence[RowResult], run_links: dict[str, str] | None = None) -> str:
    """The rows: what, where in the paper, the paper's value, ours, the rule, the verdict."""
    cells = []
    for row in rows:
        claim = row.claim
        ours = "" if row.ours is None else format_value(row.ours)
        if ours and claim.unit:
            ours = f"{ours} {claim.unit}"
        if ours and row.other is not None:
            ours += f" (against {format_value(row.other)})"
        ours = _esc(ours) + (f'<br><span class="meta">{_esc(claim.metric)}</span>'
                             if claim.metric else "")
        rule = claim.rule.describe() if claim.rule is not None else ""
        detail = row.reason if row.verdict != "agrees" else ""
        note = f"<br><span class=\"meta\">{_esc(claim.note)}</span>" if claim.note else ""
        run = ""
        if claim.run is not None:
            target = (run_links or {}).get(claim.run)
            run = (f'<a href="{_esc(target)}">{_esc(claim.run)}</a>' if target
                   else _esc(claim.run))
        cells.append([
            _td(_esc(claim.what) + note, raw=True), _td(claim.source),
            _td(claim.paper_value),
            _td(ours, raw=True),
            _td(rule),
            _td(row.verdict + (f": {detail}" if detail else ""), _css_class(row.verdict)),
            _td(run, raw=True)])
    return _table(("figure", "paper's source", "paper", "ours", "agreement", "verdict", "run"),
                  cells, "rows")


def write_run_page(folder: Path, rows: Sequence[RowResult] = (), back: str | None = None,
                   description: str = "") -> Path:
    """Write ``folder/report.html`` for the run in ``folder``; its path.

    Args:
        folder: A run's folder (``config.json``, ``metrics.json``, maybe provenance, plots,
            video).
        rows: The rows this run measures (from a reproduction), shown first.
        back: A link back to the page that lists the run, or None.
        description: The experiment's one line, or "" for its id alone.
    """
    provenance = read_json(folder / PROVENANCE_FILE)
    config = read_json(folder / "config.json") or {}
    metrics = read_json(folder / "metrics.json") or {}
    experiment = (provenance or {}).get("experiment", folder.name)
    command = (provenance or {}).get("command", "")
    parts = [f"<h1>{_esc(experiment)}</h1>"]
    if back:
        parts.append(f'<p><a href="{_esc(back)}">back to the reproduction report</a></p>')
    if description:
        parts.append(f"<p>{_esc(description)}</p>")
    parts.append(f'<p class="meta">{_esc(provenance_line(provenance))}</p>')
    if command:
        parts.append(f"<p><code>{_esc(command)}</code></p>")
    if rows:
        parts += ["<h2>Rows it measures</h2>", rows_table(rows)]
    parts += ["<h2>Plots and video</h2>", media(folder, "")]
    parts += ["<h2>Metrics</h2>",
              _table(("key", "value"), ([_td(k), _td(v)] for k, v in _flatten(metrics)))]
    parts += ["<h2>Config</h2>", _table(("key", "value"), (
        [_td(k), _td(v)] for k, v in _flatten(config.get("config", {}))))]
    page = folder / "report.html"
    page.write_text(_page(f"{experiment}: run report", "\n".join(parts)))
    return page


def counts(rows: Sequence[RowResult]) -> dict[str, int]:
    """How many rows have each verdict."""
    return {verdict: sum(row.verdict == verdict for row in rows) for verdict in VERDICTS}


def write_paper_page(out: Path, table: PaperClaims, rows: Sequence[RowResult],
                     runs: dict[str, dict[str, Any]], mode: str) -> Path:
    """Write ``OUT/PAPER.html``; its path.

    Args:
        out: The report folder.
        table: The paper's claims.
        rows: Its judged rows.
        runs: Per run name: ``folder`` (relative to ``out``), ``command``, ``provenance``,
            ``outcome`` and ``message``.
        mode: What the runs were (quick or full), in a sentence.
    """
    tally = counts(rows)
    links = {name: f"{run['folder']}/report.html" for name, run in runs.items()}
    parts = [f"<h1>{_esc(table.title)}</h1>", '<p><a href="index.html">all papers</a></p>',
             f"<p>{_esc(table.citation)}</p>", f"<p><strong>{_esc(mode)}</strong></p>",
             f"<p>{tally[AGREES]} agree, {tally[DEVIATES]} deviate, {tally[NOT_BUILT]} not "
             "built.</p>", rows_table(rows, links), "<h2>Runs</h2>"]
    for name, run in runs.items():
        folder = run["folder"]
        parts.append(f'<h3 id="run-{_esc(name)}">{_esc(name)}: '
                     f'<a href="{_esc(folder)}/">{_esc(folder)}</a> '
                     f'(<a href="{_esc(folder)}/report.html">its page</a>, '
                     f'<a href="{_esc(folder)}.log">log</a>)</h3>')
        parts.append(f"<p><code>{_esc(run['command'])}</code></p>")
        parts.append(f'<p class="meta">{_esc(run["outcome"])}; '
                     f"{_esc(provenance_line(run['provenance']))}</p>")
        if run["message"]:
            parts.append(f"<p>{_esc(run['message'])}</p>")
        parts.append(media(out / folder, folder + "/"))
    page = out / f"{table.paper}.html"
    page.write_text(_page(f"{table.title}: reproduction", "\n".join(parts)))
    return page


def write_index(out: Path, papers: Sequence[tuple[PaperClaims, Sequence[RowResult]]],
                mode: str, generated: str, code: dict[str, Any]) -> Path:
    """Write ``OUT/index.html``: each paper's verdict counts, linking to its page."""
    cells = []
    for table, rows in papers:
        tally = counts(rows)
        cells.append([_td(f'<a href="{_esc(table.paper)}.html">{_esc(table.title)}</a>',
                          raw=True), _td(table.citation), _td(str(tally[AGREES]), AGREES),
                      _td(str(tally[DEVIATES]), DEVIATES),
                      _td(str(tally[NOT_BUILT]), _css_class(NOT_BUILT))])
    commit = code.get("commit")
    version = f"commit {commit[:10]}" if commit else f"locomotor {code.get('version')}"
    if code.get("edited"):
        version += " with local edits"
    body = "\n".join([
        "<h1>locomotor: reproduction of the papers</h1>",
        f'<p class="meta">Made {_esc(generated)} by {_esc(version)} (code '
        f"{_esc(str(code.get('hash', ''))[:12])}).</p>",
        f"<p><strong>{_esc(mode)}</strong></p>",
        _table(("paper", "citation", "agree", "deviate", "not built"), cells, "papers"),
        "<p>A row agrees when our measured value meets the rule stated beside it; each "
        "paper's page lists the rules, the runs and their plots and videos.</p>"])
    page = out / "index.html"
    page.write_text(_page("locomotor: reproduction report", body))
    return page
