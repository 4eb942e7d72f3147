"""Every biped on the robot-neutral catalogue problems: solve, verify and (``--simulate``) replay
``step``, ``sway``, ``walk``, ``turn`` and ``stairs`` on ``talos``, ``talos_legs``, ``g1`` and
``romeo``, one table row per robot and problem.

Each problem is ``problems.build(name, robot=robot, knots=K)`` (its footholds and default lengths
fitted to the robot: :mod:`problems._common`), solved by ``planner.solve`` (Ipopt, one run) and
checked by ``planner.verify`` (pinocchio numerics); with ``--simulate`` it is replayed in MuJoCo
at 1.0x with the QP balance controller (``planner.sim.simulate.simulate``).

    OMP_NUM_THREADS=1 .venv/bin/python scripts/robot_matrix.py [--robots a,b] [--problems a,b]
        [--knots 3] [--simulate]

Columns: robot, problem, Ipopt success, iterations, verification (every deciding check of
``planner.verify``), the lowest swing's peak height (mm: the highest, over the swing, of the
least height of the sole's corners above the surfaces it leaves and lands on, from the
verification's swing checks; ``-`` without a swing), and with ``--simulate`` whether the replay
stayed flat (``SimReport.flat``).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import planner  # noqa: E402
import problems  # noqa: E402
from planner.errors import PlannerError  # noqa: E402

ROBOTS = ("talos", "talos_legs", "g1", "romeo")
PROBLEMS = ("step", "sway", "walk", "turn", "stairs")
HEADER = ("robot", "problem", "success", "iterations", "verify", "swing peak mm", "flat")


def row(robot: str, name: str, knots: int, replay: bool) -> tuple[str, ...]:
    """The table row of problem ``name`` on ``robot`` (an error fills the row with its message)."""
    try:
        problem = problems.build(name, robot=robot, knots=knots)
        solution = planner.solve(problem, verbose=False)
    except PlannerError as exc:
        return (robot, name, f"error: {exc}", "", "", "", "")
    report = planner.verify(solution, problem.robot)
    peaks = [c.worst for c in report.checks if c.name.startswith("swing of ")]
    flat = "-"
    if replay:
        from planner.sim.simulate import simulate

        (result,) = simulate(solution, [1.0], controller="qp", robot=problem.robot)
        flat = "yes" if result.report.flat else "NO"
    return (
        robot,
        name,
        "yes" if solution.success else "NO",
        str(solution.stats.get("iterations", "")),
        "pass" if report.ok else "FAIL",
        f"{1e3 * min(peaks):.1f}" if peaks else "-",
        flat,
    )


def table(rows: list[tuple[str, ...]]) -> str:
    """The rows as a Markdown table."""
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(r) + " |" for r in rows]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--robots", default=",".join(ROBOTS), help="comma-separated robot names")
    parser.add_argument("--problems", default=",".join(PROBLEMS), help="comma-separated problem names")
    parser.add_argument("--knots", type=int, default=3, help="the problems' knots (intervals per phase)")
    parser.add_argument("--simulate", action="store_true", help="replay each plan in MuJoCo at 1.0x (QP)")
    args = parser.parse_args(argv)
    rows = []
    for robot in args.robots.split(","):
        for name in args.problems.split(","):
            rows.append(row(robot, name, args.knots, args.simulate))
            print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(table(rows))
    return 0 if all(r[2] == "yes" and r[4] == "pass" and r[6] != "NO" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
