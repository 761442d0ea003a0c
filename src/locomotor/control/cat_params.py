"""Parameters of the cat's spinal controller, and the files that carry them.

Three groups, as the neuromusculoskeletal quadruped paper tunes them (its section VI-A):

- the **rhythm generators** (:class:`CatRhythmParams`): one two-unit Matsuoka oscillator
  per leg (eqs. 5-7), their coupling between legs and their feedback gains from foot
  load and hip (shoulder) angle, tuned by a single-objective GA (``studies/cat-rg-ga.toml``);
- the **pattern formation** (:class:`CatPatternParams`): ``phi`` and ``psi`` of the eight
  PF neurons of eqs. 14-19 and 10-13 (forelimb SF, SE, EE, EF, WE, WF; hindlimb IP, BFP);
- the **motor neurons** (:class:`CatMotorParams`): the gains, offsets and constants of
  eqs. 10-19 in the swing, and of the stance structure of the paper's fig. 6b.

NSGA-II tunes 32 of them (``studies/cat-spinal-nsga2.toml``): the 16 PF parameters and 16
MN gains; the rest are our choices (docs/cat.md).
Left and right legs share every parameter.

A parameter file (:func:`load_params`) is JSON with the three groups as objects whose keys
are exactly the fields of their class; :data:`BUILTIN_PARAMS` is the one shipped with the
package, the best walk of ``studies/cat-grounds-cma.toml`` (tuned on every ground at once).
"""

from __future__ import annotations

import dataclasses
import json
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any

from locomotor.parameters import check_fields, param

FORE_MUSCLES = ("SF", "SE", "EE", "EF", "WE", "WF")
"""A forelimb's muscles (the paper's eqs. 14-19)."""

HIND_MUSCLES = ("BFA", "IP", "VA", "BFP", "TA", "SOL")
"""A hindlimb's muscles: the paper's eqs. 10-13, and the ankle pair we add (TA, SOL)."""

PF_NEURONS = ("SF", "SE", "EE", "EF", "WE", "WF", "IP", "BFP")
"""The PF neurons whose outputs ``Y`` the motor neurons read (named as in eqs. 10-19)."""


def _gain(default: float, low: float = -20.0, high: float = 20.0) -> Any:
    return param(default, low=low, high=high)


def _excitation(default: float) -> Any:
    return param(default, low=-1.0, high=1.0)


