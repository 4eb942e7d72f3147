"""The live page's state: one solve at a time, its progress, the history, the meshcat scene.

A :class:`Session` holds one catalogued problem. :meth:`Session.submit` reads a request from the
page (:mod:`planner.live.controls`: a bad value raises the planner's named error at once, before
anything runs), cancels the solve under way (the solve process is killed: see
:mod:`planner.live.worker`) and sends the new one to the solve process (a new one after a
cancellation), warm from the last successful solution when the NLP layout is unchanged, with the
process's Ipopt of the previous request when only the NLP's parameters changed. Every request
ends as an :class:`Entry` of the history: solved, failed (Ipopt's status and its worst violated
constraint), refused by the planner (its named error), cancelled, or crashed.

The meshcat scene (a :func:`planner.viz.start_server` on 127.0.0.1) shows the problem's keyframes
and initial guess (as ``planner preview``) until a first solve succeeds, then the last
successful motion: a failed solve leaves it there, and the page greys it. Two entries of the
history can be overlaid as ghosts (``compare/<slot>``: their keyframe postures as coloured
collision meshes and their CoM paths); any entry with a motion is saved with
:meth:`Solution.save` (atomic; ``planner view`` and :meth:`Solution.load` read it), a relative
path in the session's ``save_dir`` (:data:`SAVE_DIR` under the working directory at the start,
unless told otherwise; the page shows it).

Margins are the smallest normalized CWC margin of each foot over its loaded points
(:meth:`Solution.cwc_margins`: 1 at the cone's centre line, 0 on a face, negative outside), in
the planning cone, where it carries at least :data:`LOADED_SHARE` of the robot's weight.
"""

from __future__ import annotations

import contextlib
import os
import subprocess
import threading
import time
import traceback
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import meshcat.geometry as mg
import numpy as np
from pinocchio.visualize import MeshcatVisualizer

import problems
import robots
from planner.api import initial_guess
from planner.constants import GRAVITY
from planner.errors import OutputError, PlannerError, ProblemError
from planner.files import check_writable
from planner.live import controls, worker
from planner.live.controls import Request
from planner.solution import Solution
from planner.solver import DEFAULT_OPTIONS, Iteration
from planner.viz import geometry
from planner.viz.meshcat_viewer import Scene, start_server

COMPARE_NODE = "compare"
GHOST_COLOURS = ((0.95, 0.55, 0.15, 0.35), (0.60, 0.30, 0.85, 0.35))
"""RGBA of the two compared entries' ghosts (orange, purple)."""
CANCEL_GRACE_S = 5.0  # s a terminated solve process may take to exit before SIGKILL
LOADED_SHARE = 0.05
"""Share of the robot's weight above which a sole's margin counts (below it the normalized margin is
set by a vanishing normal force: a sole unloading before lift-off)."""
PROGRESS_KEPT = 200  # iterations of the running solve kept for the page
SAVE_DIR = "results"
"""Where a relative save path goes, by default (under the working directory at the start)."""


@dataclass
class Entry:
    """One request of the history and how it ended.

    ``outcome``: ``running``, ``solved``, ``failed`` (Ipopt did not converge), ``refused`` (the
    planner's named error), ``cancelled`` (a newer request came) or ``crashed``; ``start``:
    ``"warm"`` or ``"cold: <why>"``; ``solver``: ``"kept"`` (the solve process's Ipopt of the
    previous request took the NLP: only its parameters changed) or ``"created"``; ``duration`` T
    (s); ``margins`` ``{contact: smallest normalized CWC margin}``; ``message``: the worst violated
    constraint, the error or the crash, in words.
    """

    id: int
    request: Request
    changes: str
    outcome: str = "running"
    status: str = ""
    start: str = ""
    solver: str = ""
    iterations: int | None = None
    duration: float | None = None
    objective: float | None = None
    margins: dict[str, float] = field(default_factory=dict)
    build_time: float | None = None
    solve_time: float | None = None
    wall_time: float | None = None
    stages: dict[str, float] = field(default_factory=dict)
    message: str = ""
    error_name: str | None = None
    solution: Solution | None = None
    com: list[list[float]] = field(default_factory=list)

    def row(self) -> dict[str, Any]:
        """The entry as the page's history shows it (JSON)."""
        return {
            "id": self.id,
            "changes": self.changes,
            "outcome": self.outcome,
            "status": self.status,
            "start": self.start,
            "solver": self.solver,
            "iterations": self.iterations,
            "duration": self.duration,
            "objective": self.objective,
            "margins": self.margins,
            "build_time": self.build_time,
            "solve_time": self.solve_time,
            "wall_time": self.wall_time,
            "stages": self.stages,
            "message": self.message,
            "error_name": self.error_name,
            "saved": self.solution is not None,
        }


