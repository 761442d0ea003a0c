"""The Drosophibot walker's network: descending commands, leg level and one network per joint.

Every neuron is a non-spiking leaky integrator (SPEC A3), every synapse a graded synapse
designed with the rules of :mod:`.synapse_rules`; :func:`build_walker_network` returns the
network with its wiring list (``WalkerNetwork.wiring``, one line per synapse saying what it
computes). Signed quantities are split the way the joints are: ``+`` is a joint's positive
direction (ThC protraction, CTr levation, FTi extension), ``-`` the other. Angles are coded
around the middle of the range: ``U = R/2 + a theta`` (``a`` = the proprioceptive gain).

**Descending** (body level): ``forward``, ``backward``, ``left``, ``right``, the two signed
commands split into rectified halves. They set each joint's intended AEP / PEP (this is how
they change the reflex signs) and, through each leg's ``stroke+`` / ``stroke-`` (the leg's
own stance command, split into its rectified signs), the ThC motor neurons' tonic drive:
the stance speed, so on a curve the inner legs walk slower as well as shorter.

**Joint network** (ThC and FTi, one structure, paper fig. 2d):

* ``hc+`` / ``hc-``: a half-centre CPG, two NaP neurons inhibiting each other; the active
  half moves the joint its way. Without sensory timing it oscillates slowly on its own.
* ``aep`` / ``pep``: the intended AEP and PEP angles, set by the descending neurons.
* ``dec+`` / ``dec-``: the bistable decision, ``pep`` minus ``aep`` and its opposite with
  mutual inhibition: ``dec+`` wins when stance moves the joint ``+``.
* ``st+`` / ``st-``: stance timing, from the leg's ``moving in stance`` and ``AEP reached``
  neurons to the half that moves the joint the stance way (the other one is gated off by
  the decision); silenced by ``PEP reached``.
* ``sw+`` / ``sw-``: swing timing, from ``PEP reached`` to the half that moves the swing
  way; silenced by ``AEP reached``.
* ``meas``: the measured angle (the joint's angle proprioceptors).
* ``nsi+`` / ``nsi-``: swing NSIs, intended AEP minus measured angle (and its opposite):
  while the joint is short of its AEP in swing they add to the motor neuron that closes the
  gap; gated off in stance (by the stance half) and in the stance direction (by the decision).
* ``mn+`` / ``mn-``: the antagonistic motor-neuron pair to the servo (SPEC A7).

**CTr network** (reduced, fig. 2e): ``hc+`` (levate) / ``hc-`` (depress) half-centre,
``st`` / ``sw`` timing, ``mn+`` / ``mn-``; the CTr reflex (``theta_CTr`` following the FTi
angle, :mod:`.ctr_reflex`) enters the pair from the FTi proprioceptors.

**Leg level** (fig. 2c): ``mis`` (moving in stance) sums the load and the ThC speed in the
stance direction (``vel+`` / ``vel-``, gated by the ThC decision), is silenced while the CTr
levation half lifts the leg, and holds the stance halves;
``pep+`` / ``pep-`` compare the ThC angle with its intended PEP (gated by the decision) and
drive ``pep_reached``; ``aep+`` / ``aep-`` and ``aep_reached`` likewise for the AEP.
``pep_reached`` releases every joint's swing half, ``aep_reached`` its stance half.

**Between legs** (fig. 2b, Cruse rules): rule 1, a leg's ``pep_reached`` is gated off while
its posterior ipsilateral or contralateral neighbour's CTr levation half is active (that leg
is lifted, so unloaded); rule 2, the posterior neighbour's strain afferent (it fires as that
leg loads at the start of its stance) excites ``pep_reached`` (an applied current).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from locomotor.bodies.legs import LEG_NAMES
from locomotor.control.sns.synapse_rules import (
    HALF_R,
    R_MV,
    comparator,
    excite,
    gate,
    offset_shift,
)
from locomotor.neural.sns import SNSNetwork
from locomotor.neural.subnetworks import (
    DELTA_E_INHIBITORY_MV,
    SynapseDesign,
    half_center_oscillator,
    subtraction_synapse,
)
from locomotor.neural.wiring import NetworkBuilder

# The network is a hexapod's: it is wired for the six legs L1..R3, and the neighbour
# tables below name them by index (SnsWalker refuses a body with other legs).
N_LEGS = 6
FRONT = (0, 3)
POSTERIOR = (1, 2, -1, 4, 5, -1)  # posterior ipsilateral neighbour of L1..R3; -1: none
CONTRALATERAL = (3, 4, 5, 0, 1, 2)
DESCENDING = ("forward", "backward", "left", "right")
FULL_JOINTS = ("ThC", "FTi")


@dataclass(frozen=True)
class NetworkDesign:
    """The numbers the walker network is designed from.

    Attributes:
        angle_code_mv_per_rad: ``a`` of the angle code ``R/2 + a theta`` (the proprioceptors').
        thc_amplitude_rad: Intended ThC AEP / PEP either side of rest per unit stance
            command, rad.
        fti_amplitude_rad: The same for the FTi, rad.
        thc_drive_mv: ThC motor-neuron voltage from its active half, mV.
        thc_tonic_mv: ThC motor-neuron tonic drive per unit descending command, mV.
        fti_drive_mv: FTi motor-neuron voltage from its active half, mV.
        fti_tonic_mv: FTi motor-neuron tonic drive, mV.
        ctr_lift_mv: CTr levator voltage from the levation half, mV.
        ctr_depress_mv: CTr depressor voltage from the depression half, mV.
        ctr_tonic_mv: CTr motor-neuron tonic drive, mV.
        slow_shunt_g_us: Conductance of the shunting synapse from ``descending.slow`` onto
            the ThC motor neurons, uS (how much a weak command slows and shortens strides).
        nsi_gain: Gain of the swing NSIs onto the motor neurons.
        hc_tau_h_ms: NaP inactivation time scale of the half-centres, ms (sets their
            free-running period).
        mis_gain: Gain of ``moving in stance`` onto the stance timing interneurons (low: it
            holds a stance half but cannot turn a swing half back).
        timing_gain: Gain of a timing interneuron onto the half it turns on.
        timing_gate_g_us: Conductance of its gate onto the other half, uS (weak: a deeply
            hyperpolarised NaP neuron recovers and rebounds).
        rule1_g_us: Conductance of the Cruse rule 1 gate from the posterior ipsilateral
            neighbour, uS.
        rule1_contralateral_g_us: The same from the contralateral neighbour, uS.
        dt_ms: Euler step the network is built for, ms.
    """

    angle_code_mv_per_rad: float
    thc_amplitude_rad: float
    fti_amplitude_rad: float
    thc_drive_mv: float
    thc_tonic_mv: float
    fti_drive_mv: float
    fti_tonic_mv: float
    ctr_lift_mv: float
    ctr_depress_mv: float
    ctr_tonic_mv: float
    slow_shunt_g_us: float
    nsi_gain: float
    hc_tau_h_ms: float
    mis_gain: float
    timing_gain: float
    timing_gate_g_us: float
    rule1_g_us: float
    rule1_contralateral_g_us: float
    dt_ms: float


@dataclass(frozen=True, eq=False)
class WalkerNetwork:
    """The built network and the indices the walker reads and drives (resolved once).

    Attributes:
        network: The SNS network.
        names: Neuron names.
        wiring: One line per synapse: what it computes.
        descending: (4,) the descending neurons, in :data:`DESCENDING` order.
        meas: (6, 2) ThC and FTi measured-angle neurons per leg.
        velocity: (6, 2) ``vel+``, ``vel-`` per leg.
        mis: (6,) moving-in-stance neurons.
        pep_reached: (6,) PEP-reached neurons.
        ctr_motor: (6, 2) CTr ``mn+``, ``mn-`` (the reflex's targets).
        motor: (18, 2) motor-neuron pairs in servo order (leg-major ThC, CTr, FTi), columns
            ``mn+`` (extensor) and ``mn-`` (flexor).
        ctr_halves: (6, 2) CTr ``hc+`` (levate, swing) and ``hc-`` (depress, stance).
        half_centres: (6, 3, 2) every joint's ``hc+``, ``hc-``.
        decision: (6, 2, 2) ThC and FTi ``dec+``, ``dec-``.
    """

    network: SNSNetwork
    names: tuple[str, ...]
    wiring: tuple[str, ...]
    descending: np.ndarray
    meas: np.ndarray
    velocity: np.ndarray
    mis: np.ndarray
    pep_reached: np.ndarray
    ctr_motor: np.ndarray
    motor: np.ndarray
    ctr_halves: np.ndarray
    half_centres: np.ndarray
    decision: np.ndarray


def stance_command(leg: int, descending: str) -> float:
    """Signed share of full stance ThC speed one descending neuron asks of a leg (- retracts).

    Forward walking retracts every stance leg; turning left protracts the left legs in stance
    and retracts the right ones (every leg taken as equally far from the body's centre).
    """
    side = 1.0 if LEG_NAMES[leg].startswith("L") else -1.0
    return {"forward": -1.0, "backward": 1.0, "left": side, "right": -side}[descending]


def _half_centre(b: NetworkBuilder, prefix: str, design: NetworkDesign) -> None:
    hc = half_center_oscillator(tau_h_max=design.hc_tau_h_ms, R=R_MV)
    fields = {name: float(getattr(hc.neurons, name)[0]) for name in
              ("c_mem", "g_mem", "g_nap", "e_nap", "k_m", "slope_m", "e_m", "k_h", "slope_h",
               "e_h", "tau_h_max")}
    b.neuron(f"{prefix}.hc+", **fields)
    b.neuron(f"{prefix}.hc-", **fields)
    inhibit = hc.connections[0].synapse
    b.connect(f"{prefix}.hc+", f"{prefix}.hc-", inhibit)
    b.connect(f"{prefix}.hc-", f"{prefix}.hc+", inhibit)


def _timing(b: NetworkBuilder, pre: str, half: str, other: str, design: NetworkDesign) -> None:
    """A timing interneuron turns the half-centre its way: excites one half, gates the other."""
    b.connect(pre, half, excite(design.timing_gain, "timing: turn the half-centre"))
    b.connect(pre, other, gate("timing: release the other half", design.timing_gate_g_us))


def _full_joint(b: NetworkBuilder, leg: int, joint: str, design: NetworkDesign) -> None:
    """The ThC / FTi joint network of one leg (see the module docstring)."""
    name = LEG_NAMES[leg]
    p = f"{name}.{joint}"
    leg_p = name
    a = design.angle_code_mv_per_rad
    if joint == "ThC":
        amplitude, drive, tonic = design.thc_amplitude_rad, design.thc_drive_mv, 0.0
        sign = 1.0
    else:
        amplitude, drive, tonic = design.fti_amplitude_rad, design.fti_drive_mv, design.fti_tonic_mv
        # Walking forward the front legs flex their FTi in stance, the others extend it.
        sign = 1.0 if leg in FRONT else -1.0
    _half_centre(b, p, design)
    b.neuron(f"{p}.meas", bias=HALF_R)
    for which in ("aep", "pep"):
        b.neuron(f"{p}.{which}", bias=HALF_R)
        for command in DESCENDING:
            theta = sign * amplitude * stance_command(leg, command)  # the PEP's side
            shift = a * (theta if which == "pep" else -theta)
            b.connect(f"descending.{command}", f"{p}.{which}",
                      offset_shift(shift, f"intended {which.upper()}"))
    for d in ("+", "-"):
        b.neuron(f"{p}.dec{d}")
        b.neuron(f"{p}.st{d}")
        b.neuron(f"{p}.sw{d}")
        b.neuron(f"{p}.nsi{d}")
        b.neuron(f"{p}.mn{d}", bias=tonic)
    # Decision: dec+ (stance moves the joint +) when the intended PEP lies beyond the AEP.
    plus, minus = comparator(0.5, "decision: PEP beyond AEP")
    for d, hi, lo in (("+", "pep", "aep"), ("-", "aep", "pep")):
        b.connect(f"{p}.{hi}", f"{p}.dec{d}", plus)
        b.connect(f"{p}.{lo}", f"{p}.dec{d}", minus)
    b.connect(f"{p}.dec+", f"{p}.dec-", gate("decision: mutual inhibition", 1.0))
    b.connect(f"{p}.dec-", f"{p}.dec+", gate("decision: mutual inhibition", 1.0))
    for d, o in (("+", "-"), ("-", "+")):
        # Stance timing to the half that moves the joint the stance way.
        b.connect(f"{leg_p}.mis", f"{p}.st{d}",
                  excite(design.mis_gain, "stance timing: moving in stance"))
        b.connect(f"{leg_p}.aep_reached", f"{p}.st{d}", excite(1.0, "stance timing: AEP reached"))
        b.connect(f"{p}.dec{o}", f"{p}.st{d}", gate("decision: stance moves the other way"))
        b.connect(f"{leg_p}.pep_reached", f"{p}.st{d}", gate("PEP reached ends stance"))
        _timing(b, f"{p}.st{d}", f"{p}.hc{d}", f"{p}.hc{o}", design)
        # Swing timing to the half that moves it the swing way.
        b.connect(f"{leg_p}.pep_reached", f"{p}.sw{d}", excite(1.0, "swing timing: PEP reached"))
        b.connect(f"{p}.dec{d}", f"{p}.sw{d}", gate("decision: swing moves the other way"))
        b.connect(f"{leg_p}.aep_reached", f"{p}.sw{d}", gate("AEP reached ends swing"))
        _timing(b, f"{p}.sw{d}", f"{p}.hc{d}", f"{p}.hc{o}", design)
        # Swing NSI: the distance still to go to the intended AEP, this way.
        plus, minus = comparator(0.5, "swing NSI: intended AEP vs measured angle")
        hi, lo = ("aep", "meas") if d == "+" else ("meas", "aep")
        b.connect(f"{p}.{hi}", f"{p}.nsi{d}", plus)
        b.connect(f"{p}.{lo}", f"{p}.nsi{d}", minus)
        b.connect(f"{p}.dec{d}", f"{p}.nsi{d}", gate("decision: this way is the stance way"))
        b.connect(f"{p}.hc{o}", f"{p}.nsi{d}", gate("stance half active"))
        # Motor neurons: the active half sets angle and speed, the NSI adds the remaining gap.
        b.connect(f"{p}.hc{d}", f"{p}.mn{d}", excite(drive / R_MV, "half-centre drive"))
        b.connect(f"{p}.nsi{d}", f"{p}.mn{d}", excite(design.nsi_gain, "swing NSI"))
        if joint == "ThC":
            for which in ("+", "-"):
                b.connect(f"{leg_p}.stroke{which}", f"{p}.mn{d}",
                          excite(design.thc_tonic_mv / R_MV, "tonic drive (stance speed)"))
            # A weaker command divides the ThC drive: slower, shorter strides.
            b.connect("descending.slow", f"{p}.mn{d}", SynapseDesign(
                design.slow_shunt_g_us, 0.0, 0.0, R_MV, "division: weak command, slow stride"))


def _ctr_joint(b: NetworkBuilder, leg: int, design: NetworkDesign) -> None:
    """The reduced CTr network: depress in stance, levate in swing."""
    name = LEG_NAMES[leg]
    p = f"{name}.CTr"
    _half_centre(b, p, design)
    b.neuron(f"{p}.st")
    b.neuron(f"{p}.sw")
    b.neuron(f"{p}.mn+", bias=design.ctr_tonic_mv)
    b.neuron(f"{p}.mn-", bias=design.ctr_tonic_mv)
    b.connect(f"{name}.mis", f"{p}.st", excite(design.mis_gain, "stance timing: moving in stance"))
    b.connect(f"{name}.aep_reached", f"{p}.st", excite(1.0, "stance timing: AEP reached"))
    b.connect(f"{name}.pep_reached", f"{p}.st", gate("PEP reached ends stance"))
    b.connect(f"{name}.pep_reached", f"{p}.sw", excite(1.0, "swing timing: PEP reached"))
    b.connect(f"{name}.aep_reached", f"{p}.sw", gate("AEP reached ends swing"))
    _timing(b, f"{p}.st", f"{p}.hc-", f"{p}.hc+", design)
    _timing(b, f"{p}.sw", f"{p}.hc+", f"{p}.hc-", design)
    b.connect(f"{p}.hc+", f"{p}.mn+", excite(design.ctr_lift_mv / R_MV, "levation half"))
    b.connect(f"{p}.hc-", f"{p}.mn-", excite(design.ctr_depress_mv / R_MV, "depression half"))


def _leg_level(b: NetworkBuilder, leg: int) -> None:
    """One leg's neurons: moving in stance, PEP / AEP reached, its stance command."""
    name = LEG_NAMES[leg]
    for neuron in ("mis", "vel+", "vel-", "pep+", "pep-", "aep+", "aep-"):
        b.neuron(f"{name}.{neuron}")
    # The reached neurons are detectors: biased below rest, they turn on only when their
    # comparators (or, for PEP, Cruse rule 2) drive them past half the range.
    for neuron in ("pep_reached", "aep_reached"):
        b.neuron(f"{name}.{neuron}", bias=-HALF_R)
    # The leg's own stance command |sum of s(leg, d) x descending d|, split into its two
    # rectified signs: the ThC's stance speed follows it, so on a curve the inner legs'
    # shorter strides take as long as the outer legs' longer ones.
    for which, sign in (("+", 1.0), ("-", -1.0)):
        b.neuron(f"{name}.stroke{which}")
        plus = excite(1.0, f"stance command {which}: descending")
        minus = subtraction_synapse(plus)
        minus = SynapseDesign(minus.g_max, minus.delta_e, 0.0, R_MV,
                              f"stance command {which}: descending, subtracted")
        for command in DESCENDING:
            b.connect(f"descending.{command}", f"{name}.stroke{which}",
                      plus if sign * stance_command(leg, command) > 0 else minus)


def _leg_wiring(b: NetworkBuilder, leg: int) -> None:
    name = LEG_NAMES[leg]
    thc = f"{name}.ThC"
    b.connect(f"{thc}.dec-", f"{name}.vel+", gate("ThC speed against the stance way"))
    b.connect(f"{thc}.dec+", f"{name}.vel-", gate("ThC speed against the stance way"))
    for d in ("+", "-"):
        b.connect(f"{name}.vel{d}", f"{name}.mis", excite(1.0, "moving in stance: velocity"))
    # A lifted leg is not in stance, however its tarsus is still bent as it lifts off.
    b.connect(f"{name}.CTr.hc+", f"{name}.mis", gate("leg lifted"))
    # PEP reached: the ThC past its intended PEP in the stance way (decision-gated).
    for stage, ref in (("pep", "pep"), ("aep", "aep")):
        plus, minus = comparator(0.5, f"ThC angle past intended {stage.upper()}")
        b.connect(f"{thc}.meas", f"{name}.{stage}+", plus)
        b.connect(f"{thc}.{ref}", f"{name}.{stage}+", minus)
        b.connect(f"{thc}.{ref}", f"{name}.{stage}-", plus)
        b.connect(f"{thc}.meas", f"{name}.{stage}-", minus)
        for d in ("+", "-"):
            b.connect(f"{name}.{stage}{d}", f"{name}.{stage}_reached",
                      excite(4.0, f"{stage.upper()} reached"))
    # The PEP is reached moving the stance way, the AEP moving the swing way.
    b.connect(f"{thc}.dec-", f"{name}.pep+", gate("PEP lies the other way"))
    b.connect(f"{thc}.dec+", f"{name}.pep-", gate("PEP lies the other way"))
    b.connect(f"{thc}.dec+", f"{name}.aep+", gate("AEP lies the other way"))
    b.connect(f"{thc}.dec-", f"{name}.aep-", gate("AEP lies the other way"))


def build_walker_network(design: NetworkDesign) -> WalkerNetwork:
    """The whole walker network (see the module docstring)."""
    b = NetworkBuilder()
    for command in DESCENDING:
        b.neuron(f"descending.{command}")
    # "slow": active without a command, silenced by a full one (any direction).
    b.neuron("descending.slow", bias=R_MV)
    for command in DESCENDING:
        b.connect(f"descending.{command}", "descending.slow",
                  SynapseDesign(0.5, DELTA_E_INHIBITORY_MV, 0.0, R_MV,
                                "inversion: R at no command, 0 at a full one"))
    for leg in range(N_LEGS):
        _leg_level(b, leg)
    for leg in range(N_LEGS):
        _full_joint(b, leg, "ThC", design)
        _ctr_joint(b, leg, design)
        _full_joint(b, leg, "FTi", design)
        _leg_wiring(b, leg)
    for leg in range(N_LEGS):
        for other, g_us in ((POSTERIOR[leg], design.rule1_g_us),
                            (CONTRALATERAL[leg], design.rule1_contralateral_g_us)):
            if other >= 0:
                b.connect(f"{LEG_NAMES[other]}.CTr.hc+", f"{LEG_NAMES[leg]}.pep_reached",
                          gate("Cruse rule 1: neighbour lifted", g_us))
    network = b.build(design.dt_ms)

    def idx(pattern: str) -> np.ndarray:
        return np.array([b.index(pattern.format(leg=name)) for name in LEG_NAMES])

    motor = np.stack([[b.index(f"{name}.{joint}.mn{d}") for d in ("+", "-")]
                      for name in LEG_NAMES for joint in ("ThC", "CTr", "FTi")])
    return WalkerNetwork(
        network=network,
        names=tuple(b.names),
        wiring=tuple(b.describe()),
        descending=np.array([b.index(f"descending.{c}") for c in DESCENDING]),
        meas=np.stack([idx("{leg}.ThC.meas"), idx("{leg}.FTi.meas")], axis=1),
        velocity=np.stack([idx("{leg}.vel+"), idx("{leg}.vel-")], axis=1),
        mis=idx("{leg}.mis"),
        pep_reached=idx("{leg}.pep_reached"),
        ctr_motor=np.stack([idx("{leg}.CTr.mn+"), idx("{leg}.CTr.mn-")], axis=1),
        motor=motor,
        ctr_halves=np.stack([idx("{leg}.CTr.hc+"), idx("{leg}.CTr.hc-")], axis=1),
        half_centres=np.stack([np.stack([idx(f"{{leg}}.{j}.hc+"), idx(f"{{leg}}.{j}.hc-")],
                                        axis=1) for j in ("ThC", "CTr", "FTi")], axis=1),
        decision=np.stack([np.stack([idx(f"{{leg}}.{j}.dec+"), idx(f"{{leg}}.{j}.dec-")],
                                    axis=1) for j in FULL_JOINTS], axis=1),
    )