@dataclass(frozen=True)
class CatRhythmParams:
    """The four legs' rhythm generators and the rules of their phases.

    Attributes:
        tonic: Tonic drive of every half-centre (eq. 5's ``upsilon``).
        inhibition: Mutual inhibition of a leg's extensor and flexor half-centres.
        adaptation: Self-adaptation gain ``b``.
        tau_s: Membrane time constant ``tau``, s.
        adaptation_tau_s: Adaptation time constant ``T``, s.
        frequency_gain: ``tau_f`` of eqs. 5-6: every period scales as its inverse.
        left_right: Inhibition between the same half-centres of a girdle's two legs.
        fore_hind: Inhibition of a hind leg's half-centres by the same ones of the fore leg
            on its side.
        hind_fore: Inhibition of a fore leg's half-centres by the same ones of the hind leg
            on its side (set unequal to ``fore_hind``, the pair can lock out of anti-phase:
            the quarter-cycle lags of a walk).
        diagonal: Inhibition between the same half-centres of diagonal legs (negative:
            excitation, which locks a trot).
        load_gain: Foot load (share of its standing load) onto the extensor
            half-centre, and with the opposite sign onto the flexor: a loaded leg stays
            in stance.
        hip_gain: Retraction of the hip (shoulder) from rest, rad, onto the flexor, and
            with the opposite sign onto the extensor: a leg far back starts its swing.
        min_stance_s: Shortest stance: the flexor half-centre cannot end one sooner, s.
        min_swing_s: Shortest swing, s.
        max_swing_s: Longest swing: a swing that has neither landed nor reached its
            touch-down angle ends after this, s.
        load_threshold: Foot load (share of its standing load) that ends a swing.
        touchdown_rad: A fore leg's shoulder protraction from rest at which its swing ends
            without ground contact.
        landing_rad: The least shoulder protraction from rest at which a fore foot's
            landing ends a swing (a foot that touches down further back, stubbing, swings
            on), rad.
        hind_touchdown_rad: The same as ``touchdown_rad`` for a hind leg's hip (the two
            joints differ: the hind legs' hips swing through a smaller angle).
        hind_landing_rad: The same as ``landing_rad`` for a hind leg's hip.
        max_liftoff_load: The most load (share of its standing load) a leg may
            still carry when it lifts off.
        lone_swing: Whether a leg lifts off only while all three others stand (a walk, one
            leg in the air at a time); otherwise only its two neighbours must stand.
        swing_s: Nominal swing duration ``T_swing``: the PF state runs from 0 to 1 in it, s.
        settle_s: The cat stands on its standing excitation this long before stepping, s.
    """

    tonic: float = param(1.0, low=0.0, high=10.0, low_open=True)
    inhibition: float = param(2.0, low=0.0, high=10.0)
    adaptation: float = param(2.5, low=0.0, high=10.0)
    tau_s: float = param(0.04, unit="s", low=0.001, high=1.0)
    adaptation_tau_s: float = param(0.4, unit="s", low=0.001, high=5.0)
    frequency_gain: float = param(1.0, low=0.05, high=20.0)
    left_right: float = _gain(0.6, -5.0, 5.0)
    fore_hind: float = _gain(0.6, -5.0, 5.0)
    hind_fore: float = _gain(0.6, -5.0, 5.0)
    diagonal: float = _gain(0.0, -5.0, 5.0)
    load_gain: float = _gain(0.5, -10.0, 10.0)
    hip_gain: float = _gain(1.0, -10.0, 10.0)
    min_stance_s: float = param(0.15, unit="s", low=0.0, high=2.0)
    min_swing_s: float = param(0.12, unit="s", low=0.0, high=2.0)
    max_swing_s: float = param(10.0, unit="s", low=0.0, high=10.0, low_open=True)
    load_threshold: float = param(0.1, low=0.0, high=5.0)
    touchdown_rad: float = param(0.3, unit="rad", low=0.0, high=3.0)
    landing_rad: float = param(-3.0, unit="rad", low=-3.0, high=3.0)
    hind_touchdown_rad: float = param(0.3, unit="rad", low=0.0, high=3.0)
    hind_landing_rad: float = param(-3.0, unit="rad", low=-3.0, high=3.0)
    max_liftoff_load: float = param(1.0, low=0.0, high=10.0)
    lone_swing: bool = False
    swing_s: float = param(0.25, unit="s", low=0.01, high=2.0)
    settle_s: float = param(0.3, unit="s", low=0.0, high=10.0)

    def __post_init__(self) -> None:
        check_fields(self)
        if self.max_swing_s < self.min_swing_s:
            raise ValueError(f"CatRhythmParams.max_swing_s = {self.max_swing_s!r}: expected "
                             f">= min_swing_s = {self.min_swing_s!r} s")


