"""Stances on environment surfaces in the NLP.

Oracles: pinocchio forward kinematics of the solved configurations (the sole frame's
placement against the surface's plane, normal and rectangle, computed here from the
surface's pose, not by the planner's rows), and the named errors of bad input.
"""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner.environment import Environment, Surface
from planner.errors import ContactError, ProblemError
from planner.kinematics import in_plane_pose, surface_placement
from planner.problem import Problem
from planner.scenes import rotation_rpy

FEET = ["left_foot", "right_foot"]


@pytest.fixture(scope="module")
def talos() -> robots.Robot:
    return robots.load("talos")


def _soles(robot: robots.Robot, q: np.ndarray) -> dict[str, pin.SE3]:
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    return {c: data.oMf[robot.frame_id(robot.contacts[c].frame)].copy() for c in FEET}


def _step_onto(robot: robots.Robot, environment: Environment, surface: str, knots: int = 3) -> Problem:
    """Double support, the right foot steps onto ``surface`` (a free foothold), double support."""
    start = _soles(robot, robot.q0)
    p = Problem(robot, intervals_per_phase=knots, cwc_scale=0.9, environment=environment)
    shift = p.phase(FEET, 0.8)
    p.phase(["left_foot"], 1.0, intervals=knots + knots % 2)
    p.phase({"left_foot": "ground", "right_foot": surface}, 1.0)
    p.keyframe(at=shift.end, com=[None, start["left_foot"].translation[1], None], tolerance=0.01)
    lifted = start["right_foot"].translation + [0.15, 0.0, 0.2]
    p.keyframe(at=0.8 + 0.5, frames={"right_foot": lifted}, tolerance=0.02)
    p.keyframe(at="end", com=[0.15, 0.0, None], tolerance=0.02)
    return p


def _check_stances_on_surfaces(robot: robots.Robot, solution, environment: Environment) -> int:
    """Every knot of every stance off the ground: the sole on its surface's plane, its normal
    along the surface's, its four corners inside the rectangle (pinocchio FK against the
    environment's own surface pose). Returns the number of stances checked."""
    for key, record in solution.surfaces.items():
        contact, first = key.rsplit("@", 1)
        surface = environment.surface(record["name"])
        sole = robot.contacts[contact]
        corners = np.array(
            [
                [sx * sole.half_length, sy * sole.half_width, 0.0]
                for sx, sy in ((1, 1), (1, -1), (-1, -1), (-1, 1))
            ]
        )
        k = int(first)
        while k < len(solution.t) and solution.active[contact][k]:
            data = robot.model.createData()
            pin.framesForwardKinematics(robot.model, data, solution.q[k])
            placement = data.oMf[robot.frame_id(sole.frame)]
            world = placement.translation + corners @ placement.rotation.T
            local = (world - surface.translation) @ surface.rotation
            np.testing.assert_allclose(local[:, 2], 0.0, atol=1e-6)
            np.testing.assert_allclose(placement.rotation[:, 2], surface.normal, atol=1e-6)
            assert np.all(np.abs(local[:, 0]) <= surface.half_length + 1e-6), (key, k)
            assert np.all(np.abs(local[:, 1]) <= surface.half_width + 1e-6), (key, k)
            k += 1
    return len(solution.surfaces)


def test_step_up_onto_a_stair(talos: robots.Robot) -> None:
    environment = Environment.stairs(1, rise=0.1, run=0.4, width=0.8, mu=0.8, start_x=0.15)
    solution = planner.solve(_step_onto(talos, environment, "step_1"), verbose=False)
    assert solution.success, solution.stats
    assert _check_stances_on_surfaces(talos, solution, environment) == 1
    report = planner.verify(solution)
    assert report.ok, report
    # the step's back edge is 0.15 m ahead of the start: the free foothold goes as near as the
    # corner rows let it, so a rear corner sits on the edge
    placement = _soles(talos, solution.q[-1])["right_foot"]
    rear = placement.translation[0] - talos.contacts["right_foot"].half_length
    assert rear >= 0.15 - 1e-6


def test_step_onto_a_ramp(talos: robots.Robot) -> None:
    environment = Environment.ramp(12.0, mu=0.8, start_x=0.12)
    solution = planner.solve(_step_onto(talos, environment, "ramp"), verbose=False)
    assert solution.success, solution.stats
    assert _check_stances_on_surfaces(talos, solution, environment) == 1
    report = planner.verify(solution)
    assert report.ok, report


def test_surface_placement_round_trip() -> None:
    rng = np.random.default_rng(3)
    for _ in range(50):
        R = rotation_rpy(*rng.uniform(-1.2, 1.2, 3))
        surface = Surface("s", R, rng.uniform(-1, 1, 3), 0.3, 0.2, 0.7)
        pose = rng.uniform([-0.3, -0.2, -np.pi], [0.3, 0.2, np.pi])
        placement = surface_placement(surface, pose)
        # independent: the contact frame's z is the normal, its origin on the plane
        np.testing.assert_allclose(placement.rotation[:, 2], R[:, 2], atol=1e-12)
        assert abs((placement.translation - surface.translation) @ R[:, 2]) < 1e-12
        back, height = in_plane_pose(surface, placement)
        np.testing.assert_allclose(back, pose, atol=1e-12)
        assert abs(height) < 1e-12


