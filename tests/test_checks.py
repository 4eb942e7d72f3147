"""The input checks (planner.checks) and the bounds they put on what a user types: each check
returns the converted value or raises the caller's error class, named after the parameter,
carrying the value, with a message that names both; Ipopt's numbers, the simulator's speed
factors and pushes are bounded before any work."""

from __future__ import annotations

import math

import numpy as np
import pytest

from planner import checks
from planner.errors import ContactError, PlannerError, ProblemError, SimulationError, SweepError

NAN, INF = math.nan, math.inf
NOT_NUMBERS = [True, False, np.bool_(True), None, "1.0", [1.0], (1.0,), np.array([1.0]), {}]
NOT_FINITE = [NAN, INF, -INF, np.float64(NAN), np.array(INF)]


def refused(call, error: type[PlannerError], name: str, value) -> PlannerError:
    """``call()`` raises exactly ``error`` named ``name``, carrying ``value``, naming both."""
    with pytest.raises(PlannerError) as info:
        call()
    raised = info.value
    assert type(raised) is error, type(raised)
    assert raised.name == name and raised.has_value
    assert raised.value is value
    assert name in str(raised) and repr(value) in str(raised), str(raised)
    return raised


# --------------------------------------------------------------------------- numbers
@pytest.mark.parametrize("value", [0, -3, 2.5, np.float32(1.5), np.int64(7), np.array(2.0), 1e300])
def test_finite_numbers_pass_as_floats(value) -> None:
    out = checks.finite("x", value, ProblemError)
    assert type(out) is float and out == float(value)


@pytest.mark.parametrize("value", NOT_NUMBERS + NOT_FINITE)
def test_finite_refuses_what_is_not_a_finite_number(value) -> None:
    error = refused(lambda: checks.finite("weight", value, SweepError), SweepError, "weight", value)
    assert "finite" in str(error)


@pytest.mark.parametrize(
    ("check", "good", "bad"),
    [
        (checks.positive, [1e-300, 0.7, 5], [0, 0.0, -1e-300, -2]),
        (checks.non_negative, [0, 0.0, 3.5], [-1e-300, -2]),
    ],
)
def test_sign_checks(check, good, bad) -> None:
    for value in good:
        assert check("mu", value, ContactError) == float(value)
    for value in bad + NOT_NUMBERS + NOT_FINITE:
        refused(lambda value=value: check("mu", value, ContactError), ContactError, "mu", value)


def test_the_note_says_the_unit_or_the_reason() -> None:
    with pytest.raises(ContactError, match=r"radius must be a positive finite number \(m\), got -1"):
        checks.positive("radius", -1, ContactError, note="m")


def test_in_range_is_closed_unless_told() -> None:
    assert checks.in_range("speed", 0.05, SimulationError, 0.05, 20.0) == 0.05
    assert checks.in_range("speed", 20, SimulationError, 0.05, 20.0) == 20.0
    for value in [0.0499, 20.0001, 1e308, 5e-324, *NOT_FINITE, *NOT_NUMBERS]:
        refused(
            lambda value=value: checks.in_range("speed", value, SimulationError, 0.05, 20.0),
            SimulationError,
            "speed",
            value,
        )
    assert checks.in_range("cwc_scale", 1.0, ProblemError, 0.0, 1.0, low_open=True) == 1.0
    with pytest.raises(ProblemError, match=r"cwc_scale must be a number in \(0, 1\]"):
        checks.in_range("cwc_scale", 0.0, ProblemError, 0.0, 1.0, low_open=True)


def test_integer_takes_whole_numbers_in_its_bounds() -> None:
    assert checks.integer("knots", 3, ProblemError, 1) == 3
    assert type(checks.integer("knots", 3.0, ProblemError, 1)) is int
    assert checks.integer("knots", np.int32(4), ProblemError, 1) == 4
    assert checks.integer("max_iter", 0, ProblemError, 0, 10) == 0
    for value in [0, -1, 2.5, 0.5, 1e999, *NOT_FINITE, *NOT_NUMBERS]:
        call = lambda value=value: checks.integer("knots", value, ProblemError, 1)  # noqa: E731
        refused(call, ProblemError, "knots", value)
    with pytest.raises(ProblemError, match="knots must be a positive integer, got 0"):
        checks.integer("knots", 0, ProblemError, 1)
    with pytest.raises(ProblemError, match=r"max_iter must be an integer in \[0, 10\], got 11"):
        checks.integer("max_iter", 11, ProblemError, 0, 10)
    with pytest.raises(ProblemError, match="steps must be an integer >= 2"):
        checks.integer("steps", 1, ProblemError, 2)


