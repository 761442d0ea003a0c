"""Experiment mb-readout-v1: Arena et al. (2017) figures 3 and 4 at the paper's settings."""

from __future__ import annotations

import json

import numpy as np
import pytest

from locomotor.analysis import readout as measures
from locomotor.experiments import mb_readout as mb
from locomotor.experiments import registry
from locomotor.experiments.config import (
    ConfigError,
    apply_overrides,
    config_keys,
    format_config_tree,
    load_config_file,
)
from locomotor.experiments.output import start_run
from locomotor.experiments.registry import RunOptions
from locomotor.neural.readout import ReadoutSettings, load_readout
from locomotor.neural.reservoir import ReservoirConfig
from locomotor.parameters import walk_fields

TEST_INPUTS = (5.0, 7.0, 10.0, 13.0, 15.0, 20.0, 30.0)


@pytest.fixture(scope="module")
def paper_run(tmp_path_factory):
    """One full run at the paper's settings (100 + 400 epochs of 100 steps), seed 0."""
    out = tmp_path_factory.mktemp("mb") / "run"
    metrics = mb.run(mb.MbReadoutConfig(), RunOptions(out_dir=out, seed=0))
    return out, metrics


@pytest.fixture
def registered():
    """mb-readout-v1 as the registry lists it."""
    return registry.get("mb-readout-v1")


def without_wall_clock(metrics):
    return {key: value for key, value in metrics.items()
            if key not in ("wall_seconds", "compile_seconds")}


def test_paper_settings_are_the_defaults():
    config = mb.MbReadoutConfig()
    reservoir = config.reservoir
    assert (reservoir.shape, config.window_steps, reservoir.dt_ms) == ((8, 8), 100, 1.5)
    assert (config.readout.eta, config.figure3.single_epochs, config.figure4.pair_epochs) == (
        0.5, 100, 400)
    assert config.figure4.pair_inputs == (5.0, 30.0)
    assert config.figure4.test_inputs == TEST_INPUTS
    # The library's own parameter classes, with their own defaults: no mirror of them.
    assert reservoir == ReservoirConfig() and config.readout == ReadoutSettings()


def test_figure_3_mse_falls_tenfold(paper_run):
    _, metrics = paper_run
    mse = metrics["figure3"]["mse_per_epoch"]
    assert len(mse) == 100
    assert metrics["mse_first_epoch"] == mse[0] and metrics["mse_last_epoch"] == mse[-1]
    assert metrics["mse_last_epoch"] <= 0.1 * metrics["mse_first_epoch"]
    assert metrics["figure3"]["mse_after_training"] < 0.05  # a close fit of a 0..2.5 ramp


def test_figure_4_outputs_interpolate_pointwise_and_in_order(paper_run):
    _, metrics = paper_run
    figure = metrics["figure4"]
    assert len(figure["mse_per_epoch"]) == 400
    assert figure["epoch_inputs"][:4] == [5.0, 30.0, 5.0, 30.0]
    outputs = {float(key): np.array(trace) for key, trace in figure["test_outputs"].items()}
    assert sorted(outputs) == list(TEST_INPUTS)
    # Recomputed here from the written traces, independently of interpolation_check.
    targets = figure["train_target_final_values"]
    allowed = 0.1 * abs(targets[1] - targets[0])
    half = slice(50, 100)
    low, high = outputs[5.0][half], outputs[30.0][half]
    for x in (7.0, 10.0, 13.0, 15.0, 20.0):
        y = outputs[x][half]
        assert np.all(y >= np.minimum(low, high) - allowed), x
        assert np.all(y <= np.maximum(low, high) + allowed), x
    for a, b in zip(TEST_INPUTS, TEST_INPUTS[1:], strict=False):
        assert np.all(outputs[b][half] >= outputs[a][half] - allowed), (a, b)  # 0.5 < 4.5
    assert figure["interpolation"]["passed"] is True
    assert metrics["interpolation_passed"] is True
    for x in (5.0, 30.0):
        assert figure["mse_after_training"][f"{x:g}"] < 0.1  # both pairs learned


