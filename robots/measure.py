"""Contact surfaces measured from a robot's geometry: the sole rectangle under a foot
(:func:`measure_sole`) and the pad on a hand's end face (:func:`measure_hand`).

Sole
    The sole is the largest flat face of the foot's convex hull that faces down (within 45° of
    the posture's down direction): coplanar hull facets (normals within 2°, planes within
    3 mm) are one face. Its normal is the face's; its points are those within 3 mm of its
    plane; the rectangle is their **minimum-area** bounding rectangle in that plane (an edge of
    the rectangle lies along an edge of their convex hull), so its long axis is found, not
    assumed along any frame axis. The contact frame's z axis is the face's normal (into the
    foot), its x axis the rectangle's long axis, pointing the way the robot faces. A foot
    frame whose z axis is within 2° of the normal, and whose x or y axis is within 2° of the
    long axis, is taken as the sole's frame (a URDF's sole frame is exact; tessellated meshes
    have faces tilted by fractions of a degree): the rectangle is then the bounding box of the
    face's points along those axes.
Hand
    The end face of the hand along the link's -z axis, and the largest rectangle centred
    in it (:func:`inscribed_rectangle`).
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.errors import RobotError

FACE_DEPTH = 3e-3  # m: points this close to the sole's plane are on the sole
MIN_SOLE = (0.02, 0.01)  # m: the smallest flat face (length, width) that is a sole
MAX_TILT = np.radians(45.0)  # the sole faces down within this angle in the posture
SNAP = np.radians(2.0)  # a foot frame axis this close to the sole's normal or long axis is taken as it


@dataclass(frozen=True)
class Sole:
    """A sole rectangle in its foot frame: centre (3,), normal (3,) (out of the foot, down),
    long axis (3,) (sign not chosen), and the length and width (m)."""

    centre: np.ndarray
    normal: np.ndarray
    axis: np.ndarray
    length: float
    width: float

    def placement(self, forward: np.ndarray) -> pin.SE3:
        """The contact frame in the foot frame: z into the foot, x along the long axis on the
        side of ``forward`` (a direction in the foot frame)."""
        z = -self.normal
        x = self.axis - (self.axis @ z) * z
        x /= np.linalg.norm(x)
        if x @ forward < 0:
            x = -x
        return pin.SE3(np.column_stack([x, np.cross(z, x), z]), self.centre)


def geometry_points(
    geometry_models: Iterable[pin.GeometryModel], joint: int, to_frame: pin.SE3, down: np.ndarray
) -> tuple[np.ndarray, pin.GeometryModel] | None:
    """Points (N, 3) in a frame (``to_frame``: its placement in the joint) of the geometry of
    ``joint`` in the first of ``geometry_models`` that has any (the others are not read: an
    iterator may build them on demand): mesh vertices, box corners, a sphere's lowest point
    along ``down`` (in the frame); and that geometry model. ``None`` if there is none."""
    for geometry_model in geometry_models:
        points = [
            p
            for geom in geometry_model.geometryObjects
            if geom.parentJoint == joint
            and (p := _points(geom.geometry, to_frame.actInv(geom.placement), down)) is not None
        ]
        if points:
            return np.vstack(points), geometry_model
    return None


def _points(shape: object, placement: pin.SE3, down: np.ndarray) -> np.ndarray | None:
    if hasattr(shape, "vertices"):
        local = np.asarray(shape.vertices())
    elif type(shape).__name__ == "Sphere":
        local = np.array([shape.radius * (placement.rotation.T @ down)])
    elif type(shape).__name__ == "Box":
        half = np.asarray(shape.halfSide)
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
    else:
        return None
    return local @ placement.rotation.T + placement.translation


def sole_face(points: np.ndarray, down: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
    """Normal (3,) (out of the foot) and points of the largest flat face of the hull of
    ``points`` facing ``down`` within :data:`MAX_TILT`; ``None`` if no face faces down."""
    centred = points - points.mean(axis=0)
    _, singular, axes = np.linalg.svd(centred, full_matrices=False)
    if singular[-1] <= 1e-9 * max(singular[0], 1e-12):  # a flat set (sphere bottoms): one face
        normal = axes[-1] if axes[-1] @ down > 0 else -axes[-1]
    else:
        from scipy.spatial import ConvexHull  # only building a robot needs it (not a cached load)

        hull = ConvexHull(points)
        normals, offsets = hull.equations[:, :3], hull.equations[:, 3]
        corners = points[hull.simplices]
        areas = 0.5 * np.linalg.norm(
            np.cross(corners[:, 1] - corners[:, 0], corners[:, 2] - corners[:, 0]), axis=1
        )
        candidates = np.flatnonzero(normals @ down >= np.cos(MAX_TILT))
        if candidates.size == 0:
            return None
        same = (normals[candidates] @ normals.T >= np.cos(np.radians(2.0))) & (
            np.abs(offsets[candidates][:, None] - offsets[None, :]) <= FACE_DEPTH
        )
        best = int(np.argmax(same @ areas))
        members = same[best]
        normal = (areas[members, None] * normals[members]).sum(axis=0)
        normal /= np.linalg.norm(normal)
    height = points @ normal
    return normal, points[height >= height.max() - FACE_DEPTH]


def rectangle_along(points: np.ndarray, direction: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Bounding rectangle of 2D ``points`` (N, 2) with a side along the unit ``direction`` (2,):
    its centre (2,), the unit direction (2,) of its long side, and its length and width (m)."""
    u = direction / np.linalg.norm(direction)
    v = np.array([-u[1], u[0]])
    a, b = points @ u, points @ v
    centre = u * (a.max() + a.min()) / 2 + v * (b.max() + b.min()) / 2
    (length, axis), (width, _) = sorted(((np.ptp(a), u), (np.ptp(b), v)), key=lambda side: -side[0])
    return centre, axis, float(length), float(width)


