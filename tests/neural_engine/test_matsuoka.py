"""Matsuoka oscillator: Matsuoka's (1985) oscillation conditions, anti-phase, time and amplitude
scaling, RK4 order, batches, the in-place variant and validation.

Default generator: tau = 0.05 s, T = 0.6 s, b = 2.5, w = 2, u = 1, so the oscillation interval
is 1 + tau/T = 1.083 < w < 1 + b = 3.5; its period is about 1.13 s.
"""

from __future__ import annotations

import numpy as np
import pytest

from locomotor.neural import matsuoka as m
from locomotor.neural.validation import IntegrationDiverged

DT = 1e-3


def crossings(signal, dt, upward=True):
    """Linearly interpolated times where ``signal`` crosses 0 (upward or downward)."""
    before, after = signal[:-1], signal[1:]
    hit = (before < 0.0) & (after >= 0.0) if upward else (before > 0.0) & (after <= 0.0)
    k = np.flatnonzero(hit)
    return (k + before[k] / (before[k] - after[k])) * dt


def run(params, duration_s=30.0, x0=(0.1, 0.0), dt=DT, **kw):
    state = m.initial_state(params, x=np.resize(np.asarray(x0, float), params.n_units))
    return m.simulate(params, state, dt, int(round(duration_s / dt)), **kw)


def limit_cycle(params, settle_s=15.0, duration_s=30.0, dt=DT):
    """Late part of the trajectory, its period (from x0 - x1) and the crossing times."""
    trajectory = run(params, duration_s, dt=dt)
    late = trajectory[int(settle_s / dt) :]
    difference = late[:, 0, m.X] - late[:, 1, m.X]
    times = crossings(difference, dt)
    period = float(np.mean(np.diff(times))) if times.size >= 3 else np.inf
    return late, period, times


def oscillates(params):
    late, _, times = limit_cycle(params)
    return np.ptp(late[:, 0, m.X] - late[:, 1, m.X]) > 0.05 and times.size >= 3


# --------------------------------------------------------------------------------------------
# Oscillation conditions
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("b", "adaptation_tau_s", "w"),
    [
        (2.5, 0.6, 1.2),
        (2.5, 0.6, 2.0),
        (2.5, 0.6, 3.3),
        (1.0, 0.3, 1.35),
        (1.0, 0.3, 1.85),
    ],
)
def test_two_unit_generator_oscillates_inside_matsuoka_interval(b, adaptation_tau_s, w):
    assert m.oscillation_condition(w, b, 0.05, adaptation_tau_s)
    params = m.two_unit_generator(w=w, b=b, adaptation_tau_s=adaptation_tau_s)
    late, period, times = limit_cycle(params)
    assert np.isfinite(period) and times.size >= 3
    # a sustained, not a decaying, oscillation: the last two cycles have the same amplitude
    x0 = late[:, 0, m.X]
    assert np.ptp(x0) > 0.2
    cycle = int(round(period / DT))
    assert abs(np.ptp(x0[-cycle:]) - np.ptp(x0[-2 * cycle : -cycle])) < 1e-3 * np.ptp(x0)


def test_anti_phase_on_the_limit_cycle():
    late, period, _ = limit_cycle(m.two_unit_generator())
    y = m.firing_rate(late)
    # unit 1 is unit 0 half a period later
    half = period / 2
    t = np.arange(late.shape[0]) * DT
    inside = t < t[-1] - half
    shifted = np.interp(t[inside] + half, t, y[:, 0])
    assert np.max(np.abs(y[inside, 1] - shifted)) < 2e-3 * np.ptp(y[:, 0])
    # and the bursts alternate: both units are active only around the switches
    assert np.mean(np.minimum(y[:, 0], y[:, 1]) > 0.0) < 0.25
    assert np.corrcoef(y[:, 0], y[:, 1])[0, 1] < -0.8


def test_small_inhibition_settles_at_the_symmetric_equilibrium():
    # w = 1 < 1 + tau/T = 1.083: the symmetric equilibrium is stable
    w, b, u = 1.0, 2.5, 1.0
    assert not m.oscillation_condition(w, b, 0.05, 0.6)
    trajectory = run(m.two_unit_generator(w=w, b=b, tonic=u))
    expected = u / (1.0 + w + b)
    np.testing.assert_allclose(trajectory[-1], expected, atol=1e-6)


def test_strong_inhibition_gives_winner_take_all():
    # w = 4 > 1 + b = 3.5: one unit on at x = u / (1 + b), the other silenced
    w, b, u = 4.0, 2.5, 1.0
    assert not m.oscillation_condition(w, b, 0.05, 0.6)
    final = run(m.two_unit_generator(w=w, b=b, tonic=u))[-1]
    winner = u / (1.0 + b)
    np.testing.assert_allclose(final[0], [winner, winner], atol=1e-6)
    np.testing.assert_allclose(final[1], [u - w * winner, 0.0], atol=1e-6)


