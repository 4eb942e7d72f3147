"""Robot catalogue: ``robots.load("talos")`` -> :class:`Robot`."""

from robots.catalogue import DEFAULT, FOOT_NAMES, SPECS, Robot, available, load, share_dir

__all__ = ["DEFAULT", "FOOT_NAMES", "SPECS", "Robot", "available", "load", "share_dir"]
