"""JSON: the header and every quantity with its components, units and values (standard library).

::

    {"format": "cwc-planner-trajectory", "format_version": 1, "header": {...},
     "time": [0.0, 0.01, ...],
     "quantities": {"q": {"components": [...], "units": [...], "description": "...",
                          "values": [[...], ...]},                    # one row per sample
                    "wrench_sole": {"left_foot": {...}, ...}, ...}}

Quantities nest by their key (``wrench_sole`` -> ``left_foot``); an undefined CoP is ``null``.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.export.format import Format
from planner.files import atomic_open

if TYPE_CHECKING:
    import numpy as np

    from planner.export.samples import Quantity, Samples

FORMAT = "cwc-planner-trajectory"


def json_values(values: np.ndarray) -> list:
    """Rows of ``values`` as JSON-ready lists: floats (NaN as ``None``) or bools."""
    if values.dtype == bool:
        return values.tolist()
    return [[None if math.isnan(x) else x for x in row] for row in values.tolist()]


def nest(tree: dict[str, Any], key: tuple[str, ...], value: Any) -> None:
    """Set ``tree[key[0]][key[1]]... = value``, making the levels."""
    for part in key[:-1]:
        tree = tree.setdefault(part, {})
    tree[key[-1]] = value


def quantity_record(quantity: Quantity) -> dict[str, Any]:
    return {
        "components": list(quantity.components),
        "units": list(quantity.units),
        "description": quantity.description,
        "values": json_values(quantity.values),
    }


class JsonFormat(Format):
    name = "json"
    suffix = ".json"
    holds = "header and every quantity with its components, units and values (rows per sample)"

    def write(self, samples: Samples, robot: Any, path: Path) -> None:
        quantities: dict[str, Any] = {}
        for quantity in samples.quantities:
            nest(quantities, quantity.key, quantity_record(quantity))
        document = {
            "format": FORMAT,
            "format_version": samples.header["format_version"],
            "header": samples.header,
            "time": samples.t.tolist(),
            "quantities": quantities,
        }
        with atomic_open(path, "w") as f:
            json.dump(document, f, allow_nan=False)
