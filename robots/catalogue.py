"""Humanoids of example-robot-data, loaded into pinocchio with contact surfaces.

example-robot-data 6.0.0 on PyPI ships the URDF/SRDF files and meshes under
``cmeel.prefix/share/example-robot-data/robots`` but no Python loader, so this
module finds them itself. Each robot gets:

* a free-flyer root joint (``q = [x y z qx qy qz qw, joints]``);
* one contact frame per foot, ``left_foot`` and ``right_foot``, added to the model
  at the centre of the sole rectangle measured from the URDF's collision geometry
  (the lowest face of the foot), oriented like the foot's sole frame;
* for robots with hands in the spec (Talos), one contact frame per hand,
  ``left_hand`` and ``right_hand`` (:func:`_measure_hand`);
* a reference posture ``q0`` (the SRDF's ``half_sitting`` when there is one),
  corrected by a small inverse kinematics so that both soles lie flat on the
  ground plane z = 0.

Only the kinematic model, ``q0`` and the contacts are built on load; the geometry
models (meshes) are read when first used (the viewer, the simulator): the visual
meshes were 83 % of a Talos load. The built ``(model, q0, contacts)`` is cached as a
pickle under ``$XDG_CACHE_HOME/cwc-planner/robots`` (default ``~/.cache``), keyed by
the sha256 of the URDF and SRDF bytes, the code that builds the robot, the pinocchio
version and the robot's spec; an unreadable entry is rebuilt.
"""

from __future__ import annotations

import functools
import hashlib
import inspect
import os
import pickle
import sys
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
import pinocchio as pin

from planner.contact import ContactSurface
from planner.errors import RobotError
from planner.files import atomic_write
from planner.kinematics import foothold_of, foothold_placement, solve_ik

FOOT_NAMES = ("left_foot", "right_foot")
HAND_NAMES = ("left_hand", "right_hand")


@dataclass(frozen=True)
class RobotSpec:
    """Where a robot's files are and how its feet are named.

    ``sole_frames`` are existing frames of the URDF (or links) whose orientation
    is the sole's; the contact frames are placed below them on the sole face.
    ``hand_frames`` (optional) are the last links of the arms, whose z axis points from
    the hand back up the forearm; the hand contact frames are placed on the hand's end
    face along their -z axis (:func:`_measure_hand`), with ``hand_mu``.
    """

    name: str
    description: str
    urdf: str
    srdf: str | None
    sole_frames: tuple[str, str]
    mu: float = 0.8
    posture: dict[str, float] = field(default_factory=dict)
    kept_joints: str = ""  # prefix of the joints kept; the others are locked at the reference posture
    hand_frames: tuple[str, str] | None = None
    hand_mu: float = 0.6  # the gripper's fingertips (an assumption: the URDF gives no friction)


SPECS: dict[str, RobotSpec] = {
    spec.name: spec
    for spec in (
        RobotSpec(
            "talos",
            "PAL Robotics TALOS (reduced: no grippers), 1.75 m",
            "talos_data/robots/talos_reduced.urdf",
            "talos_data/srdf/talos.srdf",
            ("left_sole_link", "right_sole_link"),
            hand_frames=("arm_left_7_link", "arm_right_7_link"),
        ),
        RobotSpec(
            "romeo",
            "SoftBank Romeo (small), 1.4 m",
            "romeo_description/urdf/romeo_small.urdf",
            "romeo_description/srdf/romeo_small.srdf",
            ("l_sole", "r_sole"),
        ),
        RobotSpec(
            "alexander",
            "Boardwalk Robotics Alexander (lower body), 1.1 m",
            "alexander_description/urdf/alexander_v1.lowerBodyOnly.urdf",
            "alexander_description/srdf/alexander.srdf",
            ("LEFT_FOOT", "RIGHT_FOOT"),
        ),
        RobotSpec(
            "g1",
            "Unitree G1 (29 DoF), 1.3 m",
            "g1_description/urdf/g1_29dof_rev_1_0.urdf",
            None,
            ("left_ankle_roll_link", "right_ankle_roll_link"),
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
            "PAL Robotics TALOS, legs only (torso, arms, head locked at half_sitting), 18 DoF",
            "talos_data/robots/talos_reduced.urdf",
            "talos_data/srdf/talos.srdf",
            ("left_sole_link", "right_sole_link"),
            kept_joints="leg_",
        ),
    )
}

DEFAULT = "talos"


def share_dir() -> Path:
    """The ``share`` directory holding ``example-robot-data/robots``."""
    for prefix in (Path(p) for p in sys.path if p):
        candidate = prefix / "cmeel.prefix" / "share"
        if (candidate / "example-robot-data" / "robots").is_dir():
            return candidate
    raise FileNotFoundError(
        "example-robot-data is not installed: no cmeel.prefix/share/example-robot-data/robots "
        "on sys.path (pip install example-robot-data==6.0.0)"
    )


