"""The planner's own errors: what a user asked for that cannot be done, named.

Every error the planner raises on purpose derives from :class:`PlannerError`, which
derives from :class:`ValueError` (so ``except ValueError`` keeps working). Each carries
the offending ``name`` (a parameter, field, frame, file, ...) and, when there is one,
the offending ``value``. The CLI prints these without a traceback; any other exception
is a bug and shows its traceback.

>>> raise ProblemError("mu must be > 0", name="mu", value=-1.0)
Traceback (most recent call last):
...
planner.errors.ProblemError: mu must be > 0
"""

from __future__ import annotations

from typing import Any

_UNSET: Any = object()


class PlannerError(ValueError):
    """Base of the planner's named errors.

    Parameters
    ----------
    message
        What is wrong, in words a user understands; it should name ``name``.
    name
        The offending parameter, field, frame, robot, file, ... (``None`` if none).
    value
        The offending value, when there is one.
    """

    def __init__(self, message: str, *, name: str | None = None, value: Any = _UNSET) -> None:
        super().__init__(message)
        self.name = name
        self.value = None if value is _UNSET else value
        self.has_value = value is not _UNSET


class ProblemError(PlannerError):
    """A problem specification that cannot be transcribed: bad phase, keyframe, cost, option."""


class MarginError(ProblemError):
    """A tracking margin outside [0, 1) (:class:`planner.problem.Problem` ``margin``)."""


class RobotError(PlannerError):
    """An unknown robot, frame, contact or joint, or a robot model that does not fit."""


class ContactError(PlannerError):
    """A contact surface or cone with invalid parameters (sizes, friction, pose)."""


class ResultFileError(PlannerError):
    """A file that is not a valid cwc-planner result (or cannot be written as one)."""


class OutputError(PlannerError):
    """An output path that cannot be written (read-only, a directory, under a file)."""


class DiskFullError(OutputError):
    """A file that cannot be written because its file system is full (ENOSPC) or the user's quota
    is used up (EDQUOT); the file is left as it was, and the message says the space left."""


class SweepError(PlannerError):
    """A sweep specification or sweep store that is invalid, corrupt or locked."""


class SimulationError(PlannerError):
    """A simulation request that cannot be run (bad speed factor, push, controller)."""


class ViewerError(PlannerError):
    """A viewer that cannot be served (no free port on 127.0.0.1, a server that does not start)."""


class MissingExtraError(PlannerError):
    """A feature whose optional dependencies (an extra of ``cwc-planner``) are not installed;
    ``name`` is the extra and the message the command that installs it."""


class ExportError(PlannerError):
    """An export that cannot be written: an unknown format, a rate that gives no or too many samples."""


class CacheBusyError(PlannerError):
    """A cache that cannot be changed now: a compiler is working on it."""
