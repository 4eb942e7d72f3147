"""The catalogue on every biped: robot-neutral names with their talos_* aliases, -p robot=, footholds
from the robot's own stance in q0 (pinocchio) and default lengths scaled by its leg length."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import problems
import robots
from planner.cli import main
from planner.errors import ProblemError, RobotError
from planner.schedule import schedule

BIPEDS = ("talos", "talos_legs", "g1", "romeo")
FEET = ("left_foot", "right_foot")


def soles(robot: robots.Robot) -> dict[str, np.ndarray]:
    """Sole centres (3,) in q0, by pinocchio."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    return {f: data.oMf[robot.model.getFrameId(f)].translation.copy() for f in FEET}


def hip_height(robot: robots.Robot) -> float:
    """Mean height of the first joint below the root on each leg above its sole in q0 (m)."""
    model, data = robot.model, robot.model.createData()
    pin.framesForwardKinematics(model, data, robot.q0)
    heights = []
    for foot in FEET:
        frame = model.frames[model.getFrameId(foot)]
        hip = model.supports[frame.parentJoint][2]
        heights.append(data.oMi[hip].translation[2] - data.oMf[model.getFrameId(foot)].translation[2])
    return float(np.mean(heights))


def test_aliases_name_the_same_problem_and_are_listed() -> None:
    assert not set(problems.ALIASES) & set(problems.available())
    for alias, name in problems.ALIASES.items():
        assert name in problems.available()
        assert problems.get(alias) is problems.get(name)
        assert problems.aliases(name) == [alias]
        assert problems.robot(alias) == "talos"
        assert f"alias {alias}" in problems.get(name).__doc__.strip().splitlines()[0]


def test_planner_problems_lists_the_aliases(capsys) -> None:
    assert main(["problems"]) == 0
    out = capsys.readouterr().out.splitlines()
    for alias, name in problems.ALIASES.items():
        header = next(line for line in out if line.startswith(f"{name} (robot "))
        assert f"alias {alias}" in header


def test_an_alias_builds_the_problem_of_its_name() -> None:
    a, b = problems.build("talos_walk", knots=3), problems.build("walk", knots=3)
    assert a.name == "talos_walk" and b.name == "walk"
    assert a.phases == b.phases
    assert [(k.at, k.frames.keys(), k.tolerance) for k in a.keyframes] == [
        (k.at, k.frames.keys(), k.tolerance) for k in b.keyframes
    ]


@pytest.mark.parametrize("robot", BIPEDS)
@pytest.mark.parametrize(
    "name", ["step", "sway", "walk", "turn", "stairs", "slope", "stepping_stones", "walk_fast"]
)
def test_every_biped_problem_builds_on_every_biped(name, robot) -> None:
    problem = problems.build(name, robot=robot, knots=2)
    assert problem.robot.name == robot and problem.parameters["robot"] == robot
    s = schedule(problem)  # the footholds: on their surfaces, corners inside (named errors otherwise)
    start = soles(problem.robot)
    for stance in s.stances:
        if stance.first == 0:  # the start: the robot's own stance in q0
            np.testing.assert_allclose(stance.placement[:2], start[stance.contact][:2], atol=1e-9)


@pytest.mark.parametrize("robot", ["g1", "romeo"])
def test_step_lengths_scale_with_the_leg_length(robot) -> None:
    own, talos = robots.load(robot), robots.load("talos")
    scale = hip_height(own) / hip_height(talos)
    p = problems.build("step", robot=robot, knots=2)
    right, left = soles(own)["right_foot"], soles(own)["left_foot"]
    landing = p.keyframes[1].frames["right_foot"].position
    np.testing.assert_allclose(landing, right + [0.2 * scale, 0.0, 0.0], atol=1e-12)
    np.testing.assert_allclose(p.keyframes[0].com[1], left[1], atol=1e-12)  # CoM over its own left sole
    (swing,) = [ph for ph in p.phases if ph.contacts == ("left_foot",)]
    assert swing.swing_height == pytest.approx(0.05 * scale, abs=1e-12)
    assert 0.5 < scale < 1.0  # smaller than Talos: shorter steps


def test_on_talos_the_lengths_are_the_defaults() -> None:
    p = problems.build("step", knots=2)
    right = soles(robots.load("talos"))["right_foot"]
    np.testing.assert_array_equal(p.keyframes[1].frames["right_foot"].position, right + [0.2, 0.0, 0.0])
    assert [ph.swing_height for ph in p.phases] == [None, 0.05, None]
    sway = problems.build("sway", knots=2)
    assert [k.com[1] for k in sway.keyframes if k.com is not None] == [0.06, -0.06]


def test_sway_scales_with_the_stance_width() -> None:
    g1, talos = soles(robots.load("g1")), soles(robots.load("talos"))
    ratio = (g1["left_foot"][1] - g1["right_foot"][1]) / (talos["left_foot"][1] - talos["right_foot"][1])
    p = problems.build("sway", robot="g1", knots=2)
    swayed = [k.com[1] for k in p.keyframes if k.com is not None]
    np.testing.assert_allclose(swayed, [0.06 * ratio, -0.06 * ratio])


def test_stairs_start_ahead_of_the_robots_toes() -> None:
    for robot in BIPEDS:
        p = problems.build("stairs", robot=robot, knots=2)
        own = robots.load(robot)
        toe = max(s[0] for s in soles(own).values()) + own.contacts["left_foot"].half_length
        riser = p.environment.surface("step_1").translation[0] - p.environment.surface("step_1").half_length
        assert 0.03 < riser - toe < 0.07, robot


def test_hand_support_needs_hands_and_names_the_robots_that_have_them() -> None:
    with pytest.raises(ProblemError) as error:
        problems.build("hand_support", robot="g1")
    assert error.value.name == "robot"
    assert "robot=talos" in str(error.value) and "right_hand" in str(error.value)


def test_twist_finds_the_waist_and_shoulder_joints() -> None:
    talos = problems.build("twist", knots=2)
    (posture,) = [k.posture for k in talos.keyframes if k.posture.get("torso_1_joint")]
    assert posture == {"torso_1_joint": 0.5, "arm_left_2_joint": 0.8, "arm_right_2_joint": -0.8}
    g1 = robots.load("g1")
    p = problems.build("twist", robot="g1", knots=2)
    (posture,) = [k.posture for k in p.keyframes if len(k.posture) == 3]
    data = g1.model.createData()
    pin.computeJointJacobians(g1.model, data, g1.q0)
    waist, *arms = posture
    axis = data.J[3:, g1.model.idx_vs[g1.model.getJointId(waist)]]
    assert abs(axis[2]) > np.cos(np.radians(20))
    for arm in arms:
        j = g1.model.getJointId(arm)
        axis = data.J[3:, g1.model.idx_vs[j]]
        assert abs(axis[0]) > np.cos(np.radians(30))
        # out: the hand moves away from the body (its y grows in magnitude) for a small rotation
        side = np.sign(data.oMi[j].translation[1])
        assert side * posture[arm] * axis[0] > 0
    with pytest.raises(ProblemError, match="waist yaw joint"):
        problems.build("twist", robot="talos_legs")


def test_an_unknown_robot_is_named() -> None:
    with pytest.raises(RobotError) as error:
        problems.build("step", robot="no_such_robot")
    assert error.value.name == "robot"
