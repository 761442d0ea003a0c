"""The Drosophibot walker: leg networks of non-spiking neurons driving servos through MN pairs.

Status: the leg level of the paper's network (decision, PEP / AEP, MN pairs, the CTr
reflex, Cruse rules, descending commands); each joint's own CPG, intended AEP / PEP
neurons and swing NSIs are not built yet, so the CTr and FTi follow the leg's phase.

Each control step: the body interface encodes the observation (proprioception, tarsus
load and strain); those signals, the descending commands and the Cruse rules become the
currents applied to the leg networks (:mod:`.leg_network`); the networks run for the
step; each joint's motor-neuron pair commands its servo (angle and speed).

* PEP / AEP reached: the ThC proprioceptor of the stance direction past ``thc_amplitude``
  drives PEP, that of the swing direction drives AEP (a steep input, ``threshold_gain``).
* CTr reflex: the FTi angle proprioceptors drive the CTr pair so that the CTr angle follows
  ``k_FTi`` times the FTi angle (:mod:`.ctr_reflex`), keeping the step height level.
* Cruse rule 1: a leg is kept from swinging (its PEP neuron inhibited) while its posterior
  ipsilateral or contralateral neighbour is unloaded, read here as that neighbour's swing
  neuron being active; rule 2: the posterior ipsilateral leg's strain afferent, which fires
  as that leg loads at the start of its stance, excites the PEP neuron.
* Descending commands: ``translation`` in [-1, 1] (forward +) and ``rotation`` in [-1, 1]
  (+ turns left) set each leg's stance ThC direction and amplitude; the reflex signs
  (which half of the ThC pair each phase drives, which proprioceptor ends the phase)
  follow from them.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from locomotor.bodies.legs import LEG_NAMES
from locomotor.control.sns import leg_network as net
from locomotor.control.sns.ctr_reflex import CtrReflex
from locomotor.control.sns.interface import BodyInterface, InterfaceParams
from locomotor.neural import sns
from locomotor.neural.encoders import Proprioceptor
from locomotor.sim.model import HexapodModel
from locomotor.sim.observation import Observation

N_LEGS = 6
FRONT = (0, 3)
# Posterior ipsilateral neighbour and contralateral partner of each leg (L1..R3); -1: none.
POSTERIOR = (1, 2, -1, 4, 5, -1)
CONTRALATERAL = (3, 4, 5, 0, 1, 2)
TRIPOD_A = (0, 2, 4)  # L1, L3, R2 start in stance
MIN_STROKE = 0.5  # shortest ThC stroke, share of the full one


@dataclass(frozen=True)
class WalkerParams:
    """Parameters of the Drosophibot walker.

    Attributes:
        translation: Descending body-translation command in [-1, 1] (+ forward).
        rotation: Descending body-rotation command in [-1, 1] (+ turns left).
        thc_amplitude_deg: ThC excursion either side of rest at full command, degrees.
        thc_drive_mv: Motor-neuron drive of the ThC in each phase, mV (sets its speed).
        fti_amplitude_deg: FTi excursion either side of rest, degrees.
        ctr_lift_deg: CTr levation in swing, degrees.
        ctr_stance_deg: CTr angle in stance before the reflex, degrees.
        tonic_mv: Tonic drive of the CTr and FTi pairs, mV (sets their speed).
        reflex_gain: Scale of the CTr reflex (1: the fitted k_FTi).
        threshold_gain: Steepness of the PEP / AEP inputs, nA per mV past threshold.
        rule1_nA: Inhibition of a leg's PEP neuron per unloaded neighbour, nA.
        rule2_nA_per_mv: Excitation of a leg's PEP neuron per mV of its posterior
            neighbour's strain afferent, nA/mV.
        neural_dt_ms: Neural step, ms.
        interface: Body-interface gains.
    """

    translation: float = 1.0
    rotation: float = 0.0
    thc_amplitude_deg: float = 6.0
    thc_drive_mv: float = 20.0
    fti_amplitude_deg: float = 10.0
    ctr_lift_deg: float = 25.0
    ctr_stance_deg: float = -4.0
    tonic_mv: float = 10.0
    reflex_gain: float = 1.0
    threshold_gain: float = 4.0
    rule1_nA: float = 200.0
    rule2_nA_per_mv: float = 2.0
    neural_dt_ms: float = 1.0
    interface: InterfaceParams = InterfaceParams(
        range_of_motion_deg=9.0, min_sweep_period_s=0.35, speed_ratio=1.5
    )

    def __post_init__(self) -> None:
        for name in ("translation", "rotation"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and -1.0 <= value <= 1.0):
                raise ValueError(f"{name} = {value!r}: expected a command in [-1, 1]")
        if abs(self.translation) + abs(self.rotation) == 0.0:
            raise ValueError("translation, rotation = 0, 0: expected a command to walk")
        for name in ("thc_amplitude_deg", "thc_drive_mv", "fti_amplitude_deg", "ctr_lift_deg",
                     "tonic_mv", "threshold_gain", "neural_dt_ms"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value > 0):
                raise ValueError(f"{name} = {value!r}: expected a finite number > 0")
        for name in ("reflex_gain", "rule1_nA", "rule2_nA_per_mv"):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and math.isfinite(value) and value >= 0):
                raise ValueError(f"{name} = {value!r}: expected a finite number >= 0")


def stance_thc_direction(params: WalkerParams, hexapod: HexapodModel) -> np.ndarray:
    """(6,) ThC velocity in stance per leg, signed share of full speed (- retracts).

    Walking forward every stance foot moves back (ThC retracts); turning left the left
    feet move forward and the right ones back, in proportion to their distance from the
    body's centre; the two commands add.
    """
    del hexapod  # every leg is taken as equally far from the centre for now
    out = np.zeros(N_LEGS)
    for leg, name in enumerate(LEG_NAMES):
        side = 1.0 if name.startswith("L") else -1.0
        out[leg] = -params.translation + params.rotation * side
    return np.clip(out, -1.0, 1.0)


class SnsWalker:
    """The walker (implements :class:`locomotor.sim.Controller`).

    Attributes:
        params: Parameters.
        network: The six leg networks.
        state: Network state.
        interface: Sensors in, servo commands out.
        command: (18,) servo position commands, rad.
    """

    def __init__(self, hexapod: HexapodModel, reflex: CtrReflex,
                 params: WalkerParams | None = None) -> None:
        self.params = p = params if params is not None else WalkerParams()
        self.hexapod = hexapod
        index = hexapod.index
        self.interface = BodyInterface(hexapod.spec, index.ctrl_low, index.ctrl_high,
                                       p.interface)
        decoder_gain = p.interface.speed_ratio * math.radians(p.interface.range_of_motion_deg)
        mv_per_rad = net.R_MV / decoder_gain  # MN voltage difference per commanded radian
        self._direction = stance_thc_direction(p, hexapod)
        stance = np.zeros((N_LEGS, 6))
        swing = np.zeros((N_LEGS, 6))
        for leg in range(N_LEGS):
            d = self._direction[leg]
            # The command sets the stroke's speed and length; a leg whose stroke the
            # commands cancel still steps, on a short stroke.
            drive = p.thc_drive_mv * max(abs(d), MIN_STROKE)
            # ThC: the half that moves it the stance way in stance, the other way in swing.
            stance[leg, 0 if d > 0 else 1] = drive
            swing[leg, 1 if d > 0 else 0] = drive
            # CTr: levate in swing; in stance the reflex sets the angle around ctr_stance.
            lift = math.radians(p.ctr_lift_deg) * mv_per_rad
            swing[leg, 2] = lift
            stance_ctr = math.radians(p.ctr_stance_deg) * mv_per_rad
            stance[leg, 2 if stance_ctr > 0 else 3] = abs(stance_ctr)
            # FTi: front legs flex in stance, the others extend (forward walking).
            fti = math.radians(p.fti_amplitude_deg) * mv_per_rad
            flex_in_stance = (leg in FRONT) == (d < 0)
            stance[leg, 5 if flex_in_stance else 4] = fti
            swing[leg, 4 if flex_in_stance else 5] = fti
        self.network = net.build_network(net.LegDesign(stance, swing))
        self.state = sns.initial_state(self.network)
        self._bias = np.zeros(net.N_LEGS * net.N_PER_LEG)
        # The FTi proprioceptors code angle at angle_gain mV/rad; the CTr pair needs
        # mv_per_rad of voltage difference per commanded radian.
        self._reflex = reflex.k_fti * p.reflex_gain * mv_per_rad / p.interface.angle_gain_mv_per_rad
        self._threshold = p.interface.angle_gain_mv_per_rad * math.radians(p.thc_amplitude_deg)
        self._signals = np.zeros(3 * N_LEGS)
        self.command = self.interface.servo
        self.signal_names = (
            tuple(f"{leg}_stance" for leg in LEG_NAMES)
            + tuple(f"{leg}_load" for leg in LEG_NAMES)
            + tuple(f"{leg}_strain" for leg in LEG_NAMES)
        )

    def reset(self, rng: np.random.Generator) -> None:
        """Tripod start: L1, L3, R2 in stance, the others in swing (no randomness)."""
        del rng
        u = np.zeros(net.N_LEGS * net.N_PER_LEG)
        for leg in range(N_LEGS):
            base = leg * net.N_PER_LEG
            u[base + (net.ST if leg in TRIPOD_A else net.SW)] = net.R_MV
        self.state = sns.initial_state(self.network, u=u)
        self.interface.reset()

    def _currents(self) -> np.ndarray:
        p, interface = self.params, self.interface
        current = self._bias
        current[:] = 0.0
        u = self.state.u
        proprio = interface.proprioception.reshape(N_LEGS, 3, 4)
        for leg in range(N_LEGS):
            base = leg * net.N_PER_LEG
            current[base + net.ST] = net.R_MV
            current[base + net.SW] = net.R_MV
            d = self._direction[leg]
            thc = proprio[leg, 0]
            extension, flexion = Proprioceptor.EXTENSION_ANGLE, Proprioceptor.FLEXION_ANGLE
            stance_end = thc[extension if d > 0 else flexion]
            swing_end = thc[flexion if d > 0 else extension]
            # A leg whose stroke the commands cancel still steps, on a short stroke.
            threshold = self._threshold * max(abs(d), MIN_STROKE)
            pep = p.threshold_gain * (stance_end - threshold)
            # Cruse rule 1: no swing while the posterior or contralateral leg is unloaded.
            for other in (POSTERIOR[leg], CONTRALATERAL[leg]):
                if other >= 0:
                    swinging = max(0.0, u[other * net.N_PER_LEG + net.SW]) / net.R_MV
                    pep -= p.rule1_nA * min(1.0, swinging)
            # Cruse rule 2: the posterior leg loading (starting stance) encourages swing.
            if POSTERIOR[leg] >= 0:
                pep += p.rule2_nA_per_mv * interface.strain[POSTERIOR[leg]]
            current[base + net.PEP] = pep
            current[base + net.AEP] = p.threshold_gain * (swing_end - threshold)
            # Tonic drive of the CTr and FTi pairs (their speed), and the CTr reflex: FTi
            # extension depresses, flexion levates, by k_FTi (negative) per radian.
            for motor in (net.CTR_P, net.CTR_N, net.FTI_P, net.FTI_N):
                current[base + motor] = p.tonic_mv
            fti = proprio[leg, 2]
            k = -self._reflex[leg]  # > 0
            current[base + net.CTR_N] += k * fti[Proprioceptor.EXTENSION_ANGLE]
            current[base + net.CTR_P] += k * fti[Proprioceptor.FLEXION_ANGLE]
        return current

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Encode, run the leg networks for ``dt``, command the servos."""
        self.interface.read(observation, dt)
        current = self._currents()
        n_sub = max(1, round(dt * 1e3 / self.params.neural_dt_ms))
        for _ in range(n_sub):
            sns.step_inplace(self.network, self.state, current, dt * 1e3 / n_sub)
        u = self.state.u.reshape(N_LEGS, net.N_PER_LEG)
        motor = np.clip(u[:, net.THC_P :], 0.0, net.R_MV).reshape(N_LEGS * 3, 2)
        return self.interface.command(motor, dt)

    def signals(self) -> np.ndarray:
        """Per leg: stance (1) or swing (0) by the decision neurons, load (N m), strain (mV)."""
        u = self.state.u.reshape(N_LEGS, net.N_PER_LEG)
        self._signals[:N_LEGS] = u[:, net.ST] > u[:, net.SW]
        self._signals[N_LEGS : 2 * N_LEGS] = self.interface.load
        self._signals[2 * N_LEGS :] = self.interface.strain
        return self._signals
