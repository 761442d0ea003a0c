"""The closed loop: sensors -> controller -> actuators -> physics, with recording."""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import mujoco
import numpy as np

from locomotor.bodies.mjcf import Units
from locomotor.sim.controller import Controller
from locomotor.sim.index import LeggedIndex
from locomotor.sim.model import HexapodModel
from locomotor.sim.observation import SensorReader
from locomotor.sim.perturbation import Perturbation
from locomotor.sim.rates import Rates
from locomotor.sim.recorder import Recorder, Recording

_WARNING_NAMES = {
    int(value): name.removeprefix("mjWARN_")
    for name, value in mujoco.mjtWarning.__members__.items()
    if name != "mjNWARNING"
}


class SimulationUnstable(RuntimeError):
    """The simulation diverged (non-finite state, a MuJoCo warning, a body flying off).

    Attributes:
        time: Simulation time at which it was detected, s.
        reason: What was detected.
    """

    def __init__(self, time: float, reason: str) -> None:
        super().__init__(f"simulation unstable at t = {time:.4f} s: {reason}")
        self.time = time
        self.reason = reason


def check_stability(
    data: mujoco.MjData,
    step_start: float,
    root_qvel: int | None = None,
    length_unit: float = 1.0,
    max_speed: float = math.inf,
) -> SimulationUnstable | None:
    """Why the state after a control step is unusable, or None if it is fine.

    MuJoCo resets the data itself after a bad qpos/qvel/qacc warning, so
    ``data.time`` may no longer say when it happened; the time the caller
    passes as ``step_start`` (the start of the control step) is reported.

    Args:
        data: The state after the step.
        step_start: Simulation time at the start of the step, s.
        root_qvel: qvel address of a free joint whose speed is checked.
        length_unit: Metres per model length unit.
        max_speed: Root speed above which the body has flown off, m/s.
    """
    warnings = data.warning.number
    if warnings.any():
        names = [_WARNING_NAMES[i] for i in np.flatnonzero(warnings) if i in _WARNING_NAMES]
        return SimulationUnstable(
            step_start, f"MuJoCo warning {', '.join(names)} in the control step starting here"
        )
    if not (np.isfinite(data.qpos).all() and np.isfinite(data.qvel).all()):
        return SimulationUnstable(step_start, "non-finite joint state after this control step")
    if root_qvel is not None:
        speed = float(np.linalg.norm(data.qvel[root_qvel : root_qvel + 3])) * length_unit
        if speed > max_speed:
            return SimulationUnstable(
                step_start, f"body speed {speed:.3g} m/s above {max_speed:.3g} m/s"
            )
    return None


