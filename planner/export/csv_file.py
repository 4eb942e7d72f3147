"""CSV: one row per sample, one column per component (standard library only).

The file opens with ``#`` lines: what it is (robot, problem, rate, where ``tau`` comes from),
one line per quantity (its description), and last ``# units: s,m,...``, one unit per column.
Then the header row (``time``, ``q.base_x``, ..., ``contact.right_foot``) and the rows;
``nan`` where a CoP is undefined, ``true``/``false`` for the contact states. pandas reads it
with ``pandas.read_csv(path, comment="#")``.
"""

from __future__ import annotations

import csv
import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.export.format import Format
from planner.files import atomic_open

if TYPE_CHECKING:
    from planner.export.samples import Samples

UNITS = "# units: "


def cell(value: float | bool) -> str:
    """A value as CSV text: ``repr`` of a float (exact round trip), ``true``/``false``."""
    if isinstance(value, bool):
        return "true" if value else "false"
    return repr(value)


class CsvFormat(Format):
    name = "csv"
    suffix = ".csv"
    holds = "one row per sample, a column per component; units and conventions in '#' lines"

    def write(self, samples: Samples, robot: Any, path: Path) -> None:
        flat = samples.flat()
        with atomic_open(path, "w") as f:
            f.write(f"# cwc-planner trajectory: {json.dumps(samples.header)}\n")
            for quantity in samples.quantities:
                f.write(f"# {quantity.name}: {quantity.description}\n")
            f.write(UNITS + ",".join(unit for _, unit, _ in flat) + "\n")
            writer = csv.writer(f, lineterminator="\n")
            writer.writerow([column for column, _, _ in flat])
            columns = [values.tolist() for _, _, values in flat]
            for row in zip(*columns, strict=True):
                writer.writerow([cell(value) for value in row])
