"""The cat's spinal controller: rhythm generators, pattern formation, muscle reflexes.

The neuromusculoskeletal quadruped paper's spinal level (its section IV-V, fig. 5-6):

1. **Rhythm generation** (eqs. 5-7): per leg a two-unit Matsuoka oscillator
   (:mod:`locomotor.neural.matsuoka`), half-centre 0 the extensor (stance), 1 the flexor
   (swing), coupled between legs; each leg's foot load excites its extensor and inhibits
   its flexor, and its hip (shoulder) retraction the reverse
   (:class:`~locomotor.control.cat_params.CatRhythmParams`).
2. **Phases, pattern formation, motor neurons** (eqs. 8-19, :mod:`locomotor.control.cat_reflexes`):
   a leg swings when its flexor half-centre wins, lands on ground force or hip position;
   its PF neurons time the swing's muscles, and each muscle's motor neuron combines its
   PF output, its own stretch (``l_CE / L0`` read from MuJoCo) and the leg's load.

The controller's commands are the muscles' excitations (0 to 1, the body's command
order). For the first ``settle_s`` it holds the body's standing excitation, so that the
cat settles onto its feet before it steps. ``ct_offsets`` (legs x 6: the CT network's
``l_CT,1..6``) stay 0 until a movement command model writes them; ``rt_commands`` (per leg:
``c_RT``) stay 1.

Signals (per leg ``{leg}_``): ``rg_x_ext``, ``rg_x_flex`` (the half-centres' membrane
states), ``rg_y`` (flexor minus extensor firing rate), ``swing`` (1 in swing), ``pf_{X}``
for the eight PF neurons; then ``swings_started`` (the legs that lifted off in the step),
``mn_activation`` (the summed excitations integrated since the start, per the paper's 5 ms
step: its eq. 21 counts those steps) and ``muscle_work_j`` (the muscles' mechanical work
since the start, positive and negative alike, J).
"""

from __future__ import annotations

import numpy as np

from locomotor.control.cat_params import PF_NEURONS, CatSpinalParams
from locomotor.control.cat_reflexes import (
    E_LANDING,
    E_TOUCHDOWN,
    N_CT,
    R_GLPST,
    R_GLPST_FLEXOR,
    R_GLST,
    R_GVST,
    R_LOAD_THRESHOLD,
    R_LONE_SWING,
    R_MAX_LIFTOFF,
    R_MAX_SWING,
    R_MIN_STANCE,
    R_MIN_SWING,
    R_MU,
    R_SWING_S,
    MotorTable,
    control_step,
    motor_table,
    packed_table,
    pattern_arrays,
    reflex_step,
)
from locomotor.neural import matsuoka
from locomotor.neural.integrators import Integrator, integrator_code
from locomotor.neural.validation import IntegrationDiverged
from locomotor.sim.observation import Observation

EXTENSOR, FLEXOR = 0, 1
"""A leg's half-centres: unit ``2 leg`` is its extensor, ``2 leg + 1`` its flexor."""


def rhythm_network(params: CatSpinalParams,
                   leg_names: tuple[str, ...]) -> matsuoka.MatsuokaParams:
    """The four coupled two-unit generators of ``params.rhythm``.

    Legs are named ``L``/``R`` then ``F``/``H`` (``LF``, ``RF``, ``LH``, ``RH``); two legs
    of one girdle are left-right neighbours, two of one side fore-hind (``fore_hind``
    inhibits the hind leg, ``hind_fore`` the fore leg), the others diagonal.
    """
    rhythm = params.rhythm
    n = len(leg_names)
    coupling = np.zeros((n, n))
    for i, a in enumerate(leg_names):
        for j, b in enumerate(leg_names):
            if i == j:
                continue
            same_side, same_girdle = a[0] == b[0], a[1] == b[1]
            if same_girdle:
                coupling[i, j] = rhythm.left_right
            elif same_side:  # leg i inhibited by leg j of its side
                coupling[i, j] = rhythm.fore_hind if a[1] == "H" else rhythm.hind_fore
            else:
                coupling[i, j] = rhythm.diagonal
    inputs = np.array([[rhythm.load_gain, -rhythm.hip_gain],
                       [-rhythm.load_gain, rhythm.hip_gain]])
    return matsuoka.leg_generators(
        n, w=rhythm.inhibition, b=rhythm.adaptation, tonic=rhythm.tonic,
        tau_s=rhythm.tau_s, adaptation_tau_s=rhythm.adaptation_tau_s,
        tau_f=rhythm.frequency_gain, coupling=coupling, leg_input_weights=inputs)


