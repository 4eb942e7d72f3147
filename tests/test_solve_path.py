"""The solve path without scipy: the Bernoulli table of the SE(3) log series against the exact
numbers, and no scipy module loaded by a transcription."""

from __future__ import annotations

import math
import subprocess
import sys
from fractions import Fraction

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
