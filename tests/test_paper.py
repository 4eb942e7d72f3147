"""The paper's experiment (section V): a time-optimal single-support motion saturates the
CWC almost everywhere; replayed faster it leaves the planning cone at once, and in MuJoCo
(which knows nothing of the CWC) the foot stays flat as planned and tips onto an edge
when the motion is 15 % faster."""

from __future__ import annotations

import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner import Problem, Solution
from planner.cli import main
from planner.contact import cone_from_spec
from planner.problem import DEFAULT_WEIGHTS
from planner.sim.reference import from_solution
from planner.sim.report import report_table
from planner.sim.simulate import simulate
from planner.timescaling import required_wrench, saturation, time_scaling
from problems.paper_single_support import SEGMENT_BOUNDS, SEGMENTS, start_posture

GRAVITY = 9.81
TALOS = robots.load("talos")
# (mu, cwc_scale). At mu 0.1 the lean is friction-limited (a larger sole gains < 1 ms), so the
# foot-size effect is measured at mu 0.2, where the CoP rows bind.
LEAN_MARGINS = [(0.1, 0.5), (0.2, 0.5), (0.2, 1.0)]


@pytest.fixture(scope="module")
def paper() -> Solution:
    """The paper's formulation: its constraints at the collocation points only (its bang-bang
    structure, time scaling and replays are the paper's; the rows between the points, on by
    default, are tested in tests/test_between.py)."""
    return planner.solve(problems.build("paper_single_support"), verbose=False, between=False)


def lean(mu: float, cwc_scale: float) -> Problem:
    """Time-optimal, centroidal: on the left foot, CoM 6 cm forward and back to rest (two free phases)."""
    robot = robots.load("talos")
    q0 = start_posture(robot, 0.05)
    com = pin.centerOfMass(robot.model, robot.model.createData(), q0)
    p = Problem(
        robot,
        intervals_per_phase=4,
        cwc_scale=cwc_scale,
        mu=mu,
        q0=q0,
        weights={key: 1e-3 * value for key, value in DEFAULT_WEIGHTS.items()},
    )
    out = p.phase(["left_foot"], (0.05, 3.0), duration_guess=0.5)
    back = p.phase(["left_foot"], (0.05, 3.0), duration_guess=0.5)
    p.keyframe(at=out.end, com=[com[0] + 0.06, com[1], None])
    p.keyframe(at=back.end, com=[com[0], com[1], None])
    p.minimize_time()
    return p


@pytest.fixture(scope="module")
def leans() -> dict[tuple[float, float], Solution]:
    return {margins: planner.solve(lean(*margins), verbose=False) for margins in LEAN_MARGINS}


@pytest.mark.slow
def test_paper_problem_solves_with_the_paper_margins(paper: Solution) -> None:
    assert paper.success, paper.stats
    report = planner.verify(paper)
    # the paper's formulation holds at its points; between them verify finds the planned torque
    # past its limits that the rows between the points bound (tests/test_between.py)
    failed = [c.name for c in report.checks if not c.ok]
    assert all("between knots" in name for name in failed), str(report)
    assert paper.dynamics == "full" and paper.contacts == ["left_foot"]
    robot = robots.load("talos")
    sole = robot.contacts["left_foot"]
    planning, true = paper.cones["left_foot"], paper.true_cones["left_foot"]
    assert planning["half_length"] == pytest.approx(0.7 * sole.half_length)
    assert planning["half_width"] == pytest.approx(0.7 * sole.half_width)
    assert planning["mu"] == 0.4
    assert (true["half_length"], true["half_width"], true["mu"]) == (sole.half_length, sole.half_width, 0.8)
    assert len(paper.phase_durations) == SEGMENTS
    assert all(SEGMENT_BOUNDS[0] - 1e-6 <= d <= SEGMENT_BOUNDS[1] for d in paper.phase_durations)
    assert 1.0 < paper.duration < 10.0
    # the lifted right foot stays above the ground
    data = robot.model.createData()
    for q in paper.q:
        pin.framesForwardKinematics(robot.model, data, q)
        assert data.oMf[robot.frame_id("right_foot")].translation[2] > 0.01


