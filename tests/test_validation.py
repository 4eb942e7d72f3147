"""Every bad input to the Problem API and the CWC gets a named error, before any solve.

Only ``None`` means "free"; NaN and infinities are refused everywhere, and so are
booleans, strings and ``None`` where a number is expected. Each case checks the error's
class (a :class:`planner.errors.PlannerError` subclass), its ``name`` (the parameter) and
that the message names the parameter and the value. The fuzz test drives the builder with
random calls and random values and accepts only success (with the stored values finite and
in range) or a ``PlannerError``.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import planner
import robots
from planner import ContactWrenchCone, Problem
from planner.contact import ContactSurface
from planner.errors import ContactError, PlannerError, ProblemError, RobotError

ROBOT = robots.load("talos")
NAN, INF = math.nan, math.inf


@pytest.fixture
def problem() -> Problem:
    p = Problem(ROBOT, intervals_per_phase=3)
    p.phase(["left_foot", "right_foot"], 1.0)
    return p


def named(error_type: type[PlannerError], name: str, call, *, mentions: str | None = None) -> PlannerError:
    """``call()`` raises ``error_type`` whose ``name`` is ``name`` and whose message names it."""
    with pytest.raises(error_type) as info:
        call()
    error = info.value
    assert error.name == name, (error.name, str(error))
    assert (mentions or name) in str(error), str(error)
    return error


# --------------------------------------------------------------------------- keyframes
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"com": [NAN, 0.1, None]}, "com"),
        ({"com": [NAN, NAN, NAN]}, "com"),
        ({"com": [0.0, INF, None]}, "com"),
        ({"com": [0.0, True, None]}, "com"),
        ({"com": [0.0, "0.1", None]}, "com"),
        ({"com": [0.0, 0.1]}, "com"),
        ({"com": 0.8}, "com"),
        ({"com": "over the left foot"}, "com"),
        ({"frames": {"left_foot": [NAN] * 3}}, "frames[left_foot]"),
        ({"frames": {"left_foot": [0.0, None, -INF]}}, "frames[left_foot]"),
        ({"frames": {"left_foot": pin.SE3(np.eye(3), np.array([NAN, 0.0, 0.0]))}}, "frames[left_foot]"),
        ({"frames": {"left_foot": pin.SE3(2 * np.eye(3), np.zeros(3))}}, "frames[left_foot]"),
        ({"frames": [("left_foot", [0, 0, 0])]}, "frames"),
        ({"posture": {"torso_1_joint": NAN}}, "posture[torso_1_joint]"),
        ({"posture": {"torso_1_joint": INF}}, "posture[torso_1_joint]"),
        ({"posture": {"torso_1_joint": True}}, "posture[torso_1_joint]"),
        ({"posture": {"torso_1_joint": None}}, "posture[torso_1_joint]"),
        ({"posture": [NAN] * 39}, "posture"),
        ({"posture": "half_sitting"}, "posture"),
        ({"tolerance": NAN}, "tolerance"),
        ({"tolerance": INF}, "tolerance"),
        ({"tolerance": -0.01}, "tolerance"),
        ({"tolerance": True}, "tolerance"),
        ({"tolerance": None}, "tolerance"),
    ],
)
def test_keyframe_targets_are_finite_or_none(problem, kwargs, name):
    named(ProblemError, name, lambda: problem.keyframe(at="end", **kwargs))


@pytest.mark.parametrize("at", [NAN, INF, -1.0, True, None, "middle", [0.5]])
def test_keyframe_times(problem, at):
    error = named(
        ProblemError, "at" if isinstance(at, str) else "keyframe time", lambda: problem.keyframe(at=at)
    )
    assert repr(at) in str(error)


def test_keyframe_free_axes_are_only_none(problem):
    """None (and only None) stores a free axis, as NaN; numpy numbers are numbers."""
    kf = problem.keyframe(
        at="end", com=[None, np.float64(0.1), np.int64(1)], frames={"right_foot": (0.2, None, 0)}
    )
    assert np.isnan(kf.com[0]) and kf.com[1:].tolist() == [0.1, 1.0]
    assert np.isnan(kf.frames["right_foot"].position[1])
    rotation = pin.rpy.rpyToMatrix(0.0, 0.0, 0.3)
    kf = problem.keyframe(at="end", frames={"right_foot": pin.SE3(rotation, np.array([0.2, -0.1, 0.0]))})
    np.testing.assert_array_equal(kf.frames["right_foot"].rotation, rotation)


def test_unknown_frames_joints_and_contacts_are_robot_errors(problem):
    named(
        RobotError, "frame", lambda: problem.keyframe(at="end", frames={"nose": [0, 0, 1]}), mentions="nose"
    )
    named(RobotError, "frames", lambda: problem.keyframe(at="end", frames={3: [0, 0, 1]}), mentions="3")
    named(
        RobotError, "joint", lambda: problem.keyframe(at="end", posture={"tail_joint": 0.1}), mentions="tail"
    )
    named(RobotError, "contacts", lambda: problem.phase(["left_knee"], 1.0), mentions="left_knee")
    named(RobotError, "contacts", lambda: problem.phase([None], 1.0), mentions="None")
    named(RobotError, "contacts", lambda: problem.phase([["left_foot"]], 1.0), mentions="['left_foot']")
    named(RobotError, "contacts", lambda: problem.contact("nose"), mentions="nose")
    named(RobotError, "robot", lambda: Problem("hrp4"), mentions="hrp4")
    named(RobotError, "robot", lambda: Problem(42), mentions="42")
    named(RobotError, "robot", lambda: robots.load(["talos"]), mentions="talos")


# --------------------------------------------------------------------------- phases
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"duration": NAN}, "duration"),
        ({"duration": INF}, "duration"),
        ({"duration": -1.0}, "duration"),
        ({"duration": 0.0}, "duration"),
        ({"duration": None}, "duration"),
        ({"duration": True}, "duration"),
        ({"duration": "1.0"}, "duration"),
        ({"duration": (0.5, INF)}, "duration bound"),
        ({"duration": (NAN, 1.0)}, "duration bound"),
        ({"duration": (0.5, 1.0, 2.0)}, "duration"),
        ({"duration": (0.5, 1.0), "duration_guess": NAN}, "duration_guess"),
        ({"duration": (0.5, 1.0), "duration_guess": 2.0}, "duration_guess"),
        ({"duration": 1.0, "duration_guess": 0.5}, "duration_guess"),
        ({"duration": 1.0, "intervals": INF}, "intervals"),
        ({"duration": 1.0, "intervals": 2.5}, "intervals"),
        ({"duration": 1.0, "intervals": True}, "intervals"),
        ({"duration": 1.0, "intervals": 0}, "intervals"),
        ({"duration": 1.0, "intervals": "3"}, "intervals"),
        ({"contacts": None, "duration": 1.0}, "contacts"),
        ({"contacts": ["left_foot", "left_foot"], "duration": 1.0}, "contacts"),
    ],
)
def test_phases(problem, kwargs, name):
    named(ProblemError, name, lambda: problem.phase(**{"contacts": ["left_foot"], **kwargs}))


def test_integral_knots_and_numpy_durations_are_accepted(problem):
    phase = problem.phase(["left_foot"], np.float32(0.5), intervals=np.int64(4))
    assert phase.duration == 0.5 and phase.intervals == 4 and type(phase.intervals) is int
    assert problem.phase(["left_foot"], 0.5, intervals=4.0).intervals == 4


# --------------------------------------------------------------------------- options
@pytest.mark.parametrize(
    ("kwargs", "name"),
    [
        ({"intervals_per_phase": INF}, "intervals_per_phase"),
        ({"intervals_per_phase": None}, "intervals_per_phase"),
        ({"intervals_per_phase": 2.5}, "intervals_per_phase"),
        ({"intervals_per_phase": True}, "intervals_per_phase"),
        ({"cwc_scale": 5.0}, "cwc_scale"),
        ({"cwc_scale": 1.0 + 1e-9}, "cwc_scale"),
        ({"cwc_scale": 0.0}, "cwc_scale"),
        ({"cwc_scale": NAN}, "cwc_scale"),
        ({"cwc_scale": True}, "cwc_scale"),
        ({"mu": 0.0}, "mu"),
        ({"mu": -0.5}, "mu"),
        ({"mu": NAN}, "mu"),
        ({"mu": INF}, "mu"),
        ({"mu": True}, "mu"),
        ({"scheme": "bogus"}, "scheme"),
        ({"scheme": None}, "scheme"),
        ({"dynamics": "bogus"}, "dynamics"),
        ({"contact_model": "bogus"}, "contact_model"),
        ({"friction": "cone"}, "friction"),
        ({"weights": {"posture": NAN}}, "weight posture"),
        ({"weights": {"posture": -1.0}}, "weight posture"),
        ({"weights": {"beauty": 1.0}}, "weights"),
        ({"weights": [("posture", 1.0)]}, "weights"),
        ({"start_posture": "yes"}, "start_posture"),
        ({"end_at_rest": None}, "end_at_rest"),
        ({"name": 3}, "name"),
    ],
)
def test_problem_options(kwargs, name):
    named(ProblemError, name, lambda: Problem(ROBOT, **kwargs))


def test_per_contact_margins(problem):
    named(ProblemError, "cwc_scale", lambda: problem.contact("left_foot", cwc_scale=1.5))
    named(ProblemError, "mu", lambda: problem.contact("left_foot", mu=NAN))
    named(ProblemError, "mu", lambda: problem.contact("left_foot", mu=False))
    problem.contact("left_foot", cwc_scale=1.0, mu=0.5)
    options = problem.contact_options("left_foot")
    assert (options.cwc_scale, options.mu) == (1.0, 0.5)


@pytest.mark.parametrize(
    ("key", "value", "name"),
    [
        ("posture", NAN, "weight posture"),
        ("posture", INF, "weight posture"),
        ("posture", None, "weight posture"),
        ("posture", True, "weight posture"),
        ("posture", -1e-3, "weight posture"),
        ("beauty", 1.0, "weights"),
        (None, 1.0, "weights"),
        (["posture"], 1.0, "weights"),
    ],
)
def test_weights(problem, key, value, name):
    named(ProblemError, name, lambda: problem.set_weight(key, value))


def test_cost_weights(problem):
    named(ProblemError, "weight of cost 'user'", lambda: problem.cost(lambda knot: 0, weight=NAN))
    named(ProblemError, "fn", lambda: problem.cost("com height"), mentions="callable")


def _q0_with_quaternion(quaternion) -> np.ndarray:
    q0 = ROBOT.q0.copy()
    q0[3:7] = quaternion
    return q0


@pytest.mark.parametrize("quaternion", [[0, 0, 0, 0], [0, 0, 0, 1.1], [0, 0, 0, 1 + 2e-6], [NAN, 0, 0, 1]])
def test_bad_q0_quaternions_are_named(quaternion):
    named(ProblemError, "q0", lambda: Problem(ROBOT, q0=_q0_with_quaternion(quaternion)))


def test_q0_is_normalised_only_within_tolerance():
    q = Problem(ROBOT, q0=_q0_with_quaternion([0, 0, 0, 1 + 5e-7])).q0
    assert np.linalg.norm(q[3:7]) == pytest.approx(1.0, abs=1e-15)
    named(ProblemError, "q0", lambda: Problem(ROBOT, q0=ROBOT.q0[:-1]), mentions="nq = 39")
    named(ProblemError, "q0", lambda: Problem(ROBOT, q0=[True] * ROBOT.nq))


# --------------------------------------------------------------------------- grid
def test_keyframe_outside_the_grid_is_a_problem_error():
    p = Problem(ROBOT, intervals_per_phase=4)
    p.phase(["left_foot", "right_foot"], 1.0)
    p.keyframe(at=0.3, com=[0.0, 0.0, 0.8])  # grid points every 0.25 s
    named(ProblemError, "at", lambda: planner.initial_guess(p), mentions="not on a grid point")


# --------------------------------------------------------------------------- cwc
GOOD = {"half_length": 0.1, "half_width": 0.06, "mu": 0.8}


@pytest.mark.parametrize("name", ["half_length", "half_width", "mu"])
@pytest.mark.parametrize("value", [True, False, np.bool_(True)])
def test_booleans_are_not_cone_sizes(name, value):
    named(ContactError, name, lambda: ContactWrenchCone(**{**GOOD, name: value}))
    named(ContactError, name, lambda: ContactSurface("left_foot", **{**GOOD, name: value}))


@pytest.mark.parametrize(
    "w",
    [
        [0, 0, INF, 0, 0, 0],
        [0, 0, 1e3, 0, 0, INF],
        [0, 0, 1e3, 0, -INF, 0],
        [INF, 0, INF, 0, 0, 0],
        [0, 0, NAN, 0, 0, 0],
        [0, 0, 1e3, NAN, 0, 0],
    ],
)
def test_non_finite_wrenches_are_not_in_the_cone(w):
    cone = ContactWrenchCone(**GOOD)
    assert not cone.contains(w)
    assert not cone.contains(np.array([w, w]), tol=1.0).any()
    assert cone.contains([0, 0, 1e3, 0, 0, 0])  # a finite neighbour is


def test_contains_tolerance_is_a_number():
    cone = ContactWrenchCone(**GOOD)
    for tol in (NAN, -1.0, True, "0.1"):
        named(ContactError, "tol", lambda tol=tol: cone.contains([0, 0, 1, 0, 0, 0], tol))


@pytest.mark.parametrize(
    "w", [ca.SX.sym("w", 5), ca.SX.sym("w", 1, 6), ca.MX.sym("w", 6, 6)[:4, :], ca.DM.zeros(7, 1)]
)
def test_rows_of_a_wrong_casadi_shape_are_named(w):
    named(ContactError, "w", lambda: ContactWrenchCone(**GOOD).rows(w), mentions="6 x 1")


def test_rows_of_casadi_columns_are_unchanged():
    cone, w = ContactWrenchCone(**GOOD), np.array([1.0, -2.0, 300.0, 3.0, -4.0, 0.5])
    np.testing.assert_allclose(np.array(cone.rows(ca.DM(w))).ravel(), cone.rows(w), rtol=0, atol=1e-12)
    assert cone.rows(ca.SX.sym("w", 6, 3)).shape == (16, 3)


@pytest.mark.parametrize(
    ("rotation", "translation", "name"),
    [
        (2 * np.eye(3), np.zeros(3), "rotation"),
        (np.diag([1.0, 1.0, -1.0]), np.zeros(3), "rotation"),  # a reflection: det -1
        (np.eye(3) + 1e-7 * np.ones((3, 3)), np.zeros(3), "rotation"),
        (np.full((3, 3), NAN), np.zeros(3), "rotation"),
        (np.eye(2), np.zeros(3), "rotation"),
        (np.eye(3), np.array([NAN, 0.0, 0.0]), "translation"),
        (np.eye(3), np.array([0.0, INF, 0.0]), "translation"),
        (np.eye(3), np.zeros(2), "translation"),
        (np.eye(3), "ankle", "translation"),
        ("identity", np.zeros(3), "rotation"),
    ],
)
def test_transformed_cones_need_a_placement(rotation, translation, name):
    cone = ContactWrenchCone(**GOOD)
    named(ContactError, name, lambda: cone.face_matrix_in(rotation, translation))
    named(ContactError, name, lambda: cone.span_matrix_in(rotation, translation))


def test_a_rotation_within_tolerance_is_accepted():
    cone = ContactWrenchCone(**GOOD)
    R = pin.exp3(np.array([0.3, -0.2, 1.1]))
    np.testing.assert_allclose(
        cone.face_matrix_in(R + 1e-12, [0.1, 0.0, -0.05]),
        cone.face_matrix_in(R, [0.1, 0.0, -0.05]),
        atol=1e-11,
    )


def test_a_planning_sole_larger_than_the_real_one_is_refused():
    sole = ROBOT.contacts["left_foot"]
    named(ContactError, "cwc_scale", lambda: sole.cone(5.0))
    assert sole.cone(1.0).half_length == sole.half_length


# --------------------------------------------------------------------------- fuzz
ANY = st.one_of(
    st.floats(0.01, 2.0),  # plausible sizes, durations, weights: so that some calls succeed
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-3, 30),
    st.none(),
    st.booleans(),
    st.text(max_size=4),
    st.sampled_from(["left_foot", "right_foot", "start", "end", "torso_1_joint", "posture", "nose"]),
)
VECTORS = st.one_of(ANY, st.lists(ANY, max_size=5), st.tuples(ANY, ANY), st.tuples(ANY, ANY, ANY))
MAPPINGS = st.one_of(
    st.none(), VECTORS, st.dictionaries(ANY.filter(lambda x: not isinstance(x, float)), VECTORS, max_size=2)
)
CALLS = st.one_of(
    st.tuples(
        st.just("phase"),
        st.fixed_dictionaries(
            {
                "contacts": st.one_of(
                    VECTORS, st.lists(st.sampled_from(["left_foot", "right_foot"]), max_size=2)
                ),
                "duration": VECTORS,
            },
            optional={"intervals": ANY, "duration_guess": ANY},
        ),
    ),
    st.tuples(
        st.just("keyframe"),
        st.fixed_dictionaries(
            {"at": ANY},
            optional={"posture": MAPPINGS, "com": VECTORS, "frames": MAPPINGS, "tolerance": ANY},
        ),
    ),
    st.tuples(
        st.just("contact"), st.fixed_dictionaries({"name": ANY}, optional={"cwc_scale": ANY, "mu": ANY})
    ),
    st.tuples(st.just("set_weight"), st.fixed_dictionaries({"key": ANY, "value": ANY})),
)
OPTIONS = st.fixed_dictionaries(
    {},
    optional={
        "intervals_per_phase": ANY,
        "cwc_scale": ANY,
        "mu": ANY,
        "scheme": ANY,
        "dynamics": ANY,
        "friction": ANY,
        "weights": MAPPINGS,
        "start_posture": ANY,
    },
)


def _finite_or_free(array: np.ndarray | None) -> bool:
    """Stored targets: finite entries, NaN only for free axes (None given)."""
    return array is None or bool(np.all(np.isfinite(array) | np.isnan(array)))


def test_fuzz_problem_builder_raises_only_planner_errors():
    tried = {"calls": 0, "accepted": 0, "refused": 0}

    @settings(max_examples=500, deadline=None)
    @given(options=st.one_of(st.just({}), OPTIONS), calls=st.lists(CALLS, max_size=6))
    def build(options, calls):
        try:
            problem = Problem(ROBOT, **options)
        except PlannerError:
            tried["refused"] += 1
            return
        for method, kwargs in calls:
            tried["calls"] += 1
            try:
                result = getattr(problem, method)(**kwargs)
                tried["accepted"] += 1
            except PlannerError as error:
                tried["refused"] += 1
                assert error.name, f"{method}({kwargs!r}) raised an unnamed {error!r}"
                continue
            if method == "keyframe" and kwargs.get("com") is not None:  # NaN exactly where None was given
                assert np.isnan(result.com).tolist() == [x is None for x in kwargs["com"]]
        # what was accepted is finite and in range
        assert 0 < problem._default_contact[0] <= 1
        for phase in problem.phases:
            bounds = phase.duration if phase.free else (phase.duration,)
            assert all(math.isfinite(d) and d > 0 for d in (*bounds, phase.duration_guess))
            assert isinstance(phase.intervals, int) and phase.intervals >= 1
        for kf in problem.keyframes:
            assert _finite_or_free(kf.com) and math.isfinite(kf.tolerance) and kf.tolerance >= 0
            assert all(math.isfinite(v) for v in kf.posture.values())
            assert all(_finite_or_free(target.position) for target in kf.frames.values())
            assert isinstance(kf.at, str) or not isinstance(kf.at, bool)
        assert all(math.isfinite(w) and w >= 0 for w in problem.weights.values())
        for name in problem._contact_overrides:
            options = problem.contact_options(name)
            assert 0 < options.cwc_scale <= 1 and math.isfinite(options.mu) and options.mu > 0

    build()
    print(
        f"\nProblem builder fuzz: {tried['calls']} calls, {tried['accepted']} accepted, "
        f"{tried['refused']} refused"
    )
    assert tried["accepted"] > 0 and tried["refused"] > 0
