"""The price of a tracking margin: T* against the margin, and how the plan replays in MuJoCo.

For each problem (``walk_fast`` and ``paper_single_support`` by default) and each margin
(``Problem(margin=)``: the planning cones' friction and half sizes and the torque limits times
``1 - margin``): ``problems.build(name, margin=m, **params)``, ``planner.transcribe`` and
``planner.solver.solve_nlp`` (Ipopt, BLAS threads 1, one run), ``planner.verify``, then
``planner.sim.simulate.robustness`` with each controller (what ``planner simulate F --robustness
--steps S`` measures: flat at 1.0x, the speed bisection k* over [1, 2], the push bisection push*
over [0, 800] N forward for 0.1 s at mid-motion; ranges read "last flat - first failing").

    OMP_NUM_THREADS=1 .venv/bin/python scripts/margin_curve.py [--problems walk_fast,paper_single_support]
        [--margins 0,0.05,0.1,0.15,0.2] [-p key=value ...] [--controllers qp] [--steps 3]
        [--time-limit S] [--out FILE]

Columns: problem, margin, T* (s), T* over the T* of the first margin, Ipopt iterations, solve
time (s, wall, one run), verification, controller, flat at 1.0x, k*, push* (N), the time a
joint sits at its torque limit at 1.0x (s), Ipopt's status. With ``--out FILE`` the table is
written there too (atomically).
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import planner  # noqa: E402
import problems  # noqa: E402
from planner import checks, solver  # noqa: E402
from planner.arguments import UserError, parse_params  # noqa: E402
from planner.errors import PlannerError, SimulationError  # noqa: E402
from planner.files import atomic_write, check_writable  # noqa: E402
from planner.problem import check_margin  # noqa: E402
from planner.sim.simulate import MAX_STEPS, Robustness, bracket, check_controller, robustness  # noqa: E402

HEADER = (
    f"{'problem':<22} {'margin':>6} {'T* s':>7} {'T*/T0':>6} {'iters':>5} {'solve s':>7} {'verify':>6}"
    f" {'ctrl':>4} {'flat':>4} {'k*':>11} {'push* N':>9} {'sat s':>6}  status"
)


def row_text(name: str, margin: float, duration: float, first: float, stats: dict, verified: bool,
             row: Robustness) -> str:  # fmt: skip
    """The table line of one problem, margin and controller."""
    return (
        f"{name:<22} {margin:>6.3f} {duration:>7.3f} {duration / first:>6.3f} {stats['iterations']:>5}"
        f" {stats['solve_time']:>7.1f} {'ok' if verified else 'FAIL':>6} {row.controller:>4}"
        f" {'yes' if row.flat else 'NO':>4} {bracket(row.max_speed, row.failed_speed, 3):>11}"
        f" {bracket(row.max_push, row.failed_push, 0):>9} {row.saturation_time:>6.3f}  {stats['status']}"
    )


def curve(
    name: str,
    params: dict[str, object],
    margins: Sequence[float],
    controllers: Sequence[str],
    steps: int,
    time_limit: float | None,
) -> list[str]:
    """The table lines of ``name`` at each margin (printed as they come)."""
    ipopt = {} if time_limit is None else {"max_wall_time": time_limit}
    lines, first = [], None
    built = [(margin, problems.build(name, **params, margin=margin)) for margin in margins]  # all checked
    for margin, problem in built:
        solution = solver.solve_nlp(planner.transcribe(problem), verbose=False, threads=1, **ipopt)
        verified = planner.verify(solution, problem.robot).ok
        first = solution.duration if first is None else first
        for row in robustness(solution, controllers, steps=steps, robot=problem.robot):
            lines.append(row_text(name, margin, solution.duration, first, solution.stats, verified, row))
            print(lines[-1], flush=True)
    return lines


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--problems", default="walk_fast,paper_single_support", help="comma-separated names")
    parser.add_argument("--margins", default="0,0.05,0.1,0.15,0.2", help="comma-separated margins in [0, 1)")
    parser.add_argument(
        "-p", "--param", action="append", default=[], metavar="KEY=VALUE",
        help="a build() parameter of every problem (repeatable; not margin)",
    )  # fmt: skip
    parser.add_argument("--controllers", default="qp", help="comma-separated: qp, pd")
    parser.add_argument("--steps", type=int, default=3, help="halvings of each bisection")
    parser.add_argument("--time-limit", type=float, help="Ipopt max_wall_time per solve, s")
    parser.add_argument("--out", metavar="FILE", help="write the table here too")
    args = parser.parse_args(argv)
    try:
        names = [n.strip() for n in args.problems.split(",") if n.strip()]
        params = parse_params(args.param)
        if "margin" in params:
            raise UserError("-p margin: the margins are --margins")
        try:
            margins = [check_margin(float(m)) for m in args.margins.split(",") if m.strip()]
        except ValueError as exc:  # a MarginError (a PlannerError) is one too
            raise UserError(f"--margins: {exc}") from exc
        controllers = [check_controller(c.strip()) for c in args.controllers.split(",") if c.strip()]
        checks.integer("--steps", args.steps, SimulationError, 0, MAX_STEPS, note="halvings")
        out = None if args.out is None else check_writable(args.out, "file", option="--out")
        for name in names:
            problems.get(name)
        print(HEADER, flush=True)
        lines = [line for name in names for line in curve(name, params, margins, controllers, args.steps,
                                                          args.time_limit)]  # fmt: skip
    except (PlannerError, UserError) as exc:
        print(f"margin_curve: error: {exc}", file=sys.stderr)
        return 2
    if out is not None:
        atomic_write(out, ("\n".join([HEADER, *lines]) + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
