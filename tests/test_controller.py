"""Whole-body QP controller in MuJoCo: a standing Talos pushed at the pelvis, measured
wrenches against the true CWC, a plan outside the cone, torque saturation reports."""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np
import pinocchio as pin
import pytest

import robots
from planner.sim.events import summarize
from planner.sim.mjcf import build_model
from planner.sim.qp_controller import QPGains, WholeBodyQP
from planner.sim.reference import static_reference
from planner.sim.simulate import bisect, simulate
from planner.sim.tracking import JointPD, Push, track
from planner.solution import Solution

G = 9.81
BOTH = ["left_foot", "right_foot"]
# Forward push on the pelvis, 0.1 s from t = 0.3 s of a 1.2 s stand. Measured (both soles,
# 20 ms line-contact events): joint PD tips both soles onto their front edges at 200, 250,
# 400 and 600 N; the QP controller keeps them flat at 250 N (its cone at 0.9 of the sole;
# at 0.85: flat up to 400 N, falls at 500 N).
PUSH = Push(np.array([250.0, 0.0, 0.0]), start=0.3, duration=0.1)


@pytest.fixture(scope="module")
def talos_sim():
    return build_model(robots.load("talos"))


@pytest.fixture(scope="module")
def pushed(talos_sim):
    """``{controller: (recording, report)}`` of the pushed stand with each controller."""
    robot = talos_sim.robot
    reference = static_reference(robot, robot.q0, BOTH, 1.2)
    runs = {}
    for make in (WholeBodyQP, JointPD):
        controller = make(talos_sim, reference)
        recording = track(talos_sim, reference, controller, settle=0.0, hold=0.0, push=PUSH)
        runs[controller.name] = (recording, summarize(recording, talos_sim.soles, 1.0, robot.mass))
    return runs


def test_qp_keeps_the_soles_flat_under_a_push_that_tips_them_with_pd(pushed) -> None:
    qp, pd = pushed["qp"][1], pushed["pd"][1]
    print(f"\nqp: {qp.summary()}\npd: {pd.summary()}")
    assert qp.flat, qp.summary()
    assert not pd.flat
    for contact in BOTH:
        # PD: the soles roll onto an edge while the push acts (0.3 to 0.4 s).
        assert 0.3 <= pd.contacts[contact].edge_time <= 0.45
        assert qp.contacts[contact].max_tilt_deg < 0.2
        assert qp.contacts[contact].plan_outside_time is None  # the standing plan is in the cone
    # The push moved the robot: the CoM went forward and came back.
    recording = pushed["qp"][0]
    forward = recording.com[:, 0] - recording.com[0, 0]
    assert forward.max() > 5e-3 and abs(forward[-1]) < forward.max() / 2
    # The CoM error of the report is the distance to the standing posture's own CoM.
    robot = robots.load("talos")
    planned = pin.centerOfMass(robot.model, robot.model.createData(), robot.q0)
    np.testing.assert_allclose(
        qp.max_com_error, np.linalg.norm(recording.com - planned, axis=1).max(), rtol=1e-9
    )


@pytest.mark.parametrize("controller", ["qp", "pd"])
def test_measured_wrench_stays_in_the_true_cone(pushed, talos_sim, controller) -> None:
    """MuJoCo's box soles can only produce wrenches of the true CWC (their corner forces
    are in Coulomb cones inside the CWC's pyramids): the measured wrench, built from
    MuJoCo's contact points, must be in it. Under the QP it is also in the controller's
    own cone (0.9 of the sole's size) up to the soft-contact error; under PD the push
    drives the CoP past it, to the edge."""
    recording, _ = pushed[controller]
    weight = talos_sim.robot.mass * G
    worst_true, worst_controller = np.inf, np.inf
    for contact in BOTH:
        sole = talos_sim.soles[contact]
        wrench = recording.wrench[contact]
        worst_true = min(worst_true, sole.cone().margins(wrench).min() / weight)
        worst_controller = min(
            worst_controller, sole.cone(QPGains().cwc_scale).margins(wrench).min() / weight
        )
    print(
        f"{controller}: worst margin / mg, true cone {worst_true:.2e}, controller cone {worst_controller:.2e}"
    )
    assert worst_true > -1e-4  # contact points sit mid-penetration, a hair off the box
    if controller == "qp":
        assert worst_controller > -1.5e-3
    else:
        assert worst_controller < -3e-3