def min_area_rectangle(points: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Minimum-area rectangle around 2D ``points`` (N, 2), as :func:`rectangle_along` gives it.
    One of its sides lies along an edge of the points' convex hull (the rotating-calipers
    theorem), so those edges are the only orientations tried."""
    from scipy.spatial import ConvexHull, QhullError

    try:
        hull = points[ConvexHull(points).vertices]
    except QhullError:  # collinear or fewer than 3 points: a degenerate rectangle
        hull = points
    edges = np.roll(hull, -1, axis=0) - hull
    edges = edges[np.linalg.norm(edges, axis=1) > 1e-12]
    if edges.size == 0:
        return points.mean(axis=0), np.array([1.0, 0.0]), 0.0, 0.0
    rectangles = [rectangle_along(hull, edge) for edge in edges]
    return min(rectangles, key=lambda r: r[2] * r[3])


def plane_basis(normal: np.ndarray) -> np.ndarray:
    """Two unit vectors (2, 3) spanning the plane normal to ``normal`` (the first the closer to x)."""
    seed = np.eye(3)[int(np.argmin(np.abs(normal)))] if abs(normal[0]) > 0.9 else np.array([1.0, 0, 0])
    e1 = seed - (seed @ normal) * normal
    e1 /= np.linalg.norm(e1)
    return np.stack([e1, np.cross(normal, e1)])


def measure_sole(
    model: pin.Model,
    geometry_models: Iterable[pin.GeometryModel],
    foot: str,
    down: np.ndarray,
    size: tuple[float, float] | None = None,
) -> Sole:
    """The sole rectangle under the foot frame ``foot``, in that frame (module docstring).

    ``down`` is the posture's down direction in the foot frame. With ``size`` (length, width),
    the measured size is replaced and the rectangle centred under the frame's origin.

    Raises
    ------
    RobotError
        Naming the foot: no geometry on its joint, or no flat face facing down.
    """
    frame = model.frames[model.getFrameId(foot)]
    found = geometry_points(geometry_models, frame.parentJoint, frame.placement, down)
    if found is None:
        raise RobotError(
            f"foot {foot!r} has no collision or visual geometry to measure a sole from: name the foot link "
            "that carries the sole's geometry (robot file key `feet`)",
            name="feet",
            value=foot,
        )
    points, geometry_model = found
    face = sole_face(points, down)
    spheres = any(type(g.geometry).__name__ == "Sphere" and g.parentJoint == frame.parentJoint
                  for g in geometry_model.geometryObjects)  # fmt: skip
    if face is not None and spheres:
        # a sphere's lowest point is along the sole's normal, not along the posture's down: once more
        points, _ = geometry_points([geometry_model], frame.parentJoint, frame.placement, face[0])
        face = sole_face(points, face[0])
    if face is None and size is not None:  # no face facing down: the sole is level at the lowest point
        normal = down / np.linalg.norm(down)
        face = normal, points[points @ normal >= (points @ normal).max() - FACE_DEPTH]
    if face is None:
        found = "no face of its geometry faces down"
    else:
        normal, bottom = face
        if -normal[2] >= np.cos(SNAP):  # the foot frame is the sole's: its z is the normal
            normal = np.array([0.0, 0.0, -1.0])
            bottom = points[points @ normal >= (points @ normal).max() - FACE_DEPTH]
        basis = plane_basis(normal)
        centre, axis, length, width = min_area_rectangle(bottom @ basis.T)
        frame_axes = [e for e in basis[:, :2].T if abs(e @ axis) >= np.cos(SNAP)]  # frame x, y in 2D
        if frame_axes:  # ... and its x or y axis the rectangle's
            centre, axis, length, width = rectangle_along(bottom @ basis.T, frame_axes[0])
        if size is not None:
            centre, (length, width) = np.zeros(2), size
        if size is not None or (length >= MIN_SOLE[0] and width >= MIN_SOLE[1]):
            depth = float((bottom @ normal).max())
            return Sole(centre @ basis + depth * normal, normal, axis @ basis, float(length), float(width))
        found = f"its lowest flat face is {100 * length:.1f} x {100 * width:.1f} cm"
    raise RobotError(
        f"foot {foot!r} has no flat sole ({found}; a sole is a flat face of at least "
        f"{100 * MIN_SOLE[0]:.0f} x {100 * MIN_SOLE[1]:.0f} cm facing down): name the link under which the "
        "sole is (robot file key `feet`), or give its size (robot file table `[sole]`, `length` and `width`)",
        name="feet",
        value=foot,
    )


def measure_hand(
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
    down = np.array([0.0, 0.0, -1.0])
    found = geometry_points([geometry_model], link.parentJoint, link.placement, down)
    if found is None:
        raise RobotError(
            f"hand {hand_frame!r} has no collision geometry to measure a pad from: name the hand's last "
            "link (robot file key `hands`)",
            name="hands",
            value=hand_frame,
        )
    pts = found[0]
    bottom = pts[pts[:, 2] < pts[:, 2].min() + FACE_DEPTH][:, :2]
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