# --------------------------------------------------------------------------- names, vectors
def test_one_of_lists_the_choices() -> None:
    assert checks.one_of("friction", "pyramid", ("pyramid", "inscribed"), ContactError) == "pyramid"
    for value in ["cone", "Pyramid", "", None, 3, ["pyramid"], np.array(["pyramid"])]:
        error = refused(
            lambda value=value: checks.one_of("friction", value, ("pyramid", "inscribed"), ContactError),
            ContactError,
            "friction",
            value,
        )
        assert str(error).endswith("choose one of pyramid, inscribed")


def test_vector_takes_exactly_its_size_of_finite_numbers() -> None:
    out = checks.vector("center", np.array([0.1, -0.2]), 2, ContactError)
    assert out.dtype == float and out.tolist() == [0.1, -0.2]
    for value in [[0.1], [0.1, 0.2, 0.3], [0.1, NAN], (INF, 0.0), [True, 0.0], ["0", 0.0], 0.1, None,
                  np.zeros((1, 2)), "ab"]:  # fmt: skip
        with pytest.raises(ContactError) as info:
            checks.vector("center", value, 2, ContactError)
        assert info.value.name == "center" and "2 finite numbers" in str(info.value)


def test_zero_is_a_number_equal_to_zero() -> None:
    """A point contact is asked for with sizes 0; ``False`` (equal to 0 in Python) is no size."""
    assert all(checks.is_zero(value) for value in [0, 0.0, -0.0, np.float32(0.0), np.int64(0), np.array(0.0)])
    assert not any(checks.is_zero(value) for value in [*NOT_NUMBERS, NAN, 1e-300, np.zeros(1)])


def test_numbers_of_takes_finite_numbers_none_only_where_free_and_bounds_them() -> None:
    out = checks.numbers_of("com", [0.1, None, 2], ProblemError, free=True, bound=checks.WORLD_RADIUS)
    assert out[0] == 0.1 and np.isnan(out[1]) and out[2] == 2.0
    assert checks.numbers_of("q", np.eye(2), ProblemError).tolist() == [1.0, 0.0, 0.0, 1.0]
    for value, free in [([0.1, None], False), ([0.1, NAN], True), ([INF], True), ("abc", False),
                        (3.0, False), ([True], False), (np.array(["a"]), False)]:  # fmt: skip
        refused(lambda value=value, free=free: checks.numbers_of("com", value, ProblemError, free=free),
                ProblemError, "com", value)  # fmt: skip
    far = [0.0, 1e300, None]
    error = refused(lambda: checks.numbers_of("com", far, ProblemError, free=True, bound=1e4),
                    ProblemError, "com", far)  # fmt: skip
    assert "within +-10000" in str(error)
    with pytest.raises(ContactError, match=r"3 numbers within \+-10000"):
        checks.vector("translation", [0.0, 0.0, -2e4], 3, ContactError, bound=1e4)


def test_flags_and_texts_are_of_their_type() -> None:
    assert checks.flag("end_static", np.bool_(True), ProblemError) is True
    assert checks.text("name", "walk", ProblemError) == "walk"
    for value in [0, 1, "yes", None]:
        refused(lambda value=value: checks.flag("end_static", value, ProblemError), ProblemError,
                "end_static", value)  # fmt: skip
    for value in [0, b"walk", None, ["walk"]]:
        refused(lambda value=value: checks.text("name", value, ProblemError), ProblemError, "name", value)


