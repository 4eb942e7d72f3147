"""The solve path without scipy: the Bernoulli table of the SE(3) log series against the exact
numbers, no scipy module loaded by a transcription; the CSE baseline of the block derivatives."""

from __future__ import annotations

import math
import subprocess
import sys
from fractions import Fraction

import casadi as ca
import numpy as np

from planner.assembly import Block, BlockNLP
from planner.symbolic import joints


def exact_bernoulli(n: int) -> list[Fraction]:
    """``B_0 .. B_n`` (``B_1 = -1/2``) from ``sum_{k=0}^{m} C(m + 1, k) B_k = 0``, ``m >= 1``."""
    numbers = [Fraction(1)]
    for m in range(1, n + 1):
        numbers.append(-sum(math.comb(m + 1, k) * b for k, b in enumerate(numbers)) / (m + 1))
    return numbers


def test_bernoulli_table_is_within_2e_12_of_the_exact_numbers() -> None:
    exact = exact_bernoulli(2 * len(joints._BERNOULLI_EVEN))
    assert exact[2] == Fraction(1, 6) and exact[12] == Fraction(-691, 2730)  # the textbook values
    for n, value in enumerate(joints._BERNOULLI_EVEN):
        assert abs(value - float(exact[2 * n])) <= 2e-12 * abs(float(exact[2 * n])), n


def test_the_table_is_long_enough_for_the_log_series() -> None:
    """The series stops before it needs a term beyond the table (else an IndexError at import)."""
    x_max = (2 * math.asin(math.sqrt(joints._LOG_SIN2_MAX))) ** 2
    first = abs(joints._BERNOULLI_EVEN[1]) / 2
    n = len(joints._BERNOULLI_EVEN) - 2  # the last coefficient the table can give is n
    last = abs(joints._BERNOULLI_EVEN[n + 1]) / math.factorial(2 * n + 2) * x_max**n
    assert last <= joints._SERIES_TOL * first


def test_a_transcription_loads_no_scipy() -> None:
    code = (
        "import sys, planner, problems\n"
        "planner.transcribe(problems.build('talos_sway', knots=2))\n"
        "print(sorted(m for m in sys.modules if m == 'scipy' or m.startswith('scipy.')))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=600
    )
    assert out.stdout.strip() == "[]"



def test_cse_baseline_has_the_same_derivatives() -> None:
    """``BlockNLP(..., cse=True)`` (the benchmark's baseline) evaluates the
    same Jacobian and Hessian as the default, and both are CasADi's AD of the assembled NLP."""
    z, p = ca.SX.sym("z", 3), ca.SX.sym("p", 1)
    shared = ca.sin(z[0] * z[1]) + p
    function = ca.Function("f", [z, p], [ca.vertcat(shared * z[2], shared**2), shared * z[0] ** 2])
    rows = [(i, r) for i in range(3) for r in (0, 1)]
    index, params = np.array([[0, 1, 2], [2, 3, 4], [4, 5, 0]]), np.array([[0.5], [1.0], [-2.0]])
    block = Block(function, index, params, rows)
    block.lb, block.ub = np.zeros(6), np.zeros(6)
    x, lam = np.random.default_rng(0).normal(size=(2, 6))
    results = []
    for cse in (False, True):
        nlp = BlockNLP(6, [block], cse=cse)
        fns = nlp.functions()
        p = nlp.param_values
        jac = np.array(ca.densify(fns["jac_g"](x, p)[1]))
        hess = np.array(ca.densify(fns["hess_lag"](x, p, 0.7, lam)))
        ad = ca.Function(
            "ad",
            [nlp.x, nlp.p],
            [ca.jacobian(nlp.g, nlp.x), ca.hessian(0.7 * nlp.f + ca.dot(lam, nlp.g), nlp.x)[0]],
        )
        jac_ad, hess_ad = (np.array(ca.densify(m)) for m in ad(x, p))
        np.testing.assert_allclose(jac, jac_ad, rtol=1e-14, atol=1e-14)
        np.testing.assert_allclose(hess, np.triu(hess_ad), rtol=1e-13, atol=1e-13)
        results.append((jac, hess))
    np.testing.assert_allclose(results[0][0], results[1][0], rtol=1e-15, atol=0)
    np.testing.assert_allclose(results[0][1], results[1][1], rtol=1e-14, atol=1e-15)
