"""Problem catalogue: each module has ``build(**params) -> Problem`` with documented parameters.

The problems are named for the motion (``step``, ``walk``, ``stairs``, ...) and run on any biped
of the catalogue (``-p robot=g1``), their footholds and default lengths fitted to it
(:mod:`problems._common`); each ``talos_*`` name of :data:`ALIASES` is another name of one of
them (Talos, the default robot, is what it was named for).

A problem module states the catalogue robot it loads by default (``ROBOT``) and documents every
``build()`` parameter in the ``Parameters`` section of its docstring, numpy style, with
the parameter's **unit** where numpy style puts a type (the type is ``build()``'s
annotation; ``-`` for numbers without a unit, counts and names)::

    Parameters
    ----------
    step : m
        Step length of the right foot along x.
    shift, swing, settle : s
        Durations of the three phases.

:func:`build` checks every value against ``build()``'s annotation before building
(integers are integers, booleans are not numbers, numbers are finite), so that a value
typed on the command line and one passed from Python get the same named error.

Options several problems share live in one documented dataclass (the biped problems':
:class:`problems._common.Options`), taken by ``build(..., options=DEFAULT)``: its fields are
parameters of the problem like the others (``problems.build("sway", knots=3)``), listed
after ``build()``'s own, documented by the dataclass's docstring unless the module documents
them itself.

A problem of your own is a script written the same way, named by its path wherever a
catalogue name is taken (``problems.build("path/to/script.py", knots=3)``,
``planner solve path/to/script.py``): :func:`load_module`.
"""

from __future__ import annotations

import dataclasses
import importlib
import inspect
import math
import numbers
import os
import types
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from planner.errors import PlannerError, ProblemError
from planner.problem import Problem
from problems._script import failure, load_script

OPTIONS = "options"  # a build() parameter of this name holds the problem's options dataclass
NAMES = (
    "step",
    "sway",
    "twist",
    "paper_single_support",
    "walk",
    "turn",
    "walk_fast",
    "stairs",
    "slope",
    "stepping_stones",
    "hand_support",
)
ALIASES = {
    "talos_step": "step",
    "talos_sway": "sway",
    "talos_single_support_twist": "twist",
    "talos_walk": "walk",
    "talos_turn": "turn",
    "talos_walk_fast": "walk_fast",
    "talos_stairs": "stairs",
    "talos_slope": "slope",
    "talos_stepping_stones": "stepping_stones",
    "talos_hand_support": "hand_support",
}
"""Other names of catalogued problems: ``{alias: name}`` (each problem's docstring names its alias)."""
DEFAULT = "step"


@dataclass(frozen=True)
class Parameter:
    """A ``build()`` parameter: its default, annotation (as text), unit and meaning (from the docstring)."""

    name: str
    default: Any
    type: str
    unit: str
    meaning: str


def available() -> list[str]:
    """Names of the catalogued problems (the default first; without the :data:`ALIASES`)."""
    return list(NAMES)


def aliases(name: str) -> list[str]:
    """The other names of catalogued problem ``name`` (:data:`ALIASES`)."""
    return [alias for alias, target in ALIASES.items() if target == name]


def get(name: str) -> types.ModuleType:
    """The module of a catalogued problem or of a script (:func:`load_module`)."""
    return load_module(name)


def is_script(name: str) -> bool:
    """Whether ``name`` names a script by its path (it ends in ``.py`` or holds a ``/``)
    rather than a catalogued problem."""
    return name.endswith(".py") or "/" in name or os.sep in name


