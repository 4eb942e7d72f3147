"""What an export format is: a name, a file suffix, what it holds, the extra it needs, a writer.

A format's module imports only the standard library at import time (``planner --help`` lists the
formats without loading numpy or pinocchio); its writer imports what it needs.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from pathlib import Path
from typing import TYPE_CHECKING, Any

from planner.extras import require

if TYPE_CHECKING:
    from planner.export.samples import Samples


class Format(ABC):
    """An export format. ``name`` is what ``planner export --format`` takes, ``suffix`` the
    default file suffix, ``holds`` a line on what the file holds (``planner export --help``),
    ``extra`` the extra of ``cwc-planner`` its libraries come with (``None``: the standard
    library only)."""

    name: str
    suffix: str
    holds: str
    extra: str | None = None

    def check(self) -> None:
        """Raise :class:`~planner.errors.MissingExtraError` if the format's extra is not installed."""
        if self.extra is not None:
            require(self.extra, f"planner export --format {self.name}")

    @abstractmethod
    def write(self, samples: Samples, robot: Any, path: Path) -> None:
        """Write ``samples`` of ``robot`` (a :class:`robots.Robot`) to ``path``, atomically."""
