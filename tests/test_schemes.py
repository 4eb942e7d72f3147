"""Collocation schemes against closed forms: each scheme's defects vanish on the polynomials
it integrates exactly, its quadrature integrates them exactly, and its interpolant
reproduces them between the points and satisfies the defects (on a vector space, where
``difference(a, b) = b - a``); a coordinate pinned at every point leaves the rows independent;
on a solved step (pinocchio), the soles stay put at touch-down and lift-off and between knots."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pinocchio as pin
import pytest

import planner
import problems
import robots
from planner.errors import ProblemError
from planner.schemes import SCHEMES, scheme_named

# the degree of q(t) each scheme is exact for: the acceleration linear (trapezoidal) or
# quadratic (Hermite-Simpson) through its points, integrated exactly twice
EXACT_DEGREE = {"trapezoidal": 3, "hermite-simpson": 4}
H = 0.37


def polynomial(coefficients: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, v, a (n,) at t of q(t) = sum_j c_j t^j, coefficients (degree + 1, n)."""
    powers = np.arange(len(coefficients))
    q = sum(c * t**j for j, c in zip(powers, coefficients, strict=True))
    v = sum(j * c * t ** (j - 1) for j, c in zip(powers, coefficients, strict=True) if j >= 1)
    a = sum(j * (j - 1) * c * t ** (j - 2) for j, c in zip(powers, coefficients, strict=True) if j >= 2)
    n = coefficients.shape[1]
    return q, v + np.zeros(n), a + np.zeros(n)


def difference(n: int = 3) -> ca.Function:
    x0, x1 = ca.SX.sym("x0", n), ca.SX.sym("x1", n)
    return ca.Function("difference", [x0, x1], [x1 - x0])


def interval(name: str, coefficients: np.ndarray, t0: float = 0.2) -> tuple[list, list, list]:
    s = SCHEMES[name].points_per_interval
    points = [polynomial(coefficients, t0 + H * j / s) for j in range(s + 1)]
    return [p[0] for p in points], [p[1] for p in points], [p[2] for p in points]


def defects(name: str, q: list, v: list, a: list) -> np.ndarray:
    dm = [[ca.DM(x) for x in points] for points in (q, v, a)]
    return np.array(SCHEMES[name].defects(difference(), *dm, H)).ravel()


@pytest.mark.parametrize("name", SCHEMES)
def test_defects_vanish_on_exact_polynomials(name: str) -> None:
    rng = np.random.default_rng(1)
    coefficients = rng.normal(size=(EXACT_DEGREE[name] + 1, 3))
    residual = defects(name, *interval(name, coefficients))
    assert residual.shape[0] == len(SCHEMES[name].defect_parts) * 3
    np.testing.assert_allclose(residual, 0.0, atol=1e-12)


@pytest.mark.parametrize("name", SCHEMES)
def test_defects_see_a_polynomial_one_degree_too_high(name: str) -> None:
    coefficients = np.zeros((EXACT_DEGREE[name] + 2, 3))
    coefficients[-1] = 1.0
    assert np.abs(defects(name, *interval(name, coefficients))).max() > 1e-6


@pytest.mark.parametrize("name", SCHEMES)
def test_quadrature_integrates_its_degree_exactly(name: str) -> None:
    """Trapezoidal: exact for linear integrands; Simpson: for cubics (closed-form integrals)."""
    scheme = SCHEMES[name]
    degree = 1 if name == "trapezoidal" else 3
    s = scheme.points_per_interval
    for j in range(degree + 1):
        nodes = np.array([H * i / s for i in range(s + 1)])
        approx = H * sum(w * x**j for w, x in zip(scheme.quadrature, nodes, strict=True))
        assert approx == pytest.approx(H ** (j + 1) / (j + 1), rel=1e-13)


@pytest.mark.parametrize("name", SCHEMES)
def test_interpolant_reproduces_exact_polynomials(name: str) -> None:
    rng = np.random.default_rng(2)
    scheme = SCHEMES[name]
    coefficients = rng.normal(size=(EXACT_DEGREE[name] + 1, 3))
    q, v, a = interval(name, coefficients, t0=0.0)
    for s in (0.0, 0.25, 0.5, 0.9, 1.0):
        point = scheme.interpolate(np.array(v), np.array(a), 0, H, s)
        q_s, v_s, a_s = polynomial(coefficients, s * H)
        np.testing.assert_allclose(q[0] + point.dq, q_s, atol=1e-12)
        np.testing.assert_allclose(point.v, v_s, atol=1e-12)
        np.testing.assert_allclose(point.a, a_s, atol=1e-12)
        assert sum(w for _, w in point.weights) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize("name", SCHEMES)
