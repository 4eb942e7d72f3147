"""Centroidal OCP: every catalogue problem solves, and its result is checked with
pinocchio numerics written here (not the planner's own functions)."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner import ContactWrenchCone, Problem, Solution
from planner.nlp import NLP

CENTROIDAL = ("talos_step", "talos_sway", "talos_single_support_twist")
CASES = [(name, scheme) for name in CENTROIDAL for scheme in ("trapezoidal", "hermite-simpson")]


@pytest.fixture(scope="module")
def solutions() -> dict[tuple[str, str], Solution]:
    return {}


def solved(solutions, name: str, scheme: str) -> Solution:
    if (name, scheme) not in solutions:
        solutions[(name, scheme)] = planner.solve(problems.build(name, scheme=scheme), verbose=False)
    return solutions[(name, scheme)]


@pytest.mark.slow
@pytest.mark.parametrize(("name", "scheme"), CASES)
def test_catalogue_problem_solves_and_checks_out(solutions, name: str, scheme: str) -> None:
    solution = solved(solutions, name, scheme)
    assert solution.success, solution.stats
    robot = robots.load(solution.robot)
    model, data = robot.model, robot.model.createData()
    weight = robot.mass * 9.81

    first_placement: dict[str, pin.SE3] = {}
    for k in range(len(solution.t)):
        q, v, a = solution.q[k], solution.v[k], solution.a[k]
        # first six rows of the equation of motion: rnea = sum_i J_i^T w_i
        tau = pin.rnea(model, data, q, v, a).copy()
        pin.computeJointJacobians(model, data, q)
        pin.framesForwardKinematics(model, data, q)
        for c in solution.contacts:
            fid = model.getFrameId(robot.contacts[c].frame)
            tau -= pin.getFrameJacobian(model, data, fid, pin.LOCAL).T @ solution.wrenches[c][k]
            if solution.active[c][k]:
                # soles of active contacts do not move, and lie flat on z = 0
                placement = data.oMf[fid]
                start = first_placement.setdefault(c, placement.copy())
                assert np.linalg.norm(placement.translation - start.translation) < 1e-6
                assert np.linalg.norm(pin.log3(start.rotation.T @ placement.rotation)) < 1e-6
                assert abs(placement.translation[2]) < 1e-6
                cone = ContactWrenchCone(**solution.cones[c])
                assert np.all(cone.face_matrix() @ solution.wrenches[c][k] <= 1e-6 * weight)
            else:
                first_placement.pop(c, None)
                np.testing.assert_allclose(solution.wrenches[c][k], 0.0, atol=1e-9)
        assert np.abs(tau[:6]).max() <= 1e-6 * weight, (k, tau[:6])
    for kf in solution.keyframes:
        pin.framesForwardKinematics(model, data, solution.q[kf["point"]])
        if kf["com"] is not None:
            target = np.array([np.nan if x is None else x for x in kf["com"]])
            com = pin.centerOfMass(model, data, solution.q[kf["point"]])
            assert np.nanmax(np.abs(com - target)) <= kf["tolerance"] + 1e-6
    assert planner.verify(solution).ok, str(planner.verify(solution))


def test_save_load_round_trip(solutions, tmp_path) -> None:
    solution = solved(solutions, "talos_sway", "trapezoidal")
    path = solution.save(tmp_path / "sway.npz")
    loaded = Solution.load(path)
    for key in ("t", "q", "v", "a"):
        np.testing.assert_array_equal(getattr(loaded, key), getattr(solution, key))
    for c in solution.contacts:
        np.testing.assert_array_equal(loaded.wrenches[c], solution.wrenches[c])
        np.testing.assert_array_equal(loaded.active[c], solution.active[c])
    assert loaded.stats == solution.stats
    assert loaded.footholds == solution.footholds
    assert loaded.parameters == solution.parameters


def test_bad_files_give_clear_errors(tmp_path) -> None:
    with pytest.raises(FileNotFoundError, match="no solution file"):
        Solution.load(tmp_path / "missing.npz")
    broken = tmp_path / "broken.npz"
    broken.write_bytes(b"PK\x03\x04 not really a zip")
    with pytest.raises(ValueError, match="not a cwc-planner result: not a readable"):
        Solution.load(broken)


def test_failed_solve_names_the_worst_constraint() -> None:
    problem = problems.build("talos_sway", knots=4)
    solution = planner.solve(problem, verbose=False, max_iter=1)
    assert not solution.success
    assert solution.stats["status"] == "Maximum_Iterations_Exceeded"
    assert " at t = " in solution.stats["worst_violation"]
    assert solution.q.shape == (len(solution.t), robots.load("talos").nq)


def test_infeasible_keyframe_is_reported_before_solving() -> None:
    p = Problem("talos")
    phase = p.phase(["left_foot", "right_foot"], 1.0, knots=2)
    p.keyframe(at=phase.end, posture={"leg_left_4_joint": 10.0})
    with pytest.raises(ValueError, match="infeasible keyframe.*leg_left_4_joint"):
        planner.transcribe(p)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda p: p.phase(["left_hand"], 1.0), "unknown contact 'left_hand'"),
        (lambda p: p.phase(["left_foot"], -1.0), "duration must be a positive"),
        (lambda p: p.phase(["left_foot"], 1.0, knots=0), "knots must be a positive integer"),
        (lambda p: p.phase(["left_foot"], (2.0, 1.0)), "T_min <= T_max"),
        (lambda p: p.keyframe(at=float("nan"), com=[0, 0, 1]), "keyframe time must be finite"),
        (lambda p: p.keyframe(at=1.0, posture=[0.0] * 3), "posture must have nq = 39"),
        (lambda p: p.keyframe(at=1.0, frames={"nose": [0, 0, 1]}), "no frame 'nose'"),
        (lambda p: p.keyframe(at=1.0, posture={"tail_joint": 0.1}), "no joint 'tail_joint'"),
        (lambda p: p.contact("left_foot", mu=0.0), "mu must be a positive"),
        (lambda p: p.set_weight("beauty", 1.0), "unknown cost weight"),
    ],
)
def test_bad_input_is_named(build, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        build(Problem("talos"))


def test_bad_problem_options_are_named() -> None:
    with pytest.raises(ValueError, match="unknown robot 'hrp4'.*talos"):
        Problem("hrp4")
    with pytest.raises(ValueError, match="unknown scheme"):
        Problem("talos", scheme="euler")
    with pytest.raises(ValueError, match="mu must be a positive"):
        Problem("talos", mu=-0.1)
    with pytest.raises(ValueError, match="unknown parameter.*speed"):
        problems.build("talos_step", speed=2)


def test_contact_changes_that_leave_no_support_are_refused() -> None:
    """Feet lift off and touch down unloaded, so a switch from one foot straight to the
    other, or a stance of one interval, cannot carry the robot: named before solving."""
    p = Problem("talos", knots_per_phase=4)
    p.phase(["left_foot", "right_foot"], 0.5)
    p.phase(["left_foot"], 0.5)
    p.phase(["right_foot"], 0.5)
    with pytest.raises(ValueError, match=r"at t = 1\.000 s \(point 8\) every contact is made or broken"):
        planner.transcribe(p)
    p = Problem("talos", knots_per_phase=4)
    p.phase(["left_foot"], 0.5)
    p.phase(["left_foot", "right_foot"], 0.2, knots=1)
    p.phase(["left_foot"], 0.5)
    with pytest.raises(ValueError, match="right_foot is on the ground only from t = 0.500 to 0.700 s"):
        planner.transcribe(p)


def test_keyframe_outside_horizon() -> None:
    p = Problem("talos")
    p.phase(["left_foot", "right_foot"], 1.0, knots=4)
    p.keyframe(at=3.0, com=[0.0, 0.0, 0.8])
    with pytest.raises(ValueError, match="after the end of the horizon"):
        planner.transcribe(p)


def test_user_cost_term_changes_the_motion() -> None:
    def com_height(knot):
        return knot.model.com(knot.q)[2]

    def lowest_com(extra_weight: float) -> float:
        problem = problems.build("talos_sway", knots=3)
        if extra_weight:
            problem.cost(com_height, weight=extra_weight, name="low CoM")
        solution = planner.solve(problem, verbose=False)
        assert solution.success
        model = robots.load("talos").model
        data = model.createData()
        return min(pin.centerOfMass(model, data, q)[2] for q in solution.q)

    assert lowest_com(50.0) < lowest_com(0.0) - 0.01


def test_feet_lift_off_and_touch_down_unloaded(solutions) -> None:
    """talos_step: the right foot breaks contact at t = 0.8 s and makes it at t = 1.6 s;
    at both instants its wrench is zero, and the left sole alone carries the robot
    (checked with pinocchio: the left wrench alone balances the base rows of RNEA)."""
    solution = solved(solutions, "talos_step", "trapezoidal")
    robot = robots.load("talos")
    model, data = robot.model, robot.model.createData()
    weight = robot.mass * 9.81
    for boundary in (0.8, 1.6):
        k = int(np.argmin(np.abs(solution.t - boundary)))
        assert abs(solution.t[k] - boundary) < 1e-9
        np.testing.assert_array_equal(solution.wrenches["right_foot"][k], 0.0)
        assert solution.wrenches["left_foot"][k][2] > 0.9 * weight
        q, left = solution.q[k], solution.wrenches["left_foot"][k]
        jacobian = pin.computeFrameJacobian(model, data, q, robot.frame_id("left_foot"), pin.LOCAL)
        base = pin.rnea(model, data, q, solution.v[k], solution.a[k])[:6]
        np.testing.assert_allclose(base, jacobian[:, :6].T @ left, atol=1e-5 * weight)
    # one knot inside the double-support phases, the right foot does carry load
    assert solution.wrenches["right_foot"][np.searchsorted(solution.t, 0.7)][2] > 0.05 * weight
    boundaries = np.isin(np.round(solution.t, 9), [0.8, 1.6])
    np.testing.assert_array_equal(solution.loaded("right_foot"), solution.active["right_foot"] & ~boundaries)
    assert solution.loaded("left_foot").all()


def test_jerk_weight_smooths_the_accelerations() -> None:
    """The jerk cost, recomputed here from the solution's accelerations by finite differences
    (``sum |a_k+1 - a_k|^2 / h``, trapezoidal), drops when its weight is raised."""

    def jerk_integral(weight: float) -> float:
        problem = problems.build("talos_step", knots=4)
        problem.set_weight("jerk", weight)
        solution = planner.solve(problem, verbose=False)
        assert solution.success, solution.stats
        h = np.diff(solution.t)
        steps = h > 0
        return float(np.sum(np.sum(np.diff(solution.a, axis=0) ** 2, axis=1)[steps] / h[steps]))

    free, smooth = jerk_integral(0.0), jerk_integral(1e-3)
    assert smooth < 0.5 * free, (free, smooth)


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson"])
def test_jerk_cost_of_a_linear_acceleration_is_its_slope_squared(scheme: str) -> None:
    """The interval cost with only the jerk weight, on a(t) = a0 + c t over an interval of
    length h (at 2 or 3 points): exactly |c|^2 h, whatever the scheme."""
    problem = problems.build("talos_sway", knots=2, scheme=scheme)
    problem.set_weight("jerk", 1.0)
    problem.set_weight("wrench_rate", 0.0)
    nlp = NLP(problem, build=False)
    s, h = nlp.grid.points_per_interval, 0.3
    rng = np.random.default_rng(0)
    a0, c = rng.normal(size=nlp.nv), rng.normal(size=nlp.nv)
    xs = []
    for j in range(s + 1):
        x = rng.normal(size=nlp.n_x)  # everything else is irrelevant to the jerk
        x[nlp.slices["a"]] = a0 + c * h * j / s
        xs.append(x)
    _, cost = nlp._interval_function()(*xs, *[problem.q0] * (s + 1), h)
    assert float(cost) == pytest.approx(float(c @ c) * h, rel=1e-12)


def test_missing_hsl_solver_falls_back_to_mumps(capsys, monkeypatch) -> None:
    monkeypatch.setattr("planner.solver.hsl_available", lambda: False)
    problem = problems.build("talos_sway", knots=2)
    solution = planner.solve(problem, verbose=False, linear_solver="ma57", max_iter=3)
    assert "ma57 needs the HSL library" in capsys.readouterr().err
    assert solution.stats["iterations"] == 3


@pytest.mark.parametrize("scheme", ["trapezoidal", "hermite-simpson"])
def test_sample_is_continuous_at_the_knots(solutions, scheme: str) -> None:
    """Each interval's interpolant must end on the next knot (true only if the defects vanish)."""
    solution = solved(solutions, "talos_step", scheme)
    model = robots.load("talos").model
    stride = 2 if scheme == "hermite-simpson" else 1
    knots = solution.t[stride::stride]
    before = solution.sample(knots - 1e-9)
    at = solution.sample(knots)
    for k, t in enumerate(knots):
        index = (k + 1) * stride
        assert np.linalg.norm(pin.difference(model, before["q"][k], solution.q[index])) < 1e-6, t
        np.testing.assert_allclose(before["v"][k], solution.v[index], atol=1e-5)
        np.testing.assert_allclose(at["q"][k], solution.q[index], atol=1e-9)
    if scheme == "hermite-simpson":  # the midpoints lie on the interpolant too
        middle = solution.sample(solution.t[1::2])
        for k in range(len(middle["t"])):
            assert np.linalg.norm(pin.difference(model, middle["q"][k], solution.q[2 * k + 1])) < 1e-6
