"""The results store of a sweep directory.

::

    DIR/manifest.json     problem, specs run here, build() defaults, versions, created/updated
    DIR/results.csv       one row per case, in the sweep's case order (columns below)
    DIR/cases/<id>.npz    the saved Solution of every case that reached Ipopt's end
    DIR/.sweep.lock       the lock of the sweep running here (holds its PID)

The table is CSV (stdlib ``csv``), not Parquet: pyarrow is no dependency of the project, a
sweep has hundreds to thousands of rows, which any tool reads as CSV (a spreadsheet,
pandas, ``grep``), and at that size rewriting the whole file after each case is cheap,
which is what makes every write atomic. Columns: ``case_id``; the case's parameters (build()
names, Ipopt options as ``ipopt.NAME``); :data:`RESULT_COLUMNS`, where ``margin_<contact>``
is the smallest slack of the contact's planning-cone rows over its loaded knots (N or N m,
negative when violated) and ``solution`` the Solution file relative to DIR.

Consistency: one sweep at a time writes here. :func:`locked` takes an exclusive
``flock`` on ``DIR/.sweep.lock`` for the whole run, so a second sweep on the same directory
is refused at once (naming the PID that holds it) or waits for it; the kernel drops the lock
when its holder exits, however it ends. Workers send results back (the solution as bytes),
so they need no shared file system. Every file is written to a temporary file in the same
directory and moved into place with ``os.replace``; a case's solution file is written
before its row. An interrupt at any moment therefore leaves the state before or after one
case: at worst a solution file without its row, overwritten when that case runs again.
A full disk (or quota) is the same: the write that fails leaves the files as they were and
raises :class:`~planner.errors.DiskFullError` (:mod:`planner.files`); the case's row is not
kept in :attr:`Store.rows` either, so the store in memory matches the disk.

Validation: :func:`read_manifest` and :func:`read_results` raise :class:`SweepError` naming
the file, line and field of anything this module would not have written (bad JSON, missing
fields, a row of the wrong width, an unknown outcome, a duplicated case, a solution file
that is gone, ...). :func:`scan_results` lists the bad rows instead, which is what
``planner sweep --repair`` drops (their cases run again).
"""

from __future__ import annotations

import contextlib
import csv
import fcntl
import io
import json
import os
import re
import time
from collections import defaultdict
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

from planner.errors import SweepError
from planner.files import atomic_write
from planner.sweep.spec import RESULT_COLUMNS, Case, SweepSpec

FORMAT = "cwc-planner-sweep"
FORMAT_VERSION = 1
RESULTS = "results.csv"
MANIFEST = "manifest.json"
LOCK = ".sweep.lock"
BACKUP = "results.csv.bak"  # the table as it was before a repair
OUTCOMES = ("solved", "not_converged", "error", "timeout", "crashed")
MARGIN_PREFIX = "margin_"
TEXT_COLUMNS = frozenset({"case_id", "outcome", "status", "reason", "solution"})  # never numbers
NUMBER_COLUMNS = frozenset(
    {"iterations", "objective", "total_duration", "solve_time", "build_time", "wall_time", "cpu_time",
     "max_violation"}
)  # fmt: skip
CASE_ID = re.compile(r"[0-9a-f]{12}")
REPAIR_HINT = "run `planner sweep` with --repair to drop the bad rows (their cases run again)"


@dataclass(frozen=True)
class BadRow:
    """A row of ``results.csv`` that fails validation: its line (1 = header) and why."""

    line: int
    case_id: str | None
    problem: str

    def __str__(self) -> str:
        case = f" (case {self.case_id})" if self.case_id else ""
        return f"line {self.line}{case}: {self.problem}"


def check_out(directory: str | os.PathLike) -> Path:
    """Create the sweep directory ``directory`` if needed; raise ``SweepError`` if it cannot be one."""
    directory = Path(directory)
    if directory.exists() and not directory.is_dir():
        raise SweepError(f"--out {directory} is not a directory", name="out", value=str(directory))
    try:
        (directory / "cases").mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SweepError(
            f"--out {directory}: cannot create the sweep directory ({exc.strerror or exc})",
            name="out", value=str(directory),
        ) from None  # fmt: skip
    if not os.access(directory, os.W_OK | os.X_OK):
        raise SweepError(f"--out {directory} is not writable", name="out", value=str(directory))
    return directory