def load_module(name_or_path: str) -> types.ModuleType:
    """The module of a catalogued problem, or of a script given by its path.

    A script is a Python file like the catalogue's modules: a ``build(**params) -> Problem``
    whose parameters are annotated (unannotated ones take any value) and optionally documented
    in a numpy ``Parameters`` section of the module docstring, and optionally ``ROBOT`` (the
    robot ``build()`` loads, so that it is loaded, and timed, apart). A script is executed once
    per content (its path, size and modification time).

    Raises
    ------
    ProblemError
        For an unknown catalogue name (listing the names), a missing script, one that cannot
        be executed (naming the exception and its line) or one without a ``build()`` function.
    """
    if not isinstance(name_or_path, str):
        raise ProblemError(f"a problem is a catalogue name or a script's path, got {name_or_path!r}",
                           name="problem", value=name_or_path)  # fmt: skip
    if not is_script(name_or_path):
        if name_or_path not in (*NAMES, *ALIASES):
            raise ProblemError(
                f"unknown problem {name_or_path!r}; available: {', '.join(NAMES)} "
                f"(aliases: {', '.join(ALIASES)}), or the path of a script.py with "
                "build(**params) -> Problem",
                name="problem",
                value=name_or_path,
            )
        return importlib.import_module(f"problems.{ALIASES.get(name_or_path, name_or_path)}")
    return load_script(name_or_path)


def robot(name: str) -> str | None:
    """Name of the robot that problem ``name`` loads (a script's ``ROBOT``; ``None`` if it has none)."""
    return getattr(get(name), "ROBOT", None)


def parameters(name: str) -> dict[str, Any]:
    """Parameters of problem ``name`` with their defaults: those of its ``build()``, then the
    fields of its options (the dataclass default of a ``build(..., options=)`` parameter)."""
    own = {p.name: p.default for p in inspect.signature(get(name).build).parameters.values()}
    options = own.pop(OPTIONS, None)
    return {**own, **({} if options is None else dataclasses.asdict(options))}


def _hints(name: str) -> dict[str, Any]:
    """Annotations of every parameter of :func:`parameters` (``build()``'s and its options')."""
    hints = typing.get_type_hints(get(name).build)
    options = hints.pop(OPTIONS, None)
    hints.pop("return", None)
    hints = {**hints, **({} if options is None else typing.get_type_hints(options))}
    return {key: hints.get(key, Any) for key in parameters(name)}  # unannotated: any value


def _documented(name: str) -> dict[str, tuple[str, str]]:
    """``{parameter: (unit, meaning)}`` from the options' docstring, then the module's (which wins)."""
    module = get(name)
    options = inspect.signature(module.build).parameters.get(OPTIONS)
    shared = {} if options is None else parse_parameters(type(options.default).__doc__ or "")
    return {**shared, **parse_parameters(module.__doc__ or "")}


def describe(name: str) -> list[Parameter]:
    """Every ``build()`` parameter of problem ``name`` with its default, type, unit and meaning.

    Unit and meaning come from the module docstring's ``Parameters`` section (empty when a
    parameter is not documented there).
    """
    hints = _hints(name)
    documented = _documented(name)
    out = []
    for key, default in parameters(name).items():
        unit, meaning = documented.get(key, ("", ""))
        out.append(Parameter(key, default, _type_name(hints[key]), unit, meaning))
    return out


def parse_parameters(doc: str) -> dict[str, tuple[str, str]]:
    """``{name: (unit, meaning)}`` from the ``Parameters`` section of a numpy-style docstring.

    An entry is a line ``name : unit`` or ``name1, name2 : unit`` (the unit may be left out),
    followed by its indented description; the section ends at the next section header
    (a line underlined with dashes) or at the end of the docstring.
    """
    lines = inspect.cleandoc(doc).splitlines()
    out: dict[str, tuple[str, str]] = {}
    try:
        start = next(
            i + 2
            for i, line in enumerate(lines[:-1])
            if line.strip() == "Parameters" and set(lines[i + 1].strip()) == {"-"}
        )
    except StopIteration:
        return out
    names: list[str] = []
    unit, meaning = "", []

    def flush() -> None:
        for key in names:
            out[key] = (unit, " ".join(meaning))

    for i in range(start, len(lines)):
        line = lines[i]
        if i + 1 < len(lines) and line.strip() and set(lines[i + 1].strip()) == {"-"}:
            break  # the next section
        if line and not line[0].isspace():
            flush()
            head, _, unit = line.partition(":")
            names = [n.strip() for n in head.split(",") if n.strip()]
            unit, meaning = unit.strip(), []
        elif line.strip():
            meaning.append(line.strip())
    flush()
    return out