def test_no_oscillation_when_the_interval_is_empty():
    # b = 0.05 < tau/T: no w satisfies 1 + tau/T < w < 1 + b
    for w in (0.8, 1.05, 1.1, 1.5):
        assert not m.oscillation_condition(w, 0.05, 0.05, 0.6)
        assert not oscillates(m.two_unit_generator(w=w, b=0.05))


def test_condition_predicts_simulation_on_a_grid():
    for w in (0.5, 1.0, 1.06, 1.3, 2.5, 3.4, 3.6, 6.0):
        params = m.two_unit_generator(w=w)
        assert oscillates(params) == m.oscillation_condition(w, 2.5, 0.05, 0.6), w


# --------------------------------------------------------------------------------------------
# Scaling laws
# --------------------------------------------------------------------------------------------


def test_period_scales_as_one_over_tau_f():
    _, reference, _ = limit_cycle(m.two_unit_generator(tau_f=1.0), dt=5e-4)
    for tau_f in (0.5, 2.0, 3.0):
        _, period, _ = limit_cycle(
            m.two_unit_generator(tau_f=tau_f),
            settle_s=15.0 / tau_f,
            duration_s=30.0 / tau_f,
            dt=5e-4,
        )
        assert period * tau_f == pytest.approx(reference, rel=1e-3)
    assert 0.9 < reference < 1.4


def test_amplitude_scales_linearly_with_tonic_drive():
    late, reference_period, _ = limit_cycle(m.two_unit_generator(tonic=1.0))
    reference = np.ptp(late[:, :, m.X], axis=0)
    for u in (0.3, 2.0, 7.5):
        late, period, _ = limit_cycle(m.two_unit_generator(tonic=u))
        np.testing.assert_allclose(np.ptp(late[:, :, m.X], axis=0), u * reference, rtol=2e-3)
        assert period == pytest.approx(reference_period, rel=1e-3)


# --------------------------------------------------------------------------------------------
# Integration
# --------------------------------------------------------------------------------------------


def test_rk4_is_fourth_order_between_kinks():
    """y = max(x, 0) has a kink, so the order is measured on a stretch with no x crossing 0.

    Over steps where some x crosses 0 the local error is only O(dt**2); see the module notes.
    """
    params = m.two_unit_generator()
    fine_dt = 1e-4
    trajectory = run(params, 3.0, dt=fine_dt)
    x = trajectory[:, :, m.X]
    sign_change = np.flatnonzero((np.sign(x[1:]) != np.sign(x[:-1])).any(axis=1))
    sign_change = sign_change[sign_change > 10_000]  # on the limit cycle (t > 1 s)
    k = int(np.argmax(np.diff(sign_change)))
    start, stop = sign_change[k] + 50, sign_change[k + 1] - 50
    duration = (stop - start) * fine_dt
    assert duration > 0.2
    state = trajectory[start]
    reference = m.advance(params, state, None, duration / 6400, 6400)
    errors = [
        np.abs(m.advance(params, state, None, duration / n, n) - reference).max()
        for n in (20, 40, 80, 160)
    ]
    orders = np.log2(np.array(errors[:-1]) / np.array(errors[1:]))
    assert np.all((orders > 3.7) & (orders < 4.3)), orders
    # Euler is first order on the same stretch
    euler = [
        np.abs(m.advance(params, state, None, duration / n, n, "euler") - reference).max()
        for n in (400, 800)
    ]
    assert 0.8 < np.log2(euler[0] / euler[1]) < 1.2


def test_step_inplace_matches_step_and_simulate():
    params = m.two_unit_generator()
    state = m.random_state(params, np.random.default_rng(1), batch_size=3)
    original = state.copy()
    pure = m.step(params, state, None, DT)
    np.testing.assert_array_equal(state, original)  # step is pure
    m.step_inplace(params, state, None, DT)
    np.testing.assert_array_equal(state, pure)
    trajectory = m.simulate(params, original, DT, 10)
    np.testing.assert_array_equal(trajectory[1], pure)
    np.testing.assert_array_equal(trajectory[-1], m.advance(params, original, None, DT, 10))
    # any memory layout of the input state gives the same result
    fortran = np.asfortranarray(original[0])
    np.testing.assert_array_equal(m.advance(params, fortran, None, DT, 10), trajectory[-1, 0])
    np.testing.assert_array_equal(m.step(params, original[:, ::-1][:, ::-1], None, DT), pure)


def test_batch_copies_are_independent():
    params = m.two_unit_generator()
    batch = m.random_state(params, np.random.default_rng(2), batch_size=4)
    together = m.advance(params, batch, None, DT, 500)
    for k in range(4):
        np.testing.assert_array_equal(together[k], m.advance(params, batch[k], None, DT, 500))