@pytest.mark.slow
def test_paper_motion_saturates_the_cone_almost_everywhere_and_loads_every_direction(paper: Solution) -> None:
    result = saturation(paper, TALOS, tol=1e-4)
    # bang-bang: a constraint is saturated almost everywhere; the jerk cost smooths the switches
    # between saturated rows, so some points are in transit (a quarter of them at most for the
    # CWC rows, a tenth once the torque limits count)
    cwc = np.array([bool(rows) for rows in result.cwc])
    saturated = cwc | [bool(rows) for rows in result.torque]
    assert cwc.mean() >= 0.75, np.flatnonzero(~cwc)
    assert saturated.mean() >= 0.9, np.flatnonzero(~saturated)
    assert any(name.startswith("torque ") for rows in result.torque for name in rows)
    fractions = result.group_fractions()
    assert fractions["yaw"] > 0.5 and fractions["CoP"] > 0.3
    # every wrench direction is loaded: the CoP and yaw torque reach their bounds, the
    # tangential forces at least a quarter of mu fz (measured: fx 0.60, fy 0.34)
    cone = cone_from_spec(paper.cones["left_foot"])
    fx, fy, fz, tx, ty, tz = paper.wrenches["left_foot"].T
    X, Y, mu = cone.half_length, cone.half_width, cone.mu
    for name, use in {
        "fx": np.abs(fx) / (mu * fz),
        "fy": np.abs(fy) / (mu * fz),
        "tx": np.abs(tx) / (Y * fz),
        "ty": np.abs(ty) / (X * fz),
        "tz": np.abs(tz) / (mu * (X + Y) * fz),
    }.items():
        assert use.max() > (0.25 if name in ("fx", "fy") else 0.99), name


@pytest.mark.slow
def test_paper_time_scaling_breaks_the_planning_cone_at_once(paper: Solution) -> None:
    k = 1.05
    result = time_scaling(paper, TALOS, [1.0, k])
    planned, faster = result.table
    assert planned["planning_violation"] <= 1e-5
    assert planned["true_violation"] < -1e-3  # strictly inside the true cone
    assert result.breaks("planning")["factor"] == k
    # closed form: the wrench k times faster is k^2 w(1) + (1 - k^2) w_static (rnea is
    # quadratic in v and linear in a), w_static that of the same posture at rest
    model, data = TALOS.model, TALOS.model.createData()
    frame, cone = TALOS.frame_id("left_foot"), cone_from_spec(paper.cones["left_foot"])
    rest = np.zeros(model.nv)
    predicted = max(
        float(np.max(cone.rows(k**2 * required_wrench(model, data, frame, q, v, a)
                               + (1 - k**2) * required_wrench(model, data, frame, q, rest, rest))))
        for q, v, a in zip(paper.q, paper.v, paper.a, strict=True)
    ) / (TALOS.mass * GRAVITY)  # fmt: skip
    assert faster["planning_violation"] == pytest.approx(predicted, rel=1e-6, abs=1e-9)


@pytest.mark.slow
def test_paper_motion_in_mujoco_stays_flat_as_planned_and_tips_when_faster(paper: Solution) -> None:
    """Joint PD (the tracker of the paper's kind of experiment) keeps the sole flat at the
    planned speed and tips it 15 % faster; the QP balance controller keeps it flat at 1.15x
    too, by leaving the plan (its CoM drifts from the planned one)."""
    results = simulate(paper, [1.0, 1.15], controller="pd")
    print("\n" + report_table([r.report for r in results]))
    planned, faster = (r.report for r in results)
    weight = robots.load("talos").mass * GRAVITY
    foot = planned.contacts["left_foot"]
    assert planned.flat, planned.summary()
    assert foot.max_tilt_deg < 0.5 and foot.max_slip < 4e-3 and foot.max_yaw_deg < 1.0
    assert foot.force_error < 0.05 * weight  # the measured wrench follows the plan's (3 %)
    assert not faster.flat
    assert faster.contacts["left_foot"].edge_time is not None
    assert "left_foot tilts onto an edge" in faster.summary()
    balanced = simulate(paper, [1.15], controller="qp")[0].report
    print(report_table([balanced]))
    assert balanced.flat, balanced.summary()
    assert balanced.max_com_error > planned.max_com_error  # flat by departing from the plan


