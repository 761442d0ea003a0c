"""Reference joint trajectories from inverse kinematics of a stereotyped leg-tip path.

The decentralized-Walknet paper tunes its leg networks against joint traces obtained by
inverse kinematics of a periodic tip path per leg, the same for every cycle. This module
builds that path in the thorax frame around each foot's resting position and solves the
leg's three actuated joints (ThC, CTr, FTi; the passive tarsus held at rest) for it with
damped least squares on the MuJoCo model itself, so the reference is exact for the body
that walks.

One cycle, ``tau`` in [0, 1), starts at the anterior extreme position (AEP):

* stance, ``tau`` in [0, duty): the tip moves straight back on the ground, AEP to PEP, at
  constant speed (early stance is the first half of it, late stance the second);
* early swing, the first ``early_swing`` share of the swing: the tip rises while it drifts a
  little further back (``overshoot`` of the stride), so the coxa reaches its most retracted
  angle at the end of early swing, as in the paper's front leg;
* late swing: the tip swings forward to the AEP and comes down onto the ground.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from locomotor.bodies.contract import require_leg_count
from locomotor.bodies.legs import JOINT_NAMES, LEG_NAMES
from locomotor.parameters import param
from locomotor.sim.kinematics import LegKinematics
from locomotor.sim.model import HexapodModel

EARLY_STANCE, LATE_STANCE, EARLY_SWING, LATE_SWING = range(4)
PHASE_NAMES = ("early_stance", "late_stance", "early_swing", "late_swing")
# Walknet is a hexapod's controller: its leg networks, tip path and coordination rules are
# written for the six legs L1..R3 of three joints each.
N_LEGS, N_JOINTS, N_PHASES = len(LEG_NAMES), len(JOINT_NAMES), len(PHASE_NAMES)


@dataclass(frozen=True)
class TipPath:
    """The stereotyped tip path, in body lengths and shares of the cycle.

    Attributes:
        stride_bl: AEP to PEP distance, body lengths.
        lift_bl: Peak tip height above the ground in swing, body lengths.
        duty: Share of the cycle in stance, in (0, 1).
        early_swing: Share of the swing spent lifting (early swing), in (0, 1).
        overshoot: How far the tip drifts back behind the PEP in early swing, share of
            the stride, >= 0.
        shift_bl: (3,) fore-aft shift of the stride's centre from the resting foot for front,
            middle and hind legs, body lengths (positive forward).
    """

    stride_bl: float = param(0.22, unit="body lengths", low=0.0, high=1.0, low_open=True,
                             high_open=True)
    lift_bl: float = param(0.08, unit="body lengths", low=0.0, high=0.5, low_open=True,
                           high_open=True)
    duty: float = param(0.5, low=0.0, high=1.0, low_open=True, high_open=True)
    early_swing: float = param(0.35, low=0.0, high=1.0, low_open=True, high_open=True)
    overshoot: float = param(0.08, low=0.0, high=0.5, high_open=True)
    shift_bl: tuple[float, float, float] = param((0.0, 0.0, 0.0), unit="body lengths",
                                                 low=-0.5, high=0.5, low_open=True,
                                                 high_open=True)

    def __post_init__(self) -> None:
        for name, low, high in (
            ("stride_bl", 0.0, 1.0),
            ("lift_bl", 0.0, 0.5),
            ("duty", 0.0, 1.0),
            ("early_swing", 0.0, 1.0),
        ):
            value = getattr(self, name)
            if not (isinstance(value, int | float) and low < value < high):
                raise ValueError(f"{name} = {value!r}: expected a number in ({low}, {high})")
        if not (isinstance(self.overshoot, int | float) and 0.0 <= self.overshoot < 0.5):
            raise ValueError(f"overshoot = {self.overshoot!r}: expected a number in [0, 0.5)")
        shift = tuple(float(v) for v in self.shift_bl)
        if len(shift) != 3 or not all(abs(v) < 0.5 for v in shift):
            raise ValueError(f"shift_bl = {self.shift_bl!r}: expected 3 numbers in (-0.5, 0.5)")
        object.__setattr__(self, "shift_bl", shift)

    def phase_starts(self) -> np.ndarray:
        """(5,) cycle share at which each phase starts, then 1.0."""
        swing = 1.0 - self.duty
        return np.array(
            [0.0, 0.5 * self.duty, self.duty, self.duty + self.early_swing * swing, 1.0]
        )

    def offsets(self, tau: np.ndarray, body_length: float) -> np.ndarray:
        """(T, 2) tip offset (forward, up) from the stride's centre at cycle shares ``tau``, m."""
        tau = np.mod(np.asarray(tau, dtype=float), 1.0)
        half = 0.5 * self.stride_bl * body_length
        back = half + self.overshoot * self.stride_bl * body_length
        lift = self.lift_bl * body_length
        out = np.zeros((tau.size, 2))
        stance = tau < self.duty
        out[stance, 0] = half - 2.0 * half * tau[stance] / self.duty
        swing = ~stance
        s = (tau[swing] - self.duty) / (1.0 - self.duty)  # 0..1 over the swing
        early = s < self.early_swing
        u_early = s[early] / self.early_swing
        u_late = (s[~early] - self.early_swing) / (1.0 - self.early_swing)
        x = np.empty(s.size)
        z = np.empty(s.size)
        # Early swing: ease from -half back to -back (zero speed at its end) while rising.
        x[early] = -half - (back - half) * np.sin(0.5 * math.pi * u_early)
        z[early] = lift * np.sin(0.5 * math.pi * u_early)
        # Late swing: from -back forward to +half (cosine ease) while coming down.
        x[~early] = -back + (back + half) * 0.5 * (1.0 - np.cos(math.pi * u_late))
        z[~early] = lift * np.cos(0.5 * math.pi * u_late)
        out[swing, 0] = x
        out[swing, 1] = z
        return out