def test_interpolant_satisfies_the_defects(name: str) -> None:
    """Any accelerations at the points and a start (q, v): the interpolant's values at the
    other points make every defect vanish (the defects are the interpolant's own)."""
    rng = np.random.default_rng(3)
    scheme = SCHEMES[name]
    s = scheme.points_per_interval
    q0, start, a = rng.normal(size=3), np.zeros((s + 1, 3)), rng.normal(size=(s + 1, 3))
    start[0] = rng.normal(size=3)  # the interpolant reads v at the interval's left point only
    points = [scheme.interpolate(start, a, 0, H, j / s) for j in range(s + 1)]
    np.testing.assert_allclose([p.a for p in points], a, atol=1e-14)
    q, v = [q0 + p.dq for p in points], [p.v for p in points]
    np.testing.assert_allclose(defects(name, q, v, list(a)), 0.0, atol=1e-12)


def pinned_jacobian(rule, points_per_interval: int, intervals: int) -> np.ndarray:
    """Jacobian of the rows ``q_k = 0`` at every point and ``rule``'s defects of every
    interval, for one coordinate at rest at both ends (v_0 = v_K-1 = 0 are not variables),
    with respect to the variables (q, inner v, a); intervals of 0.1 s."""
    K = points_per_interval * intervals + 1
    q, v, a = ca.SX.sym("q", K), ca.SX.sym("v", K), ca.SX.sym("a", K)
    rows = [q]
    for i in range(intervals):
        j = range(points_per_interval * i, points_per_interval * (i + 1) + 1)
        rows.append(rule(difference(1), [q[k] for k in j], [v[k] for k in j], [a[k] for k in j], 0.1))
    jacobian = ca.jacobian(ca.vertcat(*rows), ca.vertcat(q, v[1 : K - 1], a))
    return np.array(ca.Function("jacobian", [q, v, a], [jacobian])(0, 0, 0))


def velocity_trapezoid(difference, q, v, a, h):
    """The plain trapezoidal q-defect: the trapezoid of v, ``h/2 (v_k + v_k+1)``."""
    return ca.vertcat(difference(q[0], q[1]) - h / 2 * (v[0] + v[1]), v[1] - v[0] - h / 2 * (a[0] + a[1]))


@pytest.mark.parametrize("name", SCHEMES)
def test_a_coordinate_pinned_at_every_point_leaves_the_rows_independent(name: str) -> None:
    """A sole fixed at every point: the pose rows and the defects have full row rank, and the
    smallest singular value does not shrink with the number of intervals (no neutral mode);
    the plain velocity-trapezoid q-defect fails this (its rows are dependent)."""
    scheme = SCHEMES[name]
    smallest = []
    for intervals in (6, 24):
        jacobian = pinned_jacobian(scheme.defects, scheme.points_per_interval, intervals)
        assert np.linalg.matrix_rank(jacobian) == jacobian.shape[0]
        smallest.append(np.linalg.svd(jacobian, compute_uv=False).min())
    assert smallest[1] > 0.9 * smallest[0]
    plain = pinned_jacobian(velocity_trapezoid, 1, 6)
    assert np.linalg.matrix_rank(plain) == plain.shape[0] - 1


def test_row_names_follow_the_defects() -> None:
    for scheme in SCHEMES.values():
        names = scheme.row_names(2)
        assert len(names) == 2 * len(scheme.defect_parts) and len(set(names)) == len(names)


def test_unknown_scheme_is_a_named_error() -> None:
    with pytest.raises(ProblemError, match="unknown scheme 'euler'; choose one of trapezoidal, hermite"):
        scheme_named("euler")
    assert scheme_named("hermite-simpson").points_per_interval == 2


@pytest.mark.slow
@pytest.mark.parametrize("scheme", SCHEMES)
def test_a_sole_neither_slides_at_touch_down_nor_at_lift_off(scheme: str) -> None:
    """talos_step, 4 knots per phase: the swinging sole's velocity (pinocchio, LOCAL) is zero
    where it lifts off and touches down, and on the interpolant no active sole leaves its
    foothold by more than 1 mm between knots (without the touch-down and lift-off velocity
    rows the trapezoidal sole slid 3.3 mm there, its velocity growing by 2 + sqrt(3) per
    point towards lift-off)."""
    solution = planner.solve(problems.build("talos_step", knots=4, scheme=scheme), verbose=False)
    assert solution.success, solution.stats
    robot = robots.load(solution.robot)
    model, data = robot.model, robot.model.createData()
    active = solution.active["right_foot"]
    changes = np.flatnonzero(active[1:] != active[:-1])
    ends = [changes[0], changes[-1] + 1]  # the last point before the swing, the first after it
    for k in ends:
        pin.forwardKinematics(model, data, solution.q[k], solution.v[k])
        velocity = pin.getFrameVelocity(model, data, robot.frame_id("right_foot"), pin.LOCAL)
        assert np.abs(velocity.vector).max() < 1e-6, (k, velocity)
    report = planner.verify(solution)
    assert report.ok, str(report)
    between = [c.worst for c in report.checks if c.name.startswith("contact drift between knots")]
    assert len(between) == 2 and max(between) < 1e-3
