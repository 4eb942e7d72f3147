"""What the ``planner`` command prints: stage lines, Ipopt's progress line, the tables of the
robot and problem catalogues and the summary of a solve.

Everything here renders; nothing loads a robot, builds a problem or solves (that is
:mod:`planner.pipeline`'s and :mod:`planner.cli`'s). On a terminal the stage under way and the
progress line are redrawn in place; written to a file or a pipe they are plain lines.
"""

from __future__ import annotations

import contextlib
import re
import textwrap
import time
from collections.abc import Iterator, Sequence
from typing import IO, TYPE_CHECKING

if TYPE_CHECKING:
    from pathlib import Path

    from planner.assembly import BlockNLP
    from planner.solution import Solution
    from planner.solver import Iteration
    from problems import Parameter
    from robots import Robot


def isatty(stream: IO[str]) -> bool:
    """Whether ``stream`` is a terminal (``False`` for objects without ``isatty`` or closed)."""
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class Stages:
    """One line per stage of a solve, with its time, flushed at once.

    On a terminal the stage under way shows as ``doing ...`` until its line replaces it.
    """

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream
        self.tty = isatty(stream)

    def say(self, text: str) -> None:
        self.stream.write(text + "\n")
        self.stream.flush()

    @contextlib.contextmanager
    def running(self, doing: str) -> Iterator[None]:
        if self.tty:
            self.stream.write(f"  {doing} ...")
            self.stream.flush()
        try:
            yield
        except BaseException:
            if self.tty:
                self.stream.write("\n")
            raise

    def done(self, what: str, seconds: float, detail: str) -> None:
        self.stream.write(("\r\033[K" if self.tty else "") + f"  {what:<16} {seconds:7.2f} s  {detail}\n")
        self.stream.flush()


class Progress:
    """Ipopt's progress (``planner solve -q``, ``planner.solve(progress=True)``): iteration,
    objective, primal and dual infeasibility and elapsed time on one line, redrawn in place on
    a terminal; elsewhere a plain line at most every ``interval`` seconds, and the last
    iteration's at the end (:meth:`close`)."""

    def __init__(self, stream: IO[str], interval: float = 1.0) -> None:
        self.stream = stream
        self.tty = isatty(stream)
        self.interval = interval
        self.start = time.perf_counter()
        self.printed = -float("inf")
        self.pending: str | None = None

    def __call__(self, iteration: Iteration) -> None:
        now = time.perf_counter()
        text = (
            f"  iteration {iteration.number:>4}{'r' if iteration.restoration else ' '}"
            f" objective {iteration.objective:.6e}  inf_pr {iteration.primal_infeasibility:.2e}"
            f"  inf_du {iteration.dual_infeasibility:.2e}  {now - self.start:6.1f} s"
        )
        if self.tty:
            self.stream.write("\r\033[K" + text)
            self.stream.flush()
            self.pending = ""
        elif now - self.printed >= self.interval:
            self.say(text)
            self.printed = now
        else:
            self.pending = text

    def say(self, text: str) -> None:
        self.stream.write(text + "\n")
        self.stream.flush()
        self.pending = None

    def close(self) -> None:
        if self.pending is not None:
            self.say(self.pending)


def robots_table(loaded: Sequence[tuple[Robot, str]]) -> str:
    """The robot catalogue, one row per ``(robot, description)``: sizes, mass, sole, friction."""
    header = (
        f"{'name':<12} {'nq':>3} {'nv':>3} {'mass kg':>8} {'foot X m':>9} {'foot Y m':>9}"
        f" {'mu':>5}  description"
    )
    lines = [header, "-" * len(header)]
    for robot, description in loaded:
        foot = robot.contacts["left_foot"]
        lines.append(
            f"{robot.name:<12} {robot.nq:>3} {robot.nv:>3} {robot.mass:>8.2f} {foot.half_length:>9.4f}"
            f" {foot.half_width:>9.4f} {foot.mu:>5.2f}  {description}"
        )
    lines.append("foot X, Y: half-length and half-width of the sole rectangle")
    return "\n".join(lines)


