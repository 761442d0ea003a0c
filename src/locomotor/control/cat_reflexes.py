"""The cat's legs' phases, PF neurons and motor neurons, one control step in one kernel.

:func:`motor_table` resolves the muscles of a body (``{leg}_{type}``, types of
:data:`~locomotor.control.cat_params.FORE_MUSCLES` and
:data:`~locomotor.control.cat_params.HIND_MUSCLES`) once into the arrays of a
:class:`MotorTable`: per muscle its leg, the PF neuron it reads, the form of its swing
equation (eqs. 10-19, see :class:`~locomotor.control.cat_params.CatMotorParams`) and its
gains. :func:`reflex_step` then does a control step of every leg:

1. the rhythm generators (:func:`~locomotor.neural.matsuoka.advance_kernel`, one RK4 step);
2. the phase: a stance ends when the leg's flexor half-centre outfires its extensor, the
   stance has lasted ``min_stance_s``, the leg's neighbours (the other leg of its girdle
   and the other of its side; with ``lone_swing``, every other leg) stand and its own load
   has fallen to ``max_liftoff_load`` (the gate is our addition: the paper's coupled
   generators, tuned by its GA, keep the legs apart; the gate keeps two neighbours from
   lifting together while they are tuned). A swing ends when the hip (shoulder) is
   protracted by its girdle's ``touchdown_rad`` (hip position), or, once it has lasted
   ``min_swing_s``, when the foot lands (its load, having fallen below ``load_threshold``
   in this swing, reaches it again: ground force) with the hip protracted by at least
   its girdle's ``landing_rad``: the swing-to-stance rule of the paper's section V (the
   fore legs' angles are the shoulder's, the hind legs' the hip's: each leg has its own
   row of ``swing_end``); and at the latest
   after ``max_swing_s`` (ours: a foot that neither lands nor reaches its protraction
   would otherwise hang in the air while the body tips over it);
3. the PF state (eq. 9): reset at a swing's start, advanced by ``dt / swing_s`` each step,
   and the eight PF outputs of eq. 8;
4. every muscle's excitation, about the body's standing excitation (the tones are offsets
   from it): its swing equation in a swing, its stance reflex in a
   stance, clipped to [0, 1].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np

from locomotor.control.cat_params import (
    FORE_MUSCLES,
    HIND_MUSCLES,
    PF_NEURONS,
    CatMotorParams,
    CatPatternParams,
)
from locomotor.neural.matsuoka import advance_kernel
from locomotor.neural.pattern_formation import pf_output

Y_PLAIN, Y_COMPLEMENT, Y_NONE = 0, 1, 2
"""How a swing equation reads its PF output: ``Y``, ``1 - Y``, or not at all."""

# Per muscle type: (PF neuron read, sign of its Y term, form, stretch term: 0 none,
# 1 plain, 2 gated by Y, CT offset slot l_CT,k - 1 or -1, constant's field and sign).
_SWING: dict[str, tuple[str, float, int, int, int, str | None, float]] = {
    "BFA": ("IP", -1.0, Y_PLAIN, 1, 0, None, 0.0),        # eq. 10
    "IP": ("IP", 1.0, Y_PLAIN, 1, 1, None, 0.0),          # eq. 11
    "VA": ("IP", -1.0, Y_PLAIN, 0, -1, "c_VA", 1.0),      # eq. 12
    "BFP": ("BFP", 1.0, Y_PLAIN, 0, -1, "c_BFP", -1.0),   # eq. 13 (+ gf_BFP F)
    "SF": ("SF", 1.0, Y_PLAIN, 1, 2, None, 0.0),          # eq. 14
    "SE": ("SE", -1.0, Y_PLAIN, 1, 3, None, 0.0),         # eq. 15
    "EE": ("EE", -1.0, Y_PLAIN, 2, 4, None, 0.0),         # eq. 16
    "EF": ("EF", -1.0, Y_COMPLEMENT, 2, 5, None, 0.0),    # eq. 17
    "WE": ("WE", 1.0, Y_PLAIN, 0, -1, None, 0.0),         # eq. 18
    "WF": ("WF", 1.0, Y_COMPLEMENT, 0, -1, None, 0.0),    # eq. 19
    "TA": ("BFP", 1.0, Y_PLAIN, 0, -1, None, 0.0),        # ours: flexes with the knee
    "SOL": ("BFP", -1.0, Y_PLAIN, 0, -1, None, 0.0),      # ours: its antagonist
}

PAPER_STEP_S = 0.005
"""The paper's control step (1000 steps in 5 s): the unit its eq. 21 sums excitations in."""

