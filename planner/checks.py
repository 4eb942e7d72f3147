"""Checks of user input, each raising the caller's named error.

Every check takes the parameter's ``name`` (as the user wrote it: ``"mu"``,
``"ipopt.tol"``, ``"footsteps[2].height"``), its ``value`` and the :class:`PlannerError`
subclass to raise (the caller's: a problem raises :class:`~planner.errors.ProblemError`, a
cone :class:`~planner.errors.ContactError`, ...). It returns the value converted (a
``float``, an ``int``, an array) or raises that error, named ``name``, carrying ``value``,
with a message that says what the value must be. ``note`` adds a unit or a reason in
parentheses after the requirement.

A number is a real number that is not a boolean (``True`` is not a size): a Python or
numpy integer or float, or a 0-d numeric numpy array; never a string or ``None``. NaN and
the infinities are not finite.

>>> from planner.errors import ContactError
>>> positive("mu", 0.7, ContactError)
0.7
>>> one_of("friction", "cone", ("pyramid", "inscribed"), ContactError)
Traceback (most recent call last):
...
planner.errors.ContactError: unknown friction 'cone'; choose one of pyramid, inscribed
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError

__all__ = [
    "finite",
    "in_range",
    "integer",
    "is_finite_number",
    "is_number",
    "is_zero",
    "non_negative",
    "one_of",
    "positive",
    "vector",
]


def is_number(value: Any) -> bool:
    """Whether ``value`` is a real number: not a boolean, a string, ``None`` or a sequence."""
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real) and not isinstance(value, (bool, np.bool_))


def is_finite_number(value: Any) -> bool:
    """Whether ``value`` is a real number (:func:`is_number`) and neither NaN nor infinite."""
    return is_number(value) and math.isfinite(float(value))


def is_zero(value: Any) -> bool:
    """Whether ``value`` is a real number (:func:`is_number`) equal to zero."""
    return is_number(value) and value == 0


def _fail(error: type[PlannerError], name: str, value: Any, must: str, note: str) -> PlannerError:
    after = f" ({note})" if note else ""
    return error(f"{name} must be {must}{after}, got {value!r}", name=name, value=value)


def finite(name: str, value: Any, error: type[PlannerError], *, note: str = "") -> float:
    """``value`` as a float if it is a finite real number."""
    if not is_finite_number(value):
        raise _fail(error, name, value, "finite: a real number", note)
    return float(value)


def positive(name: str, value: Any, error: type[PlannerError], *, note: str = "") -> float:
    """``value`` as a float if it is a finite number > 0."""
    if not (is_finite_number(value) and value > 0):
        raise _fail(error, name, value, "a positive finite number", note)
    return float(value)


def non_negative(name: str, value: Any, error: type[PlannerError], *, note: str = "") -> float:
    """``value`` as a float if it is a finite number >= 0."""
    if not (is_finite_number(value) and value >= 0):
        raise _fail(error, name, value, "finite and >= 0", note)
    return float(value)


def in_range(
    name: str,
    value: Any,
    error: type[PlannerError],
    low: float,
    high: float,
    *,
    low_open: bool = False,
    note: str = "",
) -> float:
    """``value`` as a float if it is a finite number in ``[low, high]`` (``(low, high]`` with
    ``low_open``)."""
    if not is_finite_number(value):
        inside = False
    else:
        inside = (low < value if low_open else low <= value) and value <= high
    if not inside:
        raise _fail(error, name, value, f"a number in {'(' if low_open else '['}{low:g}, {high:g}]", note)
    return float(value)


def integer(
    name: str,
    value: Any,
    error: type[PlannerError],
    low: int | None = None,
    high: int | None = None,
    *,
    note: str = "",
) -> int:
    """``value`` as an int if it is a whole number (an integer, or a float without a
    fractional part) in ``[low, high]`` (``None``: unbounded on that side)."""
    if low == 1 and high is None:
        must = "a positive integer"
    elif low is not None and high is not None:
        must = f"an integer in [{low}, {high}]"
    elif low is not None:
        must = f"an integer >= {low}"
    elif high is not None:
        must = f"an integer <= {high}"
    else:
        must = "an integer"
    whole = is_finite_number(value) and float(value).is_integer()
    number = int(value) if whole else None
    if number is None or (low is not None and number < low) or (high is not None and number > high):
        raise _fail(error, name, value, must, note)
    return number


def one_of(name: str, value: Any, choices: Iterable[str], error: type[PlannerError]) -> str:
    """``value`` if it is one of the names ``choices``; the message lists them."""
    names = tuple(choices)
    if not (isinstance(value, str) and value in names):
        raise error(f"unknown {name} {value!r}; choose one of {', '.join(names)}", name=name, value=value)
    return value


def vector(
    name: str, value: Any, size: int, error: type[PlannerError], *, note: str = ""
) -> NDArray[np.float64]:
    """``value`` as a new float array of shape ``(size,)`` if it holds ``size`` finite numbers."""
    items = value.tolist() if isinstance(value, np.ndarray) else value
    fits = isinstance(items, (list, tuple)) and len(items) == size and all(map(is_finite_number, items))
    if not fits:
        raise _fail(error, name, value, f"{size} finite numbers", note)
    return np.array([float(x) for x in items], dtype=float)