def build(name: str, **params: Any) -> Problem:
    """Build a catalogued problem.

    Raises
    ------
    ProblemError
        For an unknown problem or parameter name, or a value that does not fit the
        parameter's annotation in ``build()`` (named, with the expected type).
    """
    known = parameters(name)
    unknown = set(params) - set(known)
    if unknown:
        raise ProblemError(
            f"unknown parameter(s) {', '.join(sorted(unknown))} for problem {name!r}; "
            f"parameters: {', '.join(known)}",
            name=", ".join(sorted(unknown)),
        )
    hints = _hints(name)
    for key, value in params.items():
        try:
            fits = _fits(value, hints[key])
        except TypeError as exc:
            raise ProblemError(f"parameter {key} of problem {name!r}: {exc} (annotate it with int, float, "
                               "str, bool, None, tuple[...] or a union of these)", name=key) from None
        if not fits:
            raise ProblemError(
                f"parameter {key} of problem {name!r} must be {_expected(hints[key])} "
                f"({_type_name(hints[key])}), got {value!r} ({type(value).__name__})",
                name=key,
                value=value,
            )
    module = get(name)
    own = inspect.signature(module.build).parameters
    if OPTIONS in own:
        defaults = own[OPTIONS].default
        fields = {f.name for f in dataclasses.fields(defaults)}
        options = dataclasses.replace(defaults, **{k: v for k, v in params.items() if k in fields})
        call = {**{k: v for k, v in params.items() if k not in fields}, OPTIONS: options}
    else:
        call = params
    if is_script(name):
        try:
            problem = module.build(**call)
        except PlannerError:  # already named
            raise
        except Exception as exc:  # the user's code: named, with the line of the script
            path = Path(module.__file__)
            raise ProblemError(f"build() of problem script {name} raised {failure(exc, path)}",
                               name="problem", value=name) from exc  # fmt: skip
        name = str(Path(module.__file__))
    else:
        problem = module.build(**call)
    if not isinstance(problem, Problem):
        raise ProblemError(f"build() of problem {name!r} must return a planner.Problem, got "
                           f"{type(problem).__name__}", name="problem", value=name)  # fmt: skip
    problem.name = name
    problem.parameters = {**known, **params}
    return problem


def _fits(value: Any, annotation: Any) -> bool:
    """Whether ``value`` is of type ``annotation``: int, float (finite, ints accepted), str,
    bool, ``None``, ``tuple[...]`` (a tuple or a list of that length) and unions of these."""
    origin, args = typing.get_origin(annotation), typing.get_args(annotation)
    if annotation is Any:
        return True
    if annotation is bool:
        return isinstance(value, bool)
    if annotation is int:
        return isinstance(value, numbers.Integral) and not isinstance(value, bool)
    if annotation is float:
        return (
            isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
        )
    if annotation is str:
        return isinstance(value, str)
    if annotation is type(None):
        return value is None
    if origin is tuple:
        return (
            isinstance(value, (tuple, list))
            and len(value) == len(args)
            and all(_fits(v, a) for v, a in zip(value, args, strict=True))
        )
    if origin in (typing.Union, types.UnionType):
        return any(_fits(value, a) for a in args)
    raise TypeError(f"build() annotation {annotation!r} is not supported by problems.build")


def _expected(annotation: Any) -> str:
    """The type in words, for error messages."""
    words = {int: "an integer", float: "a finite number", str: "a string", bool: "True or False"}
    if annotation in words:
        return words[annotation]
    if annotation is type(None):
        return "None"
    if typing.get_origin(annotation) is tuple:
        args = typing.get_args(annotation)
        return f"a tuple of {len(args)} ({', '.join(_expected(a) for a in args)})"
    return " or ".join(_expected(a) for a in typing.get_args(annotation))


def _type_name(annotation: Any) -> str:
    if annotation is Any:
        return "any"
    return annotation.__name__ if isinstance(annotation, type) else str(annotation)
