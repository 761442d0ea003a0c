"""The on-disk cache of slow, deterministic set-up arrays."""

from __future__ import annotations

import importlib.util

import numpy as np
import pytest

from locomotor import cache
from locomotor.cache import cache_dir, cached_arrays


@pytest.fixture
def folder(tmp_path, monkeypatch):
    monkeypatch.setenv("LOCOMOTOR_CACHE_DIR", str(tmp_path / "cache"))
    return tmp_path / "cache"


class Counter:
    """A compute function that counts its calls and gives values only equal bit for bit."""

    def __init__(self):
        self.calls = 0

    def __call__(self):
        self.calls += 1
        return {"x": np.array([0.1 + 0.2, np.pi, np.nextafter(1.0, 2.0)]),
                "n": np.arange(3, dtype=np.int32)}


def test_the_cache_folder_follows_the_environment(monkeypatch, tmp_path):
    monkeypatch.setenv("LOCOMOTOR_CACHE_DIR", str(tmp_path / "a"))
    assert cache_dir() == tmp_path / "a"
    monkeypatch.delenv("LOCOMOTOR_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache_dir() == tmp_path / "xdg" / "locomotor"


def test_an_entry_is_computed_once_and_read_back_bit_for_bit(folder):
    compute = Counter()
    first = cached_arrays("demo", "key", [cache], compute)
    second = cached_arrays("demo", "key", [cache], compute)
    assert compute.calls == 1
    assert len(list(folder.glob("demo-*.npz"))) == 1
    for name, value in first.items():
        assert second[name].dtype == value.dtype
        assert second[name].tobytes() == value.tobytes()


def test_another_key_or_changed_code_misses_the_cache(folder, tmp_path):
    compute = Counter()
    cached_arrays("demo", "key", [cache], compute)
    cached_arrays("demo", "other key", [cache], compute)
    assert compute.calls == 2
    source = tmp_path / "fit_code.py"
    source.write_text("VERSION = 1\n")
    spec = importlib.util.spec_from_file_location("fit_code", source)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    cached_arrays("demo", "key", [module], compute)
    cached_arrays("demo", "key", [module], compute)
    assert compute.calls == 3
    source.write_text("VERSION = 2\n")  # the code that computes the value changed
    cached_arrays("demo", "key", [module], compute)
    assert compute.calls == 4


def test_an_unreadable_entry_is_computed_again_and_replaced(folder):
    compute = Counter()
    cached_arrays("demo", "key", [cache], compute)
    (entry,) = folder.glob("demo-*.npz")
    entry.write_bytes(b"not an npz file")
    again = cached_arrays("demo", "key", [cache], compute)
    assert compute.calls == 2
    np.testing.assert_array_equal(again["n"], [0, 1, 2])
    cached_arrays("demo", "key", [cache], compute)
    assert compute.calls == 2  # the broken entry was replaced by a good one


def test_a_folder_that_cannot_be_written_only_costs_the_time(tmp_path, monkeypatch):
    blocker = tmp_path / "a file"
    blocker.write_text("")
    monkeypatch.setenv("LOCOMOTOR_CACHE_DIR", str(blocker / "cache"))
    compute = Counter()
    value = cached_arrays("demo", "key", [cache], compute)
    np.testing.assert_array_equal(value["n"], [0, 1, 2])
    cached_arrays("demo", "key", [cache], compute)
    assert compute.calls == 2
