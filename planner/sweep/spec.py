"""What a sweep runs: grid axes, random axes, fixed parameters, and the cases they make.

Syntax (the CLI's ``--grid`` / ``--random`` arguments, also accepted by :func:`make_spec`)::

    NAME=v1,v2,...       grid: a list of values (Python literals, else strings)
    NAME=start:stop:n    grid: n evenly spaced values from start to stop, both included
    NAME=low:high        random: uniform in [low, high], drawn ``samples`` times from
                         ``numpy.random.default_rng(seed)``

Ranges give integers for a build() parameter whose default is an integer (``knots``), floats
for one whose default is a float (``duration=1:3`` draws reals), and otherwise (Ipopt options)
integers when both ends are written as integers.

``NAME`` is a parameter of the problem's ``build()`` or an Ipopt option written ``ipopt.NAME``
(e.g. ``ipopt.tol=1e-6,1e-8``). The cases are the Cartesian product of the grid axes, crossed
with the random samples (every grid point gets the same draws, so the grid points are compared
on common random numbers). Everything is checked here, before any solve and before the list of
cases is made: unknown names, empty or malformed axes, values longer than
:data:`planner.checks.MAX_TEXT` characters, Ipopt options Ipopt rejects, a negative seed, and
more cases than ``max_cases`` (:data:`MAX_CASES` unless told otherwise).

A case's id is a hash of the problem name, its build() parameters and its Ipopt options, so
it does not depend on the order of the axes or on the sweep a case belongs to: that is what
lets a rerun (or a larger sweep in the same directory) skip finished cases.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from planner import checks
from planner.errors import ProblemError, SweepError

# the result columns of a sweep's table (planner.sweep.store): no parameter may take their names
RESULT_COLUMNS = (
    "outcome",
    "success",
    "status",
    "iterations",
    "objective",
    "total_duration",
    "phase_durations",
    "solve_time",
    "build_time",
    "wall_time",
    "cpu_time",
    "max_violation",
    "solution",
    "reason",
)

IPOPT_PREFIX = "ipopt."
MAX_CASES = 1000
"""Cases a sweep may have unless told otherwise (``make_spec(max_cases=)``, ``planner sweep
--max-cases``): a mistyped count (``--samples 1000000000``) is refused before anything is made."""


@dataclass(frozen=True)
class GridAxis:
    """A parameter and the list of values it takes."""

    name: str
    values: tuple[Any, ...]


@dataclass(frozen=True)
class RandomAxis:
    """A parameter drawn uniformly from ``[low, high]`` (integers when ``integer``)."""

    name: str
    low: float
    high: float
    integer: bool

    def draw(self, rng: np.random.Generator) -> int | float:
        if self.integer:
            return int(rng.integers(int(self.low), int(self.high), endpoint=True))
        return _tidy(float(rng.uniform(self.low, self.high)))


@dataclass(frozen=True)
class Case:
    """One build + solve: its id, build() parameters and Ipopt options."""

    id: str
    params: dict[str, Any]
    ipopt: dict[str, Any]

    @property
    def columns(self) -> dict[str, Any]:
        """The case's parameters as table columns (Ipopt options prefixed ``ipopt.``)."""
        return {**self.params, **{IPOPT_PREFIX + k: v for k, v in self.ipopt.items()}}


@dataclass(frozen=True)
class SweepSpec:
    """A validated sweep: problem, axes, sample count and seed, fixed parameters and options."""

    problem: str
    grid: tuple[GridAxis, ...] = ()
    random: tuple[RandomAxis, ...] = ()
    samples: int = 0
    seed: int = 0
    fixed: dict[str, Any] = field(default_factory=dict)
    ipopt: dict[str, Any] = field(default_factory=dict)

    @property
    def n_cases(self) -> int:
        """How many cases :meth:`cases` makes (counted, not made)."""
        return math.prod(len(a.values) for a in self.grid) * max(self.samples, 1)

    @property
    def varied(self) -> list[str]:
        """Names of the swept parameters (grid axes first)."""
        return [a.name for a in self.grid] + [a.name for a in self.random]

    def cases(self) -> list[Case]:
        """All cases, grid-major, in a reproducible order."""
        rng = np.random.default_rng(self.seed)
        draws = [{a.name: a.draw(rng) for a in self.random} for _ in range(self.samples)] or [{}]
        points = itertools.product(*(a.values for a in self.grid))
        out = []
        for point in points:
            for draw in draws:
                values = {**dict(zip((a.name for a in self.grid), point, strict=True)), **draw}
                params = {**self.fixed, **{k: v for k, v in values.items() if not _is_ipopt(k)}}
                ipopt = {
                    **self.ipopt,
                    **{k[len(IPOPT_PREFIX) :]: v for k, v in values.items() if _is_ipopt(k)},
                }
                out.append(Case(case_id(self.problem, params, ipopt), params, ipopt))
        return out

    def to_json(self) -> dict[str, Any]:
        """The spec as JSON-able data (for the manifest)."""
        return {
            "problem": self.problem,
            "grid": {a.name: list(a.values) for a in self.grid},
            "random": {a.name: [a.low, a.high] for a in self.random},
            "samples": self.samples,
            "seed": self.seed,
            "fixed": self.fixed,
            "ipopt": self.ipopt,
        }


