"""Humanoids of example-robot-data, by name: ``robots.load("talos")``.

example-robot-data 6.0.0 on PyPI ships the URDF/SRDF files and meshes under
``cmeel.prefix/share/example-robot-data/robots`` but no Python loader, so this module
finds them itself. :data:`SPECS` holds their specs with paths relative to that
``robots`` directory; :func:`spec` resolves them. The robots are built like any other
(:mod:`robots.build`): a free-flyer root, one contact frame per foot (``left_foot``,
``right_foot``) at the centre of the sole measured from the collision geometry, hand
contacts for Talos, and a reference posture ``q0`` (the SRDF's ``half_sitting``) with
both soles flat on the ground plane z = 0.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from planner.errors import RobotError
from robots.packages import example_robot_data_share
from robots.spec import RobotSpec

SPECS: dict[str, RobotSpec] = {
    spec.name: spec
    for spec in (
        RobotSpec(
            "talos",
            Path("talos_data/robots/talos_reduced.urdf"),
            ("left_sole_link", "right_sole_link"),
            "PAL Robotics TALOS (reduced: no grippers), 1.75 m",
            Path("talos_data/srdf/talos.srdf"),
            hands=("arm_left_7_link", "arm_right_7_link"),
        ),
        RobotSpec(
            "romeo",
            Path("romeo_description/urdf/romeo_small.urdf"),
            ("l_sole", "r_sole"),
            "SoftBank Romeo (small), 1.4 m",
            Path("romeo_description/srdf/romeo_small.srdf"),
        ),
        RobotSpec(
            "alexander",
            Path("alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf"),
            ("LEFT_FOOT", "RIGHT_FOOT"),
            "Boardwalk Robotics Alexander (lower body), 1.1 m",
            Path("alexander_description/srdf/alexander.srdf"),
        ),
        RobotSpec(
            "g1",
            Path("g1_description/urdf/g1_29dof_rev_1_0.urdf"),
            ("left_ankle_roll_link", "right_ankle_roll_link"),
            "Unitree G1 (29 DoF), 1.3 m",
            posture={
                f"{side}_{joint}": angle
                for side in ("left", "right")
                for joint, angle in (
                    ("hip_pitch_joint", -0.3),
                    ("knee_joint", 0.6),
                    ("ankle_pitch_joint", -0.3),
                )
            },
        ),
        RobotSpec(
            "talos_legs",
            Path("talos_data/robots/talos_reduced.urdf"),
            ("left_sole_link", "right_sole_link"),
            "PAL Robotics TALOS, legs only (torso, arms, head locked at half_sitting), 18 DoF",
            Path("talos_data/srdf/talos.srdf"),
            kept_joints="leg_",
        ),
    )
}

DEFAULT = "talos"


def available() -> list[str]:
    """Names of the catalogued robots."""
    return list(SPECS)


def share_dir() -> Path:
    """The ``share`` directory holding ``example-robot-data/robots``."""
    share = example_robot_data_share()
    if share is None:
        raise FileNotFoundError(
            "example-robot-data is not installed: no cmeel.prefix/share/example-robot-data/robots "
            "on sys.path (pip install example-robot-data==6.0.0)"
        )
    return share


def spec(name: str) -> RobotSpec:
    """The spec of a catalogued robot, its paths absolute.

    Raises
    ------
    RobotError
        If ``name`` is not in the catalogue; the message lists the available robots.
    """
    if not isinstance(name, str) or name not in SPECS:
        raise RobotError(
            f"unknown robot {name!r}; available: {', '.join(available())} (or a URDF or robot file path)",
            name="robot",
            value=name,
        )
    entry, share = SPECS[name], share_dir()
    robots_dir = share / "example-robot-data" / "robots"
    srdf = None if entry.srdf is None else robots_dir / entry.srdf
    return replace(entry, urdf=robots_dir / entry.urdf, srdf=srdf, package_dirs=(share,))