@dataclass
class RunResult:
    """What a run produced.

    Attributes:
        recording: Time series up to the end, or up to the instability.
        sim_seconds: Simulated time, s.
        wall_seconds: Wall-clock time of the loop, s.
        unstable: The instability that stopped the run, or None.
    """

    recording: Recording
    sim_seconds: float
    wall_seconds: float
    unstable: SimulationUnstable | None

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second."""
        return self.sim_seconds / self.wall_seconds if self.wall_seconds > 0 else math.inf


class ClosedLoop:
    """One body in one world under one controller.

    Args:
        model: Compiled MuJoCo model.
        rates: Physics, control and recording rates (physics_dt must be the model's).
        index: Resolved names of the body.
        units: Units the model was written in.
        controller: The controller.
        contact_threshold: Foot force that counts as ground contact, N.
        contact_distance: Foot clearance that counts as ground contact, m.
        max_speed: Root speed above which the body is taken to have flown off, m/s.
        perturbation: Disturbance applied before every control step's physics, or None.
            It draws from the run's generator after the controller.
    """

    def __init__(
        self,
        model: mujoco.MjModel,
        rates: Rates,
        index: LeggedIndex,
        units: Units,
        controller: Controller,
        contact_threshold: float,
        max_speed: float,
        contact_distance: float = 0.0,
        perturbation: Perturbation | None = None,
    ) -> None:
        if not math.isclose(model.opt.timestep, rates.physics_dt, rel_tol=1e-9):
            raise ValueError(
                f"rates.physics_dt = {rates.physics_dt!r}: expected the model's timestep "
                f"{model.opt.timestep!r}"
            )
        self.model = model
        self.data = mujoco.MjData(model)
        self.rates = rates
        self.index = index
        self.units = units
        self.controller = controller
        self.reader = SensorReader(model, index, units, contact_threshold, contact_distance)
        self.max_speed = max_speed
        self.perturbation = perturbation

    def reset(self, rng: np.random.Generator) -> None:
        """Put the body at its initial pose and reset the controller from ``rng``."""
        mujoco.mj_resetData(self.model, self.data)
        mujoco.mj_forward(self.model, self.data)
        self.controller.reset(rng)
        if self.perturbation is not None:
            self.perturbation.reset(rng)

    def run(
        self,
        duration: float,
        rng: np.random.Generator,
        progress: Callable[[int], None] | None = None,
        on_sample: Callable[[mujoco.MjData], None] | None = None,
    ) -> RunResult:
        """Reset, then run for ``duration`` seconds.

        Args:
            duration: Simulated time, s.
            rng: Source of all randomness of the run.
            progress: Called with the number of control steps done since the
                last call, once per recorded sample.
            on_sample: Called with the data at every recorded sample (e.g. to
                render a video frame).

        Returns:
            The recording and timings; an instability ends the run early and is
            returned, not raised, so that what was recorded is kept.
        """
        n_steps = self.rates.control_steps(duration)
        record_every = self.rates.record_every
        recorder = Recorder(
            -(-n_steps // record_every) + 1,  # every record_every-th step, plus the end
            self.index.joint_names,
            self.index.leg_names,
            tuple(self.controller.signal_names),
        )
        self.reset(rng)
        model, data = self.model, self.data
        substeps, control_dt = self.rates.substeps, self.rates.control_dt
        actuator, controller, reader = self.index.actuator, self.controller, self.reader
        command = np.zeros(len(actuator))
        unstable = None
        started = time.perf_counter()
        for step in range(n_steps):
            obs = reader.read(data)
            command = controller.step(obs, control_dt)
            if step % record_every == 0:
                recorder.record(obs, command, controller.signals())
                if on_sample is not None:
                    on_sample(data)
                if progress is not None:
                    progress(record_every)
            step_start = data.time
            if self.perturbation is not None:
                self.perturbation.apply(data, step_start)
            data.ctrl[actuator] = command
            mujoco.mj_step(model, data, substeps)
            # A warning check costs ~1 us, so it runs every step and the
            # reported time is exact; the fuller check runs at the record rate.
            if data.warning.number.any() or step % record_every == 0:
                unstable = check_stability(data, step_start, self.index.root_qvel,
                                           self.units.length, self.max_speed)
                if unstable is not None:
                    break
        else:
            obs = reader.read(data)
            recorder.record(obs, command, controller.signals())
        wall = time.perf_counter() - started
        return RunResult(recorder.result(), float(data.time), wall, unstable)


def hexapod_loop(
    hexapod: HexapodModel,
    rates: Rates,
    controller: Controller,
    contact_threshold_bw: float = 5e-4,
    perturbation: Perturbation | None = None,
) -> ClosedLoop:
    """The closed loop of a compiled hexapod, with the body's own contact settings.

    Args:
        hexapod: The compiled body and world.
        rates: Physics (the model's), control and recording rates.
        controller: The controller.
        contact_threshold_bw: Foot force counted as ground contact, share of body weight.
        perturbation: Disturbance applied before every control step's physics, or None.

    Returns:
        The loop; a body moving faster than 100 body lengths per second counts as flown off.
    """
    spec = hexapod.spec
    return ClosedLoop(
        hexapod.model,
        rates,
        hexapod.index,
        spec.units,
        controller,
        contact_threshold=contact_threshold_bw * hexapod.weight,
        max_speed=100 * spec.body_length,
        contact_distance=spec.contact_distance,
        perturbation=perturbation,
    )
