"""Plain-text progress bar (ETA, running success rate), the plan said before a sweep starts and
the end-of-sweep summary."""

from __future__ import annotations

import math
import statistics
import time
from collections import Counter
from typing import Any, TextIO


def clock(seconds: float) -> str:
    """``h:mm:ss`` or ``m:ss``."""
    seconds = int(round(seconds))
    hours, rest = divmod(seconds, 3600)
    return f"{hours}:{rest // 60:02d}:{rest % 60:02d}" if hours else f"{rest // 60}:{rest % 60:02d}"


class Progress:
    """``[#####-----] 12/50  24%  running 2  solved 10/12 (83%)  elapsed 1:02  ETA 3:16``.

    Drawn at once. On a terminal the line is redrawn in place on every :meth:`tick` (so the
    elapsed time and the cases running move while a case runs) and every finished case;
    otherwise (a log file) one line at the start, one per finished case, and one every
    :attr:`HEARTBEAT` seconds without any.
    """

    HEARTBEAT = 60.0  # s between lines in a log file while no case finishes

    def __init__(self, total: int, stream: TextIO, width: int = 30) -> None:
        self.total, self.stream, self.width = total, stream, width
        self.done = self.solved = self.running = 0
        self.start = self.written = time.perf_counter()
        self.tty = stream.isatty()
        if total:
            self._draw()

    def tick(self, running: int) -> None:
        """Redraw with ``running`` cases in progress (on a terminal; in a log, now and then)."""
        self.running = running
        if self.tty or time.perf_counter() - self.written >= self.HEARTBEAT:
            self._draw()

    def update(self, row: dict[str, Any], running: int) -> None:
        """Count one finished case; ``running`` cases are still in progress."""
        self.done += 1
        self.solved += bool(row.get("success"))
        self.running = running
        self._draw()

    def close(self) -> None:
        if self.tty and self.total:
            self.stream.write("\n")
            self.stream.flush()

    def line(self) -> str:
        elapsed = time.perf_counter() - self.start
        filled = self.width * self.done // max(self.total, 1)
        bar = "#" * filled + "-" * (self.width - filled)
        text = f"[{bar}] {self.done}/{self.total} {100 * self.done // max(self.total, 1):3d}%"
        if self.done < self.total:
            text += f"  running {self.running}"
        if self.done:
            text += f"  solved {self.solved}/{self.done} ({100 * self.solved / self.done:.0f}%)"
        text += f"  elapsed {clock(elapsed)}"
        if self.done:
            text += f"  ETA {clock(elapsed / self.done * (self.total - self.done))}"
        return text

    def _draw(self) -> None:
        self.written = time.perf_counter()
        self.stream.write(("\r\x1b[K" if self.tty else "") + self.line() + ("" if self.tty else "\n"))
        self.stream.flush()


def plan(total: int, to_run: int, slots: int | None, times: list[float]) -> str:
    """What a sweep is about to do, said before it starts: its cases, how many are finished, how
    many run on how many ``slots`` (``None``: a Dask scheduler's), and an estimate of the time from
    the wall ``times`` (s) of cases already finished in its directory (their median), if any."""
    done = total - to_run
    text = f"{total:,} case{'' if total == 1 else 's'}: {done:,} finished, {to_run:,} to run"
    if to_run and slots:
        text += f" on {slots} worker{'s' if slots > 1 else ''}"
    if not to_run:
        return text
    known = [float(t) for t in times if isinstance(t, (int, float)) and math.isfinite(t)]
    if not known:
        return text + "; the time of a case is known once one finishes (then the ETA)"
    each = statistics.median(known)
    waves = math.ceil(to_run / slots) if slots else to_run
    estimate = "" if not slots else f", about {clock(each * waves)}"
    return text + f"{estimate} at {clock(each)} a case (the median of {len(known)} finished)"


def failure_kind(row: dict[str, Any]) -> str:
    """A short, groupable label of why a case failed."""
    outcome, reason = row.get("outcome"), str(row.get("reason") or "")
    if outcome == "not_converged":
        return f"not converged ({row.get('status')})"
    if outcome == "error":
        return f"error ({reason.split(':', 1)[0]})"
    return reason or str(outcome)


def summarize(rows: list[dict[str, Any]], varied: list[str], ran: int, elapsed: float) -> str:
    """Successes, failures by reason, fastest and slowest solved case, as text."""
    solved = [r for r in rows if r.get("outcome") == "solved"]
    lines = [
        f"{len(rows)} cases ({ran} run now in {clock(elapsed)}, {len(rows) - ran} already done): "
        f"{len(solved)} solved, {len(rows) - len(solved)} failed"
    ]
    for kind, count in Counter(failure_kind(r) for r in rows if r.get("outcome") != "solved").most_common():
        lines.append(f"  {count:4d} x {kind}")
    timed = [r for r in solved if r.get("wall_time") is not None]
    if timed:
        for label, row in (("fastest", min(timed, key=_wall)), ("slowest", max(timed, key=_wall))):
            params = ", ".join(f"{k}={row.get(k)}" for k in varied)
            lines.append(
                f"  {label}: {row['case_id']} ({params}) {row['wall_time']:.1f} s, "
                f"{row.get('iterations')} iterations"
            )
    return "\n".join(lines)


def _wall(row: dict[str, Any]) -> float:
    return row["wall_time"]