def test_a_plan_outside_the_cone_is_reported(talos_sim) -> None:
    """The double-support posture planned on the left foot only: the CoM is between the
    feet, beyond the left sole's inner edge, so the plan's wrench (the weight through the
    CoM) is outside the true CWC (a CoP row)."""
    robot = talos_sim.robot
    q = robot.q0
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    sole = data.oMf[robot.frame_id("left_foot")]
    com = pin.centerOfMass(robot.model, data, q)
    lateral = sole.rotation.T @ (com - sole.translation)
    assert abs(lateral[1]) > talos_sim.soles["left_foot"].half_width  # independent of the report
    knots = 3
    t = np.linspace(0.0, 0.3, knots)
    zero = np.zeros((knots, robot.nv))
    wrench = np.tile([0.0, 0.0, robot.mass * G, 0.0, 0.0, 0.0], (knots, 1))
    plan = Solution(
        robot="talos",
        t=t,
        q=np.tile(q, (knots, 1)),
        v=zero,
        a=zero,
        wrenches={"left_foot": wrench},  # a plan may name only the contacts it uses
        active={"left_foot": np.ones(knots, bool)},
        phase_durations=[0.3],
        phase_knots=[0],
    )
    report = simulate(plan, [1.0], sim=talos_sim, settle=0.1, hold=0.1)[0].report
    contact = report.contacts["left_foot"]
    print(report.summary())
    assert contact.plan_outside_time == pytest.approx(0.0, abs=2e-3)
    expected_row = "cop -y" if lateral[1] < 0 else "cop +y"
    assert contact.plan_outside_row.lower().replace("_", " ") == expected_row
    excess = (abs(lateral[1]) - talos_sim.soles["left_foot"].half_width) / 1.0  # CoP beyond the edge, m
    assert contact.plan_cone_margin == pytest.approx(-excess, rel=0.05)
    assert "left_foot: the plan's wrench leaves the true CWC" in report.summary()


def _weak_elbow(robot: robots.Robot) -> tuple[robots.Robot, str, float]:
    """``robot`` with the arm joint that carries the largest gravity torque at ``q0`` limited
    to half of that torque; the joint and its static torque (N m)."""
    data = robot.model.createData()
    gravity = pin.computeGeneralizedGravity(robot.model, data, robot.q0)[6:]
    arms = [i for i, name in enumerate(robot.joint_names) if name.startswith("arm_left")]
    joint = max(arms, key=lambda i: abs(gravity[i]))
    model = pin.Model(robot.model)
    model.effortLimit[6 + joint] = abs(gravity[joint]) / 2
    return dataclasses.replace(robot, model=model), robot.joint_names[joint], float(gravity[joint])


@pytest.mark.parametrize("controller", ["pd", "qp"])
def test_torque_saturation_is_reported(controller) -> None:
    """A left arm joint limited to half the torque that holds the arm up: standing still
    needs more, so it is at its limit the whole time, and only it."""
    robot, joint, static = _weak_elbow(robots.load("talos"))
    assert abs(static) > 2.0  # a joint gravity loads, so halving its limit matters
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sim = build_model(robot)
    reference = static_reference(robot, robot.q0, BOTH, 0.5)
    make = {"pd": JointPD, "qp": WholeBodyQP}[controller]
    recording = track(sim, reference, make(sim, reference), settle=0.0, hold=0.0)
    report = summarize(recording, sim.soles, 1.0, robot.mass)
    print(report.summary())
    assert set(report.saturation) == {joint}
    assert report.saturation[joint] == pytest.approx(report.simulated, abs=5e-3)
    assert report.saturation_time == report.saturation[joint]
    assert f"{joint} {report.saturation[joint]:.3f} s" in report.summary()
    assert "simulated with clamped torques" in report.summary()
    if controller == "pd":
        assert report.max_torque_ratio > 1.0  # PD asks for more than the limit


def test_bisect_finds_a_threshold() -> None:
    calls = []

    def below(x: float) -> bool:
        calls.append(x)
        return x <= 0.3

    assert bisect(below, 0.0, 1.0, 3) == (0.25, 0.375)
    assert calls == [0.0, 1.0, 0.5, 0.25, 0.375]
    assert bisect(below, 0.5, 1.0, 3) == (None, 0.5)
    assert bisect(below, 0.0, 0.2, 3) == (0.2, None)


def test_every_qp_of_a_g1_replay_is_solved() -> None:
    """Every QP the controller solves in a replay of ``sway`` on g1 meets its own rows: the equalities
    and the bounds of the inequalities hold at the returned torques and forces (numpy residuals of
    the recorded QP). A QP that ProxQP calls infeasible while it is not (its infeasibility test too
    loose for the primal LDLT backend, warm-started) returns an unfinished iterate, far outside them."""
    import planner
    import problems
    from planner.sim.reference import from_solution
    from planner.sim.simulate import scene

    problem = problems.build("sway", robot="g1", knots=3)
    solution = planner.solve(problem, verbose=False, derivatives="assembled")
    assert solution.stats["success"], solution.stats["status"]
    robot = robots.load("g1")
    sim = scene(solution, robot)
    reference = from_solution(solution, robot)
    controller = WholeBodyQP(sim, reference)
    controller.problems = []
    track(sim, reference, controller, settle=0.5, hold=0.5)
    assert len(controller.problems) > 1000
    worst = 0.0
    for _, _, _, eq_a, eq_b, in_a, lower, upper, x in controller.problems:
        scale = 1.0 + np.abs(eq_b).max(initial=0.0)
        rows = in_a @ x
        worst = max(worst, np.abs(eq_a @ x - eq_b).max(initial=0.0) / scale,
                    np.maximum(lower - rows, rows - upper).max(initial=0.0) / scale)
    assert worst < 1e-4, worst
