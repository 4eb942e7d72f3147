"""Command line: ``planner robots | problems | solve | view | plot | ...``.

Each subcommand is registered by a ``_add_<name>`` function that declares its
arguments and points ``func`` at the code that runs it; heavy imports happen
inside the commands so that ``planner --help`` stays fast. Help texts show every
default. Output paths are checked before any work (:func:`planner.files.check_writable`).

Errors: :class:`planner.errors.PlannerError` (a user's mistake, named), :class:`UserError`
(a malformed command-line value) and the OS's refusals on the user's paths (missing file,
permission, directory) print ``planner CMD: error: ...`` and exit with status 2; anything
else is a bug and shows its traceback. A failed solve or check exits with status 1.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from pathlib import Path
from typing import IO, TYPE_CHECKING

from planner.errors import OutputError, PlannerError, ProblemError
from planner.files import check_writable

if TYPE_CHECKING:
    from planner.solution import Solution
    from planner.solver import Iteration

IPOPT_PREFIX = "ipopt."


class UserError(Exception):
    """An error in what the user asked for; printed without a traceback."""


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Appends ``(default: ...)`` to every help text whose default says something
    (not ``None``, ``False`` or an empty list, which mean "not given")."""

    def _get_help_string(self, action: argparse.Action) -> str | None:
        if action.default is None or action.default is False or action.default == []:
            return action.help
        return super()._get_help_string(action)


class _Parser(argparse.ArgumentParser):
    """The planner's parsers (the main one and every subcommand's) show their defaults."""

    def __init__(self, *args, **kwargs) -> None:
        kwargs.setdefault("formatter_class", _HelpFormatter)
        super().__init__(*args, **kwargs)


def _positive(kind: type) -> Callable[[str], int | float]:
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


def _cmd_robots(args: argparse.Namespace) -> int:
    import robots

    header = (
        f"{'name':<12} {'nq':>3} {'nv':>3} {'mass kg':>8} {'foot X m':>9} {'foot Y m':>9}"
        f" {'mu':>5}  description"
    )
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


def _cmd_view(args: argparse.Namespace) -> int:
    if args.html:
        check_writable(args.html, "file", option="--html")
    from planner import viz
    from planner.solution import Solution

    solution = Solution.load(args.result)
    if args.html:
        path = viz.write_html(solution, args.html)
        print(f"wrote {path}: open it in any browser (self-contained, no server needed)")
        return 0
    try:
        url = viz.show(solution, open_browser=not args.no_browser)
    except RuntimeError as exc:
        raise UserError(str(exc)) from exc
    print(f"meshcat viewer: {url}", flush=True)
    print("the motion plays under Animations > default (play, pause, time)")
    _wait_for_interrupt()
    return 0


