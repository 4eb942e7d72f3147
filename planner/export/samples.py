"""A planned motion sampled at a control rate: the quantities every export format writes.

:func:`control_samples` samples a :class:`~planner.solution.Solution` at ``rate`` Hz on the
scheme's own interpolant (:meth:`~planner.solution.Solution.sample`), at the times
``t_0 + k / rate`` up to the end of the motion, and derives from ``q, v, a`` and the contact
wrenches what a whole-body controller takes as references (pinocchio numerics):

==========================  ================================================================
quantity                    what it holds
==========================  ================================================================
``q``                       configuration: base position (m, world) and orientation
                            quaternion ``qx qy qz qw``, then the joints (rad, or m)
``v``, ``a``                base linear and angular velocity (acceleration) in the base
                            frame, then the joint rates (pinocchio's tangent space)
``tau``                     joint torques: the planned ones (full dynamics), else the inverse
                            dynamics of ``q, v, a`` with the contact wrenches as external
                            forces (the joint rows of ``pin.rnea``)
``wrench_sole.<contact>``   the ground's wrench on the contact, in its sole frame at the sole
                            centre (N, N m; zero off the ground)
``wrench_world.<contact>``  the same wrench in world axes, still about the sole centre
``cop.<contact>``           centre of pressure in the world (m); NaN where ``fz <= 0``
``com``                     centre of mass in the world (m)
``momentum``                centroidal momentum: linear, and angular about the CoM, world axes
``momentum_rate``           its time derivative (N, N m)
``contact``                 whether each contact is on the ground (bool)
==========================  ================================================================

Each :class:`Quantity` names its components (joint names for the joint parts) and their units;
the formats of :mod:`planner.export` write them in their headers or schemas.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pinocchio as pin

from planner import checks
from planner.contact import external_forces
from planner.cwc import centre_of_pressure
from planner.errors import ExportError

MAX_SAMPLES = 1_000_000
"""Most samples an export holds (rate times duration)."""
FORMAT_VERSION = 1
"""Version of the layout of the quantities (names, components, units) the exports write."""
BASE = ("base_x", "base_y", "base_z")
WRENCH = ("fx", "fy", "fz", "tx", "ty", "tz")
MOMENTUM = ("linear_x", "linear_y", "linear_z", "angular_x", "angular_y", "angular_z")
XYZ = ("x", "y", "z")


@dataclass(frozen=True)
class Quantity:
    """One quantity sampled at every time: ``values`` (n, len(components)), float or bool.

    ``key`` is its name as a path (``("q",)``, ``("wrench_sole", "left_foot")``); ``name`` joins
    it with dots, the flat column of a component is ``name + "." + component``.
    """

    key: tuple[str, ...]
    components: tuple[str, ...]
    units: tuple[str, ...]
    description: str
    values: np.ndarray

    @property
    def name(self) -> str:
        return ".".join(self.key)

    def columns(self) -> list[str]:
        """The flat column names of the components."""
        return [f"{self.name}.{component}" for component in self.components]


@dataclass(frozen=True)
class Samples:
    """A motion at a control rate: times ``t`` (n,), s, and the :class:`Quantity` list.

    ``header`` holds the provenance and the conventions (JSON-ready): the robot, problem,
    dynamics, scheme, rate, joint names, contacts, where ``tau`` comes from, the frames.
    """

    t: np.ndarray
    quantities: list[Quantity]
    header: dict[str, Any] = field(default_factory=dict)

    def __getitem__(self, name: str) -> Quantity:
        for quantity in self.quantities:
            if quantity.name == name:
                return quantity
        raise KeyError(name)

    def flat(self) -> list[tuple[str, str, np.ndarray]]:
        """``(column, unit, values (n,))`` of the time and of every component, in order."""
        out = [("time", "s", self.t)]
        for quantity in self.quantities:
            out += zip(quantity.columns(), quantity.units, quantity.values.T, strict=True)
        return out


def sample_times(t0: float, t1: float, rate: float) -> np.ndarray:
    """``t0 + k / rate`` (s) for ``k = 0, 1, ...`` while at most ``t1`` (to a nanosecond).

    Raises
    ------
    ExportError
        If ``rate`` is not a positive number (Hz), or gives more than :data:`MAX_SAMPLES`.
    """
    rate = checks.positive("rate", rate, ExportError, note="Hz")
    count = math.floor((t1 - t0) * rate + 1e-9 * rate) + 1
    if count > MAX_SAMPLES:
        raise ExportError(
            f"rate {rate:g} Hz gives {count} samples over {t1 - t0:g} s, more than {MAX_SAMPLES}",
            name="rate",
            value=rate,
        )
    return t0 + np.arange(count) / rate


def joint_coordinates(model: pin.Model) -> tuple[list[tuple[str, str]], list[tuple[str, str]]]:
    """``(name, unit)`` of the joint coordinates of ``q[7:]`` and of ``v[6:]`` (the actuated
    joints, after the free flyer): a prismatic joint's in m, a revolute one's in rad; an
    unbounded revolute joint has the coordinates ``<joint>_cos`` and ``<joint>_sin`` (unit ``-``)
    in ``q``.

    Raises
    ------
    ExportError
        For a joint of more than one degree of freedom (spherical, planar, ...).
    """
    q_coordinates, v_coordinates = [], []
    for j in range(2, model.njoints):
        joint, name = model.joints[j], model.names[j]
        unit = "m" if "Prismatic" in joint.shortname() else "rad"
        if joint.nv != 1 or joint.nq > 2:
            raise ExportError(f"joint {name!r} ({joint.shortname()}) has {joint.nv} degrees of "
                              "freedom; an export names one coordinate per joint", name="joint", value=name)
        q_coordinates += [(name, unit)] if joint.nq == 1 else [(f"{name}_cos", "-"), (f"{name}_sin", "-")]
        v_coordinates.append((name, unit))
    return q_coordinates, v_coordinates


def control_samples(solution: Any, robot: Any, rate: float) -> Samples:
    """``solution`` (a :class:`~planner.solution.Solution`) of ``robot`` sampled at ``rate`` Hz:
    see the module docstring for the quantities.

    Raises
    ------
    ExportError
        If ``rate`` is not a positive number, or gives more than :data:`MAX_SAMPLES` samples.
    """
    model = robot.model
    times = sample_times(float(solution.t[0]), float(solution.t[-1]), rate)
    sampled = solution.sample(times, model)
    q, v, a = sampled["q"], sampled["v"], sampled["a"]
    n, contacts = len(times), solution.contacts
    soles = {c: robot.contacts[c].frame for c in contacts}
    frames = {c: model.getFrameId(soles[c]) for c in contacts}
    data = model.createData()
    com, momentum, rate_of_momentum = np.zeros((n, 3)), np.zeros((n, 6)), np.zeros((n, 6))
    world = {c: np.zeros((n, 6)) for c in contacts}
    cops = {c: np.full((n, 3), np.nan) for c in contacts}
    inverse = np.zeros((n, model.nv - 6))
    for k in range(n):
        pin.forwardKinematics(model, data, q[k], v[k], a[k])
        pin.updateFramePlacements(model, data)
        com[k] = pin.centerOfMass(model, data, q[k], v[k], a[k])
        pin.computeCentroidalMomentumTimeVariation(model, data, q[k], v[k], a[k])
        momentum[k], rate_of_momentum[k] = data.hg.vector, data.dhg.vector
        for c, fid in frames.items():
            placement, wrench = data.oMf[fid], sampled["wrenches"][c][k]
            R = placement.rotation
            world[c][k] = np.concatenate([R @ wrench[:3], R @ wrench[3:]])
            if wrench[2] > 0.0:
                cops[c][k] = R @ np.append(centre_of_pressure(wrench), 0.0) + placement.translation
        if "tau" not in sampled:
            fext = external_forces(model, {soles[c]: sampled["wrenches"][c][k] for c in contacts})
            inverse[k] = pin.rnea(model, data, q[k], v[k], a[k], fext)[6:]
    tau = sampled.get("tau", inverse)
    q_joints, v_joints = joint_coordinates(model)
    joints, joint_unit = [name for name, _ in v_joints], [unit for _, unit in v_joints]
    q_names = (*BASE, "base_qx", "base_qy", "base_qz", "base_qw", *(name for name, _ in q_joints))
    q_units = ("m",) * 3 + ("-",) * 4 + tuple(unit for _, unit in q_joints)
    tangent = (*BASE, "base_rx", "base_ry", "base_rz", *joints)
    rate_units = ("m/s",) * 3 + ("rad/s",) * 3 + tuple(f"{u}/s" for u in joint_unit)
    acc_units = ("m/s^2",) * 3 + ("rad/s^2",) * 3 + tuple(f"{u}/s^2" for u in joint_unit)
    effort = tuple("N" if u == "m" else "N m" for u in joint_unit)
    source = "planned (full dynamics)" if "tau" in sampled else "inverse dynamics (rnea, contact wrenches)"
    quantities = [
        Quantity(("q",), q_names, q_units, "configuration: base position (world) and orientation "
                 "quaternion, then the joints", q),
        Quantity(("v",), tangent, rate_units, "velocity: base linear and angular velocity in the base "
                 "frame, then the joint rates", v),
        Quantity(("a",), tangent, acc_units, "acceleration, in the tangent space of v", a),
        Quantity(("tau",), tuple(joints), effort, f"joint torques: {source}", tau),
    ]  # fmt: skip
    wrench_units = ("N",) * 3 + ("N m",) * 3
    for c in contacts:
        quantities.append(Quantity(("wrench_sole", c), WRENCH, wrench_units,
                                   f"ground wrench on {c}, sole frame, about the sole centre",
                                   sampled["wrenches"][c]))  # fmt: skip
    for c in contacts:
        quantities.append(Quantity(("wrench_world", c), WRENCH, wrench_units,
                                   f"ground wrench on {c}, world axes, about the sole centre", world[c]))
    for c in contacts:
        quantities.append(Quantity(("cop", c), XYZ, ("m",) * 3,
                                   f"centre of pressure of {c}, world; NaN where fz <= 0", cops[c]))
    quantities += [
        Quantity(("com",), XYZ, ("m",) * 3, "centre of mass, world", com),
        Quantity(("momentum",), MOMENTUM, ("kg m/s",) * 3 + ("kg m^2/s",) * 3,
                 "centroidal momentum: linear, and angular about the CoM, world axes", momentum),
        Quantity(("momentum_rate",), MOMENTUM, ("N",) * 3 + ("N m",) * 3,
                 "time derivative of the centroidal momentum", rate_of_momentum),
        Quantity(("contact",), tuple(contacts), ("bool",) * len(contacts), "whether each contact is "
                 "on the ground", np.stack([solution.active_at(c, times) for c in contacts], axis=1)),
    ]  # fmt: skip
    header = {
        "format_version": FORMAT_VERSION,
        "robot": solution.robot,
        "problem": solution.problem,
        "dynamics": solution.dynamics,
        "scheme": solution.scheme,
        "rate": float(rate),
        "samples": n,
        "joint_names": joints,
        "contacts": contacts,
        "contact_frames": soles,
        "tau": source,
        "frames": "world: z up, m; base velocity in the base frame; wrenches exerted by the ground "
        "on the robot",
    }
    return Samples(times, quantities, header)


def joint_positions(model: pin.Model, q: np.ndarray) -> np.ndarray:
    """One position per actuated joint (n, nv - 6) from configurations ``q`` (n, nq): the
    coordinate, or the angle ``atan2(sin, cos)`` of an unbounded revolute joint (rad)."""
    q = np.atleast_2d(q)
    columns = []
    for j in range(2, model.njoints):
        i = model.joints[j].idx_q
        columns.append(q[:, i] if model.joints[j].nq == 1 else np.arctan2(q[:, i + 1], q[:, i]))
    return np.stack(columns, axis=1)
