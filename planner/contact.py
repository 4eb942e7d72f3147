"""Contact surfaces of a robot: rectangular soles and hand pads, or points.

A :class:`ContactSurface` names a pinocchio frame whose origin is the centre of
the contact rectangle and whose z axis is its normal (pointing out of the
environment surface, into the robot: up into a foot standing on the ground). The
rectangle spans ``[-X, X] x [-Y, Y]`` in that frame, where ``X = half_length``
(along the frame's x axis) and ``Y = half_width`` (along its y axis) are **half**
sizes in metres; both 0 make a **point contact** (a force in its friction cone, no
torque about the point). The contact wrench ``w = (fx, fy, fz, tx, ty, tz)`` (N, N m)
is the wrench the environment exerts on the robot, expressed in this frame and taken
at its origin. ``kind`` is ``"foot"`` (may stand only on floors) or ``"hand"`` (may
push on any surface: tables, walls; :func:`planner.environment.check_support`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from planner import checks
from planner.cwc import ContactWrenchCone
from planner.environment import CONTACT_KINDS
from planner.errors import ContactError

PLANNING_SOLE = "the planning sole within the real one"
"""Why a planning scale of the sole's half sizes is at most 1 (said by the errors that refuse one)."""


@dataclass(frozen=True)
class ContactSurface:
    """A rectangular sole or hand pad (a point when both half sizes are 0).

    Parameters
    ----------
    frame:
        Name of the pinocchio frame at the centre of the rectangle (z = contact normal,
        into the robot).
    half_length:
        Half-length ``X`` of the rectangle along the frame's x axis, in m (0 with
        ``half_width`` for a point contact).
    half_width:
        Half-width ``Y`` of the rectangle along the frame's y axis, in m.
    mu:
        Friction coefficient of the contact's material (the *true* one); the planner
        uses the least of it and the surface's (:meth:`cone`).
    kind:
        ``"foot"`` or ``"hand"`` (:data:`planner.environment.CONTACT_KINDS`).

    Raises
    ------
    ContactError
        Naming the field: a frame that is not a name, a half size that is not finite and
        positive (unless both are 0), mu <= 0, an unknown kind.
    """

    frame: str
    half_length: float
    half_width: float
    mu: float
    kind: str = "foot"

    def __post_init__(self) -> None:
        if not isinstance(self.frame, str):
            raise ContactError(
                f"frame must be a frame name, got {self.frame!r}", name="frame", value=self.frame
            )
        if not (checks.is_zero(self.half_length) and checks.is_zero(self.half_width)):
            for key in ("half_length", "half_width"):
                size = checks.positive(key, getattr(self, key), ContactError, note="m")
                object.__setattr__(self, key, size)
        else:
            object.__setattr__(self, "half_length", 0.0)
            object.__setattr__(self, "half_width", 0.0)
        object.__setattr__(self, "mu", checks.positive("mu", self.mu, ContactError))
        checks.one_of("kind", self.kind, CONTACT_KINDS, ContactError)

    @property
    def is_point(self) -> bool:
        """Whether this is a point contact (both half sizes 0)."""
        return self.half_length == 0.0 and self.half_width == 0.0

    def cone(
        self, cwc_scale: float = 1.0, mu: float | None = None, friction: str = "pyramid"
    ) -> ContactWrenchCone:
        """Contact wrench cone of this contact, optionally with safety margins (a point
        contact's is :meth:`planner.cwc.ContactWrenchCone.point`: no torque).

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
        cwc_scale = checks.in_range(
            "cwc_scale", cwc_scale, ContactError, 0.0, 1.0, low_open=True, note=PLANNING_SOLE
        )
        mu = self.mu if mu is None else checks.positive("mu", mu, ContactError)
        X, Y = cwc_scale * self.half_length, cwc_scale * self.half_width
        return ContactWrenchCone(X, Y, mu, friction=friction)

    def corners(self) -> list[tuple[float, float]]:
        """Corners C1..C4 = (X, Y), (X, -Y), (-X, -Y), (-X, Y) in the contact frame, in m (four
        times the origin for a point contact)."""
        x, y = self.half_length, self.half_width
        return [(x, y), (x, -y), (-x, -y), (-x, y)]

    def swing_points(self) -> list[tuple[float, float]]:
        """The distinct corners (m, contact frame) kept off the surfaces while the contact swings:
        C1..C4, or the origin alone for a point contact."""
        return self.corners()[:1] if self.is_point else self.corners()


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
    sole as much as a tangential force of m g). A point contact (both 0), which takes no
    torque, gets 1 m for its torques."""
    if half_length == 0.0 and half_width == 0.0:
        return np.ones(6)
    return np.array([1.0, 1.0, 1.0, half_width, half_length, half_length + half_width])


def external_forces(model: pin.Model, wrenches: Mapping[str, np.ndarray]) -> list[pin.Force]:
    """Contact wrenches ``{frame name: (6,)}`` (N, N m in the frame, at its origin) as
    pinocchio external forces, one per joint, in the joint frames (for ``pin.rnea``)."""
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    for name, wrench in wrenches.items():
        frame = model.frames[model.getFrameId(name)]
        fext[frame.parentJoint] += frame.placement.act(pin.Force(np.asarray(wrench, float)))
    return fext
