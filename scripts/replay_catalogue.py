"""Solve catalogue problems, verify them and replay them in MuJoCo: one table row per problem,
controller and speed factor (the figures of the README's "In MuJoCo" tables).

For each problem: ``problems.build(name, **params)`` (the ``-p`` values a problem has; a value
no selected problem takes is an error), ``planner.transcribe`` and ``planner.solver.solve_nlp`` (what
``planner.solve`` does: Ipopt, BLAS threads 1, one run: the solve time is that of this run, not a
median), ``planner.verify`` (pinocchio numerics), then
``planner.sim.simulate.simulate`` at each speed factor with each controller (defaults of
:mod:`planner.sim.mjcf`, :mod:`planner.sim.qp_controller`, :mod:`planner.sim.tracking` and the
event thresholds of :mod:`planner.sim.events`). A failed solve is replayed too (its status says
so). The replays are deterministic: flat, tilt, slip and the events need no repeats.

Derivatives: ``--derivatives compiled`` (default, as ``planner solve``) loads each block's compiled
derivatives from the disk cache of :mod:`planner.codegen`; a block not cached yet is interpreted
this time and compiled meanwhile by :mod:`planner.compiler` at idle priority (for the problems
after it, or the next run); the ``blocks`` column says how many blocks ran compiled.
``assembled`` interprets every block, whatever the cache holds. Both agree to rounding
(talos_hand_support: the same 81 iterations and the same replay either way).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/replay_catalogue.py [--problems a,b] [-p key=value ...]
        [--controllers qp,pd] [--speed 1.0] [--time-limit S] [--derivatives compiled]
        [--robustness STEPS] [--out DIR]

Columns: problem, ``knots`` (the problem's ``knots`` parameter: per phase for the Talos problems,
intervals for paper_single_support), compiled blocks / blocks, Ipopt iterations, Ipopt solve time
(s, wall), verification, controller, speed factor, flat (``SimReport.flat``), the largest sole
tilt from the planned sole (deg) and slip (mm) over the active contacts, the largest RMS force /
torque tracking error of a contact (N, N m), the largest joint error (deg) and CoM error from the
plan (mm: "flat" says nothing of how far the controller left the plan), the smallest distance of the
measured CoP from the edge of the true sole while it carries load (mm, over the active contacts:
positive, the measured wrench's CoP is inside the true sole), the time a joint sits at its torque
limit (s), Ipopt's status. Below the table, every replay's own summary
(``SimReport.summary()``: the events in time order, the light edges, the saturated joints), and
the per-stance table of walks (``planner.sim.walk_report.walk_table``).

With ``--robustness STEPS``: per problem and controller, ``planner.sim.simulate.robustness`` (what
``planner simulate F --robustness --steps STEPS`` measures: flat at 1.0x, the speed bisection k*
over [1, 2], the push bisection push* over [0, 800] N forward for 0.1 s at mid-motion, the torque
saturation at 1.0x), printed as a second table (ranges read "last flat - first failing").

With ``--out DIR``: ``DIR/<label>.npz`` (``Solution.save``), ``DIR/<label>/<controller>/`` (the
files of ``planner simulate --out``) and ``DIR/table.txt``, all written atomically; nothing is
written elsewhere.
"""

from __future__ import annotations

import argparse
import os
import sys
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import planner  # noqa: E402
import problems  # noqa: E402
from planner import (
    checks,  # noqa: E402
    solver,  # noqa: E402
)
from planner.arguments import UserError, parse_params  # noqa: E402
from planner.errors import PlannerError, ProblemError, SimulationError  # noqa: E402
from planner.files import atomic_write, check_writable  # noqa: E402
from planner.problem import Problem  # noqa: E402
from planner.sim.report import SimReport  # noqa: E402
from planner.sim.simulate import (  # noqa: E402
    MAX_STEPS,
    Robustness,
    bracket,
    check_controller,
    check_speed,
    robustness,
    save_results,
    simulate,
    walk_reports,
)
from planner.sim.walk_report import walk_table  # noqa: E402


