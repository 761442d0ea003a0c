"""The planar CTr reflex of the Drosophibot walker, fitted from inverse kinematics.

Drosophibot keeps its stepping height level with an intraleg reflex: the CTr (depression)
angle follows the ThC and FTi angles,

    theta_CTr = theta_CTr,rest + k_ThC (theta_ThC - rest) + k_FTi (theta_FTi - rest),

whose gains come from the inverse kinematics of straight stance strokes in many directions
and of many lengths (the paper: 15 directions x 7 amplitudes), where the CTr angle turned
out to be a planar function of the other two. This module solves those strokes on the
body itself, fits the plane per leg by least squares (reporting R^2), and repeats the
paper's kinematic check (its fig. 3c): with the thorax at standing height, how far below
the ground plane the foot goes during the strokes when the CTr is held at rest, and when it
follows the reflex. Joint angles are relative to the resting posture (rest = 0).

On our bodies the ThC axis is vertical, so turning it moves the foot on a circle at one
height and the fit gives k_ThC = 0; only the FTi needs compensating. (Drosophibot's tilted
ThC axis couples it too.) The longest default stride, 0.2 body lengths, is what the
drosophibot preset's legs reach sideways.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass

import numpy as np

from locomotor.cache import cached_arrays
from locomotor.sim import kinematics as kinematics_module
from locomotor.sim.kinematics import LegKinematics
from locomotor.sim.model import HexapodModel


@dataclass(frozen=True)
class CtrReflex:
    """The fitted reflex and the kinematic check, per leg (L1..R3).

    Attributes:
        offset: (6,) CTr angle at ThC = FTi = rest, rad (theta_CTr,rest of the fit).
        k_thc: (6,) CTr change per ThC change.
        k_fti: (6,) CTr change per FTi change.
        r_squared: (6,) coefficient of determination of the fit.
        penetration_rest: (6,) deepest the foot goes below the ground plane with the CTr
            held at rest, share of the femur length.
        penetration_reflex: (6,) the same with the CTr following the reflex.
        n_strokes: Number of strokes fitted per leg (directions x amplitudes).
    """

    offset: np.ndarray
    k_thc: np.ndarray
    k_fti: np.ndarray
    r_squared: np.ndarray
    penetration_rest: np.ndarray
    penetration_reflex: np.ndarray
    n_strokes: int

    def ctr(self, thc: np.ndarray, fti: np.ndarray) -> np.ndarray:
        """(…, 6) CTr angles the reflex gives for ThC and FTi angles of shape (…, 6), rad."""
        return self.offset + self.k_thc * np.asarray(thc) + self.k_fti * np.asarray(fti)


def stance_strokes(
    kinematics: LegKinematics,
    leg: int,
    n_directions: int = 15,
    n_amplitudes: int = 7,
    max_stride_bl: float = 0.2,
    n_samples: int = 21,
) -> np.ndarray:
    """(directions x amplitudes, n_samples, 3) foot targets of straight strokes, m.

    Each stroke is a straight line on the ground through the leg's resting foot; the
    directions cover half a turn (a line and its reverse are the same stroke) and the
    stride lengths run from ``max_stride_bl / n_amplitudes`` to ``max_stride_bl`` body
    lengths.
    """
    body_length = kinematics.body_model.body.body_length
    rest = kinematics.rest_feet[leg]
    directions = np.arange(n_directions) * math.pi / n_directions
    strides = np.linspace(max_stride_bl / n_amplitudes, max_stride_bl, n_amplitudes)
    along = np.linspace(-0.5, 0.5, n_samples)
    strokes = []
    for direction in directions:
        unit = np.array([math.cos(direction), math.sin(direction), 0.0])
        for stride in strides:
            strokes.append(rest + (stride * body_length * along)[:, None] * unit)
    return np.array(strokes)


def _solve_from_the_middle(
    kinematics: LegKinematics, leg: int, stroke: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Solve a stroke outward from its middle (the resting foot, where rest solves it)."""
    middle = len(stroke) // 2
    back, back_feet = kinematics.solve(leg, stroke[middle::-1])
    ahead, ahead_feet = kinematics.solve(leg, stroke[middle:])
    return (np.concatenate([back[::-1], ahead[1:]]),
            np.concatenate([back_feet[::-1], ahead_feet[1:]]))


