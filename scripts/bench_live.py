"""The live page (``planner live``) from a request to the new motion drawn, through its own path.

Each repeat: a fresh :class:`planner.live.session.Session` with its meshcat server (no browser)
solves the problem as built (cold), then ``--moves`` times the last keyframe CoM target moved by
``--delta`` further (each warm from the one before), then a cancellation: a solve is started, and
once Ipopt runs a newer request replaces it; the time ``submit`` takes (kill the solve process,
send the request to a new one) is the cancellation latency. Medians over the repeats and moves;
a first session solves once untimed (it starts the fork server and makes the first imports).

Columns (s, wall clock): ``transcription`` and ``creation`` (the derivative functions and
``nlpsol``; ``0`` when the solve process's Ipopt took the NLP) as the solve process measures
them, ``Ipopt``, ``other`` the request to the recorded result less those three (starting or
reaching the solve process, pickling the request and the result), ``draw`` the redraw of the
meshcat scene, ``to drawn`` the request to the redraw's end; ``MB sent`` what the redraw sends to
the meshcat server (msgpack bytes of every command, which the server forwards to the browser).

It uses only the session's public path, so the same script measures another checkout::

    OMP_NUM_THREADS=1 PYTHONPATH=. python scripts/bench_live.py --problem talos_sway -p knots=3
    cd /other/checkout && OMP_NUM_THREADS=1 PYTHONPATH=. python /path/to/scripts/bench_live.py ...

(``PYTHONPATH``: the solve processes import the checkout the server imports.)
"""

from __future__ import annotations

import argparse
import ast
import statistics
import threading
import time
from typing import Any

import numpy as np

import problems
from planner.live.session import Session


def _value(text: str) -> Any:
    """A ``-p`` value: a Python literal, else the text."""
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def moved_request(name: str, params: dict[str, Any], delta: float) -> dict[str, Any]:
    """The last keyframe with a CoM target, its first fixed axis moved by ``delta`` (m)."""
    keyframes = problems.build(name, **params).keyframes
    index = max(i for i, kf in enumerate(keyframes) if kf.com is not None and not np.isnan(kf.com).all())
    com = keyframes[index].com
    axis = next(i for i, x in enumerate(com) if not np.isnan(x))
    texts = ["" if np.isnan(x) else repr(float(x) + (delta if i == axis else 0.0)) for i, x in enumerate(com)]
    return {"keyframes": {str(index): {"com": texts}}}


class _Counted:
    """A meshcat window's ZeroMQ socket, counting the bytes sent."""

    def __init__(self, socket: Any, probe: Probe) -> None:
        self._socket, self._probe = socket, probe

    def send_multipart(self, frames: list[bytes]) -> None:
        self._probe.sent += sum(len(f) for f in frames)
        self._socket.send_multipart(frames)

    def __getattr__(self, name: str) -> Any:
        return getattr(self._socket, name)


class Probe:
    """Times a session's redraws and counts the bytes they send to the meshcat server."""

    def __init__(self, session: Session) -> None:
        self.session, self.drawn, self.sent = session, threading.Event(), 0
        self.draw_start = self.draw_end = 0.0
        draw, window = session._draw, session.vis.window

        def timed_draw() -> None:
            self.draw_start = time.perf_counter()
            draw()
            self.draw_end = time.perf_counter()
            self.drawn.set()

        session._draw = timed_draw
        window.zmq_socket = _Counted(window.zmq_socket, self)


    def solve(self, body: dict[str, Any], params: dict[str, Any]) -> dict[str, Any]:
        """Submit ``body`` and wait for its motion drawn; the row of its entry with the times."""
        self.drawn.clear()
        self.sent = 0
        start = time.perf_counter()
        self.session.submit({**body, "params": {k: repr(v) for k, v in params.items()}})
        while not self.drawn.wait(0.05):
            row = self.session.state()["history"][-1]
            assert row["outcome"] in ("running", "solved"), row
        row = self.session.state()["history"][-1]
        stats = self.session.entry(row["id"]).solution.stats
        wall = row["wall_time"]
        return {
            **row,
            "transcription": stats["transcription_time"],
            "creation": stats["solver_creation_time"],
            "ipopt": stats["solve_time"],
            "other": wall - stats["build_time"] - stats["solve_time"],
            "draw": self.draw_end - self.draw_start,
            "to drawn": self.draw_end - start,
            "MB sent": self.sent / 1e6,
        }


def cancel_latency(session: Session, bodies: list[dict[str, Any]]) -> float:
    """Start ``bodies[0]``, and once Ipopt runs, submit ``bodies[1]``: the time ``submit`` takes."""
    session.submit(bodies[0])
    while not (session.state()["running"] or {}).get("stage", "").startswith("solving"):
        time.sleep(0.02)
    start = time.perf_counter()
    session.submit(bodies[1])
    latency = time.perf_counter() - start
    while session.state()["running"] is not None:
        time.sleep(0.05)
    return latency


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="talos_step")
    parser.add_argument("-p", "--param", action="append", default=[], metavar="KEY=VALUE")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--moves", type=int, default=3)
    parser.add_argument("--delta", type=float, default=0.01, help="keyframe move, m")
    args = parser.parse_args()
    params = {k: _value(v) for k, v in (p.split("=", 1) for p in args.param)}
    runs: dict[str, list[dict[str, Any]]] = {"cold": [], "warm": []}
    cancels = []
    session = Session(args.problem, params, viewer=True)  # the fork server and first imports, untimed
    try:
        Probe(session).solve({}, params)
    finally:
        session.close()
    for _ in range(args.repeat):
        session = Session(args.problem, params, viewer=True)
        try:
            probe = Probe(session)
            runs["cold"].append(probe.solve({}, params))
            for move in range(1, args.moves + 1):
                body = moved_request(args.problem, params, move * args.delta)
                runs["warm"].append(probe.solve(body, params))
                assert runs["warm"][-1]["start"] == "warm", runs["warm"][-1]
            moved = [{"params": {k: repr(v) for k, v in params.items()},
                      **moved_request(args.problem, params, m * args.delta)} for m in (0, 1)]
            cancels.append(cancel_latency(session, moved))
        finally:
            session.close()
    print(f"{args.problem} {params}, the last CoM keyframe moved {args.delta} m at a time; "
          f"medians of {args.repeat} cold and {args.repeat * args.moves} warm")
    columns = ("transcription", "creation", "ipopt", "other", "draw", "to drawn", "MB sent")
    print("| start | solver | iterations | " + " | ".join(columns) + " |")
    print("|---|---|---|" + "---|" * len(columns))
    for kind, rows in runs.items():
        solver = "/".join(sorted({r.get("solver") or "per request" for r in rows}))
        each = ", ".join(str(r["iterations"]) for r in rows)
        cells = " | ".join(f"{statistics.median(r[c] for r in rows):.2f}" for c in columns)
        iterations = statistics.median(r["iterations"] for r in rows)
        print(f"| {kind} | {solver} | {iterations:g} ({each}) | {cells} |")
    each = ", ".join(f"{c * 1e3:.0f}" for c in cancels)
    print(f"cancellation (kill the solve process, send the next request): median "
          f"{statistics.median(cancels) * 1e3:.0f} ms ({each} ms)")


if __name__ == "__main__":
    main()
