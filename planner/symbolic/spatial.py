"""Spatial algebra in CasADi SX, with pinocchio's conventions.

* A motion (twist) or a force (wrench) is a 6-vector ``(linear, angular)``:
  a spatial velocity ``(v, w)`` in m/s and rad/s, a spatial acceleration, or a
  wrench ``(f, tau)`` in N and N m, all expressed in some frame and taken at
  its origin.
* ``SE3(R, p)`` is the placement of a frame B in a frame A: ``x_A = R x_B + p``.
  ``act`` maps B coordinates to A coordinates, ``act_inv`` maps A to B, like
  ``pin.SE3.act`` / ``pin.SE3.actInv``.
* A rigid-body inertia is pinocchio's: mass m, centre of mass c (the ``lever``)
  and rotational inertia I about the centre of mass, in the body frame.

Numeric constants (joint placements, inertias, axes) enter as SX constants, so
CasADi folds the zeros and ones of axis-aligned data away.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np
import pinocchio as pin

#: Numeric entries closer than this to 0 or +-1 are snapped to it: URDF roll-pitch-yaw
#: angles of pi/2 give 6e-17 instead of 0, which would otherwise cost SX instructions.
SNAP = 1e-14


def snap(x: np.ndarray) -> np.ndarray:
    """A copy of ``x`` with the entries within :data:`SNAP` of 0, 1 or -1 set to them."""
    x = np.array(x, dtype=float)
    for value in (0.0, 1.0, -1.0):
        x[np.abs(x - value) < SNAP] = value
    return x


def skew(u: ca.SX) -> ca.SX:
    """The 3x3 matrix ``[u]x`` with ``[u]x y = u x y``."""
    return ca.vertcat(
        ca.horzcat(0, -u[2], u[1]),
        ca.horzcat(u[2], 0, -u[0]),
        ca.horzcat(-u[1], u[0], 0),
    )


@dataclass(frozen=True)
class SE3:
    """Placement ``(rotation 3x3, translation 3)`` of a frame B in a frame A (see module doc)."""

    rotation: ca.SX
    translation: ca.SX

    @staticmethod
    def from_pin(placement: pin.SE3) -> SE3:
        """A numeric pinocchio placement as SX constants (entries snapped, see :func:`snap`)."""
        return SE3(ca.SX(snap(placement.rotation)), ca.SX(snap(placement.translation)))

    def __mul__(self, other: SE3) -> SE3:
        """Composition ``aMc = aMb * bMc``."""
        return SE3(
            self.rotation @ other.rotation,
            self.rotation @ other.translation + self.translation,
        )

    def act_point(self, x: ca.SX) -> ca.SX:
        """Coordinates in A of the point with coordinates ``x`` in B."""
        return self.rotation @ x + self.translation

    def act_inv_motion(self, m: ca.SX) -> ca.SX:
        """A motion expressed in A, re-expressed in B (at B's origin)."""
        rt = self.rotation.T
        return ca.vertcat(rt @ (m[:3] - ca.cross(self.translation, m[3:])), rt @ m[3:])

    def act_force(self, f: ca.SX) -> ca.SX:
        """A force expressed in B, re-expressed in A (at A's origin)."""
        lin = self.rotation @ f[:3]
        return ca.vertcat(lin, self.rotation @ f[3:] + ca.cross(self.translation, lin))


def motion_cross_motion(v: ca.SX, m: ca.SX) -> ca.SX:
    """``v x m``: the rate of a motion ``m`` carried by a frame moving at ``v``."""
    return ca.vertcat(
        ca.cross(v[3:], m[:3]) + ca.cross(v[:3], m[3:]),
        ca.cross(v[3:], m[3:]),
    )


def motion_cross_force(v: ca.SX, f: ca.SX) -> ca.SX:
    """``v x* f``: the rate of a force ``f`` carried by a frame moving at ``v``."""
    return ca.vertcat(
        ca.cross(v[3:], f[:3]),
        ca.cross(v[3:], f[3:]) + ca.cross(v[:3], f[:3]),
    )


@dataclass(frozen=True)
class Inertia:
    """Rigid-body inertia ``(mass kg, lever m (3), inertia kg m^2 about the CoM (3x3))``."""

    mass: float
    lever: ca.SX
    inertia: ca.SX

    @staticmethod
    def from_pin(inertia: pin.Inertia) -> Inertia:
        return Inertia(float(inertia.mass), ca.SX(snap(inertia.lever)), ca.SX(snap(inertia.inertia)))

    def momentum(self, v: ca.SX) -> ca.SX:
        """The momentum ``Y v`` (a force) of the body moving at ``v``, both in the body frame."""
        lin = self.mass * (v[:3] - ca.cross(self.lever, v[3:]))
        return ca.vertcat(lin, self.inertia @ v[3:] + ca.cross(self.lever, lin))
