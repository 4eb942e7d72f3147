"""Parquet (Apache Arrow): the columns of the CSV export, typed, with their units in the schema.

One float64 column per component (bool for the contact states), named as in the CSV
(``time``, ``q.base_x``, ..., ``contact.right_foot``). Each field's Arrow metadata holds
``unit`` and ``description`` (its quantity's); the schema's metadata ``cwc_planner`` holds the
header as JSON (robot, problem, rate, joint names, contacts, where ``tau`` comes from).
``pandas.read_parquet(path)`` and ``polars.read_parquet(path)`` read it as a table.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.export.format import Format
from planner.files import atomic_open

if TYPE_CHECKING:
    from planner.export.samples import Samples

METADATA_KEY = b"cwc_planner"


class ParquetFormat(Format):
    name = "parquet"
    suffix = ".parquet"
    holds = "the CSV's columns, typed, units and descriptions in the Arrow schema (pandas, polars)"
    extra = "export"

    def write(self, samples: Samples, robot: Any, path: Path) -> None:
        import pyarrow as pa
        import pyarrow.parquet as pq

        descriptions = {"time": "time from the start of the motion"}
        for quantity in samples.quantities:
            descriptions.update(dict.fromkeys(quantity.columns(), quantity.description))
        fields, arrays = [], []
        for column, unit, values in samples.flat():
            array = pa.array(values)
            meta = {b"unit": unit.encode(), b"description": descriptions[column].encode()}
            fields.append(pa.field(column, array.type, nullable=False, metadata=meta))
            arrays.append(array)
        schema = pa.schema(fields, metadata={METADATA_KEY: json.dumps(samples.header).encode()})
        table = pa.Table.from_arrays(arrays, schema=schema)
        with atomic_open(path, "wb") as f:
            pq.write_table(table, f)