N_CT = 6
"""CT offsets per leg: l_CT,1..2 (hindlimb, BFA and IP) and l_CT,3..6 (forelimb, SF to EF)."""


@dataclass(frozen=True)
class MotorTable:
    """A body's muscles as the kernel reads them, one entry per muscle in command order.

    Attributes:
        leg: The muscle's leg.
        pf: The PF neuron its swing equation reads (index in ``PF_NEURONS``).
        form: ``Y_PLAIN``, ``Y_COMPLEMENT`` or ``Y_NONE``.
        gy: Signed gain of its Y term.
        stretch: 0 no stretch term, 1 plain, 2 gated by Y.
        gl: Stretch gain.
        loff: Stretch offset ``l_off`` (l_CE / L0).
        ct: Its CT offset's slot (``l_CT,k`` is slot ``k - 1``), -1 for none.
        s0: Swing tone ``S_0``.
        constant: The swing equation's constant (``c_VA``, ``-c_BFP``), else 0.
        gf: Swing force gain (``gf_BFP``), else 0.
        st: Stance tone.
        gfst: Stance force gain.
        is_extensor: Whether the muscle is an extensor (active in stance).
        supports: Whether the muscle holds its length in stance by a stretch reflex (it
            does not move the hip or shoulder).
    """

    leg: np.ndarray
    pf: np.ndarray
    form: np.ndarray
    gy: np.ndarray
    stretch: np.ndarray
    gl: np.ndarray
    loff: np.ndarray
    ct: np.ndarray
    s0: np.ndarray
    constant: np.ndarray
    gf: np.ndarray
    st: np.ndarray
    gfst: np.ndarray
    is_extensor: np.ndarray
    supports: np.ndarray


EXTENSORS = frozenset({"BFA", "VA", "BFP", "SOL", "SE", "EE", "WE"})
"""Muscle types active in stance (BFP extends the hip)."""

PROXIMAL = frozenset({"BFA", "IP", "BFP", "SF", "SE"})
"""Muscle types that move the hip or shoulder: in stance they propel, the others support
(only those hold their standing length by a stretch reflex)."""


def muscle_type(name: str, leg_names: tuple[str, ...]) -> tuple[int, str]:
    """The leg and type of muscle ``{leg}_{type}``.

    Raises:
        ValueError: The name is not a leg's name, ``_`` and a known muscle type.
    """
    leg, _, kind = name.partition("_")
    if leg not in leg_names or kind not in _SWING:
        raise ValueError(f"muscle {name!r}: expected {{leg}}_{{type}} with a leg of "
                         f"{', '.join(leg_names)} and a type of "
                         f"{', '.join(FORE_MUSCLES + HIND_MUSCLES)}")
    return leg_names.index(leg), kind


def motor_table(muscles: tuple[str, ...], leg_names: tuple[str, ...],
                motor: CatMotorParams) -> MotorTable:
    """Resolve ``muscles`` (command order) against ``leg_names`` with gains from ``motor``."""
    rows: dict[str, list] = {name: [] for name in MotorTable.__dataclass_fields__}
    for name in muscles:
        leg, kind = muscle_type(name, leg_names)
        neuron, sign, form, stretch, ct, constant, constant_sign = _SWING[kind]
        rows["leg"].append(leg)
        rows["pf"].append(PF_NEURONS.index(neuron))
        rows["form"].append(form)
        rows["gy"].append(sign * getattr(motor, f"gy_{kind}"))
        rows["stretch"].append(stretch)
        rows["gl"].append(getattr(motor, f"gl_{kind}", 0.0))
        rows["loff"].append(getattr(motor, f"loff_{kind}", 1.0))
        rows["ct"].append(ct)
        rows["s0"].append(getattr(motor, f"s0_{kind}"))
        rows["constant"].append(0.0 if constant is None
                                else constant_sign * getattr(motor, constant))
        rows["gf"].append(getattr(motor, f"gf_{kind}", 0.0))
        rows["st"].append(getattr(motor, f"st_{kind}"))
        rows["gfst"].append(getattr(motor, f"gfst_{kind}"))
        rows["is_extensor"].append(kind in EXTENSORS)
        rows["supports"].append(1.0 if kind not in PROXIMAL else 0.0)
    ints = {"leg", "pf", "form", "stretch", "ct"}
    return MotorTable(**{
        name: np.array(values, dtype=np.intp if name in ints
                       else bool if name == "is_extensor" else float)
        for name, values in rows.items()})