def test_inputs_act_through_input_weights():
    # an excitatory input on unit 0 only, equivalent to raising its tonic drive
    params = m.two_unit_generator(input_weights=[[2.0], [0.0]])
    same = m.MatsuokaParams(weights=params.weights, tonic=[1.0 + 2.0 * 0.3, 1.0])
    state = m.initial_state(params, x=[0.1, 0.0])
    np.testing.assert_allclose(
        m.advance(params, state, [0.3], DT, 2000), m.advance(same, state, None, DT, 2000)
    )
    # per-copy inputs
    batch = np.stack([state, state])
    out = m.advance(params, batch, [[0.0], [0.3]], DT, 2000)
    np.testing.assert_allclose(out[0], m.advance(params, state, None, DT, 2000))
    np.testing.assert_allclose(out[1], m.advance(same, state, None, DT, 2000))


def test_leg_generators_oscillate_per_leg_and_couple():
    params = m.leg_generators(4, tau_f=[1.0, 1.0, 2.0, 2.0], leg_input_weights=[[1.0], [-1.0]])
    assert params.n_units == 8 and params.n_inputs == 4
    np.testing.assert_array_equal(params.input_weights[2:4, 1], [1.0, -1.0])
    assert not params.input_weights[2:4, [0, 2, 3]].any()
    late, _, _ = limit_cycle(params)
    _, single_period, _ = limit_cycle(m.two_unit_generator())
    output = m.pair_output(late)
    for leg, tau_f in enumerate([1.0, 1.0, 2.0, 2.0]):
        times = crossings(output[:, leg], DT)
        assert np.mean(np.diff(times)) * tau_f == pytest.approx(single_period, rel=5e-3)
    # uncoupled legs are independent copies of the two-unit generator
    alone = run(m.two_unit_generator(), 20.0)
    for coupling, leg_1_changes in ((None, False), ([[0.0, 0.0], [0.5, 0.0]], True)):
        legs = m.leg_generators(2, coupling=coupling)
        state = m.initial_state(legs, x=[0.1, 0.0, 0.0, 0.1])  # leg 1 mirrors leg 0
        trajectory = m.simulate(legs, state, DT, 20_000)
        np.testing.assert_allclose(trajectory[:, :2], alone, atol=1e-12)  # leg 0 unaffected
        mirror = np.abs(trajectory[:, 2:] - alone[:, ::-1]).max()
        assert (mirror > 1e-2) if leg_1_changes else (mirror < 1e-12)


# --------------------------------------------------------------------------------------------
# Validation
# --------------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"weights": [[0.0, 1.0]]}, "weights"),
        ({"weights": [[0.0, np.nan], [1.0, 0.0]]}, "weights"),
        ({"weights": np.zeros((2, 2)), "input_weights": np.zeros((3, 1))}, "input_weights"),
        ({"weights": np.zeros((2, 2)), "tau_s": 0.0}, "tau_s"),
        ({"weights": np.zeros((2, 2)), "adaptation_tau_s": -1.0}, "adaptation_tau_s"),
        ({"weights": np.zeros((2, 2)), "tau_f": [1.0, 0.0]}, "tau_f"),
        ({"weights": np.zeros((2, 2)), "b": -0.1}, "b"),
        ({"weights": np.zeros((2, 2)), "tonic": [1.0, 2.0, 3.0]}, "tonic"),
        ({"weights": np.zeros((2, 2)), "tonic": np.inf}, "tonic"),
    ],
)
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}: expected"):
        m.MatsuokaParams(**kwargs)


def test_bad_stepping_arguments_name_the_field():
    params = m.two_unit_generator()
    state = m.initial_state(params, x=[0.1, 0.0])
    with pytest.raises(ValueError, match=r"^dt: expected"):
        m.step(params, state, None, 0.0)
    with pytest.raises(ValueError, match=r"^integrator: expected"):
        m.step(params, state, None, DT, "rk45")
    with pytest.raises(ValueError, match=r"^state: expected shape"):
        m.step(params, np.zeros((3, 2)), None, DT)
    with pytest.raises(ValueError, match=r"^state: expected finite"):
        m.step(params, np.full((2, 2), np.nan), None, DT)
    with pytest.raises(ValueError, match=r"^inputs: expected shape"):
        m.step(params, state, [1.0], DT)
    with pytest.raises(ValueError, match=r"^state: expected a writable"):
        m.step_inplace(params, state.astype(np.float32), None, DT)
    with pytest.raises(ValueError, match=r"^n_steps: expected"):
        m.advance(params, state, None, DT, -1)
    with pytest.raises(ValueError, match=r"^rng: expected"):
        m.random_state(params, 42)
    with pytest.raises(ValueError, match=r"^coupling: expected a zero diagonal"):
        m.leg_generators(2, coupling=np.eye(2))
    with pytest.raises(ValueError, match=r"^w: expected"):
        m.oscillation_condition(np.nan, 2.5, 0.05, 0.6)
    with pytest.raises(IntegrationDiverged, match=r"^state: expected the integration to stay"):
        m.advance(m.two_unit_generator(tonic=1e300), state, None, 1.0, 50, "euler")
