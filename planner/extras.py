"""The optional parts of the planner (the extras of ``pyproject.toml``) and the modules each
brings, checked before a feature that needs them starts.

==========  ===================================  ==============================================
extra       packages                             what needs them
==========  ===================================  ==============================================
``sim``     ``mujoco``, ``proxsuite``            ``planner simulate``, :mod:`planner.sim`
``sweep``   ``dask``, ``distributed``            ``planner sweep --scheduler``
``export``  ``pyarrow``, ``foxglove-sdk``,       ``planner export --format parquet|mcap|rrd``
            ``rerun-sdk``, ``imageio-ffmpeg``    (:mod:`planner.export`), ``planner simulate
                                                 --video`` (:mod:`planner.sim.video`)
``test``    ``playwright``                       :mod:`planner.viz.browser` (tests, images)
==========  ===================================  ==============================================

The extra ``export`` also brings ``mcap``, to read the MCAP files back in Python.

``scripts/demo`` installs the runtime only (``scripts/_venv.sh runtime``), ``scripts/test`` every
extra (``scripts/_venv.sh all``).
"""

from __future__ import annotations

import importlib.util
import shlex
import sys
from pathlib import Path

from planner.errors import MissingExtraError

DISTRIBUTION = "cwc-planner"
#: extra -> the packages of it that the planner imports
EXTRAS: dict[str, tuple[str, ...]] = {
    "sim": ("mujoco", "proxsuite"),
    "sweep": ("dask", "distributed"),
    "export": ("pyarrow", "foxglove-sdk", "rerun-sdk", "imageio-ffmpeg"),
    "test": ("playwright",),
}
#: package -> the module it is imported as, where the names differ
MODULES: dict[str, str] = {
    "foxglove-sdk": "foxglove",
    "rerun-sdk": "rerun",
    "imageio-ffmpeg": "imageio_ffmpeg",
}


def source_tree() -> Path | None:
    """The checkout the planner runs from (the directory of its ``pyproject.toml``), if any."""
    root = Path(__file__).resolve().parents[1]
    return root if (root / "pyproject.toml").is_file() else None


def install_command(extra: str) -> str:
    """The command that installs ``extra`` into the running interpreter: an editable install
    of the checkout the planner runs from, else the package from the index."""
    root = source_tree()
    target = f"{root}[{extra}]" if root is not None else f"{DISTRIBUTION}[{extra}]"
    editable = "-e " if root is not None else ""
    return f"{shlex.quote(sys.executable)} -m pip install {editable}{shlex.quote(target)}"


def missing(extra: str) -> list[str]:
    """The packages of ``extra`` whose module cannot be imported."""
    return [name for name in EXTRAS[extra] if importlib.util.find_spec(MODULES.get(name, name)) is None]


def require(extra: str, what: str) -> None:
    """Raise :class:`MissingExtraError` if a module of ``extra`` is not installed; ``what``
    names the feature that needs it (for the message)."""
    absent = missing(extra)
    if absent:
        raise MissingExtraError(
            f"{what} needs the extra {extra!r} of {DISTRIBUTION} ({', '.join(EXTRAS[extra])}); "
            f"not installed: {', '.join(absent)}. Install it with: {install_command(extra)}",
            name=extra,
        )
