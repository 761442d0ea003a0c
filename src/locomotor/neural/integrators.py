"""Explicit fixed-step integrators shared by the SNS, Arena and Matsuoka models.

The method is data: :class:`Integrator` names it (a :class:`enum.StrEnum`, so a member compares
and hashes equal to its plain string value: configuration files and command lines can say
``"rk4"`` and code can say ``Integrator.RK4`` interchangeably), and :func:`integrator_code`
turns a name into the integer code the compiled kernels switch on.

Each method has one compiled stepping routine over a right-hand side, :func:`euler_step` and
:func:`rk4_step`. They are numba functions inlined into the caller's kernel
(``inline="always"``), so a model's kernel is compiled and cached as one function with a
direct call to its right-hand side (no first-class function object, no indirect call).
numba's on-disk cache of such a kernel is keyed on the model's own source file only: after
an edit of this module, touch the model modules so that their kernels are compiled again.

The state is a tuple of 1-D float64 arrays (the *blocks*: ``(x,)`` for a single array, ``(u, h)``
for the SNS's voltage and inactivation; a model with an (n, 2) state hands over a flat (2n,) view,
made once per kernel call rather than in every stage: a numba reshape is a checked call, and a stage
of a small network is only a few dozen operations); every scratch argument is a tuple of arrays of
the same shapes. A right-hand side is a compiled function ``rhs(state, args, out)`` that writes
``d(state)/dt`` into the blocks of ``out`` and must not write ``state``; ``args`` is passed through
untouched (the model's parameter arrays, inputs held over the step and its own scratch).

RK4 sums its four slopes in one of two orders (:class:`StageSum`): both are the classical
weights (1, 2, 2, 1) / 6, but floating-point addition is not associative, so the order is
part of the method: each model keeps the order it has always used and with it its results,
bit for bit.

:func:`integrate_copy` runs a checked, optionally recorded sequence of steps of one copy, and
:func:`raise_non_finite` turns its status into the error that the Arena and Matsuoka models
raise (:class:`~locomotor.neural.validation.IntegrationDiverged` for a divergence).
"""

from __future__ import annotations

import math
from enum import IntEnum, StrEnum

import numba

from locomotor.neural.validation import IntegrationDiverged, one_of

__all__ = [
    "EULER_CODE",
    "RK4_CODE",
    "Integrator",
    "StageSum",
    "all_finite",
    "euler_step",
    "integrate_copy",
    "integrator_code",
    "raise_non_finite",
    "rk4_step",
]

EULER_CODE = 0
"""Kernel code of :attr:`Integrator.EULER`."""
RK4_CODE = 1
"""Kernel code of :attr:`Integrator.RK4`."""


class Integrator(StrEnum):
    """Explicit fixed-step integration strategy.

    Attributes:
        EULER: Forward Euler, first order, one right-hand-side evaluation per step.
        RK4: Classical fourth-order Runge-Kutta, four evaluations per step.
    """

    EULER = "euler"
    RK4 = "rk4"

    @property
    def order(self) -> int:
        """Global order of accuracy of the method (error ~ dt**order)."""
        return _ORDER[self]

    @property
    def code(self) -> int:
        """Integer code the compiled kernels switch on (:data:`EULER_CODE`, :data:`RK4_CODE`)."""
        return _CODE[self]


class StageSum(IntEnum):
    """Order in which :func:`rk4_step` sums its slopes ``k1 .. k4`` (same weights, other bits).

    Attributes:
        RUNNING: ``((k1 + 2 k2) + 2 k3) + k4``, a running sum as the slopes come (the SNS).
        PAIRED: ``(k1 + 2 (k2 + k3)) + k4``, the two midpoint slopes added first (the Arena
            and Matsuoka models).
    """

    RUNNING = 0
    PAIRED = 1


_ORDER: dict[str, int] = {"euler": 1, "rk4": 4}
_RUNNING = int(StageSum.RUNNING)  # plain ints: compile-time constants in the kernels
# A plain dict: a StrEnum member hashes and compares like its value, so one lookup accepts
# both ``Integrator.RK4`` and ``"rk4"`` in tens of ns (the closed-loop hot path).
_CODE: dict[str, int] = {Integrator.EULER: EULER_CODE, Integrator.RK4: RK4_CODE}


