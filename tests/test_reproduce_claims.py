"""Claims tables and rules of agreement: each rule scores a worse value worse, bad tables name
what is wrong, and the shipped tables fit the registered experiments."""

import pytest

from locomotor.cli import main
from locomotor.reproduce.claims import (
    NOT_BUILT,
    PAPERS,
    ClaimsError,
    check_against_experiments,
    load_file,
    load_paper,
)
from locomotor.reproduce.judge import judge_row, metric_value
from locomotor.reproduce.rules import AGREES, DEVIATES, Rule, RuleError


@pytest.mark.parametrize("data, good, bad", [
    ({"kind": "within", "target": 0.05, "rel_tol": 0.2}, 0.057, 0.065),
    ({"kind": "within", "target": 0.783, "tol": 0.1}, 0.82, 0.6),
    ({"kind": "band", "low": 2.72, "high": 2.85}, 2.8, 2.9),
    ({"kind": "at_least", "value": 41}, 41, 40),
    ({"kind": "at_most", "value": 0.07}, 0.05, 0.08),
    ({"kind": "equals", "value": True}, True, False),
])
def test_each_rule_agrees_with_a_good_value_and_not_a_worse_one(data, good, bad):
    rule = Rule.from_data(data, "rule")
    assert rule.judge(good)[0] == AGREES
    assert rule.judge(bad)[0] == DEVIATES
    assert rule.judge(None)[0] == DEVIATES  # nothing measured never agrees
    assert rule.judge(float("nan"))[0] == DEVIATES


def test_equals_does_not_take_one_for_true():
    assert Rule.from_data({"kind": "equals", "value": True}, "r").judge(1)[0] == DEVIATES


def test_an_ordering_compares_with_the_other_value_and_its_margin():
    rule = Rule.from_data({"kind": "greater_than", "other": "off:drift", "margin": 0.5}, "r")
    assert rule.judge(2.0, 1.0)[0] == AGREES
    assert rule.judge(1.2, 1.0)[0] == DEVIATES  # above, but not by the margin
    assert rule.judge(2.0, None)[0] == DEVIATES
    below = Rule.from_data({"kind": "less_than", "other": "drift"}, "r")
    assert below.judge(0.1, 0.2)[0] == AGREES and below.judge(0.3, 0.2)[0] == DEVIATES


@pytest.mark.parametrize("data, words", [
    ({"kind": "close"}, "kind = 'close'"),
    ({"kind": "band", "low": 1}, "needs high"),
    ({"kind": "at_least", "value": 1, "tol": 2}, "tol: not a field"),
    ({"kind": "within", "target": 1}, "exactly one of tol, rel_tol"),
    ({"kind": "within", "target": 1, "tol": -1}, "tol = -1"),
    ({"kind": "at_most", "value": "7"}, "value = '7': expected a number"),
    ({"kind": "band", "low": 3, "high": 1}, "low = 3 is above high = 1"),
])
def test_a_bad_rule_names_the_field(data, words):
    with pytest.raises(RuleError, match=words.replace("(", r"\(")):
        Rule.from_data(data, "rule")


def _table(tmp_path, text):
    path = tmp_path / "t.toml"
    path.write_text('paper = "t"\ntitle = "T"\ncitation = "C"\n' + text)
    return path


_RUN = '[runs.a]\nexperiment = "sns-strain-filter-v1"\n'
_ROW = ('[[claims]]\nid = "x"\nwhat = "w"\npaper_value = "1"\nsource = "fig. 1"\n'
        'run = "a"\nmetric = "peak_max_mv"\nrule = {kind = "at_least", value = 1}\n')


@pytest.mark.parametrize("text, words", [
    (_RUN + _ROW.replace('run = "a"', 'run = "b"'), "run = 'b': no \\[runs.b\\]"),
    (_RUN + _ROW + _ROW, "claim id 'x' is used twice"),
    (_RUN + _ROW.replace('source', 'sauce'), "sauce: not a field"),
    (_RUN.replace("experiment", "seed = -1\nexperiment"), "seed = -1"),
    (_RUN + _ROW + 'status = "not built"\n', "a row not built measures nothing"),
    (_RUN + _ROW.replace("id = \"x\"", "id = \"Bad Id\""), "id = 'Bad Id'"),
    ("[[claims]]\nid = \"n\"\nwhat = \"w\"\npaper_value = \"1\"\nsource = \"s\"\n"
     'status = "not built"\n', "why = None"),
])
def test_a_bad_table_names_what_is_wrong(tmp_path, text, words):
    with pytest.raises(ClaimsError, match=words):
        load_file(_table(tmp_path, text))


