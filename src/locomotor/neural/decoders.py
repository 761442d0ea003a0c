"""Motor decoders: spike-rate integration and motor-neuron pairs commanding a servo.

Vectorised over joints (one antagonistic pair per joint) with optional leading batch axes. The
last axis of every motor input holds the pair, column 0 the agonist / extensor (drives the angle
*up*, the encoders' extension direction) and column 1 the antagonist / flexor (drives it down).
Time is in seconds.

Spike-rate integration (decentralized spiking Walknet): the network outputs are angle
*increments*, obtained by integrating the difference of the spike rates of the two motor
neurons of a joint, normalised by a constant ``K`` that sets the angular speed per unit rate::

    r_k     = r_{k-1} + (1 - exp(-dt / tau_rate)) * (n_k / dt - r_{k-1})     (each neuron)
    theta_k = clip(theta_{k-1} + K * (r_agonist_k - r_antagonist_k) * dt, lower, upper)

``n_k`` is the spike count of step ``k`` and ``r`` the rate estimate in spikes/s: an exponential
moving average with time constant ``tau_rate``, the exact solution of
``tau_rate dr/dt = n_k / dt - r`` with the binned rate held over the step, so a constant binned
rate is reproduced exactly at any ``dt`` (no ``dt``-dependent bias). The angle uses the rate
updated with the step's spikes. ``K`` is in rad per spike (rad/s per spike/s).

Motor-neuron pair to servo (Drosophibot paper, section 3.2.4, eqs. 4-5, figure 4). Each MN's
voltage above rest ``U`` (clipped to ``[0, R]``, ``R = 20 mV``) commands an angle and a maximum
speed; the servo receives the *sum* of the two commanded angles (antagonists with opposite
signs, about the rest angle) and the *sum* of the two commanded speeds. With ``theta_ROM`` the
range of motion to sweep, ``T_min`` the shortest sweep time and ``n`` the ratio of the fastest to
the slowest sweep::

    theta_dot_max = theta_ROM / T_min                  (eq. 4, at U = R)
    theta_dot_min = theta_ROM / (n * T_min)            (eq. 5, at U = U_min = R / n)
    theta_dot(U)  = theta_dot_max * U / R              (linear through 0)
    theta(U)      = theta_ROM * U / U_min = n * theta_ROM * U / R
    angle command = clip(rest + theta(U_ext) - theta(U_flex), lower, upper)
    speed command = theta_dot(U_ext) + theta_dot(U_flex)

Reading of the paper: the text says that with ``theta_dot = theta_dot_max`` at ``U = R`` "it
follows from equation (5)" that ``theta_dot = theta_dot_min`` at ``U_min``, and that the joint
must reach ``theta_ROM`` for all ``U >= U_min``. In the available text ``U_min`` is printed as
"n · R", which exceeds the range ``[0, R]`` for ``n > 1``; only ``U_min = R / n`` makes both
statements consistent (a linear speed encoding through the origin gives
``theta_dot_max / n = theta_dot_min`` exactly at ``R / n``), so that is the reading used. The
angle encoding is the line through ``theta(0) = 0`` and ``theta(U_min) = theta_ROM``; at
``U = R`` one MN alone commands ``n * theta_ROM`` past rest, which the joint limits clip: one MN
alone drives the joint to its limit when ``n * theta_ROM >= `` the distance from rest to that
limit (figure 4(c)). :attr:`SpeedEncoding.AFFINE` offers the other reading some summaries give,
``theta_dot_min`` at ``U = 0`` rising linearly to ``theta_dot_max`` at ``U = R``.

The servo is an ideal speed-limited position tracker (a Dynamixel in joint mode, without its
"speed 0 means unlimited" convention): each step it moves towards the commanded angle by at most
``speed command * dt``, commands held over the step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import StrEnum

import numba
import numpy as np
import numpy.typing as npt

from locomotor.neural.validation import (
    broadcast_finite,
    broadcasts_to,
    count,
    enum_member,
    finite_signal,
    float_array,
    item_floats,
    optional_count,
    positive_float,
    read_only,
    require_each,
    writable_array,
)
from locomotor.parameters import check_fields, param

__all__ = [
    "ANGLE",
    "DEFAULT_RANGE_MV",
    "MnServoParams",
    "RATE_AGONIST",
    "RATE_ANTAGONIST",
    "ServoDecoderParams",
    "SpeedEncoding",
    "SpikeRateDecoderParams",
    "mn_commands",
    "decoder_arrays",
    "servo_core",
    "servo_state",
    "servo_step",
    "servo_step_inplace",
    "spike_rate_state",
    "spike_rate_step",
    "spike_rate_step_inplace",
]

DEFAULT_RANGE_MV = 20.0
"""Default MN voltage range ``R`` (mV) above rest."""

RATE_AGONIST = 0
"""Column of the agonist rate estimate (spikes/s) in a spike-rate decoder state."""
RATE_ANTAGONIST = 1
"""Column of the antagonist rate estimate (spikes/s) in a spike-rate decoder state."""
ANGLE = 2
"""Column of the joint angle (rad) in a spike-rate decoder state."""


def _per_joint(name: str, value: object, n: int, *, positive: bool = False) -> np.ndarray:
    return item_floats(name, value, n, item="joint", positive=positive)


def _check_limits(lower: np.ndarray, upper: np.ndarray) -> None:
    ok = lower < upper
    if not ok.all():
        bad = int(np.flatnonzero(~ok)[0])
        raise ValueError(
            f"upper_limit_rad: expected values > lower_limit_rad, got {upper[bad]!r} <= "
            f"{lower[bad]!r} at joint {bad}"
        )


def _batch_shape(name: str, batch_size: int | None) -> tuple[int, ...]:
    batch_size = optional_count(name, batch_size)
    return () if batch_size is None else (batch_size,)


def _broadcast(name: str, value: object, shape: tuple[int, ...]) -> np.ndarray:
    """A fresh C-contiguous float64 array: ``value`` broadcast to ``shape``, finite."""
    return np.array(broadcast_finite(name, value, shape), order="C")


def _check_within(name: str, angle: np.ndarray, lower: np.ndarray, upper: np.ndarray) -> None:
    outside = (angle < lower) | (angle > upper)
    if outside.any():
        index = tuple(int(k) for k in np.argwhere(outside)[0])
        joint = index[-1]
        raise ValueError(
            f"{name}: expected angles within [lower_limit_rad, upper_limit_rad], got "
            f"{angle[index]!r} outside [{lower[joint]!r}, {upper[joint]!r}] at joint {joint}"
        )


# --------------------------------------------------------------------------------------------
# Spike-rate integration
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class SpikeRateDecoderParams:
    """Joint-angle integration of agonist minus antagonist spike rates, one pair per joint.

    Per-joint fields accept a scalar or an (n_joints,) array, stored read-only.

    Attributes:
        n_joints: Number of joints, >= 1.
        gain_rad_per_spike: ``K``, rad per spike: the angular speed (rad/s) per spike/s of rate
            difference.
        tau_rate_s: Time constant of the rate estimate (exponential moving average), seconds,
            > 0.
        lower_limit_rad: Lower joint limit, radians.
        upper_limit_rad: Upper joint limit, radians; > ``lower_limit_rad``.
    """

    n_joints: int
    gain_rad_per_spike: np.ndarray = 0.01  # type: ignore[assignment]
    tau_rate_s: np.ndarray = 0.05  # type: ignore[assignment]
    lower_limit_rad: np.ndarray = -np.pi / 2  # type: ignore[assignment]
    upper_limit_rad: np.ndarray = np.pi / 2  # type: ignore[assignment]

    def __post_init__(self) -> None:
        n = count("n_joints", self.n_joints)
        gain = _per_joint("gain_rad_per_spike", self.gain_rad_per_spike, n)
        tau = _per_joint("tau_rate_s", self.tau_rate_s, n, positive=True)
        lower = _per_joint("lower_limit_rad", self.lower_limit_rad, n)
        upper = _per_joint("upper_limit_rad", self.upper_limit_rad, n)
        _check_limits(lower, upper)
        object.__setattr__(self, "n_joints", n)
        object.__setattr__(self, "gain_rad_per_spike", read_only(gain))
        object.__setattr__(self, "tau_rate_s", read_only(tau))
        object.__setattr__(self, "lower_limit_rad", read_only(lower))
        object.__setattr__(self, "upper_limit_rad", read_only(upper))


def spike_rate_state(
    params: SpikeRateDecoderParams,
    angle_rad: npt.ArrayLike = 0.0,
    rates_hz: npt.ArrayLike = 0.0,
    batch_size: int | None = None,
) -> np.ndarray:
    """Initial decoder state: rate estimates and joint angles.

    Args:
        params: Decoder parameters.
        angle_rad: Initial angles, broadcast to (n_joints,) or (batch_size, n_joints); within
            the joint limits.
        rates_hz: Initial rate estimates (spikes/s), broadcast to (..., n_joints, 2); >= 0.
        batch_size: If given, that many independent copies (leading axis).

    Returns:
        Float64 array (..., n_joints, 3): columns ``RATE_AGONIST``, ``RATE_ANTAGONIST``,
        ``ANGLE``.

    Raises:
        ValueError: On a bad ``batch_size``, shape, negative rates or angles outside the limits.
    """
    batch = _batch_shape("batch_size", batch_size)
    n = params.n_joints
    angle = _broadcast("angle_rad", angle_rad, (*batch, n))
    rates = _broadcast("rates_hz", rates_hz, (*batch, n, 2))
    if (rates < 0.0).any():
        raise ValueError(f"rates_hz: expected values >= 0, got {rates_hz!r}")
    _check_within("angle_rad", angle, params.lower_limit_rad, params.upper_limit_rad)
    state = np.empty((*batch, n, 3))
    state[..., :2] = rates
    state[..., ANGLE] = angle
    return state


def spike_rate_step_inplace(
    params: SpikeRateDecoderParams, state: np.ndarray, spike_counts: npt.ArrayLike, dt: float
) -> None:
    """Update the rate estimates with one step's spikes and integrate the angles, in place.

    Args:
        params: Decoder parameters.
        state: Writable float64 array (..., n_joints, 3), see :func:`spike_rate_state`.
        spike_counts: Spikes of each MN during the step, (..., n_joints, 2) counts >= 0 (bools
            are accepted), broadcastable to the state's pairs.
        dt: Step, seconds.

    Raises:
        ValueError: On a bad ``dt``, layout or shape, or negative or non-finite counts.
    """
    n = params.n_joints
    state = writable_array("state", state, np.float64)
    if state.ndim < 2 or state.shape[-2:] != (n, 3):
        raise ValueError(f"state: expected shape (..., {n}, 3), got {state.shape}")
    dt = positive_float("dt", dt, unit="s")
    counts = finite_signal("spike_counts", spike_counts, (n, 2))
    if (counts < 0.0).any():
        raise ValueError(f"spike_counts: expected counts >= 0, got {spike_counts!r}")
    if not broadcasts_to(counts.shape, (*state.shape[:-1], 2)):
        raise ValueError(
            f"spike_counts: expected a shape broadcastable to {(*state.shape[:-1], 2)}, got "
            f"{counts.shape}"
        )
    fraction = -np.expm1(-dt / params.tau_rate_s)[:, None]
    rates = state[..., :2]
    rates += fraction * (counts / dt - rates)
    angle = state[..., ANGLE]
    angle += params.gain_rad_per_spike * (rates[..., 0] - rates[..., 1]) * dt
    np.clip(angle, params.lower_limit_rad, params.upper_limit_rad, out=angle)


def spike_rate_step(
    params: SpikeRateDecoderParams, state: npt.ArrayLike, spike_counts: npt.ArrayLike, dt: float
) -> np.ndarray:
    """Return the decoder state one step later (pure).

    Args:
        params: Decoder parameters.
        state: (..., n_joints, 3), see :func:`spike_rate_state`.
        spike_counts: Spikes of each MN during the step, (..., n_joints, 2).
        dt: Step, seconds.

    Returns:
        New state of the shape of ``state``.

    Raises:
        ValueError: On bad arguments.
    """
    new_state = np.array(float_array("state", state), dtype=np.float64, order="C")
    spike_rate_step_inplace(params, new_state, spike_counts, dt)
    return new_state


# --------------------------------------------------------------------------------------------
# MN pair -> servo
# --------------------------------------------------------------------------------------------


class SpeedEncoding(StrEnum):
    """How an MN voltage ``U`` in ``[0, R]`` maps to a commanded speed.

    Attributes:
        PROPORTIONAL: ``theta_dot_max * U / R`` (through 0; ``theta_dot_min`` at ``R / n``),
            the reading of the Drosophibot text used by default.
        AFFINE: ``theta_dot_min + (theta_dot_max - theta_dot_min) * U / R`` (``theta_dot_min``
            at ``U = 0``).
    """

    PROPORTIONAL = "proportional"
    AFFINE = "affine"


@dataclass(frozen=True, eq=False)
class ServoDecoderParams:
    """Mapping of an antagonistic MN pair per joint to a servo's angle and speed commands.

    Per-joint fields accept a scalar or an (n_joints,) array, stored read-only. The defaults
    are illustrative (one MN alone reaches either limit since ``n * theta_ROM = 2.4 rad``).

    Attributes:
        n_joints: Number of joints, >= 1.
        range_of_motion_rad: ``theta_ROM``, the angle swept per step, radians, > 0.
        min_sweep_period_s: ``T_min``, time to sweep ``theta_ROM`` at the fastest walking
            speed, seconds, > 0.
        speed_ratio: ``n = T_max / T_min`` >= 1, ratio of the fastest to the slowest speed.
        rest_angle_rad: Angle commanded when both MNs are equally active, radians.
        lower_limit_rad: Lower joint limit, radians (<= rest angle).
        upper_limit_rad: Upper joint limit, radians (>= rest angle, > lower limit).
        range_mv: MN voltage range ``R`` above rest, mV, > 0.
        speed_encoding: See :class:`SpeedEncoding`.
    """

    n_joints: int
    range_of_motion_rad: np.ndarray = 0.6  # type: ignore[assignment]
    min_sweep_period_s: np.ndarray = 0.5  # type: ignore[assignment]
    speed_ratio: np.ndarray = 4.0  # type: ignore[assignment]
    rest_angle_rad: np.ndarray = 0.0  # type: ignore[assignment]
    lower_limit_rad: np.ndarray = -1.0  # type: ignore[assignment]
    upper_limit_rad: np.ndarray = 1.0  # type: ignore[assignment]
    range_mv: float = DEFAULT_RANGE_MV
    speed_encoding: SpeedEncoding = SpeedEncoding.PROPORTIONAL
    _coefficients: tuple = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = count("n_joints", self.n_joints)
        rom = _per_joint("range_of_motion_rad", self.range_of_motion_rad, n, positive=True)
        period = _per_joint("min_sweep_period_s", self.min_sweep_period_s, n, positive=True)
        ratio = _per_joint("speed_ratio", self.speed_ratio, n)
        require_each("speed_ratio", ratio, ratio >= 1.0, "values >= 1", "joint")
        rest = _per_joint("rest_angle_rad", self.rest_angle_rad, n)
        lower = _per_joint("lower_limit_rad", self.lower_limit_rad, n)
        upper = _per_joint("upper_limit_rad", self.upper_limit_rad, n)
        _check_limits(lower, upper)
        _check_within("rest_angle_rad", rest, lower, upper)
        range_mv = positive_float("range_mv", self.range_mv, "mV")
        encoding = enum_member("speed_encoding", SpeedEncoding, self.speed_encoding)
        for name, value in (
            ("range_of_motion_rad", rom),
            ("min_sweep_period_s", period),
            ("speed_ratio", ratio),
            ("rest_angle_rad", rest),
            ("lower_limit_rad", lower),
            ("upper_limit_rad", upper),
        ):
            object.__setattr__(self, name, read_only(value))
        object.__setattr__(self, "n_joints", n)
        object.__setattr__(self, "range_mv", range_mv)
        object.__setattr__(self, "speed_encoding", encoding)
        max_speed = rom / period
        min_speed = max_speed / ratio
        if encoding is SpeedEncoding.PROPORTIONAL:
            speed_offset, speed_slope = np.zeros(n), max_speed / range_mv
        else:
            speed_offset, speed_slope = min_speed, (max_speed - min_speed) / range_mv
        coefficients = (ratio * rom / range_mv, speed_offset, speed_slope)
        object.__setattr__(self, "_coefficients", tuple(read_only(c) for c in coefficients))

    @property
    def max_speed_rad_s(self) -> np.ndarray:
        """``theta_dot_max = theta_ROM / T_min`` (eq. 4), rad/s, per joint."""
        return self.range_of_motion_rad / self.min_sweep_period_s

    @property
    def min_speed_rad_s(self) -> np.ndarray:
        """``theta_dot_min = theta_ROM / (n T_min)`` (eq. 5), rad/s, per joint."""
        return self.max_speed_rad_s / self.speed_ratio

    @property
    def min_activation_mv(self) -> np.ndarray:
        """``U_min = R / n`` (mV, per joint): one MN at ``U_min`` commands ``theta_ROM``."""
        return self.range_mv / self.speed_ratio

    @property
    def angle_gain_rad_per_mv(self) -> np.ndarray:
        """Commanded angle per mV of one MN, ``n * theta_ROM / R``, rad/mV, per joint."""
        return self._coefficients[0]


@dataclass(frozen=True)
class MnServoParams:
    """The decoder's settings that every joint it drives shares, one number each.

    A config holds these, each with its unit and range; :meth:`for_joints` builds the
    per-joint :class:`ServoDecoderParams` from them and the joints' rest angles and limits.
    The defaults are :class:`ServoDecoderParams`'s.

    Attributes:
        range_of_motion_rad: ``theta_ROM``, the angle swept per step, radians.
        min_sweep_period_s: ``T_min``, time to sweep ``theta_ROM`` at the fastest walking
            speed, seconds.
        speed_ratio: ``n = T_max / T_min``, ratio of the fastest to the slowest speed.
        range_mv: MN voltage range ``R`` above rest, mV.
        speed_encoding: How an MN voltage maps to a speed (``proportional`` or ``affine``,
            see :class:`SpeedEncoding`).
    """

    range_of_motion_rad: float = param(0.6, unit="rad", low=0.0, low_open=True)
    min_sweep_period_s: float = param(0.5, unit="s", low=0.0, low_open=True)
    speed_ratio: float = param(4.0, low=1.0)
    range_mv: float = param(DEFAULT_RANGE_MV, unit="mV", low=0.0, low_open=True)
    speed_encoding: SpeedEncoding = SpeedEncoding.PROPORTIONAL

    def __post_init__(self) -> None:
        check_fields(self)
        encoding = enum_member("speed_encoding", SpeedEncoding, self.speed_encoding)
        object.__setattr__(self, "speed_encoding", encoding)

    def for_joints(
        self,
        n_joints: int,
        rest_angle_rad: npt.ArrayLike,
        lower_limit_rad: npt.ArrayLike,
        upper_limit_rad: npt.ArrayLike,
    ) -> ServoDecoderParams:
        """The decoder of ``n_joints`` joints with these settings.

        Args:
            n_joints: Number of joints, >= 1.
            rest_angle_rad: Rest angles, radians, a scalar or (n_joints,).
            lower_limit_rad: Lower joint limits, radians, a scalar or (n_joints,).
            upper_limit_rad: Upper joint limits, radians, a scalar or (n_joints,).

        Raises:
            ValueError: On limits or rest angles :class:`ServoDecoderParams` refuses.
        """
        return ServoDecoderParams(
            n_joints=n_joints,
            range_of_motion_rad=self.range_of_motion_rad,
            min_sweep_period_s=self.min_sweep_period_s,
            speed_ratio=self.speed_ratio,
            rest_angle_rad=rest_angle_rad,
            lower_limit_rad=lower_limit_rad,
            upper_limit_rad=upper_limit_rad,
            range_mv=self.range_mv,
            speed_encoding=self.speed_encoding,
        )


def mn_commands(
    params: ServoDecoderParams, voltage_mv: npt.ArrayLike
) -> tuple[np.ndarray, np.ndarray]:
    """Servo commands of every joint from its MN pair's voltages.

    Args:
        params: Decoder parameters.
        voltage_mv: MN voltages above rest, (..., n_joints, 2) (column 0 extensor, column 1
            flexor), mV; clipped to ``[0, R]``.

    Returns:
        ``(angle_rad, speed_rad_s)``, each (..., n_joints): the summed commanded angle,
        clipped to the joint limits, and the summed commanded speed limit.

    Raises:
        ValueError: On a wrong shape or non-finite voltages.
    """
    voltage = finite_signal("voltage_mv", voltage_mv, (params.n_joints, 2))
    n = params.n_joints
    flat = np.ascontiguousarray(voltage).reshape(-1, n, 2)
    angle, speed = np.empty(flat.shape[:2]), np.empty(flat.shape[:2])
    _commands_core(flat, *decoder_arrays(params), angle, speed)
    return angle.reshape(voltage.shape[:-1]), speed.reshape(voltage.shape[:-1])


def decoder_arrays(params: ServoDecoderParams) -> tuple:
    """The per-joint arrays :func:`servo_core` takes after ``voltage``, in order."""
    angle_gain, speed_offset, speed_slope = params._coefficients
    return (params.rest_angle_rad, angle_gain, speed_offset, speed_slope, params.lower_limit_rad,
            params.upper_limit_rad, params.range_mv)


@numba.njit(cache=True, inline="always")
def _mn_command(e, f, j, rest, angle_gain, speed_offset, speed_slope, lower, upper, range_mv):
    """(angle, speed) commanded by one MN pair: eqs. 4-5 (``pragma: no cover`` compiled)."""
    e = min(max(e, 0.0), range_mv)
    f = min(max(f, 0.0), range_mv)
    angle = min(max(rest[j] + angle_gain[j] * (e - f), lower[j]), upper[j])
    return angle, 2.0 * speed_offset[j] + speed_slope[j] * (e + f)


@numba.njit(cache=True)
def _commands_core(voltage, rest, angle_gain, speed_offset, speed_slope, lower, upper, range_mv,
                   angle, speed):  # pragma: no cover - compiled
    for b in range(voltage.shape[0]):
        for j in range(voltage.shape[1]):
            angle[b, j], speed[b, j] = _mn_command(
                voltage[b, j, 0], voltage[b, j, 1], j, rest, angle_gain, speed_offset,
                speed_slope, lower, upper, range_mv)


@numba.njit(cache=True)
def servo_core(angle, voltage, rest, angle_gain, speed_offset, speed_slope, lower, upper,
               range_mv, dt):  # pragma: no cover - compiled
    """The servo step, compiled: ``angle`` (B, n) in place under MN voltages (B, n, 2).

    No validation: :func:`servo_step_inplace` validates, and a hot loop that built its arrays
    once may call this directly (the arguments after ``voltage`` are
    ``decoder_arrays(params)`` and ``dt``). Returns the first flat index with a non-finite
    voltage (the servo is then left where it was), or -1.
    """
    for b in range(voltage.shape[0]):
        for j in range(voltage.shape[1]):
            if not (math.isfinite(voltage[b, j, 0]) and math.isfinite(voltage[b, j, 1])):
                return b * voltage.shape[1] + j
    for b in range(voltage.shape[0]):
        for j in range(voltage.shape[1]):
            target, speed = _mn_command(voltage[b, j, 0], voltage[b, j, 1], j, rest, angle_gain,
                                        speed_offset, speed_slope, lower, upper, range_mv)
            limit = speed * dt
            moved = angle[b, j] + min(max(target - angle[b, j], -limit), limit)
            angle[b, j] = min(max(moved, lower[j]), upper[j])
    return -1


def servo_state(
    params: ServoDecoderParams,
    angle_rad: npt.ArrayLike | None = None,
    batch_size: int | None = None,
) -> np.ndarray:
    """Initial servo angles (default: the rest angles).

    Args:
        params: Decoder parameters.
        angle_rad: Angles broadcast to (n_joints,) or (batch_size, n_joints), within the limits.
        batch_size: If given, that many independent copies (leading axis).

    Returns:
        Float64 array (n_joints,) or (batch_size, n_joints).

    Raises:
        ValueError: On a bad ``batch_size``, shape or angles outside the limits.
    """
    shape = (*_batch_shape("batch_size", batch_size), params.n_joints)
    value = params.rest_angle_rad if angle_rad is None else angle_rad
    angle = _broadcast("angle_rad", value, shape)
    _check_within("angle_rad", angle, params.lower_limit_rad, params.upper_limit_rad)
    return angle


def servo_step_inplace(
    params: ServoDecoderParams, angle_rad: np.ndarray, voltage_mv: npt.ArrayLike, dt: float
) -> None:
    """Move each servo towards its commanded angle at most at its commanded speed, in place.

    Args:
        params: Decoder parameters.
        angle_rad: Writable float64 array (..., n_joints) of servo angles.
        voltage_mv: MN voltages of this step, (..., n_joints, 2), broadcastable to the angles.
        dt: Step, seconds.

    Raises:
        ValueError: On a bad ``dt``, layout or shape, or non-finite voltages.
    """
    angle = writable_array("angle_rad", angle_rad, np.float64)
    if angle.ndim == 0 or angle.shape[-1] != params.n_joints:
        raise ValueError(f"angle_rad: expected shape (..., {params.n_joints}), got {angle.shape}")
    dt = positive_float("dt", dt, unit="s")
    voltage = float_array("voltage_mv", voltage_mv)
    n = params.n_joints
    if voltage.shape[-2:] != (n, 2):
        raise ValueError(f"voltage_mv: expected shape (..., {n}, 2), got {voltage.shape}")
    if not broadcasts_to(voltage.shape[:-1], angle.shape):
        raise ValueError(
            f"voltage_mv: expected a shape broadcastable to {(*angle.shape, 2)}, got "
            f"{voltage.shape}"
        )
    pairs = np.ascontiguousarray(np.broadcast_to(voltage, (*angle.shape, 2))).reshape(-1, n, 2)
    if servo_core(angle.reshape(-1, n), pairs, *decoder_arrays(params), dt) >= 0:
        raise ValueError(f"voltage_mv: expected finite values, got {voltage_mv!r}")


def servo_step(
    params: ServoDecoderParams, angle_rad: npt.ArrayLike, voltage_mv: npt.ArrayLike, dt: float
) -> np.ndarray:
    """Return the servo angles one step later (pure).

    Args:
        params: Decoder parameters.
        angle_rad: Servo angles, (..., n_joints).
        voltage_mv: MN voltages of this step, (..., n_joints, 2).
        dt: Step, seconds.

    Returns:
        New angles of the shape of ``angle_rad``.

    Raises:
        ValueError: On bad arguments.
    """
    angle = np.array(float_array("angle_rad", angle_rad), dtype=np.float64, order="C")
    if not np.isfinite(angle).all():
        raise ValueError(f"angle_rad: expected finite values, got {angle_rad!r}")
    servo_step_inplace(params, angle, voltage_mv, dt)
    return angle
