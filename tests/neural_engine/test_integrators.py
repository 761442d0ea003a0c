"""The shared integrator layer: Euler and RK4 against the exact solution of a linear ODE, the
two RK4 slope sums, and the SNS, Arena and Matsuoka models stepping through it.

For ``dx/dt = A x`` one Euler step is ``(I + hA) x`` and one classical RK4 step is exactly the
degree-4 Taylor polynomial of ``exp(hA)`` applied to ``x``; their local errors against
``exp(hA) x`` fall as ``h**2`` and ``h**5``.
"""

from __future__ import annotations

import ast
import inspect
import math

import numba
import numpy as np
import pytest

from locomotor.control.gaits import Gait, hexapod_tree
from locomotor.neural import arena, matsuoka, sns
from locomotor.neural import integrators as it
from locomotor.neural.integrators import EULER_CODE, RK4_CODE, Integrator, StageSum
from locomotor.neural.validation import IntegrationDiverged

# A damped rotation of (x0, x1) driving a slower third component (one block of two and one of
# one, so that the routines are seen to treat every block alike).
A = np.array([[-0.3, -2.0, 0.0], [2.0, -0.3, 0.0], [0.5, 0.0, -1.0]])


@numba.njit
def _linear_rhs(state, args, out):  # pragma: no cover - compiled
    """``d(x, z)/dt = A (x, z)`` for the blocks ``x = state[0]`` (2,) and ``z = state[1]`` (1,)."""
    a = args[0]
    x, z = state
    for i in range(3):
        total = 0.0
        for j in range(3):
            total += a[i, j] * (x[j] if j < 2 else z[0])
        if i < 2:
            out[0][i] = total
        else:
            out[1][0] = total


@numba.njit
def _scripted_rhs(state, args, out):  # pragma: no cover - compiled
    """Return the next row of ``args[0]`` on each call, whatever the state (``args[1]`` counts)."""
    slopes, calls = args
    for i in range(out[0].size):
        out[0][i] = slopes[calls[0], i]
    calls[0] += 1


@numba.njit
def _integrate(rhs, method, stage_sum, x, args, dt, n_steps, every, rows, work):  # pragma: no cover
    """The shared :func:`integrate_copy` (inlined into compiled callers), callable from Python."""
    return it.integrate_copy(rhs, method, stage_sum, x, args, dt, n_steps, every, rows, work)


def _shared_steps(rhs, method, stage_sum, x, args, dt, n_steps, rows, work) -> int:
    """``n_steps`` unrecorded steps of the shared routine."""
    # Plain ints: an IntEnum member would be typed apart, and compiled once more.
    method, stage_sum = int(method), int(stage_sum)
    return _integrate(rhs, method, stage_sum, x, args, dt, n_steps, n_steps + 1, rows, work)


def _blocks(*arrays: np.ndarray) -> tuple[np.ndarray, ...]:
    return tuple(np.array(a, dtype=np.float64) for a in arrays)


def _scratch(like: tuple[np.ndarray, ...]) -> tuple:
    """RK4's ``(slope, point, acc, pair)`` and empty recording rows shaped like ``like``."""
    work = tuple(tuple(np.empty_like(a) for a in like) for _ in range(4))
    rows = tuple(np.empty((0, a.size)) for a in like)
    return work, rows


def _step_linear(method: int, stage_sum: int, h: float, x0: np.ndarray) -> np.ndarray:
    state = _blocks(x0[:2], x0[2:])
    work, rows = _scratch(state)
    status = _shared_steps(_linear_rhs, method, stage_sum, state, (A,), h, 1, rows, work)
    assert status == -1
    return np.array([*state[0], state[1][0]])


def _taylor(h: float, x0: np.ndarray, degree: int) -> np.ndarray:
    """``sum_{m <= degree} (hA)^m / m! x0``."""
    term, total = x0.copy(), x0.copy()
    for m in range(1, degree + 1):
        term = h * (A @ term) / m
        total = total + term
    return total


X0 = np.array([1.0, -0.5, 0.25])


@pytest.mark.parametrize("stage_sum", list(StageSum), ids=lambda s: s.name.lower())
def test_rk4_step_of_a_linear_ode_is_the_degree_4_taylor_polynomial(stage_sum):
    for h in (0.4, 0.1, 0.01):
        np.testing.assert_allclose(
            _step_linear(RK4_CODE, stage_sum, h, X0), _taylor(h, X0, 4), rtol=1e-14, atol=1e-15
        )


