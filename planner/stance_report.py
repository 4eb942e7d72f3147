"""Whole-stance stability of a planned motion: GIWC face counts, margins and static regions.

For each stance of a :class:`~planner.solution.Solution` (a run of points with the same
loaded contacts on the same footholds) this computes the gravito-inertial wrench cone of
its contacts (:func:`planner.giwc.giwc`: the physical soles' sizes ``true_cones`` with
the smallest of the soles', the plan's and the surfaces' friction, placed at their footholds
on their surfaces), the margin of the planned gravito-inertial
wrench in it at every point (pinocchio's centroidal momentum rate of the planned
``q, v, a``, not the planned contact wrenches), and the static-equilibrium CoM region of the
stance with the CoM's distance to its boundary.

Conventions: SI units, world z up. Wrenches are in the world frame at the stance's origin
:math:`O` (the mean of its contact frames' origins); margins in N (see
:meth:`planner.wrench_cone.WrenchCone.margin`) and in units of the robot's weight m g.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pinocchio as pin

from planner.constants import GRAVITY
from planner.contact import cone_from_spec
from planner.cwc import ContactWrenchCone
from planner.errors import ContactError
from planner.giwc import giwc, gravito_inertial_wrench, static_com_region
from planner.solution import Solution
from robots import Robot


@dataclass(frozen=True)
class StanceStability:
    """One stance: its contacts, GIWC, margins over time and static CoM region.

    Attributes
    ----------
    contacts:
        Names of the loaded contacts.
    keys:
        Their stances, ``"<contact>@<first point>"`` (keys of ``Solution.footholds``), or the
        contact's name when the solution holds no foothold for it (its sole is then placed
        where the configuration puts it at the stance's first point).
    positions:
        (len(contacts), 3) origins of the contact frames (world, m).
    points:
        Indices (n,) of the solution's points in the stance.
    t:
        Their times (n,), s.
    origin:
        Point O (world, m) at which the GIWC and the wrenches are taken.
    face_count:
        Number of face rows of the GIWC (an equality counts as two).
    margin:
        (n,) margin of the planned gravito-inertial wrench in the GIWC, N (negative: outside).
    weight:
        The robot's weight m g, N.
    region:
        Static CoM region, vertices (V, 2) world (x, y) m counter-clockwise; ``None`` when
        unbounded (contacts that can squeeze).
    com:
        (n, 2) planned CoM (x, y), world, m.
    com_distance:
        (n,) signed distance (m) of the CoM (x, y) to the region's boundary: positive inside,
        negative outside (NaN without a bounded region with an interior).
    """

    contacts: tuple[str, ...]
    keys: tuple[str, ...]
    positions: np.ndarray
    points: np.ndarray
    t: np.ndarray
    origin: np.ndarray
    face_count: int
    margin: np.ndarray
    weight: float
    region: np.ndarray | None
    com: np.ndarray
    com_distance: np.ndarray

    @property
    def smallest_margin(self) -> tuple[float, float]:
        """(margin in N, time in s) of the smallest margin over the stance."""
        k = int(np.argmin(self.margin))
        return float(self.margin[k]), float(self.t[k])

    @property
    def area(self) -> float:
        """Area of the static CoM region, m² (0 for a segment, a point or none; inf if unbounded)."""
        if self.region is None:
            return float("inf")
        if len(self.region) < 3:
            return 0.0
        x, y = self.region.T
        return 0.5 * float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1)))

    def line(self) -> str:
        """One line: time span, contacts, faces, smallest margin and when, static region."""
        margin, when = self.smallest_margin
        text = (
            f"{self.t[0]:6.3f}-{self.t[-1]:6.3f} s  {'+'.join(self.contacts):<28} "
            f"GIWC {self.face_count:4d} faces"
            f"  margin min {margin / self.weight:+.4f} m g ({margin:+8.2f} N) at {when:.3f} s"
        )
        if self.region is None:
            return text + "  static region unbounded"
        text += f"  static region {len(self.region)} vertices {1e4 * self.area:.1f} cm²"
        if np.all(np.isnan(self.com_distance)):
            return text
        inside = np.mean(self.com_distance >= 0.0)
        return text + f", CoM inside {inside:.0%} (min {100 * np.nanmin(self.com_distance):+.1f} cm)"


@dataclass(frozen=True)
class StabilityReport:
    """Per-stance stability of a solution (:func:`stance_stability`); ``str`` gives one line each."""

    stances: list[StanceStability]

    @property
    def smallest_margin(self) -> tuple[float, float]:
        """(margin in N, time in s) over the whole motion (inf, nan without a stance)."""
        if not self.stances:
            return float("inf"), float("nan")
        return min((s.smallest_margin for s in self.stances), key=lambda item: item[0])

    def __str__(self) -> str:
        lines = [
            "whole-stance stability (GIWC of the true soles, least friction;"
            " margin of the planned m(a_G - g), dL_G):"
        ]
        lines += [f"  {s.line()}" for s in self.stances]
        return "\n".join(lines)


def stance_stability(solution: Solution, robot: Robot) -> StabilityReport:
    """GIWC face count, margins over time and static CoM region of every stance of a solution.

    Parameters
    ----------
    solution :
        A planned motion.
    robot :
        Its robot (``robots.load_for(solution.robot, solution.robot_source)``), for the centroidal dynamics.

    Returns
    -------
    :
        One :class:`StanceStability` per run of points with the same loaded contacts on the
        same footholds (points where no contact is loaded belong to none).
    """
    model, data = robot.model, robot.model.createData()
    mass = robot.mass
    loaded = {c: solution.loaded(c) for c in solution.contacts}
    firsts = {
        c: sorted(int(key.rsplit("@", 1)[1]) for key in solution.footholds if key.rsplit("@", 1)[0] == c)
        for c in solution.contacts
    }

    def stance_key(k: int) -> tuple[str, ...]:
        keys = []
        for c in solution.contacts:
            if loaded[c][k]:
                first = [f for f in firsts[c] if f <= k]
                keys.append(f"{c}@{first[-1]}" if first else c)
        return tuple(keys)

    runs: list[tuple[tuple[str, ...], list[int]]] = []
    for k in range(len(solution.t)):
        key = stance_key(k)
        if not key:
            continue
        if runs and runs[-1][0] == key and runs[-1][1][-1] == k - 1:
            runs[-1][1].append(k)
        else:
            runs.append((key, [k]))
    stances = []
    for keys, points in runs:
        contacts = []
        for key in keys:
            if key in solution.footholds:
                placement = solution.foothold_placement(key)
            else:  # no foothold recorded: where the configuration puts the sole
                pin.framesForwardKinematics(model, data, solution.q[points[0]])
                placement = data.oMf[model.getFrameId(robot.contacts[key].frame)]
            cone = _physical_cone(solution, key.rsplit("@", 1)[0], key)
            contacts.append((cone, placement.rotation, placement.translation.copy()))
        origin = np.mean([p for _, _, p in contacts], axis=0)
        cone = giwc(contacts, origin)
        wrenches, com = [], []
        for k in points:
            pin.computeCentroidalMomentumTimeVariation(
                model, data, solution.q[k], solution.v[k], solution.a[k]
            )
            wrenches.append(
                gravito_inertial_wrench(mass, data.com[0], data.dhg.linear / mass, data.dhg.angular, origin)
            )
            com.append(data.com[0][:2].copy())
        com = np.array(com)
        try:
            region = static_com_region(cone)
        except ContactError:
            region = None
        stances.append(
            StanceStability(
                contacts=tuple(key.rsplit("@", 1)[0] for key in keys),
                keys=keys,
                positions=np.array([p for _, _, p in contacts]),
                points=np.array(points),
                t=solution.t[points],
                origin=origin,
                face_count=cone.face_count,
                margin=cone.margin(np.array(wrenches)),
                weight=mass * GRAVITY,
                region=region,
                com=com,
                com_distance=_signed_distance(com, region),
            )
        )
    return StabilityReport(stances)


def _physical_cone(solution: Solution, contact: str, key: str) -> ContactWrenchCone:
    """The contact's physical cone for a stance: the true sole's sizes (``true_cones``, else the
    planning cone's) with the smallest friction of the sole, the plan (the problem's ``mu``)
    and the stance's surface (``Solution.surfaces``, when not the ground)."""
    spec = dict((solution.true_cones or solution.cones)[contact])
    frictions = [spec["mu"], solution.cones[contact]["mu"]]
    if key in solution.surfaces:
        frictions.append(solution.surfaces[key]["mu"])
    spec["mu"] = min(frictions)
    return cone_from_spec(spec)


def _signed_distance(points: np.ndarray, polygon: np.ndarray | None) -> np.ndarray:
    """Signed distance (m) of points (n, 2) to a convex counter-clockwise polygon's boundary:
    positive inside, negative outside; NaN for a polygon with no interior or none."""
    if polygon is None or len(polygon) < 3:
        return np.full(len(points), np.nan)
    a, b = polygon, np.roll(polygon, -1, axis=0)
    edge = b - a
    length = np.linalg.norm(edge, axis=1)
    rel = points[:, None, :] - a[None]
    # distance to each edge's line, positive on the inner (left) side
    inner = (edge[None, :, 0] * rel[..., 1] - edge[None, :, 1] * rel[..., 0]) / length
    along = np.clip(np.einsum("pkj,kj->pk", rel, edge) / length**2, 0.0, 1.0)
    to_segment = np.linalg.norm(rel - along[..., None] * edge[None], axis=-1).min(axis=1)
    inside = np.all(inner >= 0.0, axis=1)
    return np.where(inside, inner.min(axis=1), -to_segment)
