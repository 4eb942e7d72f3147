"""Joint models in CasADi SX: placement, motion subspace and Lie-group operations.

Each joint follows pinocchio's joint model of the same kind:

* ``placement(q)`` is the joint transform ``M_j(q)`` (child joint frame in the frame
  after the joint placement), so a joint's frame is ``oMi = oMparent * jointPlacement * M_j``;
* ``motion_subspace`` is the constant 6 x nv matrix ``S`` of the joint velocity in the
  joint's (child) frame: the joint's spatial velocity is ``S v_j``, its bias ``c`` is zero
  for every kind supported here;
* ``integrate`` / ``difference`` are pinocchio's ``integrate`` / ``difference`` on the
  joint's configuration space.

Supported: free-flyer (SE(3), ``q = [x y z qx qy qz qw]``, ``v = [linear, angular]`` in the
base local frame), revolute (any axis; q = angle in rad), unbounded revolute (any axis;
``q = [cos, sin]``, nv = 1), prismatic (any axis; q in m).

Unit-norm requirement: the rotation of a quaternion or of a ``(cos, sin)`` pair is computed
by the polynomial formula that is a rotation only for unit norm, exactly as pinocchio does.
``integrate`` keeps the norm at 1 (it renormalizes to first order, like pinocchio), so
configurations must come from ``integrate`` (or be normalized), not be free variables.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Callable

import casadi as ca
import numpy as np
import pinocchio as pin

from planner.symbolic.spatial import SE3, skew, snap

#: Series terms smaller than this (relative to the first one) at the branch bound are dropped.
_SERIES_TOL = 1e-18


def _series(coefficient: Callable[[int], float], x: ca.SX, x_max: float) -> ca.SX:
    """``sum_k coefficient(k) x^k`` (Horner), truncated where the terms at ``x_max`` vanish."""
    coefficients = [coefficient(0)]
    while abs(coefficient(len(coefficients))) * x_max ** len(coefficients) > _SERIES_TOL * abs(
        coefficients[0]
    ):
        coefficients.append(coefficient(len(coefficients)))
    result = ca.SX(coefficients[-1])
    for c in reversed(coefficients[:-1]):
        result = result * x + c
    return result


def _piecewise(
    x: ca.SX, x_max: float, series: Callable[[ca.SX], ca.SX], closed: Callable[[ca.SX], ca.SX]
) -> ca.SX:
    """``series(x)`` for ``x < x_max``, else ``closed(x)``.

    Each branch is fed only arguments on its own side (the other side gets ``0`` or
    ``x_max``): the closed forms are 0/0 at x = 0, and a NaN partial derivative of the branch
    not taken would still leak into reverse-mode derivatives (0 * NaN).
    """
    small = x < x_max
    return ca.if_else(small, series(ca.if_else(small, x, 0)), closed(ca.if_else(small, x_max, x)))


# The SE(3) exp/log coefficients are series in a squared angle below these bounds (the closed
# forms are singular at 0). The bounds are wide so that the closed forms' cancellation errors
# stay below 1e-13 in value, gradient and Hessian; the series are carried to 1e-18.
_EXP_THETA2_MAX = 0.25  # theta^2, theta the rotation angle
_LOG_SIN2_MAX = 0.01  # sin^2(theta/2)

# Bernoulli numbers B_0, B_2, ..., B_14 (the log series needs up to B_14) as
# scipy.special.bernoulli gives them, tabulated (importing scipy costs 0.1 s): within 1.7e-12 of
# the exact values (tests/test_solve_path.py), a difference below 1e-16 in the series, but the
# exact values would change the iterates of the fragile talos_sway problem.
_BERNOULLI_EVEN = (
    1.0,
    0.16666666666666666,
    -0.033333333333275914,
    0.02380952380952236,
    -0.03333333333333301,
    0.07575757575757562,
    -0.253113553113553,
    1.1666666666666672,
)


def quaternion_product(a: ca.SX, b: ca.SX) -> ca.SX:
    """Hamilton product ``a * b`` of quaternions stored ``(x, y, z, w)``."""
    ua, ub = a[:3], b[:3]
    return ca.vertcat(a[3] * ub + b[3] * ua + ca.cross(ua, ub), a[3] * b[3] - ca.dot(ua, ub))


def quaternion_to_rotation(quat: ca.SX) -> ca.SX:
    """Rotation matrix of a unit quaternion ``(x, y, z, w)`` (Eigen's formula, as pinocchio)."""
    x, y, z, w = quat[0], quat[1], quat[2], quat[3]
    tx, ty, tz = 2 * x, 2 * y, 2 * z
    twx, twy, twz = tx * w, ty * w, tz * w
    txx, txy, txz = tx * x, ty * x, tz * x
    tyy, tyz, tzz = ty * y, tz * y, tz * z
    return ca.vertcat(
        ca.horzcat(1 - (tyy + tzz), txy - twz, txz + twy),
        ca.horzcat(txy + twz, 1 - (txx + tzz), tyz - twx),
        ca.horzcat(txz - twy, tyz + twx, 1 - (txx + tyy)),
    )


def _first_order_normalize(x: ca.SX) -> ca.SX:
    """``x (3 - |x|^2) / 2``: pinocchio's renormalization of a nearly unit quaternion."""
    return x * (3 - ca.dot(x, x)) / 2


def _exp_closed(theta2: ca.SX) -> ca.SX:
    theta = ca.sqrt(theta2)
    sin_half, cos_half = ca.sin(theta / 2), ca.cos(theta / 2)
    return ca.vertcat(
        sin_half / theta,
        cos_half,
        2 * sin_half**2 / theta2,  # (1 - cos t) / t^2
        (theta - 2 * sin_half * cos_half) / (theta2 * theta),  # (t - sin t) / t^3
    )


def _exp_series(theta2: ca.SX) -> ca.SX:
    f = math.factorial
    return ca.vertcat(
        *(
            _series(c, theta2, _EXP_THETA2_MAX)
            for c in (
                lambda k: (-1) ** k / (2 ** (2 * k + 1) * f(2 * k + 1)),
                lambda k: (-1) ** k / (4**k * f(2 * k)),
                lambda k: (-1) ** k / f(2 * k + 2),
                lambda k: (-1) ** k / f(2 * k + 3),
            )
        )
    )


def exp6(nu: ca.SX) -> tuple[ca.SX, ca.SX]:
    """SE(3) exponential of a twist ``nu = (v, w)``: ``(translation V(w) v, unit quaternion)``.

    The quaternion is ``(sin(t/2) w/t, cos(t/2))``, t = |w|; its sign is flipped when
    cos(t/2) < 0, i.e. t > pi, as pinocchio's integrate keeps the result in the hemisphere
    of the start quaternion.
    """
    v, w = nu[:3], nu[3:]
    # sin(t/2)/t, cos(t/2), (1 - cos t)/t^2, (t - sin t)/t^3
    coef = _piecewise(ca.dot(w, w), _EXP_THETA2_MAX, _exp_series, _exp_closed)
    quat = ca.vertcat(coef[0] * w, coef[1])
    quat = ca.if_else(coef[1] < 0, -quat, quat)
    wxv = ca.cross(w, v)
    return v + coef[2] * wxv + coef[3] * ca.cross(w, wxv), quat


def log6(translation: ca.SX, quat: ca.SX) -> ca.SX:
    """SE(3) logarithm ``(V(w)^-1 p, w)`` of a placement given as ``(p, unit quaternion)``.

    The rotation angle is taken in [0, pi] (the quaternion is flipped to w >= 0), as
    pinocchio's ``log3``. Scale-invariant in the quaternion, like the angle itself.
    """
    quat = ca.if_else(quat[3] < 0, -quat, quat)
    u, norm = quat[:3], ca.norm_2(quat)
    cos_half = quat[3] / norm
    # theta / |u|, and beta = (1 - (t/2) cot(t/2)) / t^2 (the [w]x^2 coefficient of V^-1),
    # as functions of x = sin^2(theta/2).
    beta_max = (2 * math.asin(math.sqrt(_LOG_SIN2_MAX))) ** 2

    def series(x: ca.SX) -> ca.SX:
        # 2 asin(s)/s = sum_k 2 C(2k, k) s^2k / (4^k (2k + 1)); beta = sum_n |B_2n| t^(2n-2)/(2n)!
        ratio = _series(lambda k: 2 * math.comb(2 * k, k) / (4**k * (2 * k + 1)), x, _LOG_SIN2_MAX)
        beta = _series(
            lambda k: abs(_BERNOULLI_EVEN[k + 1]) / math.factorial(2 * k + 2),
            ratio**2 * x,
            beta_max,
        )
        return ca.vertcat(ratio, beta)

    def closed(x: ca.SX) -> ca.SX:
        sin_half = ca.sqrt(x)
        theta = 2 * ca.atan2(sin_half, cos_half)
        return ca.vertcat(theta / sin_half, (1 - theta / 2 * cos_half / sin_half) / theta**2)

    ratio, beta = ca.vertsplit(_piecewise(ca.dot(u, u) / norm**2, _LOG_SIN2_MAX, series, closed))
    w = ratio / norm * u
    wxp = ca.cross(w, translation)
    return ca.vertcat(translation - wxp / 2 + beta * ca.cross(w, wxp), w)


class Joint(ABC):
    """A joint model (see module doc); ``motion_subspace`` is the numeric 6 x nv matrix S."""

    nq: int
    nv: int

    def __init__(self, motion_subspace: np.ndarray) -> None:
        self.motion_subspace = motion_subspace

    @abstractmethod
    def placement(self, q: ca.SX) -> SE3:
        """Joint transform ``M_j(q)``."""

    @abstractmethod
    def integrate(self, q: ca.SX, v: ca.SX) -> ca.SX:
        """Configuration reached from ``q`` moving at ``v`` for unit time (nq)."""

    @abstractmethod
    def difference(self, q0: ca.SX, q1: ca.SX) -> ca.SX:
        """Tangent vector ``v`` (nv) with ``integrate(q0, v) = q1``."""


class _VectorSpaceJoint(Joint):
    """A 1-DoF joint whose configuration is a real number (angle or displacement)."""

    nq = nv = 1

    def integrate(self, q: ca.SX, v: ca.SX) -> ca.SX:
        return q + v

    def difference(self, q0: ca.SX, q1: ca.SX) -> ca.SX:
        return q1 - q0


def _rotation_about(axis: np.ndarray, cos: ca.SX, sin: ca.SX) -> ca.SX:
    """Rodrigues' rotation about a unit ``axis``, as ``cos (I - u u^T) + sin [u]x + u u^T``."""
    uut = np.outer(axis, axis)
    return cos * ca.SX(np.eye(3) - uut) + sin * skew(ca.SX(axis)) + ca.SX(uut)


class Revolute(_VectorSpaceJoint):
    """Revolute joint about ``axis`` (JointModelRX/RY/RZ/RevoluteUnaligned); q in rad."""

    def __init__(self, motion_subspace: np.ndarray) -> None:
        super().__init__(motion_subspace)
        self.axis = motion_subspace[3:, 0]

    def placement(self, q: ca.SX) -> SE3:
        return SE3(_rotation_about(self.axis, ca.cos(q[0]), ca.sin(q[0])), ca.SX.zeros(3))


class RevoluteUnbounded(Joint):
    """Unbounded revolute joint (JointModelRUBX/..., URDF continuous): ``q = [cos, sin]``."""

    nq, nv = 2, 1

    def __init__(self, motion_subspace: np.ndarray) -> None:
        super().__init__(motion_subspace)
        self.axis = motion_subspace[3:, 0]

    def placement(self, q: ca.SX) -> SE3:
        return SE3(_rotation_about(self.axis, q[0], q[1]), ca.SX.zeros(3))

    def integrate(self, q: ca.SX, v: ca.SX) -> ca.SX:
        c, s = ca.cos(v[0]), ca.sin(v[0])
        return _first_order_normalize(ca.vertcat(c * q[0] - s * q[1], s * q[0] + c * q[1]))

    def difference(self, q0: ca.SX, q1: ca.SX) -> ca.SX:
        return ca.atan2(q0[0] * q1[1] - q0[1] * q1[0], q0[0] * q1[0] + q0[1] * q1[1])


class Prismatic(_VectorSpaceJoint):
    """Prismatic joint along ``axis`` (JointModelPX/PY/PZ/PrismaticUnaligned); q in m."""

    def __init__(self, motion_subspace: np.ndarray) -> None:
        super().__init__(motion_subspace)
        self.axis = motion_subspace[:3, 0]

    def placement(self, q: ca.SX) -> SE3:
        return SE3(ca.SX.eye(3), ca.SX(self.axis) * q[0])


class FreeFlyer(Joint):
    """Free-flyer joint on SE(3): ``q = [x y z qx qy qz qw]``, ``v = [linear, angular]`` local."""

    nq, nv = 7, 6

    def placement(self, q: ca.SX) -> SE3:
        return SE3(quaternion_to_rotation(q[3:]), q[:3])

    def integrate(self, q: ca.SX, v: ca.SX) -> ca.SX:
        """``q * exp6(v)`` (right multiplication: ``v`` is in the base local frame)."""
        translation, dquat = exp6(v)
        quat = _first_order_normalize(quaternion_product(q[3:], dquat))
        return ca.vertcat(q[:3] + quaternion_to_rotation(q[3:]) @ translation, quat)

    def difference(self, q0: ca.SX, q1: ca.SX) -> ca.SX:
        """``log6(M0^-1 M1)``."""
        conj0 = ca.vertcat(-q0[3:6], q0[6])
        translation = quaternion_to_rotation(q0[3:]).T @ (q1[:3] - q0[:3])
        return log6(translation, quaternion_product(conj0, q1[3:]))


_KINDS: dict[str, type[Joint]] = {
    "JointModelFreeFlyer": FreeFlyer,
    **dict.fromkeys(
        ("JointModelRX", "JointModelRY", "JointModelRZ", "JointModelRevoluteUnaligned"), Revolute
    ),
    **dict.fromkeys(
        (
            "JointModelRUBX",
            "JointModelRUBY",
            "JointModelRUBZ",
            "JointModelRevoluteUnboundedUnaligned",
        ),
        RevoluteUnbounded,
    ),
    **dict.fromkeys(
        ("JointModelPX", "JointModelPY", "JointModelPZ", "JointModelPrismaticUnaligned"),
        Prismatic,
    ),
}


def joint_from_pin(model: pin.Model, index: int) -> Joint:
    """The symbolic model of joint ``index`` of ``model``.

    The axis is read from pinocchio's own motion subspace (constant for these kinds).

    Raises
    ------
    ValueError
        If the joint's kind is not supported; the message names the joint and its kind.
    """
    jmodel = model.joints[index]
    kind = _KINDS.get(jmodel.shortname())
    if kind is None:
        raise ValueError(
            f"joint {model.names[index]!r} is a {jmodel.shortname()}, which planner.symbolic "
            f"does not support (supported: {', '.join(sorted(_KINDS))})"
        )
    jdata = jmodel.createData()
    jmodel.calc(jdata, pin.neutral(model))
    return kind(snap(np.reshape(jdata.S, (6, jmodel.nv))))
