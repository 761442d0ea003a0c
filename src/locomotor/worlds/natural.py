"""Natural ground for a walking robot: a long slope, and a patch of grass.

Like the worlds of :mod:`locomotor.worlds.terrain`, lengths are in metres, the robot starts
at the origin facing +x (the walking direction) and each world starts level there, so the
robot can set off walking before the ground changes. Their default lengths exceed
:data:`WALK_SPAN`, a minute of walking at 0.6 m/s.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from locomotor.bodies.mjcf import (
    SI,
    WORLD_CONAFFINITY,
    WORLD_CONTYPE,
    MjcfFragment,
    Units,
    element,
    fmt,
)
from locomotor.parameters import check_fields, param
from locomotor.worlds.terrain import ground_plane, smoothed_noise, world_box

WALK_SPAN = 60.0 * 0.6
"""Metres walked in 60 s at 0.6 m/s: what the worlds' default lengths leave room for."""

SLOPE_DIRECTIONS = ("up", "down")

# Thickness of the inclined slab, m: far more than a foot ever presses into it.
_SLAB = 0.2
# Depth of the grass height field's base below its zero level, m: the floor plane lies
# this far down, out of reach of a foot sinking its few millimetres, so that a foot on the
# patch never touches the floor as well (two contacts would halve the sinking).
_GRASS_BASE = 0.02
# Largest height field, in grid points: beyond it the MJCF text alone runs to tens of MB.
_MAX_GRASS_POINTS = 4_000_000


def _like(x: float | np.ndarray, values: np.ndarray) -> float | np.ndarray:
    """``values`` as a float when ``x`` was a number, else as an array of x's shape."""
    return float(values) if np.ndim(x) == 0 else values


@dataclass(frozen=True)
class SlopeWorld:
    """A level run from the start, then a plane inclined along +x, going up or down.

    The ground is level (height 0) from ``back`` behind the start to ``flat_run`` ahead of
    it; there a slab inclined by the slope's angle begins, its top face hinged on that edge
    (a clean edge: no gap, no step), and runs ``length`` metres along its surface. Going up,
    the level run is the ground plane and the slab rises from it; beyond the slab's far end
    the ground drops back to the plane. Going down, the level run is the top of a plateau
    and the ground plane lies at the foot of the slope, where the walker runs out level.

    The direction: ``slope_deg`` is the angle of the slope in ``direction``. With
    ``direction="up"`` (the default) the angle is signed: positive climbs, negative
    descends, so ``SlopeWorld(-10.0)`` and ``SlopeWorld(10.0, "down")`` are one world.
    With ``direction="down"`` the angle is a magnitude; a negative one (a double negative)
    is refused.

    Attributes:
        slope_deg: Angle of the slope, degrees, in [-45, 45] (see the direction above).
        direction: ``"up"`` or ``"down"``: whether the slope rises or falls along +x.
        length: Length of the slope along its surface, m.
        width: Width of the ground across the walking direction, m.
        flat_run: Level run ahead of the start before the slope begins, m.
        back: Level ground behind the start, m (the plateau's back edge, going down).
        friction: Sliding friction of the ground.
    """

    slope_deg: float = param(unit="deg", low=-45.0, high=45.0)
    direction: str = "up"
    length: float = param(40.0, unit="m", low=0.0, low_open=True)
    width: float = param(4.0, unit="m", low=0.0, low_open=True)
    flat_run: float = param(1.0, unit="m", low=0.0, low_open=True)
    back: float = param(1.0, unit="m", low=0.0, low_open=True)
    friction: float = param(1.0, low=0.0, low_open=True)

    def __post_init__(self) -> None:
        if self.direction not in SLOPE_DIRECTIONS:
            raise ValueError(f"SlopeWorld.direction = {self.direction!r}: expected one of "
                             f"{SLOPE_DIRECTIONS}")
        check_fields(self, "SlopeWorld")
        if self.direction == "down" and self.slope_deg < 0:
            raise ValueError(
                f"SlopeWorld.slope_deg = {self.slope_deg!r} with direction = 'down': expected "
                "a magnitude in [0, 45] deg (a negative slope_deg already goes down with "
                "direction = 'up')"
            )

    @property
    def incline(self) -> float:
        """Signed angle of the slope, rad: positive rises along +x."""
        sign = 1.0 if self.direction == "up" else -1.0
        return math.radians(sign * self.slope_deg)

    @property
    def start(self) -> float:
        """Where the slope begins, m along x (its edge with the level run)."""
        return self.flat_run

    @property
    def end(self) -> float:
        """Where the slope ends, m along x."""
        return self.flat_run + self.length * math.cos(self.incline)

    @property
    def end_height(self) -> float:
        """Height of the slope's far end, m (negative going down)."""
        return self.length * math.sin(self.incline)

    @property
    def plane_height(self) -> float:
        """Height of the ground plane, m: the start's level going up, the foot's going down."""
        return min(0.0, self.end_height)

    def height_at(self, x: float | np.ndarray) -> float | np.ndarray:
        """Ground height, m, at ``x`` m along the walking direction (a number or an array)."""
        xs = np.asarray(x, dtype=float)
        on_slope = (xs >= self.start) & (xs <= self.end)
        level = (xs >= -self.back) & (xs < self.start)
        heights = np.where(on_slope, (xs - self.start) * math.tan(self.incline),
                           np.where(level, 0.0, self.plane_height))
        return _like(x, heights)

    def incline_at(self, x: float | np.ndarray) -> float | np.ndarray:
        """Incline of the ground, rad (positive rising along +x), at ``x`` m along x.

        E.g. the body's pitch relative to the ground beneath it is its pitch minus this.
        """
        xs = np.asarray(x, dtype=float)
        on_slope = (xs >= self.start) & (xs < self.end)
        return _like(x, np.where(on_slope, self.incline, 0.0))

    def build(self, units: Units = SI) -> MjcfFragment:
        """MJCF of this world, written in ``units``: a ground plane, the slab, a plateau."""
        u = units
        fragment = ground_plane(self.end + self.back, self.friction, u)
        _geom(fragment, "floor").set("pos", fmt(u.lens((0.0, 0.0, self.plane_height))))
        alpha = self.incline
        if alpha != 0.0:  # a level "slope" is the plane itself: no slab lying on it
            along = np.array([math.cos(alpha), 0.0, math.sin(alpha)])
            normal = np.array([-math.sin(alpha), 0.0, math.cos(alpha)])
            # The slab's top face passes through the edge (start, 0, 0).
            centre = (np.array([self.start, 0.0, 0.0]) + 0.5 * self.length * along
                      - 0.5 * _SLAB * normal)
            slab = world_box("slope", tuple(centre), (0.5 * self.length, 0.5 * self.width,
                                                      0.5 * _SLAB), self.friction, u)
            # A turn of -alpha about +y takes +x to the slope's rising direction.
            slab.set("quat", fmt((math.cos(alpha / 2), 0.0, -math.sin(alpha / 2), 0.0)))
            fragment.worldbody.append(slab)
        if self.plane_height < 0.0:  # going down: the start stands on a plateau
            depth = -self.plane_height
            fragment.worldbody.append(world_box(
                "plateau", (0.5 * (self.start - self.back), 0.0, -0.5 * depth),
                (0.5 * (self.start + self.back), 0.5 * self.width, 0.5 * depth),
                self.friction, u))
        return fragment


