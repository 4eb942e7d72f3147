"""``SymbolicModel``: CasADi functions of a pinocchio model's kinematics and dynamics.

Conventions are pinocchio's (configuration ``q`` as pinocchio stores it, velocity and
acceleration ``v``, ``a`` in the tangent space, motions and forces ``(linear, angular)``);
see :mod:`planner.symbolic.spatial` and :mod:`planner.symbolic.joints`.
"""

from __future__ import annotations

import functools
import inspect
import re
from collections.abc import Callable
from dataclasses import dataclass
from typing import TypeVar

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.errors import RobotError
from planner.symbolic.joints import Joint, joint_from_pin
from planner.symbolic.spatial import SE3, Inertia, motion_cross_force, motion_cross_motion

_REFERENCES = (pin.LOCAL, pin.LOCAL_WORLD_ALIGNED)
_OPTIONS = {"cse": True}

_F = TypeVar("_F", bound=Callable[..., ca.Function])


def _cached(method: _F) -> _F:
    """Build the Function once per model and (hashable) arguments, defaults filled in."""
    signature = inspect.signature(method)

    @functools.wraps(method)
    def wrapper(self: SymbolicModel, *args: object, **kwargs: object) -> ca.Function:
        bound = signature.bind(self, *args, **kwargs)
        bound.apply_defaults()
        key = (method.__name__, *list(bound.arguments.values())[1:])
        if key not in self._functions:
            self._functions[key] = method(*bound.args)
        return self._functions[key]

    return wrapper  # type: ignore[return-value]


def _identifier(name: str) -> str:
    return re.sub(r"\W", "_", name)


@dataclass(frozen=True)
class _Pass:
    """Forward pass: per joint (index 0 = universe) its world placement ``oMi``, the
    joint transforms ``(jointPlacement, M_j(q))`` and the spatial velocity and
    acceleration of its body in its own frame."""

    transforms: list[tuple[SE3, SE3]]
    placements: list[SE3]
    velocities: list[ca.SX]
    accelerations: list[ca.SX]


