"""Collocation schemes against closed forms: each scheme's defects vanish on the polynomials
it integrates exactly, its quadrature integrates them exactly, and its interpolant
reproduces them between the points (on a vector space, where ``difference(a, b) = b - a``)."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from planner.errors import ProblemError
from planner.schemes import SCHEMES, scheme_named

# the degree of q(t) each scheme is exact for: trapezoidal for a quadratic q (the trapezoid
# integrates the linear v and the constant a exactly); Hermite-Simpson for a cubic q (its
# midpoint rows are cubic Hermite interpolants, its end rows Simpson's rule)
EXACT_DEGREE = {"trapezoidal": 2, "hermite-simpson": 3}
H = 0.37


def polynomial(coefficients: np.ndarray, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """q, v, a (n,) at t of q(t) = sum_j c_j t^j, coefficients (degree + 1, n)."""
    powers = np.arange(len(coefficients))
    q = sum(c * t**j for j, c in zip(powers, coefficients, strict=True))
    v = sum(j * c * t ** (j - 1) for j, c in zip(powers, coefficients, strict=True) if j >= 1)
    a = sum(j * (j - 1) * c * t ** (j - 2) for j, c in zip(powers, coefficients, strict=True) if j >= 2)
    n = coefficients.shape[1]
    return q, v + np.zeros(n), a + np.zeros(n)


def difference() -> ca.Function:
    x0, x1 = ca.SX.sym("x0", 3), ca.SX.sym("x1", 3)
    return ca.Function("difference", [x0, x1], [x1 - x0])


def interval(name: str, coefficients: np.ndarray, t0: float = 0.2) -> tuple[list, list, list]:
    s = SCHEMES[name].points_per_interval
    points = [polynomial(coefficients, t0 + H * j / s) for j in range(s + 1)]
    return [p[0] for p in points], [p[1] for p in points], [p[2] for p in points]


@pytest.mark.parametrize("name", SCHEMES)
def test_defects_vanish_on_exact_polynomials(name: str) -> None:
    rng = np.random.default_rng(1)
    degree = EXACT_DEGREE[name]
    coefficients = rng.normal(size=(degree + 1, 3))
    q, v, a = interval(name, coefficients)
    defects = SCHEMES[name].defects(difference(), [ca.DM(x) for x in q], [ca.DM(x) for x in v],
                                    [ca.DM(x) for x in a], H)  # fmt: skip
    assert defects.shape[0] == len(SCHEMES[name].defect_parts) * 3
    np.testing.assert_allclose(np.array(defects).ravel(), 0.0, atol=1e-12)


@pytest.mark.parametrize("name", SCHEMES)
def test_defects_see_a_polynomial_one_degree_too_high(name: str) -> None:
    coefficients = np.zeros((EXACT_DEGREE[name] + 2, 3))
    coefficients[-1] = 1.0
    q, v, a = interval(name, coefficients)
    defects = SCHEMES[name].defects(difference(), [ca.DM(x) for x in q], [ca.DM(x) for x in v],
                                    [ca.DM(x) for x in a], H)  # fmt: skip
    assert np.abs(np.array(defects)).max() > 1e-6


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
        point = scheme.interpolate(q[-1] - q[0], np.array(v), np.array(a), 0, H, s)
        q_s, v_s, a_s = polynomial(coefficients, s * H)
        np.testing.assert_allclose(q[0] + point.dq, q_s, atol=1e-12)
        np.testing.assert_allclose(point.v, v_s, atol=1e-12)
        np.testing.assert_allclose(point.a, a_s, atol=1e-12)
        assert sum(w for _, w in point.weights) == pytest.approx(1.0, abs=1e-14)


def test_row_names_follow_the_defects() -> None:
    for scheme in SCHEMES.values():
        names = scheme.row_names(2)
        assert len(names) == 2 * len(scheme.defect_parts) and len(set(names)) == len(names)


def test_unknown_scheme_is_a_named_error() -> None:
    with pytest.raises(ProblemError, match="unknown scheme 'euler'; choose one of trapezoidal, hermite"):
        scheme_named("euler")
    assert scheme_named("hermite-simpson").points_per_interval == 2