def test_run_writes_metrics_config_readouts_and_plots(paper_run):
    out, metrics = paper_run
    for name in ("metrics.json", "config.json", "readout_fig3.npz", "readout_fig4.npz",
                 "windows.npz", "mse.png", "target_vs_output.png", "raster.png",
                 "interpolation.png"):
        assert (out / name).is_file(), name
    assert json.loads((out / "metrics.json").read_text()) == metrics
    assert json.loads((out / "config.json").read_text())["seed"] == 0
    # The saved read-out reproduces the test outputs from the saved windows, bit for bit.
    readout = load_readout(out / "readout_fig4.npz", reservoir_shape=(8, 8))
    with np.load(out / "windows.npz") as windows:
        for x, z in zip(windows["inputs"], windows["z"], strict=True):
            expected = metrics["figure4"]["test_outputs"][f"{x:g}"]
            assert readout.output(z)[:, 0].tolist() == expected
    with pytest.raises(ValueError, match="64 neurons.*36 neurons"):
        load_readout(out / "readout_fig4.npz", reservoir_shape=(6, 6))


def test_same_seed_same_result_bit_for_bit(paper_run):
    _, metrics = paper_run
    again = mb.evaluate(mb.MbReadoutConfig(), 0).metrics.as_dict()
    assert json.dumps(without_wall_clock(again)) == json.dumps(without_wall_clock(metrics))
    other = mb.evaluate(mb.MbReadoutConfig(), 1).metrics
    assert other.mse_first_epoch != metrics["mse_first_epoch"]


def test_the_interpolation_check_can_fail():
    t = np.linspace(0.0, 1.0, 100)
    good = {5.0: 0.5 * t, 10.0: 1.5 * t, 30.0: 4.5 * t}
    result = measures.interpolation_check(good, (5.0, 30.0), (0.5, 4.5))
    assert result.passed and result.between_margin > 0.0 and result.order_margin > 0.0
    below = {**good, 10.0: 0.5 * t - 0.5}  # under the band by more than 10% of the gap
    worse = measures.interpolation_check(below, (5.0, 30.0), (0.5, 4.5))
    assert not worse.between_passed and not worse.passed
    assert worse.between_margin < -0.4 < result.between_margin  # worse scores worse
    swapped = {5.0: 0.5 * t, 7.0: 3.0 * t, 10.0: 1.5 * t, 30.0: 4.5 * t}
    result = measures.interpolation_check(swapped, (5.0, 30.0), (0.5, 4.5))
    assert result.between_passed and not result.ordered_passed
    assert result.order_margin_per_pair["7-10"] < -0.4
    assert result.value("order_margin_per_pair.7-10") == result.order_margin_per_pair["7-10"]


def test_without_inputs_in_between_the_margins_are_null():
    t = np.linspace(0.0, 1.0, 10)
    result = measures.interpolation_check({5.0: t, 30.0: 2.0 * t}, (5.0, 30.0), (1.0, 2.0))
    written = result.as_dict()
    assert written["between_margin"] is None and written["between_margin_per_input"] == {}
    assert written["checked_steps"] == [5, 10] and result.passed


def test_the_errors_of_a_worse_fit_score_worse():
    # A synthetic fig. 4 training: one test output on its target, then the same but off by
    # 0.3 everywhere; the MSE after training is exactly 0 and 0.09.
    target = mb.cosine_target(2.0, 20)
    trace = None  # the metrics of a training do not read its windows

    def training(offset):
        return measures.PairTraining(
            inputs=(5.0, 30.0), target_final_values=(2.0, 4.0),
            targets={5.0: target, 30.0: 2.0 * target}, epoch_inputs=np.array([5.0, 30.0]),
            mse=np.array([1.0, 0.5]),
            test_outputs={5.0: target + offset, 30.0: 2.0 * target},
            test_traces={5.0: trace, 30.0: trace})

    good, bad = (measures.figure4_metrics(training(offset), 0.1) for offset in (0.0, 0.3))
    assert good.mse_after_training == {"5": 0.0, "30": 0.0}
    assert bad.mse_after_training["5"] == pytest.approx(0.09, rel=1e-12)
    better = {key.key: key.better for key in measures.Figure4Metrics.keys()}
    assert better["mse_after_training.*"] == "lower"