def integrator_code(name: str, value: object) -> int:
    """Kernel code of the integrator ``value`` (an :class:`Integrator` or its string value).

    Args:
        name: Field name for the message (``"method"``, ``"integrator"``).
        value: The integrator.

    Returns:
        :data:`EULER_CODE` or :data:`RK4_CODE`.

    Raises:
        ValueError: Naming ``name``, the value and the accepted values.
    """
    code = _CODE.get(value, -1) if isinstance(value, str) else -1
    return code if code >= 0 else one_of(name, _CODE, value)


def raise_non_finite(status: int, name: str = "state") -> None:
    """Raise the error of a :func:`integrate_copy` status >= 0.

    Args:
        status: 0 when the state was not finite to begin with, else the number of steps after
            which it became non-finite.
        name: Name of the state in the message.

    Raises:
        ValueError: For a state that was not finite to begin with.
        IntegrationDiverged: For a state that became non-finite (a ValueError too).
    """
    if status == 0:
        raise ValueError(f"{name}: expected finite values, got NaN or inf")
    raise IntegrationDiverged(
        f"{name}: expected the integration to stay finite, got NaN or inf after "
        f"{status} step(s) (dt too large?)"
    )


# --------------------------------------------------------------------------------------------
# Compiled building blocks. Every loop is element by element over the (1-D) blocks, so an
# output may be one of the inputs.
# --------------------------------------------------------------------------------------------


@numba.njit(inline="always")
def _axpy(x, a, k, out):  # pragma: no cover - compiled
    """``out = x + a * k`` block by block."""
    for j in range(len(x)):
        xj, kj, oj = x[j], k[j], out[j]
        for i in range(xj.size):
            oj[i] = xj[i] + a * kj[i]


@numba.njit(inline="always")
def _first_stage(x, half, k, point, acc):  # pragma: no cover - compiled
    """After ``k1``: ``acc = k1`` and the midpoint ``point = x + half * k1``."""
    for j in range(len(x)):
        xj, kj, pj, aj = x[j], k[j], point[j], acc[j]
        for i in range(xj.size):
            aj[i] = kj[i]
            pj[i] = xj[i] + half * kj[i]


@numba.njit(inline="always")
def _middle_stage(x, to, k, point, acc, pair, stage_sum, first):  # pragma: no cover
    """After ``k2`` (``first``) or ``k3``: add it to the sum, ``point = x + to * k``."""
    for j in range(len(x)):
        xj, kj, pj = x[j], k[j], point[j]
        # One branch per block, outside the element loops, so that they stay branch-free.
        if stage_sum == _RUNNING:
            aj = acc[j]
            for i in range(xj.size):
                aj[i] += 2.0 * kj[i]
                pj[i] = xj[i] + to * kj[i]
        else:
            qj = pair[j]
            for i in range(xj.size):
                qj[i] = kj[i] if first else qj[i] + kj[i]
                pj[i] = xj[i] + to * kj[i]


@numba.njit(inline="always")
def _last_stage(x, sixth, k, acc, pair, stage_sum):  # pragma: no cover - compiled
    """After ``k4``: ``x += sixth * (sum of the weighted slopes)`` in ``stage_sum`` order."""
    for j in range(len(x)):
        xj, kj, aj = x[j], k[j], acc[j]
        if stage_sum == _RUNNING:
            for i in range(xj.size):
                xj[i] = xj[i] + sixth * (aj[i] + kj[i])
        else:
            qj = pair[j]
            for i in range(xj.size):
                xj[i] = xj[i] + sixth * (aj[i] + 2.0 * qj[i] + kj[i])


# --------------------------------------------------------------------------------------------
# Stepping routines
# --------------------------------------------------------------------------------------------


