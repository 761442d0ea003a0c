import os

# MuJoCo picks its OpenGL backend at first import; headless machines need EGL.
if "MUJOCO_GL" not in os.environ and not os.environ.get("DISPLAY"):
    os.environ["MUJOCO_GL"] = "egl"


import pytest  # noqa: E402


@pytest.fixture(scope="session")
def hexapod():
    """The fly hexapod on flat ground."""
    from locomotor.bodies.hexapod import fly
    from locomotor.sim.model import build_hexapod_model

    return build_hexapod_model(fly())


@pytest.fixture(scope="session")
def reference(hexapod):
    """The Walknet reference trajectories of the fly (default tip path)."""
    from locomotor.control.walknet.reference import TipPath, solve_reference

    return solve_reference(hexapod, TipPath())


class ProgressUpdates(list):
    """The (time, line) of each progress update of a run."""

    line_every: float
    """The bar's interval between lines off a terminal, before the fixture sets it to 0."""

    silence_limit_s: float = 10.0
    """The longest a log may go without a progress line."""


@pytest.fixture
def progress(monkeypatch):
    """Every progress update as (time, its line); off a terminal each one prints its line."""
    import time

    from locomotor.experiments.output import ProgressBar

    updates = ProgressUpdates()
    updates.line_every = getattr(ProgressBar, "LINE_EVERY_S", ProgressUpdates.silence_limit_s)
    update = ProgressBar.update

    def recorded(bar, count):
        update(bar, count)
        updates.append((time.monotonic(), bar.line()))

    monkeypatch.setattr(ProgressBar, "DELAY_S", 0.0, raising=False)
    monkeypatch.setattr(ProgressBar, "LINE_EVERY_S", 0.0, raising=False)
    monkeypatch.setattr(ProgressBar, "update", recorded)
    return updates
