"""``locomotor reproduce``: run each paper's headline experiments and write the report."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from locomotor.reproduce.claims import PAPERS, ClaimsError, PaperClaims

EXIT_OK, EXIT_DEVIATES, EXIT_BAD_INPUT, EXIT_FAILED, EXIT_INTERRUPTED = 0, 1, 2, 4, 130
RESULTS_FILE = "results.json"
QUICK_TEXT = ("Quick reproduction (--quick): the runs are shortened as each run's command "
              "shows (fewer seconds, trials or values than the paper's conditions); a full "
              "reproduction leaves --quick out.")
FULL_TEXT = "Full reproduction: each run under the conditions its row names."


def add_parser(commands: argparse._SubParsersAction) -> None:
    """Add the ``reproduce`` subcommand to the command's subparsers."""
    reproduce = commands.add_parser(
        "reproduce", help="run a paper's headline experiments and write a web report of the "
                          "paper's values beside ours")
    reproduce.add_argument(
        "paper", help=f"{', '.join(PAPERS)}, all, or a claims table of your own (FILE.toml)")
    reproduce.add_argument("--out", type=Path, default=Path("reports"),
                           help="the report's folder (default reports/); runs already in it "
                                "with the same config and code are reused")
    reproduce.add_argument("--quick", action="store_true",
                           help="shortened runs (stated on every page)")
    reproduce.add_argument("--strict", action="store_true",
                           help="exit with status 1 when a row deviates")
    reproduce.add_argument("--list", action="store_true",
                           help="print the rows and the runs they need, and run nothing")
    reproduce.add_argument("--markdown", action="store_true",
                           help="also print the results as the README's Markdown block")
    reproduce.add_argument("--readme", type=Path, default=None, metavar="README.md",
                           help="also write the Markdown block into this file, between its "
                                "reproduce markers")
    reproduce.add_argument("--no-progress", action="store_true", help="no progress lines")


def _fail(message: str) -> int:
    print(f"locomotor: error: {message}", file=sys.stderr)
    return EXIT_BAD_INPUT


def tables_for(paper: str) -> list[PaperClaims]:
    """The checked claims tables a ``paper`` argument names.

    Raises:
        ClaimsError: An unknown paper, an unreadable file or a table that does not fit the
            registered experiments.
    """
    from locomotor.reproduce.claims import check_against_experiments, load_file, load_paper

    if paper.endswith(".toml"):
        tables = [load_file(Path(paper))]
    else:
        tables = [load_paper(name) for name in (PAPERS if paper == "all" else (paper,))]
    for table in tables:
        check_against_experiments(table)
    return tables


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ClaimsError(f"--out {out}: is a file; expected a folder for the report")
    for ancestor in out.parents:
        if ancestor.exists():
            if not ancestor.is_dir():
                raise ClaimsError(f"--out {out}: lies under the file {ancestor}; expected a "
                                  "folder path")
            break


def _check_readme(readme: Path | None) -> None:
    if readme is None:
        return
    from locomotor.reproduce.markdown import block_of

    try:
        block_of(readme.read_text())
    except OSError as error:
        raise ClaimsError(f"--readme {readme}: cannot be read ({error.strerror})") from None
    except ValueError as error:
        raise ClaimsError(f"--readme {readme}: {error}") from None


def main(args: argparse.Namespace) -> int:
    """Run the ``reproduce`` subcommand; the exit status (0, 1 with --strict, 2, 4)."""
    try:
        tables = tables_for(args.paper)
        _check_out(args.out)
        _check_readme(args.readme)
    except ClaimsError as error:
        return _fail(str(error))
    if args.list:
        _print_plan(tables, args.quick)
        return EXIT_OK
    from locomotor.reproduce.runs import make_runs

    args.out.mkdir(parents=True, exist_ok=True)
    jobs = [(table.paper, spec) for table in tables for spec in table.runs_needed()]
    try:
        made = make_runs(jobs, args.out, args.quick, progress=not args.no_progress)
    except KeyboardInterrupt:
        print(f"locomotor: reproduce interrupted; the runs finished so far are in "
              f"{args.out / 'runs'} and are reused by the same command", file=sys.stderr)
        return EXIT_INTERRUPTED
    results = write_report(args.out, tables, made, args.quick, _command_text(args))
    for paper in results["papers"]:
        verdicts = [row["verdict"] for row in paper["rows"]]
        print(f"{paper['paper']}: {verdicts.count('agrees')} agree, "
              f"{verdicts.count('deviates')} deviate, {verdicts.count('not built')} not built "
              f"-> {args.out / (paper['paper'] + '.html')}")
    print(f"report: {args.out / 'index.html'}")
    if args.markdown or args.readme is not None:
        from locomotor.reproduce.markdown import render, replace_block

        block = render(results)
        if args.markdown:
            print(block)
        if args.readme is not None:
            args.readme.write_text(replace_block(args.readme.read_text(), block))
    failed = [r for r in made.values() if r.outcome == "failed"]
    for result in failed:
        print(f"locomotor: error: run {result.folder} failed ({result.message})",
              file=sys.stderr)
    if failed:
        return EXIT_FAILED
    deviating = any(row["verdict"] == "deviates" for p in results["papers"] for row in p["rows"])
    return EXIT_DEVIATES if args.strict and deviating else EXIT_OK