def test_the_literal_last_spike_readout_fails_to_interpolate():
    # Eq. 3 with the last-spike rule as the synaptic output: fast input neurons give a
    # sawtooth, and the check (the same as above) reports the failure.
    config = mb.MbReadoutConfig(reservoir=ReservoirConfig(readout_filter="last_spike_alpha"))
    metrics = mb.evaluate(config, 0).metrics
    assert metrics.interpolation_passed is False
    assert metrics.figure4.interpolation.between_margin < -0.4  # far outside the band


@pytest.mark.parametrize(
    ("override", "message"),
    [
        ("lattice_rows=0", r"reservoir.lattice_rows = 0: expected an integer >= 1"),
        ("lattice_cols=-3", r"reservoir.lattice_cols = -3: expected an integer >= 1"),
        ("eta=-0.5", r"readout.eta = -0.5: expected a finite number > 0"),
        ("eta=0", r"readout.eta = 0.0: expected a finite number > 0"),
        ("readout.epsilon=-1", r"readout.epsilon = -1.0: expected a finite number >= 0"),
        ("inhibitory_fraction=1.5",
         r"reservoir.inhibitory_fraction = 1.5: expected a finite number in \[0, 1\]"),
        ("input_fraction=-0.1",
         r"reservoir.input_fraction = -0.1: expected a finite number in \(0, 1\]"),
        ("input_scale=0", r"reservoir.input_scale = 0.0: expected a finite number > 0 mV/ms"),
        ("dt_ms=0", r"reservoir.dt_ms = 0.0: expected a finite number > 0 ms"),
        ("reservoir.tau_choices_ms=5,-1",
         r"reservoir.tau_choices_ms = \(5.0, -1.0\): expected a finite number > 0 ms"),
        ("reservoir.weight_high=0.4",
         r"reservoir.weight_high = 0.4: expected a value >= weight_low = 0.5"),
        ("reservoir.coefficients.excitatory_to_excitatory=1.5",
         r"reservoir.coefficients.excitatory_to_excitatory = 1.5: expected a finite number "
         r"in \[0, 1\]"),
        ("reservoir.coefficients.excitatory_to_excitatory=0.6",
         r"reservoir.coefficients.excitatory_to_excitatory = 0.6: expected C \* k_max <= 1"),
        ("reservoir.kernel.radii=2,1",
         r"reservoir.kernel.radii = \(2.0, 1.0\): expected strictly ascending distances"),
        ("window_steps=1", r"window_steps = 1: expected an integer >= 2 steps"),
        ("single_epochs=0", r"figure3.single_epochs = 0: expected an integer >= 1"),
        ("pair_epochs=1", r"figure4.pair_epochs = 1: expected an integer >= 2"),
        ("pair_inputs=5,5",
         r"figure4.pair_inputs = \(5.0, 5.0\): expected two different values"),
        ("pair_targets=1", r"figure4.pair_targets = \(1.0,\): expected two different values"),
        ("test_inputs=7,10",
         r"figure4.test_inputs = \(7.0, 10.0\): expected it to include the pair inputs"),
        ("interpolation_tolerance=-0.1",
         r"figure4.interpolation_tolerance = -0.1: expected a finite number >= 0"),
        ("update=sometimes", r"--set update=sometimes: expected one of"),
    ],
)
def test_bad_overrides_are_refused_in_one_line_with_key_value_and_range(override, message):
    with pytest.raises(ConfigError, match=f"^{message}") as error:
        apply_overrides(mb.MbReadoutConfig(), [override], "mb-readout-v1")
    assert "\n" not in str(error.value)


def test_nothing_is_written_for_a_bad_config_or_seed(tmp_path):
    with pytest.raises(ValueError, match="lattice_rows"):
        mb.MbReadoutConfig(reservoir=ReservoirConfig(lattice_rows=0))
    with pytest.raises(ConfigError, match="reservoir = 8: expected a ReservoirConfig"):
        mb.MbReadoutConfig(reservoir=8)  # type: ignore[arg-type]
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match="seed"):
        mb.run(mb.MbReadoutConfig(), RunOptions(out_dir=out, seed=-1))
    assert not out.exists()


