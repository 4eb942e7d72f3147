"""Command line: ``planner robots | problems | solve | view | plot | export | ...``.

Each subcommand is registered by a ``_add_<name>`` function that declares its
arguments and points ``func`` at the code that runs it; heavy imports happen
inside the commands so that ``planner --help`` stays fast. The solve itself is
:mod:`planner.pipeline`'s, what is printed :mod:`planner.terminal`'s. A problem is a
catalogue name or the path of a script with ``build(**params) -> Problem``
(:func:`problems.load_module`). Help texts show every
default. Output paths are checked before any work (:func:`planner.files.check_writable`).

Errors: :class:`planner.errors.PlannerError` (a user's mistake, named), :class:`planner.arguments.UserError`
(a malformed command-line value) and the OS's refusals on the user's paths (missing file,
permission, directory) print ``planner CMD: error: ...`` and exit with status 2; anything
else is a bug and shows its traceback. A failed solve or check exits with status 1.
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

from planner.arguments import (
    IPOPT_PREFIX,
    SCRIPT,
    Parser,
    RawHelpFormatter,
    UserError,
    parse_params,
    positive,
)
from planner.errors import OutputError, PlannerError, ProblemError
from planner.files import check_writable
from planner.terminal import Stages, parameter_table, robots_table


def _cmd_robots(args: argparse.Namespace) -> int:
    import robots

    print(robots_table([(robots.load(name), robots.SPECS[name].description) for name in robots.available()]))
    return 0


def _add_robots(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("robots", help="list the robot catalogue")
    p.set_defaults(func=_cmd_robots)


def _cmd_view(args: argparse.Namespace) -> int:
    if args.html and args.video:
        raise UserError("--html and --video: give one (a page or a video)")
    if args.html:
        check_writable(args.html, "file", option="--html")
    video = _video_path(args) if args.video else None
    from planner.solution import Solution

    solution = Solution.load(args.result)
    if video is not None:
        import robots
        from planner.sim.simulate import scene
        from planner.sim.video import render_plan

        robot = robots.load_for(solution.robot, solution.robot_source)
        frames = render_plan(scene(solution, robot), solution, video, args.fps, *_video_size(args))
        print(f"wrote {video}: {frames} frames at {args.fps:g} fps ({solution.duration:.3f} s planned)")
        return 0
    from planner import viz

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
    p = sub.add_parser("view", help="play a result in meshcat (or write it as one HTML file or a video)")
    p.add_argument("result", help="solution file (.npz) written by `planner solve`")
    p.add_argument("--html", metavar="OUT", help="write a self-contained HTML file and exit")
    p.add_argument("--no-browser", action="store_true", help="only print the viewer's URL")
    p.add_argument("--video", metavar="FILE",
                   help="render the planned motion (MuJoCo, offscreen, kinematic) as .mp4 or .gif and exit")
    _add_video_options(p)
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
    from planner.sim.report import report_table
    from planner.sim.simulate import (
        check_speed,
        robustness,
        robustness_table,
        save_results,
        simulate,
        walk_reports,
    )
    from planner.sim.walk_report import walk_table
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
    videos = _videos(args, speeds)
    solution = Solution.load(args.result)
    if args.robustness:
        controllers = ["qp", "pd"]
        print(f"robustness of {args.result}: speed bisection over [1, {args.max_speed:g}],")
        print(f"push bisection over [0, {args.max_push:g}] N (0.1 s on the pelvis at mid-motion, 1.0x)")
        rows = robustness(solution, controllers, speeds=(1.0, args.max_speed), pushes=(0.0, args.max_push),
                          steps=args.steps, push_direction=args.push_direction)  # fmt: skip
        print(robustness_table(rows))
        return 0
    import robots
    from planner.sim.simulate import scene

    robot = robots.load_for(solution.robot, solution.robot_source)
    sim = scene(solution, robot)
    results = simulate(solution, speeds, controller=args.controller, push=args.push,
                       push_direction=args.push_direction, robot=robot, sim=sim)  # fmt: skip
    print(f"controller: {args.controller}" + (f", push {args.push:g} N" if args.push else ""))
    print(report_table([result.report for result in results]))
    walks = walk_reports(results, solution)
    if walks is not None:
        print()
        print(walk_table(walks))
    if args.out:
        for path in save_results(results, solution, args.out):
            print(path)
    if videos:
        from planner.sim.video import render_video

        for result, path in zip(results, videos, strict=True):
            frames = render_video(sim, result, path, args.fps, *videos[path])
            print(f"wrote {path}: {frames} frames at {args.fps:g} fps ({result.speed:g}x)")
    return 0


def _videos(args: argparse.Namespace, speeds: list[float]) -> dict[Path, tuple[int, int]]:
    """``{video path: (width, height)}`` of ``planner simulate --video``, one per speed (the speed
    in the name when there are several), checked before any simulation."""
    if not args.video:
        return {}
    if args.robustness:
        raise UserError("--video renders replays; --robustness runs many (give --speed instead)")
    path, size = _video_path(args, writable=False), _video_size(args)
    paths = [path] if len(speeds) == 1 else [path.with_name(f"{path.stem}_{k:g}x{path.suffix}")
                                             for k in speeds]  # fmt: skip
    return {check_writable(p, "file", option="--video"): size for p in paths}


def _video_size(args: argparse.Namespace) -> tuple[int, int]:
    from planner.sim.video import parse_size

    return parse_size(args.size)


def _video_path(args: argparse.Namespace, writable: bool = True) -> Path:
    """``--video`` checked with ``--fps`` and ``--size`` (:func:`planner.sim.video.check_video`)
    and, if ``writable``, as a file that can be written."""
    from planner.sim.video import check_video

    path = check_video(args.video, args.fps, *_video_size(args))
    return check_writable(path, "file", option="--video") if writable else path


def _add_video_options(p: argparse.ArgumentParser) -> None:
    p.add_argument("--fps", type=positive(float), default=30.0, help="frames per second of --video")
    p.add_argument("--size", default="640x480", metavar="WxH", help="frame size of --video, pixels")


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
    p.add_argument("--video", metavar="FILE",
                   help="render each replay (MuJoCo, offscreen) with the plan as a ghost: .mp4 or .gif; "
                   "several speeds: FILE_<speed>x.mp4")  # fmt: skip
    _add_video_options(p)
    p.set_defaults(func=_cmd_simulate)


def _cmd_export(args: argparse.Namespace) -> int:
    from planner.export import default_path, export, format_named

    chosen = format_named(args.format)
    chosen.check()
    out = check_writable(args.out or default_path(args.result, args.format), "file", option="--out")
    from planner.solution import Solution

    samples = export(Solution.load(args.result), out, args.format, args.rate)
    print(f"wrote {out}: {args.format}, {len(samples.t)} samples at {args.rate:g} Hz "
          f"({samples.t[-1] - samples.t[0]:.3f} s), tau {samples.header['tau']}")
    return 0


def _add_export(sub: argparse._SubParsersAction) -> None:
    import textwrap

    from planner.export import FORMATS

    formats = "\n".join(
        textwrap.fill(f"{fmt.holds} [{fmt.suffix}{f', extra {fmt.extra}' if fmt.extra else ''}]", 100,
                      initial_indent=f"  {name:<17} ", subsequent_indent=" " * 20)
        for name, fmt in FORMATS.items()
    )
    p = sub.add_parser(
        "export", help="write a result at a control rate for controllers, data tools and log viewers",
        formatter_class=RawHelpFormatter,
        description="Samples the motion at --rate Hz on the scheme's interpolant (t0 + k / rate up to the\n"
        "end) and writes time, q, v, a, tau (planned with full dynamics, else inverse dynamics with the\n"
        "contact wrenches), each contact's wrench in its sole frame and in world axes, CoP, CoM,\n"
        "centroidal momentum and its rate, and the contact states, with joint names and units.\n"
        "See docs/export.md.",
        epilog=f"formats (what each file holds [default suffix, the extra it needs]):\n{formats}",
    )  # fmt: skip
    p.add_argument("result", help="solution file (.npz) written by `planner solve`")
    p.add_argument("--format", choices=list(FORMATS), default="csv", help="file format (see below)")
    p.add_argument("--rate", type=positive(float), default=100.0, metavar="HZ", help="sample rate, Hz")
    p.add_argument("--out", metavar="PATH",
                   help="output file (default: RESULT with the format's suffix; joint_trajectory: "
                   "YAML if it ends in .yaml or .yml)")  # fmt: skip
    p.set_defaults(func=_cmd_export)


def _cmd_problems(args: argparse.Namespace) -> int:
    import shutil

    import problems

    width = max(80, shutil.get_terminal_size((110, 24)).columns)
    for name in [args.problem] if args.problem else problems.available():
        doc = (problems.get(name).__doc__ or "").strip().splitlines()
        marker = ", the default" if name == problems.DEFAULT else ""
        robot = problems.robot(name) or "chosen by build()"
        print(f"{name} (robot {robot}{marker}): {doc[0] if doc else ''}")
        print(parameter_table(problems.describe(name), width))
    print("units: - for numbers without one, counts and names; set a parameter with "
          "`planner solve PROBLEM -p NAME=VALUE`")
    return 0


def _add_problems(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("problems", help="list the catalogue (or one problem or script) and the parameters")
    p.add_argument("problem", nargs="?",
                   help=f"one catalogued problem, or a script {SCRIPT} (default: the whole catalogue)")
    p.set_defaults(func=_cmd_problems)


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


def _cmd_solve(args: argparse.Namespace) -> int:
    out = Path(args.out) if args.out is not None else None
    if out is not None and out.suffix != ".npz":
        raise OutputError(f"--out {out}: a result file name ends in .npz", name="--out", value=str(out))
    if out is not None:
        check_writable(out, "file", option="--out")
    params = parse_params(args.param)
    ipopt = _ipopt_options(args, params)
    if args.scheme:
        params["scheme"] = args.scheme
    if args.dynamics:
        params["dynamics"] = args.dynamics
    from planner.pipeline import default_out, solve_problem

    if out is None:
        out = check_writable(default_out(args.problem), "file", option="--out")
    given = "".join(f" -p {key}={value!r}" for key, value in {**params, **{
        IPOPT_PREFIX + key: value for key, value in ipopt.items()}}.items())
    stages = Stages(sys.stdout)
    stages.say(f"planner solve {args.problem}{given} -> {out}")
    outcome = solve_problem(args.problem, params, ipopt, out, stages, quiet=args.quiet, stance=args.stance,
                            between=not args.no_between)  # fmt: skip
    if outcome.error is not None:
        print(f"planner solve: error: cannot write --out {out} ({outcome.error}); the result is saved in "
              f"{outcome.path}", file=sys.stderr)
        return 2
    print(f"saved {outcome.path}")
    if args.view:
        from planner.viz.meshcat_viewer import show

        print(f"meshcat: {show(outcome.solution)}")
        _wait_for_interrupt()
    return 0 if outcome.ok else 1


def _wait_for_interrupt() -> None:
    """Keep the meshcat server alive until Ctrl-C or SIGTERM (both run the exit handlers)."""
    import signal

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

    problem = problems.build(args.problem, **parse_params(args.param))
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
                   help=f"catalogued problem (see `planner problems`) or a script {SCRIPT}")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a build() parameter, e.g. knots=4 (repeatable; see `planner problems`)")
    p.add_argument("--html", metavar="OUT", help="write a self-contained HTML file instead of serving")
    p.set_defaults(func=_cmd_preview)


def _add_solve(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "solve", help="solve a catalogued problem or your script's and save the result",
        description="Prints one line per stage with its time (robot loaded, problem built, NLP "
        "transcribed, solver created), Ipopt's iterations, then a summary; build time = transcription "
        "+ solver creation, robot loading apart. Exit status: 0 solved and verified, 1 not, 2 error.",
    )
    p.add_argument("problem", nargs="?", default="talos_step",
                   help=f"catalogued problem (see `planner problems`) or a script {SCRIPT}")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a build() parameter, e.g. knots=4 (see `planner problems`), or an Ipopt option "
                   "written ipopt.NAME=VALUE, e.g. ipopt.tol=1e-8 (repeatable)")
    p.add_argument("--scheme", choices=["trapezoidal", "hermite-simpson"],
                   help="collocation scheme (default: the problem's)")
    p.add_argument("--dynamics", choices=["centroidal", "full"], help="dynamics (default: the problem's)")
    p.add_argument("--max-iter", type=positive(int), metavar="N",
                   help="stop Ipopt after N iterations (Ipopt's max_iter; default: 500)")
    p.add_argument("--time-limit", type=positive(float), metavar="SECONDS",
                   help="stop Ipopt after SECONDS of wall time (Ipopt's max_wall_time; default: none)")
    p.add_argument("--no-between", action="store_true",
                   help="without the rows keeping the joint limits, torque limits, cones and lift-off and "
                   "touch-down clearance between the points (faster; they then hold at the points only)")
    p.add_argument("--out", metavar="FILE.npz",
                   help="result file (default: results/PROBLEM.npz; a script: its file name without .py)")
    p.add_argument("--view", action="store_true", help="play the result in meshcat")
    p.add_argument("--stance", action="store_true",
                   help="also print the stance report (GIWC margins and static CoM regions; "
                   "`planner verify` prints it too): about a second more")
    p.add_argument("-q", "--quiet", action="store_true",
                   help="one progress line (iteration, infeasibilities) instead of Ipopt's iteration table")
    p.set_defaults(func=_cmd_solve)


def _cmd_live(args: argparse.Namespace) -> int:
    from planner.live.server import HEARTBEAT_S, check_port, serve
    from planner.live.session import Session

    check_port(args.port)
    params = parse_params(args.param)
    print(f"planner live {args.problem}: starting the meshcat viewer and the solver ...", flush=True)
    session = Session(args.problem, params, save_dir=args.save_dir)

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
    p.add_argument("--save-dir", metavar="DIR",
                   help="where the page's relative save paths go (default: planner.live.session.SAVE_DIR "
                   "under the working directory; the page shows it)")
    p.add_argument("--heartbeat", type=positive(float), metavar="SECONDS",
                   help="stop once the page has sent no heartbeat for SECONDS (default: 30)")
    p.set_defaults(func=_cmd_live)


def _cmd_sweep(args: argparse.Namespace) -> int:
    from planner.sweep import make_spec, run_sweep
    from planner.sweep.spec import MAX_CASES

    spec = make_spec(
        args.problem,
        grid=args.grid,
        random=args.random,
        samples=args.samples,
        seed=args.seed,
        fixed=parse_params(args.param),
        ipopt=parse_params(args.ipopt),
        max_cases=MAX_CASES if args.max_cases is None else args.max_cases,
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
    p.add_argument("--seed", type=int, default=0, help="seed of the random draws (>= 0)")
    p.add_argument("--max-cases", type=int, metavar="N",
                   help="refuse a sweep of more than N cases, before any is made "
                   "(default: planner.sweep.spec.MAX_CASES)")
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


def _cmd_cache(args: argparse.Namespace) -> int:
    from planner import cache_admin

    if args.action == "list":
        print(cache_admin.report())
    elif args.action == "clear":
        both = not (args.blocks or args.robots)
        files, freed = cache_admin.clear(blocks=both or args.blocks, robots=both or args.robots)
        print(f"planner cache clear: {files} file(s) deleted, {freed / 2**20:.1f} MB freed")
    else:
        def said(done: int, total: int, name: str, seconds: float) -> None:
            print(f"  compiled {done}/{total}: {name} ({seconds:.1f} s)", flush=True)

        from planner import codegen

        if not codegen.available():  # its note says why (PLANNER_COMPILE=0 says nothing)
            print("planner cache warm: compiling is off: the derivatives stay interpreted")
            return 0
        names = args.problems
        print(f"planner cache warm: transcribing {', '.join(names)}" if names else
              "planner cache warm: compiling the queue", flush=True)  # fmt: skip
        compiled, seconds = cache_admin.warm(names, parse_params(args.param), on_block=said)
        print(f"planner cache warm: {compiled} block(s) compiled in {seconds:.1f} s")
    return 0


def _add_cache(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "cache", help="list, prepare (warm) or clear the caches of compiled derivatives and robots",
        description="list: every entry with its size and last use, what is queued and compiling; "
        "warm [PROBLEM ...]: transcribe the problems and compile their derivative blocks now, in the "
        "foreground (no PROBLEM: compile the queue); clear: delete the entries (--blocks or --robots alone).",
    )
    p.add_argument("action", nargs="?", choices=["list", "warm", "clear"], default="list",
                   help="what to do (default: list)")
    p.add_argument("problems", nargs="*", metavar="PROBLEM",
                   help=f"with warm: catalogued problems or scripts {SCRIPT}")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="with warm: a build() parameter for every PROBLEM, e.g. robot=talos_legs")
    p.add_argument("--blocks", action="store_true", help="with clear: the compiled derivatives only")
    p.add_argument("--robots", action="store_true", help="with clear: the built robots only")
    p.set_defaults(func=_cmd_cache)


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
    _add_export,
    _add_sweep,
    _add_sweep_plot,
    _add_cache,
]


def build_parser() -> argparse.ArgumentParser:
    parser = Parser(prog="planner", description="Whole-body motion planning with the Contact Wrench Cone")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    for add in COMMANDS:
        add(sub)
    return parser


def finish_compiler() -> None:
    """End the compiler this command started (:func:`planner.compiler.finish`), saying on
    stderr when it waits for it and what it leaves queued."""
    if "planner.compiler" not in sys.modules:
        return
    from planner import compiler
    from planner.terminal import compile_left, compile_waiting

    def waiting(blocks: int, seconds: float) -> None:
        print(compile_waiting(blocks, seconds), file=sys.stderr, flush=True)

    finished = compiler.finish(on_wait=waiting)
    if finished.started and finished.left:
        print(compile_left(finished.left, finished.left_seconds), file=sys.stderr, flush=True)


def main(argv: Sequence[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        try:
            return int(args.func(args) or 0)
        finally:
            finish_compiler()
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