def _ours_text(row, format_value) -> str:
    """Our value as the tables write it: with its unit, and an ordering's other value."""
    if row.ours is None:
        return ""
    text = f"{format_value(row.ours)} {row.claim.unit}".strip()
    if row.other is not None:
        text += f" (against {format_value(row.other)})"
    return text


def _command_text(args: argparse.Namespace) -> str:
    parts = ["locomotor reproduce", args.paper]
    if args.quick:
        parts.append("--quick")
    return " ".join(parts)


def _print_plan(tables: list[PaperClaims], quick: bool) -> None:
    from locomotor.reproduce.claims import BUILT

    for table in tables:
        print(f"{table.paper}: {table.title}")
        for claim in table.claims:
            how = (f"{claim.metric} of run {claim.run}, {claim.rule.describe()}"
                   if claim.status == BUILT and claim.rule is not None
                   else f"not built: {claim.why}")
            print(f"  {claim.id}: {claim.what} (paper: {claim.paper_value}; {claim.source}) "
                  f"-- {how}")
        for spec in table.runs_needed():
            print(f"  run {spec.name}: {spec.command(quick)}")


def write_report(out: Path, tables: list[PaperClaims], made: dict, quick: bool,
                 command: str) -> dict[str, Any]:
    """Judge every row, write every page and ``results.json``; the results.

    Args:
        out: The report folder.
        tables: The papers' tables.
        made: Each run's :class:`~locomotor.reproduce.runs.RunResult` by (paper, run).
        quick: Whether the runs were shortened.
        command: The reproduce command, as typed.
    """
    from locomotor.experiments.registry import specs
    from locomotor.reproduce.judge import judge_table
    from locomotor.reproduce.pages import write_index, write_paper_page, write_run_page
    from locomotor.reproduce.provenance import code_version, now
    from locomotor.reproduce.rules import format_value

    mode = QUICK_TEXT if quick else FULL_TEXT
    descriptions = {key: spec.description for key, spec in specs().items()}
    papers, judged = [], []
    for table in tables:
        runs = {spec.name: made[(table.paper, spec.name)] for spec in table.runs_needed()}
        rows = judge_table(table, {n: r.metrics for n, r in runs.items()},
                           {n: f"the run failed: {r.message}" for n, r in runs.items()
                            if r.metrics is None})
        judged.append((table, rows))
        shown = {}
        for name, result in runs.items():
            folder = result.folder.relative_to(out).as_posix()
            shown[name] = {"folder": folder, "command": result.spec.command(quick),
                           "outcome": result.outcome, "message": result.message,
                           "provenance": result.provenance,
                           "experiment": result.spec.experiment}
            if (result.folder / "config.json").exists():
                write_run_page(result.folder, [r for r in rows if r.claim.run == name],
                               back=f"../../{table.paper}.html",
                               description=descriptions.get(result.spec.experiment, ""))
        write_paper_page(out, table, rows, shown, mode)
        papers.append({
            "paper": table.paper, "title": table.title, "citation": table.citation,
            "rows": [{"id": r.claim.id, "what": r.claim.what, "source": r.claim.source,
                      "paper_value": r.claim.paper_value, "run": r.claim.run,
                      "metric": r.claim.metric, "unit": r.claim.unit, "ours": r.ours,
                      "other": r.other,
                      "ours_text": _ours_text(r, format_value),
                      "rule": r.claim.rule.describe() if r.claim.rule else "",
                      "verdict": r.verdict, "reason": r.reason} for r in rows],
            "runs": {name: {k: v for k, v in run.items() if k != "provenance"}
                     | {"wall_seconds": (run["provenance"] or {}).get("wall_seconds")}
                     for name, run in shown.items()}})
    generated = now()
    code = code_version()
    write_index(out, judged, mode, generated, code)
    results = {"generated": generated, "mode": "quick" if quick else "full",
               "mode_text": mode, "command": command, "code": code, "papers": papers}
    (out / RESULTS_FILE).write_text(json.dumps(results, indent=1, sort_keys=True,
                                               default=str) + "\n")
    return results