# Every short key the docs, the tests and the scripts have used, and the leaf it sets now.
SHORT_KEYS = {
    "lattice_rows": ("reservoir.lattice_rows", "6"),
    "lattice_cols": ("reservoir.lattice_cols", "5"),
    "inhibitory_fraction": ("reservoir.inhibitory_fraction", "0.2"),
    "input_fraction": ("reservoir.input_fraction", "0.3"),
    "input_scale": ("reservoir.input_scale", "6.5"),
    "weight_scale": ("reservoir.weight_scale", "10"), "dt_ms": ("reservoir.dt_ms", "1"),
    "method": ("reservoir.method", "euler"),
    "readout_filter": ("reservoir.readout_filter", "last_spike_alpha"),
    "window_steps": ("window_steps", "50"), "eta": ("readout.eta", "0.25"),
    "update": ("readout.update", "per_window"), "normalisation": ("readout.normalisation", "power"),
    "single_input": ("figure3.single_input", "7"), "single_target": ("figure3.single_target", "1"),
    "single_epochs": ("figure3.single_epochs", "3"), "pair_inputs": ("figure4.pair_inputs", "5,13"),
    "pair_targets": ("figure4.pair_targets", "1,2"), "pair_epochs": ("figure4.pair_epochs", "4"),
    "test_inputs": ("figure4.test_inputs", "5,10,30"),
    "interpolation_tolerance": ("figure4.interpolation_tolerance", "0.2"),
}


def _value(config, dotted):
    node = config
    for part in dotted.split("."):
        node = getattr(node, part)
    return node


@pytest.mark.parametrize("short", sorted(SHORT_KEYS))
def test_every_short_key_still_sets_its_leaf(short):
    dotted, text = SHORT_KEYS[short]
    by_short = apply_overrides(mb.MbReadoutConfig(), [f"{short}={text}"], "mb-readout-v1")
    by_dotted = apply_overrides(mb.MbReadoutConfig(), [f"{dotted}={text}"], "mb-readout-v1")
    assert by_short == by_dotted != mb.MbReadoutConfig()
    assert _value(by_short, dotted) != _value(mb.MbReadoutConfig(), dotted)


def test_every_reservoir_parameter_is_reachable_by_its_dotted_key():
    config = mb.MbReadoutConfig()
    keys = config_keys(config)
    for entry in walk_fields(ReservoirConfig()):
        assert f"reservoir.{entry.key}" in keys, entry.key
    for entry in walk_fields(ReadoutSettings()):
        assert f"readout.{entry.key}" in keys, entry.key
    changed = apply_overrides(config, [
        "reservoir.input_weight=2", "reservoir.weight_low=0.25", "reservoir.torus=false",
        "reservoir.readout_tau_choices_ms=10,20", "reservoir.kernel.values=1,0.5",
        "reservoir.coefficients.inhibitory_to_inhibitory=0.05", "reservoir.metric=manhattan",
        "reservoir.cell=arena_class_1", "readout.epsilon=0.01"], "mb-readout-v1")
    reservoir = changed.reservoir
    assert (reservoir.input_weight, reservoir.weight_low, reservoir.torus) == (2.0, 0.25, False)
    assert reservoir.readout_tau_choices_ms == (10.0, 20.0)
    assert reservoir.kernel.values == (1.0, 0.5)
    assert reservoir.coefficients.inhibitory_to_inhibitory == 0.05
    assert reservoir.metric == "manhattan" and changed.readout.epsilon == 0.01
    assert changed.reservoir.weight_scale == config.reservoir.weight_scale  # the rest stays


def test_the_listing_shows_every_numeric_leaf_with_its_range():
    config = mb.MbReadoutConfig()
    lines = format_config_tree(config).splitlines()
    assert len(lines) == len(config_keys(config))
    for entry in walk_fields(config):
        numeric = isinstance(entry.value, int | float | tuple) and not isinstance(
            entry.value, bool) and not hasattr(entry.value, "value")  # enums are no numbers
        if numeric:
            assert entry.bounds is not None, entry.key
            line = next(line for line in lines if line.split()[0] == entry.key)
            assert entry.bounds.describe() in line and entry.doc, entry.key
    dt = next(line for line in lines if line.startswith("reservoir.dt_ms"))
    assert "a finite number > 0 ms; Integration step" in dt


