r"""Contact surfaces as data: the ground and the surfaces of a scene (stairs, ramps, stepping
stones, tables, walls: laid out by :mod:`planner.scenes`).

A :class:`Surface` is a rectangle placed anywhere in the world: its frame S has its
origin at the rectangle's centre, its x and y axes along the rectangle's length and
width, and its z axis along the **outward normal** (out of the material, towards
where the robot is). A contact frame (a sole, a palm) on the surface has its z axis
along the surface normal and its in-plane pose ``(x, y, yaw)`` in S: origin at
``(x, y, 0)`` in S, axes rotated by ``yaw`` (rad) about S's z axis.

An :class:`Environment` holds named surfaces; by default it holds ``"ground"``, the
plane z = 0 (a square of half size :data:`GROUND_HALF_SIZE` centred at the world
origin, normal up) with the robot's friction coefficient. Each surface has a solid body,
:func:`solid` (a box: a block down to the ground under treads and stones, a slab behind a wall),
the one the simulator collides with and the viewer draws.

Conventions: SI units (m, rad unless a parameter says ``_deg``), world z up.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, Literal, Protocol, TypeVar

import numpy as np
from numpy.typing import ArrayLike, NDArray

from planner import checks, scenes
from planner.cwc import _CORNER_SIGNS
from planner.errors import ContactError
from planner.wrench import placement

GROUND = "ground"
"""Name of the ground surface."""

GROUND_HALF_SIZE = 50.0
"""Half length and half width of the ground rectangle, m."""

SURFACE_THICKNESS = 0.04
"""Thickness (m) of the slab behind a surface that gets no block down to the ground (walls, see
:func:`solid`), in the simulator and the viewer."""

BLOCK_MAX_TILT_DEG = 45.0
"""Steepest surface (degrees between its normal and up) that :func:`solid` fills down to the ground."""

GROUND_TOLERANCE = 1e-9
"""Height (m) within which a corner counts as on the ground (z = 0) in :func:`solid`."""

CONTACT_KINDS: tuple[str, ...] = ("foot", "hand")

Expression = TypeVar("Expression")


@dataclass(frozen=True)
class CornerRows:
    r"""Linear rows keeping a sole's four corners inside a surface rectangle.

    For a sole of half sizes :math:`(a, b)` at in-plane pose :math:`(x, y, \psi)` in the
    surface frame, corner :math:`k` with signs :math:`(s_x, s_y)` (order of
    :data:`planner.cwc.ROW_NAMES`' corners :math:`C_1..C_4`) is at
    :math:`(x + s_x a \cos\psi - s_y b \sin\psi,\; y + s_x a \sin\psi + s_y b \cos\psi)`.
    It is inside the rectangle :math:`[-L, L] \times [-W, W]` iff the four rows
    (+x, -x, +y, -y) of :math:`A_k (x, y, \cos\psi, \sin\psi) \leq b_k` hold. The rows
    are linear in :math:`(x, y, \cos\psi, \sin\psi)`, so an optimizer that carries
    :math:`\cos\psi, \sin\psi` as variables gets linear constraints.

    Attributes
    ----------
    A :
        Array (16, 4): coefficients of :math:`(x, y, \cos\psi, \sin\psi)` (x, y in m).
    b :
        Array (16,): right-hand sides, m.
    """

    A: NDArray[np.float64]
    b: NDArray[np.float64]

    def values(self, x: Expression, y: Expression, cos_yaw: Expression, sin_yaw: Expression) -> list:
        r"""The 16 left-hand sides :math:`A (x, y, \cos\psi, \sin\psi) - b` (m), each <= 0 inside.

        Written as sums of products of floats with the arguments, so it takes CasADi
        SX/MX symbols, floats or numpy arrays (element-wise) alike.

        Parameters
        ----------
        x, y :
            Sole origin in the surface frame, m.
        cos_yaw, sin_yaw :
            Cosine and sine of the sole's yaw about the surface normal.

        Returns
        -------
        :
            List of 16 expressions of the arguments' type, in m.
        """
        return [
            float(a0) * x + float(a1) * y + float(a2) * cos_yaw + float(a3) * sin_yaw - float(bi)
            for (a0, a1, a2, a3), bi in zip(self.A, self.b, strict=True)
        ]

    def margins(self, x: ArrayLike, y: ArrayLike, yaw: ArrayLike) -> NDArray[np.float64]:
        """Slacks ``b - A (x, y, cos yaw, sin yaw)`` (m), shape (..., 16); all >= 0 inside.

        Parameters
        ----------
        x, y :
            Sole origin(s) in the surface frame, m (broadcast together with ``yaw``).
        yaw :
            Sole yaw(s) about the surface normal, rad.
        """
        x, y, yaw = np.broadcast_arrays(*(np.asarray(v, dtype=float) for v in (x, y, yaw)))
        z = np.stack([x, y, np.cos(yaw), np.sin(yaw)], axis=-1)
        return self.b - z @ self.A.T

    def inside(self, x: ArrayLike, y: ArrayLike, yaw: ArrayLike, tol: float = 0.0) -> NDArray[np.bool_]:
        """Whether all four corners are inside the rectangle (within ``tol``, m)."""
        return np.all(self.margins(x, y, yaw) >= -tol, axis=-1)


class _Sole(Protocol):
    half_length: float
    half_width: float


@dataclass(frozen=True)
class Surface:
    r"""A rectangular contact surface placed in the world.

    Parameters
    ----------
    name :
        Name of the surface, unique in its :class:`Environment`.
    rotation :
        Rotation (3, 3) of the surface frame S in the world: columns are S's axes;
        the third column is the outward normal.
    translation :
        Centre of the rectangle (origin of S) in the world, m.
    half_length :
        Half size of the rectangle along S's x axis, m.
    half_width :
        Half size of the rectangle along S's y axis, m.
    mu :
        Coulomb friction coefficient of the surface.

    Raises
    ------
    ContactError
        Naming the surface and the field: an empty name, zero area (a half size that
        is not positive), a non-finite pose, a rotation that is not one, mu <= 0.
    """

    name: str
    rotation: NDArray[np.float64]
    translation: NDArray[np.float64]
    half_length: float
    half_width: float
    mu: float

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name:
            raise ContactError(f"surface name must be a non-empty string, got {self.name!r}", name="name")
        try:
            R, p = placement(self.rotation, self.translation)
            sizes = [checks.positive(key, getattr(self, key), ContactError, note="m")
                     for key in ("half_length", "half_width")]  # fmt: skip
            mu = checks.positive("mu", self.mu, ContactError)
        except ContactError as exc:
            reason = "zero area: " if exc.name in ("half_length", "half_width") else ""
            raise ContactError(
                f"surface {self.name!r}: {reason}{exc}", name=f"{self.name}.{exc.name}", value=exc.value
            ) from exc
        R.flags.writeable = False
        p.flags.writeable = False
        object.__setattr__(self, "rotation", R)
        object.__setattr__(self, "translation", p)
        object.__setattr__(self, "half_length", sizes[0])
        object.__setattr__(self, "half_width", sizes[1])
        object.__setattr__(self, "mu", mu)

    @property
    def normal(self) -> NDArray[np.float64]:
        """Outward unit normal (3,) in the world (S's z axis)."""
        return self.rotation[:, 2]

    def tilt_deg(self) -> float:
        """Angle between the outward normal and the world's up axis, degrees (0 flat, 90 a wall)."""
        return math.degrees(math.acos(min(1.0, max(-1.0, float(self.normal[2])))))

    def placement(self, x: float, y: float, yaw: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        r"""World placement ``(R, p)`` of a contact frame at in-plane pose (x, y, yaw) in S.

        :math:`R = R_S R_z(\text{yaw})`, :math:`p = p_S + R_S (x, y, 0)`: the contact
        frame's z axis is the surface normal. ``x, y`` in m, ``yaw`` in rad.
        """
        c, s = math.cos(yaw), math.sin(yaw)
        Rz = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        return self.rotation @ Rz, self.translation + self.rotation @ np.array([x, y, 0.0])

    def corners(self) -> NDArray[np.float64]:
        """Corners (4, 3) of the rectangle in the world, m, in the order C1..C4 of :mod:`planner.cwc`."""
        local = np.hstack([_CORNER_SIGNS * (self.half_length, self.half_width), np.zeros((4, 1))])
        return self.translation + local @ self.rotation.T


@dataclass(frozen=True)
class Solid:
    """A solid box in the world hanging under its top face: the body of a surface in the simulator
    and the viewer (:func:`solid`), and the region its swing clearance rows keep a contact out of
    (:func:`planner.clearance.clearance`); both are :func:`box_under` a surface.

    Attributes
    ----------
    rotation :
        Rotation (3, 3) of the box frame in the world: columns are its axes, the third one the
        outward normal of the top face.
    top :
        Centre of the top face in the world, m.
    half_sizes :
        Half sizes (3,) along the box axes, m (the third one half the depth).
    """

    rotation: NDArray[np.float64]
    top: NDArray[np.float64]
    half_sizes: NDArray[np.float64]

    @property
    def centre(self) -> NDArray[np.float64]:
        """Centre of the box in the world, m: half the depth under the top face."""
        return self.top - self.rotation[:, 2] * self.half_sizes[2]

    def vertices(self) -> NDArray[np.float64]:
        """The 8 vertices (8, 3) in the world, m: the top face (local z = +half size) first, in
        the order C1..C4 of :mod:`planner.cwc`, then the bottom face in the same order."""
        signs = np.vstack([np.hstack([_CORNER_SIGNS, np.full((4, 1), side)]) for side in (1.0, -1.0)])
        return self.centre + (signs * self.half_sizes) @ self.rotation.T


def box_under(surface: Surface, depth: float, margin: float = 0.0) -> Solid:
    """The box with ``surface``'s axes whose top face is the surface rectangle widened by
    ``margin`` (m) on every side, in the contact plane, and ``depth`` (m) deep along the
    inward normal."""
    half_sizes = np.array([surface.half_length + margin, surface.half_width + margin, depth / 2])
    return Solid(surface.rotation, surface.translation, half_sizes)


def solid(surface: Surface) -> Solid:
    r"""The solid body of ``surface``: the box under it (:func:`box_under`) whose top face is the
    surface rectangle.

    The box has the surface's axes (its top face is the contact plane, exactly) and a depth
    :math:`d` along the inward normal:

    * a rectangle above the ground (every corner at z >= 0, within :data:`GROUND_TOLERANCE`,
      and one above it) whose normal is at most :data:`BLOCK_MAX_TILT_DEG` from up (treads,
      stepping stones, ramps, table tops) is filled down to the ground: :math:`d = z_{max} / n_z`
      (:math:`z_{max}` its highest corner, :math:`n_z` the normal's up component), so the bottom
      face is below z = 0 with its highest vertex on it. A level rectangle gives exactly the
      prism between the rectangle and its vertical projection on z = 0 (vertical risers). A
      tilted one gives sides perpendicular to the rectangle, as the planner's clearance box
      (:func:`planner.clearance.clearance_box`): a side whose axis :math:`e` rises (:math:`e_z > 0`)
      leans out, at z = 0, :math:`h \, e_z / \lVert e_{xy} \rVert \le z_{max} \tan(\text{tilt})`
      beyond the vertical projection of its top edge (of height :math:`h`); one whose axis falls
      recedes under it by :math:`h \, |e_z| / \lVert e_{xy} \rVert`;
    * anything else (walls, ceilings, rectangles at or through the ground) gets a slab:
      :math:`d` = :data:`SURFACE_THICKNESS`.

    A box rather than the hull of the rectangle and its vertical projection: it is the body the
    swing rows keep clear, and under a tilted stone's low edge it recedes instead of dropping a
    vertical face to the ground next to a standing sole.
    """
    heights = surface.corners()[:, 2]
    up = float(surface.normal[2])
    filled = (
        surface.tilt_deg() <= BLOCK_MAX_TILT_DEG
        and heights.min() >= -GROUND_TOLERANCE
        and heights.max() > GROUND_TOLERANCE
    )
    depth = float(heights.max()) / up if filled else SURFACE_THICKNESS
    return box_under(surface, depth)


def surface_record(surface: Surface) -> dict[str, Any]:
    """The surface as JSON data: name, rotation (9, row-major), translation (3, m), half sizes (m), mu."""
    return {
        "name": surface.name,
        "rotation": surface.rotation.ravel().tolist(),
        "translation": surface.translation.tolist(),
        "half_length": surface.half_length,
        "half_width": surface.half_width,
        "mu": surface.mu,
    }


def surface_from_record(record: Mapping[str, Any]) -> Surface:
    """The :class:`Surface` of :func:`surface_record`'s data (raises :class:`ContactError` if invalid)."""
    return Surface(
        record["name"],
        np.reshape(np.asarray(record["rotation"], dtype=float), (3, 3)),
        np.asarray(record["translation"], dtype=float),
        record["half_length"],
        record["half_width"],
        record["mu"],
    )


def _sole_sizes(sole: _Sole | Sequence[float]) -> tuple[float, float]:
    if hasattr(sole, "half_length") and hasattr(sole, "half_width"):
        a, b = sole.half_length, sole.half_width
    else:
        try:
            a, b = sole
        except (TypeError, ValueError) as exc:
            raise ContactError(
                f"sole must be (half_length, half_width) in m or have those attributes, got {sole!r}",
                name="sole",
                value=sole,
            ) from exc
    return (
        checks.positive("sole half_length", a, ContactError, note="m"),
        checks.positive("sole half_width", b, ContactError, note="m"),
    )


def corners_rows(surface: Surface, sole_half_length: float, sole_half_width: float) -> CornerRows:
    """Rows keeping a sole of these half sizes (m) inside ``surface`` (see :class:`CornerRows`).

    Row ``4 k + j`` is corner ``C_{k+1}`` of the sole against the surface edge +x, -x,
    +y, -y (j = 0..3), in the surface frame. A point contact (both half sizes 0) has its four
    corners at its origin.
    """
    if checks.is_zero(sole_half_length) and checks.is_zero(sole_half_width):
        a = b = 0.0
    else:
        a = checks.positive("sole_half_length", sole_half_length, ContactError, note="m")
        b = checks.positive("sole_half_width", sole_half_width, ContactError, note="m")
    L, W = surface.half_length, surface.half_width
    A, rhs = [], []
    for sx, sy in _CORNER_SIGNS:
        # corner = (x + sx a c - sy b s, y + sx a s + sy b c)
        along_x = np.array([1.0, 0.0, sx * a, -sy * b])
        along_y = np.array([0.0, 1.0, sy * b, sx * a])
        A += [along_x, -along_x, along_y, -along_y]
        rhs += [L, L, W, W]
    return CornerRows(np.array(A), np.array(rhs))


def fits(surface: Surface, sole: _Sole | Sequence[float]) -> bool:
    r"""Check that some in-plane pose puts the whole sole on the surface.

    A :math:`p \times q` rectangle (:math:`p \geq q`, full sizes) fits in an :math:`l
    \times w` one (:math:`l \geq w`) iff :math:`p \leq l` and :math:`q \leq w`, or
    :math:`p > l`, :math:`q \leq w` and :math:`w (p^2 + q^2) \geq 2 p q l + (p^2 - q^2)
    \sqrt{p^2 + q^2 - l^2}` (tilted across the rectangle; Carver 1956).

    Parameters
    ----------
    surface :
        The surface.
    sole :
        ``(half_length, half_width)`` in m, or an object with those attributes (e.g. a
        :class:`~planner.cwc.ContactWrenchCone`).

    Returns
    -------
    :
        True.

    Raises
    ------
    ContactError
        Named after the surface, when the sole cannot fit; ``sole`` for bad sizes.
    """
    a, b = _sole_sizes(sole)
    p, q = 2 * max(a, b), 2 * min(a, b)
    length = 2 * max(surface.half_length, surface.half_width)
    width = 2 * min(surface.half_length, surface.half_width)
    straight = p <= length and q <= width
    tilted = (
        p > length
        and q <= width
        and width * (p * p + q * q)
        >= 2 * p * q * length + (p * p - q * q) * math.sqrt(p * p + q * q - length**2)
    )
    if not (straight or tilted):
        raise ContactError(
            f"a sole of {2 * a:.4g} x {2 * b:.4g} m cannot fit on surface {surface.name!r} "
            f"({2 * surface.half_length:.4g} x {2 * surface.half_width:.4g} m) in any pose",
            name=surface.name,
            value=(a, b),
        )
    return True


def check_support(surface: Surface, contact_kind: Literal["foot", "hand"] = "foot") -> Surface:
    r"""The surface, if a contact of this kind may be made on it.

    A ``"hand"`` may push on any surface (walls, tables, ceilings); a ``"foot"`` only on a
    floor: a surface whose normal is at most its friction angle :math:`\arctan \mu` from up,
    the steepest slope on which a static foot under gravity alone does not slide (a vertical
    force is in the Coulomb cone of the surface iff its tilt is at most that angle).

    Raises
    ------
    ContactError
        Named after the surface, for a foot on a surface steeper than its friction angle;
        ``contact_kind`` if it is neither ``"foot"`` nor ``"hand"``.
    """
    checks.one_of("contact_kind", contact_kind, CONTACT_KINDS, ContactError)
    friction_angle = math.degrees(math.atan(surface.mu))
    if contact_kind == "foot" and surface.tilt_deg() > friction_angle:
        raise ContactError(
            f"surface {surface.name!r} tilts by {surface.tilt_deg():.1f} deg, more than its friction angle "
            f"atan(mu = {surface.mu:g}) = {friction_angle:.1f} deg: a foot cannot stand "
            "on it (a hand can)",
            name=surface.name,
            value=surface.tilt_deg(),
        )
    return surface


def ground(mu: float) -> Surface:
    """The plane z = 0, normal up, of half size :data:`GROUND_HALF_SIZE` m, named :data:`GROUND`."""
    return Surface(GROUND, np.eye(3), np.zeros(3), GROUND_HALF_SIZE, GROUND_HALF_SIZE, mu)


class Environment:
    """Named contact surfaces.

    Parameters
    ----------
    ground_mu :
        Friction coefficient of the ground (the robot's), or None for no ground (e.g.
        stepping stones over a gap).
    surfaces :
        Further surfaces; names must be unique (and not ``"ground"`` when there is one).

    Raises
    ------
    ContactError
        A duplicate surface name (named), or an item that is not a :class:`Surface`.
    """

    def __init__(self, ground_mu: float | None, surfaces: Iterable[Surface] = ()) -> None:
        items = ([] if ground_mu is None else [ground(ground_mu)]) + list(surfaces)
        self._surfaces: dict[str, Surface] = {}
        for item in items:
            if not isinstance(item, Surface):
                raise ContactError(
                    f"surfaces must be Surface objects, got {item!r}", name="surfaces", value=item
                )
            if item.name in self._surfaces:
                raise ContactError(f"two surfaces are named {item.name!r}", name=item.name, value=item.name)
            self._surfaces[item.name] = item

    def __repr__(self) -> str:
        return f"Environment({list(self._surfaces)})"

    def __iter__(self) -> Iterator[Surface]:
        return iter(self._surfaces.values())

    def __len__(self) -> int:
        return len(self._surfaces)

    @property
    def names(self) -> tuple[str, ...]:
        """Surface names, in insertion order (the ground first when present)."""
        return tuple(self._surfaces)

    def surface(self, name: str | Surface) -> Surface:
        """The surface of this name (a :class:`Surface` is returned as is).

        Raises
        ------
        ContactError
            Naming the unknown surface and listing the known ones.
        """
        if isinstance(name, Surface):
            return name
        try:
            return self._surfaces[name]
        except (KeyError, TypeError):
            raise ContactError(
                f"unknown surface {name!r}; known surfaces: {', '.join(self._surfaces) or '(none)'}",
                name=str(name),
                value=name,
            ) from None

    def corners_rows(
        self, surface: str | Surface, sole_half_length: float, sole_half_width: float
    ) -> CornerRows:
        """:func:`corners_rows` of the named surface."""
        return corners_rows(self.surface(surface), sole_half_length, sole_half_width)

    def fits(self, surface: str | Surface, sole: _Sole | Sequence[float]) -> bool:
        """:func:`fits` on the named surface."""
        return fits(self.surface(surface), sole)

    def check_support(
        self, surface: str | Surface, contact_kind: Literal["foot", "hand"] = "foot"
    ) -> Surface:
        """:func:`check_support` of the named surface."""
        return check_support(self.surface(surface), contact_kind)

    def with_surfaces(self, *surfaces: Surface) -> Environment:
        """A new environment with these surfaces added (e.g. a wall next to stairs)."""
        return Environment(None, [*self, *surfaces])

    # ------------------------------------------------------------------ scenes (planner.scenes)

    @classmethod
    def flat(cls, mu: float) -> Environment:
        """The ground alone (z = 0, friction ``mu``)."""
        return cls(mu)

    @classmethod
    def stairs(
        cls, n: int, rise: float, run: float, width: float, mu: float, start_x: float = 0.3, y: float = 0.0
    ) -> Environment:
        """Ground and ``n`` treads up along world +x (:func:`planner.scenes.stairs`), friction ``mu``."""
        return cls._scene(mu, scenes.stairs(n, rise, run, width, start_x, y))

    @classmethod
    def ramp(
        cls,
        angle_deg: float,
        mu: float,
        length: float = 2.0,
        width: float = 1.0,
        start_x: float = 0.3,
        y: float = 0.0,
    ) -> Environment:
        """Ground and a ``"ramp"`` rising along world +x (:func:`planner.scenes.ramp`), friction ``mu``."""
        return cls._scene(mu, scenes.ramp(angle_deg, length, width, start_x, y))

    @classmethod
    def stepping_stones(
        cls,
        stones: Sequence[Sequence[float]],
        mu: float,
        half_length: float = 0.15,
        half_width: float = 0.15,
        ground: bool = False,
    ) -> Environment:
        """Stones ``"stone_1"``, ... (:func:`planner.scenes.stepping_stones`), friction ``mu``; no
        ground unless ``ground`` (the stones cross a gap)."""
        return cls._scene(mu, scenes.stepping_stones(stones, half_length, half_width), ground)

    @classmethod
    def table(
        cls,
        height: float,
        mu: float,
        x: float = 0.5,
        y: float = 0.0,
        half_length: float = 0.4,
        half_width: float = 0.6,
    ) -> Environment:
        """Ground and a horizontal ``"table"`` top (:func:`planner.scenes.table`), friction ``mu``."""
        return cls._scene(mu, scenes.table(height, x, y, half_length, half_width))

    @classmethod
    def wall(
        cls,
        distance: float,
        mu: float,
        yaw_deg: float = 0.0,
        height: float = 1.0,
        half_length: float = 1.0,
        half_width: float = 1.0,
    ) -> Environment:
        """Ground and a vertical ``"wall"`` facing the world z axis (:func:`planner.scenes.wall`),
        friction ``mu``."""
        return cls._scene(mu, scenes.wall(distance, yaw_deg, height, half_length, half_width))

    @classmethod
    def _scene(cls, mu: float, rectangles: Iterable[scenes.Rectangle], ground: bool = True) -> Environment:
        """The rectangles as surfaces of friction ``mu``, and the ground (the same ``mu``) if ``ground``."""
        return cls(mu if ground else None, [Surface(*rectangle, mu) for rectangle in rectangles])