def test_bad_surfaces_are_named_before_any_solve(talos: robots.Robot) -> None:
    stones = Environment.stepping_stones(
        [(0.3, -0.1, 0.05), (0.6, 0.1, 0.05)], mu=0.8, half_length=0.05, ground=True
    )
    p = Problem(talos, environment=stones)
    with pytest.raises(ContactError, match="nowhere") as unknown:
        p.phase({"left_foot": "nowhere"}, 1.0)
    assert unknown.value.name == "nowhere"
    with pytest.raises(ContactError, match="cannot fit") as small:
        p.phase({"left_foot": "stone_1"}, 1.0)
    assert small.value.name == "stone_1"
    ceiling = Surface("ceiling", rotation_rpy(np.pi, 0.0, 0.0), [0.0, 0.0, 2.0], 1.0, 1.0, 0.8)
    p = Problem(talos, environment=Environment(0.8, [ceiling]))
    with pytest.raises(ContactError, match="a foot cannot stand") as up:
        p.phase({"left_foot": "ceiling"}, 1.0)
    assert up.value.name == "ceiling"
    with pytest.raises(ContactError, match="zero area") as flat:
        Surface("sheet", np.eye(3), [0.0, 0.0, 0.0], 0.5, 0.0, 0.8)
    assert flat.value.name == "sheet.half_width"
    with pytest.raises(ProblemError, match="environment"):
        Problem(talos, environment="stairs")


def test_bad_stances_are_named_before_any_solve(talos: robots.Robot) -> None:
    environment = Environment.stairs(1, rise=0.1, run=0.4, width=0.8, mu=0.8, start_x=0.15)
    # a contact that stays down while its phases name two surfaces
    p = Problem(talos, intervals_per_phase=2, environment=environment)
    p.phase(FEET, 0.5)
    p.phase({"left_foot": "ground", "right_foot": "step_1"}, 0.5)
    with pytest.raises(ProblemError, match="different surfaces"):
        planner.initial_guess(p)
    # a landing keyframe off the step's plane, and one with a corner over the edge
    for target, message in (([0.3, -0.085, 0.0], "off the plane"), ([0.2, -0.085, 0.1], "outside")):
        p = Problem(talos, intervals_per_phase=2, environment=environment)
        p.phase(FEET, 0.5)
        p.phase(["left_foot"], 0.5)
        p.phase({"left_foot": "ground", "right_foot": "step_1"}, 0.5)
        p.keyframe(at=p.phases[1].end, frames={"right_foot": target})
        with pytest.raises(ProblemError, match=message) as bad:
            planner.initial_guess(p)
        assert bad.value.name == "frames[right_foot]"


@pytest.mark.parametrize(
    ("name", "stances"), [("talos_stairs", 3), ("talos_slope", 1), ("talos_stepping_stones", 2)]
)
def test_catalogue_terrain_problems(talos: robots.Robot, name: str, stances: int) -> None:
    problem = problems.build(name, knots=3)  # small: the catalogue's default is 6
    solution = planner.solve(problem, verbose=False)
    assert solution.success, solution.stats
    assert _check_stances_on_surfaces(talos, solution, problem.environment) == stances
    report = planner.verify(solution)
    assert report.ok, report


def test_the_runtime_does_not_import_cdd() -> None:
    """pycddlib is an sdist in the test extra only: the runtime (the planner, the catalogue, the
    command line, the viewer, the plots, the simulator, and a GIWC with its static region) must
    not import it."""
    code = (
        "import sys, planner, planner.cli, planner.viz.meshcat_viewer, planner.viz.plots, "
        "planner.sim.simulate, problems\n"
        "from planner.cwc import ContactWrenchCone\n"
        "from planner.giwc import giwc, static_com_region\n"
        "[problems.get(n) for n in problems.NAMES]\n"
        "import numpy as np\n"
        "static_com_region(giwc([(ContactWrenchCone(0.1, 0.05, 0.8), np.eye(3), np.zeros(3))]))\n"
        "print(sorted(m for m in sys.modules if m == 'cdd' or m.startswith('cdd.')))"
    )
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "[]"


def test_mujoco_scene_holds_the_surfaces_as_boxes(talos: robots.Robot) -> None:
    import mujoco

    from planner.environment import solid
    from planner.sim.mjcf import build_model

    environment = Environment.stepping_stones([(0.3, -0.1, 0.05, 8.0, -5.0, 20.0)], mu=0.6)
    stone = environment.surface("stone_1")
    depth = 2 * solid(stone).half_sizes[2]
    sim = build_model(talos, surfaces=[stone])
    data = mujoco.MjData(sim.model)
    mujoco.mj_forward(sim.model, data)
    geom = sim.model.geom("surface_stone_1")
    frame = data.geom_xmat[geom.id].reshape(3, 3)
    # MuJoCo's own placement of the box: its top face is the stone's rectangle
    np.testing.assert_allclose(
        data.geom_xpos[geom.id] + frame[:, 2] * depth / 2, stone.translation, atol=1e-9
    )
    np.testing.assert_allclose(frame, stone.rotation, atol=1e-9)
    np.testing.assert_allclose(geom.size, [stone.half_length, stone.half_width, depth / 2])
    assert geom.friction[0] == pytest.approx(0.6)