def test_a_runs_config_json_loads_back(paper_run, tmp_path):
    out, _ = paper_run
    assert load_config_file(out / "config.json", mb.MbReadoutConfig) == (mb.MbReadoutConfig(), 0)
    config = apply_overrides(mb.MbReadoutConfig(), [
        "lattice_rows=6", "readout.update=per_window", "reservoir.kernel.radii=1,3",
        "reservoir.coefficients.excitatory_to_inhibitory=0.25", "test_inputs=5,12,30"],
        "mb-readout-v1")
    folder = start_run(tmp_path / "r", config, 4)  # what a run writes before it starts
    assert load_config_file(folder / "config.json", mb.MbReadoutConfig) == (config, 4)


# --------------------------------------------------------------------------------------------
# Typed metrics
# --------------------------------------------------------------------------------------------


def _json_leaves(node, path=()):
    if isinstance(node, dict):
        for key, item in node.items():
            yield from _json_leaves(item, (*path, key))
    else:
        yield path


def _matches(declared, path):
    parts = declared.split(".")
    return len(parts) == len(path) and all(d in ("*", p) for d, p in zip(parts, path,
                                                                         strict=True))


def test_the_metrics_class_declares_every_key_metrics_json_has(paper_run):
    out, metrics = paper_run
    written = json.loads((out / "metrics.json").read_text())
    declared = [key.key for key in measures.MbReadoutMetrics.keys()]
    leaves = list(_json_leaves(written))
    for path in leaves:
        assert any(_matches(key, path) for key in declared), ".".join(path)
    for key in declared:  # and nothing declared that the run leaves out
        assert any(_matches(key, path) for path in leaves), key


def test_every_metric_is_documented_and_the_errors_are_better_lower():
    keys = {key.key: key for key in measures.MbReadoutMetrics.keys()}
    for key in keys.values():
        assert key.doc, key.key
    for name in ("mse_first_epoch", "mse_last_epoch", "mse_ratio_last_to_first",
                 "figure3.mse_after_training", "figure4.mse_after_training.*"):
        assert keys[name].better == "lower", name
    for name in ("interpolation_passed", "figure4.interpolation.between_margin",
                 "figure4.interpolation.order_margin"):
        assert keys[name].better == "higher", name
    assert keys["window_ms"].unit == "ms" and keys["wall_seconds"].unit == "s"


def test_evaluate_gives_the_typed_metrics_report_writes():
    config = apply_overrides(mb.MbReadoutConfig(), ["single_epochs=2", "pair_epochs=2"],
                             "mb-readout-v1")
    result = mb.evaluate(config, 0)
    assert isinstance(result.metrics, measures.MbReadoutMetrics)
    assert result.metrics.value("figure3.epochs") == 2
    assert result.metrics.value("reservoir.n_neurons") == 64
    assert result.metrics.figure3.mse_per_epoch == result.single.mse.tolist()


def test_overrides_and_seed_through_the_registry(registered, tmp_path):
    config = apply_overrides(
        registered.default_config,
        ["lattice_rows=6", "lattice_cols=6", "single_epochs=3", "pair_epochs=4", "eta=0.25",
         "test_inputs=5,10,30", "update=per_window", "normalisation=power"],
        registered.id,
    )
    metrics = registered.run(config, RunOptions(out_dir=tmp_path / "small", seed=7))
    assert metrics["seed"] == 7
    assert metrics["reservoir"]["shape"] == [6, 6]
    assert metrics["reservoir"]["n_input_sites"] == 5  # round(0.15 * 36)
    assert len(metrics["figure3"]["mse_per_epoch"]) == 3
    assert sorted(metrics["figure4"]["test_outputs"]) == ["10", "30", "5"]
    saved = json.loads((tmp_path / "small" / "config.json").read_text())
    assert saved["config"]["readout"]["eta"] == 0.25 and saved["seed"] == 7
