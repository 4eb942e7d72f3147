"""Ill-posed problems are refused before any solve, with an error naming what is wrong."""

from __future__ import annotations

import math

import numpy as np
import pytest

import planner
import problems
import robots
from planner import Problem
from planner.errors import MarginError, PlannerError, ProblemError
from planner.nlp import NLP
from planner.problem_size import MAX_VARIABLES, layout_of, max_variables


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


@pytest.mark.parametrize(
    ("build", "name"),
    [
        (lambda p: p.keyframe(at=1.0, com=[0.0, 1e300, None]), "com"),
        (lambda p: p.keyframe(at=1.0, com=[-2e4, 0.0, None]), "com"),
        (lambda p: p.keyframe(at=1.0, frames={"left_sole_link": [1e300, 0, 0]}), "frames[left_sole_link]"),
        (lambda p: p.phase(["left_foot"], 1e-300), "duration"),
        (lambda p: p.phase(["left_foot"], 1e300), "duration"),
        (lambda p: p.phase(["left_foot"], (1e-9, 1.0)), "duration bound"),
    ],
)
def test_numbers_beyond_the_worlds_size_or_a_phases_length_are_named(build, name: str) -> None:
    """Finite numbers that overflow the planner's arithmetic (a target 1e300 m away makes the
    NLP's bounds NaN, a phase of 1e-300 s its initial velocities infinite) are refused by name."""
    with pytest.raises(ProblemError) as info:
        build(Problem("talos"))
    assert info.value.name == name and name in str(info.value)


def test_a_catalogue_target_that_overflows_is_named_when_the_problem_is_built() -> None:
    with pytest.raises(ProblemError) as info:
        problems.build("talos_sway", knots=3, sway=1e300)
    assert info.value.name == "com"
    robot = robots.load("talos")
    far = robot.q0.copy()
    far[0] = 1e300
    with pytest.raises(ProblemError, match="q0"):
        Problem(robot, q0=far)


def test_a_flight_phase_goes_between_phases_with_contacts() -> None:
    """A phase without contacts is a flight phase: it transcribes between supported phases (its
    points load no contact), and a problem that never touches anything is refused by name."""
    p = Problem("talos", intervals_per_phase=2)
    p.phase(["left_foot", "right_foot"], 0.5)
    flight = p.phase([], 0.1)
    p.phase(["left_foot", "right_foot"], 0.5)
    nlp = planner.transcribe(p)
    inside = nlp.grid.phase_start_point(flight.index) + 1
    assert not nlp.schedule.active[:, inside].any()
    alone = Problem("talos", intervals_per_phase=2)
    alone.phase([], 0.3)
    with pytest.raises(ProblemError) as info:
        planner.transcribe(alone)
    assert info.value.name == "contacts" and "no phase has a contact" in str(info.value)


ODD = [math.nan, math.inf, 1e300, -1e300, 10**30, "a", None, [1.0], True, (), {}, object()]


def _problem_calls():
    """``(what, call)``: each argument of the problem's construction given each odd value."""
    problem_options = {"intervals_per_phase": 4, "cwc_scale": 1.0, "mu": 0.7, "weights": {},
                       "swing_height": 0.05, "name": "", "q0": None, "start_posture": True}  # fmt: skip
    for key in problem_options:
        for value in ODD:
            yield f"Problem({key}={value!r})", lambda key=key, value=value: Problem("talos", **{key: value})
    phase = {"contacts": ["left_foot", "right_foot"], "duration": 1.0, "intervals": 2, "duration_guess": None,
             "swing_height": None}  # fmt: skip
    for key in phase:
        for value in ODD:
            yield f"phase({key}={value!r})", lambda key=key, value=value: Problem("talos").phase(
                **{**phase, key: value}
            )
    keyframe = {"at": 0.5, "posture": None, "com": [None, 0.0, None], "frames": None, "tolerance": 0.0}
    for key in keyframe:
        for value in [*ODD, [0.0, math.inf, None], {"left_sole_link": math.nan}]:
            yield f"keyframe({key}={value!r})", lambda k=key, v=value: _keyframe(**{**keyframe, k: v})


def _keyframe(**arguments):
    p = Problem("talos")
    p.phase(["left_foot", "right_foot"], 1.0, intervals=2)
    p.keyframe(**arguments)


CALLS = dict(_problem_calls())


@pytest.mark.parametrize("what", list(CALLS))
def test_any_value_of_any_argument_is_accepted_or_named(what: str) -> None:
    """Fuzz of the problem's construction: every odd value of every argument is either accepted
    or refused with a PlannerError that has a name; never another exception."""
    try:
        CALLS[what]()
    except PlannerError as exc:
        assert exc.name, what


# --------------------------------------------------------------------------- problem size
VARIANTS = [{}, {"scheme": "hermite-simpson"}, {"dynamics": "full"}, {"contact_model": "corner_forces"}]


@pytest.mark.parametrize("name", problems.available())
def test_the_size_counted_from_the_problem_is_the_nlps(name) -> None:
    for variant in VARIANTS:
        try:
            problem = problems.build(name, **variant)
        except ProblemError:
            continue  # a variant the problem does not take (full dynamics of a hand problem)
        assert layout_of(problem).n_variables == NLP(problem, build=False).n_variables, variant


LARGE = [("talos_sway", {"knots": 100_000}), ("walk", {"steps": 1000, "step_length": 0.04})]


