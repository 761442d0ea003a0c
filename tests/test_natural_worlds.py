"""Tests of the natural worlds: a slope after a level run, and a patch of soft grass."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from locomotor.bodies.mjcf import (
    ROBOT_CONAFFINITY,
    ROBOT_CONTYPE,
    SI,
    WORLD_GROUP,
    MjcfFragment,
    Units,
    element,
)
from locomotor.bodies.quadruped import toy_quadruped
from locomotor.sim.model import build_body_model, compile_mjcf, compose_mjcf
from locomotor.worlds.natural import WALK_SPAN, GrassWorld, SlopeWorld
from locomotor.worlds.terrain import FlatWorld, UnevenWorld, smoothed_noise

G = 9.81
DT = 5e-4
TIMECONST = 4e-3  # the body's contact time constant, as the quadruped's
MM_UNITS = Units(length=1e-3, mass=1e-3)
SMALL_GRASS = {"length": 3.0, "width": 0.6}


def _solid(kind: str, pos: tuple[float, float, float], size: tuple[float, ...],
           mass: float = 0.75, friction: float = 1.0, quat: tuple[float, ...] | None = None,
           u: Units = SI) -> MjcfFragment:
    """A free body of one geom that collides with the world, as a robot's geoms do."""
    fragment = MjcfFragment()
    body = element("body", name="solid", pos=u.lens(pos), quat=quat)
    body.append(element("freejoint", name="solid_root"))
    body.append(element("geom", name="solid_geom", type=kind, size=u.lens(size),
                        mass=u.kg(mass), friction=(friction, 0.005, 0.0001),
                        contype=ROBOT_CONTYPE, conaffinity=ROBOT_CONAFFINITY))
    fragment.worldbody.append(body)
    return fragment


def _model(world, *fragments: MjcfFragment, u: Units = SI) -> mujoco.MjModel:
    return compile_mjcf(compose_mjcf([world.build(u), *fragments], DT, TIMECONST, u))


def _run(model: mujoco.MjModel, seconds: float) -> mujoco.MjData:
    data = mujoco.MjData(model)
    for _ in range(round(seconds / model.opt.timestep)):
        mujoco.mj_step(model, data)
    assert not data.warning.number.any()
    return data


def _ray_down(model, x: float, y: float, u: Units = SI, start: float = 50.0) -> float:
    """Height (m) where a ray cast straight down at (x, y) first meets a world geom."""
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    groups = np.zeros(6, dtype=np.uint8)
    groups[WORLD_GROUP] = 1
    geom = np.zeros(1, dtype=np.int32)
    distance = mujoco.mj_ray(model, data, np.array(u.lens((x, y, start))),
                             np.array([0.0, 0.0, -1.0]), groups, 1, -1, geom)
    assert distance >= 0, "the ray hit nothing"
    return start - distance * u.length


def _on_slope(world: SlopeWorld, s: float, lift: float) -> tuple[float, float, float]:
    """The point ``s`` m along the slope's surface from its edge, ``lift`` m above it."""
    a = world.incline
    return (world.start + s * math.cos(a) - lift * math.sin(a), 0.0,
            s * math.sin(a) + lift * math.cos(a))


# --- the slope -----------------------------------------------------------------------------

SLOPES = {
    "up": SlopeWorld(20.0),
    "down": SlopeWorld(20.0, "down"),
    "negative": SlopeWorld(-12.5, length=5.0, flat_run=0.4, back=0.3),
    "steep-up": SlopeWorld(45.0, length=3.0),
    "level": SlopeWorld(0.0, length=3.0),
}


@pytest.mark.parametrize("name", list(SLOPES))
def test_slope_height_at_is_where_a_ray_meets_the_ground(name):
    world = SLOPES[name]
    model = _model(world)
    edge = world.start + np.linspace(-0.01, 0.01, 9)  # no gap, no step across the edge
    xs = [-0.9 * world.back, 0.0, 0.5 * world.start, *edge,
          world.start + 0.5 * (world.end - world.start), world.end - 0.01, world.end + 0.3]
    for x in xs:
        for y in (0.0, 0.4 * world.width):
            assert _ray_down(model, x, y) == pytest.approx(world.height_at(x), abs=1e-6), x
    np.testing.assert_array_equal(world.height_at(np.array(xs)),
                                  [world.height_at(x) for x in xs])


