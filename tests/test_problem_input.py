"""Ill-posed problems are refused before any solve, with an error naming what is wrong."""

from __future__ import annotations

import pytest

import planner
import problems
from planner import Problem


def test_infeasible_keyframe_is_reported_before_solving() -> None:
    p = Problem("talos")
    phase = p.phase(["left_foot", "right_foot"], 1.0, intervals=2)
    p.keyframe(at=phase.end, posture={"leg_left_4_joint": 10.0})
    with pytest.raises(ValueError, match="infeasible keyframe.*leg_left_4_joint"):
        planner.transcribe(p)


@pytest.mark.parametrize(
    ("build", "message"),
    [
        (lambda p: p.phase(["left_knee"], 1.0), "unknown contact 'left_knee'"),
        (lambda p: p.phase(["left_foot"], -1.0), "duration must be a positive"),
        (lambda p: p.phase(["left_foot"], 1.0, intervals=0), "intervals must be a positive integer"),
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
    p = Problem("talos", intervals_per_phase=4)
    p.phase(["left_foot", "right_foot"], 0.5)
    p.phase(["left_foot"], 0.5)
    p.phase(["right_foot"], 0.5)
    with pytest.raises(ValueError, match=r"at t = 1\.000 s \(point 8\) every contact is made or broken"):
        planner.transcribe(p)
    p = Problem("talos", intervals_per_phase=4)
    p.phase(["left_foot"], 0.5)
    p.phase(["left_foot", "right_foot"], 0.2, intervals=1)
    p.phase(["left_foot"], 0.5)
    with pytest.raises(ValueError, match="right_foot is on the ground only from t = 0.500 to 0.700 s"):
        planner.transcribe(p)


def test_keyframe_outside_horizon() -> None:
    p = Problem("talos")
    p.phase(["left_foot", "right_foot"], 1.0, intervals=4)
    p.keyframe(at=3.0, com=[0.0, 0.0, 0.8])
    with pytest.raises(ValueError, match="after the end of the horizon"):
        planner.transcribe(p)