@dataclass(frozen=True)
class Row:
    """One replay of one solved problem: what the solve gave and what MuJoCo measured."""

    label: str
    knots: str
    blocks: str
    iterations: int
    solve_time: float
    status: str
    verified: bool
    controller: str
    report: SimReport


HEADER = (
    f"{'problem':<40} {'knots':>5} {'blocks':>6} {'iters':>5} {'solve s':>7} {'verify':>6} {'ctrl':>4}"
    f" {'speed':>5} {'flat':>4} {'tilt deg':>8} {'slip mm':>7} {'|df| N':>7} {'|dtau| Nm':>9}"
    f" {'joint deg':>9} {'CoM mm':>7} {'CoP mm':>6} {'sat s':>6}  status"
)
ROBUSTNESS_HEADER = f"{'problem':<40} {'ctrl':>4} {'flat':>4} {'k*':>11} {'push* N':>9} {'sat s':>6}"


def row_text(row: Row) -> str:
    """The table line of ``row`` (worst over the active contacts for tilt, slip, wrench errors)."""
    contacts = row.report.contacts.values()
    return (
        f"{row.label:<40} {row.knots:>5} {row.blocks:>6} {row.iterations:>5} {row.solve_time:>7.1f}"
        f" {'ok' if row.verified else 'FAIL':>6} {row.controller:>4} {row.report.speed:>5.2f}"
        f" {'yes' if row.report.flat else 'NO':>4} {max(c.max_tilt_deg for c in contacts):>8.2f}"
        f" {1e3 * max(c.max_slip for c in contacts):>7.2f} {max(c.force_error for c in contacts):>7.1f}"
        f" {max(c.torque_error for c in contacts):>9.2f} {row.report.max_joint_error_deg:>9.2f}"
        f" {1e3 * row.report.max_com_error:>7.1f} {1e3 * min(c.cop_margin for c in contacts):>6.1f}"
        f" {row.report.saturation_time:>6.3f}  {row.status}"
    )


def robustness_text(label: str, row: Robustness) -> str:
    """The robustness table line of one problem and controller."""
    return (
        f"{label:<40} {row.controller:>4} {'yes' if row.flat else 'NO':>4}"
        f" {bracket(row.max_speed, row.failed_speed, 3):>11} {bracket(row.max_push, row.failed_push, 0):>9}"
        f" {row.saturation_time:>6.3f}"
    )


def label_of(name: str, params: dict[str, object]) -> str:
    """``name`` followed by the parameters given to it, e.g. ``talos_stairs knots=3``."""
    return " ".join([name, *(f"{key}={value}" for key, value in params.items())])


def replay(
    label: str,
    problem: Problem,
    controllers: Sequence[str],
    speeds: Sequence[float],
    time_limit: float | None,
    derivatives: str,
    out: Path | None,
    halvings: int | None = None,
) -> tuple[list[Row], list[str], list[str]]:
    """Solve, verify and replay a catalogue ``problem`` (named ``label`` in the table and file names);
    its rows, the walk tables (if a walk) and, with ``halvings``, its robustness lines."""
    ipopt = {} if time_limit is None else {"max_wall_time": time_limit}
    nlp = planner.transcribe(problem)
    solution = solver.solve_nlp(nlp, verbose=False, threads=1, derivatives=derivatives, **ipopt)
    blocks = f"{nlp.block_nlp.compiled_blocks}/{len(nlp.block_nlp.blocks)}"
    verified = planner.verify(solution, problem.robot).ok
    if out is not None:
        solution.save(out / f"{label.replace(' ', '_')}.npz")
    stats, rows, walks = solution.stats, [], []
    knots = str(problem.parameters.get("knots", "-"))
    for controller in controllers:
        results = simulate(solution, speeds, controller=controller, robot=problem.robot)
        rows += [
            Row(label, knots, blocks, stats["iterations"], stats["solve_time"], stats["status"], verified,
                controller, result.report)
            for result in results
        ]  # fmt: skip
        steps = walk_reports(results, solution)
        if steps is not None:
            walks.append(f"{label}, {controller}:\n{walk_table(steps)}")
        if out is not None:
            save_results(results, solution, out / label.replace(" ", "_") / controller)
    robust = []
    if halvings is not None:
        robust = robustness(solution, controllers, steps=halvings, robot=problem.robot)
    return rows, walks, [robustness_text(label, row) for row in robust]


