"""Tests of :mod:`planner.environment`: surfaces, scenes, sole corner rows, fits, floors.

Oracles: the convex hull of the surface and sole corners (``scipy.spatial.ConvexHull``:
the sole is inside iff adding its corners leaves the surface's area unchanged), a dense
scan over yaw of the rotated sole's bounding box, and the geometry of the scenes
(heights, edges, normals).
"""

import math

import casadi as ca
import numpy as np
import pytest
from scipy.spatial import ConvexHull

from planner import checks
from planner.environment import (
    GROUND,
    Environment,
    Surface,
    check_support,
    corners_rows,
    fits,
)
from planner.errors import ContactError
from planner.scenes import rotation_rpy

SIGNS = np.array([[1, 1], [1, -1], [-1, -1], [-1, 1]])


def _sole_corners(x, y, yaw, a, b):
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[x + c * sx * a - s * sy * b, y + s * sx * a + c * sy * b] for sx, sy in SIGNS])


# ----------------------------------------------------------------------------
# Surfaces
# ----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("field", "value", "words"),
    [
        ("half_length", 0.0, "zero area"),
        ("half_width", -0.1, "zero area"),
        ("mu", 0.0, "mu"),
        ("mu", float("nan"), "mu"),
        ("translation", [0.0, float("inf"), 0.0], "translation"),
        ("translation", [0.0, 0.0], "translation"),
        ("rotation", 1.01 * np.eye(3), "rotation"),
        ("rotation", np.diag([1.0, 1.0, -1.0]), "rotation"),  # a reflection
        ("rotation", np.full((3, 3), np.nan), "rotation"),
    ],
)
def test_bad_surface_is_named(field, value, words):
    good = {"name": "stone", "rotation": np.eye(3), "translation": np.zeros(3), "half_length": 0.2}
    good |= {"half_width": 0.1, "mu": 0.7}
    with pytest.raises(ContactError, match=words) as info:
        Surface(**{**good, field: value})
    assert info.value.name == f"stone.{field}"
    assert "stone" in str(info.value)


def test_surface_name_must_be_given():
    with pytest.raises(ContactError, match="name"):
        Surface("", np.eye(3), np.zeros(3), 0.1, 0.1, 0.5)


def test_unknown_surface_lists_the_known_ones():
    env = Environment.stairs(2, 0.15, 0.3, 1.0, 0.8)
    with pytest.raises(ContactError, match="step_3") as info:
        env.surface("step_3")
    assert info.value.name == "step_3"
    for name in ("ground", "step_1", "step_2"):
        assert name in str(info.value)


def test_duplicate_surface_names_are_refused():
    stone = Surface("stone", np.eye(3), [0, 0, 0.1], 0.1, 0.1, 0.5)
    with pytest.raises(ContactError, match="stone"):
        Environment(0.8, [stone, stone])
    with pytest.raises(ContactError, match=GROUND):
        Environment(0.8, [Surface(GROUND, np.eye(3), np.zeros(3), 1.0, 1.0, 0.5)])


def test_placement_puts_the_contact_frame_on_the_surface():
    rng = np.random.default_rng(0)
    surface = Surface("tilted", rotation_rpy(0.3, -0.2, 1.1), [0.5, -0.2, 0.3], 0.3, 0.2, 0.6)
    for _ in range(20):
        x, y, yaw = rng.uniform(-0.2, 0.2), rng.uniform(-0.1, 0.1), rng.uniform(-3, 3)
        R, p = surface.placement(x, y, yaw)
        assert np.allclose(R.T @ R, np.eye(3)) and np.isclose(np.linalg.det(R), 1.0)
        assert np.allclose(R[:, 2], surface.normal)  # contact z = surface normal
        assert np.isclose(surface.normal @ (p - surface.translation), 0.0)  # on the plane
        assert np.isclose(np.linalg.norm(p - surface.translation), math.hypot(x, y))
        # yaw is measured from the surface x axis about the normal
        assert np.isclose(math.atan2(R[:, 0] @ surface.rotation[:, 1], R[:, 0] @ surface.rotation[:, 0]), yaw)