def test_a_table_is_checked_against_the_experiment_before_any_run(tmp_path):
    wrong_key = load_file(_table(tmp_path, _RUN.replace(
        'v1"\n', 'v1"\nset = ["no_such_key=1"]\n') + _ROW))
    with pytest.raises(ClaimsError, match="no_such_key"):
        check_against_experiments(wrong_key)
    wrong_metric = load_file(_table(tmp_path, _RUN + _ROW.replace("peak_max_mv", "peak_mv")))
    with pytest.raises(ClaimsError, match="metric 'peak_mv' is not a metric of "
                                          "sns-strain-filter-v1"):
        check_against_experiments(wrong_metric)


@pytest.mark.parametrize("paper", PAPERS)
def test_every_shipped_table_fits_the_experiments(paper):
    table = load_paper(paper)
    check_against_experiments(table)
    assert table.paper == paper and table.claims
    built = [claim for claim in table.claims if claim.status != NOT_BUILT]
    assert built, f"{paper}: no row is measured"
    for spec in table.runs.values():  # every run a row needs is defined once, shared
        assert spec.experiment
    assert sum(spec.video for spec in table.runs_needed()) <= 1


def test_metric_values_are_found_by_dotted_keys_holding_dots():
    metrics = {"arms": {"rules_on": {"tcs": 0.8}}, "figure4": {"mse": {"5.0": 1e-3}},
               "duty_factor": {"L1": 0.6}}
    assert metric_value(metrics, "arms.rules_on.tcs") == 0.8
    assert metric_value(metrics, "figure4.mse.5.0") == 1e-3
    assert metric_value(metrics, "duty_factor.L1") == 0.6


def test_a_row_whose_run_failed_deviates_with_the_reason(tmp_path):
    table = load_file(_table(tmp_path, _RUN + _ROW))
    row = judge_row(table.claims[0], {"a": None}, {"a": "the run failed: exit status 4"})
    assert row.verdict == DEVIATES and "exit status 4" in row.reason
    missing = judge_row(table.claims[0], {"a": {"other": 1}}, {})
    assert missing.verdict == DEVIATES and "peak_max_mv is not in run 'a'" in missing.reason


def test_reproduce_all_lists_every_row_of_every_paper(capsys):
    assert main(["reproduce", "all", "--list", "--quick"]) == 0
    printed = capsys.readouterr().out
    for paper in PAPERS:
        table = load_paper(paper)
        assert f"{paper}: {table.title}" in printed
        for claim in table.claims:
            assert f"  {claim.id}: {claim.what}" in printed
            if claim.status == NOT_BUILT:
                assert f"not built: {claim.why}" in printed


@pytest.mark.parametrize("argv, words", [
    (["reproduce", "nature-2031"], "paper 'nature-2031': not known; expected one of"),
    (["reproduce", "walknet", "--out", "FILE"], "is a file; expected a folder"),
    (["reproduce", "missing.toml"], "missing.toml: cannot be read"),
    (["reproduce", "walknet", "--readme", "FILE"], "FILE: expected one line '<!-- reproduce"),
])
def test_bad_input_is_one_line_and_status_2(tmp_path, capsys, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "FILE").write_text("x")
    argv = [str(tmp_path / a) if a in ("FILE", "missing.toml") else a for a in argv]
    argv = argv if "--readme" not in argv else [*argv, "--out", str(tmp_path / "reports")]
    assert main(argv) == 2
    error = capsys.readouterr().err
    assert words in error and error.count("\n") == 1
    assert sorted(p.name for p in tmp_path.iterdir()) == ["FILE"]  # nothing written


def test_the_readme_block_is_replaced_between_its_markers_only():
    from locomotor.reproduce.markdown import BEGIN, END, block_of, replace_block

    text = f"intro\n{BEGIN}\nold\n{END}\nafter\n"
    new = f"{BEGIN}\nnew\n{END}"
    assert replace_block(text, new) == f"intro\n{new}\nafter\n"
    assert block_of(replace_block(text, new)) == new
    with pytest.raises(ValueError, match="expected one line"):
        replace_block("no markers", new)