@pytest.mark.slow
def test_replay_feedforward_at_the_points_is_the_planned_torque(paper: Solution) -> None:
    """The simulator's feedforward is inverse dynamics of the sampled plan: at the
    collocation points of a full-dynamics plan it must give the optimizer's own torques."""
    robot = robots.load("talos")
    reference = from_solution(paper, robot, 1.0)
    points = np.searchsorted(reference.t, paper.t[:-1])  # (the last one is reconstructed)
    np.testing.assert_allclose(reference.t[points], paper.t[:-1])
    np.testing.assert_allclose(reference.tau[points], paper.tau[:-1], atol=1e-3)  # N m
    weight = robot.mass * GRAVITY
    np.testing.assert_allclose(
        reference.wrenches["left_foot"][points], paper.wrenches["left_foot"][:-1], atol=1e-6 * weight
    )


@pytest.mark.slow
def test_cli_verify_prints_the_report_and_the_table(paper: Solution, tmp_path, capsys) -> None:
    path = paper.save(tmp_path / "paper.npz")
    assert main(["verify", str(path), "--time-scaling", "1.0,1.05"]) in (0, 1)  # 1: a between-knot check
    out = capsys.readouterr().out
    assert all("between knots" in line for line in out.splitlines() if line.endswith("FAIL")), out
    assert "dynamics: base rows / m g" in out
    assert "knots with a saturated row" in out
    assert "planning cone breaks first at k = 1.05" in out
    assert main(["verify", str(path), "--time-scaling", "1,fast"]) == 2


@pytest.mark.slow
def test_time_optimal_duration_decreases_with_friction_and_foot_size(leans) -> None:
    assert all(s.success for s in leans.values()), {m: s.stats["status"] for m, s in leans.items()}
    assert leans[(0.2, 0.5)].duration < leans[(0.1, 0.5)].duration - 1e-3  # more friction
    assert leans[(0.2, 1.0)].duration < leans[(0.2, 0.5)].duration - 1e-3  # a larger sole


@pytest.mark.slow
def test_time_scaling_breaks_the_cone_where_the_motion_is_saturated(leans) -> None:
    solution = leans[(0.1, 0.5)]
    result = time_scaling(solution, TALOS, [1.0, 1.1])
    planned, faster = result.table
    assert planned["planning_violation"] <= 1e-5
    assert faster["planning_violation"] > 1e-3
    k = int(np.argmin(np.abs(solution.t - faster["planning_time"])))
    assert faster["planning_row"] in saturation(solution, TALOS, tol=1e-4).cwc[k]


def test_required_wrench_at_rest_carries_the_weight() -> None:
    robot = robots.load("talos")
    model, data = robot.model, robot.model.createData()
    frame = robot.frame_id("left_foot")
    q = robot.q0
    w = required_wrench(model, data, frame, q, np.zeros(model.nv), np.zeros(model.nv))
    pin.framesForwardKinematics(model, data, q)
    sole = data.oMf[frame]
    weight = np.array([0.0, 0.0, robot.mass * GRAVITY])
    com = pin.centerOfMass(model, data, q)
    np.testing.assert_allclose(w[:3], sole.rotation.T @ weight, atol=1e-6)
    np.testing.assert_allclose(w[3:], sole.rotation.T @ np.cross(com - sole.translation, weight), atol=1e-6)


def test_time_scaling_rejects_bad_input() -> None:
    robot = robots.load("talos")
    K = 3
    double = Solution(
        robot="talos",
        t=np.linspace(0.0, 1.0, K),
        q=np.tile(robot.q0, (K, 1)),
        v=np.zeros((K, robot.nv)),
        a=np.zeros((K, robot.nv)),
        wrenches={c: np.zeros((K, 6)) for c in robot.contacts},
        active={c: np.ones(K, bool) for c in robot.contacts},
    )
    with pytest.raises(ValueError, match="single-support"):
        time_scaling(double, TALOS, [1.0])
    with pytest.raises(ValueError, match="positive"):
        time_scaling(double, TALOS, [1.0, -1.0])