def split_params(names: Sequence[str], given: dict[str, object]) -> dict[str, dict[str, object]]:
    """Per problem, the ``-p`` values it takes (a :class:`ProblemError` for one no problem takes)."""
    taken = {name: {k: v for k, v in given.items() if k in problems.parameters(name)} for name in names}
    unused = sorted(set(given) - {key for params in taken.values() for key in params})
    if unused:
        raise ProblemError(
            f"-p {', '.join(unused)}: no parameter of {', '.join(names)}", name=", ".join(unused)
        )
    return taken


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--problems", default=",".join(problems.available()), help="comma-separated names")
    parser.add_argument(
        "-p", "--param", action="append", default=[], metavar="KEY=VALUE",
        help="a build() parameter, given to the problems that have it (repeatable)",
    )  # fmt: skip
    parser.add_argument("--controllers", default="qp,pd", help="comma-separated: qp, pd")
    parser.add_argument("--speed", default="1.0", help="comma-separated speed factors")
    parser.add_argument("--time-limit", type=float, help="Ipopt max_wall_time per solve, s")
    parser.add_argument(
        "--derivatives", choices=("compiled", "assembled"), default="compiled",
        help="block derivatives compiled (from the cache where there) or interpreted",
    )  # fmt: skip
    parser.add_argument(
        "--robustness", type=int, metavar="STEPS", help="also bisect k* and push* (STEPS halvings each)"
    )
    parser.add_argument("--out", metavar="DIR", help="write solutions, replay files and the table here")
    args = parser.parse_args(argv)
    try:
        names = [n.strip() for n in args.problems.split(",") if n.strip()]
        for name in names:
            problems.get(name)
        built = [  # every problem built, so checked, before any solve
            (label_of(name, params), problems.build(name, **params))
            for name, params in split_params(names, parse_params(args.param)).items()
        ]
        controllers = [check_controller(c.strip()) for c in args.controllers.split(",") if c.strip()]
        if args.robustness is not None:
            checks.integer("--robustness", args.robustness, SimulationError, 0, MAX_STEPS, note="halvings")
        try:
            speeds = [check_speed(float(s)) for s in args.speed.split(",") if s.strip()]
        except ValueError as exc:  # a SimulationError (a PlannerError) is one too
            raise UserError(f"--speed: {exc}") from exc
        out = None if args.out is None else check_writable(args.out, "dir", option="--out")
        rows, walks, robust = [], [], []
        print(HEADER, flush=True)
        for label, problem in built:
            got, walked, robust_lines = replay(
                label, problem, controllers, speeds, args.time_limit, args.derivatives, out, args.robustness
            )
            for row in got:
                print(row_text(row), flush=True)
            for line in robust_lines:
                print(line, flush=True)
            rows += got
            walks += walked
            robust += robust_lines
    except (PlannerError, UserError) as exc:
        print(f"replay_catalogue: error: {exc}", file=sys.stderr)
        return 2
    summaries = [f"{row.label}, {row.controller}: {row.report.summary()}" for row in rows]
    robust_table = ["", ROBUSTNESS_HEADER, *robust] if robust else []
    text = "\n".join(
        [HEADER, *map(row_text, rows), *robust_table, "", *summaries, *("\n" + walk for walk in walks)]
    )
    print("\n" + "\n".join([*robust_table, "", *summaries, *("\n" + walk for walk in walks)]))
    if out is not None:
        atomic_write(out / "table.txt", (text + "\n").encode())
    return 0


if __name__ == "__main__":
    sys.exit(main())
