"""The README's table of measured results is what the shipped reproduction's results give,
and those results are of today's claims tables and rules."""

import json
from pathlib import Path

from locomotor.reproduce.claims import PAPERS, load_paper
from locomotor.reproduce.markdown import block_of, render

ROOT = Path(__file__).parent.parent
RESULTS = ROOT / "docs" / "reproduction" / "results.json"


def _results():
    return json.loads(RESULTS.read_text())


def test_the_readme_holds_the_table_made_from_the_shipped_results():
    assert block_of((ROOT / "README.md").read_text()) == render(_results()), (
        "regenerate: locomotor reproduce all --out reports --readme README.md, then copy "
        "reports/results.json to docs/reproduction/results.json")


def test_the_shipped_results_are_of_todays_claims_and_rules():
    results = _results()
    assert [paper["paper"] for paper in results["papers"]] == list(PAPERS)
    for paper in results["papers"]:
        table = load_paper(paper["paper"])
        assert [row["id"] for row in paper["rows"]] == [claim.id for claim in table.claims]
        for row, claim in zip(paper["rows"], table.claims, strict=True):
            assert (row["what"], row["paper_value"], row["source"], row["metric"]) == (
                claim.what, claim.paper_value, claim.source, claim.metric), claim.id
            if claim.rule is None:
                assert row["verdict"] == "not built" and row["reason"] == claim.why
                continue
            assert row["rule"] == claim.rule.describe(), claim.id
            if row["ours"] is not None:  # judged again by today's rule: the same verdict
                assert claim.rule.judge(row["ours"], row["other"])[0] == row["verdict"], claim.id
