"""The results store of a sweep directory.

::

    DIR/manifest.json     problem, specs run here, build() defaults, versions, created/updated
    DIR/results.csv       one row per case, in the sweep's case order (columns below)
    DIR/cases/<id>.npz    the saved Solution of every case that reached Ipopt's end

The table is CSV (stdlib ``csv``), not Parquet: pyarrow is no dependency of the project, a
sweep has hundreds to thousands of rows, which any tool reads as CSV (a spreadsheet,
pandas, ``grep``), and at that size rewriting the whole file after each case is cheap,
which is what makes every write atomic. Columns: ``case_id``; the case's parameters (build()
names, Ipopt options as ``ipopt.NAME``); :data:`RESULT_COLUMNS`, where ``margin_<contact>``
is the smallest slack of the contact's planning-cone rows over its loaded knots (N or N m,
negative when violated) and ``solution`` the Solution file relative to DIR.

Consistency: only the sweep's own process writes here (workers send results back, the
solution as bytes, so they need no shared file system). Every file is written to a
temporary file in the same directory and moved into place with ``os.replace``; a case's
solution file is written before its row. An interrupt at any moment therefore leaves the
state before or after one case: at worst a solution file without its row, overwritten
when that case runs again.
"""

from __future__ import annotations

import csv
import io
import json
import os
import time
from pathlib import Path
from typing import Any

from planner.files import atomic_write
from planner.sweep.spec import Case, SweepSpec

FORMAT = "cwc-planner-sweep"
FORMAT_VERSION = 1
RESULTS = "results.csv"
MANIFEST = "manifest.json"
RESULT_COLUMNS = (
    "outcome",
    "success",
    "status",
    "iterations",
    "objective",
    "total_duration",
    "phase_durations",
    "solve_time",
    "build_time",
    "wall_time",
    "cpu_time",
    "max_violation",
    "solution",
    "reason",
)
MARGIN_PREFIX = "margin_"
TEXT_COLUMNS = frozenset({"case_id", "outcome", "status", "reason", "solution"})  # never numbers


class Store:
    """The rows of a sweep directory, written back atomically after each case."""

    def __init__(
        self, directory: str | os.PathLike, rows: dict[str, dict[str, Any]], order: list[str]
    ) -> None:
        self.directory = Path(directory)
        self.rows = rows
        self.rank = {case_id: i for i, case_id in enumerate(order)}

    @classmethod
    def open(cls, directory: str | os.PathLike, spec: SweepSpec, extra: dict[str, Any]) -> Store:
        """Create or reopen a sweep directory for ``spec``; records the spec in the manifest.

        Rows are kept in the order of ``spec``'s cases (whatever order they finish in), then
        the rows of other sweeps run in the directory.

        Raises ``ValueError`` if the directory holds a sweep of another problem.
        """
        import problems
        from planner.solver import versions

        directory = Path(directory)
        manifest_path = directory / MANIFEST
        now = time.strftime("%Y-%m-%dT%H:%M:%S%z")
        if manifest_path.exists():
            manifest = read_manifest(directory)
            if manifest["problem"] != spec.problem:
                raise ValueError(
                    f"{directory} holds a sweep of {manifest['problem']!r}, not {spec.problem!r}: "
                    "choose another --out"
                )
        else:
            manifest = {
                "format": FORMAT,
                "format_version": FORMAT_VERSION,
                "problem": spec.problem,
                "created": now,
                "specs": [],
            }
        entry = json.loads(json.dumps(spec.to_json(), default=str))
        if entry not in manifest["specs"]:
            manifest["specs"].append(entry)
        manifest.update(
            updated=now,
            defaults=problems.parameters(spec.problem),
            versions={**versions(), **_sweep_versions()},
            **extra,
        )
        (directory / "cases").mkdir(parents=True, exist_ok=True)
        atomic_write(manifest_path, json.dumps(manifest, indent=2, default=str).encode())
        rows = {row["case_id"]: row for row in read_results(directory)}
        return cls(directory, rows, [case.id for case in spec.cases()])

    def finished(self, case_id: str, retry_failed: bool) -> bool:
        """Whether a case needs no run: solved, or failed and failures are not retried."""
        row = self.rows.get(case_id)
        return row is not None and (row["outcome"] == "solved" or not retry_failed)

    def record(self, case: Case, result: dict[str, Any]) -> dict[str, Any]:
        """Store a case's result (its solution file, then its row); returns the row."""
        result = dict(result)
        row: dict[str, Any] = {"case_id": case.id, **case.columns}
        data = result.pop("solution", None)
        if data is not None:
            relative = f"cases/{case.id}.npz"
            atomic_write(self.directory / relative, data)
            row["solution"] = relative
        row.update(result)
        row["success"] = row.get("outcome") == "solved"
        self.rows[case.id] = row
        ordered = sorted(self.rows.values(), key=lambda r: self.rank.get(r["case_id"], len(self.rank)))
        atomic_write(self.directory / RESULTS, _csv(ordered))
        return row


def read_results(directory: str | os.PathLike) -> list[dict[str, Any]]:
    """The rows of ``DIR/results.csv`` with typed values ([] if there is none yet)."""
    path = Path(directory) / RESULTS
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return [
            {key: (text or None) if key in TEXT_COLUMNS else _parse(text) for key, text in row.items()}
            for row in csv.DictReader(f)
        ]


def read_manifest(directory: str | os.PathLike) -> dict[str, Any]:
    """``DIR/manifest.json`` (raises ``ValueError`` if it is not a sweep manifest)."""
    path = Path(directory) / MANIFEST
    if not path.exists():
        raise FileNotFoundError(f"no sweep in {directory} (no {MANIFEST})")
    manifest = json.loads(path.read_text())
    if manifest.get("format") != FORMAT:
        raise ValueError(f"{path} is not a cwc-planner sweep manifest")
    return manifest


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
