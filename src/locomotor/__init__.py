"""locomotor: neural locomotion control for legged robots simulated in MuJoCo.

Importing the package registers its Gymnasium environments, so that
``gymnasium.make("locomotor/Hexapod-v0")`` and ``gymnasium.make("locomotor/HopperTerrain-v0")``
work after ``import locomotor``. The
registration names the environment's module without importing it: MuJoCo and the
bodies load only when an environment is made.
"""

from __future__ import annotations

import os
import sys

__version__ = "0.1.0"

GYM_ENV_ID = "locomotor/Hexapod-v0"
"""Gymnasium id of :class:`locomotor.sim.gym_env.HexapodEnv`."""

HOPPER_ENV_ID = "locomotor/HopperTerrain-v0"
"""Gymnasium id of :class:`locomotor.sim.hopper_env.HopperTerrainEnv`."""


def select_gl_backend() -> None:
    """Choose EGL for off-screen rendering on a Linux machine without a display.

    MuJoCo reads ``MUJOCO_GL`` when it is first imported, so this runs before any part
    of the library imports it; a backend set by hand, a display, or a MuJoCo already
    imported are left as they are.
    """
    no_display = not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
    if (sys.platform.startswith("linux") and no_display and "MUJOCO_GL" not in os.environ
            and "mujoco" not in sys.modules):
        os.environ["MUJOCO_GL"] = "egl"


def _register_gym_env() -> None:
    """Register the environments with Gymnasium (idempotent; nothing without Gymnasium)."""
    try:
        import gymnasium
    except ImportError:  # the library works without it; only the environment needs it
        return
    if GYM_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=GYM_ENV_ID, entry_point="locomotor.sim.gym_env:HexapodEnv")
    if HOPPER_ENV_ID not in gymnasium.registry:
        gymnasium.register(id=HOPPER_ENV_ID,
                           entry_point="locomotor.sim.hopper_env:HopperTerrainEnv")


select_gl_backend()
_register_gym_env()