def _add_view(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("view", help="play a result in meshcat (or write it as one HTML file)")
    p.add_argument("result", help="solution file (.npz) written by `planner solve`")
    p.add_argument("--html", metavar="OUT", help="write a self-contained HTML file and exit")
    p.add_argument("--no-browser", action="store_true", help="only print the viewer's URL")
    p.set_defaults(func=_cmd_view)


def _cmd_plot(args: argparse.Namespace) -> int:
    result = Path(args.result)
    out = check_writable(
        args.out if args.out else result.with_name(f"{result.stem}_plots"), "dir", option="--out"
    )
    from planner.solution import Solution
    from planner.viz import save_plots

    solution = Solution.load(args.result)
    for path in save_plots(solution, out):
        print(path)
    return 0


def _add_plot(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="plot a result's CWC use, torques and momentum (PNG, PDF)")
    p.add_argument("result", help="solution file (.npz) written by `planner solve`")
    p.add_argument("--out", metavar="DIR", help="output directory (default: RESULT_plots/)")
    p.set_defaults(func=_cmd_plot)


def _cmd_verify(args: argparse.Namespace) -> int:
    import robots
    from planner.api import verify
    from planner.solution import Solution
    from planner.stance_report import stance_stability
    from planner.timescaling import saturation, time_scaling

    try:
        factors = [float(k) for k in (args.time_scaling or "").split(",") if k.strip()]
    except ValueError as exc:
        message = f"--time-scaling takes comma-separated numbers, got {args.time_scaling!r}"
        raise UserError(message) from exc
    solution = Solution.load(args.result)
    robot = robots.load_for(solution.robot, solution.robot_source)
    report = verify(solution, robot)
    print(report)
    print(saturation(solution, robot))
    print(stance_stability(solution, robot))
    if factors:
        print(time_scaling(solution, robot, factors, args.samples))
    return 0 if report.ok else 1


def _add_verify(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "verify", help="check a result with pinocchio; saturated rows; replays k times faster"
    )
    p.add_argument("result", help="solution file (.npz) written by `planner solve`")
    p.add_argument("--time-scaling", metavar="FACTORS",
                   help="comma-separated speed-up factors, e.g. 1.0,1.05,1.1,1.15")
    p.add_argument("--samples", type=int, default=1, metavar="N",
                   help="time samples per interval for --time-scaling (1: the knots)")
    p.set_defaults(func=_cmd_verify)


def _cmd_simulate(args: argparse.Namespace) -> int:
    from planner.sim.report import report_table, walk_table
    from planner.sim.simulate import (
        check_speed,
        robustness,
        robustness_table,
        save_results,
        simulate,
        walk_reports,
    )
    from planner.solution import Solution

    try:
        speeds = [float(s) for s in args.speed.split(",") if s.strip()]
    except ValueError as exc:
        raise UserError(f"--speed takes comma-separated numbers, got {args.speed!r}") from exc
    if not speeds:
        raise UserError(f"--speed needs at least one factor, got {args.speed!r}")
    for speed in speeds:
        check_speed(speed)
    if args.out:
        check_writable(args.out, "dir", option="--out")
    solution = Solution.load(args.result)
    if args.robustness:
        controllers = ["qp", "pd"]
        print(f"robustness of {args.result}: speed bisection over [1, {args.max_speed:g}],")
        print(f"push bisection over [0, {args.max_push:g}] N (0.1 s on the pelvis at mid-motion, 1.0x)")
        rows = robustness(solution, controllers, speeds=(1.0, args.max_speed), pushes=(0.0, args.max_push),
                          steps=args.steps, push_direction=args.push_direction)  # fmt: skip
        print(robustness_table(rows))
        return 0
    results = simulate(
        solution, speeds, controller=args.controller, push=args.push, push_direction=args.push_direction
    )
    print(f"controller: {args.controller}" + (f", push {args.push:g} N" if args.push else ""))
    print(report_table([result.report for result in results]))
    walks = walk_reports(results, solution)
    if walks is not None:
        print()
        print(walk_table(walks))
    if args.out:
        for path in save_results(results, solution, args.out):
            print(path)
    return 0


def _add_simulate(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "simulate", help="replay a result in MuJoCo at speed factors: do the soles stay flat?"
    )
    p.add_argument("result", help="solution file (.npz) written by `planner solve`")
    p.add_argument("--speed", default="1.0", help="comma-separated factors, e.g. 1,1.1,1.15")
    p.add_argument(
        "--controller", choices=["qp", "pd"], default="qp",
        help="whole-body QP (momentum, soles, posture under the dynamics, CWC, torque limits) or joint PD",
    )  # fmt: skip
    p.add_argument(
        "--push", type=float, default=0.0, help="horizontal push on the pelvis, N, for 0.1 s at mid-motion"
    )
    p.add_argument("--push-direction", type=float, default=0.0, help="push heading, deg (0 = world +x)")
    p.add_argument(
        "--robustness", action="store_true",
        help="bisect the largest flat speed and the largest survived push, QP and PD side by side",
    )  # fmt: skip
    p.add_argument("--max-speed", type=float, default=2.0, help="upper end of the speed bisection")
    p.add_argument("--max-push", type=float, default=800.0, help="upper end of the push bisection, N")
    p.add_argument("--steps", type=int, default=3, help="halvings per bisection (after both ends)")
    p.add_argument("--out", metavar="DIR", help="also write report.txt/.json, cop.png, tilt.png")
    p.set_defaults(func=_cmd_simulate)


def _parse_params(pairs: list[str]) -> dict[str, object]:
    """``key=value`` pairs; values parsed as Python literals when they are (``3``, ``0.5``,
    ``(0.03, 0.03)``, ``True``), as floats when Python reads them so (``nan``, ``inf``),
    else strings. Whether a value fits its parameter is checked by ``problems.build``."""
    import ast

    params: dict[str, object] = {}
    for pair in pairs:
        key, sep, text = pair.partition("=")
        if not sep or not key.strip():
            raise UserError(f"parameter {pair!r} is not key=value")
        try:
            params[key.strip()] = ast.literal_eval(text)
        except (ValueError, SyntaxError, TypeError, MemoryError, RecursionError):
            try:
                params[key.strip()] = float(text)
            except ValueError:
                params[key.strip()] = text
    return params


def _cmd_problems(args: argparse.Namespace) -> int:
    import re
    import shutil
    import textwrap

    import problems

    width = max(80, shutil.get_terminal_size((110, 24)).columns)
    for name in problems.available():
        doc = (problems.get(name).__doc__ or "").strip().splitlines()[0]
        marker = ", the default" if name == problems.DEFAULT else ""
        print(f"{name} (robot {problems.robot(name)}{marker}): {doc}")
        described = problems.describe(name)
        header = ("parameter", "type", "default", "unit")
        rows = [(p.name, p.type, repr(p.default), p.unit, p.meaning) for p in described]
        widths = [max(len(row[i]) for row in [header, *rows]) for i in range(len(header))]
        indent = 4 + sum(widths) + 2 * len(header)
        print("    " + "  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)) + "  meaning")
        for *cells, meaning in rows:
            meaning = re.sub(r":\w+:`~?([^`]+)`", r"\1", meaning).replace("``", "")
            lines = textwrap.wrap(meaning, max(30, width - indent)) or [""]
            row = "  ".join(cell.ljust(w) for cell, w in zip(cells, widths, strict=True))
            print(f"    {row}  {lines[0]}")
            for line in lines[1:]:
                print(" " * indent + line)
    print("units: - for numbers without one, counts and names; set a parameter with "
          "`planner solve PROBLEM -p NAME=VALUE`")
    return 0


def _add_problems(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("problems", help="list the problem catalogue and parameters")
    p.set_defaults(func=_cmd_problems)


def _isatty(stream: IO[str]) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):
        return False


class _Stages:
    """One line per stage of a solve, with its time, flushed at once.

    On a terminal the stage under way shows as ``doing ...`` until its line replaces it.
    """

    def __init__(self, stream: IO[str]) -> None:
        self.stream = stream
        self.tty = _isatty(stream)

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


class _Progress:
    """Ipopt's progress (``planner solve -q``): iteration, objective, primal and dual
    infeasibility and elapsed time on one line, redrawn in place on a terminal; elsewhere
    a plain line at most every ``interval`` seconds, and the last iteration's at the end."""

    def __init__(self, stream: IO[str], interval: float = 1.0) -> None:
        self.stream = stream
        self.tty = _isatty(stream)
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


def _ipopt_options(args: argparse.Namespace, params: dict[str, object]) -> dict[str, object]:
    """Ipopt options of ``planner solve``: ``-p ipopt.NAME=V`` (taken out of ``params``),
    ``--max-iter`` (``max_iter``) and ``--time-limit`` (``max_wall_time``, s)."""
    ipopt = {key[len(IPOPT_PREFIX):]: params.pop(key) for key in list(params) if key.startswith(IPOPT_PREFIX)}
    for flag, option, value in (("--max-iter", "max_iter", args.max_iter),
                                ("--time-limit", "max_wall_time", args.time_limit)):
        if value is None:
            continue
        if option in ipopt:
            raise ProblemError(f"{flag} and -p {IPOPT_PREFIX}{option} both given", name=flag, value=value)
        ipopt[option] = value
    if "" in ipopt:
        raise ProblemError(f"-p {IPOPT_PREFIX}=...: no Ipopt option name after '{IPOPT_PREFIX}'",
                           name=IPOPT_PREFIX)
    return ipopt


def _save_result(solution: Solution, out: Path) -> tuple[Path, OSError | None]:
    """Save to ``out``; if that fails (the path changed during the solve, a full disk), save
    to the temporary directory or, failing that, the working directory: a solve is never lost.
    Returns the path written and the error that prevented writing ``out`` (``None``)."""
    try:
        return solution.save(out), None
    except OSError as exc:
        error = exc
    name = f"planner-{solution.problem or 'solution'}-{time.strftime('%Y%m%d-%H%M%S')}.npz"
    import tempfile

    for directory in (Path(tempfile.gettempdir()), Path.cwd()):
        with contextlib.suppress(OSError):
            return solution.save(directory / name), error
    raise OutputError(f"cannot write the result to --out {out} ({error}) nor to a fallback {name} in "
                      f"{tempfile.gettempdir()} or {Path.cwd()}", name="--out", value=str(out)) from error


def _cmd_solve(args: argparse.Namespace) -> int:
    out = Path(args.out if args.out is not None else f"results/{args.problem}.npz")
    if out.suffix != ".npz":
        raise OutputError(f"--out {out}: a result file name ends in .npz", name="--out", value=str(out))
    check_writable(out, "file", option="--out")
    params = _parse_params(args.param)
    ipopt = _ipopt_options(args, params)
    if args.scheme:
        params["scheme"] = args.scheme
    if args.dynamics:
        params["dynamics"] = args.dynamics
    given = "".join(f" -p {key}={value!r}" for key, value in {**params, **{
        IPOPT_PREFIX + key: value for key, value in ipopt.items()}}.items())
    stages = _Stages(sys.stdout)
    stages.say(f"planner solve {args.problem}{given} -> {out}")

    with stages.running("loading the robot"):
        import problems
        import robots
        from planner.solver import IpoptSolver, check_options

        check_options(ipopt)
        # a problem with a ``robot`` parameter (talos_walk) loads the one asked for
        takes_robot = "robot" in problems.parameters(args.problem)
        name = params["robot"] if takes_robot and "robot" in params else problems.robot(args.problem)
        start = time.perf_counter()
        robot = robots.load(name)
        robot_time = time.perf_counter() - start
    stages.done("robot loaded", robot_time, f"{name}: nq {robot.nq}, nv {robot.nv}, {robot.mass:.2f} kg")

    with stages.running("building the problem"):
        start = time.perf_counter()
        problem = problems.build(args.problem, **params)
        problem_time = time.perf_counter() - start
    intervals = sum(phase.intervals for phase in problem.phases)
    stages.done("problem built", problem_time,
                f"{len(problem.phases)} phases, {intervals} intervals, {len(problem.keyframes)} keyframes, "
                f"{problem.dynamics} dynamics, {problem.scheme}")

    with stages.running("transcribing the NLP"):
        from planner.api import transcribe

        nlp = transcribe(problem)
    from planner.solver import free_variables

    stages.done("NLP transcribed", nlp.transcription_time,
                f"variables: {nlp.x.shape[0]} ({free_variables(nlp)} free), constraints: {nlp.g.shape[0]}")

    progress = _Progress(sys.stdout) if args.quiet else None
    with stages.running("creating the solver"):
        solver = IpoptSolver(nlp, verbose=not args.quiet, on_iteration=progress, **ipopt)
    bounds = [f"{key} {ipopt[key]}" for key in ("max_iter", "max_wall_time") if key in ipopt]
    stages.done("solver created", solver.creation_time, ", ".join(["Ipopt", *bounds]))

    solution = solver.solve(timings={"robot_time": robot_time, "problem_time": problem_time})
    if progress:
        progress.close()
    stats = solution.stats
    print(f"status: {stats['status']} ({'success' if solution.success else 'FAILED'})")
    print(f"iterations: {stats['iterations']}  objective: {stats['objective']:.6g}  "
          f"variables: {stats['n_variables']} ({stats['n_free_variables']} free)  "
          f"constraints: {stats['n_constraints']}")
    print(f"robot time: {stats['robot_time']:.2f} s (apart)  build time: {stats['build_time']:.2f} s "
          f"(transcription {stats['transcription_time']:.2f} s + solver creation "
          f"{stats['solver_creation_time']:.2f} s)  solve time: {stats['solve_time']:.2f} s")
    print(f"duration: {solution.duration:.3f} s  phases: "
          + ", ".join(f"{d:.3f}" for d in solution.phase_durations))
    if not solution.success:
        print(f"worst violated constraint: {stats['worst_violation']} ({stats['max_violation']:.2e})")
    from planner.api import verify
    from planner.contact import cone_from_spec
    from planner.stance_report import stance_stability

    for contact, spec in solution.cones.items():
        margins = cone_from_spec(spec).margins(solution.wrenches[contact][solution.loaded(contact)])
        print(f"smallest CWC margin of {contact}: {margins.min():.4g} (N or N m)")
    report = verify(solution, robot)
    print(report)
    print(stance_stability(solution, robot))
    path, error = _save_result(solution, out)
    if error is not None:
        print(f"planner solve: error: cannot write --out {out} ({error}); the result is saved in {path}",
              file=sys.stderr)
        return 2
    print(f"saved {path}")
    if args.view:
        from planner.viz.meshcat_viewer import show

        print(f"meshcat: {show(solution)}")
        _wait_for_interrupt()
    return 0 if solution.success and report.ok else 1


def _wait_for_interrupt() -> None:
    """Keep the meshcat server alive until Ctrl-C or SIGTERM (both run the exit handlers)."""
    import signal
    import time

    print("serving the meshcat viewer; Ctrl-C to quit", flush=True)
    signal.signal(signal.SIGTERM, signal.default_int_handler)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass


def _cmd_preview(args: argparse.Namespace) -> int:
    if args.html:
        check_writable(args.html, "file", option="--html")
    import problems
    from planner.api import initial_guess
    from planner.viz import draw_preview, preview, recording_visualizer, save_html

    problem = problems.build(args.problem, **_parse_params(args.param))
    t, q, keyframes = initial_guess(problem)
    print(f"{args.problem}: {len(keyframes)} keyframe postures, initial guess over {t[-1]:.2f} s")
    if args.html:
        path = save_html(draw_preview(recording_visualizer(), problem.robot, keyframes, t, q), args.html)
        print(f"wrote {path}")
        return 0
    print(f"meshcat: {preview(problem.robot, keyframes, t, q)}")
    _wait_for_interrupt()
    return 0


def _add_preview(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("preview", help="show a problem's keyframes and initial guess before solving")
    p.add_argument("problem", nargs="?", default="talos_step",
                   help="catalogued problem (see `planner problems`)")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a build() parameter, e.g. knots=4 (repeatable; see `planner problems`)")
    p.add_argument("--html", metavar="OUT", help="write a self-contained HTML file instead of serving")
    p.set_defaults(func=_cmd_preview)


def _add_solve(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve", help="solve a catalogued problem and save the result",
        description="Prints one line per stage with its time (robot loaded, problem built, NLP "
        "transcribed, solver created), Ipopt's iterations, then a summary; build time = transcription "
        "+ solver creation, robot loading apart. Exit status: 0 solved and verified, 1 not, 2 error.",
    )
    p.add_argument("problem", nargs="?", default="talos_step",
                   help="catalogued problem (see `planner problems`)")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a build() parameter, e.g. knots=4 (see `planner problems`), or an Ipopt option "
                   "written ipopt.NAME=VALUE, e.g. ipopt.tol=1e-8 (repeatable)")
    p.add_argument("--scheme", choices=["trapezoidal", "hermite-simpson"],
                   help="collocation scheme (default: the problem's)")
    p.add_argument("--dynamics", choices=["centroidal", "full"], help="dynamics (default: the problem's)")
    p.add_argument("--max-iter", type=_positive(int), metavar="N",
                   help="stop Ipopt after N iterations (Ipopt's max_iter; default: 500)")
    p.add_argument("--time-limit", type=_positive(float), metavar="SECONDS",
                   help="stop Ipopt after SECONDS of wall time (Ipopt's max_wall_time; default: none)")
    p.add_argument("--out", metavar="FILE.npz", help="result file (default: results/PROBLEM.npz)")
    p.add_argument("--view", action="store_true", help="play the result in meshcat")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="one progress line (iteration, infeasibilities) instead of Ipopt's iteration table")
    p.set_defaults(func=_cmd_solve)


def _cmd_live(args: argparse.Namespace) -> int:
    from planner.live.server import HEARTBEAT_S, serve
    from planner.live.session import Session

    params = _parse_params(args.param)
    print(f"planner live {args.problem}: starting the meshcat viewer and the solver ...", flush=True)
    session = Session(args.problem, params)

    def announce(url: str) -> None:
        print(f"planner live {args.problem}: open {url}  (Ctrl-C to stop)", flush=True)

    serve(session, args.port, args.heartbeat or HEARTBEAT_S, announce)
    return 0


def _add_live(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "live", help="interactive planning page: edit parameters and keyframes, re-solve warm-started",
        description="Serves one page on 127.0.0.1 (the meshcat view beside controls generated from the "
        "problem: its build() parameters, keyframe targets, Ipopt options). A change re-solves from the "
        "previous solution when the NLP layout allows; the page keeps a history to overlay and save. "
        "Stops on Ctrl-C or when the page has been closed for --heartbeat seconds.",
    )
    p.add_argument("problem", nargs="?", default="talos_step",
                   help="catalogued problem (see `planner problems`)")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a build() parameter to start from, e.g. knots=4 (repeatable)")
    p.add_argument("--port", type=int, default=0, help="port on 127.0.0.1, 0 for a free one")
    p.add_argument("--heartbeat", type=_positive(float), metavar="SECONDS",
                   help="stop once the page has sent no heartbeat for SECONDS (default: 30)")
    p.set_defaults(func=_cmd_live)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from planner.sweep import make_spec, run_sweep

    spec = make_spec(
        args.problem,
        grid=args.grid,
        random=args.random,
        samples=args.samples,
        seed=args.seed,
        fixed=_parse_params(args.param),
        ipopt=_parse_params(args.ipopt),
    )
    out = args.out or f"results/sweep-{args.problem}"
    report = run_sweep(
        spec, out, workers=args.workers, scheduler=args.scheduler, timeout=args.timeout,
        retry_failed=args.retry_failed, repair=args.repair, wait=args.wait,
    )
    print(report.summary())
    print(f"results: {report.directory / 'results.csv'}")
    return 0 if report.ok else 1


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="solve a problem over a grid / random samples of parameters (resumable)",
        description="Grid: NAME=v1,v2,... or NAME=start:stop:count; random: NAME=low:high. NAME is a "
        "build() parameter (see `planner problems`) or an Ipopt option written ipopt.NAME. Finished "
        "cases in --out are skipped; Ctrl-C keeps every finished case. One sweep at a time per --out "
        "(a lock); a corrupt store is refused, naming the file and row (see --repair).",
    )
    p.add_argument("problem", help="catalogued problem (see `planner problems`)")
    p.add_argument("--grid", action="append", default=[], metavar="NAME=VALUES",
                   help="a grid axis (repeatable)")
    p.add_argument("--random", action="append", default=[], metavar="NAME=LOW:HIGH",
                   help="a uniformly sampled parameter (repeatable; needs --samples)")
    p.add_argument("--samples", type=int, default=0, help="number of random draws")
    p.add_argument("--seed", type=int, default=0, help="seed of the random draws")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a fixed build() parameter (repeatable)")
    p.add_argument("--ipopt", action="append", default=[], metavar="KEY=VALUE",
                   help="a fixed Ipopt option, e.g. max_iter=200 (repeatable)")
    p.add_argument("--workers", type=int,
                   help="cases run at once here, each in its own process (default: CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on Dask: tcp://host:8786, or local:N for a local cluster of N workers")
    p.add_argument("--timeout", type=float, metavar="SECONDS", help="wall-time limit of one case")
    p.add_argument("--out", metavar="DIR", help="sweep directory (default: results/sweep-PROBLEM)")
    p.add_argument("--retry-failed", action="store_true", help="run again the cases that failed")
    p.add_argument("--repair", action="store_true",
                   help="drop the corrupt rows of --out's results.csv (named; their cases run again) "
                   "and rebuild a corrupt manifest, instead of refusing")
    p.add_argument("--wait", action="store_true",
                   help="if another sweep runs in --out, wait for it to end instead of refusing")
    p.set_defaults(func=_cmd_sweep)


