"""A swing swings: the sole that leaves the ground and lands again rises at mid-swing (planner.swing),
checked with pinocchio forward kinematics of the solution; verification reports each swing's peak."""

from __future__ import annotations

import re
from pathlib import Path

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import planner
import robots
from planner import Problem
from planner.errors import ProblemError
from planner.nlp import NLP
from planner.schedule import schedule
from planner.swing import middle_point, swing_runs, swings

FEET = ["left_foot", "right_foot"]
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def talos() -> robots.Robot:
    return robots.load("talos")


def lowest_corner(robot: robots.Robot, q: np.ndarray, contact: str) -> float:
    """World z (m) of the lowest corner of a sole, by pinocchio forward kinematics."""
    data = robot.model.createData()
    pin.framesForwardKinematics(robot.model, data, q)
    sole = data.oMf[robot.frame_id(robot.contacts[contact].frame)]
    return min(sole.act(np.array([x, y, 0.0]))[2] for x, y in robot.contacts[contact].swing_points())


def peak(robot: robots.Robot, solution, contact: str) -> float:
    """Highest lowest-corner height (m) of ``contact`` over the knots where it is off the ground."""
    off = np.flatnonzero(~solution.active[contact])
    return max(lowest_corner(robot, solution.q[k], contact) for k in off)


def ten_lines(robot: robots.Robot, landing: list[float], **options) -> Problem:
    """The README's ten lines: shift over the left foot, swing the right foot (free duration), land."""
    p = Problem(robot, dynamics="centroidal", **options)
    shift = p.phase(contacts=FEET, duration=0.8)
    swing = p.phase(contacts=["left_foot"], duration=(0.5, 2.0))
    p.phase(contacts=FEET, duration=0.8)
    p.keyframe(at=shift.end, com=[None, 0.085, None], tolerance=0.01)
    p.keyframe(at=swing.end, frames={"right_foot": landing})
    return p


# ------------------------------------------------------------------ the schedule of swings
def test_swing_runs_are_the_gaps_between_active_points() -> None:
    active = np.array([1, 1, 0, 0, 1, 1, 0, 1, 0, 0], bool)
    assert swing_runs(active) == [(1, 4), (5, 7)]  # lifted at the end: no swing (no landing)
    assert swing_runs(np.zeros(4, bool)) == [] == swing_runs(np.ones(4, bool))


def test_middle_point_is_nearest_the_middle_time() -> None:
    times = np.array([0.0, 0.1, 0.2, 0.5, 0.9, 1.0])
    assert middle_point(times, 0, 5) == 3  # middle 0.5
    assert middle_point(times, 1, 4) == 3  # middle 0.5 of 0.1 and 0.9
    assert middle_point(np.arange(5.0), 0, 3) == 1  # 1 and 2 as near: the earlier


def test_swing_height_is_the_phases_else_the_problems(talos) -> None:
    p = Problem(talos, intervals_per_phase=2, swing_height=0.07)
    p.phase(FEET, 0.5)
    p.phase(["left_foot"], 0.5, swing_height=0.02)
    p.phase(["left_foot"], 0.5)
    p.phase(FEET, 0.5)
    p.phase(["right_foot"], 0.5)
    p.phase(FEET, 0.5)
    found = swings(p, schedule(p))
    assert [(s.contact, s.height) for s in found] == [("left_foot", 0.07), ("right_foot", 0.02)]
    right, left = found[1], found[0]
    assert (right.lift_off.last, right.touch_down.first, right.middle) == (2, 6, 4)
    assert (left.lift_off.last, left.touch_down.first, left.middle) == (8, 10, 9)
    with pytest.raises(ProblemError, match="swing_height must be finite and >= 0"):
        p.phase(FEET, 0.5, swing_height=-0.01)
    with pytest.raises(ProblemError, match="swing_height must be finite and >= 0"):
        Problem(talos, swing_height=-1.0)


def test_rows_are_corner_heights_above_the_ground_minus_the_swing_height(talos) -> None:
    p = ten_lines(talos, [0.19, -0.085, 0.0], intervals_per_phase=4, swing_height=0.06)
    nlp = NLP(p)
    rows = [i for i, (name, _) in enumerate(nlp.row_names) if name.startswith("swing height")]
    assert [nlp.row_names[i] for i in rows] == [
        (f"swing height corner C{i} above ground of right_foot", 6) for i in range(1, 5)
    ]
    assert np.all(nlp.lbg[rows] == 0.0) and np.all(np.isinf(nlp.ubg[rows]))
    blocks = nlp.block_nlp
    g = np.array(ca.Function("g", [blocks.x, blocks.p], [blocks.g])(nlp.x0, blocks.param_values)).ravel()
    q = nlp.guess.q[6]
    data = talos.model.createData()
    pin.framesForwardKinematics(talos.model, data, q)
    sole = data.oMf[talos.frame_id("right_foot")]
    corners = [sole.act(np.array([x, y, 0.0]))[2] for x, y in talos.contacts["right_foot"].corners()]
    np.testing.assert_allclose(g[rows], np.array(corners) - 0.06, atol=1e-9)


