"""MuJoCo check of planned motions: model, state mapping, standing, contact measurements,
tracking of a synthetic single-support motion, time scaling, report and CLI."""

from __future__ import annotations

import dataclasses
import json
import warnings
import xml.etree.ElementTree as ET

import mujoco
import numpy as np
import pinocchio as pin
import pytest
from scipy.optimize import linprog

import planner
import problems
import robots
from planner.cli import main
from planner.errors import SimulationError
from planner.sim.events import Thresholds, summarize, tilt_deg
from planner.sim.measure import Recording, SideContacts, contact_forces
from planner.sim.mjcf import MASSLESS_MASS, SimOptions, build_model, inertia_errors, urdf_for_mujoco
from planner.sim.plots import plot_cop, plot_tilt
from planner.sim.qp_controller import WholeBodyQP
from planner.sim.reference import from_solution, inverse_dynamics, static_reference
from planner.sim.report import SideContact, report_table
from planner.sim.simulate import robustness, simulate
from planner.sim.tracking import track
from planner.solution import Solution

G = 9.81


def _build(name: str):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # romeo's repaired inertias, tested below
        return build_model(robots.load(name))


@pytest.fixture(scope="module")
def talos_sim():
    return _build("talos")


@pytest.fixture(scope="module")
def standing(talos_sim):
    robot = talos_sim.robot
    reference = static_reference(robot, robot.q0, ["left_foot", "right_foot"], 2.0)
    return track(talos_sim, reference, settle=0.0, hold=0.0)


def _random_configuration(robot, rng):
    q = robot.q0.copy()
    q[:3] = rng.normal(size=3)
    quat = rng.normal(size=4)
    q[3:7] = quat / np.linalg.norm(quat)
    q[7:] = rng.uniform(robot.q_min, robot.q_max)
    return q


# ------------------------------------------------------------------------------ model
@pytest.mark.parametrize("name", robots.available())
def test_model_matches_pinocchio(name):
    sim = _build(name)
    robot, model = sim.robot, sim.model
    assert abs(model.body_mass.sum() - robot.mass) < 1e-6
    errors = inertia_errors(sim)
    repaired = {"romeo": {"RShoulderYaw", "RElbowYaw"}}.get(name, set())
    assert {joint for joint, e in errors.items() if e > 1e-6} == repaired
    colliding = [
        model.geom(i).name for i in range(model.ngeom) if model.geom_contype[i] or model.geom_conaffinity[i]
    ]
    assert sorted(colliding) == ["floor", "left_foot_sole", "right_foot_sole"]
    for contact, sole in ((c, robot.contacts[c]) for c in robot.feet):
        size = model.geom_size[sim.sole_geoms[contact]]
        np.testing.assert_allclose(size[:2], [sole.half_length, sole.half_width])
        assert model.geom_friction[sim.sole_geoms[contact]][0] == sole.mu
    np.testing.assert_allclose(model.actuator_forcerange[:, 1], robot.tau_max)
    assert [model.actuator(i).name for i in range(model.nu)] == robot.joint_names
    assert model.opt.cone == mujoco.mjtCone.mjCONE_ELLIPTIC


def test_unreadable_meshes_become_boxes():
    robot = robots.load("romeo")
    text = urdf_for_mujoco(robot)
    assert ".dae" not in text and "<box" in text and "package://" not in text
    with pytest.warns(UserWarning, match="RShoulderYaw"):
        build_model(robot)