def pattern_arrays(pattern: CatPatternParams) -> tuple[np.ndarray, np.ndarray]:
    """``phi`` and ``psi`` of the PF neurons, in ``PF_NEURONS`` order."""
    return (np.array([getattr(pattern, f"phi_{n}") for n in PF_NEURONS]),
            np.array([getattr(pattern, f"psi_{n}") for n in PF_NEURONS]))


@numba.njit(cache=True)
def sense(foot_force, per_standing_load, joint_pos, proximal_joint, protraction_sign,
          body_quat, gyro, gains, side, girdle, load, protraction,
          posture):  # pragma: no cover - compiled
    """The legs' loads, protractions and postural drives from one observation, in place.

    ``load`` is each foot's force over its standing load, ``protraction`` each
    hip's (shoulder's) angle signed so that forward is positive, and ``posture`` the
    postural reflex ``(gpost_roll roll + gpost_roll_rate w_x) side + (gpost_pitch pitch +
    gpost_pitch_rate w_y) girdle`` of the trunk's roll (about x, positive: the right side
    down) and pitch (about y, positive: nose down) and of their rates ``w_x``, ``w_y`` (the
    trunk's gyro, body frame); ``gains`` holds the four gains in that order.
    """
    w, x, y, z = body_quat[0], body_quat[1], body_quat[2], body_quat[3]
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    sine = 2.0 * (w * y - z * x)
    pitch = math.asin(-1.0 if sine < -1.0 else (1.0 if sine > 1.0 else sine))
    lateral = gains[0] * roll + gains[2] * gyro[0]
    sagittal = gains[1] * pitch + gains[3] * gyro[1]
    for k in range(load.shape[0]):
        load[k] = foot_force[k] * per_standing_load[k]
        protraction[k] = joint_pos[proximal_joint[k]] * protraction_sign[k]
        posture[k] = lateral * side[k] + sagittal * girdle[k]


@numba.njit(cache=True)
def muscle_totals(excitation, muscle_force, muscle_velocity, optimal_length, dt, paper_dt,
                  totals):  # pragma: no cover - compiled
    """Add a step's summed excitation (per ``paper_dt``) and muscle work to ``totals``."""
    active = 0.0
    work = 0.0
    for m in range(excitation.shape[0]):
        active += excitation[m]
        work += abs(muscle_force[m] * muscle_velocity[m]) * optimal_length[m]
    totals[0] += active * dt / paper_dt
    totals[1] += work * dt


# Rows of a motor table's packed arrays (:func:`packed_table`), and of the rules array.
T_GY, T_GL, T_LOFF, T_S0, T_CONSTANT, T_GF, T_ST, T_GFST, T_STANDING, T_REST, T_SUPPORTS, \
    T_EXTENSOR = range(12)
I_LEG, I_PF, I_FORM, I_STRETCH, I_CT = range(5)
R_MIN_STANCE, R_MIN_SWING, R_LOAD_THRESHOLD, R_SWING_S, R_MU, R_GLST, R_GVST, R_GLPST, \
    R_MAX_LIFTOFF, R_LONE_SWING, R_GLPST_FLEXOR, R_MAX_SWING = range(12)
E_TOUCHDOWN, E_LANDING = range(2)
"""Columns of the per-leg ``swing_end`` array: the touch-down and the landing angle, rad."""