def _finite(value: Any) -> float | None:
    return float(value) if value is not None and np.isfinite(value) else None


class _Worker:
    """The solve process (:func:`planner.live.worker.serve`) and the server's ends of its pipes."""

    def __init__(self, context: Any) -> None:
        self.conn, child = context.Pipe(duplex=True)
        watch, self._alive = context.Pipe(duplex=False)  # the child dies when _alive closes
        self.process = context.Process(target=worker.serve, args=(child, watch), daemon=True)
        self._closing = threading.Lock()
        self.process.start()
        child.close()  # the child holds the only other end: its death is our EOF
        watch.close()  # and we hold the only write end of its watch: our end is its death

    def stop(self) -> None:
        """Terminate the process (SIGTERM, then SIGKILL after :data:`CANCEL_GRACE_S`), wait for it;
        the pipes stay open for the thread reading them, which sees their end."""
        with contextlib.suppress(OSError, ValueError):
            self.process.terminate()
        self.process.join(CANCEL_GRACE_S)
        if self.process.is_alive():
            self.process.kill()
            self.process.join()

    def close(self) -> None:
        """Close the server's ends of the pipes (once, whoever asks first)."""
        with self._closing:
            if not self.conn.closed:
                self.conn.close()
                self._alive.close()


class _Job:
    """One request sent to the solve process and the thread reading its progress and outcome."""

    def __init__(
        self, session: Session, entry: Entry, previous: Solution | None, solving: _Worker, started: float
    ) -> None:
        self.entry = entry
        self.stage = "starting"
        self.marks: list[tuple[str, float]] = []  # (stage, s since the request) as they begin
        self.iterations: list[Iteration] = []
        self.started = started  # time.perf_counter() when the process was asked for
        self.cancelled = False
        self.done = False  # its outcome arrived: the process is idle and serves the next request
        self.worker = solving
        self.process = solving.process
        self._session = session
        with contextlib.suppress(OSError):  # a process gone meanwhile: the reader sees EOF
            solving.conn.send((session.name, entry.request, previous))
        self.thread = threading.Thread(target=self._read, name=f"live-solve-{entry.id}", daemon=True)
        self.thread.start()

    def _read(self) -> None:
        outcome: tuple[Any, ...] | None = None
        with contextlib.suppress(EOFError, OSError):
            while True:
                message = self.worker.conn.recv()
                if message[0] == "stage":
                    self.stage = message[1]
                    self.marks.append((self.stage, time.perf_counter() - self.started))
                elif message[0] == "iteration":
                    self.iterations = [*self.iterations[-PROGRESS_KEPT + 1 :], message[1]]
                else:
                    outcome = message
                    break
        if outcome is None:  # the process is gone (cancelled or crashed)
            self.process.join(CANCEL_GRACE_S)
        else:
            with self._session._lock:  # done: a newer request no longer cancels it
                self.done = True
                if self._session._job is self:
                    self._session._job = None
        self._session._finish(self, outcome)

    def cancel(self) -> bool:
        """Kill the solve process (:meth:`_Worker.stop`) unless the outcome has arrived, and wait
        until the entry is recorded; whether it was killed."""
        with self._session._lock:
            kill = self.cancelled = not self.done
        if kill:
            self.worker.stop()
        self.thread.join()
        return kill

    def progress(self) -> dict[str, Any]:
        return {
            "id": self.entry.id,
            "pid": self.process.pid,
            "stage": self.stage,
            "elapsed": time.perf_counter() - self.started,
            "iterations": [
                {"iteration": it.number, "objective": _finite(it.objective),
                 "inf_pr": _finite(it.primal_infeasibility), "inf_du": _finite(it.dual_infeasibility),
                 "restoration": it.restoration}
                for it in self.iterations[-20:]
            ],
            "count": self.iterations[-1].number if self.iterations else 0,
        }


