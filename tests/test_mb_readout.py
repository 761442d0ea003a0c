"""Experiment mb-readout-v1: Arena et al. (2017) figures 3 and 4 at the paper's settings."""

from __future__ import annotations

import json

import numpy as np
import pytest

from locomotor.experiments import mb_readout as mb
from locomotor.experiments import registry
from locomotor.experiments.config import ConfigError, apply_overrides
from locomotor.experiments.registry import RunOptions
from locomotor.neural.readout import load_readout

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
    assert (config.lattice_rows, config.lattice_cols, config.window_steps, config.dt_ms) == (
        8, 8, 100, 1.5)
    assert (config.eta, config.single_epochs, config.pair_epochs) == (0.5, 100, 400)
    assert config.pair_inputs == (5.0, 30.0)
    assert config.test_inputs == TEST_INPUTS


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
    again = mb.compute(mb.prepare(mb.MbReadoutConfig(), 0)).metrics
    assert json.dumps(without_wall_clock(again)) == json.dumps(without_wall_clock(metrics))
    other = mb.compute(mb.prepare(mb.MbReadoutConfig(), 1)).metrics
    assert other["mse_first_epoch"] != metrics["mse_first_epoch"]


def test_the_interpolation_check_can_fail():
    t = np.linspace(0.0, 1.0, 100)
    good = {5.0: 0.5 * t, 10.0: 1.5 * t, 30.0: 4.5 * t}
    assert mb.interpolation_check(good, (5.0, 30.0), (0.5, 4.5))["passed"]
    below = {**good, 10.0: 0.5 * t - 0.5}  # under the band by more than 10% of the gap
    result = mb.interpolation_check(below, (5.0, 30.0), (0.5, 4.5))
    assert not result["between_passed"] and not result["passed"]
    swapped = {5.0: 0.5 * t, 7.0: 3.0 * t, 10.0: 1.5 * t, 30.0: 4.5 * t}
    result = mb.interpolation_check(swapped, (5.0, 30.0), (0.5, 4.5))
    assert result["between_passed"] and not result["ordered_passed"]
    assert result["order_margin_per_pair"]["7-10"] < -0.4


def test_the_literal_last_spike_readout_fails_to_interpolate():
    # Eq. 3 with the last-spike rule as the synaptic output: fast input neurons give a
    # sawtooth, and the check (the same as above) reports the failure.
    config = mb.MbReadoutConfig(readout_filter="last_spike_alpha")
    metrics = mb.compute(mb.prepare(config, 0)).metrics
    assert metrics["interpolation_passed"] is False


@pytest.mark.parametrize(
    ("overrides", "field"),
    [
        (["lattice_rows=0"], "lattice_rows"),
        (["lattice_cols=-3"], "lattice_cols"),
        (["eta=-0.5"], "eta"),
        (["eta=0"], "eta"),
        (["inhibitory_fraction=1.5"], "inhibitory_fraction"),
        (["input_fraction=-0.1"], "input_fraction"),
        (["input_scale=0"], "input_scale"),
        (["window_steps=1"], "window_steps"),
        (["pair_epochs=1"], "pair_epochs"),
        (["pair_inputs=5,5"], "pair_inputs"),
        (["pair_targets=1"], "pair_targets"),
        (["test_inputs=7,10"], "test_inputs"),
        (["interpolation_tolerance=-0.1"], "interpolation_tolerance"),
        (["update=sometimes"], "update"),
    ],
)
def test_bad_overrides_are_refused_with_the_key(overrides, field):
    with pytest.raises(ConfigError, match=field):
        apply_overrides(mb.MbReadoutConfig(), overrides, "mb-readout-v1")


def test_nothing_is_written_for_a_bad_config_or_seed(tmp_path):
    with pytest.raises(ValueError, match="lattice_rows"):
        mb.MbReadoutConfig(lattice_rows=0)
    out = tmp_path / "never"
    with pytest.raises(ConfigError, match="seed"):
        mb.run(mb.MbReadoutConfig(), RunOptions(out_dir=out, seed=-1))
    assert not out.exists()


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
    assert saved["config"]["eta"] == 0.25 and saved["seed"] == 7