def test_typed_text_is_read_as_a_literal_within_its_length() -> None:
    assert checks.literal("knots", " 3 ", ProblemError) == 3
    assert checks.literal("ellipse", "(0.03, 0.03)", ProblemError) == (0.03, 0.03)
    assert math.isnan(checks.literal("mu", "nan", ProblemError))
    assert checks.literal("scheme", " hermite-simpson ", ProblemError) == "hermite-simpson"
    assert checks.literal("robot", "(" * 1000, ProblemError) == "(" * 1000  # not Python: the text itself
    for typed in ["9" * 5000, " -" + "9" * 5000]:  # more digits than Python reads: it was inf
        with pytest.raises(ProblemError) as info:
            checks.literal("knots", typed, ProblemError)
        assert info.value.name == "knots" and "integer of 5000 digits is too large" in str(info.value)
    for typed in ["3" * 100_000, "(" * 100_000, "-" * (checks.MAX_TEXT + 1)]:
        with pytest.raises(SweepError) as info:
            checks.literal("sway", typed, SweepError)
        assert info.value.name == "sway" and f"at most {checks.MAX_TEXT} characters" in str(info.value)
    with pytest.raises(SweepError, match="nested too deeply"):
        checks.literal("sway", "-" * (checks.MAX_TEXT - 1) + "1", SweepError)


# --------------------------------------------------------------------------- the product's callers
def test_the_cone_and_the_surfaces_refuse_with_contact_errors() -> None:
    from planner import ContactWrenchCone
    from planner.contact import ContactSurface
    from planner.environment import Surface, check_support

    refused(lambda: ContactWrenchCone(0.1, 0.05, NAN), ContactError, "mu", NAN)
    refused(lambda: ContactWrenchCone(0.1, 0.05, 0.7, friction="round"), ContactError, "friction", "round")
    refused(lambda: ContactSurface("sole", 0.1, 0.05, 0.7, kind="knee"), ContactError, "kind", "knee")
    with pytest.raises(ContactError) as info:
        Surface("top", np.eye(3), [0.0, 0.0, INF], 0.2, 0.2, 0.7)
    assert info.value.name == "top.translation"
    with pytest.raises(ContactError) as info:
        check_support(Surface("top", np.eye(3), [0, 0, 0], 0.2, 0.2, 0.7), "knee")
    assert info.value.name == "contact_kind" and "foot, hand" in str(info.value)


def test_ipopt_numbers_are_bounded_before_ipopt_runs() -> None:
    from planner.solver import MAX_ITER, check_numbers, check_options

    assert check_numbers({"max_iter": 200.0, "tol": 1e-8, "linear_solver": "mumps"}) == {
        "max_iter": 200,
        "tol": 1e-8,
        "linear_solver": "mumps",
    }
    for key, value in [
        ("max_iter", 99999999999999999999),
        ("max_iter", 1e30),
        ("max_iter", MAX_ITER + 1),
        ("max_iter", -1),
        ("max_iter", 2.5),
        ("tol", NAN),
        ("tol", INF),
        ("tol", 0.0),
        ("acceptable_tol", -1e-6),
        ("max_wall_time", NAN),
        ("bound_relax_factor", NAN),
        ("mumps_mem_percent", 2**40),
    ]:
        refused(lambda key=key, value=value: check_options({key: value}), ProblemError, f"ipopt.{key}", value)
    check_options({"max_iter": 0, "tol": 1e-10, "nlp_lower_bound_inf": -1e19})


@pytest.mark.parametrize("speed", [1e-9, 5e-324, 1e308, 21.0, 0.04])
def test_speed_factors_outside_the_range_are_refused(speed) -> None:
    from planner.sim.simulate import SPEEDS, check_speed

    refused(lambda: check_speed(speed), SimulationError, "speed", speed)
    assert check_speed(SPEEDS[0]) == SPEEDS[0] and check_speed(SPEEDS[1]) == SPEEDS[1]


@pytest.mark.parametrize(("magnitude", "direction", "name"),
                         [(1e12, 0.0, "push"), (-5.0, 0.0, "push"), (NAN, 0.0, "push"),
                          (100.0, NAN, "push_direction"), (100.0, INF, "push_direction")])  # fmt: skip
def test_pushes_are_bounded_and_finite(magnitude, direction, name) -> None:
    from planner.sim.simulate import check_push, pelvis_push

    value = magnitude if name == "push" else direction
    refused(lambda: check_push(magnitude, direction), SimulationError, name, value)
    refused(lambda: pelvis_push(magnitude, 2.0, direction), SimulationError, name, value)


def test_a_push_inside_the_bounds_is_a_horizontal_force() -> None:
    from planner.sim.simulate import MAX_PUSH, pelvis_push

    push = pelvis_push(MAX_PUSH, 2.0, 90.0)
    assert np.allclose(push.force, [0.0, MAX_PUSH, 0.0], atol=1e-9 * MAX_PUSH)
