"""The closed loop: sensors -> controller -> actuators -> physics, with recording."""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable, Iterator
from contextvars import ContextVar
from dataclasses import dataclass

import mujoco
import numpy as np

from locomotor.bodies.mjcf import Units
from locomotor.neural.validation import IntegrationDiverged
from locomotor.sim.controller import Controller
from locomotor.sim.index import LeggedIndex
from locomotor.sim.jit import compile_seconds
from locomotor.sim.model import HexapodModel
from locomotor.sim.observation import SensorReader
from locomotor.sim.perturbation import Perturbation
from locomotor.sim.rates import Rates
from locomotor.sim.recorder import Recorder, Recording, RecordingShape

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
class Interruption:
    """Whether, and when, Ctrl-C stopped a run inside :func:`keep_on_interrupt`.

    Attributes:
        time: Simulation time at which the run was stopped, s; None while it was not.
    """

    time: float | None = None


_INTERRUPTION: ContextVar[Interruption | None] = ContextVar("locomotor_interruption",
                                                            default=None)


@contextlib.contextmanager
def keep_on_interrupt() -> Iterator[Interruption]:
    """Within the block, Ctrl-C ends a :meth:`ClosedLoop.run` early instead of raising.

    The interrupted run returns what it recorded (``RunResult.interrupted``), so that the
    caller can measure and write it; the interruption it yields says when. A run started
    after that raises ``KeyboardInterrupt`` at once: the user asked the whole job to stop.
    Outside the block Ctrl-C raises ``KeyboardInterrupt`` as usual.
    """
    interruption = Interruption()
    token = _INTERRUPTION.set(interruption)
    try:
        yield interruption
    finally:
        _INTERRUPTION.reset(token)


def interrupted() -> bool:
    """Whether a run inside the current :func:`keep_on_interrupt` block was interrupted."""
    interruption = _INTERRUPTION.get()
    return interruption is not None and interruption.time is not None


def check_duration(duration: float, rates: Rates) -> None:
    """Refuse a duration that does not hold one recording interval.

    Raises:
        ValueError: ``duration`` is not a finite number >= ``rates.record_dt``.
    """
    if not (isinstance(duration, int | float) and math.isfinite(duration)
            and duration >= rates.record_dt * (1 - 1e-9)):
        raise ValueError(f"duration = {duration!r}: expected a finite number of seconds >= "
                         f"{rates.record_dt:g} (one recording interval, record_dt)")


@dataclass
class RunResult:
    """What a run produced.

    Attributes:
        recording: Time series up to the end, or up to the instability or interruption.
        sim_seconds: Simulated time, s.
        wall_seconds: Wall-clock time of the loop, s, less the numba compilation in it.
        unstable: The instability that stopped the run, or None.
        interrupted: Whether Ctrl-C stopped the run (see :func:`keep_on_interrupt`).
        compile_seconds: Wall-clock time the loop spent compiling numba kernels, s
            (a first run after an install; later runs load them from the disk cache).
    """

    recording: Recording
    sim_seconds: float
    wall_seconds: float
    unstable: SimulationUnstable | None
    interrupted: bool = False
    compile_seconds: float = 0.0

    @property
    def real_time_factor(self) -> float:
        """Simulated seconds per wall-clock second of the loop, compilation left out."""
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
            returned, not raised, so that what was recorded is kept; so does Ctrl-C
            inside :func:`keep_on_interrupt`.

        Raises:
            ValueError: ``duration`` is shorter than one recording interval, or its
                recording would not fit in memory (checked before anything is allocated).
        """
        recorder = Recorder(*self.check_run(duration).columns())
        n_steps = self.rates.control_steps(duration)
        interruption = _INTERRUPTION.get()
        if interruption is not None and interruption.time is not None:
            raise KeyboardInterrupt  # an earlier part of the job was interrupted
        self.reset(rng)
        compiled_before = compile_seconds()
        started = time.perf_counter()
        try:
            unstable = self._steps(n_steps, recorder, progress, on_sample)
        except KeyboardInterrupt:
            if interruption is None:
                raise
            interruption.time = float(self.data.time)
            unstable = None
            if recorder.count < recorder.capacity:  # not stopped after the end was recorded
                # The state the run stopped in ends the recording, as the end of a full run.
                recorder.record(self.reader.read(self.data),
                                self.data.ctrl[self.index.actuator], self.controller.signals())
        wall = time.perf_counter() - started
        # A first run compiles the controller's kernels in its first step: that is an
        # install's cost, not the loop's, so it is reported apart.
        compiled = compile_seconds() - compiled_before
        return RunResult(recorder.result(), float(self.data.time), max(0.0, wall - compiled),
                         unstable,
                         interrupted=interruption is not None and interruption.time is not None,
                         compile_seconds=compiled)

    def check_run(self, duration: float) -> RecordingShape:
        """Refuse a run its recording cannot hold; the shape of that recording.

        Nothing is allocated: callers check a run this way before they write anything.

        Raises:
            ValueError: ``duration`` is shorter than one recording interval, or its
                recording would not fit in the memory available.
        """
        check_duration(duration, self.rates)
        n_steps = self.rates.control_steps(duration)
        shape = RecordingShape(
            -(-n_steps // self.rates.record_every) + 1,  # every record_every-th step, plus the end
            self.index.joint_names,
            self.index.leg_names,
            tuple(self.controller.signal_names),
        )
        shape.check_fits(f"duration = {duration!r}")
        return shape

    def _steps(
        self,
        n_steps: int,
        recorder: Recorder,
        progress: Callable[[int], None] | None,
        on_sample: Callable[[mujoco.MjData], None] | None,
    ) -> SimulationUnstable | None:
        """Run ``n_steps`` control steps from the current state; the instability, or None."""
        model, data = self.model, self.data
        substeps, control_dt = self.rates.substeps, self.rates.control_dt
        record_every = self.rates.record_every
        actuator, controller, reader = self.index.actuator, self.controller, self.reader
        command = np.zeros(len(actuator))
        for step in range(n_steps):
            obs = reader.read(data)
            try:
                command = controller.step(obs, control_dt)
            except IntegrationDiverged as error:
                # The controller's network blew up: as unstable as a body that does.
                return SimulationUnstable(data.time, f"controller: {error}")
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
                    return unstable
        recorder.record(reader.read(data), command, controller.signals())
        return None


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
