"""Experiment hopper-sweep-v1: the open-loop hopper's regimes over a band of hip frequencies."""

import json
import math
import subprocess
import sys
from dataclasses import replace

import numpy as np
import pytest

from locomotor.analysis.hop_regimes import CHAOS_THRESHOLD
from locomotor.experiments import hopper_sweep
from locomotor.experiments.config import ConfigError, apply_overrides
from locomotor.experiments.hopper_sweep import HopperSweepConfig, HopperSweepMetrics
from locomotor.experiments.registry import get, specs
from locomotor.experiments.spec import REPORT_OUTPUTS
from support.metric_keys import undeclared

# Backward at one stride (2.35 Hz) and forward at one stride (3.1 Hz); 37.5 s hold 50 hops
# after the 15 s transient at 2.35 Hz.
BAND = {"f_low": 2.35, "f_high": 3.1, "f_step": 0.75, "duration": 37.5}
BAND_SET = [f"{key}={value}" for key, value in BAND.items()]


@pytest.fixture(scope="module")
def band():
    """The two-frequency band, each with a short (10 s) twin estimate."""
    config = HopperSweepConfig(**BAND, lyapunov_s=10.0)
    return hopper_sweep.evaluate(config, 0)


def test_the_band_hops_backward_then_forward_at_one_stride(band):
    per = band.metrics.frequencies
    assert list(per) == ["2.350", "3.100"]
    backward, forward = per["2.350"], per["3.100"]
    assert (backward.regime, backward.period) == ("backward-1", 1)
    assert (forward.regime, forward.period) == ("forward-1", 1)
    assert backward.mean_stride_m < -0.3 and forward.mean_stride_m > 0.2
    for measured in (backward, forward):
        assert measured.n_hops >= 50 and measured.unstable is None
        assert measured.stride_range_m <= 2 * measured.tolerance_m  # one stride, repeated
        assert 0.9 < measured.hops_per_cycle < 1.1  # one hop per hip cycle
        # A stable hop: the twin's separation shrinks.
        assert measured.lyapunov_per_cycle < 0
    summary = band.metrics
    assert summary.regimes == {"backward-1": [2.35], "forward-1": [3.1]}
    assert summary.n_regimes == 2 and summary.forward_found and summary.backward_found
    assert summary.chaotic_frequencies_hz == []


def test_the_sweep_is_deterministic_and_the_seed_shifts_nothing():
    config = HopperSweepConfig(f_low=3.1, f_high=3.1, duration=32.0, lyapunov=False)
    first, second, other = (hopper_sweep.evaluate(config, seed) for seed in (0, 0, 5))
    for run in (second, other):
        np.testing.assert_array_equal(first.runs[0].strides_m, run.runs[0].strides_m)
    assert first.metrics.frequencies["3.100"].lyapunov_per_cycle is None
    assert other.metrics.seed == 5


def test_regime_bands_join_consecutive_frequencies():
    bands = hopper_sweep.regime_bands([2.3, 2.4, 2.5, 2.6, 2.7],
                                      ["backward-1", "backward-1", "chaotic", "backward-1",
                                       "backward-1"])
    assert bands == {"backward-1": [[2.3, 2.4], [2.6, 2.7]], "chaotic": [[2.5, 2.5]]}


def test_the_default_band_and_its_frequencies():
    frequencies = HopperSweepConfig().frequencies()
    assert len(frequencies) == 37
    assert frequencies[0] == 2.3 and frequencies[-1] == 3.2 and frequencies[1] == 2.325


@pytest.mark.parametrize(("overrides", "message"), [
    ({"amplitude": 0.0}, r"amplitude = 0.0: expected a finite number in \(0, 1\] rad"),
    ({"amplitude": math.nan}, r"amplitude = nan: expected"),
    ({"f_low": math.inf}, r"f_low = inf: expected a finite number > 0 Hz"),
    ({"f_step": -0.1}, r"f_step = -0.1: expected a finite number > 0 Hz"),
    ({"f_high": 2.0}, r"f_high = 2.0: expected >= f_low = 2.3 Hz"),
    ({"f_step": 1e-4}, r"f_step = 0.0001: the band would hold 9001 frequencies"),
    ({"duration": 30.0}, r"duration = 30.0: expected >= 36.739 s, settle_s \+ min_hops / f_low"),
    ({"settle_s": 40.0}, r"settle_s = 40.0: expected seconds in \[0, duration = 40.0\)"),
    ({"min_hops": 20}, r"min_hops = 20: expected an integer >= 50"),
    ({"lyapunov_s": 30.0}, r"lyapunov_s = 30.0: expected <= duration - settle_s = 25.0 s"),
    ({"body": "toy"}, r"body = 'toy': expected a preset that measures its foot's clearance"),
    ({"body": "kangaroo"}, r"body = 'kangaroo': expected one of paper, toy"),
])
def test_a_bad_config_is_refused_in_one_line_naming_the_field(overrides, message):
    with pytest.raises(ConfigError, match=message) as error:
        HopperSweepConfig(**overrides)
    assert "\n" not in str(error.value)


