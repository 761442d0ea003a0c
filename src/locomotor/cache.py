"""An on-disk cache of arrays that are slow to compute and fully determined by their inputs.

Some set-up work gives the same arrays every time for the same body, such as a reflex fitted
from inverse kinematics. It is computed once and kept, like the compiled numba kernels, so
that later runs start at once. An entry is keyed by a hash of everything its value depends
on: the caller's key (e.g. the model's MJCF text and the fit's arguments), the source of the
modules that compute it, and the mujoco and numpy versions. A changed input, a code change
or an upgrade therefore misses the cache rather than returning a stale value. Values are
stored losslessly (``.npz``), so a cached result equals a computed one bit for bit.

The folder is ``$LOCOMOTOR_CACHE_DIR``, else ``$XDG_CACHE_HOME/locomotor``, else
``~/.cache/locomotor``. An entry that cannot be read is computed again; a folder that cannot
be written only costs the time.
"""

from __future__ import annotations

import hashlib
import os
import tempfile
import zipfile
from collections.abc import Callable, Iterable
from pathlib import Path
from types import ModuleType

import mujoco
import numpy as np


def cache_dir() -> Path:
    """The folder of the cache (not created here)."""
    explicit = os.environ.get("LOCOMOTOR_CACHE_DIR")
    if explicit:
        return Path(explicit)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "locomotor"


def cache_key(name: str, key: str, modules: Iterable[ModuleType]) -> str:
    """Hex digest of an entry's name, the caller's key, the modules' source and versions."""
    digest = hashlib.sha256()
    for part in (name, key, mujoco.__version__, np.__version__):
        digest.update(part.encode())
        digest.update(b"\0")
    for module in modules:
        digest.update(Path(module.__file__).read_bytes())
        digest.update(b"\0")
    return digest.hexdigest()


def cached_arrays(
    name: str,
    key: str,
    modules: Iterable[ModuleType],
    compute: Callable[[], dict[str, np.ndarray]],
) -> dict[str, np.ndarray]:
    """The arrays ``compute()`` returns, from the cache when an entry for ``key`` is there.

    Args:
        name: What is cached, e.g. ``"ctr_reflex"``; also the entry's file-name prefix.
        key: Everything besides code and versions that the value depends on, as text.
        modules: The modules whose code computes the value.
        compute: Computes the value: arrays by name.

    Returns:
        The arrays by name, as ``compute`` gave them (read back from the cache or not).
    """
    path = cache_dir() / f"{name}-{cache_key(name, key, modules)[:32]}.npz"
    try:
        with np.load(path, allow_pickle=False) as stored:
            return {field: stored[field] for field in stored.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile):
        pass  # absent or unreadable: computed again below
    arrays = compute()
    _store(path, arrays)
    return arrays


def _store(path: Path, arrays: dict[str, np.ndarray]) -> None:
    """Write an entry atomically, so that a concurrent reader never sees half of one."""
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        handle, temporary = tempfile.mkstemp(dir=path.parent, suffix=".tmp")
    except OSError:
        return  # a read-only disk: the value was computed, only the saving is lost
    try:
        with os.fdopen(handle, "wb") as file:
            np.savez(file, **arrays)
        os.replace(temporary, path)
    except OSError:
        Path(temporary).unlink(missing_ok=True)  # a full disk: leave no half entry behind
