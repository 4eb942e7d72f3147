"""A loaded robot: :class:`Robot` (pinocchio model, contact surfaces, reference posture) with the
helpers a script needs (:meth:`Robot.com`, :meth:`Robot.placement`, :meth:`Robot.stance`,
:attr:`Robot.leg_length`), and :class:`RobotSource`, the record of the files it was built from."""

from __future__ import annotations

import functools
import hashlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from planner.contact import ContactSurface
from planner.errors import RobotError
from planner.kinematics import foothold_of


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of a file's bytes."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


@dataclass(frozen=True)
class RobotSource:
    """The files a robot that is not in the catalogue was built from, with their SHA-256.

    Attributes
    ----------
    path:
        What :func:`robots.load` was given, resolved: the robot file, or the URDF.
    urdf, urdf_sha256:
        The URDF and the SHA-256 of its bytes.
    robot_file, robot_file_sha256:
        The robot file (TOML) and its SHA-256, ``None`` for a robot loaded from a bare URDF.
    """

    path: str
    urdf: str
    urdf_sha256: str
    robot_file: str | None = None
    robot_file_sha256: str | None = None

    @classmethod
    def of(cls, urdf: Path, robot_file: Path | None = None) -> RobotSource:
        """The record of ``urdf`` (and ``robot_file``) as they are now on disk."""
        return cls(
            path=str(robot_file or urdf),
            urdf=str(urdf),
            urdf_sha256=sha256_of(urdf),
            robot_file=None if robot_file is None else str(robot_file),
            robot_file_sha256=None if robot_file is None else sha256_of(robot_file),
        )

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready fields (the ``robot_source`` of a result file)."""
        return {key: value for key, value in self.__dict__.items() if value is not None}

    @classmethod
    def from_dict(cls, record: dict[str, Any]) -> RobotSource:
        """Inverse of :meth:`as_dict` (:class:`RobotError` naming the field of a bad record)."""
        keys = ("path", "urdf", "urdf_sha256", "robot_file", "robot_file_sha256")
        required = keys[:3]
        if not isinstance(record, dict) or not all(isinstance(record.get(k), str) for k in required):
            raise RobotError(
                f"robot_source must be an object with the strings {', '.join(required)}",
                name="robot_source",
                value=record,
            )
        unknown = sorted(set(record) - set(keys))
        if unknown or not all(isinstance(record.get(k), str | None) for k in keys[3:]):
            raise RobotError(f"robot_source has bad fields ({', '.join(unknown) or 'robot_file'})",
                             name="robot_source", value=record)  # fmt: skip
        return cls(**record)


@dataclass(frozen=True)
class Stance:
    """Where a robot's feet are in its reference posture (:meth:`Robot.stance`).

    Attributes
    ----------
    footholds:
        ``{foot: (x, y, yaw)}`` of each sole's centre on the ground (m, rad).
    midpoint:
        ``(x, y)`` midway between the two soles' centres (m).
    width:
        Distance between the soles' centres, in m (the stance width, centre to centre).
    """

    footholds: dict[str, np.ndarray]
    midpoint: np.ndarray
    width: float


@dataclass(frozen=True)
class Robot:
    """A legged robot: pinocchio models, contact surfaces, reference posture and limits.

    Attributes
    ----------
    name:
        What :func:`robots.load` takes to load it again: the catalogue name, or the resolved
        path of its URDF or robot file (``Solution.robot``).
    model:
        pinocchio model (free-flyer root; one frame per contact, named like the contact:
        ``left_foot``, ``right_foot``, and ``left_hand``/``right_hand`` for robots with hands).
    visual_model, collision_model:
        pinocchio geometry models, read from the URDF when first used.
    contacts:
        ``{"left_foot": ContactSurface, "right_foot": ContactSurface}``, then
        ``left_hand``/``right_hand`` (kind ``"hand"``) for robots with hands (Talos).
    q0:
        Reference configuration (nq,), both soles flat at z = 0.
    urdf_path, package_dirs:
        The URDF and the directories its ``package://`` meshes are read from.
    locked:
        ``{joint: angle}`` (rad or m) of the URDF joints this model holds fixed (a reduced
        model such as ``talos_legs``); empty when every URDF joint is a joint of ``model``.
    renamed_frames:
        ``{urdf name: model name}`` of the URDF frames renamed ``urdf/<name>`` because they had
        a contact's name (example-robot-data's human has links ``left_foot``, ``right_foot``).
    source:
        The catalogue name, or a :class:`RobotSource` (the files and their SHA-256).
    """

    name: str
    model: pin.Model
    contacts: dict[str, ContactSurface]
    q0: np.ndarray
    urdf_path: Path
    package_dirs: tuple[Path, ...]
    locked: dict[str, float] = field(default_factory=dict)
    renamed_frames: dict[str, str] = field(default_factory=dict)
    source: str | RobotSource = ""

    @functools.cached_property
    def visual_model(self) -> pin.GeometryModel:
        return self._geometry(pin.GeometryType.VISUAL)

    @functools.cached_property
    def collision_model(self) -> pin.GeometryModel:
        return self._geometry(pin.GeometryType.COLLISION)

    def _geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        return read_geometry(self.model, self.urdf_path, kind, self.package_dirs, self.renamed_frames)

    @property
    def feet(self) -> list[str]:
        """Names of the contacts that are feet (``kind == "foot"``), in the robot's order."""
        return [name for name, surface in self.contacts.items() if surface.kind == "foot"]

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def mass(self) -> float:
        """Total mass in kg."""
        return float(pin.computeTotalMass(self.model))

    @property
    def joint_names(self) -> list[str]:
        """Names of the actuated joints, in the order of ``v[6:]``."""
        return list(self.model.names[2:])

    @property
    def q_min(self) -> np.ndarray:
        """Lower joint position limits (nq - 7,), in rad or m."""
        return np.array(self.model.lowerPositionLimit[7:])

    @property
    def q_max(self) -> np.ndarray:
        """Upper joint position limits (nq - 7,), in rad or m."""
        return np.array(self.model.upperPositionLimit[7:])

    @property
    def v_max(self) -> np.ndarray:
        """Joint velocity limits (nv - 6,), in rad/s or m/s."""
        return np.array(self.model.velocityLimit[6:])

    @property
    def tau_max(self) -> np.ndarray:
        """Joint torque limits (nv - 6,), in N m or N."""
        return np.array(self.model.effortLimit[6:])

    def frame_id(self, frame: str) -> int:
        """Index of a frame, with an error that names it when it does not exist."""
        if not isinstance(frame, str) or not self.model.existFrame(frame):
            renamed = self.renamed_frames.get(frame) if isinstance(frame, str) else None
            hint = f" (the URDF's {frame!r} is {renamed!r} here)" if renamed else ""
            raise RobotError(f"robot {self.name!r} has no frame {frame!r}{hint}", name="frame", value=frame)
        return self.model.getFrameId(frame)

    def joint_index(self, joint: str) -> int:
        """Index of an actuated joint in ``q`` (its first coordinate)."""
        if not isinstance(joint, str) or not self.model.existJointName(joint) or joint == "root_joint":
            raise RobotError(
                f"robot {self.name!r} has no joint {joint!r}; joints: {', '.join(self.joint_names)}",
                name="joint",
                value=joint,
            )
        return self.model.idx_qs[self.model.getJointId(joint)]

    # ------------------------------------------------------------ helpers for scripts
    def _configuration(self, q: np.ndarray | None) -> np.ndarray:
        if q is None:
            return self.q0
        q = np.asarray(q, dtype=float)
        if q.shape != (self.nq,) or not np.all(np.isfinite(q)):
            raise RobotError(
                f"q must be {self.nq} finite numbers (nq of {self.name!r})", name="q", value=q.shape
            )
        return q

    def com(self, q: np.ndarray | None = None) -> np.ndarray:
        """Centre of mass (3,) in the world frame, in m, at ``q`` (default :attr:`q0`)."""
        return np.array(pin.centerOfMass(self.model, self.model.createData(), self._configuration(q)))

    def placement(self, frame: str, q: np.ndarray | None = None) -> pin.SE3:
        """World placement of ``frame`` (a contact's name or any frame) at ``q`` (default :attr:`q0`);
        ``.translation`` (m) and ``.rotation`` of the result."""
        fid = self.frame_id(frame)
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self._configuration(q))
        return pin.SE3(data.oMf[fid])

    def stance(self) -> Stance:
        """The feet's footholds in :attr:`q0`, their midpoint and the stance width."""
        footholds = {foot: foothold_of(self.placement(foot)) for foot in self.feet}
        left, right = (footholds[f][:2] for f in self.feet[:2])
        return Stance(footholds, (left + right) / 2, float(np.linalg.norm(left - right)))

    @functools.cached_property
    def leg_length(self) -> float:
        """Hip-to-sole height in :attr:`q0`, in m (mean of the legs): the height above its sole of
        each leg's hip, its first joint below the joint where the two legs' chains part."""
        data = self.model.createData()
        pin.framesForwardKinematics(self.model, data, self.q0)
        hips = hip_joints(self.model, [self.frame_id(f) for f in self.feet[:2]], self.name)
        heights = [
            data.oMi[hip].translation[2] - data.oMf[self.frame_id(foot)].translation[2]
            for hip, foot in zip(hips, self.feet[:2], strict=True)
        ]
        return float(np.mean(heights))