def parameter_table(described: Sequence[Parameter], width: int) -> str:
    """A problem's parameters (name, type, default, unit, meaning), indented by four spaces,
    the meanings wrapped to ``width`` columns (Sphinx roles and literals shown as plain text)."""
    header = ("parameter", "type", "default", "unit")
    rows = [(p.name, p.type, repr(p.default), p.unit, p.meaning) for p in described]
    widths = [max(len(row[i]) for row in [header, *rows]) for i in range(len(header))]
    indent = 4 + sum(widths) + 2 * len(header)
    lines = ["    " + "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + "  meaning"]
    for *cells, meaning in rows:
        meaning = re.sub(r":\w+:`~?([^`]+)`", r"\1", meaning).replace("``", "")
        wrapped = textwrap.wrap(meaning, max(30, width - indent)) or [""]
        row = "  ".join(cell.ljust(w) for cell, w in zip(cells, widths, strict=True))
        lines.append(f"    {row}  {wrapped[0]}")
        lines.extend(" " * indent + line for line in wrapped[1:])
    return "\n".join(lines)


def solve_summary(solution: Solution) -> str:
    """Status, iterations, objective, sizes, times, durations (and the worst violated
    constraint of a failed solve) of a solved :class:`Solution`, from its ``stats``."""
    stats = solution.stats
    lines = [
        f"status: {stats['status']} ({'success' if solution.success else 'FAILED'})",
        f"iterations: {stats['iterations']}  objective: {stats['objective']:.6g}  "
        f"variables: {stats['n_variables']} ({stats['n_free_variables']} free)  "
        f"constraints: {stats['n_constraints']}",
        f"robot time: {stats['robot_time']:.2f} s (apart)  build time: {stats['build_time']:.2f} s "
        f"(transcription {stats['transcription_time']:.2f} s + solver creation "
        f"{stats['solver_creation_time']:.2f} s)  solve time: {stats['solve_time']:.2f} s",
        f"duration: {solution.duration:.3f} s  phases: "
        + ", ".join(f"{d:.3f}" for d in solution.phase_durations),
    ]
    if not solution.success:
        lines.append(f"worst violated constraint: {stats['worst_violation']} ({stats['max_violation']:.2e})")
    return "\n".join(lines)


def cwc_margin_lines(solution: Solution) -> str:
    """The smallest margin of each contact's planning cone over the points where it carries load
    (:meth:`~planner.solution.Solution.cwc_margins`)."""
    return "\n".join(f"smallest CWC margin of {contact}: {margin:.4g} (N or N m)"
                     for contact, margin in solution.cwc_margins().items())  # fmt: skip


def derivatives_detail(block_nlp: BlockNLP) -> str:
    """How many of the NLP's blocks got compiled derivatives from the cache, e.g.
    ``compiled derivatives for 4 of 6 blocks``."""
    return f"compiled derivatives for {block_nlp.compiled_blocks} of {len(block_nlp.blocks)} blocks"


def compile_note(block_nlp: BlockNLP, log: Path) -> str:
    """What the planner is compiling: the blocks queued (their derivatives interpreted this
    time), compiled at idle priority while this command runs; where the log is and how to turn
    it off; empty when nothing is queued."""
    if not block_nlp.queued_blocks:
        return ""
    return (f"note: {block_nlp.queued_blocks} block(s) interpreted this time and compiling at idle priority "
            f"while this command runs, for the next solve of this structure (log: {log}; "
            "PLANNER_COMPILE=0 turns compiling off)")  # fmt: skip


def compile_waiting(blocks: int, seconds: float) -> str:
    """The line said before the end of a command waits for the compiler."""
    return (f"compiling: finishing {blocks} queued block(s), about {seconds:.0f} s "
            "(Ctrl-C skips; PLANNER_COMPILE_WAIT=0 never waits)")


def compile_left(left: int, seconds: float) -> str:
    """The line said when a command stops its compiler with blocks still queued."""
    return (f"compiling: stopped with {left} block(s) queued (about {seconds:.0f} s of gcc): "
            "`planner cache warm` compiles them now, else the next solves go on with them")