@pytest.mark.parametrize(("name", "params"), LARGE)
def test_a_problem_too_large_is_refused_with_its_size_before_transcription(name, params, monkeypatch) -> None:
    """``knots=100000`` (37.8M variables) transcribed for minutes and 1,000 footsteps for 105 s:
    both are refused at once, the error giving the size and how to transcribe it anyway."""
    monkeypatch.delenv("PLANNER_MAX_VARIABLES", raising=False)
    problem = problems.build(name, **params)
    expected = layout_of(problem)
    def started(*args, **kwargs):
        raise AssertionError("the transcription started")

    monkeypatch.setattr("planner.nlp.schedule", started)  # its first step after the size check
    with pytest.raises(ProblemError) as info:
        planner.transcribe(problem)
    assert info.value.name == "variables" and info.value.value == expected.n_variables > MAX_VARIABLES
    message = str(info.value)
    assert f"{expected.n_variables:,} variables" in message and f"{expected.n_points:,} points" in message
    assert f"PLANNER_MAX_VARIABLES={expected.n_variables}" in message


def test_the_limit_is_set_by_the_environment(monkeypatch) -> None:
    small = problems.build("talos_sway", knots=3)
    size = layout_of(small).n_variables
    monkeypatch.setenv("PLANNER_MAX_VARIABLES", str(size - 1))
    with pytest.raises(ProblemError, match=f"more than {size - 1:,}"):
        planner.transcribe(small)
    monkeypatch.setenv("PLANNER_MAX_VARIABLES", str(size))
    assert planner.transcribe(small).n_variables == size
    monkeypatch.setenv("PLANNER_MAX_VARIABLES", "0")
    assert max_variables() is None
    for text in ["-5", "lots", "1e6", ""]:
        monkeypatch.setenv("PLANNER_MAX_VARIABLES", text)
        with pytest.raises(ProblemError) as info:
            planner.transcribe(small)
        assert info.value.name == "PLANNER_MAX_VARIABLES"


MARGIN = 0.2


@pytest.fixture(scope="module")
def margined() -> dict[float, NLP]:
    """The step problem under full dynamics (torque variables), without and with a margin."""
    return {m: NLP(problems.build("step", knots=2, dynamics="full", margin=m)) for m in (0.0, MARGIN)}


def _cone_rows(nlp: NLP, contact: str, wrench: list[float]) -> np.ndarray:
    """The CWC rows of ``contact`` in the built point block at point 1 (both soles loaded), for
    ``wrench`` (in m g and m g x 1 m) on that sole and anything elsewhere."""
    block = nlp.block_nlp.blocks[0]
    z = np.random.default_rng(0).normal(size=block.index.shape[1])
    z[nlp.slices[contact]] = wrench
    g, _ = block.function(z, block.params[1])
    start = nlp.point_function.size1_out(0) + nlp.point_function.size1_out(1)
    i = nlp.contacts.index(contact)
    return np.array(g).ravel()[start + 16 * i : start + 16 * (i + 1)]


@pytest.mark.parametrize("margin", [0.0, MARGIN])
def test_a_margin_shrinks_the_cone_the_cop_and_the_torques_of_the_built_nlp(margined, margin) -> None:
    """Against the sole's size, the planning scale and friction of the step (0.9, 0.8): the NLP's
    cone rows let the CoP reach ``(1 - margin)`` of the planning half sole and the tangential
    force ``(1 - margin) mu`` of the normal one, not beyond; the torques' bounds are
    ``(1 - margin)`` of the URDF limits."""
    nlp = margined[margin]
    options = problems.get("step").OPTIONS
    keep = 1.0 - margin
    for contact in nlp.contacts:
        sole = nlp.problem.robot.contacts[contact]
        X, Y = (keep * options.cwc_scale * half for half in (sole.half_length, sole.half_width))
        mu = keep * options.mu
        for wrench in ([0, 0, 1, 0, -X, 0], [0, 0, 1, Y, 0, 0], [mu, 0, 1, 0, 0, 0], [0, -mu, 1, 0, 0, 0]):
            inside, outside = (np.array(wrench) * [s, s, 1, s, s, 1] for s in (1 - 1e-6, 1 + 1e-6))
            assert _cone_rows(nlp, contact, inside).max() <= 0.0, (contact, wrench)
            assert _cone_rows(nlp, contact, outside).max() > 0.0, (contact, wrench)
    low, _, _ = nlp.layout.split(nlp.lbx)
    high, _, _ = nlp.layout.split(nlp.ubx)
    tau_max = nlp.problem.robot.tau_max
    np.testing.assert_allclose(
        high[:, nlp.slices["tau"]] * nlp.tau_scale,
        keep * np.broadcast_to(tau_max, high[:, nlp.slices["tau"]].shape),
        rtol=1e-12,
    )
    np.testing.assert_array_equal(low[:, nlp.slices["tau"]], -high[:, nlp.slices["tau"]])


@pytest.mark.parametrize("margin", [-0.1, 1.0, 1.5, math.nan, math.inf, "0.1", True])
def test_a_margin_outside_0_1_is_refused_by_name(margin) -> None:
    with pytest.raises(MarginError, match=r"margin must be a number in \[0, 1\)"):
        Problem("talos", margin=margin)


@pytest.mark.parametrize("name", problems.available())
def test_every_catalogue_problem_takes_a_margin(name: str) -> None:
    assert "margin" in problems.parameters(name)
    with pytest.raises(MarginError, match="margin"):
        problems.build(name, margin=1.0)
