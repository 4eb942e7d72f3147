"""A robot that is not in the catalogue, through the whole command line: the robot file
tests/data/human.toml (example-robot-data's human) takes a step and a 4-step walk
(``planner solve -p robot=FILE``), its results verify (``planner verify``) and replay flat in
MuJoCo at 1.0x under the QP controller.

Full dynamics: the human's URDF limits its ankle roll joints to 20 N m, which a centroidal plan
(no torque limits) exceeds in single support; MuJoCo clamps the torque and the stance sole rolls
onto its edge. With torque limits in the plan the replay stays flat.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import robots
from planner import Solution
from planner.cli import main
from planner.sim.simulate import simulate

HUMAN_FILE = Path(__file__).parent / "data" / "human.toml"
FEET = ("left_foot", "right_foot")


@pytest.fixture(autouse=True)
def cache(tmp_path_factory: pytest.TempPathFactory, monkeypatch: pytest.MonkeyPatch) -> None:
    """A cache of this module's own (robots built here are not left in the user's)."""
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path_factory.getbasetemp() / "cache"))


def lowest_corner(robot: robots.Robot, q: np.ndarray, contact: str) -> float:
    """World z (m) of the lowest corner of a sole, by pinocchio forward kinematics."""
    sole = robot.placement(robot.contacts[contact].frame, q)
    return min(sole.act(np.array([x, y, 0.0]))[2] for x, y in robot.contacts[contact].corners())


@pytest.mark.slow
@pytest.mark.parametrize(("problem", "steps"), [("step", 1), ("walk", 4)])
def test_a_robot_file_steps_walks_verifies_and_replays_flat(problem, steps, tmp_path, capsys) -> None:
    out = tmp_path / f"{problem}.npz"
    # the walk keeps a tracking margin of 0.1 (-p margin): at 4 intervals a phase and none the
    # QP replay of the human's walk tips a sole onto an edge at 3.2 s
    extra = ["-p", f"steps={steps}", "-p", "margin=0.1"] if problem == "walk" else []
    solve = ["solve", problem, "-p", f"robot={HUMAN_FILE}", "-p", "knots=4", *extra, "--dynamics", "full"]
    assert main([*solve, "-q", "--out", str(out)]) == 0  # solved and verified
    assert main(["verify", str(out)]) == 0
    capsys.readouterr()

    solution = Solution.load(out)
    assert solution.robot == str(HUMAN_FILE.resolve())
    robot = robots.load(solution.robot)
    assert robot.name not in robots.available()
    # pinocchio on the plan: as many swings as steps, each sole lifted at least 4 cm, the soles
    # flat on the ground at the end and the last one ahead of where it started
    swings = {c: np.flatnonzero(np.diff(solution.active[c].astype(int)) == -1) for c in FEET}
    assert sum(len(s) for s in swings.values()) == steps
    for contact in FEET:
        off = np.flatnonzero(~solution.active[contact])
        if off.size:
            assert max(lowest_corner(robot, solution.q[k], contact) for k in off) >= 0.04
        start, end = robot.placement(contact, solution.q[0]), robot.placement(contact, solution.q[-1])
        np.testing.assert_allclose(end.rotation[:, 2], [0.0, 0.0, 1.0], atol=1e-6)
        assert abs(end.translation[2]) < 1e-6
        assert end.translation[0] >= start.translation[0] - 1e-6
    assert max(robot.placement(c, solution.q[-1]).translation[0] for c in FEET) > 0.1 + max(
        robot.placement(c, solution.q[0]).translation[0] for c in FEET
    )

    (result,) = simulate(solution, [1.0], controller="qp")
    assert result.report.fall_time is None
    assert result.report.flat, result.report.summary()