@dataclass(frozen=True)
class Robot:
    """A humanoid: pinocchio models, contact surfaces, reference posture and limits.

    Attributes
    ----------
    model:
        pinocchio model (free-flyer root; contact frames ``left_foot``/``right_foot`` added).
    visual_model, collision_model:
        pinocchio geometry models, read from the URDF when first used.
    contacts:
        ``{"left_foot": ContactSurface, "right_foot": ContactSurface}``, then
        ``left_hand``/``right_hand`` (kind ``"hand"``) for robots with hands (Talos).
    q0:
        Reference configuration (nq,), both soles flat at z = 0.
    locked:
        ``{joint: angle}`` (rad or m) of the URDF joints this model holds fixed (a reduced
        model such as ``talos_legs``); empty when every URDF joint is a joint of ``model``.
    """

    name: str
    model: pin.Model
    contacts: dict[str, ContactSurface]
    q0: np.ndarray
    urdf_path: Path
    package_dirs: tuple[Path, ...]
    locked: dict[str, float] = field(default_factory=dict)

    @functools.cached_property
    def visual_model(self) -> pin.GeometryModel:
        return self._geometry(pin.GeometryType.VISUAL)

    @functools.cached_property
    def collision_model(self) -> pin.GeometryModel:
        return self._geometry(pin.GeometryType.COLLISION)

    def _geometry(self, kind: pin.GeometryType) -> pin.GeometryModel:
        return _geometry(self.model, self.urdf_path, kind, self.package_dirs)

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
            raise RobotError(f"robot {self.name!r} has no frame {frame!r}", name="frame", value=frame)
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


def available() -> list[str]:
    """Names of the catalogued robots."""
    return list(SPECS)


def load(name: str = DEFAULT) -> Robot:
    """Load a catalogued robot (cached: treat the returned object as read-only).

    Raises
    ------
    RobotError
        If ``name`` is not in the catalogue; the message lists the available robots.
    """
    if not isinstance(name, str) or name not in SPECS:
        raise RobotError(
            f"unknown robot {name!r}; available: {', '.join(available())}", name="robot", value=name
        )
    return _load(name)


@functools.cache
def _load(name: str) -> Robot:
    spec = SPECS[name]
    share = share_dir()
    urdf, srdf = _files(spec, share)
    entry = cache_dir() / f"{name}-{_cache_key(spec, urdf, srdf)}.pickle"
    try:
        model, q0, contacts, locked = pickle.loads(entry.read_bytes())
    except Exception:  # a missing, truncated or corrupt entry (unpickling raises many types): rebuild
        return _cached(build(name), entry)
    return Robot(name, model, contacts, q0, urdf, (share,), locked)


def cache_dir() -> Path:
    """Directory of the robot cache: ``$XDG_CACHE_HOME/cwc-planner/robots`` (``~/.cache`` by default)."""
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "cwc-planner" / "robots"


def _files(spec: RobotSpec, share: Path) -> tuple[Path, Path | None]:
    robots_dir = share / "example-robot-data" / "robots"
    return robots_dir / spec.urdf, None if spec.srdf is None else robots_dir / spec.srdf


def _cache_key(spec: RobotSpec, urdf: Path, srdf: Path | None) -> str:
    """sha256 of what the built robot depends on: the URDF and SRDF bytes, the code that builds
    it (this module, the IK and the contact surfaces), pinocchio's version and the spec."""
    digest = hashlib.sha256()
    code = (Path(__file__), Path(inspect.getfile(solve_ik)), Path(inspect.getfile(ContactSurface)))
    files = (urdf, *(() if srdf is None else (srdf,)), *code)
    for part in (f.read_bytes() for f in files):
        digest.update(len(part).to_bytes(8, "little") + part)
    digest.update(f"{pin.__version__}|{spec!r}".encode())
    return digest.hexdigest()[:32]


def _cached(robot: Robot, entry: Path) -> Robot:
    """Write ``robot``'s (model, q0, contacts, locked) to the cache ``entry`` (atomically); an
    unwritable cache is not an error (the next load builds again)."""
    try:
        atomic_write(entry, pickle.dumps((robot.model, robot.q0, robot.contacts, robot.locked)))
    except OSError:
        pass
    return robot


