"""Linear read-out maps: output, LMS updates, stability, several maps, save and load."""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.neural import readout as ro
from locomotor.neural.readout import ReadoutMaps, load_readout, random_readout


def maps(n_maps=2, n_inputs=4, **kwargs):
    weights = np.arange(n_maps * n_inputs, dtype=float).reshape(n_maps, n_inputs) / 10.0
    return ReadoutMaps(weights, tuple(f"m{k}" for k in range(n_maps)), **kwargs)


def smooth_features(n_steps=100, n_inputs=16, seed=0):
    """Synaptic-output-like features in [0, 1]: smooth rising curves of random rates."""
    rng = np.random.default_rng(seed)
    t = np.arange(1, n_steps + 1)[:, None]
    rates = rng.uniform(0.05, 0.6, n_inputs)
    taus = rng.choice([5.0, 10.0, 30.0, 50.0], n_inputs) / 1.5
    return rates * (1.0 - np.exp(-t / taus)) * (1.0 + 0.2 * np.sin(t / taus))


def test_output_is_linear_without_bias():
    readout = maps()
    z = np.array([1.0, 0.0, 2.0, 0.5])
    np.testing.assert_allclose(readout.output(z), readout.weights @ z)
    window = np.stack([z, 2 * z, np.zeros(4)])
    np.testing.assert_allclose(readout.output(window), window @ readout.weights.T)
    np.testing.assert_allclose(readout.output(window, maps="m1"), window @ readout.weights[[1]].T)
    assert np.all(readout.output(np.zeros(4)) == 0.0)


def test_per_step_update_is_eq_6_scaled_by_the_fan_in():
    readout = maps(eta=0.5)
    start = readout.weights.copy()
    z = np.array([[0.2, 0.4, 0.0, 1.0], [0.5, 0.1, 0.3, 0.0]])
    target = np.array([[1.0, -1.0], [0.5, 2.0]])
    mse = readout.train_window(z, target)
    weights = start.copy()
    errors = []
    for k in range(2):
        error = target[k] - weights @ z[k]
        errors.append(error)
        weights = weights + (0.5 / 4) * np.outer(error, z[k])
    np.testing.assert_allclose(readout.weights, weights, rtol=1e-15)
    np.testing.assert_allclose(mse, np.mean(np.square(errors), axis=0), rtol=1e-15)


def test_power_normalised_and_literal_steps():
    z = np.array([[0.2, 0.4, 0.0, 1.0]])
    for normalisation, step in (("power", 0.5 / (1e-3 + 1.2)), ("none", 0.5)):
        readout = maps(normalisation=normalisation)
        start = readout.weights.copy()
        readout.train_window(z, np.array([[1.0, 0.0]]))
        error = np.array([1.0, 0.0]) - start @ z[0]
        np.testing.assert_allclose(readout.weights, start + step * np.outer(error, z[0]))


def test_per_window_update_is_the_mean_increment_at_the_starting_weights():
    readout = maps(mode="per_window")
    start = readout.weights.copy()
    z = np.random.default_rng(1).uniform(0, 1, (10, 4))
    target = np.random.default_rng(2).uniform(-1, 1, (10, 2))
    mse = readout.train_window(z, target)
    errors = target - z @ start.T
    np.testing.assert_allclose(readout.weights, start + (0.5 / 4) * errors.T @ z / 10)
    np.testing.assert_allclose(mse, np.mean(errors**2, axis=0))


@pytest.mark.parametrize("mode", ["per_step", "per_window"])
@pytest.mark.parametrize("normalisation", ["fan_in", "power"])
def test_lms_converges_on_a_realisable_target(mode, normalisation):
    z = smooth_features()
    target = z @ np.random.default_rng(3).uniform(-1.0, 1.0, 16)
    readout = random_readout(16, ["target"], np.random.default_rng(0), mode=mode,
                             normalisation=normalisation)
    before = np.mean((readout.output(z)[:, 0] - target) ** 2)
    mse = [readout.train_window(z, target)[0] for _ in range(200)]
    after = np.mean((readout.output(z)[:, 0] - target) ** 2)
    assert after < 0.01 * before
    assert np.all(np.diff(mse[-20:]) <= 0.0)  # settled: decreasing, not oscillating


def test_fan_in_keeps_eta_half_stable_where_eq_6_diverges():
    z = np.ones((200, 256))  # every synaptic output at its maximum
    target = np.ones(200)
    stable = random_readout(256, 1, np.random.default_rng(0))
    mse = stable.train_window(z, target)
    assert np.isfinite(stable.weights).all() and mse[0] < 100.0
    literal = random_readout(256, 1, np.random.default_rng(0), normalisation="none")
    before = literal.weights.copy()
    with pytest.raises(ValueError, match="eta.*diverged"):
        literal.train_window(z, target)
    np.testing.assert_array_equal(literal.weights, before)  # untouched on failure