def case_id(problem: str, params: dict[str, Any], ipopt: dict[str, Any]) -> str:
    """Stable 12-hex-digit id of a case (independent of key order)."""
    text = json.dumps({"problem": problem, "params": params, "ipopt": ipopt}, sort_keys=True, default=str)
    return hashlib.sha1(text.encode()).hexdigest()[:12]


def parse_grid(text: str, integer: bool | None = None, max_cases: int | None = None) -> GridAxis:
    """``NAME=v1,v2,...`` or ``NAME=start:stop:n`` (raises ``SweepError`` naming the problem).

    ``integer`` says whether a range gives integers (``None``: when its ends are integers); a
    range of more than ``max_cases`` values is refused before they are made. Each value is read
    by :func:`planner.checks.literal`.
    """
    name, body = _split(text, "--grid")
    if ":" in body:
        parts = body.split(":")
        if len(parts) != 3 or not all(p.strip() for p in parts):
            raise SweepError(
                f"malformed grid range {text!r}: expected {name}=start:stop:count", name=name, value=text
            )
        start, stop = (_number(text, what, p) for what, p in zip(("start", "stop"), parts[:2], strict=True))
        count = checks.literal(name, parts[2], SweepError)
        if not isinstance(count, int) or isinstance(count, bool) or count < 1:
            raise SweepError(
                f"malformed grid range {text!r}: count {parts[2]!r} is not a positive integer",
                name=name,
                value=text,
            )
        if max_cases is not None and count > max_cases:
            raise _too_many(f"grid range {name}={body}", count, max_cases, name)
        values = np.linspace(start, stop, count)
        if integer is None:
            integer = isinstance(start, int) and isinstance(stop, int)
        if not integer:
            return GridAxis(name, tuple(_tidy(float(v)) for v in values))
        if not np.allclose(values, np.round(values)):
            raise SweepError(
                f"grid range {text!r} must give integers: {name} is an integer parameter",
                name=name,
                value=text,
            )
        return GridAxis(name, tuple(int(round(v)) for v in values))
    items = [item.strip() for item in body.split(",")]
    if not any(items):
        raise SweepError(f"empty grid {text!r}: give {name}=v1,v2,... or {name}=start:stop:count",
                         name=name, value=text)  # fmt: skip
    if not all(items):
        raise SweepError(f"malformed grid {text!r}: an empty value between commas", name=name, value=text)
    return GridAxis(name, tuple(checks.literal(name, item, SweepError) for item in items))


def parse_random(text: str, integer: bool | None = None) -> RandomAxis:
    """``NAME=low:high`` (raises ``SweepError`` naming the problem).

    ``integer`` says whether to draw integers (``None``: when both bounds are integers).
    """
    name, body = _split(text, "--random")
    parts = body.split(":")
    if len(parts) != 2 or not all(p.strip() for p in parts):
        raise SweepError(f"malformed random range {text!r}: expected {name}=low:high", name=name, value=text)
    low, high = (_number(text, what, p) for what, p in zip(("low", "high"), parts, strict=True))
    if not low < high:
        raise SweepError(
            f"malformed random range {text!r}: low must be smaller than high", name=name, value=text
        )
    if integer is None:
        integer = isinstance(low, int) and isinstance(high, int)
    if integer and not (float(low).is_integer() and float(high).is_integer()):
        raise SweepError(
            f"random range {text!r} needs integer bounds: {name} is an integer parameter",
            name=name,
            value=text,
        )
    return RandomAxis(name, low, high, integer)


