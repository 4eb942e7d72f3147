"""What a robot is built from: :class:`RobotSpec` (its files, feet, hands, posture, materials).

A spec comes from the catalogue (:mod:`robots.catalogue`), from a robot file
(:mod:`robots.robot_file`) or from a bare URDF path (:mod:`robots.sources`); all paths in
it are absolute. :func:`robots.build.build` turns it into a :class:`robots.Robot`.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

FOOT_NAMES = ("left_foot", "right_foot")
HAND_NAMES = ("left_hand", "right_hand")
CONTACT_NAMES = FOOT_NAMES + HAND_NAMES


@dataclass(frozen=True)
class RobotSpec:
    """Where a robot's files are, which links are its feet and hands, and its reference posture.

    Attributes
    ----------
    name:
        What :func:`robots.load` takes to load this robot again: a catalogue name, or the
        resolved path of the URDF or robot file.
    urdf, srdf:
        The URDF and the optional SRDF (absolute paths).
    feet:
        ``(left, right)`` links or frames of the URDF under which the soles are measured (the
        lowest flat face of their geometry; :func:`robots.measure.measure_sole`).
    description:
        One line for ``planner robots``.
    reference:
        Name of the SRDF's reference configuration used as the posture (``None``:
        ``half_sitting`` when the SRDF has it, else the neutral configuration).
    posture:
        ``{joint: angle}`` (rad or m) set over the reference configuration.
    hands:
        Optional ``(left, right)`` last links of the arms, whose z axis points from the hand back
        up the forearm; the hand pads are measured on the hand's end face along -z
        (:func:`robots.measure.measure_hand`).
    package_dirs:
        Directories searched for ``package://`` meshes (before the URDF's own ancestors,
        example-robot-data's share and ``ROS_PACKAGE_PATH``).
    sole:
        Optional ``(length, width)`` of the sole rectangle (m), overriding the measured size
        (the rectangle is then centred under the foot link's origin).
    mu, hand_mu:
        Friction coefficients of the soles and of the hands (the URDF gives none).
    kept_joints:
        Prefix of the joints kept; the others are locked at the reference posture ("" keeps all).
    """

    name: str
    urdf: Path
    feet: tuple[str, str]
    description: str = ""
    srdf: Path | None = None
    reference: str | None = None
    posture: Mapping[str, float] = field(default_factory=dict)
    hands: tuple[str, str] | None = None
    package_dirs: tuple[Path, ...] = ()
    sole: tuple[float, float] | None = None
    mu: float = 0.8
    hand_mu: float = 0.6  # the gripper's fingertips (an assumption: the URDF gives no friction)
    kept_joints: str = ""
