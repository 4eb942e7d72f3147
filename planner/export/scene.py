"""The robot as a 3-D scene for the log formats (MCAP, Rerun): its links' world placements at
every sample and its visual geometries in their links' frames.

The links are the model's body frames (one per URDF link) and the contact frames; a visual
geometry (pinocchio's visual model, read from the URDF) is attached to its parent frame with a
fixed placement. Quaternions are ``(x, y, z, w)``.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

MEDIA_TYPES = {
    ".stl": "model/stl",
    ".obj": "model/obj",
    ".dae": "model/vnd.collada+xml",
    ".glb": "model/gltf-binary",
    ".gltf": "model/gltf+json",
}
"""Media types of the mesh files a URDF names, by suffix."""


@dataclass(frozen=True)
class Visual:
    """One visual geometry of a link.

    ``shape`` is ``"mesh"`` (the file ``mesh``, scaled by ``size``), ``"box"`` (``size`` its
    full extents, m), ``"cylinder"`` (``size`` = diameter, diameter, length along its z axis)
    or ``"sphere"`` (``size`` = its diameter three times). ``colour`` is RGBA in [0, 1].
    """

    link: str
    name: str
    position: np.ndarray
    quaternion: np.ndarray
    shape: str
    size: np.ndarray
    colour: np.ndarray
    mesh: Path | None = None
    geometry: Any = None  # the coal geometry (the mesh's triangles, for a file a format cannot read)

    @property
    def media_type(self) -> str | None:
        return None if self.mesh is None else MEDIA_TYPES.get(self.mesh.suffix.lower())


def link_frames(robot: Any) -> list[str]:
    """Names of the frames a log places at every sample: the body frames, then the contacts'."""
    model = robot.model
    bodies = [frame.name for frame in model.frames if frame.type == pin.FrameType.BODY]
    return bodies + [robot.contacts[c].frame for c in robot.contacts if robot.contacts[c].frame not in bodies]


def quaternion(rotation: np.ndarray) -> np.ndarray:
    """``(x, y, z, w)`` of a rotation matrix."""
    return pin.Quaternion(rotation).coeffs().copy()


def placements(model: pin.Model, q: np.ndarray, frames: list[str]) -> tuple[np.ndarray, np.ndarray]:
    """World positions (n, m, 3) and quaternions (n, m, 4) of ``frames`` at configurations ``q``."""
    data = model.createData()
    ids = [model.getFrameId(name) for name in frames]
    positions, quaternions = np.zeros((len(q), len(ids), 3)), np.zeros((len(q), len(ids), 4))
    for k, qk in enumerate(q):
        pin.framesForwardKinematics(model, data, qk)
        for i, fid in enumerate(ids):
            positions[k, i] = data.oMf[fid].translation
            quaternions[k, i] = quaternion(data.oMf[fid].rotation)
    return positions, quaternions


def visuals(robot: Any) -> list[Visual]:
    """The visual geometries of ``robot`` that a log can draw (meshes whose file exists, boxes,
    cylinders, spheres), each in its link's frame."""
    out = []
    for g in robot.visual_model.geometryObjects:
        kind = type(g.geometry).__name__
        common = {
            "link": robot.model.frames[g.parentFrame].name,
            "name": g.name,
            "position": np.array(g.placement.translation),
            "quaternion": quaternion(g.placement.rotation),
            "colour": np.array(g.meshColor, dtype=float),
        }
        if g.meshPath and Path(g.meshPath).is_file():
            out.append(Visual(shape="mesh", size=np.array(g.meshScale, dtype=float), mesh=Path(g.meshPath),
                              geometry=g.geometry, **common))  # fmt: skip
        elif kind == "Box":
            out.append(Visual(shape="box", size=2 * np.array(g.geometry.halfSide), **common))
        elif kind == "Cylinder":
            d = 2 * g.geometry.radius
            out.append(Visual(shape="cylinder", size=np.array([d, d, 2 * g.geometry.halfLength]), **common))
        elif kind == "Sphere":
            out.append(Visual(shape="sphere", size=np.full(3, 2 * g.geometry.radius), **common))
    return out


def triangles(geometry: Any) -> tuple[np.ndarray, np.ndarray]:
    """Vertices (V, 3) and triangles (T, 3) of a coal mesh (as pinocchio loaded it, scaled)."""
    vertices = np.asarray(geometry.vertices(), dtype=float)
    faces = [geometry.tri_indices(i) for i in range(geometry.num_tris)]
    return vertices, np.array([[f[0], f[1], f[2]] for f in faces], dtype=np.uint32)
