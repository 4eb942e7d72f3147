"""Problem catalogue: each module has ``build(**params) -> Problem`` with documented parameters."""

from __future__ import annotations

import importlib
import inspect
from typing import Any

from planner.problem import Problem

NAMES = ("talos_step", "talos_sway", "talos_single_support_twist", "paper_single_support")
DEFAULT = "talos_step"


def available() -> list[str]:
    """Names of the catalogued problems (the default first)."""
    return list(NAMES)


def get(name: str):
    """The module of a catalogued problem (raises ``ValueError`` listing the names)."""
    if name not in NAMES:
        raise ValueError(f"unknown problem {name!r}; available: {', '.join(NAMES)}")
    return importlib.import_module(f"problems.{name}")


def parameters(name: str) -> dict[str, Any]:
    """Parameters of ``build()`` with their defaults."""
    signature = inspect.signature(get(name).build)
    return {p.name: p.default for p in signature.parameters.values()}


def build(name: str, **params: Any) -> Problem:
    """Build a catalogued problem; unknown parameter names raise ``ValueError``."""
    known = parameters(name)
    unknown = set(params) - set(known)
    if unknown:
        raise ValueError(
            f"unknown parameter(s) {', '.join(sorted(unknown))} for problem {name!r}; "
            f"parameters: {', '.join(known)}"
        )
    problem = get(name).build(**params)
    problem.name = name
    problem.parameters = {**known, **params}
    return problem
