"""The page's controls, generated from a catalogued problem, and a request read back into a problem.

:func:`describe` lists one control per ``build()`` parameter (type, default, unit, meaning,
from :func:`problems.describe`; the names of the schemes, dynamics and contact models as
choices), one number field per keyframe target axis (the CoM and every frame position, m,
world frame; a free axis is an empty field) and the solver's options.

:func:`read_request` turns what the page sends (the fields' text) into a :class:`Request`;
:func:`build` makes its :class:`~planner.problem.Problem`: ``problems.build(name, **params)``,
then each edited keyframe target put back through :meth:`Problem.keyframe`, so that a value
typed on the page meets the same checks, and the same named error, as one written in a script.
An error about a keyframe names it: ``keyframes[1].frames[right_foot]``.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

import problems
from planner import checks
from planner.dynamics import DYNAMICS
from planner.dynamics.contacts import CONTACT_MODELS
from planner.errors import PlannerError, ProblemError
from planner.problem import Keyframe, Problem
from planner.problem_size import check_size
from planner.schemes import SCHEMES
from planner.solver import DEFAULT_OPTIONS, check_options

CHOICES: dict[str, tuple[str, ...]] = {
    "scheme": tuple(SCHEMES),
    "dynamics": DYNAMICS,
    "contact_model": CONTACT_MODELS,
}
"""Parameters whose values are names: shown as a choice."""

SOLVER_OPTIONS: tuple[tuple[str, str], ...] = (
    ("max_iter", "Ipopt's iteration limit"),
    ("tol", "Ipopt's convergence tolerance"),
    ("max_wall_time", "Ipopt's wall-time limit, s (empty: none)"),
)
"""Ipopt options the page offers, with their meaning (defaults: :data:`planner.solver.DEFAULT_OPTIONS`)."""

AXES = ("x", "y", "z")
FILE_OPTIONS = ("output_file", "option_file_name", "hsllib", "pardisolib")
"""Ipopt options that name a file to write (its log), read (an options file) or load (a linear
solver's library): a request from the page cannot set them."""


@dataclass(frozen=True)
class Request:
    """What the page asks to solve: ``build()`` parameters, keyframe targets and Ipopt options.

    ``keyframes`` maps a keyframe's index in ``Problem.keyframes`` to its new targets,
    ``{"com": [x, y, z], "frames": {frame: [x, y, z]}}`` (m, world; ``None`` for a free axis).
    """

    params: dict[str, Any] = field(default_factory=dict)
    keyframes: dict[int, dict[str, Any]] = field(default_factory=dict)
    ipopt: dict[str, Any] = field(default_factory=dict)


def _axes(point: np.ndarray | None) -> list[float | None] | None:
    """A target (3,) with NaN for free axes as a list with ``None`` for them."""
    if point is None:
        return None
    return [None if math.isnan(x) else float(x) for x in point]


def keyframe_targets(keyframe: Keyframe) -> dict[str, Any]:
    """``{"com": [x, y, z] | None, "frames": {frame: [x, y, z]}}`` of a keyframe (m, world; ``None``
    for a free axis)."""
    return {
        "com": _axes(keyframe.com),
        "frames": {name: _axes(target.position) for name, target in keyframe.frames.items()},
    }


def describe(name: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
    """The controls of problem ``name`` built with ``params`` (the command line's ``-p``).

    Returns ``{"problem", "title", "parameters", "keyframes", "solver"}``: each parameter as
    ``{"name", "type", "default", "value", "unit", "meaning", "choices"}`` (``value``: the one
    given, else the default; ``choices``: the names it takes, or ``None``), each keyframe as
    ``{"index", "at", "tolerance", "posture", "com", "frames"}`` (``at``: its time as written, s or
    a phase boundary; ``posture``: how many joints it fixes), each solver option as
    ``{"name", "value", "meaning"}``.

    Raises
    ------
    PlannerError
        For an unknown problem or a parameter that does not fit (as :func:`problems.build`).
    """
    params = dict(params or {})
    problem = problems.build(name, **params)
    parameters = [
        {
            "name": p.name,
            "type": p.type,
            "default": _jsonable(p.default),
            "value": _jsonable(params.get(p.name, p.default)),
            "unit": p.unit,
            "meaning": p.meaning,
            "choices": list(CHOICES[p.name]) if p.name in CHOICES else None,
        }
        for p in problems.describe(name)
    ]
    keyframes = [
        {
            "index": i,
            "at": kf.at if isinstance(kf.at, (int, float, str)) else str(kf.at),
            "tolerance": kf.tolerance,
            "posture": len(kf.posture),
            **keyframe_targets(kf),
        }
        for i, kf in enumerate(problem.keyframes)
    ]
    solver = [
        {"name": option, "value": DEFAULT_OPTIONS.get(option), "meaning": meaning}
        for option, meaning in SOLVER_OPTIONS
    ]
    title = (problems.get(name).__doc__ or "").strip().splitlines()[0]
    return {
        "problem": name, "title": title, "parameters": parameters, "keyframes": keyframes, "solver": solver
    }


def _placement(rotation: np.ndarray, position: list[float | None]) -> Any:
    """A frame target with a rotation as :meth:`Problem.keyframe` takes it (``pin.SE3``); a
    free axis is NaN there, which the problem refuses by name."""
    return pin.SE3(rotation, np.array([np.nan if x is None else x for x in position], float))


def _jsonable(value: Any) -> Any:
    return list(value) if isinstance(value, tuple) else value


def _text(value: Any, where: str) -> str:
    """A field's text (a number as its text, ``None`` as an empty field), at most ``MAX_TEXT``
    characters."""
    if isinstance(value, bool) or not isinstance(value, (str, int, float)) and value is not None:
        raise ProblemError(f"{where} must be a field's text, got {value!r}", name=where, value=value)
    text = "" if value is None else str(value)
    if len(text) > checks.MAX_TEXT:
        raise ProblemError(f"{where} must be at most {checks.MAX_TEXT} characters, got {len(text)}",
                           name=where, value=text[:80] + "...")
    return text


def _coordinate(value: Any, where: str) -> float | None:
    """A typed coordinate (m): a finite number, or empty for a free axis."""
    text = _text(value, where).strip()
    if not text:
        return None
    try:
        number = float(text)
    except ValueError:
        raise ProblemError(f"{where} must be a number (m) or empty (free), got {text!r}",
                           name=where, value=text) from None
    return checks.finite(where, number, ProblemError, note="m")


def _point(value: Any, where: str) -> list[float | None]:
    if not isinstance(value, list) or len(value) != 3:
        raise ProblemError(f"{where} must be 3 fields (x, y, z), got {value!r}", name=where, value=value)
    return [_coordinate(v, f"{where}.{axis}") for v, axis in zip(value, AXES, strict=True)]


def read_request(body: Any) -> Request:
    """A :class:`Request` from the page's JSON: ``{"params": {name: text}, "keyframes":
    {index: {"com": [3 texts], "frames": {frame: [3 texts]}}}, "ipopt": {name: text}}``.

    Texts are read as on the command line (:func:`planner.checks.literal`: Python literals, else
    the text), each at most :data:`planner.checks.MAX_TEXT` characters; an empty Ipopt field
    leaves Ipopt's default, and the options that name a file (:data:`FILE_OPTIONS`) are refused;
    a keyframe's index is a decimal number (ASCII digits); coordinates are numbers or empty.

    Raises
    ------
    ProblemError
        Naming the field whose value is not of its kind.
    """
    if not isinstance(body, dict):
        raise ProblemError(f"a solve request is a JSON object, got {body!r}", name="request", value=body)
    unknown = set(body) - {"params", "keyframes", "ipopt"}
    if unknown:
        raise ProblemError(f"unknown field(s) {', '.join(sorted(unknown))} in the request",
                           name=", ".join(sorted(unknown)))
    sections = {key: body.get(key) or {} for key in ("params", "keyframes", "ipopt")}
    for key, section in sections.items():
        if not isinstance(section, dict):
            raise ProblemError(f"{key} must be an object, got {section!r}", name=key, value=section)
    params = {
        key: checks.literal(key, _text(text, key), ProblemError) for key, text in sections["params"].items()
    }
    ipopt = {}
    for key, text in sections["ipopt"].items():
        if key in FILE_OPTIONS:
            raise ProblemError(f"ipopt.{key} names a file: the page does not let Ipopt read, write or "
                               "load files (planner solve -p ipopt.NAME=... does)",
                               name=f"ipopt.{key}", value=text)  # fmt: skip
        if _text(text, f"ipopt.{key}").strip():
            ipopt[key] = checks.literal(f"ipopt.{key}", _text(text, f"ipopt.{key}"), ProblemError)
    keyframes: dict[int, dict[str, Any]] = {}
    for index, targets in sections["keyframes"].items():
        if not re.fullmatch("[0-9]{1,6}", index):
            shown = index if len(index) <= 20 else f"{index[:20]}..."
            raise ProblemError(f"keyframes: {shown!r} is not a keyframe's index (a number)",
                               name=f"keyframes[{shown}]", value=shown)
        where = f"keyframes[{index}]"
        if not isinstance(targets, dict) or set(targets) - {"com", "frames"}:
            raise ProblemError(f"{where} must be {{'com': [x, y, z], 'frames': {{frame: [x, y, z]}}}}",
                               name=where, value=targets)
        frames = targets.get("frames") or {}
        if not isinstance(frames, dict):
            raise ProblemError(f"{where}.frames must be an object", name=f"{where}.frames", value=frames)
        keyframes[int(index)] = {
            "com": None if targets.get("com") is None else _point(targets["com"], f"{where}.com"),
            "frames": {frame: _point(p, f"{where}.frames[{frame}]") for frame, p in frames.items()},
        }
    return Request(params, keyframes, ipopt)


def build(name: str, request: Request) -> Problem:
    """The problem of ``request``: built with its parameters, its keyframe targets set, its Ipopt
    options checked by Ipopt itself (:func:`planner.solver.check_options`), its size by
    :func:`planner.problem_size.check_size`.

    Raises
    ------
    PlannerError
        The planner's own error for a bad value, its ``name`` prefixed with the keyframe
        (``keyframes[2].com``) for a keyframe target.
    """
    problem = problems.build(name, **request.params)
    check_options(request.ipopt)
    check_size(problem)
    for index in request.keyframes:
        if index >= len(problem.keyframes):
            raise ProblemError(
                f"keyframes[{index}]: problem {name!r} has {len(problem.keyframes)} keyframes "
                "with these parameters",
                name=f"keyframes[{index}]",
                value=index,
            )
    keyframes, problem.keyframes = problem.keyframes, []
    for index, keyframe in enumerate(keyframes):
        if index not in request.keyframes:
            problem.keyframes.append(keyframe)
            continue
        targets = request.keyframes[index]
        unknown = set(targets["frames"]) - set(keyframe.frames)
        if unknown:
            raise ProblemError(
                f"keyframes[{index}] has no target for frame(s) {', '.join(sorted(unknown))}",
                name=f"keyframes[{index}].frames",
                value=sorted(unknown),
            )
        frames = {}
        for frame, target in keyframe.frames.items():
            position = targets["frames"].get(frame, _axes(target.position))
            # a target with a rotation keeps it (the page edits positions only)
            frames[frame] = position if target.rotation is None else _placement(target.rotation, position)
        try:
            problem.keyframe(
                keyframe.at,
                posture=keyframe.posture or None,
                com=targets["com"] if targets["com"] is not None else _axes(keyframe.com),
                frames=frames,
                tolerance=keyframe.tolerance,
            )
        except PlannerError as exc:
            raise type(exc)(f"keyframes[{index}]: {exc}", name=f"keyframes[{index}].{exc.name}",
                            value=exc.value) from None
    return problem
