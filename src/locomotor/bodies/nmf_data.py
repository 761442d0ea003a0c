"""Drosophila body and leg proportions measured on NeuroMechFly, and their scale.

NeuroMechFly is a whole-body model of an adult female Drosophila built from a
micro-CT scan. The numbers below were read from its MJCF as the ``flygym``
package (version 1.2.1) ships it, ``flygym/data/mjcf/neuromechfly_seqik_kinorder_ypr.xml``
(the package's default model), with the mesh files of ``flygym/data/mesh/`` for the
extents, all in the zero pose (legs straight down). That model is in millimetres;
positions are relative to its ``Thorax`` body frame (x forward, y left, z up).

Segment lengths are the distances between consecutive joints: coxa = ThC to
CTr (the ``Femur`` body's offset), femur = CTr to FTi, tibia = FTi to the
tibia-tarsus joint; the tarsus is the sum of the joint spacings of tarsomeres
1 to 4 plus the reach of tarsomere 5's mesh from its joint. Left and right
legs are mirror images in the model, so one leg per pair is given.

:data:`SCALE` maps the model's head-to-abdomen length onto the 3.2 mm body of
the paper's fly; every length of the ``fly-nmf`` preset is a number here times it.
"""

from __future__ import annotations

import math

NMF_SOURCE = "flygym 1.2.1, flygym/data/mjcf/neuromechfly_seqik_kinorder_ypr.xml"
"""Where the numbers come from."""

HEAD_TIP_X_MM = 0.5402
"""Front of the head mesh, mm ahead of the thorax frame."""

ABDOMEN_TIP_X_MM = -2.2268
"""Rear of the last abdominal segment's mesh (A6), mm (negative: behind)."""

BODY_MASS_MG = 0.8517
"""Head, thorax and abdomen (A1A2 to A6) masses of the model summed, mg."""

COM_X_MM = -0.7999
"""Whole model's centre of mass, fore-aft, mm (legs included, zero pose)."""

COXA_ATTACH_MM: dict[str, tuple[float, float, float]] = {
    "front": (-0.1606, 0.1716, -0.2302),
    "middle": (-0.5569, 0.1249, -0.4822),
    "hind": (-0.7837, 0.0870, -0.4966),
}
"""ThC joint (``{L}{F,M,H}Coxa`` body position) of the left leg per pair: x, y, z, mm."""

SEGMENT_LENGTHS_MM: dict[str, tuple[float, float, float, float]] = {
    "front": (0.3655, 0.7052, 0.5184, 0.6877),
    "middle": (0.1814, 0.7837, 0.6673, 0.7410),
    "hind": (0.1994, 0.8363, 0.6845, 0.8061),
}
"""Coxa, femur, tibia and tarsus length per leg pair, mm."""

BODY_LENGTH = 3.2e-3
"""The paper's fly body length, m: the target of the scale."""

SCALE = BODY_LENGTH / ((HEAD_TIP_X_MM - ABDOMEN_TIP_X_MM) * 1e-3)
"""Model length to preset length: 3.2 mm over the model's 2.767 mm head-to-abdomen length."""

BODY_CENTRE_X_MM = 0.5 * (HEAD_TIP_X_MM + ABDOMEN_TIP_X_MM)
"""Middle of the head-to-abdomen length, mm: the centre of the preset's body capsule."""


def attach_point(leg_type: str) -> tuple[float, float]:
    """Fore-aft and lateral ThC position of a leg pair, scaled, m (x from the body centre)."""
    x, y, _ = COXA_ATTACH_MM[leg_type]
    return (x - BODY_CENTRE_X_MM) * 1e-3 * SCALE, y * 1e-3 * SCALE


def segment_lengths(leg_type: str) -> tuple[float, float, float, float]:
    """Coxa, femur, tibia and tarsus length of a leg pair, scaled, m."""
    coxa, femur, tibia, tarsus = SEGMENT_LENGTHS_MM[leg_type]
    return (coxa * 1e-3 * SCALE, femur * 1e-3 * SCALE, tibia * 1e-3 * SCALE,
            tarsus * 1e-3 * SCALE)


def body_mass() -> float:
    """The model's head, thorax and abdomen mass scaled as a volume (SCALE cubed), kg."""
    return BODY_MASS_MG * 1e-6 * SCALE**3


def capsule_radius(length: float, volume: float) -> float:
    """Radius of a capsule of overall ``length`` that holds ``volume``, m.

    The capsule's volume, pi r^2 (length - 2 r) + 4/3 pi r^3, rises monotonically
    with r up to length / 2, so bisection finds the one root.
    """
    low, high = 0.0, 0.5 * length
    for _ in range(60):
        radius = 0.5 * (low + high)
        filled = math.pi * radius**2 * length - 2.0 / 3.0 * math.pi * radius**3
        low, high = (radius, high) if filled < volume else (low, radius)
    return 0.5 * (low + high)
