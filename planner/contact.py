"""Contact surfaces: rectangular soles in contact with flat ground.

A :class:`ContactSurface` names a pinocchio frame whose origin is the centre of
the sole rectangle and whose z axis is the sole normal (pointing out of the
ground, into the foot). The rectangle spans ``[-X, X] x [-Y, Y]`` in that frame,
where ``X = half_length`` (along the frame's x axis) and ``Y = half_width``
(along its y axis) are **half** sizes in metres. The contact wrench
``w = (fx, fy, fz, tx, ty, tz)`` (N, N m) is the wrench the ground exerts on the
foot, expressed in this frame and taken at its origin.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planner.cwc import ContactWrenchCone, check_positive
from planner.errors import ContactError


@dataclass(frozen=True)
class ContactSurface:
    """A rectangular sole.

    Parameters
    ----------
    frame:
        Name of the pinocchio frame at the centre of the rectangle (z = sole normal).
    half_length:
        Half-length ``X`` of the rectangle along the frame's x axis, in m.
    half_width:
        Half-width ``Y`` of the rectangle along the frame's y axis, in m.
    mu:
        Friction coefficient of the sole on the ground (the *true* one).
    """

    frame: str
    half_length: float
    half_width: float
    mu: float

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str):
            raise ContactError(
                f"frame must be a frame name, got {self.frame!r}", name="frame", value=self.frame
            )
        object.__setattr__(self, "half_length", check_positive("half_length", self.half_length))
        object.__setattr__(self, "half_width", check_positive("half_width", self.half_width))
        object.__setattr__(self, "mu", check_positive("mu", self.mu))

    def cone(
        self, cwc_scale: float = 1.0, mu: float | None = None, friction: str = "pyramid"
    ) -> ContactWrenchCone:
        """Contact wrench cone of this sole, optionally with safety margins.

        Parameters
        ----------
        cwc_scale:
            Factor on both half sizes, in (0, 1] (the paper planned with 0.7): a planning
            sole larger than the real one would plan wrenches the foot cannot take.
        mu:
            Planning friction coefficient; defaults to the surface's own ``mu``.
        friction:
            ``"pyramid"`` or ``"inscribed"``, see :class:`ContactWrenchCone`.
        """
        cwc_scale = check_positive("cwc_scale", cwc_scale)
        if cwc_scale > 1.0:
            raise ContactError(
                f"cwc_scale must be in (0, 1] (the planning sole within the real one), got {cwc_scale!r}",
                name="cwc_scale",
                value=cwc_scale,
            )
        mu = self.mu if mu is None else check_positive("mu", mu)
        X, Y = cwc_scale * self.half_length, cwc_scale * self.half_width
        return ContactWrenchCone(X, Y, mu, friction=friction)

    def corners(self) -> list[tuple[float, float]]:
        """Corners C1..C4 = (X, Y), (X, -Y), (-X, -Y), (-X, Y) in the sole frame, in m."""
        x, y = self.half_length, self.half_width
        return [(x, y), (x, -y), (-x, -y), (-x, y)]


def cone_spec(cone: ContactWrenchCone) -> dict[str, Any]:
    """A cone as the ``{"half_length", "half_width", "mu", "friction"}`` mapping (m, m, -, str)
    stored in ``Solution.cones`` and ``Solution.true_cones``: the inverse of :func:`cone_from_spec`."""
    return {
        "half_length": cone.half_length,
        "half_width": cone.half_width,
        "mu": cone.mu,
        "friction": cone.friction,
    }


def cone_from_spec(spec: Mapping[str, Any]) -> ContactWrenchCone:
    """The cone of a :func:`cone_spec` mapping (``friction`` defaults to ``"pyramid"``)."""
    return ContactWrenchCone(
        spec["half_length"], spec["half_width"], spec["mu"], friction=spec.get("friction", "pyramid")
    )


def loaded_points(active: np.ndarray) -> np.ndarray:
    """Where a contact carries load, from where it is on the ground (bool, same shape, last axis
    the points in time order): active at the point and at both neighbouring points.

    Where a contact is made or broken (active, but not at a neighbour: a phase boundary) the
    planner fixes its wrench to zero, so feet lift off and touch down unloaded.
    """
    on = np.asarray(active, dtype=bool)
    edge = np.ones(on.shape[:-1] + (1,), dtype=bool)
    return on & np.concatenate([edge, on[..., :-1]], axis=-1) & np.concatenate([on[..., 1:], edge], axis=-1)


def wrench_unit(half_length: float, half_width: float) -> np.ndarray:
    """Units (6,) that make a wrench ``(fx, fy, fz, tx, ty, tz)`` in m g comparable across
    components: 1 for the forces, the sole's ``Y``, ``X`` and ``X + Y`` (m) for ``tx, ty, tz``,
    so that a torque weighs what the CoP shift it causes weighs (and a CoP at the edge of the
    sole as much as a tangential force of m g)."""
    return np.array([1.0, 1.0, 1.0, half_width, half_length, half_length + half_width])


def external_forces(model: pin.Model, wrenches: Mapping[str, np.ndarray]) -> list[pin.Force]:
    """Contact wrenches ``{frame name: (6,)}`` (N, N m in the frame, at its origin) as
    pinocchio external forces, one per joint, in the joint frames (for ``pin.rnea``)."""
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for name, wrench in wrenches.items():
        frame = model.frames[model.getFrameId(name)]
        fext[frame.parentJoint] += frame.placement.act(pin.Force(np.asarray(wrench, float)))
    return fext