@dataclass(frozen=True)
class GrassWorld:
    """A long patch of grass: random smooth bumps of a few millimetres, on soft ground.

    The patch is a height field from ``flat_run`` behind the start to ``length`` ahead of
    it, ``width`` across, on a grid of at most ``cell`` spacing. Its heights are seeded
    smoothed noise (:func:`smoothed_noise`, as :class:`~locomotor.worlds.terrain.UnevenWorld`
    draws it): bumps some ``(2 smoothing + 1) cell`` wide, crests 6 cm apart with the
    defaults. The noise is then rescaled by rank, so that heights are spread evenly over
    [0, ``amplitude``] (rescaled by its extremes, as the uneven world's, a field this large
    would have nearly all its bumps within a tenth of the amplitude): with the defaults
    1.4 mm rms, a crest 1.8 mm above the next hollow (median; 3.9 mm for one in ten). The
    heights are 0 up to ``flat_run`` ahead of the start, fade in over ``ramp`` and span
    exactly [0, ``amplitude``].

    Contacts with the grass are softer than with plain ground, whose time constant is the
    body's (a few ms) and impedance 0.95-0.99 (a foot sinks micrometres). Here MuJoCo's
    ``solref`` is (``timeconst``, ``dampratio``) = (4 ms, 1.0), critically damped, so a
    foot lands without rebound; ``solimp`` is (``impedance_touch``, ``impedance_deep``,
    ``impedance_width``, 0.5, 2) = (0.5, 0.99, 0.5 mm): soft at first touch (the blades),
    as stiff as plain ground after half a millimetre (the soil). At rest, MuJoCo's soft
    contact settles where ``(1 - d) dmax^2 g tc^2 zeta^2 / d^2`` equals the sinking,
    whatever the load: 0.16 mm on one contact (:meth:`resting_sink`), twenty times plain
    ground's. The field touches a foot at several points, which share its weight: a 1 cm
    sphere on the level run sinks 0.05 mm on a grid point (6 contacts), 0.11 mm between
    them; pressed by 30 N on a 200 g leg, a 6 mm foot sinks 1.4 mm, twice as far as into
    plain ground.

    Why no softer: MuJoCo collides a foot with each of the field's triangular prisms
    separately, and once a foot has sunk further into one prism than it overlaps the next
    one sideways, that prism pushes it sideways. Its contacts act on accelerations, so a
    light foot that its leg presses down sinks far: with (20 ms, 0.3 to 0.9 over 5 mm) a
    6 mm foot pressed by a leg's muscles sank 8 mm, the prisms around it held it in a
    vice, and its touch sensor read thousands of newtons. With the contacts above, a
    walking cat's feet sink at most a millimetre or two and no foot is caught.

    The patch's geom, and
    the floor around it, carry contact priority 1, so that these parameters and the
    grass's friction set every contact with a body of default priority 0 (MuJoCo would
    otherwise average them with the body's; a body of priority 1 or more gets them mixed
    or its own).

    The patch's size costs no time: MuJoCo tests a geom against the cells beneath it only
    (a 6 m patch steps as fast as a 40 m one). The cells beneath a foot do: with 1 cm cells
    each foot on the grass adds some 8 us of collision and 9 contacts to a step, so that a
    3 kg quadruped on 1 cm feet steps in about 50 us, against 11 us on a plane; 2 cm cells
    with one smoothing pass (crests 8 cm apart rather than 6, facets wider than a 1 cm
    foot) take 30 us.

    Attributes:
        amplitude: Height of the highest crest above the lowest hollow, m.
        cell: Largest grid spacing of the height field, m.
        smoothing: Box-filter passes over the noise (the bumps' width in cells).
        seed: Seed of the heights: the same seed, the same field.
        length: Extent of the patch ahead of the start, m.
        width: Width of the patch across the walking direction, m (centred on the start).
        flat_run: Level grass ahead of the start, m; the patch begins as far behind it.
        ramp: Distance over which the bumps fade in after the level run, m.
        friction: Sliding friction of the grass.
        timeconst: Contact time constant (solref), s; >= 2 x the physics step.
        dampratio: Contact damping ratio (solref); 1 is critical.
        impedance_touch: Contact impedance at first touch (solimp's dmin).
        impedance_deep: Contact impedance once sunk ``impedance_width`` (solimp's dmax).
        impedance_width: Sinking over which the impedance rises, m (solimp's width).
    """

    amplitude: float = param(0.005, unit="m", low=0.0, low_open=True)
    cell: float = param(0.01, unit="m", low=0.0, low_open=True)
    smoothing: int = param(2, low=0, integer=True)
    seed: int = param(0, low=0, integer=True)
    length: float = param(40.0, unit="m", low=0.0, low_open=True)
    width: float = param(2.0, unit="m", low=0.0, low_open=True)
    flat_run: float = param(0.5, unit="m", low=0.0, low_open=True)
    ramp: float = param(0.1, unit="m", low=0.0)
    friction: float = param(1.0, low=0.0, low_open=True)
    timeconst: float = param(0.004, unit="s", low=0.0, low_open=True)
    dampratio: float = param(1.0, low=0.0, low_open=True)
    impedance_touch: float = param(0.5, low=0.0, high=1.0, low_open=True, high_open=True)
    impedance_deep: float = param(0.99, low=0.0, high=1.0, low_open=True, high_open=True)
    impedance_width: float = param(0.0005, unit="m", low=0.0, low_open=True)

    def __post_init__(self) -> None:
        check_fields(self, "GrassWorld")
        if self.length <= self.flat_run + self.ramp:
            raise ValueError(
                f"GrassWorld.length = {self.length!r}: expected more than flat_run + ramp = "
                f"{self.flat_run + self.ramp!r} m (else the patch has no bumps)"
            )
        if self.impedance_deep < self.impedance_touch:
            raise ValueError(
                f"GrassWorld.impedance_deep = {self.impedance_deep!r}: expected >= "
                f"impedance_touch = {self.impedance_touch!r} (the ground stiffens as it sinks)"
            )
        points = self.shape[0] * self.shape[1]
        if points > _MAX_GRASS_POINTS:
            raise ValueError(
                f"GrassWorld.cell = {self.cell!r}: expected a grid of at most "
                f"{_MAX_GRASS_POINTS} points, got {points} over {self.length + self.flat_run!r}"
                f" x {self.width!r} m (a larger cell, or a shorter or narrower patch)"
            )

    @property
    def shape(self) -> tuple[int, int]:
        """Grid points of the height field: (across, along) = (y, x)."""
        along = math.ceil((self.length + self.flat_run) / self.cell - 1e-9) + 1
        across = math.ceil(self.width / self.cell - 1e-9) + 1
        return across, along

    def grid(self) -> tuple[np.ndarray, np.ndarray]:
        """The grid's x (along, from -flat_run to length) and y (across) coordinates, m."""
        across, along = self.shape
        return (np.linspace(-self.flat_run, self.length, along),
                np.linspace(-0.5 * self.width, 0.5 * self.width, across))

    def heights(self) -> np.ndarray:
        """Height of the grass at each grid point, m, shape ``shape``: [i, j] at (x[j], y[i])."""
        x, _ = self.grid()
        noise = _equalised(smoothed_noise(self.shape, self.seed, self.smoothing))
        if self.ramp > 0:
            s = np.clip((x - self.flat_run) / self.ramp, 0.0, 1.0)
            fade = s * s * (3.0 - 2.0 * s)  # smoothstep: the bumps rise with no kink
        else:
            fade = (x >= self.flat_run).astype(float)
        field = noise * fade[np.newaxis, :]
        top = field.max()
        # Normalised after the fade, so that the field spans [0, 1] exactly, as MuJoCo
        # would rescale it anyway.
        return (field / top if top > 0 else field) * self.amplitude

    def impedance(self, sink: float) -> float:
        """MuJoCo's impedance d of a grass contact sunk ``sink`` m (solimp's spline)."""
        x = min(max(sink / self.impedance_width, 0.0), 1.0)
        y = 2.0 * x * x if x <= 0.5 else 1.0 - 2.0 * (1.0 - x) ** 2
        return self.impedance_touch + y * (self.impedance_deep - self.impedance_touch)

    def resting_sink(self, gravity: float = 9.81) -> float:
        """How far a body resting on one grass contact sinks, m, whatever its weight.

        At rest MuJoCo's soft contact balances where ``(1 - d) dmax^2 g tc^2 zeta^2 / d^2``
        equals the sinking ``r``, ``d`` the impedance at ``r``; this solves it by bisection
        (the left side falls as ``r`` grows, the right rises).
        """
        scale = self.impedance_deep**2 * gravity * (self.timeconst * self.dampratio) ** 2

        def excess(sink: float) -> float:
            d = self.impedance(sink)
            return (1.0 - d) * scale / d**2 - sink

        low, high = 0.0, scale / self.impedance_touch**2
        for _ in range(100):
            middle = 0.5 * (low + high)
            low, high = (middle, high) if excess(middle) > 0 else (low, middle)
        return 0.5 * (low + high)

    def contact(self, units: Units = SI) -> dict[str, str]:
        """The contact attributes of the grass's geoms (solref, solimp, friction, priority)."""
        return {
            "solref": fmt((self.timeconst, self.dampratio)),
            "solimp": fmt((self.impedance_touch, self.impedance_deep,
                           units.len(self.impedance_width), 0.5, 2.0)),
            "friction": fmt((self.friction, 0.005, 0.0001)),
            "priority": "1",
        }

    def build(self, units: Units = SI) -> MjcfFragment:
        """MJCF of this world, written in ``units``: the grass patch above a soft floor."""
        u = units
        contact = self.contact(u)
        fragment = ground_plane(self.length + self.flat_run, self.friction, u)
        floor = _geom(fragment, "floor")
        floor.set("pos", fmt(u.lens((0.0, 0.0, -_GRASS_BASE))))
        for key, value in contact.items():
            floor.set(key, value)
        across, along = self.shape
        # MuJoCo's first elevation row lies at +y; heights() row 0 is at -y.
        elevation = np.flipud(self.heights() / self.amplitude).ravel()
        fragment.assets.append(element(
            "hfield", name="grass", nrow=str(across), ncol=str(along),
            size=u.lens((0.5 * (self.length + self.flat_run), 0.5 * self.width,
                         self.amplitude, _GRASS_BASE)),
            # Seven digits are all a float32 keeps, and write the text several times faster.
            elevation=" ".join(map("{:.7g}".format, elevation.tolist())),
        ))
        fragment.worldbody.append(element(
            "geom", name="grass", type="hfield", hfield="grass",
            pos=u.lens((0.5 * (self.length - self.flat_run), 0.0, 0.0)),
            rgba="0.45 0.6 0.35 1", contype=WORLD_CONTYPE, conaffinity=WORLD_CONAFFINITY,
            **contact,
        ))
        return fragment


def _equalised(field: np.ndarray) -> np.ndarray:
    """``field``'s values replaced by their ranks over [0, 1]: the same bumps, spread evenly.

    Rescaled by its extremes alone, a large smoothed field has its few highest crests at 1
    and the rest within a tenth of it; by rank, every height in [0, 1] is as common.
    """
    ranks = np.empty(field.size)
    ranks[np.argsort(field, axis=None, kind="stable")] = np.arange(field.size)
    return (ranks / max(field.size - 1, 1)).reshape(field.shape)


def _geom(fragment: MjcfFragment, name: str) -> ET.Element:
    """The world geom called ``name`` in ``fragment``."""
    return next(e for e in fragment.worldbody if e.tag == "geom" and e.get("name") == name)