def fit_ctr_reflex(
    hexapod: HexapodModel,
    n_directions: int = 15,
    n_amplitudes: int = 7,
    max_stride_bl: float = 0.2,
    n_samples: int = 21,
    cache: bool = True,
) -> CtrReflex:
    """Fit every leg's planar CTr reflex from inverse kinematics and check it.

    The fit takes a few seconds and depends only on the body and the arguments, so it is
    kept on disk (:mod:`locomotor.cache`) and read back bit for bit by later runs.

    Args:
        hexapod: The compiled body (the thorax is held at its standing pose).
        n_directions: Stroke directions over half a turn (the paper: 15).
        n_amplitudes: Stride lengths per direction (the paper: 7).
        max_stride_bl: Longest stride, body lengths.
        n_samples: Samples along each stroke.
        cache: Whether to read and keep the fit in the on-disk cache.

    Returns:
        The reflex and its kinematic check.

    Raises:
        ValueError: On a count below 2 (3 samples), a stride outside (0, 1] body lengths,
            or strokes the legs cannot reach (tip error above 1% of the body length).
    """
    for name, value, least in (("n_directions", n_directions, 2),
                               ("n_amplitudes", n_amplitudes, 2),
                               ("n_samples", n_samples, 3)):
        if not (isinstance(value, int) and value >= least):
            raise ValueError(f"{name} = {value!r}: expected an integer >= {least}")
    if not (isinstance(max_stride_bl, int | float) and 0.0 < max_stride_bl <= 1.0):
        raise ValueError(f"max_stride_bl = {max_stride_bl!r}: expected body lengths in (0, 1]")
    arguments = (n_directions, n_amplitudes, max_stride_bl, n_samples)
    if cache:
        code = (sys.modules[__name__], kinematics_module)
        fields = cached_arrays("ctr_reflex", f"{arguments!r}\n{hexapod.xml}", code,
                               lambda: _fit(hexapod, *arguments))
    else:
        fields = _fit(hexapod, *arguments)
    return CtrReflex(
        offset=fields["offset"],
        k_thc=fields["k_thc"],
        k_fti=fields["k_fti"],
        r_squared=fields["r_squared"],
        penetration_rest=fields["rest"],
        penetration_reflex=fields["reflex"],
        n_strokes=n_directions * n_amplitudes,
    )


def _fit(
    hexapod: HexapodModel, n_directions: int, n_amplitudes: int, max_stride_bl: float,
    n_samples: int,
) -> dict[str, np.ndarray]:
    """The fit's (6,) arrays by name: the plane, its R^2 and the two penetrations."""
    kinematics = LegKinematics(hexapod)
    spec = hexapod.spec
    fields = {name: np.zeros(kinematics.n_legs) for name in
              ("offset", "k_thc", "k_fti", "r_squared", "rest", "reflex")}
    for leg in range(kinematics.n_legs):
        strokes = stance_strokes(kinematics, leg, n_directions, n_amplitudes, max_stride_bl,
                                 n_samples)
        solved = [_solve_from_the_middle(kinematics, leg, stroke) for stroke in strokes]
        joints = np.concatenate([angles for angles, _ in solved])
        reached = np.concatenate([feet for _, feet in solved])
        error = np.linalg.norm(reached - strokes.reshape(-1, 3), axis=1).max()
        if error > 0.01 * spec.body_length:
            raise ValueError(
                f"max_stride_bl = {max_stride_bl!r}: leg {leg} cannot reach its strokes "
                f"(tip error {error / spec.body_length:.3f} body lengths); shorten them"
            )
        design = np.column_stack([np.ones(len(joints)), joints[:, 0], joints[:, 2]])
        coefficients, *_ = np.linalg.lstsq(design, joints[:, 1], rcond=None)
        predicted = design @ coefficients
        residual = joints[:, 1] - predicted
        spread = joints[:, 1] - joints[:, 1].mean()
        fields["offset"][leg], fields["k_thc"][leg], fields["k_fti"][leg] = coefficients
        fields["r_squared"][leg] = 1.0 - float(residual @ residual) / float(spread @ spread)
        ground = kinematics.rest_feet[leg, 2]
        femur = spec.legs[leg % 3].femur
        for key, ctr in (("rest", np.zeros(len(joints))), ("reflex", predicted)):
            depth = 0.0
            for angles, ctr_angle in zip(joints, ctr, strict=True):
                pose = np.zeros((kinematics.n_legs, 3))
                pose[leg] = (angles[0], ctr_angle, angles[2])
                depth = max(depth, ground - kinematics.feet(pose)[leg, 2])
            fields[key][leg] = depth / femur
    return fields
