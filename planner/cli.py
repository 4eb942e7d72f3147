"""Command line: ``planner robots | problems | solve | view | plot | ...``.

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
    from planner import viz
    from planner.trajectory import Solution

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
    from pathlib import Path

    from planner.trajectory import Solution
    from planner.viz import save_plots

    solution = Solution.load(args.result)
    result = Path(args.result)
    out = Path(args.out) if args.out else result.with_name(f"{result.stem}_plots")
    for path in save_plots(solution, out):
        print(path)
    return 0


def _add_plot(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("plot", help="plot a result's CWC use, torques and momentum (PNG, PDF)")
    p.add_argument("result", help="solution file (.npz) written by `planner solve`")
    p.add_argument("--out", metavar="DIR", help="output directory (default: RESULT_plots/)")
    p.set_defaults(func=_cmd_plot)


def _cmd_verify(args: argparse.Namespace) -> int:
    from planner.timescaling import saturation, time_scaling
    from planner.trajectory import Solution

    try:
        factors = [float(k) for k in (args.time_scaling or "").split(",") if k.strip()]
    except ValueError as exc:
        message = f"--time-scaling takes comma-separated numbers, got {args.time_scaling!r}"
        raise UserError(message) from exc
    solution = Solution.load(args.result)
    report = solution.verify()
    print(report)
    print(saturation(solution))
    if factors:
        print(time_scaling(solution, factors, args.samples))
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
    from planner.simulate import save_results, simulate
    from planner.trajectory import Solution

    try:
        speeds = [float(s) for s in args.speed.split(",") if s.strip()]
    except ValueError as exc:
        raise UserError(f"--speed takes comma-separated numbers, got {args.speed!r}") from exc
    if not speeds or min(speeds) <= 0:
        raise UserError(f"--speed needs positive factors, got {args.speed!r}")
    solution = Solution.load(args.result)
    results = simulate(solution, speeds)
    print(report_table([result.report for result in results]))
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
    p.add_argument("--out", metavar="DIR", help="also write report.txt/.json, cop.png, tilt.png")
    p.set_defaults(func=_cmd_simulate)


def _parse_params(pairs: list[str]) -> dict[str, object]:
    """``key=value`` pairs; values parsed as Python literals when they are, else strings."""
    import ast

    params: dict[str, object] = {}
    for pair in pairs:
        if "=" not in pair:
            raise UserError(f"parameter {pair!r} is not key=value")
        key, text = pair.split("=", 1)
        try:
            params[key] = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            params[key] = text
    return params


def _cmd_problems(args: argparse.Namespace) -> int:
    import problems

    for name in problems.available():
        doc = (problems.get(name).__doc__ or "").strip().splitlines()[0]
        marker = " (default)" if name == problems.DEFAULT else ""
        print(f"{name}{marker}: {doc}")
        for key, value in problems.parameters(name).items():
            print(f"    {key} = {value!r}")
    return 0


def _add_problems(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("problems", help="list the problem catalogue and parameters")
    p.set_defaults(func=_cmd_problems)


def _cmd_solve(args: argparse.Namespace) -> int:
    import problems

    params = _parse_params(args.param)
    if args.scheme:
        params["scheme"] = args.scheme
    if args.dynamics:
        params["dynamics"] = args.dynamics
    problem = problems.build(args.problem, **params)
    solution = problem.solve(verbose=not args.quiet)
    stats = solution.stats
    print(f"status: {stats['status']} ({'success' if solution.success else 'FAILED'})")
    print(f"iterations: {stats['iterations']}  solve time: {stats['solve_time']:.2f} s  "
          f"build time: {stats['build_time']:.2f} s  objective: {stats['objective']:.6g}")
    print(f"duration: {solution.duration:.3f} s  phases: "
          + ", ".join(f"{d:.3f}" for d in solution.phase_durations))
    if not solution.success:
        print(f"worst violated constraint: {stats['worst_violation']} ({stats['max_violation']:.2e})")
    from planner.verify import cone_of

    for contact, spec in solution.cones.items():
        margins = cone_of(spec).margins(solution.wrenches[contact][solution.loaded(contact)])
        print(f"smallest CWC margin of {contact}: {margins.min():.4g} (N or N m)")
    report = solution.verify()
    print(report)
    path = solution.save(args.out)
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
    import problems
    from planner.viz import draw_preview, preview, recording_visualizer, save_html

    problem = problems.build(args.problem, **_parse_params(args.param))
    t, q, keyframes = problem.initial_guess()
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
    p.add_argument("problem", nargs="?", default="talos_step")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE")
    p.add_argument("--html", help="write a self-contained HTML file instead of serving")
    p.set_defaults(func=_cmd_preview)


def _add_solve(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser("solve", help="solve a catalogued problem and save the result")
    p.add_argument("problem", nargs="?", default="talos_step")
    p.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE",
                   help="a build() parameter (repeatable)")
    p.add_argument("--scheme", choices=["trapezoidal", "hermite-simpson"])
    p.add_argument("--dynamics", choices=["centroidal", "full"])
    p.add_argument("--out", default="results/solution.npz", help="result file (.npz)")
    p.add_argument("--view", action="store_true", help="play the result in meshcat")
    p.add_argument("-q", "--quiet", action="store_true", help="no Ipopt iteration table")
    p.set_defaults(func=_cmd_solve)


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
        retry_failed=args.retry_failed,
    )
    print(report.summary())
    print(f"results: {report.directory / 'results.csv'}")
    return 0 if report.ok else 1


def _add_sweep(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "sweep", help="solve a problem over a grid / random samples of parameters (resumable)",
        description="Grid: NAME=v1,v2,... or NAME=start:stop:count; random: NAME=low:high. NAME is a "
        "build() parameter (see `planner problems`) or an Ipopt option written ipopt.NAME. Finished "
        "cases in --out are skipped; Ctrl-C keeps every finished case.",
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
    p.add_argument("--workers", type=int, help="local worker processes (default: CPU count)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="run on Dask: tcp://host:8786, or local:N for a local cluster of N workers")
    p.add_argument("--timeout", type=float, metavar="SECONDS", help="wall-time limit of one case")
    p.add_argument("--out", metavar="DIR", help="sweep directory (default: results/sweep-PROBLEM)")
    p.add_argument("--retry-failed", action="store_true", help="run again the cases that failed")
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
    _add_view,
    _add_plot,
    _add_simulate,
    _add_verify,
    _add_sweep,
    _add_sweep_plot,
]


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