@contextlib.contextmanager
def locked(directory: str | os.PathLike, wait: bool = False, stream: TextIO | None = None) -> Iterator[None]:
    """Hold the exclusive lock of the sweep directory ``directory`` (see the module text).

    Raises ``SweepError`` naming the directory and the holder's PID if another process holds
    it, unless ``wait``, which says so on ``stream`` and blocks until it is free.
    """
    directory = Path(directory)
    path = directory / LOCK
    try:
        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666)
    except OSError as exc:
        raise SweepError(
            f"--out {directory}: cannot create its lock file {path} ({exc.strerror or exc})",
            name="out", value=str(directory),
        ) from None  # fmt: skip
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.pread(fd, 32, 0).decode(errors="replace").strip() or "unknown"
            if not wait:
                raise SweepError(
                    f"{directory} is in use by another sweep (PID {holder}, lock {path}): let it end, "
                    "pass --wait to queue behind it, or choose another --out",
                    name="out", value=str(directory),
                ) from None  # fmt: skip
            if stream is not None:
                print(f"waiting for the sweep of PID {holder} to release {directory} ...", file=stream,
                      flush=True)  # fmt: skip
            fcntl.flock(fd, fcntl.LOCK_EX)
        os.ftruncate(fd, 0)
        os.pwrite(fd, f"{os.getpid()}\n".encode(), 0)
        try:
            yield
        finally:
            os.ftruncate(fd, 0)
    finally:
        os.close(fd)  # releases the lock


class Store:
    """The rows of a sweep directory, written back atomically after each case."""

    def __init__(
        self, directory: str | os.PathLike, rows: dict[str, dict[str, Any]], order: list[str],
        repaired: list[str] | None = None,
    ) -> None:  # fmt: skip
        self.directory = Path(directory)
        self.rows = rows
        self.rank = {case_id: i for i, case_id in enumerate(order)}
        self.repaired = repaired or []  # what a repair dropped or rebuilt, in words

    @classmethod
    def open(
        cls, directory: str | os.PathLike, spec: SweepSpec, extra: dict[str, Any], repair: bool = False
    ) -> Store:
        """Create or reopen a sweep directory for ``spec``; records the spec in the manifest.

        Rows are kept in the order of ``spec``'s cases (whatever order they finish in), then
        the rows of other sweeps run in the directory. Raises ``SweepError`` if the directory
        holds a sweep of another problem, or a corrupt manifest or table; with ``repair``, a
        corrupt manifest is rebuilt for ``spec`` and bad rows are dropped (the original table
        is kept as ``results.csv.bak``), both listed in :attr:`repaired`. A ``results.csv``
        that is no file (a directory) is refused even so: repair deletes nobody's directory.
        """
        import problems
        from planner.solver import versions

        directory = check_out(directory)
        now = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        repaired = []
        manifest = None
        if (directory / MANIFEST).exists() or (directory / MANIFEST).is_symlink():
            try:
                manifest = read_manifest(directory)
            except SweepError as exc:
                if not repair:
                    raise SweepError(f"{exc}; or {REPAIR_HINT}", name=exc.name, value=exc.value) from None
                repaired.append(f"{MANIFEST} rebuilt for this sweep ({exc})")
        if manifest is not None and manifest["problem"] != spec.problem:
            raise SweepError(
                f"{directory} holds a sweep of {manifest['problem']!r}, not {spec.problem!r}: "
                "choose another --out", name="out", value=str(directory),
            )  # fmt: skip
        if manifest is None:
            manifest = {
                "format": FORMAT,
                "format_version": FORMAT_VERSION,
                "problem": spec.problem,
                "created": now,
                "specs": [],
            }
        rows, bad = scan_results(directory)
        if bad and not repair:
            raise _bad_rows_error(directory, bad)
        if bad:
            path = directory / RESULTS
            atomic_write(directory / BACKUP, path.read_bytes())
            repaired += [f"dropped {RESULTS} {row}" for row in bad]
            if rows:
                atomic_write(path, _csv(rows))
            else:
                path.unlink()
        entry = json.loads(json.dumps(spec.to_json(), default=str))
        if entry not in manifest["specs"]:
            manifest["specs"].append(entry)
        manifest.update(
            updated=now,
            defaults=problems.parameters(spec.problem),
            versions={**versions(), **_sweep_versions()},
            **extra,
        )
        atomic_write(directory / MANIFEST, json.dumps(manifest, indent=2, default=str).encode())
        return cls(directory, {row["case_id"]: row for row in rows}, [case.id for case in spec.cases()],
                   repaired)  # fmt: skip

    def finished(self, case_id: str, retry_failed: bool) -> bool:
        """Whether a case needs no run: solved, or failed and failures are not retried."""
        row = self.rows.get(case_id)
        return row is not None and (row["outcome"] == "solved" or not retry_failed)

    def record(self, case: Case, result: dict[str, Any]) -> dict[str, Any]:
        """Store a case's result (its solution file, then its row); returns the row.

        Raises :class:`~planner.errors.DiskFullError` if the disk is full: then the case has no row, on disk
        or in :attr:`rows`, and runs again on the next run.
        """
        result = dict(result)
        row: dict[str, Any] = {"case_id": case.id, **case.columns}
        data = result.pop("solution", None)
        if data is not None:
            relative = f"cases/{case.id}.npz"
            atomic_write(self.directory / relative, data)
            row["solution"] = relative
        row.update(result)
        row["success"] = row.get("outcome") == "solved"
        rows = {**self.rows, case.id: row}
        ordered = sorted(rows.values(), key=lambda r: self.rank.get(r["case_id"], len(self.rank)))
        atomic_write(self.directory / RESULTS, _csv(ordered))
        self.rows = rows
        return row