def test_several_maps_train_independently():
    readout = random_readout(8, ["coxa_bias", "femur_gain", "tibia_bias"],
                             np.random.default_rng(5))
    start = readout.weights.copy()
    z = smooth_features(n_inputs=8)
    readout.train_window(z, np.ones(100), maps="femur_gain")
    np.testing.assert_array_equal(readout.weights[[0, 2]], start[[0, 2]])
    assert not np.array_equal(readout.weights[1], start[1])
    readout.train_window(z, np.stack([np.ones(100), -np.ones(100)], axis=1), maps=[2, "coxa_bias"])
    assert readout.output(z[-1], maps=["tibia_bias", "coxa_bias"]).shape == (2,)
    assert readout.map_index("tibia_bias") == 2
    with pytest.raises(ValueError, match="map"):
        readout.map_index("hip")
    with pytest.raises(ValueError, match="map"):
        readout.map_index(3)
    with pytest.raises(ValueError, match="maps"):
        readout.train_window(z, np.ones((100, 2)), maps=[1, "femur_gain"])


def test_random_readout_is_uniform_in_minus_one_one_and_reproducible():
    a = random_readout(64, 10, np.random.default_rng(7))
    b = random_readout(64, 10, np.random.default_rng(7))
    assert a.weights.tobytes() == b.weights.tobytes()
    assert a.names == tuple(f"map{k}" for k in range(10))
    assert a.weights.min() >= -1.0 and a.weights.max() <= 1.0
    assert abs(a.weights.mean()) < 0.1 and a.weights.std() == pytest.approx(1 / np.sqrt(3), 0.1)
    assert not np.array_equal(a.weights, random_readout(64, 10, np.random.default_rng(8)).weights)


def test_save_and_load_round_trip(tmp_path):
    readout = random_readout(64, ["a", "b"], np.random.default_rng(0), eta=0.25,
                             mode="per_window", normalisation="power", reservoir_shape=(8, 8))
    readout.train_window(smooth_features(n_inputs=64), np.ones((100, 2)))
    path = readout.save(tmp_path / "maps")
    assert path.name == "maps.npz"
    with np.load(path) as data:
        assert str(data["format"]) == ro.FILE_FORMAT
        assert int(data["version"]) == ro.FILE_VERSION == 1
    loaded = load_readout(path, reservoir_shape=(8, 8))
    assert loaded.weights.tobytes() == readout.weights.tobytes()
    stored = (loaded.names, loaded.eta, loaded.mode, loaded.normalisation, loaded.reservoir_shape)
    assert stored == (("a", "b"), 0.25, "per_window", "power", (8, 8))
    assert load_readout(path).n_inputs == 64


def test_load_refuses_a_file_for_another_reservoir(tmp_path):
    path = random_readout(64, 1, np.random.default_rng(0), reservoir_shape=(8, 8)).save(
        tmp_path / "maps.npz"
    )
    with pytest.raises(ValueError, match=r"64 neurons \(8 x 8\).*100 neurons \(10 x 10\)"):
        load_readout(path, reservoir_shape=(10, 10))
    with pytest.raises(ValueError, match="64 neurons.*36 neurons"):
        load_readout(path, n_inputs=36)
    with pytest.raises(ValueError, match=r"shape \(8 x 8\).*shape \(4 x 16\)"):
        load_readout(path, reservoir_shape=(4, 16))


def test_load_refuses_other_files_and_versions(tmp_path):
    path = random_readout(4, 1, np.random.default_rng(0)).save(tmp_path / "maps.npz")
    with np.load(path) as data:
        fields = {key: data[key] for key in data.files}
    fields["version"] = np.array(2)
    np.savez(tmp_path / "future.npz", **fields)
    with pytest.raises(ValueError, match="version 2"):
        load_readout(tmp_path / "future.npz")
    np.savez(tmp_path / "other.npz", weights=np.zeros((1, 4)))
    with pytest.raises(ValueError, match="not a locomotor.readout file"):
        load_readout(tmp_path / "other.npz")


def _saved_fields(tmp_path):
    path = random_readout(4, 1, np.random.default_rng(0)).save(tmp_path / "maps.npz")
    with np.load(path) as data:
        return path, {key: data[key] for key in data.files}


def _text(path):
    path.write_text("weights")


def _pickle_header(path):
    path.write_bytes(b"\x80\x04\x95 not a pickle either")


def _cut_archive(path, source):
    path.write_bytes(source.read_bytes()[:200])


def _lone_array(path):
    with path.open("wb") as file:
        np.save(file, np.zeros(3))


