"""Build a :class:`robots.Robot` from a :class:`robots.spec.RobotSpec` (no cache: :mod:`robots.cache`).

1. The URDF's meshes are checked (:func:`robots.packages.mesh_dirs`), the kinematic model is
   read with a free-flyer root, and the posture is the SRDF's reference configuration (or the
   neutral one) with the spec's joint angles set over it; the joints not kept are locked there.
2. Each foot's sole is measured in its foot frame from its collision geometry (the visual
   meshes when it has none; :func:`robots.measure.measure_sole`), with "down" the direction from
   the CoM to the feet in the posture. The contact frame (``left_foot``, ``right_foot``) is put
   at the sole's centre, z into the foot, x along the sole's long axis towards where the robot
   faces (``(left hip - right hip) x up``): a sole whose long axis is more than 45° off that direction
   is an error (its meshes are rotated), unless the spec gives the sole's size.
3. A URDF frame that has a contact's name is renamed ``urdf/<name>`` (``Robot.renamed_frames``).
4. The base is turned so that the soles face up (a URDF whose z axis is not up), and a small
   inverse kinematics puts both soles flat at z = 0 (each keeps its x, y and yaw).
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pinocchio as pin

from planner.contact import ContactSurface
from planner.errors import RobotError
from planner.kinematics import foothold_of, foothold_placement, solve_ik
from robots.measure import MAX_TILT, measure_hand, measure_sole
from robots.packages import mesh_dirs
from robots.robot import Robot, RobotSource, hip_joints, read_geometry
from robots.spec import FOOT_NAMES, HAND_NAMES, RobotSpec

SOLE_GEOMETRY = (pin.GeometryType.COLLISION, pin.GeometryType.VISUAL)


def build(spec: RobotSpec, source: str | RobotSource) -> Robot:
    """The robot ``spec`` describes (module docstring); ``source`` becomes ``Robot.source``.

    Raises
    ------
    RobotError
        Naming what to change: a mesh, link, joint or reference configuration that is not found,
        a foot with no flat sole or with a sideways one, a posture whose soles cannot be put flat.
    """
    package_dirs = mesh_dirs(spec.urdf, spec.package_dirs)
    try:
        model = pin.buildModelFromUrdf(str(spec.urdf), pin.JointModelFreeFlyer())
    except (RuntimeError, ValueError) as error:
        raise RobotError(f"pinocchio cannot read the URDF {spec.urdf}: {error}", name="urdf") from None
    q = _posture(model, spec)
    for key, links in (("feet", spec.feet), ("hands", spec.hands or ())):
        for link in links:
            if not model.existFrame(link):
                raise RobotError(
                    f"{spec.urdf.name} has no link or frame {link!r} (robot file key `{key}`); "
                    f"links like it: {', '.join(_like(model, link)) or 'none'}",
                    name=key,
                    value=link,
                )
    locked: dict[str, float] = {}
    if spec.kept_joints:
        drop = [j for j in range(2, model.njoints) if not model.names[j].startswith(spec.kept_joints)]
        locked = {model.names[j]: float(q[model.idx_qs[j]]) for j in drop}
        full, model = model, pin.buildReducedModel(model, drop, q)
        q = np.concatenate([q[:7]] + [q[full.idx_qs[full.getJointId(n)]][None] for n in model.names[2:]])
    placements = _soles(model, spec, q, package_dirs)
    renamed = {}
    for name in FOOT_NAMES + (HAND_NAMES if spec.hands else ()):
        for frame in model.frames:
            if frame.name == name:
                frame.name = renamed[name] = f"urdf/{name}"
    contacts = {}
    for foot, link, (placement, length, width) in zip(FOOT_NAMES, spec.feet, placements, strict=True):
        _add_frame(model, foot, link if link not in renamed else renamed[link], placement)
        contacts[foot] = ContactSurface(foot, length / 2, width / 2, spec.mu)
    if spec.hands:
        collision = read_geometry(model, spec.urdf, pin.GeometryType.COLLISION, package_dirs, renamed)
        for hand, link in zip(HAND_NAMES, spec.hands, strict=True):
            placement, half_length, half_width = measure_hand(model, collision, renamed.get(link, link))
            _add_frame(model, hand, renamed.get(link, link), placement)
            contacts[hand] = ContactSurface(hand, half_length, half_width, spec.hand_mu, kind="hand")
    q0 = _flatten_soles(model, _level(model, q), spec)
    return Robot(spec.name, model, contacts, q0, spec.urdf, package_dirs, locked, renamed, source)


def _like(model: pin.Model, link: str) -> list[str]:
    words = ("sole", "foot", "ankle", "hand", "wrist") + tuple(
        w for w in link.lower().split("_") if len(w) > 2
    )
    return [
        f.name
        for f in model.frames
        if f.type == pin.FrameType.BODY and any(w in f.name.lower() for w in words)
    ]


def _posture(model: pin.Model, spec: RobotSpec) -> np.ndarray:
    q = pin.neutral(model)
    if spec.srdf is not None:
        try:
            pin.loadReferenceConfigurations(model, str(spec.srdf), False)
        except (RuntimeError, ValueError) as error:
            raise RobotError(f"pinocchio cannot read the SRDF {spec.srdf}: {error}", name="srdf") from None
    references = {item.key(): np.array(item.data()) for item in model.referenceConfigurations}
    if spec.reference is not None and spec.reference not in references:
        raise RobotError(
            f"the SRDF {spec.srdf} has no reference configuration {spec.reference!r} (robot file key "
            f"`reference`); it has: {', '.join(references) or 'none'}",
            name="reference",
            value=spec.reference,
        )
    q = references.get(spec.reference or "half_sitting", q)
    for joint, angle in spec.posture.items():
        if (
            not model.existJointName(joint)
            or model.nqs[model.getJointId(joint)] != 1
            or joint == "root_joint"
        ):
            raise RobotError(
                f"{spec.urdf.name} has no 1-DoF joint {joint!r} (robot file table `posture`)",
                name=f"posture.{joint}",
                value=joint,
            )
        q[model.idx_qs[model.getJointId(joint)]] = angle
    return q


def _soles(
    model: pin.Model, spec: RobotSpec, q: np.ndarray, package_dirs: tuple
) -> list[tuple[pin.SE3, float, float]]:
    """Each foot's contact frame in its foot frame, and its sole's length and width (m)."""
    data = model.createData()
    com = pin.centerOfMass(model, data, q)
    pin.framesForwardKinematics(model, data, q)
    feet = [data.oMf[model.getFrameId(link)] for link in spec.feet]
    up = com - (feet[0].translation + feet[1].translation) / 2
    if np.linalg.norm(up) < 1e-3:
        raise RobotError(
            f"the CoM of {spec.name} is at its feet in the posture (`feet`, `posture`)", name="feet"
        )
    up /= np.linalg.norm(up)
    # collision geometry first; the visual meshes are read only when a foot has none
    geometry = {}

    def geometry_models():
        for kind in SOLE_GEOMETRY:
            if kind not in geometry:
                geometry[kind] = read_geometry(model, spec.urdf, kind, package_dirs)
            yield geometry[kind]

    soles = [measure_sole(model, geometry_models(), link, -(oMf.rotation.T @ up), spec.sole)
             for link, oMf in zip(spec.feet, feet, strict=True)]  # fmt: skip
    normal = -sum(oMf.rotation @ sole.normal for oMf, sole in zip(feet, soles, strict=True))
    pin.forwardKinematics(model, data, q)
    try:
        hips = hip_joints(model, [model.getFrameId(link) for link in spec.feet], spec.name)
        left, right = (data.oMi[hip].translation for hip in hips)
    except RobotError:  # a leg locked whole: the feet themselves
        left, right = feet[0].translation, feet[1].translation
    forward = np.cross(left - right, normal)
    if np.linalg.norm(forward) < 1e-3 * np.linalg.norm(normal):
        raise RobotError(
            f"the hips of the feet {spec.feet[0]!r} and {spec.feet[1]!r} of {spec.name} are not side by side "
            "(robot file key `feet`)",
            name="feet",
            value=list(spec.feet),
        )
    forward /= np.linalg.norm(forward)
    out = []
    for link, oMf, sole in zip(spec.feet, feet, soles, strict=True):
        ahead = oMf.rotation.T @ forward
        if spec.sole is not None:
            sole = replace(sole, axis=ahead - (ahead @ sole.normal) * sole.normal)
        elif abs(sole.axis @ ahead) < np.cos(MAX_TILT):
            raise RobotError(
                f"the sole of foot {link!r} ({100 * sole.length:.1f} x {100 * sole.width:.1f} cm) is longer "
                f"across than along the direction the robot faces (its long axis is "
                f"{np.degrees(np.arccos(min(1.0, abs(sole.axis @ ahead)))):.0f}° off): the foot's meshes are "
                "rotated (a COLLADA file's up axis?); give the sole's size in the robot file (table "
                "`[sole]`, `length` along the direction the robot faces and `width`)",
                name="sole",
                value=link,
            )
        out.append((sole.placement(ahead), sole.length, sole.width))
    return out


def _add_frame(model: pin.Model, name: str, link: str, placement: pin.SE3) -> None:
    parent = model.frames[model.getFrameId(link)]
    model.addFrame(pin.Frame(name, parent.parentJoint, parent.placement * placement, pin.FrameType.OP_FRAME))


LEVEL_TILT = np.radians(10.0)  # soles tilted more than this: the URDF's z axis is not up


def _level(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """``q`` with its base turned (the least rotation) so that the soles' mean normal is up, and
    moved so that their mean height is 0, when they are tilted by more than :data:`LEVEL_TILT`
    (a URDF whose z axis is not up; a smaller tilt is the IK's, the smallest correction)."""
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    soles = [data.oMf[model.getFrameId(f)] for f in FOOT_NAMES]
    normal = sum(s.rotation[:, 2] for s in soles)
    normal /= np.linalg.norm(normal)
    axis = np.cross(normal, [0.0, 0.0, 1.0])
    angle = np.arctan2(np.linalg.norm(axis), normal[2])
    q = q.copy()
    if angle > LEVEL_TILT:
        turn = pin.exp3(axis / np.linalg.norm(axis) * angle)
        base = pin.XYZQUATToSE3(q[:7])
        q[:7] = pin.SE3ToXYZQUAT(pin.SE3(turn, np.zeros(3)) * base)
        q[2] -= np.mean([(turn @ s.translation)[2] for s in soles])
    return q


def _flatten_soles(model: pin.Model, q: np.ndarray, spec: RobotSpec) -> np.ndarray:
    """Smallest correction of ``q`` that puts every sole flat at z = 0.

    Each sole keeps its x, y and yaw (its foothold); its height, roll and pitch
    are driven to zero by :func:`planner.kinematics.solve_ik`.
    """
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    soles = {f: foothold_placement(foothold_of(data.oMf[model.getFrameId(f)])) for f in FOOT_NAMES}
    heights = {f: float(data.oMf[model.getFrameId(f)].translation[2]) for f in FOOT_NAMES}
    q = solve_ik(model, q, soles)
    pin.framesForwardKinematics(model, data, q)
    errors = {
        f: np.linalg.norm(pin.log6(t.actInv(data.oMf[model.getFrameId(f)])).vector) for f, t in soles.items()
    }
    if max(errors.values()) > 1e-9:
        apart = ", ".join(f"{f} at {100 * h:+.1f} cm" for f, h in heights.items())
        raise RobotError(
            f"the soles of {spec.name} cannot both be put flat on the ground from its posture ({apart}; "
            f"inverse kinematics is off by {max(errors.values()):.2g}): choose "
            "another reference configuration (robot file key `reference`) or set joint angles (`posture`)"
            + (", or keep more joints (`kept_joints`)" if spec.kept_joints else ""),
            name="posture",
            value=spec.reference,
        )
    return q
