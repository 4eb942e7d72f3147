"""The command line's parts that every subcommand uses: the parsers (they show their
defaults), argument types, ``-p key=value`` pairs and :class:`UserError`. The subcommands are
:mod:`planner.cli`'s."""

from __future__ import annotations

import argparse
from collections.abc import Callable

from planner import checks
from planner.errors import ProblemError

IPOPT_PREFIX = "ipopt."
SCRIPT = "path/to/script.py with build(**params) -> Problem"


class UserError(Exception):
    """An error in what the user asked for; printed without a traceback."""


class HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends ``(default: ...)`` to every help text whose default says something
    (not ``None``, ``False`` or an empty list, which mean "not given")."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False or action.default == []:
            return action.help
        return super()._get_help_string(action)


class RawHelpFormatter(HelpFormatter, argparse.RawDescriptionHelpFormatter):
    """Keeps the line breaks of a description and an epilog (a table of choices)."""


class Parser(argparse.ArgumentParser):
    """The planner's parsers (the main one and every subcommand's) show their defaults."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", HelpFormatter)
        super().__init__(*args, **kwargs)


def positive(kind: type) -> Callable[[str], int | float]:
    """An argparse ``type`` that accepts a positive finite ``kind`` (int or float)."""

    def parse(text: str) -> int | float:
        try:
            value = kind(text)
        except ValueError:
            value = None
        if value is None or not 0 < value < float("inf"):
            what = "integer" if kind is int else "number"
            raise argparse.ArgumentTypeError(f"expected a positive {what}, got {text!r}")
        return value

    return parse


def parse_params(pairs: list[str]) -> dict[str, object]:
    """``key=value`` pairs, each value read by :func:`planner.checks.literal` (a Python literal:
    ``3``, ``0.5``, ``(0.03, 0.03)``, ``True``; a float where Python reads one: ``nan``, ``inf``;
    else the text; at most ``MAX_TEXT`` characters). Whether a value fits its parameter is
    checked by ``problems.build``."""
    params: dict[str, object] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.strip():
            raise UserError(f"parameter {pair!r} is not key=value")
        params[key.strip()] = checks.literal(key.strip(), text, ProblemError)
    return params