def _lacking_names(path, fields):
    np.savez(path, **{k: v for k, v in fields.items() if k != "names"})


def _text_version(path, fields):
    np.savez(path, **{**fields, "version": np.array("one")})


@pytest.mark.parametrize(("write", "says"), [
    (_text, "is not an .npz archive"),
    (_pickle_header, "is not an .npz archive"),
    (_cut_archive, "an .npz archive"),
    (_lone_array, "holds a single array, not an .npz archive"),
    (_lacking_names, "lacks names"),
    (_text_version, "version, n_inputs or reservoir_shape is not made of integers"),
    (None, "does not exist"),
])
def test_a_file_that_is_no_read_out_file_is_named_with_what_was_expected(tmp_path, write,
                                                                          says):
    source, fields = _saved_fields(tmp_path)
    path = tmp_path / "bad.npz"
    if write is _cut_archive:
        write(path, source)
    elif write in (_lacking_names, _text_version):
        write(path, fields)
    elif write is not None:
        write(path)
    with pytest.raises(ValueError) as error:
        load_readout(path)
    message = str(error.value)
    assert message.startswith(f"{path}: ") and says in message, message
    assert message.endswith("expected read-out maps as locomotor saves them (a "
                            "locomotor.readout .npz file, version 1)")
    assert "\n" not in message and "pickle" not in message and "zip" not in message


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"eta": -0.5}, "eta"),
        ({"eta": 0.0}, "eta"),
        ({"epsilon": -1.0}, "epsilon"),
        ({"mode": "sometimes"}, "mode"),
        ({"normalisation": "l2"}, "normalisation"),
        ({"reservoir_shape": (3, 3)}, "reservoir_shape"),
    ],
)
def test_bad_readout_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        maps(**kwargs)


def test_bad_shapes_are_refused():
    readout = maps()
    with pytest.raises(ValueError, match="names"):
        ReadoutMaps(np.zeros((2, 4)), ("a",))
    with pytest.raises(ValueError, match="names"):
        ReadoutMaps(np.zeros((2, 4)), ("a", "a"))
    with pytest.raises(ValueError, match="weights"):
        ReadoutMaps(np.zeros(4), ("a",))
    with pytest.raises(ValueError, match="z"):
        readout.output(np.zeros(5))
    with pytest.raises(ValueError, match="target"):
        readout.train_window(np.zeros((10, 4)), np.zeros(9))
    with pytest.raises(ValueError, match="z"):
        readout.train_window(np.full((10, 4), np.nan), np.zeros((10, 2)))
    with pytest.raises(ValueError, match="weight_range"):
        random_readout(4, 1, np.random.default_rng(0), weight_range=(1.0, -1.0))
    with pytest.raises(ValueError, match="rng"):
        random_readout(4, 1, 0)  # type: ignore[arg-type]


# --------------------------------------------------------------------------------------------
# The learning rule's settings, as a config holds them
# --------------------------------------------------------------------------------------------


def test_settings_make_the_maps_random_readout_makes():
    settings = ro.ReadoutSettings(eta=0.25, update="per_window", normalisation="power",
                                  epsilon=0.01)
    assert settings.update is ro.UpdateMode.PER_WINDOW
    assert settings.normalisation is ro.Normalisation.POWER
    made = settings.random_maps(64, ["a"], np.random.default_rng(3), reservoir_shape=(8, 8))
    drawn = random_readout(64, ["a"], np.random.default_rng(3), eta=0.25, mode="per_window",
                           normalisation="power", epsilon=0.01, reservoir_shape=(8, 8))
    assert made.weights.tobytes() == drawn.weights.tobytes()
    assert (made.eta, made.mode, made.normalisation, made.epsilon, made.reservoir_shape) == (
        0.25, ro.UpdateMode.PER_WINDOW, ro.Normalisation.POWER, 0.01, (8, 8))
    default = ro.ReadoutSettings()  # the paper's rule: eta 0.5 at every step
    assert (default.eta, default.update) == (0.5, ro.UpdateMode.PER_STEP)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"eta": 0.0}, r"^eta = 0.0: expected a finite number > 0$"),
        ({"eta": float("inf")}, r"^eta = inf: expected a finite number > 0$"),
        ({"epsilon": -1e-3}, r"^epsilon = -0.001: expected a finite number >= 0$"),
        ({"update": "sometimes"}, r"^update: expected one of \['per_step', 'per_window'\]"),
        ({"normalisation": "l2"}, r"^normalisation: expected one of"),
    ],
)
def test_bad_settings_are_refused_in_one_line(kwargs, message):
    with pytest.raises(ValueError, match=message) as error:
        ro.ReadoutSettings(**kwargs)
    assert "\n" not in str(error.value)