class SymbolicModel:
    """CasADi (SX) functions of a pinocchio ``Model``, named and ordered like pinocchio's.

    Functions without parameters are attributes (``sm.rnea(q, v, a)``); those of a frame
    are methods returning the Function (``sm.frame_placement("left_foot")(q)``). Each is
    built once per model (and per parameters) and cached; inside they are SX, with
    common subexpressions eliminated, meant to be ``map``-ped over the knots of an OCP.

    Configurations must have unit quaternions (and unit ``(cos, sin)`` pairs), e.g. come
    from :attr:`integrate`: the rotation formulas are rotations only then, as in pinocchio.

    Raises
    ------
    ValueError
        If the model has a joint of a kind that is not supported (see
        :mod:`planner.symbolic.joints`).
    """

    def __init__(self, model: pin.Model) -> None:
        self.model = model
        self._joints: list[Joint | None] = [None] + [
            joint_from_pin(model, i) for i in range(1, model.njoints)
        ]
        self._joint_placements = [SE3.from_pin(M) for M in model.jointPlacements]
        self._inertias = [Inertia.from_pin(inertia) for inertia in model.inertias]
        self._q = ca.SX.sym("q", model.nq)
        self._v = ca.SX.sym("v", model.nv)
        self._a = ca.SX.sym("a", model.nv)
        self._functions: dict[tuple, ca.Function] = {}

    @property
    def nq(self) -> int:
        return self.model.nq

    @property
    def nv(self) -> int:
        return self.model.nv

    @property
    def frame_names(self) -> tuple[str, ...]:
        return tuple(frame.name for frame in self.model.frames)

    def neutral(self) -> np.ndarray:
        """Neutral configuration (nq,), ``pin.neutral``."""
        return pin.neutral(self.model)

    # -- building blocks -------------------------------------------------------------

    def _joint_slices(self, i: int) -> tuple[slice, slice]:
        iq, iv = self.model.idx_qs[i], self.model.idx_vs[i]
        return slice(iq, iq + self.model.nqs[i]), slice(iv, iv + self.model.nvs[i])

    def _forward(self, q: ca.SX, v: ca.SX, a: ca.SX, a0: np.ndarray) -> _Pass:
        """Forward kinematics to second order; ``a0`` is the acceleration of the universe
        (``-gravity`` for RNEA, zero for kinematics)."""
        transforms = [(SE3(ca.SX.eye(3), ca.SX.zeros(3)),) * 2]
        placements = [transforms[0][0]]
        velocities, accelerations = [ca.SX.zeros(6)], [ca.SX(a0)]
        for i in range(1, self.model.njoints):
            joint, parent = self._joints[i], self.model.parents[i]
            sq, sv = self._joint_slices(i)
            S = ca.SX(joint.motion_subspace)
            placement, motion = self._joint_placements[i], joint.placement(q[sq])
            transforms.append((placement, motion))
            placements.append(placements[parent] * placement * motion)
            vj = S @ v[sv]
            vi = motion.act_inv_motion(placement.act_inv_motion(velocities[parent])) + vj
            ai = motion.act_inv_motion(placement.act_inv_motion(accelerations[parent]))
            velocities.append(vi)
            accelerations.append(ai + S @ a[sv] + motion_cross_motion(vi, vj))
        return _Pass(transforms, placements, velocities, accelerations)

    @functools.cached_property
    def _kinematics(self) -> _Pass:
        return self._forward(self._q, self._v, self._a, np.zeros(6))

    def _rnea(self, q: ca.SX, v: ca.SX, a: ca.SX, gravity: bool, fext: dict[int, ca.SX]) -> ca.SX:
        """Joint torques (nv); ``fext[i]`` is the force on joint i's body in its frame."""
        a0 = -self.model.gravity.vector if gravity else np.zeros(6)
        fwd = self._forward(q, v, a, a0)
        forces = [ca.SX.zeros(6)] + [
            self._inertias[i].momentum(fwd.accelerations[i])
            + motion_cross_force(fwd.velocities[i], self._inertias[i].momentum(fwd.velocities[i]))
            - fext.get(i, 0)
            for i in range(1, self.model.njoints)
        ]
        tau = [None] * self.model.njoints
        for i in reversed(range(1, self.model.njoints)):
            tau[i] = ca.SX(self._joints[i].motion_subspace).T @ forces[i]
            parent = self.model.parents[i]
            if parent > 0:
                placement, motion = fwd.transforms[i]
                forces[parent] = forces[parent] + placement.act_force(motion.act_force(forces[i]))
        return ca.vertcat(*tau[1:])

    def _frame(self, frame: str) -> pin.Frame:
        if not self.model.existFrame(frame):
            raise RobotError(f"model {self.model.name!r} has no frame {frame!r}", name="frame", value=frame)
        return self.model.frames[self.model.getFrameId(frame)]

    def _frame_motion(self, frame: str, reference: pin.ReferenceFrame, motions: list) -> ca.SX:
        """A joint body motion (from ``motions``) of the frame's parent joint, as a motion of
        the frame: ``LOCAL`` (frame axes, at its origin) or ``LOCAL_WORLD_ALIGNED``
        (world axes, at the frame origin) -- pinocchio's getFrameVelocity/Acceleration."""
        if reference not in _REFERENCES:
            raise ValueError(f"reference must be pin.LOCAL or pin.LOCAL_WORLD_ALIGNED, not {reference}")
        fr = self._frame(frame)
        placement = SE3.from_pin(fr.placement)
        local = placement.act_inv_motion(motions[fr.parentJoint])
        if reference == pin.LOCAL:
            return local
        rotation = (self._kinematics.placements[fr.parentJoint] * placement).rotation
        return ca.vertcat(rotation @ local[:3], rotation @ local[3:])

    def _function(self, name: str, inputs: str, outputs: dict[str, ca.SX]) -> ca.Function:
        """A Function of the model's symbols named by the letters of ``inputs`` (q, v, a)."""
        symbols = {"q": self._q, "v": self._v, "a": self._a}
        return ca.Function(
            _identifier(name),
            [symbols[s] for s in inputs],
            list(outputs.values()),
            list(inputs),
            list(outputs),
            _OPTIONS,
        )

    # -- configuration space ---------------------------------------------------------

    @functools.cached_property
    def integrate(self) -> ca.Function:
        """``(q (nq), dq (nv)) -> q (nq)``: pinocchio's ``integrate``, ``q (+) dq``.

        Free-flyer: ``M = M(q) exp6(dq)`` (dq in the base local frame); the quaternion is
        kept in the hemisphere of the input one and renormalized to first order.
        """
        q, dq = ca.SX.sym("q", self.nq), ca.SX.sym("dq", self.nv)
        parts = []
        for i in range(1, self.model.njoints):
            sq, sv = self._joint_slices(i)
            parts.append(self._joints[i].integrate(q[sq], dq[sv]))
        return ca.Function("integrate", [q, dq], [ca.vertcat(*parts)], ["q", "dq"], ["q_next"], _OPTIONS)

    @functools.cached_property
    def difference(self) -> ca.Function:
        """``(q0, q1) -> dq (nv)``: pinocchio's ``difference``, with integrate(q0, dq) = q1.

        Free-flyer: ``log6(M(q0)^-1 M(q1))``, rotation angle in [0, pi].
        """
        q0, q1 = ca.SX.sym("q0", self.nq), ca.SX.sym("q1", self.nq)
        parts = []
        for i in range(1, self.model.njoints):
            sq, _ = self._joint_slices(i)
            parts.append(self._joints[i].difference(q0[sq], q1[sq]))
        return ca.Function("difference", [q0, q1], [ca.vertcat(*parts)], ["q0", "q1"], ["dq"], _OPTIONS)

    # -- frames ----------------------------------------------------------------------

    @_cached
    def frame_placement(self, frame: str) -> ca.Function:
        """``q -> (position (3), rotation (3x3))`` of ``frame`` in the world, m."""
        fr = self._frame(frame)
        oMf = self._kinematics.placements[fr.parentJoint] * SE3.from_pin(fr.placement)
        return self._function(
            f"frame_placement_{frame}",
            "q",
            {"position": oMf.translation, "rotation": oMf.rotation},
        )

    @_cached
    def frame_velocity(self, frame: str, reference: pin.ReferenceFrame = pin.LOCAL) -> ca.Function:
        """``(q, v) -> (linear m/s, angular rad/s)`` of ``frame``, ``pin.getFrameVelocity``."""
        motion = self._frame_motion(frame, reference, self._kinematics.velocities)
        return self._function(f"frame_velocity_{frame}_{reference}", "qv", {"velocity": motion})

    @_cached
    def frame_acceleration(self, frame: str, reference: pin.ReferenceFrame = pin.LOCAL) -> ca.Function:
        """``(q, v, a) -> 6``: ``pin.getFrameAcceleration`` of ``frame``.

        This is the *spatial* acceleration (the derivative of the body's spatial velocity in
        the frame, m/s^2 and rad/s^2), rotated to world axes for ``LOCAL_WORLD_ALIGNED``;
        the classical acceleration of the frame origin is ``linear + w x v`` (local
        quantities), pinocchio's ``getFrameClassicalAcceleration``.
        """
        motion = self._frame_motion(frame, reference, self._kinematics.accelerations)
        return self._function(f"frame_acceleration_{frame}_{reference}", "qva", {"acceleration": motion})

    @_cached
    def frame_jacobian(self, frame: str, reference: pin.ReferenceFrame = pin.LOCAL) -> ca.Function:
        """``q -> J (6 x nv)`` with ``J v`` the frame velocity: ``pin.computeFrameJacobian``."""
        motion = self._frame_motion(frame, reference, self._kinematics.velocities)
        return self._function(f"frame_jacobian_{frame}_{reference}", "q", {"J": ca.jacobian(motion, self._v)})

    # -- centre of mass and centroidal momentum --------------------------------------

    @functools.cached_property
    def _centroidal(self) -> tuple[ca.SX, ca.SX, ca.SX]:
        """CoM, centroidal momentum and its rate (world axes, at the CoM)."""
        kin, bodies = self._kinematics, range(1, self.model.njoints)
        mass = sum(self._inertias[i].mass for i in bodies)
        com = (
            sum(self._inertias[i].mass * kin.placements[i].act_point(self._inertias[i].lever) for i in bodies)
            / mass
        )
        momenta = {i: self._inertias[i].momentum(kin.velocities[i]) for i in bodies}
        h = sum(kin.placements[i].act_force(momenta[i]) for i in bodies)
        dh = sum(
            kin.placements[i].act_force(
                self._inertias[i].momentum(kin.accelerations[i])
                + motion_cross_force(kin.velocities[i], momenta[i])
            )
            for i in bodies
        )

        def at_com(f: ca.SX) -> ca.SX:  # the com moves parallel to h: d/dt(com) x h = 0
            return ca.vertcat(f[:3], f[3:] - ca.cross(com, f[:3]))

        return com, at_com(h), at_com(dh)

    @functools.cached_property
    def com(self) -> ca.Function:
        """``q -> com (3)``, m: ``pin.centerOfMass``."""
        return self._function("com", "q", {"com": self._centroidal[0]})

    @functools.cached_property
    def centroidal_momentum(self) -> ca.Function:
        """``(q, v) -> hg (6)``: linear (kg m/s) and angular (kg m^2/s) momentum about the
        CoM in world axes, ``pin.computeCentroidalMomentum``."""
        return self._function("centroidal_momentum", "qv", {"hg": self._centroidal[1]})

    @functools.cached_property
    def centroidal_map(self) -> ca.Function:
        """``q -> Ag (6 x nv)`` with ``hg = Ag v``: ``pin.computeCentroidalMap``."""
        return self._function("centroidal_map", "q", {"Ag": ca.jacobian(self._centroidal[1], self._v)})

    @functools.cached_property
    def centroidal_momentum_rate(self) -> ca.Function:
        """``(q, v, a) -> dhg (6)``, the time derivative of ``hg`` (N, N m; gravity not
        included): ``pin.computeCentroidalMomentumTimeVariation``."""
        return self._function("centroidal_momentum_rate", "qva", {"dhg": self._centroidal[2]})

    # -- dynamics --------------------------------------------------------------------

    @functools.cached_property
    def rnea(self) -> ca.Function:
        """``(q, v, a) -> tau (nv)`` = ``M a + b`` with gravity ``model.gravity``: ``pin.rnea``."""
        tau = self._rnea(self._q, self._v, self._a, True, {})
        return self._function("rnea", "qva", {"tau": tau})

    @_cached
    def rnea_with_wrenches(self, frames: tuple[str, ...]) -> ca.Function:
        """``(q, v, a, w_1, ..., w_k) -> tau (nv)`` = ``M a + b - sum_i J_i^T w_i``.

        ``w_i = (force N, torque N m)`` is the wrench exerted *on* the robot at the origin of
        ``frames[i]``, expressed in that frame (``J_i`` its LOCAL frame Jacobian); pinocchio's
        ``rnea(model, data, q, v, a, fext)`` with the wrenches moved to the parent joints.

        Raises
        ------
        ValueError
            If a frame is unknown, repeated, or attached to the universe.
        """
        if len(set(frames)) != len(frames):
            raise RobotError(f"repeated frame in {frames}", name="frames", value=list(frames))
        wrenches = [ca.SX.sym(f"w_{k}", 6) for k in range(len(frames))]
        fext: dict[int, ca.SX] = {}
        for frame, w in zip(frames, wrenches, strict=True):
            fr = self._frame(frame)
            if fr.parentJoint == 0:
                raise RobotError(
                    f"frame {frame!r} is fixed to the universe: no wrench acts on it",
                    name="frames",
                    value=frame,
                )
            force = SE3.from_pin(fr.placement).act_force(w)
            fext[fr.parentJoint] = fext.get(fr.parentJoint, 0) + force
        tau = self._rnea(self._q, self._v, self._a, True, fext)
        return ca.Function(
            _identifier("rnea_with_wrenches_" + "_".join(frames)),
            [self._q, self._v, self._a, *wrenches],
            [tau],
            ["q", "v", "a", *(f"w_{_identifier(f)}" for f in frames)],
            ["tau"],
            _OPTIONS,
        )

    @functools.cached_property
    def mass_matrix(self) -> ca.Function:
        """``q -> M (nv x nv)``, full and symmetric: ``pin.crba``."""
        tau = self._rnea(self._q, ca.SX.zeros(self.nv), self._a, False, {})
        return self._function("mass_matrix", "q", {"M": ca.jacobian(tau, self._a)})

    @functools.cached_property
    def nonlinear_effects(self) -> ca.Function:
        """``(q, v) -> b (nv)`` = Coriolis, centrifugal and gravity torques:
        ``pin.nonLinearEffects``."""
        tau = self._rnea(self._q, self._v, ca.SX.zeros(self.nv), True, {})
        return self._function("nonlinear_effects", "qv", {"b": tau})