def test_a_shuffle_has_no_swing_height_rows(talos) -> None:
    nlp = NLP(ten_lines(talos, [0.19, -0.085, 0.0], intervals_per_phase=4, swing_height=0.0))
    assert not [name for name, _ in nlp.row_names if name.startswith("swing height")]


# ------------------------------------------------------------------ solved, checked with pinocchio
def readme_ten_lines(landing: list[float] | None = None) -> str:
    """The code block under README.md's "Ten lines", as printed, or with the right foot's landing
    ``landing`` (m) in place of the printed one."""
    section = (ROOT / "README.md").read_text().split("## Ten lines", 1)[1]
    block = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    if landing is None:
        return block
    block, found = re.subn(r'(frames=\{"right_foot": )\[[^\]]*\]', rf"\g<1>{landing!r}", block)
    assert found == 1, "the README's ten lines land the right foot with frames={'right_foot': [...]}"
    return block


def run(block: str, directory: Path, monkeypatch: pytest.MonkeyPatch) -> dict:
    """Run a code block in ``directory`` (where it saves its result); its namespace."""
    monkeypatch.chdir(directory)
    namespace: dict = {}
    exec(compile(block, "README.md (ten lines)", "exec"), namespace)
    return namespace


@pytest.mark.slow
def test_the_readme_ten_lines_lift_the_swing_foot(tmp_path, monkeypatch) -> None:
    """Run as printed, the README's step lifts the right sole's every corner 4 cm or more."""
    ran = run(readme_ten_lines(), tmp_path, monkeypatch)
    robot, solution = ran["robot"], ran["sol"]
    assert solution.success and planner.verify(solution).ok
    assert peak(robot, solution, "right_foot") >= 0.04


@pytest.mark.slow
def test_a_side_step_cannot_slide_along_the_floor(talos, tmp_path, monkeypatch) -> None:
    """The ten lines with the right foot landing 15 cm to its side: the sole is off the floor by
    4 cm or more at mid-swing (not slid along it)."""
    right = talos.placement("right_foot").translation
    landing = [round(float(right[0]), 4), round(float(right[1]) - 0.15, 4), 0.0]
    ran = run(readme_ten_lines(landing), tmp_path, monkeypatch)
    robot, p, solution = ran["robot"], ran["p"], ran["sol"]
    assert solution.success
    end = solution.q[-1]
    np.testing.assert_allclose(robot.placement("right_foot", end).translation, landing, atol=1e-6)
    middle = swings(p, schedule(p))[0].middle
    assert lowest_corner(robot, solution.q[middle], "right_foot") >= 0.04
    assert peak(robot, solution, "right_foot") >= 0.04
    report = planner.verify(solution)
    (check,) = [c for c in report.checks if c.name.startswith("swing of right_foot")]
    assert check.ok and check.worst >= 0.04


@pytest.mark.slow
def test_swing_height_zero_shuffles_and_verify_flags_it(talos) -> None:
    p = ten_lines(talos, [0.19, -0.085, 0.0], intervals_per_phase=4, cwc_scale=0.9, swing_height=0.0)
    solution = planner.solve(p, verbose=False)
    assert solution.success
    low = peak(talos, solution, "right_foot")
    assert low < 0.01  # nothing asks the foot to rise: it skims the ground
    report = planner.verify(solution)
    (check,) = [c for c in report.checks if c.name.startswith("swing of right_foot")]
    assert not check.ok and not report.ok
    assert check.worst == pytest.approx(low, abs=2e-3)  # knots and samples between them
    assert "FAIL" in next(line for line in str(report).splitlines() if line.startswith("swing of"))


# ------------------------------------------------------------------ the old names
def test_knots_names_are_deprecated_for_intervals(talos) -> None:
    with pytest.warns(DeprecationWarning, match="intervals_per_phase"):
        p = Problem(talos, knots_per_phase=3)
    assert p.intervals_per_phase == 3
    with pytest.warns(DeprecationWarning, match="phase\\(intervals=\\)"):
        assert p.phase(FEET, 0.5, knots=5).intervals == 5
    with pytest.warns(DeprecationWarning):
        assert p.knots_per_phase == 3
