"""Cold vs warm re-solves of the live page (``planner live``), through its own path.

Each repeat: a fresh :class:`planner.live.session.Session` (no viewer) solves the problem as built
(cold), then the same with one keyframe target moved (warm from the first); a second fresh session
solves the moved problem cold (the fair comparison). Then a cancellation: a solve is started, and
once Ipopt runs a newer request replaces it; the time that ``submit`` takes (terminate the child,
start the next) is the cancellation latency. Medians over the repeats.

Times (s, wall clock): ``solve`` is Ipopt's, ``build`` transcription + solver creation (in the
child), ``wall`` the request to the recorded result (process start, build, solve, the result sent
back).

    OMP_NUM_THREADS=1 python scripts/bench_live.py --problem talos_step --repeat 3
"""

from __future__ import annotations

import argparse
import statistics
import time
from typing import Any

import numpy as np

import problems
from planner.live.session import Session


def wait(session: Session) -> dict[str, Any]:
    while session.state()["running"] is not None:
        time.sleep(0.05)
    return session.state()["history"][-1]


def moved_request(name: str, params: dict[str, Any], delta: float) -> dict[str, Any]:
    """The last keyframe with a CoM target, its first fixed axis moved by ``delta`` (m)."""
    keyframes = problems.build(name, **params).keyframes
    index = max(i for i, kf in enumerate(keyframes) if kf.com is not None and not np.isnan(kf.com).all())
    com = keyframes[index].com
    axis = next(i for i, x in enumerate(com) if not np.isnan(x))
    texts = ["" if np.isnan(x) else repr(float(x) + (delta if i == axis else 0.0)) for i, x in enumerate(com)]
    return {"keyframes": {str(index): {"com": texts}}}


def one(session: Session, body: dict[str, Any]) -> dict[str, Any]:
    session.submit(body)
    row = wait(session)
    assert row["outcome"] in ("solved", "failed"), row
    return row


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="talos_step")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--delta", type=float, default=0.01, help="keyframe move, m")
    args = parser.parse_args()
    params: dict[str, Any] = {}
    moved = moved_request(args.problem, params, args.delta)
    runs: dict[str, list[dict[str, Any]]] = {"cold": [], "warm": [], "cold, moved": []}
    cancels = []
    for _ in range(args.repeat):
        first = Session(args.problem, params, viewer=False)
        try:
            runs["cold"].append(one(first, {}))
            runs["warm"].append(one(first, moved))
            assert runs["warm"][-1]["start"] == "warm", runs["warm"][-1]
            first.submit({})  # a solve to cancel, once Ipopt runs
            while not (first.state()["running"] or {}).get("stage", "").startswith("solving"):
                time.sleep(0.05)
            start = time.perf_counter()
            first.submit(moved)
            cancels.append(time.perf_counter() - start)
            wait(first)
        finally:
            first.close()
        second = Session(args.problem, params, viewer=False)
        try:
            runs["cold, moved"].append(one(second, moved))
        finally:
            second.close()
    print(f"{args.problem}, {moved} ({args.delta} m), medians of {args.repeat}")
    print("| start | status | iterations | solve s | build s | wall s |")
    print("|---|---|---|---|---|---|")
    for kind, rows in runs.items():
        status = "/".join(sorted({r["status"] for r in rows}))

        def median(key: str, rows: list[dict[str, Any]] = rows) -> float:
            return statistics.median(r[key] for r in rows)

        each = ", ".join(str(r["iterations"]) for r in rows)
        print(f"| {kind} | {status} | {median('iterations'):g} ({each}) | {median('solve_time'):.2f} "
              f"| {median('build_time'):.2f} | {median('wall_time'):.2f} |")
    each = ", ".join(f"{c * 1e3:.0f}" for c in cancels)
    print(f"cancellation (terminate the solve process, start the next): median "
          f"{statistics.median(cancels) * 1e3:.0f} ms ({each} ms)")


if __name__ == "__main__":
    main()