def read_results(directory: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of ``DIR/results.csv`` with typed values ([] if there is none yet).

    Raises ``SweepError`` naming the first bad row (see :func:`scan_results`).
    """
    rows, bad = scan_results(directory)
    if bad:
        raise _bad_rows_error(Path(directory), bad)
    return rows


def scan_results(directory: str | os.PathLike) -> tuple[list[dict[str, Any]], list[BadRow]]:
    """The valid rows of ``DIR/results.csv`` (typed values) and the bad ones.

    A row is bad if it has another number of fields than the header, a case id that is not
    12 hex digits or appears on another line too (every copy is bad), an outcome not in
    :data:`OUTCOMES`, a ``success`` that disagrees with it, a non-number in a number column,
    cell text that is not UTF-8 or not the JSON it starts as, or a ``solution`` other than
    ``cases/<case_id>.npz`` or whose file is missing. A header without ``case_id`` and
    ``outcome`` (or an empty file) makes the whole table one bad row, line 1. Raises
    ``SweepError`` if ``results.csv`` exists but is no regular file.
    """
    directory = Path(directory)
    path = directory / RESULTS
    if not path.exists() and not path.is_symlink():
        return [], []
    if not path.is_file():
        kind = "a directory" if path.is_dir() else "not a regular file"
        raise SweepError(f"{path} is {kind}: move it away", name=str(path))
    try:
        text = path.read_bytes().decode("utf-8", errors="surrogateescape")
    except OSError as exc:
        raise SweepError(f"cannot read {path}: {exc.strerror or exc}", name=str(path)) from None
    reader = csv.reader(io.StringIO(text, newline=""))
    records: list[tuple[int, list[str] | str]] = []  # (first line, fields or what is wrong)
    while True:
        line = reader.line_num + 1
        try:
            fields = next(reader)
        except StopIteration:
            break
        except csv.Error as exc:
            records.append((line, f"not CSV: {exc}"))
            continue
        if fields or not records:  # blank lines between rows are no rows
            records.append((line, fields))
    header = records[0][1] if records else "an empty file"
    problem = _header_problem(header)
    if problem:
        return [], [BadRow(1, None, f"{problem}: the whole table is unreadable")]
    assert isinstance(header, list)
    rows: list[tuple[int, dict[str, Any]]] = []
    bad: list[BadRow] = []
    for line, fields in records[1:]:
        at = header.index("case_id")
        case_id = fields[at] if isinstance(fields, list) and at < len(fields) else None
        try:
            rows.append((line, _check_row(directory, header, fields)))
        except _RowError as exc:
            bad.append(BadRow(line, case_id if case_id and CASE_ID.fullmatch(case_id) else None, str(exc)))
    lines = defaultdict(list)
    for line, row in rows:
        lines[row["case_id"]].append(line)
    for case_id, where in lines.items():
        if len(where) > 1:
            twice = ", ".join(map(str, where))
            bad += [BadRow(line, case_id, f"the case appears on lines {twice}") for line in where]
    bad.sort(key=lambda b: b.line)
    dropped = {b.line for b in bad}
    return [row for line, row in rows if line not in dropped], bad


def read_manifest(directory: str | os.PathLike) -> dict[str, Any]:
    """``DIR/manifest.json``; raises ``SweepError`` naming the file and field if it is not one."""
    path = Path(directory) / MANIFEST
    if not path.exists() and not path.is_symlink():
        raise SweepError(f"no sweep in {directory} (no {MANIFEST})", name=str(path))
    if not path.is_file():
        raise SweepError(f"{path} is not a regular file", name=str(path))
    try:
        manifest = json.loads(path.read_bytes().decode("utf-8"))
    except UnicodeDecodeError as exc:
        raise SweepError(f"{path} is not UTF-8 text (byte {exc.start})", name=str(path)) from None
    except json.JSONDecodeError as exc:
        raise SweepError(f"{path} is not JSON: {exc}", name=str(path)) from None
    except OSError as exc:
        raise SweepError(f"cannot read {path}: {exc.strerror or exc}", name=str(path)) from None
    if not isinstance(manifest, dict):
        raise SweepError(f"{path} holds a JSON {type(manifest).__name__}, not a sweep manifest object",
                         name=str(path))  # fmt: skip
    if manifest.get("format") != FORMAT:
        raise SweepError(f"{path} is not a cwc-planner sweep manifest (format is not {FORMAT!r})",
                         name="format", value=manifest.get("format"))  # fmt: skip
    version = manifest.get("format_version")
    if not isinstance(version, int) or isinstance(version, bool) or not 1 <= version <= FORMAT_VERSION:
        raise SweepError(f"{path}: format_version {version!r} is not one this planner reads (1 to "
                         f"{FORMAT_VERSION})", name="format_version", value=version)  # fmt: skip
    if not isinstance(manifest.get("problem"), str):
        raise SweepError(f"{path}: field 'problem' is missing or not text", name="problem",
                         value=manifest.get("problem"))  # fmt: skip
    specs = manifest.get("specs")
    if not isinstance(specs, list):
        raise SweepError(f"{path}: field 'specs' is missing or not a list", name="specs", value=specs)
    for i, spec in enumerate(specs):
        for key in ("grid", "random"):
            axes = spec.get(key) if isinstance(spec, dict) else None
            if not isinstance(axes, dict) or not all(isinstance(v, list) for v in axes.values()):
                raise SweepError(f"{path}: specs[{i}].{key} is missing or not an object of lists",
                                 name=f"specs[{i}].{key}", value=axes)  # fmt: skip
    return manifest


class _RowError(Exception):
    """Why one row of results.csv is bad (becomes a :class:`BadRow`)."""


def _check_row(directory: Path, header: list[str], fields: list[str] | str) -> dict[str, Any]:
    """One row of results.csv, typed and checked (raises ``_RowError``)."""
    if isinstance(fields, str):
        raise _RowError(fields)
    if len(fields) != len(header):
        raise _RowError(f"{len(fields)} fields where the header has {len(header)} (truncated or edited)")
    row = {}
    for key, text in zip(header, fields, strict=True):
        if _is_bad_text(text):
            raise _RowError(f"column {key!r} is not UTF-8 text")
        try:
            value = (text or None) if key in TEXT_COLUMNS else _parse(text)
        except (ValueError, RecursionError):
            raise _RowError(f"column {key!r}: {text[:40]!r} is not valid JSON") from None
        number = key in NUMBER_COLUMNS or key.startswith(MARGIN_PREFIX)
        if number and value is not None and (isinstance(value, bool) or not isinstance(value, (int, float))):
            raise _RowError(f"column {key!r}: {text[:40]!r} is not a number")
        row[key] = value
    case_id, outcome = row["case_id"], row["outcome"]
    if not isinstance(case_id, str) or not CASE_ID.fullmatch(case_id):
        raise _RowError(f"case_id {case_id!r} is not 12 hex digits")
    if outcome not in OUTCOMES:
        raise _RowError(f"outcome {outcome!r} is not one of {', '.join(OUTCOMES)}")
    if "success" in row and row["success"] is not (outcome == "solved"):
        raise _RowError(f"success {row['success']!r} disagrees with outcome {outcome!r}")
    durations = row.get("phase_durations")
    if durations is not None and not (
        isinstance(durations, list)
        and all(isinstance(d, (int, float)) and not isinstance(d, bool) for d in durations)
    ):
        raise _RowError("column 'phase_durations' is not a list of numbers")
    solution = row.get("solution")
    if solution is not None:
        if solution != f"cases/{case_id}.npz":
            raise _RowError(f"solution {solution!r} is not cases/{case_id}.npz")
        if not (directory / solution).is_file():
            raise _RowError(f"its solution file {directory / solution} is missing")
    return row


def _bad_rows_error(directory: Path, bad: list[BadRow]) -> SweepError:
    path = directory / RESULTS
    more = f" (and {len(bad) - 1} more bad row(s))" if len(bad) > 1 else ""
    return SweepError(f"{path} {bad[0]}{more}; {REPAIR_HINT}", name=str(path), value=bad[0].line)


def _header_problem(header: list[str] | str) -> str | None:
    """What is wrong with the header row of results.csv (``None`` if nothing)."""
    if isinstance(header, str):
        return header
    if any(not name or _is_bad_text(name) for name in header):
        return "an empty or non-UTF-8 column name in the header"
    if len(set(header)) < len(header):
        return "a column name appears twice in the header"
    if not {"case_id", "outcome"} <= set(header):
        return f"no header with case_id and outcome (it starts {header[:3]!r})"
    return None


def _is_bad_text(text: str) -> bool:
    """Whether ``text`` holds bytes that were not UTF-8 (decoded with ``surrogateescape``)."""
    return any("\udc80" <= ch <= "\udcff" for ch in text)


def _columns(rows: list[dict[str, Any]]) -> list[str]:
    seen = list(dict.fromkeys(key for row in rows for key in row))
    params = [
        k for k in seen if k != "case_id" and k not in RESULT_COLUMNS and not k.startswith(MARGIN_PREFIX)
    ]
    margins = [k for k in seen if k.startswith(MARGIN_PREFIX)]
    results = [k for k in RESULT_COLUMNS if k in seen]
    at = results.index("solution") if "solution" in results else len(results) - 1
    return ["case_id", *params, *results[:at], *margins, *results[at:]]


def _csv(rows: list[dict[str, Any]]) -> bytes:
    buffer = io.StringIO()
    writer = csv.DictWriter(buffer, fieldnames=_columns(rows), lineterminator="\n")
    writer.writeheader()
    for row in rows:
        writer.writerow({key: _format(value) for key, value in row.items()})
    return buffer.getvalue().encode()


def _format(value: Any) -> str:
    if value is None:
        return ""
    if isinstance(value, (list, tuple, dict)):
        return json.dumps(value)
    if isinstance(value, float):
        return repr(float(value))  # round-trips; float() drops NumPy's np.float64(...) repr
    return str(value)


def _parse(text: str) -> Any:
    """A cell's value: None, bool, JSON list or dict, int, float, else the text."""
    if text == "":
        return None
    if text in ("True", "False"):
        return text == "True"
    if text[0] in "[{":
        return json.loads(text)
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            pass
    return text


def _sweep_versions() -> dict[str, str]:
    import importlib.metadata
    import platform

    out = {"python": platform.python_version()}
    for package in ("dask", "distributed"):
        try:
            out[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            out[package] = "not installed"
    return out