def test_euler_step_of_a_linear_ode_is_i_plus_h_a():
    for h in (0.4, 0.01):
        np.testing.assert_allclose(
            _step_linear(EULER_CODE, StageSum.RUNNING, h, X0), X0 + h * (A @ X0), rtol=1e-15
        )


@pytest.mark.parametrize(("method", "order"), [(EULER_CODE, 1), (RK4_CODE, 4)])
def test_local_error_against_the_matrix_exponential_falls_as_h_to_order_plus_one(method, order):
    errors = [
        np.linalg.norm(_step_linear(method, StageSum.PAIRED, h, X0) - _taylor(h, X0, 30))
        for h in (0.08, 0.04)
    ]
    assert math.log2(errors[0] / errors[1]) == pytest.approx(order + 1, abs=0.15)


def test_the_two_slope_sums_are_the_orders_they_name():
    # k1 = 1, k2 = k3 = 2**-54, k4 = 0, dt = 6 (dt / 6 = 1). Running: 1 + 2**-53 rounds to 1
    # (a tie, to even), twice. Paired: 2 (k2 + k3) = 2**-52 survives the addition to 1. No
    # single order gives both, which is why the order is part of the method.
    slopes = np.array([[1.0], [2.0**-54], [2.0**-54], [0.0]])
    results = {}
    for stage_sum in StageSum:
        state = _blocks([0.0])
        work, rows = _scratch(state)
        calls = np.zeros(1, np.int64)
        _shared_steps(
            _scripted_rhs, RK4_CODE, stage_sum, state, (slopes, calls), 6.0, 1, rows, work
        )
        assert calls[0] == 4
        results[stage_sum] = state[0][0]
    assert results[StageSum.RUNNING] == 1.0
    assert results[StageSum.PAIRED] == 1.0 + 2.0**-52


def test_integrate_copy_records_every_kth_state_and_reports_where_it_diverged():
    work, unrecorded = _scratch(_blocks([0.0]))
    calls = np.zeros(1, np.int64)
    state, rows = _blocks([1.0]), (np.full((3, 1), -1.0),)
    slopes = np.full((8, 1), 1e300)  # x grows by 1e300 dt per step
    assert (
        _integrate(_scripted_rhs, EULER_CODE, 0, state, (slopes, calls), 1.0, 5, 2, rows, work)
        == -1
    )
    assert rows[0][:, 0].tolist() == [1.0, 2e300, 4e300]  # rows 0, 2 and 4 steps
    huge = np.full((8, 1), 1e308)
    calls[0] = 0
    status = _shared_steps(
        _scripted_rhs, EULER_CODE, 0, _blocks([1e308]), (huge, calls), 1.0, 5, unrecorded, work
    )
    assert status == 1  # inf after the first step
    message = r"^state: expected the integration to stay finite, got NaN or inf after 1 step\(s\)"
    with pytest.raises(IntegrationDiverged, match=message):
        it.raise_non_finite(status)
    calls[0] = 0
    not_finite = _blocks([np.nan])
    assert (
        _shared_steps(
            _scripted_rhs, EULER_CODE, 0, not_finite, (huge, calls), 1.0, 5, unrecorded, work
        )
        == 0
    )
    assert calls[0] == 0  # not a single step taken
    with pytest.raises(ValueError, match="^x: expected finite values, got NaN or inf$") as caught:
        it.raise_non_finite(0, "x")
    assert not isinstance(caught.value, IntegrationDiverged)


def test_integrator_codes_accept_members_and_strings_and_name_the_field_otherwise():
    assert (
        it.integrator_code("method", Integrator.RK4) == it.integrator_code("m", "rk4") == RK4_CODE
    )
    assert it.integrator_code("method", "euler") == Integrator.EULER.code == EULER_CODE
    for bad in ("rk2", 1, None, ["rk4"]):
        with pytest.raises(ValueError, match=r"^integrator: expected one of \['euler', 'rk4'\]"):
            it.integrator_code("integrator", bad)


# --------------------------------------------------------------------------------------------
# The three models step through the shared routines
# --------------------------------------------------------------------------------------------