def test_massless_moving_links_compile(tmp_path, monkeypatch):
    """example-robot-data's human chains its hip and ankle joints through links without mass,
    which MuJoCo refuses as moving bodies: they get MASSLESS_MASS, and the model is pinocchio's
    to 1e-6 (masses, inertias)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path))
    robot = robots.load(
        str(robots.share_dir() / "example-robot-data/robots/human_description/robots/human.urdf")
    )
    massless = [
        link.get("name")
        for link in ET.parse(robot.urdf_path).getroot().findall("link")
        if link.find("inertial") is None
    ]
    assert len(massless) > 4  # hips and ankles of both legs at least
    sim = build_model(robot)
    masses = {sim.model.body(name).mass[0] for name in massless}
    assert masses == {MASSLESS_MASS}
    assert abs(sim.model.body_mass.sum() - robot.mass) < 1e-6 * robot.mass
    assert max(inertia_errors(sim).values()) <= 1e-6


# ------------------------------------------------------------------------------ mapping
@pytest.mark.parametrize("name", robots.available())
def test_state_mapping_reproduces_pinocchio(name):
    sim = _build(name)
    robot, model = sim.robot, sim.model
    data = robot.model.createData()
    rng = np.random.default_rng(1)
    velocity = np.zeros(6)
    for _ in range(3):
        q, v = _random_configuration(robot, rng), rng.normal(size=robot.nv)
        mj_data = mujoco.MjData(model)
        mj_data.qpos[:], mj_data.qvel[:] = sim.state_map.to_mujoco(q, v)
        mujoco.mj_forward(model, mj_data)
        pin.forwardKinematics(robot.model, data, q, v)
        pin.updateFramePlacements(robot.model, data)
        bodies = [f for f in robot.model.frames if f.type == pin.FrameType.BODY]
        assert len(bodies) == model.nbody - 1  # every link but the world
        for frame in bodies:
            body = model.body(frame.name).id
            fid = robot.model.getFrameId(frame.name)
            np.testing.assert_allclose(mj_data.xpos[body], data.oMf[fid].translation, atol=1e-6)
            np.testing.assert_allclose(mj_data.xmat[body].reshape(3, 3), data.oMf[fid].rotation, atol=1e-6)
            mujoco.mj_objectVelocity(model, mj_data, mujoco.mjtObj.mjOBJ_XBODY, body, velocity, 1)
            expected = pin.getFrameVelocity(robot.model, data, fid, pin.LOCAL)
            np.testing.assert_allclose(velocity[3:], expected.linear, atol=1e-6)
            np.testing.assert_allclose(velocity[:3], expected.angular, atol=1e-6)
        q_back, v_back = sim.state_map.from_mujoco(mj_data.qpos, mj_data.qvel)
        np.testing.assert_allclose(q_back, q, atol=1e-12)
        np.testing.assert_allclose(v_back, v, atol=1e-12)


# ------------------------------------------------------------------------------ standing
def _standing_checks(recording, robot):
    weight = robot.mass * G
    last = recording.t > recording.t[-1] - 0.5
    normal = sum(w[last, 2] for w in recording.wrench.values()).mean()
    assert abs(normal / weight - 1) < 0.01, normal / weight - 1
    for contact in robot.feet:
        drift = np.linalg.norm(recording.position[contact] - recording.position[contact][0], axis=1)
        assert drift.max() < 1e-3
        tilt = np.degrees(np.arccos(np.clip(recording.rotation[contact][:, 2, 2], -1, 1)))
        assert tilt.max() < 0.5
    return normal / weight - 1


def test_talos_stands_still(standing, talos_sim):
    robot = talos_sim.robot
    error = _standing_checks(standing, robot)
    print(f"talos standing: normal force / mg - 1 = {error:.1e}")
    report = summarize(standing, talos_sim.soles, 1.0, robot.mass)
    assert report.flat, report.summary()


def test_tilt_is_measured_from_the_planned_sole(standing, talos_sim):
    """The planned sole rotations are pinocchio's at the reference; tilt is the angle between the
    simulated and the planned sole normals: a sole standing as planned on a slope reads 0."""
    robot = talos_sim.robot
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    for contact in robot.feet:
        planned = data.oMf[robot.model.getFrameId(robot.contacts[contact].frame)].rotation
        expected = np.broadcast_to(planned, (len(standing.t), 3, 3))
        np.testing.assert_allclose(standing.expected_rotation[contact], expected)
        measured = standing.rotation[contact]
        world = np.degrees(np.arccos(np.clip(measured[:, 2, 2], -1, 1)))  # planned normal = world z here
        np.testing.assert_allclose(tilt_deg(standing, contact), world, atol=1e-5)
    slope = pin.rpy.rpyToMatrix(0.0, np.radians(12.0), 0.3)  # both on a 12 deg slope: still flat
    tilted = dataclasses.replace(
        standing,
        rotation={c: slope @ r for c, r in standing.rotation.items()},
        expected_rotation={c: slope @ r for c, r in standing.expected_rotation.items()},
    )
    for contact in robot.feet:
        np.testing.assert_allclose(tilt_deg(tilted, contact), tilt_deg(standing, contact), atol=1e-5)
        assert tilt_deg(tilted, contact).max() < 0.5
    rolled = dataclasses.replace(tilted, rotation=standing.rotation)  # the sole stayed level instead
    for contact in robot.feet:
        np.testing.assert_allclose(tilt_deg(rolled, contact), 12.0, atol=0.5)


@pytest.mark.parametrize("name", [n for n in robots.available() if n != "talos"])
def test_other_robots_stand_still(name):
    sim = _build(name)
    robot = sim.robot
    reference = static_reference(robot, robot.q0, ["left_foot", "right_foot"], 1.5)
    _standing_checks(track(sim, reference, settle=0.0, hold=0.0), robot)


def test_rest_wrench_is_weight_through_com(standing, talos_sim):
    """Sum of the measured sole wrenches in the world = m g up, CoP = CoM ground projection."""
    robot = talos_sim.robot
    last = standing.t > standing.t[-1] - 0.5
    net = standing.net_wrench[last].mean(axis=0)  # world frame, about the world origin
    np.testing.assert_allclose(net[:3], [0, 0, robot.mass * G], atol=1e-3 * robot.mass * G)
    # Same sum from the per-sole wrenches (sole frame, sole centre) moved to the world.
    total = np.zeros(3)
    for contact, wrench in standing.wrench.items():
        total += (standing.rotation[contact][last] @ wrench[last, :3, None])[..., 0].mean(axis=0)
    np.testing.assert_allclose(total, net[:3], atol=1e-6 * robot.mass * G)
    cop = np.array([-net[4], net[3]]) / net[2]
    com = standing.com[last].mean(axis=0)
    assert np.linalg.norm(cop - com[:2]) < 3e-3
    for contact, wrench in standing.wrench.items():
        assert np.all(standing.points[contact][last] == 4)  # four corners carry the foot
        assert not standing.line[contact][last].any()
        np.testing.assert_allclose(wrench[last, 2].mean(), robot.mass * G / 2, rtol=0.02)


# ------------------------------------------------------------------------------ motion
def _single_support_posture(robot, lift=0.03):
    """q0 moved so that the CoM is above the left sole centre and the right sole is lifted."""
    model, data = robot.model, robot.model.createData()
    q = robot.q0.copy()
    left, right = robot.frame_id("left_foot"), robot.frame_id("right_foot")
    pin.framesForwardKinematics(model, data, q)
    left_target, right_target = data.oMf[left].copy(), data.oMf[right].copy()
    right_target.translation[2] += lift
    for _ in range(50):
        pin.framesForwardKinematics(model, data, q)
        com = pin.centerOfMass(model, data, q)
        error = np.concatenate(
            [
                pin.log6(left_target.actInv(data.oMf[left])).vector,
                pin.log6(right_target.actInv(data.oMf[right])).vector,
                com[:2] - left_target.translation[:2],
            ]
        )
        if np.linalg.norm(error) < 1e-10:
            return q
        jacobian = np.vstack(
            [
                pin.computeFrameJacobian(model, data, q, left, pin.LOCAL),
                pin.computeFrameJacobian(model, data, q, right, pin.LOCAL),
                pin.jacobianCenterOfMass(model, data, q)[:2],
            ]
        )
        q = pin.integrate(model, q, -np.linalg.lstsq(jacobian, error, rcond=None)[0])
    raise AssertionError("single-support posture did not converge")


@pytest.fixture(scope="module")
def sway():
    """A 2 s upper-body motion on the left foot (torso yaw and pitch, arms), sin^4 profile
    (zero velocity and acceleration at both ends), wrenches from inverse dynamics."""
    robot = robots.load("talos")
    q_start = _single_support_posture(robot)
    duration, knots = 2.0, 101
    t = np.linspace(0.0, duration, knots)
    u, du = np.pi * t / duration, np.pi / duration
    s = np.sin(u) ** 4
    ds = 4 * np.sin(u) ** 3 * np.cos(u) * du
    dds = du**2 * (12 * np.sin(u) ** 2 * np.cos(u) ** 2 - 4 * np.sin(u) ** 4)
    q = np.tile(q_start, (knots, 1))
    v, a = np.zeros((knots, robot.nv)), np.zeros((knots, robot.nv))
    amplitudes = {"torso_1_joint": 0.4, "torso_2_joint": 0.2, "arm_left_1_joint": -0.6}
    for joint, amplitude in amplitudes.items():
        iv = robot.model.idx_vs[robot.model.getJointId(joint)]
        q[:, robot.joint_index(joint)] += amplitude * s
        v[:, iv], a[:, iv] = amplitude * ds, amplitude * dds
    active = {"left_foot": np.ones(knots, bool), "right_foot": np.zeros(knots, bool)}
    zero = {c: np.zeros((knots, 6)) for c in active}
    _, wrenches = inverse_dynamics(robot, q, v, a, active, zero)
    sole = robot.contacts["left_foot"]
    cone = {"half_length": sole.half_length, "half_width": sole.half_width, "mu": sole.mu}
    planning = {**cone, "half_length": 0.7 * sole.half_length, "half_width": 0.7 * sole.half_width}
    return Solution(
        robot="talos",
        t=t,
        q=q,
        v=v,
        a=a,
        wrenches=wrenches,
        active=active,
        phase_durations=[duration],
        phase_knots=[0],
        cones={"left_foot": planning},
        true_cones={"left_foot": cone},
    )


@pytest.fixture(scope="module")
def sway_results(sway, talos_sim):
    return simulate(sway, [1.0, 2.0], controller="pd", sim=talos_sim, hold=0.5)


def test_reference_time_scaling(sway):
    robot = robots.load("talos")
    k = 1.5
    reference = from_solution(sway, robot, k, step=4e-3)
    knots = np.searchsorted(reference.t, sway.t / k)
    np.testing.assert_allclose(reference.t[knots], sway.t / k)  # every knot is a sample
    assert np.diff(reference.t).max() <= 4e-3 / k + 1e-12
    # (the analytic fixture satisfies the trapezoidal rule only to O(h^3))
    np.testing.assert_allclose(reference.q[knots], sway.q, atol=1e-5)
    np.testing.assert_allclose(reference.v[knots], k * sway.v, atol=1e-4)
    np.testing.assert_allclose(reference.a[knots], k**2 * sway.a, atol=1e-12)
    # Between knots, the trapezoidal interpolant: a linear in time.
    between = np.arange(knots[3] + 1, knots[4])
    s = (reference.t[between, None] - reference.t[knots[3]]) / (reference.t[knots[4]] - reference.t[knots[3]])
    np.testing.assert_allclose(reference.a[between], k**2 * ((1 - s) * sway.a[3] + s * sway.a[4]), atol=1e-12)
    data = robot.model.createData()
    for i in (0, 30, 77, 301):
        # M a + b = S^T tau + J^T w at the scaled motion: base rows vanish with the wrench.
        jacobian = pin.computeFrameJacobian(
            robot.model, data, reference.q[i], robot.frame_id("left_foot"), pin.LOCAL
        )
        generalized = pin.rnea(robot.model, data, reference.q[i], reference.v[i], reference.a[i])
        residual = generalized - jacobian.T @ reference.wrenches["left_foot"][i]
        np.testing.assert_allclose(residual[:6], 0, atol=1e-8)
        np.testing.assert_allclose(residual[6:], reference.tau[i], atol=1e-8)
    # Before and after the motion: the first and last knots held at rest.
    _, v_rest, tau_rest = reference.sample(-1.0)
    assert not v_rest.any()
    np.testing.assert_array_equal(tau_rest, reference.rest_tau[0])
    rest = reference.rest_wrenches["left_foot"]
    np.testing.assert_allclose(rest[:, 2], robot.mass * G, rtol=1e-9)  # single support
    np.testing.assert_allclose(reference.wrench("left_foot", np.array([-1.0, 9.0])), rest)
    # At k = 1 the knots of a consistent plan get the plan's own torques and wrenches.
    tau, wrenches = inverse_dynamics(robot, sway.q, sway.v, sway.a, sway.active, sway.wrenches)
    replay = from_solution(sway, robot, 1.0)
    # (the last knot is sampled at the end of the last interval, off the analytic q by O(h^3))
    knots = np.searchsorted(replay.t, sway.t)[:-1]
    np.testing.assert_allclose(replay.tau[knots], tau[:-1], atol=1e-8)
    np.testing.assert_allclose(
        replay.wrenches["left_foot"][knots], sway.wrenches["left_foot"][:-1], atol=1e-8
    )


def test_sway_tracked_with_flat_foot(sway_results, talos_sim):
    result = sway_results[0]
    report, recording = result.report, result.recording
    weight = talos_sim.robot.mass * G
    contact = report.contacts["left_foot"]
    print(
        f"sway x1: wrench error RMS {contact.force_error:.2f} N ({contact.force_error / weight:.2%}"
        f" of mg), {contact.torque_error:.2f} N m; max tilt {contact.max_tilt_deg:.3f} deg,"
        f" slip {1e3 * contact.max_slip:.3f} mm, joint error {report.max_joint_error_deg:.3f} deg"
    )
    assert report.flat, report.summary()
    assert set(report.contacts) == {"left_foot"}  # the right foot swings
    assert contact.max_tilt_deg < 0.2 and contact.max_slip < 1e-3
    assert contact.force_error < 0.01 * weight
    assert contact.torque_error < 2e-3 * weight  # as a CoP error: below 2 mm
    assert contact.cop_margin > 0.02
    moving = (recording.t > 0) & (recording.t < recording.duration)
    assert np.ptp(recording.expected["left_foot"][moving, 5]) > 5  # the motion loads yaw


def test_sway_twice_as_fast_tips_onto_an_edge(sway_results):
    report = sway_results[1].report
    contact = report.contacts["left_foot"]
    assert not report.flat
    assert contact.edge_time is not None and 0 < contact.edge_time < report.duration
    assert contact.cop_margin < 2e-3
    assert "left_foot tilts onto an edge" in report.summary()
    table = report_table([r.report for r in sway_results])
    assert " 1.00  yes left_foot" in table and " 2.00   NO left_foot" in table


def test_sway_tracked_by_the_qp_controller(sway, talos_sim):
    """The whole-body QP follows the single-support motion with the sole flat, its wrench
    close to the planned one, and its torques within the limits."""
    report = simulate(sway, [1.0], controller="qp", sim=talos_sim, hold=0.5)[0].report
    weight = talos_sim.robot.mass * G
    contact = report.contacts["left_foot"]
    print("\n" + report_table([report]))
    assert report.flat, report.summary()
    assert contact.max_tilt_deg < 0.2 and contact.max_slip < 1e-3
    assert contact.force_error < 3e-3 * weight  # PD: about 1 % (test above)
    assert report.max_joint_error_deg < 0.5
    assert contact.plan_outside_time is None and contact.plan_cone_margin > 0
    assert report.max_torque_ratio <= 1.0 + 1e-6 and not report.saturation
    assert report.max_com_error < 0.01


def test_plots(sway_results, talos_sim):
    recordings = {r.speed: r.recording for r in sway_results}
    fig = plot_cop(recordings, talos_sim.soles, {"left_foot": (0.07, 0.04)})
    assert len(fig.axes) == 1 and len(fig.axes[0].lines) == 2  # the swing foot has no CoP
    assert len(plot_tilt(recordings).axes[0].lines) == 2 + 1


@pytest.mark.slow
def test_solved_centroidal_step_keeps_the_soles_flat() -> None:
    """The default problem (centroidal, a step): replayed with inverse-dynamics feedforward
    the soles stay flat and in place, the swing foot lands, and the measured wrenches follow
    the planned ones."""
    solution = planner.solve(problems.build("talos_step"), verbose=False)
    assert solution.success, solution.stats
    robot = robots.load("talos")
    result = simulate(solution, [1.0], controller="pd", robot=robot)[0]
    report, weight = result.report, robot.mass * G
    print("\n" + report_table([report]))
    assert report.flat, report.summary()
    assert set(report.contacts) == {"left_foot", "right_foot"}
    for contact in report.contacts.values():
        assert contact.max_tilt_deg < 0.5 and contact.max_slip < 2e-3
        assert contact.force_error < 0.03 * weight
    # the right sole lands where it was planned (the landing keyframe), within 5 mm
    landing = result.recording.position["right_foot"][-1]
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, solution.q[-1])
    planned = data.oMf[robot.frame_id("right_foot")].translation
    np.testing.assert_allclose(landing[:2], planned[:2], atol=5e-3)


@pytest.mark.parametrize(
    ("planned", "measured", "breaks"), [(0.1, 0.1, False), (0.5, 0.5, True), (0.5, 0.0, True)]
)
def test_line_contact_breaks_flatness_only_on_a_loaded_sole(
    talos_sim, planned: float, measured: float, breaks: bool
) -> None:
    """A synthetic recording: for 50 ms the sole's contact is on a line (or, measured load
    0, lifted off) while the plan has it carry ``planned`` of the weight: an unloading
    foot in double support, a supporting one, a supporting one that lifted off."""
    robot, sole = talos_sim.robot, talos_sim.soles["left_foot"]
    t = np.arange(-0.1, 0.3, 1e-3)
    n, weight = len(t), robot.mass * G
    line = (t > 0.1) & (t < 0.15)
    expected = np.tile([0.0, 0.0, planned * weight, 0.0, 0.0, 0.0], (n, 1))
    wrench = expected.copy()
    wrench[line, 2] = measured * weight
    recording = Recording(
        t=t,
        wrench={"left_foot": wrench},
        position={"left_foot": np.zeros((n, 3))},
        rotation={"left_foot": np.tile(np.eye(3), (n, 1, 1))},
        points={"left_foot": np.where(line, 2 if measured else 0, 4)},
        line={"left_foot": line},
        base_height=np.ones(n),
        com=np.zeros((n, 3)),
        net_wrench=np.zeros((n, 6)),
        joint_error=np.zeros(n),
        torque_ratio=np.zeros((n, 1)),
        joints=["torso_1_joint"],
        expected={"left_foot": expected},
        active={"left_foot": np.ones(n, bool)},
        duration=0.2,
        expected_rotation={"left_foot": np.tile(np.eye(3), (n, 1, 1))},  # planned flat on the ground
    )
    report = summarize(recording, {"left_foot": sole}, 1.0, robot.mass)
    contact = report.contacts["left_foot"]
    assert report.flat is not breaks
    edge, light = (contact.edge_time, contact.light_edge_time)
    assert (edge, light) == (
        (pytest.approx(0.1, abs=2e-3), None) if breaks else (None, pytest.approx(0.1, abs=2e-3))
    )
    assert ("tilts onto an edge" in report.summary()) is breaks
    assert ("rolls on an edge while lightly loaded" in report.summary()) is not breaks


# ------------------------------------------------------------------------------ CLI
def test_cli_simulate(sway, tmp_path, capsys):
    path = sway.save(tmp_path / "sway.npz")
    out_dir = str(tmp_path / "sim")
    assert main(["simulate", str(path), "--speed", "2", "--controller", "pd", "--out", out_dir]) == 0
    out = capsys.readouterr().out
    assert "x2: " in out and "left_foot tilts onto an edge at" in out
    records = json.loads((tmp_path / "sim" / "report.json").read_text())
    assert records[0]["speed"] == 2.0 and not records[0]["flat"]
    assert (tmp_path / "sim" / "cop.png").stat().st_size > 0
    assert main(["simulate", str(path), "--speed", "fast"]) == 2
    capsys.readouterr()
    for bad in ("inf", "nan", "0", "-1", "1e-9", "5e-324", "1e308", "1,1e-9"):
        assert main(["simulate", str(path), "--speed", bad]) == 2
        assert "speed" in capsys.readouterr().err
    for flag, bad in (("--push", "-5"), ("--push", "1e12"), ("--push", "nan"),
                      ("--push-direction", "nan"), ("--push-direction", "inf")):  # fmt: skip
        assert main(["simulate", str(path), flag, bad]) == 2
        assert flag[2:].replace("-", "_") in capsys.readouterr().err


@pytest.mark.parametrize("speed", [float("inf"), float("nan"), 0.0, -1.0, 1e-9, 5e-324, 1e308])
def test_speed_must_be_finite_and_in_range(sway, speed) -> None:
    with pytest.raises(SimulationError) as error:
        simulate(sway, [speed])
    assert error.value.name == "speed"


@pytest.mark.parametrize(
    ("push", "direction", "name"),
    [(1e12, 0.0, "push"), (-5.0, 0.0, "push"), (float("nan"), 0.0, "push"),
     (100.0, float("nan"), "push_direction"), (100.0, float("inf"), "push_direction")],
)  # fmt: skip
def test_push_must_be_bounded_and_finite(sway, push, direction, name) -> None:
    with pytest.raises(SimulationError) as error:
        simulate(sway, [1.0], push=push, push_direction=direction)
    assert error.value.name == name


def test_unknown_controller_is_named(sway) -> None:
    with pytest.raises(SimulationError) as error:
        simulate(sway, [1.0], controller="lqr")
    assert error.value.name == "controller" and "qp, pd" in str(error.value)


def test_a_motion_too_short_to_replay_is_named(sway, tmp_path, capsys) -> None:
    """A failed solve can leave a 3 ns plan: its replay was simulated into nonsense (wrench errors
    of 1e19 N); it is refused by name before any simulation, from Python and from the CLI."""
    instant = dataclasses.replace(sway, t=sway.t * 1.5e-9, phase_durations=[3e-9])
    with pytest.raises(SimulationError) as error:
        simulate(instant, [1.0])
    assert error.value.name == "duration" and "3e-09 s" in str(error.value)
    with pytest.raises(SimulationError):
        robustness(instant, ["pd"])
    path = instant.save(tmp_path / "instant.npz")
    assert main(["simulate", str(path)]) == 2
    assert "error: the replay of this 3e-09 s motion" in capsys.readouterr().err


class _Simulated(Exception):
    """Raised in place of building the MuJoCo scene: the arguments were all accepted."""


ODD = [float("nan"), float("inf"), -1.0, 0.0, 1e300, 1e-300, 10**9, "1", None, True, [1.0], ()]
SIMULATE_ARGUMENTS = {"speeds": [1.0], "controller": "qp", "push": 0.0, "push_direction": 0.0,
                      "settle": 0.5, "hold": 1.0}  # fmt: skip


def _simulator_calls():
    for key in SIMULATE_ARGUMENTS:
        for value in ODD:
            yield f"simulate({key}={value!r})", ("simulate", key, value)
    for key, low in (("speeds", 0.5), ("pushes", 0.0)):
        for value in ODD:
            yield f"robustness({key}=({low}, {value!r}))", ("robustness", key, (low, value))
    for value in ODD:
        yield f"robustness(steps={value!r})", ("robustness", "steps", value)
    for cls in (SimOptions, Thresholds):
        for field in dataclasses.fields(cls):
            for value in ODD:
                yield f"{cls.__name__}({field.name}={value!r})", (cls, field.name, value)


SIMULATOR_CALLS = dict(_simulator_calls())


@pytest.mark.parametrize("what", list(SIMULATOR_CALLS))
def test_fuzz_every_simulator_option_is_accepted_or_named(sway, monkeypatch, what) -> None:
    """Every odd value of every argument of simulate and robustness and of every field of the
    simulator's options and thresholds: refused with a SimulationError naming it, or accepted
    (the scene is then built: here, a sentinel), never another exception."""
    import planner.sim.simulate as module

    def scene(*args, **kwargs):
        raise _Simulated

    monkeypatch.setattr(module, "scene", scene)
    target, key, value = SIMULATOR_CALLS[what]
    try:
        if target == "simulate":
            arguments = {**SIMULATE_ARGUMENTS, key: value}
            simulate(sway, arguments.pop("speeds"), **arguments)
        elif target == "robustness":
            robustness(sway, ["pd"], **{key: value})
        else:
            target(**{key: value})
    except SimulationError as exc:
        assert exc.name, what
    except _Simulated:
        pass


def test_qp_cone_lies_inside_mujocos_round_cone(talos_sim):
    """The friction the QP controller may ask of each sole is at most what MuJoCo's elliptic
    (round Coulomb) cone gives its sole-floor pair, in every tangential direction (an LP over
    the controller's faces): a wrench on the corner of the true pyramid (|ft| = sqrt(2) mu fz)
    made the QP count on friction that MuJoCo does not give, and a leaning hand slipped."""
    robot = talos_sim.robot
    reference = static_reference(robot, robot.q0, ["left_foot", "right_foot"], 1.0)
    controller = WholeBodyQP(talos_sim, reference)
    floor = talos_sim.model.geom("floor").id
    for contact, faces in controller.faces.items():
        friction = talos_sim.model.geom_friction[[talos_sim.sole_geoms[contact], floor], 0]
        mu = float(friction.max())  # MuJoCo's pair friction: the larger of the two geoms'
        reach = []
        for heading in np.linspace(0.0, np.pi, 9):
            objective = -np.array([np.cos(heading), np.sin(heading), 0.0, 0.0, 0.0, 0.0])
            bounds = [(None, None)] * 2 + [(1.0, 1.0)] + [(None, None)] * 3
            lp = linprog(objective, A_ub=faces, b_ub=np.zeros(len(faces)), bounds=bounds)
            assert lp.status == 0, lp.message
            reach.append(-lp.fun)
        assert max(reach) <= mu + 1e-9, (contact, reach, mu)
        assert min(reach) > 0.5 * mu  # still a friction cone, not a vertical force alone


def _pushed_sole(options, push_ratio: float, duration: float) -> float:
    """A 90 kg box with Talos's sole (true size, 1 cm thick) on the floor, with the contact
    settings of ``options``, pushed horizontally at its centre by ``push_ratio`` mu m g for
    ``duration`` s after 0.2 s of settling: the distance it slides, m."""
    sole = robots.load("talos").contacts["left_foot"]
    mass, mu = 90.0, sole.mu
    solref, solimp = " ".join(map(str, options.solref)), " ".join(map(str, options.solimp))
    contact = f'condim="3" friction="{mu} 0 0" solref="{solref}" solimp="{solimp}"'
    xml = f"""<mujoco><option timestep="{options.timestep}" cone="elliptic" impratio="{options.impratio}"
        integrator="implicitfast"/><worldbody>
        <geom name="floor" type="plane" size="0 0 0.05" {contact}/>
        <body name="sole" pos="0 0 0.005"><freejoint/>
          <geom type="box" size="{sole.half_length} {sole.half_width} 0.005" mass="{mass}" {contact}/>
        </body></worldbody></mujoco>"""
    model = mujoco.MjModel.from_xml_string(xml)
    data = mujoco.MjData(model)
    while data.time < 0.2:
        mujoco.mj_step(model, data)
    start = data.qpos[0]
    data.xfrc_applied[1, 0] = push_ratio * mu * mass * G
    for _ in range(round(duration / model.opt.timestep)):
        mujoco.mj_step(model, data)
    return float(data.qpos[0] - start)


def test_friction_holds_below_the_coulomb_limit_and_slides_beyond_it(talos_sim):
    """With the simulator's contact settings (``SimOptions.impratio``) a sole pushed at half
    its friction limit for 1 s creeps ``impratio`` times less than at MuJoCo's default
    impratio 1 (under 0.1 mm: the friction constraint's softness divided by it), and one
    pushed at 1.5 or 2 mu m g slides with Coulomb's acceleration (F - mu m g) / m, from
    x = a t^2 / 2 (the limit itself is unchanged)."""
    options = talos_sim.options
    assert talos_sim.model.opt.impratio == options.impratio
    creep = _pushed_sole(options, 0.5, 1.0)
    default = _pushed_sole(dataclasses.replace(options, impratio=1.0), 0.5, 1.0)
    assert 0.0 <= creep < 1e-4
    assert creep * options.impratio == pytest.approx(default, rel=0.05)
    mu = robots.load("talos").contacts["left_foot"].mu
    for ratio in (1.5, 2.0):
        slid = _pushed_sole(options, ratio, 0.5)
        assert 2 * slid / 0.5**2 == pytest.approx((ratio - 1) * mu * G, rel=0.02), ratio


# ------------------------------------------------------------------------------ side contacts
def _block_scene(tilt_deg: float, gravity: bool) -> mujoco.MjModel:
    """A terrain block ``surface_step_1`` (0.2 x 0.2 x 0.1 m, top at z = 0.1 m, tilted by
    ``tilt_deg`` about y) and a free 2 kg sole box ``left_foot_sole`` (Talos's sole, 1 cm
    thick) 0.1 m in front of the block's -x face at half its height; the simulator's contact
    settings (:class:`SimOptions`)."""
    sole, options = robots.load("talos").contacts["left_foot"], SimOptions()
    contact = f'solref="{" ".join(map(str, options.solref))}" solimp="{" ".join(map(str, options.solimp))}"'
    quat = [np.cos(np.radians(tilt_deg) / 2), 0.0, np.sin(np.radians(tilt_deg) / 2), 0.0]
    x = 0.3 - 0.1 - sole.half_length - 0.1
    xml = f"""<mujoco><option timestep="1e-3" gravity="0 0 {-G if gravity else 0.0}"/><worldbody>
        <geom name="floor" type="plane" size="0 0 0.05"/>
        <geom name="surface_step_1" type="box" size="0.1 0.1 0.05" pos="0.3 0 0.05"
              quat="{' '.join(map(str, quat))}" friction="1.5 0 0" {contact}/>
        <body name="sole" pos="{x} 0 0.05"><freejoint/>
          <geom name="left_foot_sole" type="box" size="{sole.half_length} {sole.half_width} 0.005"
                mass="2" friction="1.5 0 0" {contact}/>
        </body></worldbody></mujoco>"""
    return mujoco.MjModel.from_xml_string(xml)


def _side_recording(model: mujoco.MjModel, data: mujoco.MjData, seconds: float, force: float) -> Recording:
    """Step ``data`` for ``seconds`` with ``force`` N along +x on the sole body, recording the
    side contacts with :class:`SideContacts` (the rest of the recording is still)."""
    sides = SideContacts(model, {"left_foot": model.geom("left_foot_sole").id})
    data.xfrc_applied[model.body("sole").id, 0] = force
    t, found = [], []
    while data.time < seconds:
        mujoco.mj_step(model, data)  # then its contacts, as the tracking loop records them
        t.append(data.time)
        measured = sides.measure(data, contact_forces(model, data)[:, :3])
        found.append(measured.get("left_foot", (-1, np.nan, 0.0)))
    n = len(t)
    return Recording(
        t=np.array(t), wrench={}, position={}, rotation={}, points={}, line={}, base_height=np.ones(n),
        com=np.zeros((n, 3)), net_wrench=np.zeros((n, 6)), joint_error=np.zeros(n),
        torque_ratio=np.zeros((n, 1)), joints=["j"], duration=seconds, surfaces=sides.surfaces,
        side={"left_foot": np.array([f[0] for f in found])},
        side_dist={"left_foot": np.array([f[1] for f in found])},
        side_force={"left_foot": np.array([f[2] for f in found])},
    )  # fmt: skip


def test_sole_driven_into_a_block_side_is_reported():
    """A free sole box pushed (no gravity) by 20 N along +x from rest, 0.1 m before a block's
    side: it reaches the face at t = sqrt(2 d m / F) (0.141 s) and stays pressed on it; the
    report has one side contact on ``step_1`` starting then, with a penetration (positive
    depth) and a force that, once still, balances the push; the JSON of the report (as
    ``save_results`` writes it) gives it back."""
    model = _block_scene(0.0, gravity=False)
    data = mujoco.MjData(model)
    recording = _side_recording(model, data, 0.5, 20.0)
    report = summarize(recording, {}, 1.0, 2.0)
    assert len(report.side_contacts) == 1
    side = report.side_contacts[0]
    assert side.contact == "left_foot" and side.surface == "step_1"
    assert side.time == pytest.approx(np.sqrt(2 * 0.1 * 2.0 / 20.0), abs=5e-3)
    assert side.time + side.duration == pytest.approx(0.5, abs=2e-3)
    assert 0 < side.depth < 2e-3 and 0 < side.touching <= side.duration
    assert recording.side_force["left_foot"][-1] == pytest.approx(20.0, rel=0.05)
    assert "left_foot touches step_1's side at" in report.summary() and report.flat
    assert "side ms" in report_table([report])
    record = json.loads(json.dumps(dataclasses.asdict(report)))
    assert [SideContact(**s) for s in record["side_contacts"]] == list(report.side_contacts)


@pytest.mark.parametrize("tilt", [0.0, 50.0])
def test_sole_standing_on_a_block_top_has_no_side_contact(tilt: float):
    """A sole box dropped (gravity) onto the top of a block, level or tilted by 50 deg (a
    world-vertical criterion would call that face a side): it rests there, in contact with the
    block, and no side contact is found."""
    model = _block_scene(tilt, gravity=True)
    data = mujoco.MjData(model)
    top = np.array([np.sin(np.radians(tilt)), 0.0, np.cos(np.radians(tilt))])
    data.qpos[:3] = np.array([0.3, 0.0, 0.05]) + (0.05 + 0.005 + 1e-3) * top
    data.qpos[3:7] = [np.cos(np.radians(tilt) / 2), 0.0, np.sin(np.radians(tilt) / 2), 0.0]
    recording = _side_recording(model, data, 0.3, 0.0)
    block = model.geom("surface_step_1").id
    assert block in data.contact.geom[: data.ncon]  # resting on the block
    assert np.linalg.norm(data.qpos[:3] - [0.3, 0.0, 0.05]) == pytest.approx(0.055, abs=1e-3)
    assert (recording.side["left_foot"] == -1).all()
    assert summarize(recording, {}, 1.0, 2.0).side_contacts == ()


def test_side_contact_episodes_bridge_short_gaps():
    """Synthetic side contacts on block 0 at 1 ms steps: 5 steps, a 10 ms gap, 3 steps (one
    episode: 18 ms, touching 8 ms, its deepest point and largest force), a 30 ms gap (longer
    than ``side_gap``), 2 steps (a second); then 4 steps on block 1 right after (a third)."""
    t = np.arange(-0.01, 0.2, 1e-3)
    n = len(t)
    side = np.full(n, -1)
    start = 10  # t = 0
    for begin, length, block in ((5, 5, 0), (20, 3, 0), (53, 2, 0), (55, 4, 1)):
        side[start + begin : start + begin + length] = block
    dist = np.where(side >= 0, -1e-4, np.nan)
    dist[start + 21], force = -3e-4, np.where(side >= 0, 10.0, 0.0)
    force[start + 7] = 50.0
    recording = Recording(
        t=t, wrench={}, position={}, rotation={}, points={}, line={}, base_height=np.ones(n),
        com=np.zeros((n, 3)), net_wrench=np.zeros((n, 6)), joint_error=np.zeros(n),
        torque_ratio=np.zeros((n, 1)), joints=["j"], duration=0.2, surfaces=["a", "b"],
        side={"left_foot": side}, side_dist={"left_foot": dist}, side_force={"left_foot": force},
    )  # fmt: skip
    first, second, third = summarize(recording, {}, 1.0, 2.0).side_contacts
    assert (first.surface, second.surface, third.surface) == ("a", "a", "b")
    assert first.time == pytest.approx(0.005) and first.duration == pytest.approx(0.018)
    assert first.touching == pytest.approx(0.008)
    assert (first.depth, first.force) == (pytest.approx(3e-4), pytest.approx(50.0))
    assert second.time == pytest.approx(0.053) and second.duration == pytest.approx(0.002)
    assert third.time == pytest.approx(0.055) and third.duration == pytest.approx(0.004)


def test_recorder_reports_a_block_pressed_into_a_standing_toe():
    """Talos standing at ``q0`` with a 10 cm block ``step_1`` whose -x face cuts 1 mm into the
    left sole's toe (the sole box's front face, from pinocchio's FK): the recording has the
    left sole on the block's side from the first step, 1 mm deep (``contact.dist`` -1 mm,
    MuJoCo's box-box overlap), the right sole on no side, and the report one episode on
    ``step_1`` at t = 0."""
    robot = robots.load("talos")
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, robot.q0)
    sole = robot.contacts["left_foot"]
    placement = data.oMf[robot.frame_id(sole.frame)]
    toe = placement.translation + sole.half_length * placement.rotation[:, 0]
    block = planner.environment.Surface(
        "step_1", np.eye(3), np.array([toe[0] - 1e-3 + 0.1, toe[1], 0.1]), 0.1, 0.1, 1.0
    )
    sim = build_model(robot, surfaces=[block])
    reference = static_reference(robot, robot.q0, ["left_foot", "right_foot"], 0.05)
    recording = track(sim, reference, settle=0.0, hold=0.0)
    assert recording.surfaces == ["step_1"]
    assert recording.side["left_foot"][0] == 0 and (recording.side["right_foot"] == -1).all()
    assert recording.side_dist["left_foot"][0] == pytest.approx(-1e-3, abs=1e-4)
    assert recording.side_force["left_foot"][0] > 0
    side = summarize(recording, sim.soles, 1.0, robot.mass).side_contacts[0]
    assert (side.contact, side.surface, side.time) == ("left_foot", "step_1", 0.0)
    assert side.depth == pytest.approx(1e-3, abs=1e-4)
