"""A problem written by the user: a Python file given by its path, executed as a module.

:func:`problems.load_module` routes a path here; the module is then used exactly as a
catalogued problem's (:func:`problems.parameters`, :func:`problems.describe`,
:func:`problems.build`).
"""

from __future__ import annotations

import hashlib
import importlib.util
import sys
import traceback
import types
from pathlib import Path

from planner.errors import ProblemError

_LOADED: dict[tuple[str, int, int], types.ModuleType] = {}


def load_script(given: str) -> types.ModuleType:
    """The module of the script at path ``given``, executed once per content (its resolved
    path, size and modification time).

    Raises
    ------
    ProblemError
        For a missing file, one that is not Python, one whose execution raises (naming the
        exception and the script's line) or one without a ``build()`` function.
    """
    path = Path(given).expanduser().resolve()
    try:
        stat = path.stat()
    except OSError as exc:
        raise ProblemError(f"problem script {given}: {exc.strerror or exc}", name="problem",
                           value=given) from None  # fmt: skip
    if not path.is_file():
        raise ProblemError(f"problem script {given} is not a file", name="problem", value=given)
    key = (str(path), stat.st_size, stat.st_mtime_ns)
    if key not in _LOADED:
        _LOADED[key] = _execute(path, given)
    return _LOADED[key]


def _execute(path: Path, given: str) -> types.ModuleType:
    """Execute the script at ``path`` as a module of its own (registered in ``sys.modules``,
    as dataclasses and pickling need) and check that it has a ``build()``."""
    name = f"_problem_script_{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
    spec = importlib.util.spec_from_file_location(name, path)
    if spec is None or spec.loader is None:
        raise ProblemError(f"problem script {given} cannot be loaded as Python (its name must end in .py)",
                           name="problem", value=given)  # fmt: skip
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as exc:
        del sys.modules[name]
        raise ProblemError(f"problem script {given} failed to load: {failure(exc, path)}", name="problem",
                           value=given) from exc  # fmt: skip
    if not callable(getattr(module, "build", None)):
        del sys.modules[name]
        raise ProblemError(f"problem script {given} has no build(**params) -> Problem function",
                           name="problem", value=given)  # fmt: skip
    return module


def failure(exc: BaseException, path: Path) -> str:
    """An exception in words, with the last line of ``path`` it was raised through (if any)."""
    line = exc.lineno if isinstance(exc, SyntaxError) and Path(exc.filename or "") == path else None
    for frame in traceback.extract_tb(exc.__traceback__):
        if Path(frame.filename) == path:
            line = frame.lineno
    return f"{type(exc).__name__}: {exc}" + (f" (line {line})" if line is not None else "")
