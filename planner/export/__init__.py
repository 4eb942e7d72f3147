"""Exports of a planned motion at a control rate, for controllers and log viewers.

:func:`export` samples a :class:`~planner.solution.Solution` at ``rate`` Hz
(:func:`~planner.export.samples.control_samples`) and writes it in one of :data:`FORMATS`, each
a :class:`~planner.export.format.Format` in its own module; ``docs/export.md`` says what each
file holds and how to open it. CSV, JSON and ``joint_trajectory`` need the standard library
only; Parquet, MCAP and Rerun need the extra ``export`` (``pyarrow``, ``foxglove-sdk``,
``rerun-sdk``). Every file is written atomically.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from planner.errors import ExportError
from planner.export.csv_file import CsvFormat
from planner.export.format import Format
from planner.export.joint_trajectory import JointTrajectoryFormat
from planner.export.json_file import JsonFormat
from planner.export.mcap_file import McapFormat
from planner.export.parquet_file import ParquetFormat
from planner.export.rerun_file import RerunFormat

FORMATS: dict[str, Format] = {
    fmt.name: fmt
    for fmt in (
        CsvFormat(), ParquetFormat(), JsonFormat(), JointTrajectoryFormat(), McapFormat(), RerunFormat()
    )
}  # fmt: skip
"""The export formats by name (``planner export --format``)."""


def format_named(name: str) -> Format:
    """The format called ``name`` (a key of :data:`FORMATS`).

    Raises
    ------
    ExportError
        If no format has that name (the message lists them).
    """
    from planner import checks

    return FORMATS[checks.one_of("format", name, FORMATS, ExportError)]


def default_path(result: str | Path, name: str) -> Path:
    """Where ``planner export RESULT --format NAME`` writes without ``--out``: beside the result,
    its suffix replaced by the format's."""
    return Path(result).with_suffix(format_named(name).suffix)


def export(solution: Any, path: str | Path, fmt: str, rate: float, robot: Any = None) -> Any:
    """Write ``solution`` sampled at ``rate`` Hz to ``path`` in the format ``fmt``; returns the
    :class:`~planner.export.samples.Samples` written.

    ``robot`` is the solution's (``robots.load_for(solution.robot, solution.robot_source)`` if
    not given).

    Raises
    ------
    ExportError
        An unknown format; a rate that is not a positive number or gives too many samples.
    MissingExtraError
        If the format's extra is not installed.
    """
    from planner.export.samples import control_samples, sample_times

    chosen = format_named(fmt)
    chosen.check()
    sample_times(float(solution.t[0]), float(solution.t[-1]), rate)  # the rate, before the robot loads
    if robot is None:
        import robots

        robot = robots.load_for(solution.robot, solution.robot_source)
    samples = control_samples(solution, robot, rate)
    chosen.write(samples, robot, Path(path))
    return samples


__all__ = ["FORMATS", "Format", "default_path", "export", "format_named"]