@dataclass(frozen=True)
class LegReference:
    """Reference joint trajectories of all six legs over one cycle.

    Attributes:
        path: The tip path they were solved for.
        tau: (T,) cycle shares of the samples, uniform in [0, 1).
        joints: (T, 6, 3) joint angles, rad, [sample, leg, joint].
        tips: (T, 6, 3) tip position in the thorax frame the angles reach, m.
        targets: (T, 6, 3) tip positions asked for, m.
    """

    path: TipPath
    tau: np.ndarray
    joints: np.ndarray
    tips: np.ndarray
    targets: np.ndarray

    @property
    def max_tip_error(self) -> float:
        """Largest distance between a reached and a requested tip position, m."""
        return float(np.linalg.norm(self.tips - self.targets, axis=-1).max())

    def at(self, tau: np.ndarray) -> np.ndarray:
        """(T, 6, 3) joint angles at cycle shares ``tau`` (linear interpolation, periodic)."""
        tau = np.mod(np.asarray(tau, dtype=float), 1.0)
        grid = np.concatenate([self.tau, [1.0]])
        values = np.concatenate([self.joints, self.joints[:1]], axis=0)
        flat = values.reshape(len(grid), -1)
        out = np.stack([np.interp(tau, grid, flat[:, k]) for k in range(flat.shape[1])], axis=1)
        return out.reshape(tau.size, *self.joints.shape[1:])

    def phase_of(self, tau: np.ndarray) -> np.ndarray:
        """Phase index (EARLY_STANCE..LATE_SWING) of each cycle share."""
        starts = self.path.phase_starts()
        return np.searchsorted(starts, np.mod(tau, 1.0), side="right") - 1


def solve_reference(
    hexapod: HexapodModel, path: TipPath, n_samples: int = 200, iterations: int = 50
) -> LegReference:
    """Solve every leg's joints for the tip path by damped least squares.

    Args:
        hexapod: The compiled body (its world does not matter: the thorax is held still).
        path: The tip path.
        n_samples: Samples per cycle.
        iterations: Most Gauss-Newton iterations per sample (warm-started from the last).

    Returns:
        The reference.

    Raises:
        ValueError: On a body without six legs, a bad ``n_samples`` or a path the legs
            cannot reach (tip error above 2% of the body length).
    """
    require_leg_count(hexapod.body.leg_names, N_LEGS, "solve_reference",
                      "the tip path shifts a hexapod's front, middle and hind legs")
    if not (isinstance(n_samples, int) and n_samples >= 8):
        raise ValueError(f"n_samples = {n_samples!r}: expected an integer >= 8")
    spec = hexapod.spec
    kinematics = LegKinematics(hexapod)
    tau = np.arange(n_samples) / n_samples
    offsets = path.offsets(tau, spec.body_length)
    targets = np.repeat(kinematics.rest_feet[None], n_samples, axis=0)
    for leg in range(N_LEGS):
        targets[:, leg, 0] += path.shift_bl[leg % 3] * spec.body_length + offsets[:, 0]
        targets[:, leg, 2] += offsets[:, 1]
    joints = np.zeros((n_samples, N_LEGS, N_JOINTS))
    tips = np.zeros_like(targets)
    for leg in range(N_LEGS):
        # Two sweeps: the second starts the first sample from where the cycle ended.
        joints[:, leg], tips[:, leg] = kinematics.solve(
            leg, targets[:, leg], iterations=iterations, sweeps=2
        )
    reference = LegReference(path=path, tau=tau, joints=joints, tips=tips, targets=targets)
    if reference.max_tip_error > 0.02 * spec.body_length:
        raise ValueError(
            f"path: the legs cannot reach the tip path (largest tip error "
            f"{reference.max_tip_error / spec.body_length:.3f} body lengths); shorten "
            "stride_bl or lift_bl"
        )
    return reference
