"""The README's table of measured results, made from a reproduction's ``results.json``.

The README's "Measured results" section holds the block between :data:`BEGIN` and
:data:`END`; ``locomotor reproduce all --readme README.md`` writes it, and a test checks
that it is what :func:`render` makes of the shipped results, and that those results are of
today's claims tables, so that neither can drift from the code.
"""

from __future__ import annotations

from typing import Any

BEGIN = "<!-- reproduce:begin (made by `locomotor reproduce all --readme README.md`) -->"
END = "<!-- reproduce:end -->"


def _cell(text: Any) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def render(results: dict[str, Any]) -> str:
    """The block, markers included: one table per paper, then how it was made."""
    code = results.get("code", {})
    commit = code.get("commit")
    version = f"commit {commit[:10]}" if commit else f"locomotor {code.get('version')}"
    if code.get("edited"):
        version += " with local edits"
    lines = [BEGIN, "",
             f"{results['mode_text']} Made by `{results['command']}` at {version} on "
             f"{results['generated'][:10]}; the report's pages show each run's plots, video "
             "and provenance.", ""]
    for paper in results["papers"]:
        verdicts = [row["verdict"] for row in paper["rows"]]
        lines += [f"**{paper['title']}** ({paper['citation']}): "
                  f"{verdicts.count('agrees')} agree, {verdicts.count('deviates')} deviate, "
                  f"{verdicts.count('not built')} not built.", "",
                  "| figure | paper | ours | agreement | verdict |",
                  "| --- | --- | --- | --- | --- |"]
        for row in paper["rows"]:
            ours = row["ours_text"]
            verdict = row["verdict"]
            if verdict == "not built":
                verdict = f"not built: {row['reason']}"
            lines.append(f"| {_cell(row['what'])} ({_cell(row['source'])}) | "
                         f"{_cell(row['paper_value'])} | {_cell(ours)} | "
                         f"{_cell(row['rule'])} | {_cell(verdict)} |")
        lines.append("")
    lines.append(END)
    return "\n".join(lines)


def replace_block(text: str, block: str) -> str:
    """``text`` with its block between the markers replaced by ``block``.

    Raises:
        ValueError: ``text`` does not hold exactly one pair of markers, in order.
    """
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start or text.count(BEGIN) != 1 or text.count(END) != 1:
        raise ValueError(f"expected one line {BEGIN!r} and, after it, one {END!r}")
    return text[:start] + block + text[end + len(END):]


def block_of(text: str) -> str:
    """The block between the markers of ``text``, markers included (see :func:`replace_block`)."""
    start, end = text.find(BEGIN), text.find(END)
    if start < 0 or end < start:
        raise ValueError(f"expected one line {BEGIN!r} and, after it, one {END!r}")
    return text[start:end + len(END)]