@dataclass(frozen=True)
class CatPatternParams:
    """``phi`` (0 to 30: where in the step) and ``psi`` (0 to 50: how long) of each PF neuron.

    Attributes:
        mu: The bump's half width per unit ``w`` (``psi / 50``), in swings.
        phi_SF: Where in the swing the shoulder flexor's PF neuron fires (30: at its start).
        psi_SF: How long it fires (50: the widest bump).
        phi_SE: The same of the shoulder extensor's PF neuron.
        psi_SE: Its width.
        phi_EE: The same of the elbow extensor's PF neuron.
        psi_EE: Its width.
        phi_EF: The same of the elbow flexor's PF neuron.
        psi_EF: Its width.
        phi_WE: The same of the wrist extensor's PF neuron.
        psi_WE: Its width.
        phi_WF: The same of the wrist flexor's PF neuron.
        psi_WF: Its width.
        phi_IP: The same of the hip flexor's PF neuron (read by BFA, IP and VA).
        psi_IP: Its width.
        phi_BFP: The same of the PF neuron of BFP (read by BFP, TA and SOL).
        psi_BFP: Its width.
    """

    mu: float = param(0.5, low=0.0, high=5.0, low_open=True)
    phi_SF: float = param(21.0, low=0.0, high=30.0)
    psi_SF: float = param(20.0, low=0.0, high=50.0, low_open=True)
    phi_SE: float = param(5.0, low=0.0, high=30.0)
    psi_SE: float = param(20.0, low=0.0, high=50.0, low_open=True)
    phi_EE: float = param(10.0, low=0.0, high=30.0)
    psi_EE: float = param(15.0, low=0.0, high=50.0, low_open=True)
    phi_EF: float = param(24.0, low=0.0, high=30.0)
    psi_EF: float = param(15.0, low=0.0, high=50.0, low_open=True)
    phi_WE: float = param(10.0, low=0.0, high=30.0)
    psi_WE: float = param(15.0, low=0.0, high=50.0, low_open=True)
    phi_WF: float = param(24.0, low=0.0, high=30.0)
    psi_WF: float = param(15.0, low=0.0, high=50.0, low_open=True)
    phi_IP: float = param(21.0, low=0.0, high=30.0)
    psi_IP: float = param(20.0, low=0.0, high=50.0, low_open=True)
    phi_BFP: float = param(24.0, low=0.0, high=30.0)
    psi_BFP: float = param(15.0, low=0.0, high=50.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class CatMotorParams:
    """The motor neurons: eqs. 10-19 in the swing, the force reflexes in stance.

    Every tone (``s0_X`` in swing, ``st_X`` in stance) is an offset from the muscle's
    excitation in the body's standing posture, ``S_stand``
    (:func:`~locomotor.bodies.cat.standing_excitation`): the paper leaves its tones ``S_0``
    to its supplementary material, and the standing excitation is the tone that holds our
    body up. Swing (``Y_X`` the output of PF neuron X, ``l_X`` the muscle's l_CE / L0,
    ``F`` the leg's load as a share of its standing load, the CT offsets
    ``l_CT`` 0 for now; ``S_stand`` added to each right-hand side)::

        S_BFA = s0_BFA - gy_BFA Y_IP + gl_BFA (l_BFA - loff_BFA)          (10)
        S_IP  = s0_IP  + gy_IP  Y_IP + gl_IP  (l_IP  - loff_IP)           (11)
        S_VA  = s0_VA  - gy_VA  Y_IP + c_VA                               (12)
        S_BFP = s0_BFP + gy_BFP Y_BFP - c_BFP + gf_BFP F                  (13)
        S_SF  = s0_SF  + gy_SF  Y_SF + gl_SF  (l_SF  - loff_SF)           (14)
        S_SE  = s0_SE  - gy_SE  Y_SE + gl_SE  (l_SE  - loff_SE)           (15)
        S_EE  = s0_EE  - gy_EE  Y_EE + gl_EE  Y_EE (l_EE - loff_EE)       (16)
        S_EF  = s0_EF  - gy_EF (1 - Y_EF) + gl_EF Y_EF (l_EF - loff_EF)   (17)
        S_WE  = s0_WE  + gy_WE  Y_WE                                      (18)
        S_WF  = s0_WF  + gy_WF (1 - Y_WF)                                 (19)
        S_TA  = s0_TA  + gy_TA  Y_BFP,   S_SOL = s0_SOL - gy_SOL Y_BFP    (ours)

    Stance (fig. 6b: positive force feedback ``F+`` onto the extensors, negative ``F-``
    onto the flexors, of the load above the standing one ``F = 1`` (a leg that has just
    landed keeps its standing tone until the weight comes onto it); and the stretch reflex
    of each support muscle (those that do not move the hip or shoulder: VA, TA, SOL, EE, EF,
    WE, WF) about its standing length ``rest`` and of its lengthening speed ``v_X`` (L0/s),
    which hold the leg's shape under load and damp it, while the hip and shoulder muscles
    propel)::

        S_X = S_stand,X + st_X + gfst_X max(F - 1, 0) [+ glst (l_X - rest_X) + gvst v_X
                                                        +- P_leg]

    (the bracket for the support muscles), with ``gfst_X`` > 0 for an extensor and < 0 for
    a flexor. A hip or shoulder extensor (BFA, BFP, SE) has instead its stance stretch
    reflex ``glpst (l_X - rest_X)``, whose reference its tone ``st_X`` shifts: the leg is
    swept back towards the posture the tones set; a hip or shoulder flexor (IP, SF) has
    ``glpst_flexor (l_X - rest_X)``. Stretch reflexes are modulated by the phase of the
    step in walking animals; with ``glpst_flexor`` small the flexors do not brake the
    leg's sweep back in stance. ``P_leg = gpost_roll roll s_leg + gpost_pitch pitch g_leg`` is
    the postural reflex (the trunk's roll and pitch from the IMU; ``s_leg`` +1 on the right
    and -1 on the left, ``g_leg`` +1 in front and -1 behind), added to the support
    extensors and taken from the support flexors: the legs on the side the trunk leans to
    extend. With ``gpost_roll_rate`` and ``gpost_pitch_rate`` (s, on the gyro's roll and
    pitch rates, rad/s) it also answers how fast the trunk tilts: a tilt reflex on the angle
    alone acts late, through the muscles' activation, and rocks the trunk from side to
    side. Every excitation is clipped to [0, 1].
    """

    s0_SF: float = _excitation(0.0)
    gy_SF: float = _gain(0.6)
    gl_SF: float = _gain(0.5)
    loff_SF: float = param(0.8, low=0.3, high=2.0)
    s0_SE: float = _excitation(0.0)
    gy_SE: float = _gain(0.3)
    gl_SE: float = _gain(0.5)
    loff_SE: float = param(0.8, low=0.3, high=2.0)
    s0_EE: float = _excitation(0.0)
    gy_EE: float = _gain(0.2)
    gl_EE: float = _gain(0.5)
    loff_EE: float = param(0.8, low=0.3, high=2.0)
    s0_EF: float = _excitation(0.0)
    gy_EF: float = _gain(0.4)
    gl_EF: float = _gain(0.5)
    loff_EF: float = param(0.8, low=0.3, high=2.0)
    s0_WE: float = _excitation(0.0)
    gy_WE: float = _gain(0.2)
    s0_WF: float = _excitation(0.0)
    gy_WF: float = _gain(0.0)
    s0_BFA: float = _excitation(0.0)
    gy_BFA: float = _gain(0.3)
    gl_BFA: float = _gain(0.5)
    loff_BFA: float = param(0.8, low=0.3, high=2.0)
    s0_IP: float = _excitation(0.0)
    gy_IP: float = _gain(0.7)
    gl_IP: float = _gain(0.5)
    loff_IP: float = param(0.8, low=0.3, high=2.0)
    s0_VA: float = _excitation(0.0)
    gy_VA: float = _gain(0.2)
    c_VA: float = _excitation(0.0)
    s0_BFP: float = _excitation(0.0)
    gy_BFP: float = _gain(0.5)
    c_BFP: float = _excitation(0.0)
    gf_BFP: float = _gain(0.0)
    s0_TA: float = _excitation(0.0)
    gy_TA: float = _gain(0.4)
    s0_SOL: float = _excitation(0.0)
    gy_SOL: float = _gain(0.2)
    glst: float = _gain(0.0)
    gvst: float = _gain(0.0)
    glpst: float = _gain(0.0)
    glpst_flexor: float = _gain(0.0)
    gpost_roll: float = _gain(0.0)
    gpost_pitch: float = _gain(0.0)
    gpost_roll_rate: float = _gain(0.0, -2.0, 2.0)
    gpost_pitch_rate: float = _gain(0.0, -2.0, 2.0)
    st_SF: float = _excitation(0.0)
    gfst_SF: float = _gain(-0.05)
    st_SE: float = _excitation(0.0)
    gfst_SE: float = _gain(0.1)
    st_EE: float = _excitation(0.0)
    gfst_EE: float = _gain(0.2)
    st_EF: float = _excitation(0.0)
    gfst_EF: float = _gain(-0.05)
    st_WE: float = _excitation(0.0)
    gfst_WE: float = _gain(0.1)
    st_WF: float = _excitation(0.0)
    gfst_WF: float = _gain(0.0)
    st_BFA: float = _excitation(0.0)
    gfst_BFA: float = _gain(0.1)
    st_IP: float = _excitation(0.0)
    gfst_IP: float = _gain(-0.05)
    st_VA: float = _excitation(0.0)
    gfst_VA: float = _gain(0.2)
    st_BFP: float = _excitation(0.0)
    gfst_BFP: float = _gain(0.1)
    st_TA: float = _excitation(0.0)
    gfst_TA: float = _gain(-0.05)
    st_SOL: float = _excitation(0.0)
    gfst_SOL: float = _gain(0.2)

    def __post_init__(self) -> None:
        check_fields(self)


@dataclass(frozen=True)
class CatSpinalParams:
    """Every parameter of the cat's spinal controller.

    Attributes:
        rhythm: The rhythm generators and phase rules.
        pattern: The PF neurons.
        motor: The motor neurons.
    """

    rhythm: CatRhythmParams = field(default_factory=CatRhythmParams)
    pattern: CatPatternParams = field(default_factory=CatPatternParams)
    motor: CatMotorParams = field(default_factory=CatMotorParams)


GROUPS: dict[str, type] = {"rhythm": CatRhythmParams, "pattern": CatPatternParams,
                           "motor": CatMotorParams}
"""The groups of a parameter file, by key."""

BUILTIN_PARAMS = "builtin:cat"
"""The parameter file shipped with the package (``spinal_params=builtin:cat``)."""

_BUILTIN_FILE = "cat_spinal/params.json"


def params_from_dict(values: object, source: str) -> CatSpinalParams:
    """The parameters a file's JSON object gives, every group and key checked.

    Raises:
        ValueError: A group or key is missing or unknown, or a value out of its range;
            the message names ``source`` and the key.
    """
    if not isinstance(values, dict):
        raise ValueError(f"{source}: expected a JSON object with keys {', '.join(GROUPS)}")
    _same_keys(source, values, tuple(GROUPS))
    groups = {}
    for group, cls in GROUPS.items():
        block = values[group]
        names = tuple(f.name for f in dataclasses.fields(cls))
        if not isinstance(block, dict):
            raise ValueError(f"{source}: {group}: expected an object with keys "
                             f"{', '.join(names)}")
        _same_keys(f"{source}: {group}", block, names)
        try:
            groups[group] = cls(**block)
        except ValueError as error:
            raise ValueError(f"{source}: {group}.{error}") from None
    return CatSpinalParams(**groups)


def _same_keys(where: str, block: dict, names: tuple[str, ...]) -> None:
    missing = [name for name in names if name not in block]
    if missing:
        raise ValueError(f"{where}: missing key {missing[0]!r} (expected keys "
                         f"{', '.join(names)})")
    extra = [key for key in block if key not in names]
    if extra:
        raise ValueError(f"{where}: unknown key {extra[0]!r} (expected keys "
                         f"{', '.join(names)})")


def params_to_dict(params: CatSpinalParams) -> dict[str, dict[str, float]]:
    """The JSON object of a parameter file."""
    return {group: dataclasses.asdict(getattr(params, group)) for group in GROUPS}


def load_params(source: str | Path) -> CatSpinalParams:
    """The parameters of a file, or of the shipped one (:data:`BUILTIN_PARAMS`).

    Raises:
        ValueError: No such file, not JSON, or keys or values as :func:`params_from_dict`.
    """
    if str(source) == BUILTIN_PARAMS:
        text = resources.files("locomotor").joinpath("data", _BUILTIN_FILE).read_text()
    else:
        path = Path(source)
        if not path.is_file():
            raise ValueError(f"{source}: no such parameter file (expected a JSON file or "
                             f"{BUILTIN_PARAMS})")
        text = path.read_text()
    try:
        values = json.loads(text)
    except json.JSONDecodeError as error:
        raise ValueError(f"{source}: not JSON ({error})") from None
    return params_from_dict(values, str(source))


def write_params(params: CatSpinalParams, path: str | Path) -> None:
    """Write a parameter file that :func:`load_params` reads back to ``params``."""
    Path(path).write_text(json.dumps(params_to_dict(params), indent=1, sort_keys=True) + "\n")