def _cmd_sweep_plot(args: argparse.Namespace) -> int:
    from planner.sweep.plots import plot_sweep

    for path in plot_sweep(args.directory, metric=args.metric, x=args.x, y=args.y, out=args.out):
        print(path)
    return 0


def _add_sweep_plot(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("sweep-plot", help="plot a sweep's metric over one parameter or two (PNG, PDF)")
    p.add_argument("directory", help="sweep directory written by `planner sweep`")
    p.add_argument("--metric", default="objective",
                   help="a results.csv column: objective, success, iterations, solve_time, "
                   "total_duration, margin_left_foot, ...")
    p.add_argument("--x", help="parameter on the x axis (default: the swept one)")
    p.add_argument("--y", help="second parameter: a heatmap")
    p.add_argument("--out", metavar="DIR", help="output directory (default: DIR/plots)")
    p.set_defaults(func=_cmd_sweep_plot)


COMMANDS: list[Callable[[argparse._SubParsersAction], None]] = [
    _add_robots,
    _add_problems,
    _add_solve,
    _add_preview,
    _add_live,
    _add_view,
    _add_plot,
    _add_simulate,
    _add_verify,
    _add_sweep,
    _add_sweep_plot,
]


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="planner", description="Whole-body motion planning with the Contact Wrench Cone")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for add in COMMANDS:
        add(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except (PlannerError, UserError) as exc:
        print(f"planner {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except (FileNotFoundError, PermissionError, IsADirectoryError, NotADirectoryError) as exc:
        where = f": {exc.filename}" if exc.filename else ""
        print(f"planner {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"planner {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `planner problems | head`: the reader left; say nothing more
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 1


if __name__ == "__main__":
    sys.exit(main())