def neighbour_legs(leg_names: tuple[str, ...]) -> np.ndarray:
    """Per leg, the other leg of its girdle and the other leg of its side, (legs, 2)."""
    out = np.zeros((len(leg_names), 2), dtype=np.intp)
    for i, leg in enumerate(leg_names):
        girdle = [j for j, b in enumerate(leg_names) if b != leg and b[1] == leg[1]]
        side = [j for j, b in enumerate(leg_names) if b != leg and b[0] == leg[0]]
        if len(girdle) != 1 or len(side) != 1:
            raise ValueError(f"leg_names = {leg_names!r}: expected four legs named L/R then "
                             "F/H (LF, RF, LH, RH)")
        out[i] = girdle[0], side[0]
    return out


class CatSpinalController:
    """The spinal controller of a muscle-driven cat (see the module doc).

    Args:
        params: Every parameter.
        leg_names: The body's legs, in order (``LF``, ``RF``, ``LH``, ``RH``).
        muscles: The body's muscles, command order (``{leg}_{type}``).
        proximal_joint: Per leg, the column of its hip (shoulder) in the observation's
            joint angles.
        protraction_sign: Per leg, the sign of its proximal joint's angle that moves the
            foot forward.
        standing: The body's standing excitation, one per muscle.
        rest_length: Each muscle's l_CE / L0 standing (the stance stretch reflexes'
            reference).
        standing_load: Per leg, its foot's force standing, N (or one value for every
            leg): a foot's load is its force over this, so that 1 is the load it stands
            under.
        optimal_length: Each muscle's optimal fibre length L0, m (its fibre speed, read
            in L0/s, times this is its speed in m/s, for the work).
        first_phase: Per leg, the half-centre that starts ahead (0 extensor: the leg
            starts in stance; 1 flexor: it swings first).
        gyro_index: Where the trunk's gyro (x, y, z, rad/s, body frame) begins in the
            observation's sensor values; None: the body has none, and the postural reflex
            reads no rates.
    """

    def __init__(self, params: CatSpinalParams, leg_names: tuple[str, ...],
                 muscles: tuple[str, ...], proximal_joint: np.ndarray,
                 protraction_sign: np.ndarray,
                 standing: np.ndarray, rest_length: np.ndarray,
                 standing_load: np.ndarray | float,
                 optimal_length: np.ndarray,
                 first_phase: tuple[int, ...] = (1, 0, 0, 1),
                 gyro_index: int | None = None) -> None:
        n_legs = len(leg_names)
        if np.shape(standing) != (len(muscles),):
            raise ValueError(f"standing of shape {np.shape(standing)}: expected one "
                             f"excitation per muscle, ({len(muscles)},)")
        if len(first_phase) != n_legs or not set(first_phase) <= {0, 1}:
            raise ValueError(f"first_phase = {first_phase!r}: expected 0 or 1 per leg")
        self.params = params
        self.leg_names = tuple(leg_names)
        self.muscles = tuple(muscles)
        self.table: MotorTable = motor_table(self.muscles, self.leg_names, params.motor)
        self.network = rhythm_network(params, self.leg_names)
        self.neighbours = neighbour_legs(self.leg_names)
        self._totals = np.zeros(2)
        self._rg_args = (self.network.tonic, self.network.input_weights,
                         integrator_code("integrator", Integrator.RK4),
                         *self.network.kernel_args)
        self.phi, self.psi = pattern_arrays(params.pattern)
        self.protraction_sign = np.asarray(protraction_sign, dtype=float)
        self.proximal_joint = np.asarray(proximal_joint, dtype=np.intp)
        if self.proximal_joint.shape != (n_legs,) or self.protraction_sign.shape != (n_legs,):
            raise ValueError(f"proximal_joint and protraction_sign of shapes "
                             f"{self.proximal_joint.shape} and {self.protraction_sign.shape}: "
                             f"expected one per leg, ({n_legs},)")
        self.standing = np.clip(np.asarray(standing, dtype=float), 0.0, 1.0)
        self.rest_length = np.asarray(rest_length, dtype=float)
        if self.rest_length.shape != (len(muscles),):
            raise ValueError(f"rest_length of shape {self.rest_length.shape}: expected one "
                             f"length per muscle, ({len(muscles)},)")
        self.standing_load = np.broadcast_to(
            np.asarray(standing_load, dtype=float), (n_legs,)).copy()
        if not (self.standing_load > 0.0).all():
            raise ValueError(f"standing_load = {standing_load!r}: expected a positive force "
                             "per leg, N")
        self.optimal_length = np.asarray(optimal_length, dtype=float)
        if self.optimal_length.shape != (len(muscles),):
            raise ValueError(f"optimal_length of shape {self.optimal_length.shape}: "
                             f"expected one length per muscle, ({len(muscles)},)")
        self.first_phase = tuple(first_phase)
        self._gyro = (None if gyro_index is None
                      else slice(int(gyro_index), int(gyro_index) + 3))
        self._no_gyro = np.zeros(3)
        self.ct_offsets = np.zeros((n_legs, N_CT))
        self.rt_commands = np.ones(n_legs)
        self.state = np.zeros((2 * n_legs, 2))
        self.swing = np.zeros(n_legs, dtype=np.int8)
        self.lifted = np.zeros(n_legs, dtype=np.int8)
        self.phase_time = np.zeros(n_legs)
        self.pf = np.zeros(n_legs)
        self.pf_out = np.zeros((n_legs, len(PF_NEURONS)))
        self.excitation = self.standing.copy()
        self.swings_started = 0
        self._load = np.zeros(n_legs)
        self._posture = np.zeros(n_legs)
        # The postural reflex's sign per leg: a roll to the right (positive about x) is
        # met by the right legs' extensors, a pitch nose down by the fore legs'.
        self._side = np.array([1.0 if leg[0] == "R" else -1.0 for leg in self.leg_names])
        self._girdle = np.array([1.0 if leg[1] == "F" else -1.0 for leg in self.leg_names])
        self._power = np.zeros(len(muscles))
        self._protraction = np.zeros(n_legs)
        self._inputs = np.zeros(2 * n_legs)
        self._time = 0.0
        self.signal_names = tuple(
            f"{leg}_{name}" for leg in self.leg_names
            for name in ("rg_x_ext", "rg_x_flex", "rg_y", "swing",
                         *(f"pf_{n}" for n in PF_NEURONS))) + (
            "swings_started", "mn_activation", "muscle_work_j")
        self._signals = np.zeros(len(self.signal_names))
        # The kernel's fixed arguments, resolved once.
        rhythm, motor = params.rhythm, params.motor
        rules = np.zeros(12)
        rules[[R_MIN_STANCE, R_MIN_SWING, R_LOAD_THRESHOLD, R_SWING_S, R_MU, R_GLST, R_GVST,
               R_GLPST, R_MAX_LIFTOFF, R_LONE_SWING, R_GLPST_FLEXOR, R_MAX_SWING]] = (
            rhythm.min_stance_s, rhythm.min_swing_s, rhythm.load_threshold, rhythm.swing_s,
            params.pattern.mu, motor.glst, motor.gvst, motor.glpst, rhythm.max_liftoff_load,
            float(rhythm.lone_swing), motor.glpst_flexor, rhythm.max_swing_s)
        # The fore legs' swings end on the shoulder's angle, the hind legs' on the hip's.
        self.swing_end = np.zeros((n_legs, 2))
        for k, leg in enumerate(self.leg_names):
            hind = leg[1] == "H"
            self.swing_end[k, E_TOUCHDOWN] = (rhythm.hind_touchdown_rad if hind
                                              else rhythm.touchdown_rad)
            self.swing_end[k, E_LANDING] = (rhythm.hind_landing_rad if hind
                                            else rhythm.landing_rad)
        floats, ints = packed_table(self.table, self.standing, self.rest_length)
        self._sensing = np.concatenate((
            [motor.gpost_roll, motor.gpost_pitch, motor.gpost_roll_rate,
             motor.gpost_pitch_rate], 1.0 / self.standing_load,
            self.protraction_sign, self._side, self._girdle))
        self._fixed_args = (rules, self.phi, self.psi, floats, ints, self.neighbours,
                            self.swing_end)

    def reset(self, rng: np.random.Generator) -> None:
        """Start in stance, each leg's first half-centre ahead, with a little noise."""
        n_legs = len(self.leg_names)
        self.state[:] = 0.0
        for k, first in enumerate(self.first_phase):
            self.state[2 * k + first, matsuoka.X] = 0.5
        self.state[:, matsuoka.X] += rng.uniform(0.0, 0.05, 2 * n_legs)
        self.swing[:] = 0
        self.lifted[:] = 0
        self.phase_time[:] = 0.0
        self.pf[:] = 1.0  # a stance: the PF bumps of the swing are over
        self.pf_out[:] = 0.0
        self.excitation[:] = self.standing
        self.swings_started = 0
        self._totals[:] = 0.0
        self._time = 0.0

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Advance by ``dt`` seconds: the muscles' excitations (command order).

        Raises:
            IntegrationDiverged: The rhythm generators' state became non-finite.
        """
        self._time += dt
        gyro = self._no_gyro if self._gyro is None else observation.sensors[self._gyro]
        started = control_step(
            dt, self._time > self.params.rhythm.settle_s, observation.foot_force,
            observation.joint_pos, observation.body_quat, gyro, observation.muscle_length,
            observation.muscle_velocity, observation.muscle_force, self._sensing,
            self.proximal_joint, self.optimal_length, self._load, self._protraction,
            self._posture, self.ct_offsets, self.rt_commands, self.state, self._inputs,
            *self._rg_args, self.swing, self.lifted, self.phase_time, self.pf, self.pf_out,
            self.excitation, self._signals, *self._fixed_args, self.standing, self._totals)
        if started < 0:
            raise IntegrationDiverged(
                f"cat rhythm generators: non-finite state at t = {self._time:.4f} s")
        self.swings_started = started
        return self.excitation

    def kernel_step(self, dt: float, load: np.ndarray, protraction: np.ndarray,
                    posture: np.ndarray, muscle_length: np.ndarray,
                    muscle_velocity: np.ndarray) -> int:
        """One step of the rhythm, phases, PF neurons and motor neurons on sensed values.

        Args:
            dt: Step, s.
            load: Each foot's load, share of its standing load.
            protraction: Each hip's (shoulder's) angle, forward positive, rad.
            posture: Each leg's postural drive.
            muscle_length: Each muscle's l_CE / L0.
            muscle_velocity: Each muscle's fibre speed, L0/s.

        Returns:
            The number of legs whose swing started.

        Raises:
            IntegrationDiverged: The rhythm generators' state became non-finite.
        """
        started = reflex_step(
            dt, load, protraction, posture, muscle_length, muscle_velocity, self.ct_offsets,
            self.rt_commands, self.state, self._inputs, *self._rg_args, self.swing,
            self.lifted, self.phase_time, self.pf, self.pf_out, self.excitation,
            self._signals, *self._fixed_args)
        if started < 0:
            raise IntegrationDiverged(
                f"cat rhythm generators: non-finite state at t = {self._time:.4f} s")
        return int(started)

    @property
    def mn_activation(self) -> float:
        """The summed excitations since the reset, per the paper's 5 ms step."""
        return float(self._totals[0])

    @property
    def muscle_work_j(self) -> float:
        """The muscles' mechanical work since the reset, J."""
        return float(self._totals[1])

    def signals(self) -> np.ndarray:
        """The signals named in ``signal_names`` (the kernel writes the legs' part)."""
        self._signals[-3:] = (self.swings_started, self.mn_activation, self.muscle_work_j)
        return self._signals
