"""Command line: ``planner robots | problems | solve | preview | view | plot | verify | sweep | simulate``.

Each subcommand is registered by a ``_add_<name>`` function that declares its
arguments and points ``func`` at the code that runs it; heavy imports happen
inside the commands so that ``planner --help`` stays fast.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Callable, Sequence


class UserError(Exception):
    """An error in what the user asked for; printed without a traceback."""


def _cmd_robots(args: argparse.Namespace) -> int:
    import robots

    header = f"{'name':<12} {'nq':>3} {'nv':>3} {'mass kg':>8} {'foot X m':>9} {'foot Y m':>9} {'mu':>5}  description"
    print(header)
    print("-" * len(header))
    for name in robots.available():
        robot = robots.load(name)
        foot = robot.contacts["left_foot"]
        print(
            f"{name:<12} {robot.nq:>3} {robot.nv:>3} {robot.mass:>8.2f} {foot.half_length:>9.4f}"
            f" {foot.half_width:>9.4f} {foot.mu:>5.2f}  {robots.SPECS[name].description}"
        )
    print("foot X, Y: half-length and half-width of the sole rectangle")
    return 0


def _add_robots(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the robot catalogue")
    p.set_defaults(func=_cmd_robots)


COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [_add_robots]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="planner", description="Whole-body motion planning with the Contact Wrench Cone"
    )
    sub = parser.add_subparsers(dest="command", required=True)
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (UserError, ValueError, FileNotFoundError) as exc:
        print(f"planner {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"planner {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