def packed_table(table: MotorTable, standing: np.ndarray,
                 rest: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The table as the kernel takes it: a float and an int array, a column per muscle.

    Their rows are the ``T_*`` and ``I_*`` constants.
    """
    floats = np.vstack([table.gy, table.gl, table.loff, table.s0, table.constant, table.gf,
                        table.st, table.gfst, standing, rest, table.supports,
                        table.is_extensor.astype(float)])
    ints = np.vstack([table.leg, table.pf, table.form, table.stretch, table.ct])
    return np.ascontiguousarray(floats), np.ascontiguousarray(ints, dtype=np.intp)


@numba.njit(cache=True)
def reflex_step(
    dt, load, protraction, posture, muscle_length, muscle_velocity, ct_offsets, c_rt,
    rg_state, rg_inputs, rg_tonic, rg_input_weights, rg_method, kx, kv, b, w,
    swing, lifted, phase_time, pf, pf_out, excitation, signals,
    rules, phi, psi, table, index, neighbours, swing_end,
):  # pragma: no cover - compiled
    """One control step of the rhythm generators, every leg's phase, PF neurons and muscles.

    The rhythm generators' state ``rg_state`` (2 legs, 2: unit ``2 k`` leg ``k``'s extensor,
    ``2 k + 1`` its flexor) advances by ``dt`` under the drive ``tonic + M s`` with
    ``s = (load_k, -protraction_k)`` per leg (written to ``rg_inputs``); then the phases, the
    PF state and outputs and the excitations as the module doc says. ``swing`` and
    ``lifted`` (int8: whether the foot has been off the ground in this swing), ``phase_time``,
    ``pf`` (per leg) and ``pf_out`` (legs x PF neurons) are updated in place; ``excitation``
    (per muscle) and ``signals`` (per leg: x extensor, x flexor, flexor minus extensor rate,
    swing, the PF outputs) are written. ``rules`` holds the scalars (rows ``R_*``), ``table``
    and ``index`` the muscles (:func:`packed_table`). Returns the number of legs whose swing
    started in this step, or -1 when the rhythm generators' state became non-finite.
    ``swing_end`` (legs x 2, columns ``E_*``) holds each leg's touch-down and landing
    protraction.
    """
    n_legs = swing.shape[0]
    n_units = rg_state.shape[0]
    min_stance, min_swing = rules[R_MIN_STANCE], rules[R_MIN_SWING]
    load_threshold = rules[R_LOAD_THRESHOLD]
    pf_rate, mu = dt / rules[R_SWING_S], rules[R_MU]
    glst, gvst, glpst = rules[R_GLST], rules[R_GVST], rules[R_GLPST]
    glpst_flexor, max_swing = rules[R_GLPST_FLEXOR], rules[R_MAX_SWING]
    max_liftoff_load, lone_swing = rules[R_MAX_LIFTOFF], rules[R_LONE_SWING] > 0.0
    for k in range(n_legs):
        rg_inputs[2 * k] = load[k]
        rg_inputs[2 * k + 1] = -protraction[k]
    drive = np.empty((1, n_units))
    for i in range(n_units):
        total = rg_tonic[i]
        for j in range(rg_inputs.shape[0]):
            total += rg_input_weights[i, j] * rg_inputs[j]
        drive[0, i] = total
    if advance_kernel(rg_state.reshape((1, n_units, 2)), drive, dt, 1, rg_method,
                      kx, kv, b, w) >= 0:
        return -1
    started = 0
    n_pf = phi.shape[0]
    width = 4 + n_pf
    for k in range(n_legs):
        x_ext, x_flex = rg_state[2 * k, 0], rg_state[2 * k + 1, 0]
        y_ext = x_ext if x_ext > 0.0 else 0.0
        y_flex = x_flex if x_flex > 0.0 else 0.0
        phase_time[k] += dt
        if swing[k] == 0:
            # A leg lifts only while its neighbours (the other leg of its girdle, the other
            # leg of its side; with lone_swing every other leg) stand.
            free = load[k] <= max_liftoff_load
            for j in range(n_legs):
                if swing[j] == 1 and (lone_swing or j == neighbours[k, 0]
                                      or j == neighbours[k, 1]):
                    free = False
            if y_flex > y_ext and phase_time[k] >= min_stance and free:
                swing[k] = 1
                lifted[k] = 0
                phase_time[k] = 0.0
                pf[k] = 0.0
                started += 1
        else:
            if load[k] < load_threshold:
                lifted[k] = 1
            if (phase_time[k] >= max_swing or protraction[k] >= swing_end[k, E_TOUCHDOWN]
                    or (phase_time[k] >= min_swing and lifted[k] == 1
                        and load[k] >= load_threshold
                        and protraction[k] >= swing_end[k, E_LANDING])):
                swing[k] = 0
                phase_time[k] = 0.0
        pf[k] += pf_rate
        signals[k * width] = x_ext
        signals[k * width + 1] = x_flex
        signals[k * width + 2] = y_flex - y_ext
        signals[k * width + 3] = swing[k]
        for i in range(n_pf):
            pf_out[k, i] = pf_output(pf[k], phi[i], psi[i], mu, c_rt[k])
            signals[k * width + 4 + i] = pf_out[k, i]
    for m in range(table.shape[1]):
        k = index[I_LEG, m]
        if swing[k] == 1:
            y = pf_out[k, index[I_PF, m]]
            s = (table[T_STANDING, m] + table[T_S0, m] + table[T_CONSTANT, m]
                 + table[T_GF, m] * load[k])
            form = index[I_FORM, m]
            if form == Y_PLAIN:
                s += table[T_GY, m] * y
            elif form == Y_COMPLEMENT:
                s += table[T_GY, m] * (1.0 - y)
            stretch = index[I_STRETCH, m]
            if stretch > 0:
                ct = index[I_CT, m]
                offset = ct_offsets[k, ct] if ct >= 0 else 0.0
                stretched = muscle_length[m] - table[T_LOFF, m] - offset
                s += table[T_GL, m] * stretched * (y if stretch == 2 else 1.0)
        else:
            # Only a load above the standing one feeds back: a leg that has just landed
            # keeps its standing tone until the body's weight comes onto it.
            excess = load[k] - 1.0 if load[k] > 1.0 else 0.0
            stretched = muscle_length[m] - table[T_REST, m]
            s = table[T_STANDING, m] + table[T_ST, m] + table[T_GFST, m] * excess
            if table[T_SUPPORTS, m] > 0.0:
                s += (glst * stretched + gvst * muscle_velocity[m]
                      + (posture[k] if table[T_EXTENSOR, m] > 0.0 else -posture[k]))
            else:
                s += (glpst if table[T_EXTENSOR, m] > 0.0 else glpst_flexor) * stretched
        excitation[m] = 0.0 if s < 0.0 else (1.0 if s > 1.0 else s)
    return started


@numba.njit(cache=True)
def control_step(
    dt, settled, foot_force, joint_pos, body_quat, gyro, muscle_length, muscle_velocity,
    muscle_force, sensing, proximal_joint, optimal_length, load, protraction, posture,
    ct_offsets, c_rt, rg_state, rg_inputs, rg_tonic, rg_input_weights, rg_method, kx, kv,
    b, w, swing, lifted, phase_time, pf, pf_out, excitation, signals, rules, phi, psi,
    table, index, neighbours, swing_end, standing, totals,
):  # pragma: no cover - compiled
    """A whole control step in one call (one dispatch instead of three).

    :func:`sense`, then :func:`reflex_step` (before the cat has ``settled``, the standing
    excitation instead), then :func:`muscle_totals` per :data:`PAPER_STEP_S`. ``sensing``
    holds the postural gains ``(gpost_roll, gpost_pitch, gpost_roll_rate,
    gpost_pitch_rate)`` and then per leg one over its standing load, its protraction sign,
    its side and its girdle sign (``4 + 4 n_legs`` values). Returns what
    :func:`reflex_step` returns (0 while settling).
    """
    started = 0
    if settled:
        n_legs = load.shape[0]
        sense(foot_force, sensing[4:4 + n_legs], joint_pos, proximal_joint,
              sensing[4 + n_legs:4 + 2 * n_legs], body_quat, gyro, sensing[:4],
              sensing[4 + 2 * n_legs:4 + 3 * n_legs], sensing[4 + 3 * n_legs:4 + 4 * n_legs],
              load, protraction, posture)
        started = reflex_step(
            dt, load, protraction, posture, muscle_length, muscle_velocity, ct_offsets, c_rt,
            rg_state, rg_inputs, rg_tonic, rg_input_weights, rg_method, kx, kv, b, w,
            swing, lifted, phase_time, pf, pf_out, excitation, signals, rules, phi, psi,
            table, index, neighbours, swing_end)
    else:
        excitation[:] = standing
    muscle_totals(excitation, muscle_force, muscle_velocity, optimal_length, dt, PAPER_STEP_S,
                  totals)
    return started
