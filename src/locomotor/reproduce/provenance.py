"""Where a run came from: the code's version, the machine, when and how long.

A run made with ``locomotor run ... --report`` (and every run of ``locomotor reproduce``)
writes ``provenance.json`` beside its metrics. :func:`code_hash` names the code by its
content, so a run is reused only by code that would compute it the same way, whether or not
the library sits in a git checkout; the commit is recorded too where there is one.
"""

from __future__ import annotations

import functools
import hashlib
import json
import os
import platform
import subprocess
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

PROVENANCE_FILE = "provenance.json"


def package_root() -> Path:
    """The folder of the ``locomotor`` package this process imports."""
    import locomotor

    return Path(locomotor.__file__).resolve().parent


# What a run does not depend on: the reproduction's own code and tables (a new row or a
# reworded page must not make every run again), and compiled caches.
_NOT_HASHED = ("reproduce/", "data/claims/")


@functools.cache
def code_hash() -> str:
    """SHA-256 over the package's source and data files (path and content), hex.

    The reproduction's own modules and claims tables are left out (:data:`_NOT_HASHED`).
    """
    root = package_root()
    digest = hashlib.sha256()
    for path in sorted(root.rglob("*")):
        relative = path.relative_to(root).as_posix()
        if (not path.is_file() or "__pycache__" in path.parts
                or path.suffix in (".pyc", ".nbi", ".nbc") or relative.startswith(_NOT_HASHED)):
            continue
        digest.update(relative.encode() + b"\0")
        digest.update(path.read_bytes() + b"\0")
    return digest.hexdigest()


@functools.cache
def git_state() -> dict[str, Any]:
    """The checkout's commit and whether the package has local edits (None outside git)."""
    root = package_root()
    try:
        commit = subprocess.run(["git", "-C", str(root), "rev-parse", "HEAD"],
                                capture_output=True, text=True, check=True).stdout.strip()
        edited = subprocess.run(["git", "-C", str(root), "status", "--porcelain", "--", "."],
                                capture_output=True, text=True, check=True).stdout.strip()
    except (OSError, subprocess.CalledProcessError):
        return {"commit": None, "edited": None}
    return {"commit": commit, "edited": bool(edited)}


def code_version() -> dict[str, Any]:
    """The code a run was made with: content hash, package version, commit, local edits."""
    from locomotor import __version__

    return {"hash": code_hash(), "version": __version__, **git_state()}


def _cpu_model() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.partition(":")[2].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


@functools.cache
def machine() -> dict[str, Any]:
    """What the run ran on: host, system, processor, cores, Python and MuJoCo versions."""
    import mujoco

    return {"host": platform.node(), "system": platform.platform(), "cpu": _cpu_model(),
            "cores": os.cpu_count(), "python": platform.python_version(),
            "mujoco": mujoco.__version__}


def now() -> str:
    """The current time, UTC, ISO 8601 to the second."""
    return datetime.now(UTC).replace(microsecond=0).isoformat()


def write_provenance(folder: Path, experiment_id: str, command: str, started: str,
                     wall_seconds: float, status: int) -> dict[str, Any]:
    """Write ``provenance.json`` into a run's folder; what it holds.

    Args:
        folder: The run's folder.
        experiment_id: What ran.
        command: The command line that made it.
        started: When it started (:func:`now`).
        wall_seconds: How long it took.
        status: The command's exit status (0: finished).
    """
    record = {"experiment": experiment_id, "command": command, "started": started,
              "wall_seconds": round(wall_seconds, 2), "status": status,
              "code": code_version(), "machine": machine()}
    (folder / PROVENANCE_FILE).write_text(json.dumps(record, indent=2, sort_keys=True) + "\n")
    return record


def read_json(path: Path) -> Any:
    """The JSON in ``path``, or None where it is missing or unreadable."""
    try:
        return json.loads(path.read_text())
    except (OSError, ValueError):
        return None