def build(name: str) -> Robot:
    """Build a catalogued robot from its files, without the cache (``name`` must be in :data:`SPECS`)."""
    spec = SPECS[name]
    share = share_dir()
    urdf, srdf = _files(spec, share)
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())
    q = pin.neutral(model)
    if srdf is not None:
        pin.loadReferenceConfigurations(model, str(srdf), False)
        references = {item.key(): np.array(item.data()) for item in model.referenceConfigurations}
        q = references.get("half_sitting", q)
    for joint, angle in spec.posture.items():
        q[model.idx_qs[model.getJointId(joint)]] = angle
    locked_angles: dict[str, float] = {}
    if spec.kept_joints:
        locked = [j for j in range(2, model.njoints) if not model.names[j].startswith(spec.kept_joints)]
        locked_angles = {model.names[j]: float(q[model.idx_qs[j]]) for j in locked}
        full = model
        model = pin.buildReducedModel(full, locked, q)
        q = np.concatenate([q[:7]] + [q[full.idx_qs[full.getJointId(n)]][None] for n in model.names[2:]])
    contacts = {}
    for foot, sole_frame in zip(FOOT_NAMES, spec.sole_frames, strict=True):
        # collision geometry first; the visual meshes are read only when it has none under the sole
        geometry = (_geometry(model, urdf, kind, (share,)) for kind in _SOLE_GEOMETRY)
        placement, half_length, half_width = _measure_sole(model, geometry, sole_frame)
        sole = model.frames[model.getFrameId(sole_frame)]
        model.addFrame(pin.Frame(foot, sole.parentJoint, sole.placement * placement, pin.FrameType.OP_FRAME))
        contacts[foot] = ContactSurface(foot, half_length, half_width, spec.mu)
    hands = spec.hand_frames or ()
    collision = _geometry(model, urdf, pin.GeometryType.COLLISION, (share,)) if hands else None
    for hand, hand_frame in zip(HAND_NAMES if hands else (), hands, strict=True):
        placement, half_length, half_width = _measure_hand(model, collision, hand_frame)
        link = model.frames[model.getFrameId(hand_frame)]
        model.addFrame(pin.Frame(hand, link.parentJoint, link.placement * placement, pin.FrameType.OP_FRAME))
        contacts[hand] = ContactSurface(hand, half_length, half_width, spec.hand_mu, kind="hand")
    q0 = _flatten_soles(model, q, FOOT_NAMES)
    return Robot(name, model, contacts, q0, urdf, (share,), locked_angles)


_SOLE_GEOMETRY = (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL)


def _geometry(
    model: pin.Model, urdf: Path, kind: pin.GeometryType, package_dirs: tuple[Path, ...]
) -> pin.GeometryModel:
    """Geometry of ``kind`` read from ``urdf``; objects keep their parent frame index, which the
    contact frames (added at the end of the model's frames) do not move."""
    return pin.buildGeomFromUrdf(model, str(urdf), kind, package_dirs=[str(d) for d in package_dirs])


