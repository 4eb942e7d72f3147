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
the infinities are not finite. A point in the world (a target, a surface's centre) is at most
:data:`WORLD_RADIUS` from the origin along each axis: beyond it the planner's arithmetic
(inverse kinematics, bounds) overflows long before a robot could get there.

Text a user types (a ``-p`` value, a sweep's grid value, a field of the live page) is read by
:func:`literal`, at most :data:`MAX_TEXT` characters.

>>> from planner.errors import ContactError
>>> positive("mu", 0.7, ContactError)
0.7
>>> one_of("friction", "cone", ("pyramid", "inscribed"), ContactError)
Traceback (most recent call last):
...
planner.errors.ContactError: unknown friction 'cone'; choose one of pyramid, inscribed
"""

from __future__ import annotations

import ast
import math
import numbers
import sys
from collections.abc import Iterable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from planner.errors import PlannerError

__all__ = [
    "MAX_TEXT",
    "WORLD_RADIUS",
    "finite",
    "flag",
    "in_range",
    "integer",
    "is_finite_number",
    "is_number",
    "is_zero",
    "literal",
    "non_negative",
    "numbers_of",
    "one_of",
    "positive",
    "text",
    "vector",
]

WORLD_RADIUS = 1e4
"""m: the largest magnitude of a world coordinate a user gives (10 km; a CoM target of 1e20 m
makes the initial guess's inverse kinematics singular, 1e300 its bounds NaN)."""
MAX_TEXT = 10_000
"""Characters of one typed value (a robot file's path, a tuple of numbers fit well within)."""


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
    high_open: bool = False,
    note: str = "",
) -> float:
    """``value`` as a float if it is a finite number in ``[low, high]`` (open at ``low`` with
    ``low_open``, at ``high`` with ``high_open``)."""
    if not is_finite_number(value):
        inside = False
    else:
        above = low < value if low_open else low <= value
        inside = above and (value < high if high_open else value <= high)
    if not inside:
        interval = f"{'(' if low_open else '['}{low:g}, {high:g}{')' if high_open else ']'}"
        raise _fail(error, name, value, f"a number in {interval}", note)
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


def flag(name: str, value: Any, error: type[PlannerError]) -> bool:
    """``value`` as a bool if it is ``True`` or ``False`` (a numpy boolean too; not 0 or 1)."""
    if not isinstance(value, (bool, np.bool_)):
        raise error(f"{name} must be True or False, got {value!r}", name=name, value=value)
    return bool(value)


def text(name: str, value: Any, error: type[PlannerError]) -> str:
    """``value`` if it is a string."""
    if not isinstance(value, str):
        raise error(f"{name} must be a name (a string), got {value!r}", name=name, value=value)
    return value


def one_of(name: str, value: Any, choices: Iterable[str], error: type[PlannerError]) -> str:
    """``value`` if it is one of the names ``choices``; the message lists them."""
    names = tuple(choices)
    if not (isinstance(value, str) and value in names):
        raise error(f"unknown {name} {value!r}; choose one of {', '.join(names)}", name=name, value=value)
    return value


def vector(
    name: str, value: Any, size: int, error: type[PlannerError], *, bound: float = math.inf, note: str = ""
) -> NDArray[np.float64]:
    """``value`` as a new float array of shape ``(size,)`` if it holds ``size`` finite numbers,
    each at most ``bound`` in magnitude."""
    items = value.tolist() if isinstance(value, np.ndarray) else value
    fits = isinstance(items, (list, tuple)) and len(items) == size and all(map(is_finite_number, items))
    if not fits:
        raise _fail(error, name, value, f"{size} finite numbers", note)
    if any(abs(x) > bound for x in items):
        raise _fail(error, name, value, f"{size} numbers within +-{bound:g}", note)
    return np.array([float(x) for x in items], dtype=float)


def numbers_of(
    name: str, value: Any, error: type[PlannerError], *, free: bool = False, bound: float = math.inf
) -> NDArray[np.float64]:
    """``value`` (a sequence or a numeric array, any shape) as a flat float array of finite
    numbers at most ``bound`` in magnitude; with ``free``, ``None`` entries become NaN (free
    axes). NaN and the infinities are refused even where ``None`` is allowed: only ``None``
    means free."""
    if isinstance(value, np.ndarray) and value.dtype.kind in "iuf":
        items = value.ravel().tolist()
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        raise error(f"{name} must be a sequence of numbers, got {value!r}", name=name, value=value)
    for x in items:
        if free and x is None:
            continue
        if not is_finite_number(x):
            what = "finite numbers or None (free)" if free else "finite numbers"
            raise error(f"{name} must hold {what}, got {value!r}", name=name, value=value)
        if abs(x) > bound:
            raise error(f"{name} must hold numbers within +-{bound:g}, got {value!r}", name=name, value=value)
    return np.array([np.nan if x is None else float(x) for x in items], dtype=float)


def literal(name: str, typed: str, error: type[PlannerError]) -> Any:
    """What a user typed for ``name``: a Python literal (a number, a bool, ``None``, a string in
    quotes, a tuple or list of them), a float where Python reads one (``nan``, ``inf``: the
    parameter's own check then names it), else the text itself, stripped.

    Raises ``error`` for text longer than :data:`MAX_TEXT` characters (before reading it), for
    text nested too deeply to read and for an integer of more digits than Python converts
    (``sys.get_int_max_str_digits()``; read as a float it would be ``inf``).
    """
    if not isinstance(typed, str):
        raise error(f"{name} must be text, got {typed!r}", name=name, value=typed)
    if len(typed) > MAX_TEXT:
        short = typed[:80] + "..."
        raise error(f"{name} must be at most {MAX_TEXT} characters, got {len(typed)}", name=name, value=short)
    try:
        return ast.literal_eval(typed.strip())
    except (ValueError, SyntaxError, TypeError):
        digits = typed.strip().lstrip("+-").replace("_", "")
        if digits.isascii() and digits.isdigit():
            raise error(
                f"{name}: an integer of {len(digits)} digits is too large to read (at most "
                f"{sys.get_int_max_str_digits()})",
                name=name,
                value=typed[:80] + "...",
            ) from None
    except (MemoryError, RecursionError):
        raise error(f"{name} is nested too deeply to read", name=name, value=typed[:80] + "...") from None
    try:
        return float(typed)
    except ValueError:
        return typed.strip()