def hip_joints(model: pin.Model, feet: list[int], name: str) -> tuple[int, int]:
    """The hips of two feet (frame indices): on each foot's chain of joints, the first joint
    below the joint where the chains part.

    Raises
    ------
    RobotError
        If one foot is on the other's chain.
    """
    chains = [list(model.supports[model.frames[f].parentJoint]) for f in feet]
    part = next((i for i, (a, b) in enumerate(zip(*chains, strict=False)) if a != b), None)
    if part is None:  # a leg is locked whole (its foot moves with the base), or the feet share a chain
        raise RobotError(f"the feet of {name!r} are not on two legs (robot file keys `feet`, `kept_joints`)",
                         name="feet")  # fmt: skip
    return chains[0][part], chains[1][part]


def read_geometry(
    model: pin.Model,
    urdf: Path,
    kind: pin.GeometryType,
    package_dirs: tuple[Path, ...],
    renamed_frames: dict[str, str] | None = None,
) -> pin.GeometryModel:
    """Geometry of ``kind`` read from ``urdf``; objects keep their parent frame index, which the
    contact frames (added at the end of the model's frames) do not move. URDF frames renamed
    for a contact are read under their URDF name (pinocchio finds links among body frames only,
    so the contact frame of the same name does not clash)."""
    if renamed_frames:
        model = pin.Model(model)
        for urdf_name, name in renamed_frames.items():
            model.frames[model.getFrameId(name)].name = urdf_name
    return pin.buildGeomFromUrdf(model, str(urdf), kind, package_dirs=[str(d) for d in package_dirs])
