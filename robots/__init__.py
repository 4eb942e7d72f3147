"""Robots: ``robots.load(name)`` (the catalogue), ``robots.load("path/to/robot.toml")`` or a URDF path."""

from robots.cache import RobotCacheWarning, cache_dir
from robots.catalogue import DEFAULT, SPECS, available, share_dir
from robots.robot import Robot, RobotSource, Stance
from robots.sources import RobotChangedWarning, load, load_for
from robots.spec import FOOT_NAMES, HAND_NAMES, RobotSpec

__all__ = [
    "DEFAULT",
    "FOOT_NAMES",
    "HAND_NAMES",
    "SPECS",
    "Robot",
    "RobotCacheWarning",
    "RobotChangedWarning",
    "RobotSource",
    "RobotSpec",
    "Stance",
    "available",
    "cache_dir",
    "load",
    "load_for",
    "share_dir",
]