class Session:
    """The live state of problem ``name`` built with ``params`` (the command line's ``-p``).

    ``viewer=False`` runs without a meshcat server (tests of the request handling). ``save_dir``:
    the directory a relative save path is taken in (resolved once, here; ``None``: :data:`SAVE_DIR`).

    Raises
    ------
    PlannerError
        For an unknown problem or a parameter that does not fit.
    ViewerError
        If the meshcat server cannot start.
    """

    def __init__(
        self,
        name: str,
        params: dict[str, Any] | None = None,
        viewer: bool = True,
        save_dir: str | os.PathLike | None = None,
    ) -> None:
        self.name = name
        directory = Path(SAVE_DIR if save_dir is None else save_dir).expanduser()
        self.save_dir = check_writable(directory, "dir", option="--save-dir").resolve()
        self.params = dict(params or {})
        self.controls = controls.describe(name, self.params)
        self.context = worker.context()
        self._lock = threading.Lock()  # guards the state below; never held while waiting
        self._submit_lock = threading.Lock()  # one submit or cancel at a time
        self._draw_lock = threading.Lock()
        self._history: list[Entry] = []
        self._job: _Job | None = None
        self._worker: _Worker | None = None  # the solve process, between and during solves
        self._shown: Entry | None = None
        self._ghosts: list[int] = []
        self._robot: robots.Robot | None = None
        self.vis = start_server() if viewer else None
        self.viewer_url = self.vis.url() if self.vis is not None else None
        self._scene: Scene | None = None  # the robot's meshes, sent once per robot
        if self.vis is not None:  # until a first solve: the keyframes and the initial guess
            problem = problems.build(name, **self.params)
            t, q, keyframes = initial_guess(problem)
            self._scene = Scene(self.vis, problem.robot)
            self._scene.preview(keyframes, t, q)
            self._robot = problem.robot  # the solutions' robot, unless a request changes it

    # ------------------------------------------------------------------ requests
    def submit(self, body: Any) -> Entry:
        """Start solving the page's request ``body`` (see :func:`controls.read_request`),
        cancelling the solve under way; returns its entry.

        Raises
        ------
        PlannerError
            The planner's named error for a bad value (nothing is started; the entry is in the
            history as ``refused``).
        """
        with self._submit_lock:
            with self._lock:
                entry = Entry(len(self._history) + 1, Request(), "")
            try:
                request = controls.read_request(body)
                request = replace(request, params={**self.params, **request.params})
                entry.request, entry.changes = request, self._changes(request)
                controls.build(self.name, request)
            except PlannerError as exc:
                entry.changes = entry.changes or f"bad {exc.name or 'request'}"
                entry.outcome, entry.status, entry.message = "refused", type(exc).__name__, str(exc)
                entry.error_name = exc.name
                with self._lock:
                    self._history.append(entry)
                raise
            with self._lock:
                self._history.append(entry)
                job, self._job = self._job, None
            if job is not None:
                self._stop_worker(job)  # its thread records it (under self._lock): not held here
            with self._lock:
                started = time.perf_counter()
                previous = self._shown.solution if self._shown is not None else None
                if self._worker is None or not self._worker.process.is_alive():
                    if self._worker is not None:
                        self._worker.close()
                    self._worker = _Worker(self.context)
                self._job = _Job(self, entry, previous, self._worker, started)
            return entry

    def cancel(self) -> bool:
        """Cancel the solve under way; whether there was one."""
        with self._submit_lock:
            with self._lock:
                job, self._job = self._job, None
            if job is None:
                return False
            return self._stop_worker(job)

    def _stop_worker(self, job: _Job) -> bool:
        """Cancel ``job`` by killing the solve process (the next request starts another), unless
        its outcome has arrived; whether it was cancelled."""
        if not job.cancel():
            return False
        with self._lock:
            if self._worker is job.worker:
                self._worker = None
        return True

    def _changes(self, request: Request) -> str:
        """The request's differences from the problem's defaults, in words (for the history)."""
        defaults = {p["name"]: p["default"] for p in self.controls["parameters"]}
        parts = [f"{k}={v!r}" for k, v in request.params.items() if defaults.get(k) != v]
        for index, targets in sorted(request.keyframes.items()):
            original = self.controls["keyframes"][index] if index < len(self.controls["keyframes"]) else {}
            if targets["com"] is not None and targets["com"] != original.get("com"):
                parts.append(f"keyframes[{index}].com={_point_text(targets['com'])}")
            for frame, point in targets["frames"].items():
                if point != original.get("frames", {}).get(frame):
                    parts.append(f"keyframes[{index}].frames[{frame}]={_point_text(point)}")
        parts += [f"ipopt.{k}={v!r}" for k, v in request.ipopt.items() if DEFAULT_OPTIONS.get(k) != v]
        return ", ".join(parts) or "defaults"

    def _finish(self, job: _Job, outcome: tuple[Any, ...] | None) -> None:
        """Record how ``job`` ended (called by its reading thread), draw a successful motion."""
        entry = job.entry
        entry.wall_time = time.perf_counter() - job.started
        entry.stages = {stage: round(at, 3) for stage, at in job.marks}
        entry.iterations = job.iterations[-1].number if job.iterations else None
        if job.cancelled:
            entry.outcome, entry.status = "cancelled", "cancelled by a newer request"
        elif outcome is None:
            code = job.process.exitcode
            entry.outcome = "crashed"
            signalled = code is not None and code < 0
            entry.status = f"crashed (signal {-code})" if signalled else f"crashed (exit code {code})"
        elif outcome[0] == "error":
            _, kind, message, name = outcome
            entry.outcome, entry.status, entry.message, entry.error_name = "refused", kind, message, name
        elif outcome[0] == "crash":
            print(f"planner live: solve {entry.id} crashed:\n{outcome[1]}", flush=True)
            entry.outcome, entry.status = "crashed", "crashed"
            entry.message = outcome[1].strip().splitlines()[-1]
        else:
            self._record(entry, outcome[1], outcome[2])
            entry.solver = outcome[3]
        with self._lock:
            if self._job is job:
                self._job = None
            if outcome is None and self._worker is job.worker:
                self._worker = None
        if outcome is None:
            job.worker.close()
        if entry.outcome == "solved":
            self._draw()

    def _record(self, entry: Entry, solution: Solution, start: str) -> None:
        stats = solution.stats
        entry.solution, entry.start = solution, start
        entry.status = str(stats.get("status", ""))
        entry.iterations = int(stats.get("iterations", 0))
        entry.duration = solution.duration
        entry.objective = _finite(stats.get("objective"))
        entry.build_time = _finite(stats.get("build_time"))
        entry.solve_time = _finite(stats.get("solve_time"))
        robot = self.robot(solution)
        entry.margins = solution.cwc_margins(normalized=True, min_force=LOADED_SHARE * robot.mass * GRAVITY)
        com = geometry.com_positions(robot.model, solution.q)
        entry.com = [[float(t), *map(float, c)] for t, c in zip(solution.t, com, strict=True)]
        if solution.success:
            entry.outcome = "solved"
            with self._lock:
                self._shown = entry
        else:
            entry.outcome = "failed"
            entry.message = (f"{entry.status}: worst violated constraint {stats.get('worst_violation', '?')} "
                             f"({stats.get('max_violation', float('nan')):.2e})")

    def robot(self, solution: Solution) -> robots.Robot:
        """The robot of ``solution`` (loaded once)."""
        if self._robot is None or self._robot.name != solution.robot:
            self._robot = robots.load_for(solution.robot, solution.robot_source)
        return self._robot

    # ------------------------------------------------------------------ scene
    def _draw(self) -> None:
        """The shown motion and the ghosts into the meshcat scene (no-op without a viewer)."""
        if self.vis is None or self._shown is None:
            return
        with self._draw_lock:
            try:
                solution = self._shown.solution
                robot = self.robot(solution)
                if self._scene is None or self._scene.robot.name != robot.name:
                    self.vis.delete()
                    self._scene = Scene(self.vis, robot)
                    self._draw_ghosts()
                self._scene.solution(solution)  # the compared ghosts stay as they are
            except Exception:  # noqa: BLE001 - the page goes on; the server's terminal says why
                print(f"planner live: drawing failed:\n{traceback.format_exc()}", flush=True)

    def _draw_ghosts(self) -> None:
        self.vis[COMPARE_NODE].delete()
        for slot, entry_id in enumerate(self._ghosts):
            entry = self.entry(entry_id)
            solution = entry.solution
            robot = self.robot(solution)
            colour = GHOST_COLOURS[slot]
            for i, keyframe in enumerate(solution.keyframes):
                ghost = MeshcatVisualizer(robot.model, None, robot.collision_model)
                ghost.initViewer(viewer=self.vis)
                node = f"{COMPARE_NODE}/{slot}/keyframe_{i}"
                ghost.loadViewerModel(rootNodeName=node, visual_color=list(colour))
                ghost.display(np.asarray(keyframe["q"], float))
            path = np.array([c[1:] for c in entry.com]).T
            rgb = int(colour[0] * 255) << 16 | int(colour[1] * 255) << 8 | int(colour[2] * 255)
            self.vis[f"{COMPARE_NODE}/{slot}/com"].set_object(
                mg.Line(mg.PointsGeometry(path), mg.LineBasicMaterial(color=rgb, linewidth=3))
            )

    def set_ghosts(self, ids: Any) -> list[int]:
        """Overlay at most two entries with a motion as ghosts (an empty list removes them).

        Raises
        ------
        ProblemError
            Naming ``ghosts`` for more than two ids or an entry without a motion.
        """
        if not isinstance(ids, list) or len(ids) > 2 or not all(isinstance(i, int) for i in ids):
            raise ProblemError(f"ghosts must be a list of at most two entry ids, got {ids!r}",
                               name="ghosts", value=ids)
        for entry_id in ids:
            if self.entry(entry_id).solution is None:
                raise ProblemError(f"entry {entry_id} has no motion to overlay", name="ghosts",
                                   value=entry_id)
        with self._lock:
            self._ghosts = list(ids)
        if self.vis is not None:
            with self._draw_lock:
                self._draw_ghosts()
        return self._ghosts

    def save(self, entry_id: Any, path: Any) -> Path:
        """Save the motion of entry ``entry_id`` to ``path`` (``.npz``; :meth:`Solution.save`,
        atomic; a relative path in :attr:`save_dir`, ``~`` the user's home); returns the path
        written.

        Raises
        ------
        OutputError
            For a path that is not a writable ``.npz`` file (:func:`planner.files.check_writable`:
            also one the OS cannot take, such as one with a NUL or too long a name), checked first.
        ProblemError
            For an unknown entry or one without a motion.
        """
        if not isinstance(path, str) or not path.strip():
            raise OutputError(f"path must be a file name ending in .npz, got {path!r}", name="path",
                              value=path)
        given = Path(path.strip())
        if "\0" not in path:  # check_writable names a NUL; expanduser would raise for it
            try:
                given = given.expanduser()
            except RuntimeError:
                raise OutputError(f"path {path!r}: no home directory for {given.parts[0]!r}", name="path",
                                  value=path) from None
        target = check_writable(self.save_dir / given, "file", option="path")  # absolute: itself
        if target.suffix != ".npz":
            raise OutputError(f"path {target}: a result file name ends in .npz", name="path", value=path)
        entry = self.entry(entry_id)
        if entry.solution is None:
            raise ProblemError(f"entry {entry_id} has no motion to save ({entry.outcome})",
                               name="id", value=entry_id)
        return entry.solution.save(target).resolve()

    def entry(self, entry_id: Any) -> Entry:
        """The history's entry ``entry_id`` (raises :class:`ProblemError` naming ``id``)."""
        with self._lock:
            found = [e for e in self._history if e.id == entry_id and not isinstance(entry_id, bool)]
        if not found:
            raise ProblemError(f"no entry {entry_id!r} in the history", name="id", value=entry_id)
        return found[0]

    # ------------------------------------------------------------------ state
    def state(self) -> dict[str, Any]:
        """What the page polls: the solve under way, the history, what the scene shows."""
        with self._lock:
            job, shown, history = self._job, self._shown, list(self._history)
            ghosts = list(self._ghosts)
        finished = [e for e in history if e.outcome not in ("running", "cancelled")]
        latest = finished[-1] if finished else None
        return {
            "running": job.progress() if job is not None else None,
            "history": [e.row() for e in history],
            "shown": None if shown is None else {"id": shown.id, "com": shown.com},
            "stale": shown is not None and latest is not None and latest.outcome != "solved",
            "ghosts": ghosts,
        }

    def close(self) -> None:
        """Cancel the solve under way, stop the solve process and the meshcat server."""
        self.cancel()
        with self._lock:
            solving, self._worker = self._worker, None
        if solving is not None:
            solving.stop()
            solving.close()
        if self.vis is not None:
            process = self.vis.window.server_proc
            if process.stdin is not None and not process.stdin.closed:
                process.stdin.close()
            try:
                process.wait(timeout=CANCEL_GRACE_S)
            except subprocess.TimeoutExpired:
                process.kill()
                process.wait()
            self.vis = None


def _point_text(point: list[float | None]) -> str:
    return "(" + ", ".join("free" if x is None else f"{x:g}" for x in point) + ")"