def make_spec(
    problem: str,
    grid: Sequence[str | GridAxis] = (),
    random: Sequence[str | RandomAxis] = (),
    samples: int = 0,
    seed: int = 0,
    fixed: dict[str, Any] | None = None,
    ipopt: dict[str, Any] | None = None,
    max_cases: int | None = MAX_CASES,
) -> SweepSpec:
    """Parse and check a sweep; every mistake is a ``SweepError`` raised before any solve, and
    before any case is made. ``max_cases``: the most cases the sweep may have (``None``: no
    limit)."""
    import problems

    samples = checks.integer("samples", samples, SweepError, 0)
    seed = checks.integer("seed", seed, SweepError, 0, note="numpy's seeds are >= 0")
    if max_cases is not None:
        max_cases = checks.integer("max_cases", max_cases, SweepError, 1)
    known = problems.parameters(problem)  # raises for an unknown problem
    grid_axes = tuple(
        a if isinstance(a, GridAxis) else parse_grid(a, _integer(a, known), max_cases) for a in grid
    )
    random_axes = tuple(
        a if isinstance(a, RandomAxis) else parse_random(a, _integer(a, known)) for a in random
    )
    fixed, ipopt = dict(fixed or {}), dict(ipopt or {})
    for key in [k for k in fixed if _is_ipopt(k)]:  # -p ipopt.tol=... means --ipopt tol=...
        ipopt[key[len(IPOPT_PREFIX) :]] = fixed.pop(key)
    if not grid_axes and not random_axes:
        raise SweepError("nothing to sweep: give at least one --grid or --random parameter", name="grid")
    if random_axes and samples < 1:
        raise SweepError("--random needs --samples N (N >= 1)", name="samples", value=samples)
    if samples and not random_axes:
        raise SweepError("--samples given without any --random parameter", name="samples", value=samples)
    names = [a.name for a in grid_axes + random_axes]
    seen = names + list(fixed) + [IPOPT_PREFIX + k for k in ipopt]
    twice = sorted({n for n in seen if seen.count(n) > 1})
    if twice:
        raise SweepError(f"parameter(s) given more than once: {', '.join(twice)}", name=twice[0])
    unknown = [n for n in names + list(fixed) if not _is_ipopt(n) and n not in known]
    if unknown:
        raise SweepError(
            f"unknown parameter(s) {', '.join(unknown)} for problem {problem!r}; parameters: "
            f"{', '.join(known)} (Ipopt options are written ipopt.NAME, e.g. ipopt.tol)",
            name=unknown[0],
        )
    clash = [n for n in names + list(fixed) if n in RESULT_COLUMNS]
    if clash:
        raise SweepError(
            f"parameter(s) {', '.join(clash)} clash with result columns of the table", name=clash[0]
        )
    spec = SweepSpec(problem, grid_axes, random_axes, samples, seed, fixed, ipopt)
    if max_cases is not None and spec.n_cases > max_cases:
        sizes = [f"{len(a.values):,} {a.name}" for a in grid_axes]
        sizes += [f"{samples:,} samples"] if samples else []
        raise _too_many(f"the sweep ({' x '.join(sizes)})", spec.n_cases, max_cases, "cases")
    _check_ipopt(ipopt, [a for a in grid_axes + random_axes if _is_ipopt(a.name)])
    return spec


def _too_many(what: str, count: int, max_cases: int, name: str) -> SweepError:
    return SweepError(
        f"{what} makes {count:,} cases, more than max_cases = {max_cases:,}; give --max-cases "
        f"{count} (make_spec(max_cases={count})) to run them all",
        name=name,
        value=count,
    )


def _check_ipopt(fixed: dict[str, Any], axes: list[GridAxis | RandomAxis]) -> None:
    """Let Ipopt itself accept every option value (:func:`planner.solver.check_options`)."""
    from planner.solver import check_options

    trials = [dict(fixed)]
    for axis in axes:
        values = axis.values if isinstance(axis, GridAxis) else (axis.low, axis.high)
        trials += [{**fixed, axis.name[len(IPOPT_PREFIX) :]: v} for v in values]
    for options in trials:
        try:
            check_options(options)
        except ProblemError as exc:
            raise SweepError(str(exc), name=exc.name, value=options) from None


def _integer(text: str, known: dict[str, Any]) -> bool | None:
    """Ranges of a build() parameter follow the type of its default: ``knots`` integers,
    ``duration`` floats (even when written ``1:3``); Ipopt options follow the bounds."""
    default = known.get(text.partition("=")[0].strip())
    if isinstance(default, bool) or not isinstance(default, (int, float)):
        return None
    return isinstance(default, int)


def _split(text: str, flag: str) -> tuple[str, str]:
    name, sep, body = text.partition("=")
    name = name.strip()
    if not sep or not name:
        raise SweepError(f"{flag} {text!r} is not NAME=VALUES", name=flag, value=text)
    if name == IPOPT_PREFIX:
        raise SweepError(f"{flag} {text!r}: no Ipopt option name after 'ipopt.'", name=flag, value=text)
    return name, body


def _number(text: str, what: str, part: str) -> int | float:
    value = checks.literal(text.partition("=")[0].strip(), part, SweepError)
    if not checks.is_finite_number(value):
        raise SweepError(
            f"malformed range {text!r}: {what} {part.strip()!r} is not a number",
            name=text.partition("=")[0].strip(),
            value=part,
        )
    return value


def _is_ipopt(name: str) -> bool:
    return name.startswith(IPOPT_PREFIX)


def _tidy(value: float) -> float:
    """Round to 12 significant digits: 0.6 rather than 0.6000000000000001 in tables and ids."""
    return float(f"{value:.12g}")