@numba.njit(inline="always")
def euler_step(rhs, x, args, dt, slope):  # pragma: no cover - compiled
    """One forward Euler step in place: ``x <- x + dt * rhs(x)``.

    Args:
        rhs: Compiled right-hand side ``rhs(state, args, out)``.
        x: State blocks, updated in place.
        args: Passed to ``rhs``.
        dt: Step.
        slope: Scratch blocks shaped like ``x`` (they hold ``rhs(x)`` afterwards).
    """
    rhs(x, args, slope)
    _axpy(x, dt, slope, x)


@numba.njit(inline="always")
def rk4_step(rhs, x, args, dt, work, stage_sum):  # pragma: no cover - compiled
    """One classical fourth-order Runge-Kutta step in place, ``args`` held over the step.

    Stages at ``x``, ``x + dt/2 k1``, ``x + dt/2 k2`` and ``x + dt k3``; then
    ``x <- x + dt/6 (k1 + 2 k2 + 2 k3 + k4)``, summed in ``stage_sum`` order.

    Args:
        rhs: Compiled right-hand side ``rhs(state, args, out)``.
        x: State blocks, updated in place (only after the last stage).
        args: Passed to ``rhs``.
        dt: Step.
        work: ``(slope, point, acc, pair)``, scratch blocks shaped like ``x``; ``pair`` is
            not used by :attr:`StageSum.RUNNING` (it may be ``acc`` then).
        stage_sum: A :class:`StageSum` value.
    """
    slope, point, acc, pair = work
    half = 0.5 * dt
    rhs(x, args, slope)  # k1 at the start point
    _first_stage(x, half, slope, point, acc)
    # The derivative pass must finish before point is rewritten from its slope.
    rhs(point, args, slope)  # k2 at the first midpoint
    _middle_stage(x, half, slope, point, acc, pair, stage_sum, True)
    rhs(point, args, slope)  # k3 at the second midpoint
    _middle_stage(x, dt, slope, point, acc, pair, stage_sum, False)
    rhs(point, args, slope)  # k4 at the end point
    _last_stage(x, dt / 6.0, slope, acc, pair, stage_sum)


@numba.njit(inline="always")
def all_finite(x):  # pragma: no cover - compiled
    """Whether every entry of every block of ``x`` is finite."""
    for j in range(len(x)):
        xj = x[j]
        for i in range(xj.size):
            if not math.isfinite(xj[i]):
                return False
    return True


@numba.njit(inline="always")
def integrate_copy(
    rhs, method, stage_sum, x, args, dt, n_steps, record_every, rows, work
):  # pragma: no cover - compiled
    """``n_steps`` checked steps of one copy in place, every ``record_every``-th recorded.

    Args:
        rhs: Compiled right-hand side ``rhs(state, args, out)``.
        method: :data:`EULER_CODE` or :data:`RK4_CODE`.
        stage_sum: RK4's :class:`StageSum`.
        x: State blocks, updated in place.
        args: Passed to ``rhs``.
        dt: Step.
        n_steps: Number of steps, >= 0.
        record_every: Record after every ``record_every``-th step (> ``n_steps``: never).
        rows: Per block, an array ``(n_rows, *block.shape)``: row 0 gets the initial state,
            row ``r`` the state after ``r * record_every`` steps; with 0 rows (and
            ``record_every > n_steps``) nothing is recorded.
        work: RK4's scratch (:func:`rk4_step`); Euler uses its first entry.

    Returns:
        -1 on success, else the number of steps after which the state was non-finite (0: it
        was not finite to begin with; then nothing is written).
    """
    if not all_finite(x):
        return 0
    if rows[0].shape[0] > 0:
        for j in range(len(x)):
            rows[j][0] = x[j]
    row = 1
    for s in range(n_steps):
        if method == EULER_CODE:
            euler_step(rhs, x, args, dt, work[0])
        else:
            rk4_step(rhs, x, args, dt, work, stage_sum)
        if not all_finite(x):
            return s + 1
        if (s + 1) % record_every == 0:
            for j in range(len(x)):
                rows[j][row] = x[j]
            row += 1
    return -1
