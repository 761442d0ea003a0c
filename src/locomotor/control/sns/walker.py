"""The Drosophibot walker: joint networks of non-spiking neurons driving servos through MN pairs.

Each control step: the body interface encodes the observation (proprioception, tarsus
load and strain); the sensory afferents enter the network (:mod:`.walker_network`) as applied
currents; the network runs for the step; each joint's motor-neuron pair commands its servo
(angle and speed).

Afferent inputs (applied currents):

* every ThC and FTi ``meas`` neuron: its joint's extension minus flexion angle afferent;
* ``vel+`` / ``vel-``: the ThC extension / flexion speed afferents;
* ``mis`` (moving in stance): the tarsus load (the velocity part comes through ``vel±``);
* ``pep_reached``: Cruse rule 2, the posterior ipsilateral leg's strain afferent;
* CTr ``mn-`` / ``mn+``: the CTr reflex, the FTi extension / flexion angle afferents scaled
  so the CTr follows ``k_FTi`` times the FTi angle (:mod:`.ctr_reflex`);
* the descending neurons: the commands ``translation`` (forward +) and ``rotation`` (left +),
  each in [-1, 1], split into their rectified halves.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from locomotor.bodies.contract import require_leg_count
from locomotor.control.sns import walker_network as net
from locomotor.control.sns.ctr_reflex import CtrReflex
from locomotor.control.sns.interface import BodyInterface, InterfaceParams
from locomotor.neural import sns
from locomotor.neural.encoders import Proprioceptor
from locomotor.parameters import check_fields, param
from locomotor.sim.model import HexapodModel
from locomotor.sim.observation import Observation
from locomotor.sim.rates import neural_substeps

N_LEGS = net.N_LEGS
TRIPOD_A = (0, 2, 4)  # L1, L3, R2 start in stance
STROKE_RANGE = (0.25, 1.0)  # |stance command| per leg the network can step with


@dataclass(frozen=True)
class WalkerParams:
    """Parameters of the Drosophibot walker.

    Attributes:
        translation: Descending body-translation command in [-1, 1] (+ forward).
        rotation: Descending body-rotation command in [-1, 1] (+ turns left).
        thc_amplitude_deg: Intended ThC AEP / PEP either side of rest per unit stance
            command, degrees.
        fti_amplitude_deg: The same for the FTi, degrees.
        thc_target_deg: ThC angle the active half-centre commands, degrees (beyond the
            AEP / PEP, so the joint reaches them).
        thc_tonic_mv: ThC motor-neuron tonic drive per unit descending command, mV (the
            stance speed grows with the command).
        fti_target_deg: FTi angle the active half-centre commands, degrees.
        fti_tonic_mv: FTi motor-neuron tonic drive, mV (its speed).
        ctr_lift_deg: CTr levation in swing, degrees.
        ctr_stance_deg: CTr angle in stance before the reflex, degrees.
        ctr_tonic_mv: CTr motor-neuron tonic drive, mV.
        slow_shunt_g_us: Shunting synapse from the descending ``slow`` neuron onto the ThC
            motor neurons, uS (a weaker command gives slower, shorter strides).
        nsi_gain: Gain of the swing NSIs onto the motor neurons.
        hc_tau_h_ms: NaP inactivation time scale of the half-centres, ms.
        mis_gain: Gain of ``moving in stance`` onto the stance timing interneurons.
        timing_gain: Gain of each timing interneuron onto the half-centre half it turns on.
        timing_gate_g_us: Conductance of its gate onto the other half, uS.
        rule1_g_us: Conductance of the Cruse rule 1 gate from the posterior ipsilateral
            neighbour, uS.
        rule1_contralateral_g_us: The same from the contralateral neighbour, uS (None: the
            value of ``rule1_g_us``).
        mis_load_mv_per_nm: Moving-in-stance input per N m of tarsus load, nA per N m.
        mis_velocity_gain: Scale of the ThC speed afferents into ``vel+`` / ``vel-``.
        reflex_gain: Scale of the CTr reflex (1: the fitted k_FTi).
        rule2_nA_per_mv: Cruse rule 2: current into ``pep_reached`` per mV of the posterior
            neighbour's strain afferent, nA/mV.
        neural_dt_ms: Neural step, ms.
        interface: Body-interface gains.
    """

    translation: float = param(1.0, low=-1.0, high=1.0)
    rotation: float = param(0.0, low=-1.0, high=1.0)
    thc_amplitude_deg: float = param(8.0, unit="deg", low=0.0, low_open=True)
    fti_amplitude_deg: float = param(6.0, unit="deg", low=0.0, low_open=True)
    thc_target_deg: float = param(12.6, unit="deg", low=0.0, low_open=True)
    thc_tonic_mv: float = param(4.0, unit="mV", low=0.0)
    fti_target_deg: float = param(6.75, unit="deg", low=0.0, low_open=True)
    fti_tonic_mv: float = param(11.25, unit="mV", low=0.0)
    ctr_lift_deg: float = param(6.75, unit="deg", low=0.0, low_open=True)
    ctr_stance_deg: float = param(-4.0, unit="deg")
    ctr_tonic_mv: float = param(10.0, unit="mV", low=0.0)
    slow_shunt_g_us: float = param(1.5, unit="uS", low=0.0)
    nsi_gain: float = param(0.25, low=0.0)
    hc_tau_h_ms: float = param(5000.0, unit="ms", low=0.0, low_open=True)
    mis_gain: float = param(0.5, low=0.0, low_open=True)
    timing_gain: float = param(0.5, low=0.0, low_open=True)
    timing_gate_g_us: float = param(1.0, unit="uS", low=0.0, low_open=True)
    # Weak gates: at 4 uS the straight gait drifts over 90 s into one whose hind legs lead by
    # 0.2 of a cycle (docs/models.md); at these it settles with them 0.03 ahead and holds.
    rule1_g_us: float = param(1.5, unit="uS", low=0.0)
    rule1_contralateral_g_us: float | None = param(1.75, unit="uS", low=0.0)
    mis_load_mv_per_nm: float = param(20.0, unit="nA/(N m)", low=0.0)
    mis_velocity_gain: float = param(1.0, low=0.0)
    reflex_gain: float = param(1.0, low=0.0)
    rule2_nA_per_mv: float = param(2.0, unit="nA/mV", low=0.0)
    neural_dt_ms: float = param(2.0, unit="ms", low=0.0, low_open=True)
    # The CTr lifts and lowers the foot within part of each swing, so it sweeps faster than
    # the other joints: at the common T_min the foot was still lowering a third of the way
    # into the network's stance and dragged on the ground well into its swing.
    interface: InterfaceParams = InterfaceParams(
        range_of_motion_deg=12.0, min_sweep_period_s=0.35 * 12.0 / 9.0, speed_ratio=1.5,
        ctr_sweep_period_s=0.25,
    )

    def __post_init__(self) -> None:
        check_fields(self)
        low, high = STROKE_RANGE
        for side, stroke in (("left", self.rotation - self.translation),
                             ("right", -self.rotation - self.translation)):
            if not low <= abs(stroke) <= high:
                raise ValueError(
                    f"translation, rotation = {self.translation!r}, {self.rotation!r}: the "
                    f"{side} legs' stance command |{stroke:+.3g}| is outside the network's "
                    f"range [{low:g}, {high:g}] (expected |rotation -/+ translation| in it)"
                )

    def design(self) -> net.NetworkDesign:
        """The network design these parameters give."""
        decoder_gain = self.interface.speed_ratio * math.radians(self.interface.range_of_motion_deg)
        mv_per_deg = math.radians(1.0) * net.R_MV / decoder_gain  # MN mV per commanded degree
        return net.NetworkDesign(
            angle_code_mv_per_rad=self.interface.angle_gain_mv_per_rad,
            thc_amplitude_rad=math.radians(self.thc_amplitude_deg),
            fti_amplitude_rad=math.radians(self.fti_amplitude_deg),
            thc_drive_mv=self.thc_target_deg * mv_per_deg,
            thc_tonic_mv=self.thc_tonic_mv,
            fti_drive_mv=self.fti_target_deg * mv_per_deg,
            fti_tonic_mv=self.fti_tonic_mv,
            ctr_lift_mv=self.ctr_lift_deg * mv_per_deg,
            ctr_depress_mv=-self.ctr_stance_deg * mv_per_deg,
            ctr_tonic_mv=self.ctr_tonic_mv,
            slow_shunt_g_us=self.slow_shunt_g_us,
            nsi_gain=self.nsi_gain,
            hc_tau_h_ms=self.hc_tau_h_ms,
            mis_gain=self.mis_gain,
            timing_gain=self.timing_gain,
            timing_gate_g_us=self.timing_gate_g_us,
            rule1_g_us=self.rule1_g_us,
            rule1_contralateral_g_us=(self.rule1_g_us if self.rule1_contralateral_g_us is None
                                      else self.rule1_contralateral_g_us),
            dt_ms=self.neural_dt_ms,
        )


def descending_levels(params: WalkerParams) -> np.ndarray:
    """(4,) activity of the descending neurons (forward, backward, left, right), mV."""
    t, r = params.translation, params.rotation
    return net.R_MV * np.array([max(t, 0.0), max(-t, 0.0), max(r, 0.0), max(-r, 0.0)])


class SnsWalker:
    """The walker (implements :class:`locomotor.sim.Controller`).

    A hexapod's controller: its network is wired for six legs (:mod:`.walker_network`), so
    a body with another number of legs is refused.

    Attributes:
        params: Parameters.
        wired: The network and its indices.
        state: Network state.
        interface: Sensors in, servo commands out.
    """

    def __init__(self, hexapod: HexapodModel, reflex: CtrReflex,
                 params: WalkerParams | None = None) -> None:
        require_leg_count(hexapod.body.leg_names, N_LEGS, "SnsWalker",
                          "its network is wired for a hexapod's six legs")
        self.params = p = params if params is not None else WalkerParams()
        self.hexapod = hexapod
        index = hexapod.index
        self.interface = BodyInterface(hexapod.spec, index.ctrl_low, index.ctrl_high,
                                       p.interface)
        design = p.design()
        self.wired = net.build_walker_network(design)
        self.network = self.wired.network
        self.state = sns.initial_state(self.network)
        self._current = np.zeros(self.network.n_neurons)
        self._intended = np.array([i for i, name in enumerate(self.wired.names)
                                   if name.endswith((".aep", ".pep"))])
        self._descending = descending_levels(p)
        self._targets, self._afferent_map = self._afferent_wiring(reflex)
        self._afferents = np.zeros(self._afferent_map.shape[1])
        self._signals = np.zeros(3 * N_LEGS)
        self._substeps_dt, self._n_sub = math.nan, 0
        legs = hexapod.body.leg_names
        self.signal_names = (
            tuple(f"{leg}_stance" for leg in legs)
            + tuple(f"{leg}_load" for leg in legs)
            + tuple(f"{leg}_strain" for leg in legs)
        )

    def reset(self, rng: np.random.Generator) -> None:
        """Tripod start: L1, L3, R2 in stance, the others in swing (no randomness).

        Every half-centre starts with its stance or swing half active, every decision with
        the side the commands pick; the network then settles for 0.3 s with the body at
        rest before walking starts.
        """
        del rng
        w, u = self.wired, np.zeros(self.network.n_neurons)
        u[w.descending] = self._descending
        u[w.meas] = net.HALF_R
        # Intended AEP and PEP start at the rest angle, where the body stands: no AEP or PEP
        # is "reached" while they settle to the commanded angles.
        u[self._intended] = net.HALF_R
        for leg in range(N_LEGS):
            stance = net.stance_command(leg, "forward") * self.params.translation + (
                net.stance_command(leg, "left") * self.params.rotation)
            plus_in_stance = stance > 0
            fti_plus = plus_in_stance if leg in net.FRONT else not plus_in_stance
            in_stance = leg in TRIPOD_A
            for joint, plus in ((0, plus_in_stance), (2, fti_plus)):
                u[w.decision[leg, joint // 2, 0 if plus else 1]] = net.R_MV
                half = 0 if plus == in_stance else 1
                u[w.half_centres[leg, joint, half]] = net.R_MV
            u[w.ctr_halves[leg, 1 if in_stance else 0]] = net.R_MV
        # Both halves of each half-centre start with the inactivation of an active one, so
        # the half set active holds (h_inf of the inactive half would let it win at once).
        neurons = self.network.neurons
        h = np.where(neurons.has_nap, neurons.h_inf(np.full_like(u, net.R_MV)), neurons.h_inf(u))
        self.state = sns.initial_state(self.network, u=u, h=h)
        self.interface.reset()
        settle = np.zeros(self.network.n_neurons)
        settle[w.descending] = self._descending
        for _ in range(round(300.0 / self.params.neural_dt_ms)):
            sns.step_inplace(self.network, self.state, settle, self.params.neural_dt_ms)

    def _afferent_wiring(self, reflex: CtrReflex) -> tuple[np.ndarray, np.ndarray]:
        """Which neurons the afferents drive, and how: (targets, weights (targets, afferents)).

        The afferents are the interface's proprioception (18 joints x 4 populations, mV),
        tarsus load (6, N m) and strain response (6, mV), in that order.
        """
        p, w = self.params, self.wired
        n_proprio = N_LEGS * 3 * 4
        load0, strain0 = n_proprio, n_proprio + N_LEGS

        def proprio(leg: int, joint: int, population: int) -> int:
            return (3 * leg + joint) * 4 + population

        # The FTi proprioceptors code angle at angle_gain mV/rad; the CTr pair needs mv_per_rad
        # of voltage difference per commanded radian (k_FTi < 0: extension depresses).
        design = p.design()
        mv_per_rad = design.ctr_lift_mv / math.radians(p.ctr_lift_deg)
        k_reflex = -reflex.k_fti * p.reflex_gain * mv_per_rad / p.interface.angle_gain_mv_per_rad
        ext, flex = Proprioceptor.EXTENSION_ANGLE, Proprioceptor.FLEXION_ANGLE
        entries: list[tuple[int, int, float]] = []  # (neuron, afferent, weight)
        for leg in range(N_LEGS):
            for column, joint in ((0, 0), (1, 2)):  # ThC and FTi angle codes
                entries.append((w.meas[leg, column], proprio(leg, joint, ext), 1.0))
                entries.append((w.meas[leg, column], proprio(leg, joint, flex), -1.0))
            for column, population in enumerate((Proprioceptor.EXTENSION_SPEED,
                                                 Proprioceptor.FLEXION_SPEED)):
                entries.append((w.velocity[leg, column], proprio(leg, 0, population),
                                p.mis_velocity_gain))
            entries.append((w.mis[leg], load0 + leg, p.mis_load_mv_per_nm))
            if net.POSTERIOR[leg] >= 0:  # Cruse rule 2
                entries.append((w.pep_reached[leg], strain0 + net.POSTERIOR[leg],
                                p.rule2_nA_per_mv))
            entries.append((w.ctr_motor[leg, 1], proprio(leg, 2, ext), k_reflex[leg]))
            entries.append((w.ctr_motor[leg, 0], proprio(leg, 2, flex), k_reflex[leg]))
        targets = np.unique([e[0] for e in entries])
        row = {int(t): i for i, t in enumerate(targets)}
        weights = np.zeros((len(targets), strain0 + N_LEGS))
        for neuron, afferent, weight in entries:
            weights[row[int(neuron)], afferent] += weight
        return targets, weights

    def _currents(self) -> np.ndarray:
        """Applied currents of this step: descending commands and afferents (one product)."""
        interface, a = self.interface, self._afferents
        n_proprio = N_LEGS * 3 * 4
        a[:n_proprio] = interface.proprioception.ravel()
        a[n_proprio : n_proprio + N_LEGS] = interface.load
        a[n_proprio + N_LEGS :] = interface.strain
        current = self._current
        current[:] = 0.0
        current[self.wired.descending] = self._descending
        current[self._targets] = self._afferent_map @ a
        return current

    def step(self, observation: Observation, dt: float) -> np.ndarray:
        """Encode, run the network for ``dt``, command the servos."""
        self.interface.read(observation, dt)
        current = self._currents()
        if dt != self._substeps_dt:  # checked once per control step length, not every step
            self._n_sub, self._substeps_dt = neural_substeps(dt, self.params.neural_dt_ms), dt
        n_sub = self._n_sub
        sns.step_inplace(self.network, self.state, current, dt * 1e3 / n_sub, n_steps=n_sub)
        motor = self.state.u[self.wired.motor]  # the servo core clips to [0, R]
        return self.interface.command(motor, dt)

    def in_stance(self) -> np.ndarray:
        """(6,) bool: the CTr depression half is the active one (the leg is in stance)."""
        u = self.state.u[self.wired.ctr_halves]
        return u[:, 1] > u[:, 0]

    def signals(self) -> np.ndarray:
        """Per leg: stance (1) or swing (0) by the CTr half-centre, load (N m), strain (mV)."""
        self._signals[:N_LEGS] = self.in_stance()
        self._signals[N_LEGS : 2 * N_LEGS] = self.interface.load
        self._signals[2 * N_LEGS :] = self.interface.strain
        return self._signals