# ----------------------------------------------------------------------------
# Scenes
# ----------------------------------------------------------------------------


def test_ground_is_the_default():
    env = Environment.flat(0.7)
    ground = env.surface(GROUND)
    assert env.names == (GROUND,) and ground.mu == 0.7
    assert np.allclose(ground.normal, [0, 0, 1]) and np.allclose(ground.translation, 0.0)
    assert Environment(None).names == ()


def test_stairs_geometry():
    env = Environment.stairs(3, rise=0.15, run=0.3, width=1.0, mu=0.8, start_x=0.4)
    assert env.names == (GROUND, "step_1", "step_2", "step_3")
    for k in (1, 2, 3):
        corners = env.surface(f"step_{k}").corners()
        assert np.allclose(corners[:, 2], 0.15 * k)  # horizontal tread at k rises
        assert np.isclose(corners[:, 0].min(), 0.4 + 0.3 * (k - 1)) and np.isclose(
            corners[:, 0].max(), 0.4 + 0.3 * k
        )
        assert np.isclose(np.ptp(corners[:, 1]), 1.0)


@pytest.mark.parametrize("angle", [-10.0, 15.0, 30.0])
def test_ramp_geometry(angle):
    ramp = Environment.ramp(angle, 0.8, length=2.0, width=1.0, start_x=0.3).surface("ramp")
    a = math.radians(angle)
    assert np.allclose(ramp.normal, [-math.sin(a), 0.0, math.cos(a)])
    assert np.isclose(ramp.tilt_deg(), abs(angle))
    corners = ramp.corners()
    low = corners[np.argsort(corners[:, 2] * np.sign(angle))[:2]]
    assert np.allclose(low[:, [0, 2]], [[0.3, 0.0], [0.3, 0.0]])  # lower edge on the ground at start_x
    edges = corners - np.roll(corners, 1, axis=0)
    assert np.allclose(edges @ ramp.normal, 0.0)
    assert np.isclose(np.ptp(corners[:, 2]), 2.0 * abs(math.sin(a)))


def test_wall_faces_the_origin():
    for yaw in (0.0, 30.0, -120.0):
        wall = Environment.wall(0.6, 0.5, yaw_deg=yaw, height=1.2).surface("wall")
        assert np.isclose(wall.tilt_deg(), 90.0)
        centre = wall.translation
        assert np.isclose(np.linalg.norm(centre[:2]), 0.6) and np.isclose(centre[2], 1.2)
        assert np.allclose(wall.normal, -np.r_[centre[:2], 0.0] / 0.6)  # towards the z axis
        assert np.allclose(wall.rotation[:, 1], [0, 0, 1])  # y up


def test_stepping_stones_and_table():
    stones = Environment.stepping_stones(
        [(0.0, 0.1, 0.05), (0.3, -0.1, 0.1, 20.0, 0.0), (0.6, 0, 0, 0, -15, 45)], 0.7
    )
    assert stones.names == ("stone_1", "stone_2", "stone_3")  # no ground by default
    assert [round(s.tilt_deg(), 9) for s in stones] == [0.0, 20.0, 15.0]
    assert np.allclose(stones.surface("stone_2").translation, [0.3, -0.1, 0.1])
    assert GROUND in Environment.stepping_stones([(0, 0, 0)], 0.7, ground=True).names
    table = Environment.table(0.75, 0.6).surface("table")
    assert np.isclose(table.translation[2], 0.75) and np.allclose(table.normal, [0, 0, 1])
    both = Environment.stairs(1, 0.1, 0.3, 1.0, 0.8).with_surfaces(Environment.wall(0.6, 0.5).surface("wall"))
    assert both.names == (GROUND, "step_1", "wall")


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda: Environment.stairs(0, 0.1, 0.3, 1.0, 0.8), "n"),
        (lambda: Environment.stairs(2, -0.1, 0.3, 1.0, 0.8), "rise"),
        (lambda: Environment.ramp(90.0, 0.8), "angle_deg"),
        (lambda: Environment.stepping_stones([(0, 0)], 0.8), "stone_1"),
        (lambda: Environment.stepping_stones([], 0.8), "stones"),
        (lambda: Environment.table(0.0, 0.8), "height"),
        (lambda: Environment.wall(0.0, 0.8), "distance"),
        (lambda: Environment.flat(-1.0), "ground.mu"),
    ],
)
def test_bad_scene_parameters_are_named(build, name):
    with pytest.raises(ContactError) as info:
        build()
    assert info.value.name == name