def test_slope_geometry_is_the_same_in_millimetres():
    world = SLOPES["negative"]
    model = _model(world, u=MM_UNITS)
    for x in (0.1, 0.41, 2.0, world.end + 0.1):
        assert _ray_down(model, x, 0.1, MM_UNITS) == pytest.approx(world.height_at(x), abs=1e-6)


def test_slope_height_and_incline_by_hand():
    world = SlopeWorld(30.0, "down", length=10.0, flat_run=2.0, back=1.0)
    assert world.incline == pytest.approx(-math.pi / 6)
    assert world.end == pytest.approx(2.0 + 10.0 * math.sqrt(3) / 2)
    assert world.end_height == pytest.approx(-5.0)
    assert world.height_at(-0.5) == 0.0 and world.height_at(1.99) == 0.0
    assert world.height_at(3.0) == pytest.approx(-math.tan(math.pi / 6))
    assert world.height_at(world.end + 1.0) == pytest.approx(-5.0)  # the run-out below
    assert world.height_at(-1.5) == pytest.approx(-5.0)  # off the plateau's back
    np.testing.assert_allclose(world.incline_at(np.array([-0.5, 1.99, 2.0, 5.0, 12.0])),
                               [0.0, 0.0, -math.pi / 6, -math.pi / 6, 0.0])
    up = SlopeWorld(30.0, length=10.0, flat_run=2.0)
    assert up.height_at(3.0) == pytest.approx(math.tan(math.pi / 6))
    assert up.incline_at(3.0) == pytest.approx(math.pi / 6)
    assert up.height_at(up.end + 1.0) == 0.0  # beyond the top, the plane again


def test_negative_slope_is_the_down_slope():
    negative, down = SlopeWorld(-15.0), SlopeWorld(15.0, "down")
    assert negative.incline == down.incline < 0
    xs = np.linspace(-1.0, 45.0, 200)
    np.testing.assert_array_equal(negative.height_at(xs), down.height_at(xs))
    assert compose_mjcf([negative.build()], DT, TIMECONST) == \
        compose_mjcf([down.build()], DT, TIMECONST)


@pytest.mark.parametrize("direction", ["up", "down"])
def test_box_with_grip_rests_tilted_with_the_slope(direction):
    world = SlopeWorld(20.0, direction, length=4.0)
    x = world.start + 2.0
    half = (0.05, 0.04, 0.015)
    # Dropped level from just above the ground, it tips onto its face and stays.
    top = world.height_at(x) + half[0] * math.sin(abs(world.incline)) + half[2] + 0.005
    data = _run(_model(world, _solid("box", (x, 0.0, top), half, friction=1.5)), 1.5)
    z_axis = data.xmat[1].reshape(3, 3)[:, 2]
    normal = np.array([-math.sin(world.incline), 0.0, math.cos(world.incline)])
    assert math.degrees(math.acos(z_axis[2])) == pytest.approx(20.0, abs=0.2)
    assert math.degrees(math.acos(np.clip(z_axis @ normal, -1, 1))) < 0.2
    assert np.abs(data.qvel).max() < 1e-3  # at rest
    assert abs(data.qpos[0] - x) < 0.01


@pytest.mark.parametrize("direction", ["up", "down"])
def test_ball_rolls_downhill_at_five_sevenths_g_sin(direction):
    world = SlopeWorld(20.0, direction, length=4.0)
    radius, seconds = 0.02, 0.6
    s0 = 2.0
    data = _run(_model(world, _solid("sphere", _on_slope(world, s0, radius), (radius,))),
                seconds)
    a = world.incline
    along = (data.qpos[0] - world.start) * math.cos(a) + data.qpos[2] * math.sin(a)
    expected = -0.5 * (5.0 / 7.0) * G * math.sin(a) * seconds**2  # a solid ball, no slip
    assert math.copysign(1.0, along - s0) == -math.copysign(1.0, a)  # downhill, whichever way
    assert along - s0 == pytest.approx(expected, rel=0.02)