def test_a_bad_value_from_the_command_line_and_a_config_changed_around_its_checks():
    with pytest.raises(ConfigError, match="amplitude = -0.5"):
        apply_overrides(HopperSweepConfig(), ["amplitude=-0.5"], "hopper-sweep-v1")
    config = HopperSweepConfig()
    object.__setattr__(config, "f_low", -1.0)  # changed after its checks
    with pytest.raises(ConfigError, match="f_low = -1.0"):
        hopper_sweep.evaluate(config, 0)
    with pytest.raises(ConfigError, match="seed = -1"):
        hopper_sweep.evaluate(HopperSweepConfig(), -1)


def test_report_writes_every_declared_output_and_only_declared_keys(band, tmp_path):
    metrics = hopper_sweep.report(band, tmp_path / "run")
    written = sorted(path.name for path in (tmp_path / "run").iterdir())
    assert written == sorted(set(specs()["hopper-sweep-v1"].outputs) - set(REPORT_OUTPUTS))
    for name in ("bifurcation.png", "timeseries.png"):
        assert (tmp_path / "run" / name).stat().st_size > 10_000
    on_disk = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert on_disk == metrics == band.metrics.as_dict()
    assert undeclared(on_disk, HopperSweepMetrics) == []
    with np.load(tmp_path / "run" / "strides.npz") as strides:
        assert strides["frequency_hz"].tolist() == [2.35, 3.1]
        assert strides["n_strides"].tolist() == [m["n_hops"] for m in
                                                 on_disk["frequencies"].values()]
        backward = strides["stride_frequency_hz"] == 2.35
        np.testing.assert_array_equal(strides["strides_m"][backward], band.runs[0].strides_m)
    config = json.loads((tmp_path / "run" / "config.json").read_text())
    assert config["config"]["f_low"] == 2.35 and config["seed"] == 0


def test_the_experiment_is_registered_with_its_entry_points():
    experiment = get("hopper-sweep-v1")
    assert experiment.evaluate is hopper_sweep.evaluate
    assert experiment.metrics is HopperSweepMetrics
    assert experiment.default_config == HopperSweepConfig()
    keys = {key.key for key in HopperSweepMetrics.keys()}
    assert {"frequencies.*.regime", "frequencies.*.lyapunov_per_cycle", "n_regimes",
            "regimes.*", "regime_bands.*"} <= keys


def locomotor(cwd, *args):
    start = "import sys; from locomotor.cli import main; sys.exit(main(sys.argv[1:]))"
    done = subprocess.run([sys.executable, "-c", start, *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)
    return done.returncode, done.stdout, done.stderr


def test_the_command_runs_a_band_and_refuses_a_bad_value(tmp_path):
    forward = ["--set", "f_low=3.1", "--set", "f_high=3.1", "--set", "duration=32",
               "--set", "lyapunov=false"]
    code, _, stderr = locomotor(tmp_path, "run", "hopper-sweep-v1", "--out", "run",
                                "--no-progress", *forward)
    assert code == 0, stderr
    metrics = json.loads((tmp_path / "run" / "metrics.json").read_text())
    assert metrics["regimes"] == {"forward-1": [3.1]}
    assert metrics["frequencies"]["3.100"]["lyapunov_per_cycle"] is None
    code, _, stderr = locomotor(tmp_path, "run", "hopper-sweep-v1", "--out", "bad",
                                "--no-progress", *forward, "--set", "amplitude=0")
    assert code == 2
    lines = [line for line in stderr.splitlines() if line.startswith("locomotor:")]
    assert len(lines) == 1 and "amplitude = 0.0" in lines[0], stderr
    assert not (tmp_path / "bad").exists()


def test_a_config_without_its_twin_keeps_its_strides(band):
    # The twin is stepped alongside the measured run: it must not change what is measured.
    config = replace(band.config, f_low=3.1, f_high=3.1, lyapunov=False)
    alone = hopper_sweep.evaluate(config, 0)
    np.testing.assert_array_equal(alone.runs[0].strides_m, band.runs[1].strides_m)


def test_in_the_chaotic_band_the_twins_part_and_without_them_it_is_only_aperiodic():
    # 2.825 Hz lies in the paper's chaotic band (2.72-2.85 Hz).
    config = HopperSweepConfig(f_low=2.825, f_high=2.825, duration=37.5, lyapunov_s=8.0)
    measured = hopper_sweep.evaluate(config, 0).metrics.frequencies["2.825"]
    assert measured.period is None
    assert measured.lyapunov_per_cycle > CHAOS_THRESHOLD
    assert measured.regime == "chaotic"
    unmeasured = hopper_sweep.evaluate(replace(config, lyapunov=False), 0)
    assert unmeasured.metrics.frequencies["2.825"].regime == "aperiodic"