SCENES = {
    "flat": (Environment.flat, {"mu": 0.7}),
    "stairs": (Environment.stairs, {"n": 2, "rise": 0.1, "run": 0.3, "width": 1.0, "mu": 0.7,
                                    "start_x": 0.3, "y": 0.0}),
    "ramp": (Environment.ramp, {"angle_deg": 10.0, "mu": 0.7, "length": 2.0, "width": 1.0,
                                "start_x": 0.3, "y": 0.0}),
    "stepping_stones": (Environment.stepping_stones, {"stones": [(0.0, 0.0, 0.0)], "mu": 0.7,
                                                      "half_length": 0.15, "half_width": 0.15}),
    "table": (Environment.table, {"height": 0.8, "mu": 0.7, "x": 0.5, "y": 0.0, "half_length": 0.4,
                                  "half_width": 0.6}),
    "wall": (Environment.wall, {"distance": 1.0, "mu": 0.7, "yaw_deg": 0.0, "height": 1.0,
                                "half_length": 1.0, "half_width": 1.0}),
}  # fmt: skip
"""Every scene constructor of Environment with arguments it accepts."""
ODD_VALUES = [math.nan, math.inf, -math.inf, 1e300, -1e300, 10**9, "a", None, [1.0], True, ()]
ODD_STONES = [[("a", "b", "c")], [(0, 0, math.inf)], [(0, 0, 0, math.nan, 0)], [(0, 0, 0, 1e300, 0)],
              [(1e300, 0, 0)], [None], ["abc"], [(0, 0, 0, 0)], [[(0, 0, 0)]], 5]  # fmt: skip


def _fuzz_cases():
    for scene, (_, good) in SCENES.items():
        for argument in good:
            for value in ODD_VALUES:
                yield scene, argument, value
    for stones in ODD_STONES:
        yield "stepping_stones", "stones", stones


@pytest.mark.parametrize(("scene", "argument", "value"), list(_fuzz_cases()))
def test_every_scene_argument_is_checked(scene, argument, value):
    """Any value of any argument of a scene gives a named ContactError or surfaces whose every
    number is finite and within the world's radius, never another exception."""
    build, good = SCENES[scene]
    try:
        environment = build(**{**good, argument: value})
    except ContactError as exc:
        assert exc.name and "Traceback" not in str(exc)
        return
    for surface in environment:
        assert np.isfinite(surface.rotation).all() and np.isfinite(surface.translation).all()
        assert np.abs(surface.translation).max() <= checks.WORLD_RADIUS
        assert math.isfinite(surface.half_length) and math.isfinite(surface.mu)


# ----------------------------------------------------------------------------
# Sole corner rows and fits
# ----------------------------------------------------------------------------


def test_corner_rows_agree_with_the_convex_hull():
    rng = np.random.default_rng(1)
    surface = Surface("stone", rotation_rpy(0.1, 0.2, 0.3), [0.2, 0.1, 0.3], 0.18, 0.12, 0.6)
    L, W = surface.half_length, surface.half_width
    rect = SIGNS * [L, W]
    area = 4 * L * W
    a, b = 0.1, 0.05
    rows = corners_rows(surface, a, b)
    n_inside = 0
    for _ in range(2000):
        x, y, yaw = rng.uniform(-0.15, 0.15), rng.uniform(-0.1, 0.1), rng.uniform(-np.pi, np.pi)
        hull = ConvexHull(np.vstack([rect, _sole_corners(x, y, yaw, a, b)]))
        inside = hull.volume <= area * (1 + 1e-12)
        margin = rows.margins(x, y, yaw).min()
        if abs(margin) > 1e-9:
            assert bool(rows.inside(x, y, yaw)) == inside, (x, y, yaw)
            n_inside += inside
    assert 200 < n_inside < 1800
    # the symbolic form is the same function
    X, Y, C, S = (ca.SX.sym(k) for k in "xycs")
    f = ca.Function("rows", [X, Y, C, S], [ca.vertcat(*rows.values(X, Y, C, S))])
    x, y, yaw = 0.03, -0.02, 0.7
    assert np.allclose(np.array(f(x, y, math.cos(yaw), math.sin(yaw))).ravel(), -rows.margins(x, y, yaw))
    assert np.allclose(rows.values(x, y, math.cos(yaw), math.sin(yaw)), -rows.margins(x, y, yaw))
    assert Environment(None, [surface]).corners_rows("stone", a, b).A.shape == (16, 4)


