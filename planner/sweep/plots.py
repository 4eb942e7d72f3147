"""Plots of a sweep's outcomes: a metric over one parameter, or over two as a heatmap.

One parameter: a line with markers through the solved cases, one line per combination of
the other swept parameters; failed cases as red crosses (at their value when they have one,
else on the bottom edge). Two parameters: a heatmap when both are grid axes (failed cells
hatched and crossed; the mean where other parameters vary), a scatter coloured by the metric
otherwise. ``metric="success"`` plots all cases (a success map). Files are PNG and PDF,
written atomically.
"""

from __future__ import annotations

import io
import math
import os
from collections import defaultdict
from pathlib import Path
from typing import Any

from planner.errors import SweepError
from planner.files import atomic_write
from planner.sweep.store import read_manifest, read_results


def swept(manifest: dict[str, Any]) -> tuple[list[str], set[str]]:
    """The swept parameter names of a sweep directory (in order) and those from grid axes."""
    names: dict[str, None] = {}
    grid: set[str] = set()
    for spec in manifest["specs"]:
        names.update(dict.fromkeys(spec["grid"]))
        names.update(dict.fromkeys(spec["random"]))
        grid.update(spec["grid"])
    grid -= {n for spec in manifest["specs"] for n in spec["random"]}
    return list(names), grid


def plot_sweep(
    directory: str | os.PathLike,
    metric: str = "objective",
    x: str | None = None,
    y: str | None = None,
    out: str | os.PathLike | None = None,
) -> list[Path]:
    """Plot ``metric`` of the sweep in ``directory`` over ``x`` (and ``y``); returns the files.

    ``x`` defaults to the only swept parameter, ``x, y`` to the two; with more, name them.
    Files go to ``out`` (default ``DIR/plots``) as ``<metric>_vs_<x>[_<y>].png/.pdf``.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    directory = Path(directory)
    manifest = read_manifest(directory)
    names, grid = swept(manifest)
    rows = read_results(directory)
    if not rows:
        raise SweepError(f"no results in {directory} yet", name=str(directory))
    if x is None:
        if len(names) > 2:
            raise SweepError(f"the sweep varies {', '.join(names)}: choose --x (and --y)", name="x")
        x, y = (names + [None])[:2]
    for name in (x, y, metric):
        if name is not None and name not in rows[0]:
            raise SweepError(
                f"no column {name!r} in {directory / 'results.csv'}; columns: {', '.join(rows[0])}",
                name=name,
            )
    others = [n for n in names if n not in (x, y)]
    fig, ax = plt.subplots(figsize=(6.4, 4.4), layout="constrained")
    if y is None:
        _line(ax, rows, metric, x, others)
    elif x in grid and y in grid:
        _heatmap(fig, ax, rows, metric, x, y)
    else:
        _scatter(fig, ax, rows, metric, x, y)
    ax.set_title(f"{manifest['problem']}: {metric}")
    stem = f"{metric}_vs_{x}" + (f"_{y}" if y else "")
    out = Path(out) if out else directory / "plots"
    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for fmt in ("png", "pdf"):
        buffer = io.BytesIO()
        fig.savefig(buffer, format=fmt, dpi=150)
        path = out / f"{stem}.{fmt}"
        atomic_write(path, buffer.getvalue())
        paths.append(path)
    plt.close(fig)
    return paths


def _value(row: dict[str, Any], metric: str) -> float:
    value = row.get(metric)
    if isinstance(value, bool):
        return float(value)
    return float(value) if isinstance(value, (int, float)) else math.nan


def _counts(row: dict[str, Any], metric: str) -> bool:
    """Whether a row's metric is plotted as a result (success maps count every case)."""
    return metric == "success" or row["outcome"] == "solved"


def _line(ax, rows: list[dict[str, Any]], metric: str, x: str, others: list[str]) -> None:
    groups: dict[tuple, list[dict[str, Any]]] = defaultdict(list)
    for row in rows:
        groups[tuple(row.get(n) for n in others)].append(row)
    for key, group in sorted(groups.items(), key=lambda item: str(item[0])):
        good = sorted((r for r in group if _counts(r, metric)), key=lambda r: r[x])
        label = ", ".join(f"{n}={v}" for n, v in zip(others, key, strict=True)) or None
        ax.plot([r[x] for r in good], [_value(r, metric) for r in good], "o-", label=label)
    failed = [r for r in rows if not _counts(r, metric)]
    at_value = [r for r in failed if math.isfinite(_value(r, metric))]
    no_value = [r for r in failed if not math.isfinite(_value(r, metric))]
    if at_value:
        ax.plot(
            [r[x] for r in at_value], [_value(r, metric) for r in at_value], "rx", ms=9, mew=2, label="failed"
        )
    if no_value:
        ax.plot(
            [r[x] for r in no_value],
            [0.02] * len(no_value),
            "rx",
            ms=9,
            mew=2,
            clip_on=False,
            transform=ax.get_xaxis_transform(),
            label="failed (no value)",
        )
    ax.set_xlabel(x)
    ax.set_ylabel(metric)
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[1]:
        ax.legend(fontsize="small")


def _heatmap(fig, ax, rows: list[dict[str, Any]], metric: str, x: str, y: str) -> None:
    import numpy as np

    xs = sorted({r[x] for r in rows})
    ys = sorted({r[y] for r in rows})
    sums = np.zeros((len(ys), len(xs)))
    counts = np.zeros_like(sums)
    failed = np.zeros_like(sums, dtype=bool)
    for row in rows:
        i, j = ys.index(row[y]), xs.index(row[x])
        if _counts(row, metric) and math.isfinite(_value(row, metric)):
            sums[i, j] += _value(row, metric)
            counts[i, j] += 1
        else:
            failed[i, j] = True
    values = np.ma.masked_where(counts == 0, sums / np.maximum(counts, 1))
    image = ax.imshow(values, origin="lower", aspect="auto", cmap="viridis")
    fig.colorbar(image, ax=ax, label=metric)
    for i, j in zip(*np.nonzero(failed & (counts == 0)), strict=True):
        ax.add_patch(_hatched(j, i))
        ax.text(j, i, "x", ha="center", va="center", color="red", fontsize=14, fontweight="bold")
    ax.set_xticks(range(len(xs)), [f"{v:g}" if isinstance(v, float) else str(v) for v in xs])
    ax.set_yticks(range(len(ys)), [f"{v:g}" if isinstance(v, float) else str(v) for v in ys])
    ax.set_xlabel(x)
    ax.set_ylabel(y)


def _hatched(j: int, i: int):
    from matplotlib.patches import Rectangle

    return Rectangle((j - 0.5, i - 0.5), 1, 1, fill=False, hatch="//", edgecolor="red", lw=0)


def _scatter(fig, ax, rows: list[dict[str, Any]], metric: str, x: str, y: str) -> None:
    good = [r for r in rows if _counts(r, metric)]
    failed = [r for r in rows if not _counts(r, metric)]
    points = ax.scatter(
        [r[x] for r in good], [r[y] for r in good], c=[_value(r, metric) for r in good], cmap="viridis"
    )
    fig.colorbar(points, ax=ax, label=metric)
    if failed:
        ax.plot([r[x] for r in failed], [r[y] for r in failed], "rx", ms=9, mew=2, label="failed")
        ax.legend(fontsize="small")
    ax.set_xlabel(x)
    ax.set_ylabel(y)