def _sns_network() -> sns.SNSNetwork:
    rng = np.random.default_rng(2)
    n = 12
    neurons = sns.SNSParams(
        g_nap=np.where(np.arange(n) % 3 == 0, 1.5, 0.0), bias=rng.uniform(0, 4, n)
    )
    return sns.sns_network(
        neurons,
        rng.integers(0, n, 40),
        rng.integers(0, n, 40),
        rng.uniform(0, 0.4, 40),
        rng.choice([-40.0, 134.0], 40),
    )


@pytest.mark.parametrize("method", list(Integrator))
def test_sns_step_is_the_shared_routine_over_its_right_hand_side(method):
    network = _sns_network()
    rng = np.random.default_rng(3)
    u0 = rng.uniform(-5.0, 25.0, network.n_neurons)
    current = rng.uniform(0.0, 15.0, network.n_neurons)
    dt, n_steps = 0.5, 40
    state = sns.initial_state(network, u=u0)
    expected = state.copy()
    sns.step_inplace(network, expected, current, dt, method, n_steps=n_steps)
    rhs = sns._toolbox_derivatives if method == Integrator.EULER else sns._derivatives
    blocks = (state.u, state.h)
    work, rows = _scratch(blocks)
    args = (current, network._kernel_args, dt)
    stage_sum = StageSum.RUNNING  # the SNS's order
    assert _shared_steps(rhs, method.code, stage_sum, blocks, args, dt, n_steps, rows, work) == -1
    assert state.u.tobytes() == expected.u.tobytes() and state.h.tobytes() == expected.h.tobytes()
    assert not np.array_equal(state.u, u0)


def _arena_network() -> arena.ArenaNetworkParams:
    edges, theta = hexapod_tree(Gait.TRIPOD)
    return arena.ArenaNetworkParams(6, edges, theta, period_s=0.5)


@pytest.mark.parametrize("method", list(Integrator))
def test_arena_step_is_the_shared_routine_over_its_right_hand_side(method):
    params = _arena_network()
    x0 = arena.random_state(6, np.random.default_rng(4))
    expected = arena.advance(params, x0, 0.002, 50, method)
    state = (x0.copy().reshape(-1),)
    work, rows = _scratch(state)
    status = _shared_steps(
        arena._rhs, method.code, StageSum.PAIRED, state, params._kernel_args, 0.002, 50, rows, work
    )
    assert status == -1 and state[0].tobytes() == expected.tobytes()


@pytest.mark.parametrize("method", list(Integrator))
def test_matsuoka_step_is_the_shared_routine_over_its_right_hand_side(method):
    params = matsuoka.leg_generators(2, leg_input_weights=[[1.0], [-0.5]])
    x0 = matsuoka.random_state(params, np.random.default_rng(5))
    inputs = np.array([0.3, -0.2])
    expected = matsuoka.advance(params, x0, inputs, 0.002, 50, method)
    drive = matsuoka._drive(params, inputs, 1)[0]
    state = (x0.copy().reshape(-1),)
    work, rows = _scratch(state)
    args = (drive, *params._kernel_args, np.empty(params.n_units))
    status = _shared_steps(
        matsuoka._rhs, method.code, StageSum.PAIRED, state, args, 0.002, 50, rows, work
    )
    assert status == -1 and state[0].tobytes() == expected.tobytes()


@pytest.mark.parametrize("module", [sns, arena, matsuoka])
def test_no_model_keeps_a_stepping_routine_of_its_own(module):
    tree = ast.parse(inspect.getsource(module))
    # RK4's 1/6 weight, written as "/ 6.0" or "/ 6", appears only in the shared routine.
    sixths = [
        node.lineno
        for node in ast.walk(tree)
        if isinstance(node, ast.BinOp)
        and isinstance(node.op, ast.Div)
        and isinstance(node.right, ast.Constant)
        and node.right.value == 6
    ]
    assert sixths == [], f"{module.__name__} divides by 6 at lines {sixths}"
    imported = {
        alias.name
        for node in ast.walk(tree)
        if isinstance(node, ast.ImportFrom) and node.module == "locomotor.neural.integrators"
        for alias in node.names
    }
    assert imported & {"euler_step", "rk4_step", "integrate_copy"}