def _measure_sole(
    model: pin.Model, geometry_models: Iterable[pin.GeometryModel], sole_frame: str
) -> tuple[pin.SE3, float, float]:
    """Sole rectangle under ``sole_frame``, from the foot's geometry.

    Uses the first of ``geometry_models`` (collision, then visual) that has
    geometry attached to the sole frame's joint. Expresses
    its points in the sole frame, keeps those within 3 mm of the lowest one (the
    sole face; for spheres, their lowest points) and returns their bounding box:
    the placement of its centre (translation only) in the sole frame, and its half
    sizes (m).
    """
    sole = model.frames[model.getFrameId(sole_frame)]
    points: list[np.ndarray] = []
    for geometry_model in geometry_models:
        points = [
            _lowest_points(geom, sole.placement)
            for geom in geometry_model.geometryObjects
            if geom.parentJoint == sole.parentJoint
        ]
        points = [p for p in points if p is not None]
        if points:
            break
    if not points:
        raise RobotError(f"no geometry under sole frame {sole_frame!r}", name="sole_frame", value=sole_frame)
    pts = np.vstack(points)
    bottom = pts[pts[:, 2] < pts[:, 2].min() + 3e-3]
    lo, hi = bottom.min(axis=0), bottom.max(axis=0)
    centre = np.array([(lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, pts[:, 2].min()])
    half_length, half_width = (hi[0] - lo[0]) / 2, (hi[1] - lo[1]) / 2
    return pin.SE3(np.eye(3), centre), float(half_length), float(half_width)


def _measure_hand(
    model: pin.Model, geometry_model: pin.GeometryModel, hand_frame: str
) -> tuple[pin.SE3, float, float]:
    """Hand pad under ``hand_frame`` (the arm's last link), from the hand's collision geometry.

    The contact normal is the link's z axis: on Talos the wrist F/T sensor, its tool flange
    and the gripper hang along the link's -z axis, so a hand pressed on a surface along that
    axis has its contact normal (out of the surface, into the robot) along +z. The wrist F/T
    flange (``wrist_*_ft_tool_link``, a 2.5 cm radius disc 6.4 cm below the wrist) is not the
    hand's end face: ``talos_reduced.urdf`` keeps the (locked) gripper, whose collision meshes
    reach 18 cm further down (``gripper_*_fingertip_*_link``), so a pad at the flange would
    put the gripper through the surface. The pad is therefore the end face of the whole hand:
    the points of every collision mesh of the link's joint within 3 mm of the lowest one (the
    three fingertip ends of the closed gripper), and the largest rectangle (axes along the
    link's x and y) centred at their convex hull's centroid inside that hull (a tripod of
    fingertips supports only wrenches whose centre of pressure is inside it).

    Returns
    -------
    :
        The placement of the pad centre in the link frame (translation only), and the pad's
        half length and half width (m).
    """
    link = model.frames[model.getFrameId(hand_frame)]
    points = [
        _lowest_points(geom, link.placement)
        for geom in geometry_model.geometryObjects
        if geom.parentJoint == link.parentJoint
    ]
    points = [p for p in points if p is not None]
    if not points:
        raise RobotError(f"no geometry under hand frame {hand_frame!r}", name="hand_frame", value=hand_frame)
    pts = np.vstack(points)
    bottom = pts[pts[:, 2] < pts[:, 2].min() + 3e-3][:, :2]
    centre, half_length, half_width = inscribed_rectangle(bottom)
    return pin.SE3(np.eye(3), np.array([*centre, pts[:, 2].min()])), half_length, half_width


def inscribed_rectangle(points: np.ndarray, ratios: int = 721) -> tuple[np.ndarray, float, float]:
    """Largest axis-aligned rectangle centred at the centroid of the convex hull of ``points``
    (N, 2) and inside that hull: its centre (2,) and half sizes (m).

    Each hull edge ``n . p <= d`` bounds the corners ``c + (sx X, sy Y)`` by
    ``|n_x| X + |n_y| Y <= d - n . c``; along the directions ``(X, Y) = s (cos a, sin a)``
    (``ratios`` angles in (0, pi/2)) the largest ``s`` is the least of those bounds over the
    edges, and the rectangle of largest area is kept.
    """
    from scipy.spatial import ConvexHull  # only building a robot needs it (not a cached load)

    hull = ConvexHull(points)
    vertices = points[hull.vertices]
    shifted = np.roll(vertices, -1, axis=0)
    cross = vertices[:, 0] * shifted[:, 1] - shifted[:, 0] * vertices[:, 1]
    centre = ((vertices + shifted) * cross[:, None]).sum(axis=0) / (3 * cross.sum())
    normals, offsets = hull.equations[:, :2], -hull.equations[:, 2]
    room = offsets - normals @ centre
    angles = np.linspace(0.0, np.pi / 2, ratios + 2)[1:-1]
    directions = np.stack([np.cos(angles), np.sin(angles)], axis=1)
    scale = np.min(room[None, :] / (directions @ np.abs(normals).T), axis=1)
    best = int(np.argmax(scale**2 * directions[:, 0] * directions[:, 1]))
    half_length, half_width = scale[best] * directions[best]
    return centre, float(half_length), float(half_width)


def _flatten_soles(model: pin.Model, q: np.ndarray, feet: tuple[str, ...]) -> np.ndarray:
    """Smallest correction of ``q`` that puts every sole flat at z = 0.

    Each sole keeps its x, y and yaw (its foothold); its height, roll and pitch
    are driven to zero by :func:`planner.kinematics.solve_ik`.
    """
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    soles = {f: foothold_placement(foothold_of(data.oMf[model.getFrameId(f)])) for f in feet}
    q = solve_ik(model, q, soles)
    pin.framesForwardKinematics(model, data, q)
    for frame, target in soles.items():
        if np.linalg.norm(pin.log6(target.actInv(data.oMf[model.getFrameId(frame)])).vector) > 1e-9:
            raise RuntimeError(f"could not put the soles of {model.name} flat on the ground")
    return q


def _lowest_points(geom: pin.GeometryObject, joint_to_sole: pin.SE3) -> np.ndarray | None:
    """Points of a mesh (its vertices) or sphere (its lowest point) in the sole frame."""
    shape = geom.geometry
    to_sole = joint_to_sole.actInv(geom.placement)
    if hasattr(shape, "vertices"):
        local = np.asarray(shape.vertices())
    elif type(shape).__name__ == "Sphere":
        normal_in_geom = to_sole.rotation.T @ np.array([0.0, 0.0, 1.0])
        local = np.array([-shape.radius * normal_in_geom])
    else:
        return None
    return local @ to_sole.rotation.T + to_sole.translation