def _fits_by_scan(L, W, a, b, n=20001):
    """Some yaw puts the sole's rotated bounding box inside the rectangle (x, y free)."""
    yaw = np.linspace(0.0, np.pi / 2, n)
    c, s = np.cos(yaw), np.sin(yaw)
    return bool(np.any((a * c + b * s <= L) & (a * s + b * c <= W)))


def test_fits_agrees_with_a_yaw_scan():
    rng = np.random.default_rng(2)
    checked = tilted = 0
    for _ in range(3000):
        L, W = rng.uniform(0.05, 0.3, 2)
        a, b = rng.uniform(0.02, 0.4), rng.uniform(0.005, 0.1)
        small, large = _fits_by_scan(L, W, a * 0.999, b * 0.999), _fits_by_scan(L, W, a * 1.001, b * 1.001)
        if small != large:  # within 0.1 % of the limit: the scan cannot tell
            continue
        surface = Surface("s", np.eye(3), np.zeros(3), L, W, 0.5)
        try:
            ok = fits(surface, (a, b))
        except ContactError as exc:
            assert exc.name == "s"
            ok = False
        assert ok == small, (L, W, a, b)
        checked += 1
        tilted += ok and not (max(a, b) <= max(L, W) and min(a, b) <= min(L, W))
    assert checked > 2500 and tilted > 10  # some soles fit only across the surface
    print(f"fits: {checked} cases agree with the yaw scan, {tilted} fit only tilted")


def test_a_sole_that_cannot_fit_is_named():
    env = Environment.stepping_stones([(0, 0, 0)], 0.7, half_length=0.08, half_width=0.08)
    with pytest.raises(ContactError, match="stone_1") as info:
        env.fits("stone_1", (0.12, 0.06))
    assert info.value.name == "stone_1"
    with pytest.raises(ContactError, match="sole"):
        env.fits("stone_1", (0.0, 0.05))


# ----------------------------------------------------------------------------
# Floors and supports
# ----------------------------------------------------------------------------


def test_a_foot_stands_up_to_the_friction_angle():
    for mu in (0.3, 0.8):
        limit = math.degrees(math.atan(mu))
        assert check_support(Environment.ramp(limit - 0.1, mu).surface("ramp"), "foot").name == "ramp"
        with pytest.raises(ContactError, match="friction angle") as info:
            check_support(Environment.ramp(limit + 0.1, mu).surface("ramp"), "foot")
        assert info.value.name == "ramp"
        assert check_support(Environment.ramp(limit + 0.1, mu).surface("ramp"), "hand").name == "ramp"


def test_check_support():
    env = Environment.wall(0.6, 0.5).with_surfaces(
        Surface("ceiling", rotation_rpy(math.pi, 0.0, 0.0), [0, 0, 2.2], 1.0, 1.0, 0.5)
    )
    assert env.check_support(GROUND, "foot").name == GROUND
    for name in ("wall", "ceiling"):
        assert env.check_support(name, "hand").name == name
        with pytest.raises(ContactError, match="foot") as info:
            env.check_support(name, "foot")
        assert info.value.name == name
    with pytest.raises(ContactError) as info:
        check_support(env.surface(GROUND), "knee")
    assert info.value.name == "contact_kind"
