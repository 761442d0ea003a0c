"""Sensory encoders: joint proprioception and campaniform-sensilla strain filtering.

Pure signal processing, vectorised over joints or sensors (last axis) with any leading batch
axes. Outputs are in the network's voltage range ``[0, R]`` (``R = 20 mV`` by default, the
synthetic-nervous-system convention of the Drosophibot paper).

Proprioception (Drosophibot paper, section 3.2.5 and figure 6): each joint feeds four sensory
populations, in this order (:class:`Proprioceptor`)::

    EXTENSION_ANGLE = clip(k_angle * (theta - theta_neutral), 0, R)
    FLEXION_ANGLE   = clip(k_angle * (theta_neutral - theta), 0, R)
    EXTENSION_SPEED = clip(k_speed * omega, 0, R)
    FLEXION_SPEED   = clip(-k_speed * omega, 0, R)

Sign convention: extension is a *positive* change of the joint angle ``theta`` (radians), so
an angle above the neutral angle is extension and a positive angular velocity ``omega``
(rad/s) is extension speed. (The paper's figure 12 has the extension-position neuron active at
positive angles from equilibrium.) The gains are in mV/rad and mV/(rad/s); a population
saturates at ``R`` once ``|theta - theta_neutral| >= R / k_angle`` or ``|omega| >= R / k_speed``.
The angular velocity is an input (servos and simulators report it), not estimated here.

Campaniform sensilla (Drosophibot paper, eq. 6): the response is the load minus a low-pass
filtered history of the load, so it adapts to constant loads (and removes a sensor bias) and
encodes the rate of loading::

    x_i = x_{i-1} + (dt / tau) * (-x_{i-1} + u_i)
    y_i = u_i - x_i

:class:`StrainFilterMethod` ``EULER`` is eq. 6 as written (stable and monotone for
``dt <= tau``). ``EXACT`` replaces ``dt / tau`` by ``1 - exp(-dt / tau)``: the exact solution of
``tau dx/dt = u - x`` with the newest sample ``u_i`` held over the step, so a load step of
height ``U`` at time 0 gives ``y(t_k) = U exp(-t_k / tau)`` at every sample, the continuous
first-order high-pass response. The response is then optionally scaled by a gain (mV per load
unit) and rectified to the network range ``[0, R]``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import IntEnum, StrEnum

import numba
import numpy as np
import numpy.typing as npt

from locomotor.neural.validation import (
    broadcast_finite,
    broadcasts_to,
    count,
    enum_member,
    finite_signal,
    item_floats,
    optional_count,
    positive_float,
    read_only,
    writable_array,
)
from locomotor.parameters import check_fields, param

__all__ = [
    "DEFAULT_RANGE_MV",
    "ProprioceptionParams",
    "ProprioceptionSettings",
    "Proprioceptor",
    "StrainFilterMethod",
    "StrainFilterParams",
    "StrainFilterSettings",
    "encode_proprioception",
    "filter_strain",
    "proprioception_core",
    "strain_core",
    "strain_response",
    "strain_state",
    "strain_step",
    "strain_step_inplace",
]

DEFAULT_RANGE_MV = 20.0
"""Default network voltage range ``R`` (mV): sensory outputs lie in ``[0, R]``."""


class Proprioceptor(IntEnum):
    """Index of each proprioceptive population on the last axis of the encoder output.

    Attributes:
        EXTENSION_ANGLE: Amplitude of extension past the neutral angle.
        FLEXION_ANGLE: Amplitude of flexion past the neutral angle.
        EXTENSION_SPEED: Extension speed (positive angular velocity).
        FLEXION_SPEED: Flexion speed (negative angular velocity).
    """

    EXTENSION_ANGLE = 0
    FLEXION_ANGLE = 1
    EXTENSION_SPEED = 2
    FLEXION_SPEED = 3


def _values(name: str, value: object, n: int, item: str) -> np.ndarray:
    return read_only(item_floats(name, value, n, item=item))


def _positive_values(name: str, value: object, n: int, item: str) -> np.ndarray:
    return read_only(item_floats(name, value, n, item=item, positive=True))


def _signal(name: str, value: npt.ArrayLike, n: int) -> np.ndarray:
    """Float array (..., n) of finite values, or ValueError naming ``name``."""
    return finite_signal(name, value, (n,))


# --------------------------------------------------------------------------------------------
# Proprioception
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class ProprioceptionParams:
    """Gains of the four proprioceptive populations of each joint.

    Per-joint fields accept a scalar (all joints) or an (n_joints,) array, stored read-only.

    Attributes:
        n_joints: Number of joints, >= 1.
        neutral_angle_rad: Neutral angle ``theta_neutral`` of each joint, radians.
        angle_gain_mv_per_rad: ``k_angle``, mV per radian past the neutral angle, > 0; the
            default saturates at 0.5 rad past neutral.
        speed_gain_mv_per_rad_s: ``k_speed``, mV per rad/s, > 0; the default saturates at
            2 rad/s.
        range_mv: Network range ``R`` (mV), > 0: saturation of every population.
    """

    n_joints: int
    neutral_angle_rad: np.ndarray = 0.0  # type: ignore[assignment]
    angle_gain_mv_per_rad: np.ndarray = 40.0  # type: ignore[assignment]
    speed_gain_mv_per_rad_s: np.ndarray = 10.0  # type: ignore[assignment]
    range_mv: float = DEFAULT_RANGE_MV

    def __post_init__(self) -> None:
        n = count("n_joints", self.n_joints)
        object.__setattr__(self, "n_joints", n)
        object.__setattr__(
            self,
            "neutral_angle_rad",
            _values("neutral_angle_rad", self.neutral_angle_rad, n, "joint"),
        )
        for name in ("angle_gain_mv_per_rad", "speed_gain_mv_per_rad_s"):
            object.__setattr__(self, name, _positive_values(name, getattr(self, name), n, "joint"))
        object.__setattr__(self, "range_mv", positive_float("range_mv", self.range_mv, "mV"))


@dataclass(frozen=True)
class ProprioceptionSettings:
    """The proprioceptive encoder's settings that every joint shares, one number each.

    A config holds these, each with its unit and range; :meth:`for_joints` builds the
    per-joint :class:`ProprioceptionParams`. The defaults are that class's.

    Attributes:
        neutral_angle_rad: Neutral angle ``theta_neutral`` of every joint, rad.
        angle_gain_mv_per_rad: ``k_angle``, mV per radian past the neutral angle.
        speed_gain_mv_per_rad_s: ``k_speed``, mV per rad/s.
        range_mv: Network range ``R``, mV: saturation of every population.
    """

    neutral_angle_rad: float = param(0.0, unit="rad")
    angle_gain_mv_per_rad: float = param(40.0, unit="mV/rad", low=0.0, low_open=True)
    speed_gain_mv_per_rad_s: float = param(10.0, unit="mV s/rad", low=0.0, low_open=True)
    range_mv: float = param(DEFAULT_RANGE_MV, unit="mV", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)

    def for_joints(self, n_joints: int) -> ProprioceptionParams:
        """The encoder of ``n_joints`` joints with these settings.

        Raises:
            ValueError: On a bad ``n_joints``.
        """
        return ProprioceptionParams(
            n_joints=n_joints,
            neutral_angle_rad=self.neutral_angle_rad,
            angle_gain_mv_per_rad=self.angle_gain_mv_per_rad,
            speed_gain_mv_per_rad_s=self.speed_gain_mv_per_rad_s,
            range_mv=self.range_mv,
        )


def encode_proprioception(
    params: ProprioceptionParams, angle_rad: npt.ArrayLike, velocity_rad_s: npt.ArrayLike
) -> np.ndarray:
    """Activities (mV) of the four proprioceptive populations of every joint.

    Args:
        params: Encoder parameters.
        angle_rad: Joint angles, (..., n_joints), radians (extension positive).
        velocity_rad_s: Joint angular velocities, same shape, rad/s (extension positive).

    Returns:
        Array (..., n_joints, 4) in ``[0, R]``, indexed by :class:`Proprioceptor`.

    Raises:
        ValueError: On a wrong shape or non-finite values.
    """
    n = params.n_joints
    angle = _signal("angle_rad", angle_rad, n)
    velocity = _signal("velocity_rad_s", velocity_rad_s, n)
    if velocity.shape != angle.shape:
        raise ValueError(
            f"velocity_rad_s: expected the shape of angle_rad {angle.shape}, got {velocity.shape}"
        )
    out = np.empty((*angle.shape, 4))
    proprioception_core(
        np.ascontiguousarray(angle).reshape(-1, n), np.ascontiguousarray(velocity).reshape(-1, n),
        params.neutral_angle_rad, params.angle_gain_mv_per_rad, params.speed_gain_mv_per_rad_s,
        params.range_mv, out.reshape(-1, n, 4),
    )
    return out


@numba.njit(cache=True)
def proprioception_core(
    angle, velocity, neutral, angle_gain, speed_gain, range_mv, out
):  # pragma: no cover - compiled
    """The encoder itself, compiled: (B, n) angles and velocities into ``out`` (B, n, 4).

    No validation: :func:`encode_proprioception` validates, and a hot loop that built its
    arrays once may call this directly. Returns the first (row, joint) flat index with a
    non-finite input, or -1.
    """
    bad = -1
    for b in range(angle.shape[0]):
        for j in range(angle.shape[1]):
            a, v = angle[b, j], velocity[b, j]
            if bad < 0 and not (math.isfinite(a) and math.isfinite(v)):
                bad = b * angle.shape[1] + j
            excursion = angle_gain[j] * (a - neutral[j])
            speed = speed_gain[j] * v
            out[b, j, 0] = min(max(excursion, 0.0), range_mv)
            out[b, j, 1] = min(max(-excursion, 0.0), range_mv)
            out[b, j, 2] = min(max(speed, 0.0), range_mv)
            out[b, j, 3] = min(max(-speed, 0.0), range_mv)
    return bad


# --------------------------------------------------------------------------------------------
# Campaniform sensilla
# --------------------------------------------------------------------------------------------


class StrainFilterMethod(StrEnum):
    """Discretisation of the strain filter's low-pass stage.

    Attributes:
        EULER: Eq. 6 as written, update fraction ``dt / tau`` (requires ``dt <= tau``).
        EXACT: Update fraction ``1 - exp(-dt / tau)``: exact for the newest sample held over the
            step, any ``dt``.
    """

    EULER = "euler"
    EXACT = "exact"


@dataclass(frozen=True, eq=False)
class StrainFilterParams:
    """Campaniform-sensilla strain filter (Drosophibot paper, eq. 6), one per channel.

    Attributes:
        n_channels: Number of strain channels (legs or gauges), >= 1.
        tau_s: Adaptation time constant ``tau`` in seconds, > 0, scalar or (n_channels,).
        gain_mv: Gain from load units to mV (scalar or (n_channels,)); 1 keeps load units.
        rectify: If True, the scaled response is clipped to ``[0, range_mv]`` (the network
            range: only loading, not unloading, excites the afferent); if False it is signed and
            unbounded.
        range_mv: Network range ``R`` in mV, > 0 (used only with ``rectify``).
        method: Discretisation, see :class:`StrainFilterMethod`.
    """

    n_channels: int
    tau_s: np.ndarray = 0.1  # type: ignore[assignment]
    gain_mv: np.ndarray = 1.0  # type: ignore[assignment]
    rectify: bool = False
    range_mv: float = DEFAULT_RANGE_MV
    method: StrainFilterMethod = StrainFilterMethod.EULER
    _min_tau_s: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = count("n_channels", self.n_channels)
        object.__setattr__(self, "n_channels", n)
        tau = _positive_values("tau_s", self.tau_s, n, "channel")
        object.__setattr__(self, "tau_s", tau)
        object.__setattr__(self, "gain_mv", _values("gain_mv", self.gain_mv, n, "channel"))
        if not isinstance(self.rectify, bool | np.bool_):
            raise ValueError(f"rectify: expected a bool, got {self.rectify!r}")
        object.__setattr__(self, "rectify", bool(self.rectify))
        object.__setattr__(self, "range_mv", positive_float("range_mv", self.range_mv, "mV"))
        object.__setattr__(self, "method", enum_member("method", StrainFilterMethod, self.method))
        object.__setattr__(self, "_min_tau_s", float(tau.min()))

    def update_fraction(self, dt: float) -> np.ndarray:
        """Fraction ``a`` of the way the low-pass state moves to the new sample in one step.

        Args:
            dt: Step, seconds.

        Returns:
            (n_channels,) array: ``dt / tau`` (EULER) or ``1 - exp(-dt / tau)`` (EXACT).

        Raises:
            ValueError: On a non-positive ``dt``, or ``dt > tau`` with EULER (eq. 6 then
                overshoots and, beyond ``2 tau``, diverges).
        """
        dt = positive_float("dt", dt, unit="s")
        if self.method is StrainFilterMethod.EXACT:
            return -np.expm1(-dt / self.tau_s)
        if dt > self._min_tau_s:
            raise ValueError(
                f"dt: expected <= tau_s = {self._min_tau_s!r} s with the euler method, got {dt!r}"
            )
        return dt / self.tau_s


@dataclass(frozen=True)
class StrainFilterSettings:
    """The strain filter's settings that every channel shares, one number each.

    A config holds these, each with its unit and range; :meth:`for_channels` builds the
    per-channel :class:`StrainFilterParams`. The defaults are that class's.

    Attributes:
        tau_s: Adaptation time constant ``tau`` of eq. 6, s.
        gain_mv: Gain from load units to mV; 1 keeps load units.
        rectify: Clip the scaled response to ``[0, range_mv]`` (only loading, not
            unloading, excites the afferent); if false it is signed and unbounded.
        range_mv: Network range ``R``, mV (used only with ``rectify``).
        method: Discretisation of the low-pass stage (``euler``: eq. 6 as written, or
            ``exact``), see :class:`StrainFilterMethod`.
    """

    tau_s: float = param(0.1, unit="s", low=0.0, low_open=True)
    gain_mv: float = param(1.0, unit="mV per load unit")
    rectify: bool = False
    range_mv: float = param(DEFAULT_RANGE_MV, unit="mV", low=0.0, low_open=True)
    method: StrainFilterMethod = StrainFilterMethod.EULER

    def __post_init__(self) -> None:
        check_fields(self)
        if not isinstance(self.rectify, bool):
            raise ValueError(f"rectify = {self.rectify!r}: expected true or false")
        object.__setattr__(self, "method", enum_member("method", StrainFilterMethod, self.method))

    def for_channels(self, n_channels: int) -> StrainFilterParams:
        """The filter of ``n_channels`` channels with these settings.

        Raises:
            ValueError: On a bad ``n_channels``.
        """
        return StrainFilterParams(
            n_channels=n_channels, tau_s=self.tau_s, gain_mv=self.gain_mv,
            rectify=self.rectify, range_mv=self.range_mv, method=self.method,
        )


def strain_state(
    params: StrainFilterParams, load: npt.ArrayLike = 0.0, batch_size: int | None = None
) -> np.ndarray:
    """Initial low-pass state ``x``, adapted to ``load`` (a constant bias then gives y = 0).

    Args:
        params: Filter parameters.
        load: Initial load, broadcast to (n_channels,) or (batch_size, n_channels).
        batch_size: If given, that many independent copies (leading axis).

    Returns:
        Float64 array (n_channels,) or (batch_size, n_channels).

    Raises:
        ValueError: On a bad ``batch_size`` or a non-finite or non-broadcastable ``load``.
    """
    batch_size = optional_count("batch_size", batch_size)
    n = params.n_channels
    shape = (n,) if batch_size is None else (batch_size, n)
    return np.array(broadcast_finite("load", load, shape), order="C")


def strain_step_inplace(
    params: StrainFilterParams, state: np.ndarray, load: npt.ArrayLike, dt: float
) -> None:
    """Update the low-pass state ``x`` with the new load sample, in place.

    Args:
        params: Filter parameters.
        state: Writable float64 array (..., n_channels).
        load: New sample ``u_i``, broadcastable to ``state``.
        dt: Step, seconds.

    Raises:
        ValueError: On a bad ``dt``, layout or shape, or non-finite values.
    """
    state = writable_array("state", state, np.float64)
    if state.ndim == 0 or state.shape[-1] != params.n_channels:
        raise ValueError(f"state: expected shape (..., {params.n_channels}), got {state.shape}")
    fraction = params.update_fraction(dt)
    u = _signal("load", load, params.n_channels)
    if not broadcasts_to(u.shape, state.shape):
        raise ValueError(f"load: expected a shape broadcastable to {state.shape}, got {u.shape}")
    n = params.n_channels
    x = state.reshape(-1, n)  # a view: the update lands in ``state``
    samples = np.ascontiguousarray(np.broadcast_to(u, state.shape)).reshape(-1, n)
    strain_core(x, samples, fraction, params.gain_mv, params.rectify, params.range_mv,
                np.empty_like(x))


@numba.njit(cache=True)
def strain_core(state, load, fraction, gain, rectify, range_mv, response):  # pragma: no cover
    """Eq. 6, compiled: one sample ``load`` (B, n) into ``state`` (B, n), response out.

    The afferent response (gain, optional rectification) goes to ``response`` (B, n). No
    validation (see :func:`proprioception_core`). Returns the first flat index with a
    non-finite load, or -1.
    """
    bad = -1
    for b in range(state.shape[0]):
        for j in range(state.shape[1]):
            u = load[b, j]
            if bad < 0 and not math.isfinite(u):
                bad = b * state.shape[1] + j
            x = state[b, j] + fraction[j] * (u - state[b, j])
            state[b, j] = x
            y = gain[j] * (u - x)
            if rectify:
                y = min(max(y, 0.0), range_mv)
            response[b, j] = y
    return bad


def strain_step(
    params: StrainFilterParams, state: npt.ArrayLike, load: npt.ArrayLike, dt: float
) -> np.ndarray:
    """Return the low-pass state after the new load sample (pure).

    Args:
        params: Filter parameters.
        state: Low-pass state ``x_{i-1}``, (..., n_channels).
        load: New sample ``u_i``, broadcastable to ``state``.
        dt: Step, seconds.

    Returns:
        New state ``x_i`` (float64, the shape of ``state``).

    Raises:
        ValueError: On a bad ``dt`` or shape, or non-finite values.
    """
    new_state = np.array(_signal("state", state, params.n_channels), dtype=np.float64, order="C")
    strain_step_inplace(params, new_state, load, dt)
    return new_state


def strain_response(
    params: StrainFilterParams, state: npt.ArrayLike, load: npt.ArrayLike
) -> np.ndarray:
    """Afferent response ``gain * (u_i - x_i)``, rectified to ``[0, R]`` if configured.

    Call it with the state *after* the step that consumed ``load``.

    Args:
        params: Filter parameters.
        state: Low-pass state ``x_i``, (..., n_channels).
        load: The same sample ``u_i``.

    Returns:
        Response, the broadcast shape of ``state`` and ``load``.

    Raises:
        ValueError: On a wrong shape or non-finite values.
    """
    x = _signal("state", state, params.n_channels)
    u = _signal("load", load, params.n_channels)
    response = params.gain_mv * (u - x)
    if params.rectify:
        np.clip(response, 0.0, params.range_mv, out=response)
    return response


def filter_strain(
    params: StrainFilterParams,
    loads: npt.ArrayLike,
    dt: float,
    state: npt.ArrayLike | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """Filter a whole load time series (time on the first axis).

    Args:
        params: Filter parameters.
        loads: Samples ``u_1 .. u_K``, (K, ..., n_channels).
        dt: Sampling step, seconds.
        state: Initial low-pass state ``x_0``, broadcastable to ``loads[0]``; default zero.

    Returns:
        ``(responses, final_state)``: responses (K, ..., n_channels) and the state ``x_K``.

    Raises:
        ValueError: On bad arguments.
    """
    u = _signal("loads", loads, params.n_channels)
    if u.ndim < 2:
        raise ValueError(f"loads: expected shape (K, ..., {params.n_channels}), got {u.shape}")
    fraction = params.update_fraction(dt)
    x0 = 0.0 if state is None else _signal("state", state, params.n_channels)
    try:
        x = np.array(np.broadcast_to(x0, u.shape[1:]), dtype=np.float64, order="C")
    except ValueError:
        raise ValueError(
            f"state: expected a shape broadcastable to {u.shape[1:]}, got {np.shape(x0)}"
        ) from None
    n = params.n_channels
    u = np.ascontiguousarray(u)
    responses = np.empty(u.shape)
    x2d = x.reshape(-1, n)
    for k in range(u.shape[0]):
        strain_core(x2d, u[k].reshape(-1, n), fraction, params.gain_mv, params.rectify,
                    params.range_mv, responses[k].reshape(-1, n))
    return responses, x
