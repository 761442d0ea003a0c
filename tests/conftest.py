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
