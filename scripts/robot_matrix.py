"""Every biped on the robot-neutral catalogue problems: solve, verify and (``--simulate``) replay
``step``, ``sway``, ``walk``, ``turn`` and ``stairs`` on ``talos``, ``talos_legs``, ``g1`` and
``romeo``, one table row per robot and problem.

Each problem is ``problems.build(name, robot=robot)`` with the problem's own defaults (its knots;
its footholds and default lengths fitted to the robot: :mod:`problems._common`), solved by
``planner.solve`` (Ipopt, one run) and checked by ``planner.verify`` (pinocchio numerics); with
``--simulate`` it is replayed in MuJoCo at 1.0x with the QP balance controller
(``planner.sim.simulate.simulate``).

Every row takes the problem's defaults except for the robots of :data:`SETTINGS`, whose URDF
torque limits are below what the defaults need (the ``options`` column names what is changed):

* g1 climbs the stairs with a tracking margin of 0.1 (``Problem(margin=)``): at the defaults its
  centroidal plan (whose torques are not bounded) asks more than its URDF limits on the second
  tread, the replay is at a limit for 0.66 s, tilts the left sole onto an edge at 5.1 s and falls
  at 6.4 s; with the margin it is at a limit for 0.31 s and flat.
* romeo plans with full dynamics: its knees (38 N m) and ankle pitches (26 N m, for 40.5 kg)
  are below what a centroidal plan needs in single support (``step``: 1.56x the knee's limit and
  1.69x the ankle pitch's, by pinocchio inverse dynamics of the plan); MuJoCo clamps the torques
  and romeo falls. With full dynamics the limits are constraints of the plan.
* romeo climbs the stairs in 1.5 s swings and 1.2 s double supports (0.9 and 0.8 s by default):
  in the default time the plan is at a torque limit at 7 (torque weight 1) to 15 (0.1) of its
  43 points, and the replay tilts the soles at the landing on the second tread; within 85 % of
  the limits Ipopt finds no plan in 500 iterations.
* romeo turns in 1.2 s swings and 0.6 s double supports (0.8 and 0.4 s by default): in the
  default time its joints are at their torque limits for 5.5 s of the replay (its hip yaws, of
  9.2 N m, for 2.7 and 1.7 s), and whether the soles stay flat turns on floating-point rounding
  (the same plan replayed in three processes: flat, a fall, flat); in the longer time no point of
  the plan is at a limit and no joint reaches one in the replay.

    OMP_NUM_THREADS=1 .venv/bin/python scripts/robot_matrix.py [--robots a,b] [--problems a,b]
        [--knots K] [--dynamics centroidal|full] [--simulate]

Columns: robot, problem, the options besides the problem's defaults, Ipopt success, iterations,
solve time (s), verification (every deciding check of ``planner.verify``), the lowest swing's
peak height (mm: the highest, over the swing, of the least height of the sole's corners above
the surfaces it leaves and lands on, from the verification's swing checks; ``-`` without a
swing), and with ``--simulate`` whether the replay stayed flat (``SimReport.flat``).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

os.environ.setdefault("OMP_NUM_THREADS", "1")
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import planner  # noqa: E402
import problems  # noqa: E402
from planner.errors import PlannerError  # noqa: E402

ROBOTS = ("talos", "talos_legs", "g1", "romeo")
PROBLEMS = ("step", "sway", "walk", "turn", "stairs")
SETTINGS: dict[str | tuple[str, str], dict[str, Any]] = {
    "romeo": {"dynamics": "full"},
    ("romeo", "stairs"): {"swing": 1.5, "support": 1.2},
    ("romeo", "turn"): {"swing": 1.2, "double": 0.6},
    ("g1", "stairs"): {"margin": 0.1},
}
"""The options and parameters a robot (or a robot on a problem) plans with besides the problem's
defaults (module docstring)."""
HEADER = (
    "robot",
    "problem",
    "options",
    "success",
    "iterations",
    "solve s",
    "verify",
    "swing peak mm",
    "flat",
)


def settings(robot: str, name: str, knots: int | None, dynamics: str | None) -> dict[str, Any]:
    """The options and parameters of problem ``name`` on ``robot`` besides the problem's defaults:
    :data:`SETTINGS`, then ``knots`` and ``dynamics`` when given."""
    given = {"knots": knots, "dynamics": dynamics}
    return {
        **SETTINGS.get(robot, {}),
        **SETTINGS.get((robot, name), {}),
        **{k: v for k, v in given.items() if v},
    }


def row(robot: str, name: str, knots: int | None, dynamics: str | None, replay: bool) -> tuple[str, ...]:
    """The table row of problem ``name`` on ``robot`` (an error fills the row with its message)."""
    options = settings(robot, name, knots, dynamics)
    shown = " ".join(f"{k}={v}" for k, v in options.items()) or "-"
    try:
        problem = problems.build(name, robot=robot, **options)
        solution = planner.solve(problem, verbose=False)
    except PlannerError as exc:
        return (robot, name, shown, f"error: {exc}", "", "", "", "", "")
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
        shown,
        "yes" if solution.success else "NO",
        str(solution.stats.get("iterations", "")),
        f"{solution.stats['solve_time']:.1f}",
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
    parser.add_argument("--knots", type=int, help="the problems' knots (default: each problem's own)")
    parser.add_argument(
        "--dynamics",
        choices=["centroidal", "full"],
        help="the dynamics of every row (default: the problem's, or SETTINGS)",
    )
    parser.add_argument("--simulate", action="store_true", help="replay each plan in MuJoCo at 1.0x (QP)")
    args = parser.parse_args(argv)
    rows = []
    for robot in args.robots.split(","):
        for name in args.problems.split(","):
            rows.append(row(robot, name, args.knots, args.dynamics, args.simulate))
            print(" ".join(rows[-1]), file=sys.stderr, flush=True)
    print(table(rows))
    return 0 if all(r[3] == "yes" and r[6] == "pass" and r[8] != "NO" for r in rows) else 1


if __name__ == "__main__":
    sys.exit(main())