def test_box_slides_at_coulomb_acceleration_when_the_slope_is_slippery():
    mu = 0.2  # below tan 20 deg = 0.36: the box slides
    world = SlopeWorld(20.0, "down", length=4.0, friction=mu)
    half, seconds, s0 = (0.05, 0.04, 0.015), 0.5, 1.0
    a = world.incline
    quat = (math.cos(a / 2), 0.0, -math.sin(a / 2), 0.0)  # laid flat on the slope
    data = _run(_model(world, _solid("box", _on_slope(world, s0, half[2]), half,
                                     friction=0.1, quat=quat)), seconds)
    along = (data.qpos[0] - world.start) * math.cos(a) + data.qpos[2] * math.sin(a)
    # Contact friction is the larger of the two, the slope's.
    expected = 0.5 * G * (math.sin(abs(a)) - mu * math.cos(a)) * seconds**2
    assert along - s0 == pytest.approx(expected, rel=0.03)


def test_quadruped_stands_at_the_top_of_a_down_slope():
    body = toy_quadruped()
    built = build_body_model(body, SlopeWorld(15.0, "down"))
    data = _run(built.model, 0.1)
    z = data.qpos[built.index.root_qpos + 2]
    assert z == pytest.approx(body.standing_height, rel=0.1)


def test_default_slope_leaves_a_minute_of_walking():
    world = SlopeWorld(10.0)
    assert world.length >= WALK_SPAN  # along the surface, where the walker goes
    assert world.flat_run > 0.0


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: SlopeWorld(50.0), r"SlopeWorld\.slope_deg = 50\.0: expected .*\[-45, 45\] deg"),
        (lambda: SlopeWorld(-46.0), r"SlopeWorld\.slope_deg = -46\.0: .*\[-45, 45\]"),
        (lambda: SlopeWorld(math.nan), r"SlopeWorld\.slope_deg = nan"),
        (lambda: SlopeWorld(math.inf, "down"), r"SlopeWorld\.slope_deg = inf"),
        (lambda: SlopeWorld(-10.0, "down"), r"SlopeWorld\.slope_deg = -10\.0 with direction"),
        (lambda: SlopeWorld(10.0, "sideways"), r"SlopeWorld\.direction = 'sideways'"),
        (lambda: SlopeWorld(10.0, "Up"), r"SlopeWorld\.direction = 'Up'"),
        (lambda: SlopeWorld(10.0, length=0.0), r"SlopeWorld\.length = 0\.0"),
        (lambda: SlopeWorld(10.0, width=-1.0), r"SlopeWorld\.width = -1\.0"),
        (lambda: SlopeWorld(10.0, flat_run=0.0), r"SlopeWorld\.flat_run = 0\.0"),
        (lambda: SlopeWorld(10.0, back=-0.5), r"SlopeWorld\.back = -0\.5"),
        (lambda: SlopeWorld(10.0, friction=0.0), r"SlopeWorld\.friction = 0\.0"),
        (lambda: SlopeWorld(10.0, length=math.nan), r"SlopeWorld\.length = nan"),
    ],
)
def test_slope_refuses_bad_input(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_slope_limits_are_accepted():
    for angle in (-45.0, 0.0, 45.0):
        SlopeWorld(angle)
    SlopeWorld(45.0, "down")


# --- the grass -----------------------------------------------------------------------------

def test_grass_heights_span_zero_to_amplitude_and_start_level():
    world = GrassWorld(seed=3, **SMALL_GRASS)
    heights = world.heights()
    x, y = world.grid()
    assert heights.shape == world.shape == (y.size, x.size)
    assert x[0] == -world.flat_run and x[-1] == world.length
    assert np.diff(x).max() <= world.cell + 1e-12 and np.diff(y).max() <= world.cell + 1e-12
    assert heights.min() == 0.0 and heights.max() == world.amplitude
    assert np.all(heights[:, x < world.flat_run] == 0.0)
    bumpy = heights[:, x > world.flat_run + world.ramp]
    assert np.mean(bumpy > 0) > 0.99
    # Spread evenly over [0, amplitude]: the spread of a uniform distribution.
    assert bumpy.std() == pytest.approx(world.amplitude / math.sqrt(12), rel=0.05)
    assert np.median(bumpy) == pytest.approx(0.5 * world.amplitude, rel=0.05)


def test_grass_bumps_are_a_few_centimetres_wide():
    world = GrassWorld(seed=1, **SMALL_GRASS)
    x, _ = world.grid()
    bumpy = world.heights()[:, x > world.flat_run + world.ramp]
    bumpy = bumpy - bumpy.mean()

    def correlation(lag_m: float) -> float:
        lag = round(lag_m / world.cell)
        return float((bumpy[:, :-lag] * bumpy[:, lag:]).mean() / bumpy.var())

    assert correlation(0.01) > 0.7  # neighbours 1 cm apart lie on the same bump
    assert abs(correlation(0.1)) < 0.1  # 10 cm apart, on unrelated ones
    # More smoothing, wider bumps.
    wider = GrassWorld(seed=1, smoothing=4, **SMALL_GRASS).heights()
    rough = GrassWorld(seed=1, smoothing=0, **SMALL_GRASS).heights()
    assert np.abs(np.diff(wider, axis=1)).mean() < np.abs(np.diff(bumpy, axis=1)).mean() \
        < np.abs(np.diff(rough, axis=1)).mean()


def test_grass_same_seed_same_field_other_seed_other_field():
    a, b = GrassWorld(seed=7, **SMALL_GRASS), GrassWorld(seed=7, **SMALL_GRASS)
    assert a.heights().tobytes() == b.heights().tobytes()
    elevation = [[e.get("elevation") for e in w.build().assets if e.tag == "hfield"]
                 for w in (a, b)]
    assert elevation[0] == elevation[1] and elevation[0][0]
    other = GrassWorld(seed=8, **SMALL_GRASS).heights()
    x, _ = a.grid()
    bumps = x > a.flat_run + a.ramp
    assert np.abs(a.heights() - other)[:, bumps].mean() > 0.2 * a.amplitude


def test_smoothed_noise_is_the_uneven_worlds_draw():
    for seed, passes in ((0, 0), (4, 2), (9, 3)):
        uneven = UnevenWorld(amplitude=1.0, cell=0.1, extent=2.0, seed=seed, smoothing=passes)
        heights = uneven.heights()
        assert smoothed_noise(heights.shape, seed, passes).tobytes() == heights.tobytes()


def test_grass_heights_are_where_rays_meet_it():
    world = GrassWorld(seed=5, **SMALL_GRASS)
    model = _model(world)
    heights = world.heights()
    x, y = world.grid()
    rng = np.random.default_rng(0)
    rows, cols = rng.integers(1, y.size - 1, 12), rng.integers(1, x.size - 1, 12)
    for i, j in zip(rows, cols, strict=True):  # grid points: the field's own heights
        assert _ray_down(model, x[j], y[i], start=0.1) == pytest.approx(heights[i, j],
                                                                        abs=1e-8)
    assert _ray_down(model, 0.2, 0.1, start=0.1) == 0.0  # the level run
    assert _ray_down(model, 1.0, world.width, start=0.1) == pytest.approx(-0.02)  # the floor


def test_grass_in_the_model_in_millimetres():
    world = GrassWorld(seed=2, **SMALL_GRASS)
    model = _model(world, u=MM_UNITS)
    rows, cols = world.shape
    assert (model.hfield_nrow[0], model.hfield_ncol[0]) == (rows, cols)
    np.testing.assert_allclose(model.hfield_size[0], [1000 * (world.length + world.flat_run) / 2,
                                                     1000 * world.width / 2, 5.0, 20.0])
    grass = model.geom("grass")
    np.testing.assert_allclose(grass.solref, [0.004, 1.0])
    np.testing.assert_allclose(grass.solimp, [0.5, 0.99, 0.5, 0.5, 2.0])
    assert grass.priority == 1 and model.geom("floor").priority == 1
    x, y = world.grid()
    heights = world.heights()
    for i, j in ((3, 200), (rows - 4, cols - 5), (rows // 2, cols // 2)):
        assert _ray_down(model, x[j], y[i], MM_UNITS, start=0.1) == \
            pytest.approx(heights[i, j], abs=1e-8)


def test_resting_sink_of_a_stiff_impedance_by_hand():
    # Impedance at its deepest from the first 1 um on: (1 - d) g tc^2 zeta^2.
    world = GrassWorld(impedance_width=1e-6, timeconst=0.03, dampratio=1.2, impedance_deep=0.9)
    assert world.resting_sink() == pytest.approx(0.1 * G * (0.03 * 1.2) ** 2, rel=1e-9)
    assert GrassWorld().resting_sink() == pytest.approx(0.165e-3, abs=0.005e-3)


def _resting_sink(world, x: float, y: float = 0.0, radius: float = 0.01) -> tuple[float, object]:
    """How far (m) a 1 cm, 0.75 kg ball resting on ``world`` at (x, y) sinks, and its data."""
    ground = world.height_at(x) if hasattr(world, "height_at") else 0.0
    data = _run(_model(world, _solid("sphere", (x, y, ground + radius + 0.002), (radius,))),
                1.0)
    assert np.abs(data.qvel).max() < 1e-4  # at rest
    return ground + radius - data.qpos[2], data


def test_ball_sinks_into_grass_more_than_into_plain_ground():
    grass = GrassWorld(**SMALL_GRASS)
    on_grass, data = _resting_sink(grass, 0.0)
    on_plain, _ = _resting_sink(FlatWorld(), 0.0)
    # The grass's contact parameters, not averaged with the ball's (contact priority).
    np.testing.assert_allclose(data.contact.solref, np.tile([0.004, 1.0], (data.ncon, 1)))
    assert on_plain < 1e-5
    # The field touches the ball at several points (6 on a grid point), which share its
    # weight: it sinks less than on one contact, but several times as far as on plain
    # ground.
    assert 0.2 * grass.resting_sink() < on_grass < grass.resting_sink()
    assert on_grass > 4 * on_plain
    # Off the patch, on the soft floor below it: one contact, the sink worked out by hand.
    on_floor, _ = _resting_sink(grass, 1.0, y=grass.width)
    assert on_floor - 0.02 == pytest.approx(grass.resting_sink(), rel=1e-3)


def test_softer_grass_sinks_deeper():
    soft = GrassWorld(timeconst=0.03, **SMALL_GRASS)
    firm = GrassWorld(timeconst=0.01, **SMALL_GRASS)
    assert _resting_sink(soft, 0.0)[0] > _resting_sink(firm, 0.0)[0] > 0.0


def test_quadruped_stands_on_the_grass():
    body = toy_quadruped()
    built = build_body_model(body, GrassWorld(**SMALL_GRASS))
    data = _run(built.model, 0.1)
    z = data.qpos[built.index.root_qpos + 2]
    assert z == pytest.approx(body.standing_height, rel=0.1)


def test_default_grass_leaves_a_minute_of_walking():
    world = GrassWorld()
    assert world.length - world.flat_run - world.ramp >= WALK_SPAN
    assert math.prod(world.shape) < 1_000_000


@pytest.mark.parametrize(
    ("make", "field"),
    [
        (lambda: GrassWorld(amplitude=0.0), r"GrassWorld\.amplitude = 0\.0"),
        (lambda: GrassWorld(amplitude=math.nan), r"GrassWorld\.amplitude = nan"),
        (lambda: GrassWorld(cell=-0.01), r"GrassWorld\.cell = -0\.01"),
        (lambda: GrassWorld(cell=1e-3), r"GrassWorld\.cell = 0\.001: expected a grid"),
        (lambda: GrassWorld(smoothing=-1), r"GrassWorld\.smoothing = -1"),
        (lambda: GrassWorld(smoothing=1.5), r"GrassWorld\.smoothing = 1\.5: expected an int"),
        (lambda: GrassWorld(seed=-3), r"GrassWorld\.seed = -3"),
        (lambda: GrassWorld(length=0.0), r"GrassWorld\.length = 0\.0"),
        (lambda: GrassWorld(length=0.55), r"GrassWorld\.length = 0\.55: expected more than"),
        (lambda: GrassWorld(width=0.0), r"GrassWorld\.width = 0\.0"),
        (lambda: GrassWorld(flat_run=-1.0), r"GrassWorld\.flat_run = -1\.0"),
        (lambda: GrassWorld(ramp=-0.1), r"GrassWorld\.ramp = -0\.1"),
        (lambda: GrassWorld(friction=0.0), r"GrassWorld\.friction = 0\.0"),
        (lambda: GrassWorld(timeconst=0.0), r"GrassWorld\.timeconst = 0\.0"),
        (lambda: GrassWorld(dampratio=-1.0), r"GrassWorld\.dampratio = -1\.0"),
        (lambda: GrassWorld(impedance_touch=0.0), r"GrassWorld\.impedance_touch = 0\.0"),
        (lambda: GrassWorld(impedance_deep=1.0), r"GrassWorld\.impedance_deep = 1\.0"),
        (lambda: GrassWorld(impedance_touch=0.8, impedance_deep=0.5),
         r"GrassWorld\.impedance_deep = 0\.5: expected >= impedance_touch"),
        (lambda: GrassWorld(impedance_width=0.0), r"GrassWorld\.impedance_width = 0\.0"),
    ],
)
def test_grass_refuses_bad_input(make, field):
    with pytest.raises(ValueError, match=field):
        make()


def test_grass_without_a_ramp_starts_its_bumps_at_once():
    world = GrassWorld(ramp=0.0, seed=4, **SMALL_GRASS)
    x, _ = world.grid()
    heights = world.heights()
    assert np.all(heights[:, x < world.flat_run] == 0.0)
    assert np.mean(heights[:, x >= world.flat_run] > 0) > 0.99



def _pressed_sink(world, force_n: float, x: float = 1.0, radius: float = 0.006) -> float:
    """How deep (m) a 6 mm foot (on a 200 g leg) pressed down by ``force_n`` sinks at most
    into ``world`` below the ground's surface beneath it."""
    ground = _ray_down(_model(world), x, 0.0, start=0.1)
    model = _model(world, _solid("sphere", (x, 0.0, ground + radius + 0.001), (radius,),
                                 mass=0.2))
    data = mujoco.MjData(model)
    lowest = np.inf
    for _ in range(round(0.5 / model.opt.timestep)):
        data.xfrc_applied[1, 2] = -force_n
        mujoco.mj_step(model, data)
        lowest = min(lowest, data.qpos[2] - radius)
    return ground - lowest


def test_a_foot_pressed_hard_into_the_grass_stays_above_its_own_radius():
    # A leg's muscles can press a foot with several times its share of the weight. A foot
    # that sinks past its radius into a height field is caught by the cells' side walls.
    grass = GrassWorld(**SMALL_GRASS)
    pressed = _pressed_sink(grass, 30.0)
    assert 0.0 < pressed < 0.6 * 0.006, pressed
    # Softer than plain ground under the press too.
    assert pressed > 1.5 * _pressed_sink(FlatWorld(), 30.0)
    # A softer contact (the grass of an earlier version) lets it sink past its radius.
    soft = GrassWorld(timeconst=0.02, impedance_touch=0.3, impedance_deep=0.9,
                      impedance_width=0.005, **SMALL_GRASS)
    assert _pressed_sink(soft, 30.0) > 0.006
