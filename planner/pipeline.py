"""The solve of ``planner solve``, stage by stage: load the robot, build the problem, transcribe
it, create Ipopt, solve, verify, report the stances' stability (on request) and save the result,
each stage timed and announced on one line (:class:`planner.terminal.Stages`).

The problem is a catalogue name or the path of a script (``build(**params) -> Problem``,
:func:`problems.load_module`); the robot is loaded apart, before the problem is built, when
the problem names it (a ``robot`` parameter, or the module's ``ROBOT``), so that its time is
not counted in the build's.
"""

from __future__ import annotations

import contextlib
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.errors import DiskFullError, OutputError
from planner.terminal import (
    Progress,
    Stages,
    compile_note,
    cwc_margin_lines,
    derivatives_detail,
    solve_summary,
)

if TYPE_CHECKING:
    from planner.solution import Solution
    from planner.verification import Report


@dataclass(frozen=True)
class Outcome:
    """What a solve gave: the solution, its verification, where it was saved and, when
    the requested path could not be written, the error (``path`` is then a fallback)."""

    solution: Solution
    report: Report
    path: Path
    error: OSError | DiskFullError | None

    @property
    def ok(self) -> bool:
        """Solved by Ipopt and verified by pinocchio."""
        return self.solution.success and self.report.ok


def default_out(problem: str) -> Path:
    """``results/<name>.npz`` for a catalogue problem, ``results/<file stem>.npz`` for a script."""
    return Path("results") / f"{Path(problem).stem}.npz"


def robot_name(problem: str, params: dict[str, Any]) -> str | None:
    """The robot ``problem`` loads with ``params``: its ``robot`` parameter (given, or the
    default) if it has one, else its module's ``ROBOT``; ``None`` when only ``build()`` knows."""
    import problems

    known = problems.parameters(problem)
    given = params.get("robot", known.get("robot"))
    return given if given is not None else problems.robot(problem)


def solve_problem(
    problem: str,
    params: dict[str, Any],
    ipopt: dict[str, Any],
    out: Path,
    stages: Stages,
    quiet: bool = False,
    stance: bool = False,
    between: bool = True,
) -> Outcome:
    """Build ``problem`` (a catalogue name or a script's path) with ``params``, solve it with
    the Ipopt options ``ipopt``, print each stage, the summary, the CWC margins, the
    verification (and with ``stance`` the stance report: a second, Qhull's and scipy's) on
    ``stages.stream``, and save to ``out`` (or a fallback: :func:`save_result`). ``quiet``:
    one progress line instead of Ipopt's table. ``between=False``: without the limits and
    cones between the points (:func:`planner.api.transcribe`).

    Raises
    ------
    ProblemError
        For an unknown problem, a parameter or Ipopt option that does not fit, a script
        that cannot be loaded or whose ``build()`` fails (before any Ipopt iteration).
    """
    import problems
    import robots
    from planner import codegen
    from planner.api import transcribe, verify
    from planner.solver import IpoptSolver, check_options, free_variables

    stream = stages.stream
    check_options(ipopt)
    name = robot_name(problem, params)
    robot_time = 0.0
    if name is not None:
        with stages.running("loading the robot"):
            start = time.perf_counter()
            robot = robots.load(name)
            robot_time = time.perf_counter() - start
        stages.done("robot loaded", robot_time, _robot_detail(robot))

    with stages.running("building the problem"):
        start = time.perf_counter()
        built = problems.build(problem, **params)
        problem_time = time.perf_counter() - start
    if name is None:  # the script's build() loaded it: its time is in the build's
        robot = built.robot
        stages.done("robot loaded", 0.0, _robot_detail(robot) + " (by build(): timed with it)")
    intervals = sum(phase.intervals for phase in built.phases)
    stages.done("problem built", problem_time,
                f"{len(built.phases)} phases, {intervals} intervals, {len(built.keyframes)} keyframes, "
                f"{built.dynamics} dynamics, {built.scheme}")  # fmt: skip

    with stages.running("transcribing the NLP"):
        nlp = transcribe(built, between)
    stages.done("NLP transcribed", nlp.transcription_time,
                f"variables: {nlp.x.shape[0]} ({free_variables(nlp)} free), constraints: {nlp.g.shape[0]}")

    progress = Progress(stream) if quiet else None
    with stages.running("creating the solver"):
        solver = IpoptSolver(nlp, verbose=not quiet, on_iteration=progress, **ipopt)
    bounds = [f"{key} {ipopt[key]}" for key in ("max_iter", "max_wall_time") if key in ipopt]
    compiled = [derivatives_detail(nlp.block_nlp)] if codegen.available() else []
    stages.done("solver created", solver.creation_time, ", ".join(["Ipopt", *bounds, *compiled]))
    note = compile_note(nlp.block_nlp, codegen.log_path())
    if note:
        stages.say(note)

    solution = solver.solve(timings={"robot_time": robot_time, "problem_time": problem_time})
    if progress:
        progress.close()
    report = verify(solution, robot)
    texts = [solve_summary(solution), cwc_margin_lines(solution), str(report)]
    if stance:
        from planner.stance_report import stance_stability

        texts.append(str(stance_stability(solution, robot)))
    for text in texts:
        if text:
            print(text, file=stream, flush=True)
    path, error = save_result(solution, out)
    return Outcome(solution, report, path, error)


def _robot_detail(robot: Any) -> str:
    return f"{robot.name}: nq {robot.nq}, nv {robot.nv}, {robot.mass:.2f} kg"


def save_result(solution: Solution, out: Path) -> tuple[Path, OSError | DiskFullError | None]:
    """Save to ``out``; if that fails (the path changed during the solve, a full disk), save
    to the temporary directory or, failing that, the working directory: a solve is never lost.
    Returns the path written and the error that prevented writing ``out`` (``None``)."""
    try:
        return solution.save(out), None
    except (OSError, DiskFullError) as exc:
        error = exc
    stem = Path(solution.problem).stem or "solution"
    name = f"planner-{stem}-{time.strftime('%Y%m%d-%H%M%S')}.npz"
    for directory in (Path(tempfile.gettempdir()), Path.cwd()):
        with contextlib.suppress(OSError, DiskFullError):
            return solution.save(directory / name), error
    raise OutputError(f"cannot write the result to --out {out} ({error}) nor to a fallback {name} in "
                      f"{tempfile.gettempdir()} or {Path.cwd()}", name="--out", value=str(out)) from error

