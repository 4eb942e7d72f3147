r"""Swing clearance: the rows keeping a contact that is off the surfaces out of their bodies.

While a contact swings, each of its swing points (its sole's four corners, its centre for a
point contact) keeps a :func:`clearance` >= 0 off each of its :meth:`SwingClearance.surfaces`:
its height above the plane z = 0 for the ground, and for any other surface the smooth height
above the :func:`clearance_box` under it (a :func:`planner.environment.box_under` the surface,
the geometry of the surface's solid body :func:`planner.environment.solid`, here
:data:`CLEARANCE_DEPTH` deep and widened by :func:`clearance_margin`). The rows hold at the
points of the grid and, where the environment has surfaces other than the ground, at the
:meth:`SwingClearance.fractions` of the intervals between them.
"""

from __future__ import annotations

from collections.abc import Mapping

import casadi as ca
import numpy as np

from planner.assembly import Block, Constants
from planner.contact import ContactSurface
from planner.environment import GROUND, Environment, Solid, Surface, box_under
from planner.layout import Layout
from planner.schedule import Schedule
from planner.symbolic import SymbolicModel

CLEARANCE_DEPTH = 0.5
"""Depth (m) below a surface (other than the ground) down to which its clearance rows reach."""

CLEARANCE_EDGE = 0.01
"""Width (m) of the smooth edge of a surface's clearance region."""

CLEARANCE_SUBDIVISIONS = 3
"""Pieces an interval is cut into, at least, by its points and the fractions at which the swing
clearance rows hold between them (:meth:`SwingClearance.fractions`)."""

CLEARANCE_TOLERANCE = 0.002
"""Depth (m) a point at the edge of a surface's true box may reach below its plane while its
clearance row holds (:func:`clearance_margin`)."""


def clearance_margin(surface: Surface) -> float:
    r"""Margin (m) by which the smooth clearance block of :func:`clearance` overhangs ``surface``'s
    rectangle so that it contains the true box under it, to :data:`CLEARANCE_TOLERANCE` :math:`\delta`.

    At a point of the rectangle's edge (:math:`|u| = L`, :math:`|v| \le W`) the block's window
    is at least :math:`\sigma_L^2` (its lowest corner), and :math:`1 - \sigma^2 \le 2 (1 - \sigma)
    \le 2 e^{-x}` with :math:`x = (m - (\sqrt{L^2 + \epsilon^2} - L)) / \epsilon` and
    :math:`\sqrt{L^2 + \epsilon^2} - L \le \epsilon^2 / 2L`. The row lets the point sink
    :math:`D (1 - \sigma_L \sigma_W) \le 2 D e^{-x}` below the plane, which is at most
    :math:`\delta` when

    .. math::

        m = \epsilon \ln\frac{2 D}{\delta} + \frac{\epsilon^2}{2 \min(L, W)}

    (6.2 cm for :math:`\epsilon` = 1 cm, :math:`D` = 0.5 m, :math:`\delta` = 2 mm). Without it a toe
    1.8 cm inside a tread's edge could sit 3.6 cm under the tread, in its riser.
    """
    eps = CLEARANCE_EDGE
    smallest = min(surface.half_length, surface.half_width)
    return eps * np.log(2 * CLEARANCE_DEPTH / CLEARANCE_TOLERANCE) + eps**2 / (2 * smallest)


def clearance_box(surface: Surface) -> Solid:
    """The box whose smooth top :func:`clearance` keeps a swing point above: under ``surface``'s
    rectangle widened by :func:`clearance_margin`, :data:`CLEARANCE_DEPTH` deep."""
    return box_under(surface, CLEARANCE_DEPTH, clearance_margin(surface))


def surface_parameters(surface: Surface, constants: Constants) -> tuple[ca.SX, ca.SX, ca.SX]:
    """The numbers of ``surface`` :func:`clearance` uses as parameters of ``constants``: its rotation
    transposed (its zeros structural), its centre (m) and its :func:`clearance_box`'s half sizes (m)."""
    rotation_t, centre = constants.sparse(surface.rotation.T), constants.dense(surface.translation)
    return rotation_t, centre, constants.dense(clearance_box(surface).half_sizes)


def clearance(
    surface: Surface, point: ca.SX, parameters: tuple[ca.SX, ca.SX, ca.SX] | None = None
) -> ca.SX:
    r"""Clearance (m, >= 0 required) of a world point (3,) off ``surface``: smooth, for swing rows;
    ``parameters``: the surface's numbers as parameters (:func:`surface_parameters`; by default
    the numbers themselves), the ground's are always numbers.

    With :math:`(u, v, h)` the point in the surface frame (in-plane, and height along the
    outward normal), the row is :math:`h` for the ground (the point above z = 0), and for any
    other surface the height above the top of its :func:`clearance_box`, of half sizes
    :math:`(L + m, W + m)` (:math:`m` = :func:`clearance_margin`, so that it holds the true box)
    and depth :math:`D` = :data:`CLEARANCE_DEPTH`, with smooth edges:

    .. math::

        h + D \, (1 - \sigma_L(u) \, \sigma_W(v)), \quad
        \sigma_L(u) = \sigma\Big(\frac{L + m - \sqrt{u^2 + \epsilon^2}}{\epsilon}\Big)

    (:math:`\sigma` the logistic function, :math:`\epsilon` = :data:`CLEARANCE_EDGE`). Over the
    rectangle (:math:`\sigma_L \sigma_W \approx 1`) the point stays above it; a few
    :math:`\epsilon` outside its edges the row lets the point go down to :math:`D` below the
    plane (beside a step, below a table's edge). Unlike a clearance above the plane alone (which
    would keep a foot stepping up above the step's plane from lift-off on) or a max over
    surfaces of the height above each (not differentiable), it is smooth in :math:`q`.
    """
    if surface.name == GROUND:
        return ca.mtimes(ca.DM(surface.rotation.T), point - ca.DM(surface.translation))[2]
    if parameters is None:
        half_sizes = clearance_box(surface).half_sizes
        parameters = (ca.DM(surface.rotation.T), ca.DM(surface.translation), ca.DM(half_sizes))
    rotation_t, translation, half_sizes = parameters
    local = ca.mtimes(rotation_t, point - translation)
    eps = CLEARANCE_EDGE
    half_length, half_width, half_depth = ca.vertsplit(half_sizes)

    def inside(coordinate: ca.SX, half: ca.SX) -> ca.SX:
        return 1 / (1 + ca.exp(-(half - ca.sqrt(coordinate**2 + eps**2)) / eps))

    window = inside(local[0], half_length) * inside(local[1], half_width)
    return local[2] + 2 * half_depth * (1 - window)


class SwingClearance:
    """The swing clearance rows of every contact: which surfaces, which points, their names.

    Parameters
    ----------
    environment:
        The surfaces.
    soles:
        The robot's contact surfaces by contact name (their frames and swing points).
    schedule:
        The schedule: its grid, its contacts, when they are on the ground, their stances.
    """

    def __init__(
        self, environment: Environment, soles: Mapping[str, ContactSurface], schedule: Schedule
    ) -> None:
        self.environment = environment
        self.soles = soles
        self.schedule = schedule

    def surfaces(self, contact: str) -> list[str]:
        """The surfaces whose clearance rows hold while ``contact`` is off them: those of its
        stances, in order, then every other surface of the environment but the ground (a foot
        going from the ground to step 2 passes step 1's riser without standing on it). On flat
        ground this is the ground alone: no row is added."""
        own = [s.surface for s in self.schedule.stances if s.contact == contact]
        others = [name for name in self.environment.names if name != GROUND]
        return list(dict.fromkeys(own + others))

    def between_points(self) -> bool:
        """Whether rows hold between the points too: the environment has a surface other than the ground."""
        return any(name != GROUND for name in self.environment.names)

    def parameters(self, contact: str, constants: Constants) -> dict[str, tuple[ca.SX, ca.SX, ca.SX]]:
        """:func:`surface_parameters` of each of :meth:`surfaces` but the ground, by name."""
        names = [name for name in self.surfaces(contact) if name != GROUND]
        return {name: surface_parameters(self.environment.surface(name), constants) for name in names}

    def rows(
        self,
        contact: str,
        position: ca.SX,
        rotation: ca.SX,
        parameters: Mapping[str, tuple[ca.SX, ca.SX, ca.SX]],
    ) -> list[ca.SX]:
        """The :func:`clearance` (m) of ``contact``'s swing points off each of :meth:`surfaces`,
        surface by surface, for its frame at world ``position`` (3,) and ``rotation`` (3, 3), the
        surfaces' numbers from :meth:`parameters`."""
        corners = self.soles[contact].swing_points()
        points = [position + ca.mtimes(rotation[:, :2], ca.DM(xy)) for xy in corners]
        return [
            clearance(self.environment.surface(name), point, parameters.get(name))
            for name in self.surfaces(contact)
            for point in points
        ]

    def row_names(self, contact: str) -> list[str]:
        """The name of each row of :meth:`rows`."""
        corners = len(self.soles[contact].swing_points())
        return [
            f"swing clearance corner C{i} above {surface}"
            for surface in self.surfaces(contact)
            for i in range(1, corners + 1)
        ]

    def kept_surfaces(
        self, contact: str, points: np.ndarray, sym: SymbolicModel, qref: np.ndarray
    ) -> list[str]:
        """The surfaces whose rows hold in an interval through ``points``: all of :meth:`surfaces`
        where ``contact`` is off the surfaces at every point; where it lifts off at the first
        point or touches down at the last, the surface of that stance and each other one whose
        rows hold there, at the reference configuration ``qref`` of that point."""
        stances = [
            st for st in self.schedule.stances
            if st.contact == contact and points[0] <= st.last and st.first <= points[-1]
        ]  # fmt: skip
        if not stances:
            return self.surfaces(contact)
        stance = stances[0]
        k = stance.last if stance.last <= points[-1] else stance.first
        position, rotation = sym.frame_placement(self.soles[contact].frame)(ca.DM(qref[k]))
        rows = self.rows(contact, ca.SX(position), ca.SX(rotation), {})
        corners = len(self.soles[contact].swing_points())
        clear = [
            name
            for j, name in enumerate(self.surfaces(contact))
            if min(float(ca.evalf(r)) for r in rows[j * corners : (j + 1) * corners]) > 0
        ]
        return list(dict.fromkeys([stance.surface, *clear]))

    def fractions(self) -> list[float]:
        """Fractions ``s`` of an interval at which the rows hold between its points: each gap
        between two consecutive points cut in equal pieces, as few as leave no piece longer than
        ``h /`` :data:`CLEARANCE_SUBDIVISIONS` (1/3, 2/3 for the trapezoid; 1/4, 3/4 for
        Hermite-Simpson, whose midpoint is a point)."""
        p = self.schedule.grid.points_per_interval
        pieces = -(-CLEARANCE_SUBDIVISIONS // p)  # per gap, rounded up
        return [(j + i / pieces) / p for j in range(p) for i in range(1, pieces)]

    def interval_blocks(
        self, sym: SymbolicModel, layout: Layout, qref: np.ndarray, transitions: bool = True
    ) -> list[Block]:
        """The rows between the points, one block per contact: the rows of :meth:`rows` (m, >= 0)
        at each of :meth:`fractions` of every interval in which the contact is off its surfaces
        (not active at one of its points at least; at none of them with ``transitions=False``),
        on the scheme's own interpolant ``q(s) = integrate(q_l, dq(s))``
        (:meth:`planner.schemes.Scheme.interpolate`: the curve
        :meth:`planner.solution.Solution.sample` gives and MuJoCo replays):
        z = (x_l, [x_m,] x_r, T_p), p = (qref_l, 1 / N_p, the surfaces' :meth:`parameters`),
        ``qref`` (n_points, nq) the reference configurations. None unless :meth:`between_points`:
        the flat-ground NLP is unchanged.

        In the intervals where the contact lifts off or touches down (active at one of their
        ends) the rows above the surface of that stance hold, and those above each other
        surface whose rows hold at that end at the reference configuration
        (:meth:`kept_surfaces`): a surface's smooth block, with its overhang
        (:func:`clearance_margin`, 6.2 cm), can reach over a sole standing beside it, and its
        rows would make a toe that lifts off the ground under a stone's edge jump above the
        stone within the interval.

        Blocks of their own rather than rows of the interval block: the forward kinematics
        couples ``dq_l``, ``v_l`` and the interval's accelerations in the Lagrangian Hessian,
        which only the swinging intervals of that contact then carry."""
        if not self.between_points():
            return []
        grid, sl = self.schedule.grid, layout.slices
        s = grid.points_per_interval
        fractions = self.fractions()
        blocks = []
        for i, c in enumerate(self.schedule.contacts):
            surfaces = self.surfaces(c)
            intervals = zip(grid.interval_phase(), grid.interval_points(), strict=True)
            swinging = [
                (n, p, points, self.kept_surfaces(c, points, sym, qref))
                for n, (p, points) in enumerate(intervals)
                if not self.schedule.active[i, points].all()
                and (transitions or not self.schedule.active[i, points].any())
            ]
            if not swinging:
                continue
            xs = [ca.SX.sym(f"x{j}", layout.n_x) for j in range(s + 1)]
            duration, q0, inv_n = ca.SX.sym("T"), ca.SX.sym("qref", qref.shape[1]), ca.SX.sym("inv_n")
            left = sym.integrate(q0, xs[0][sl["dq"]])
            v, a = [x[sl["v"]] for x in xs], [x[sl["a"]] for x in xs]
            frame = sym.frame_placement(self.soles[c].frame)
            constants = Constants()
            parameters = self.parameters(c, constants)
            rows = []
            for fraction in fractions:
                dq = grid.scheme.interpolate(v, a, 0, duration * inv_n, fraction).dq
                rows += self.rows(c, *frame(sym.integrate(left, dq)), parameters)
            function = ca.Function(
                f"swing_interval_{c}",
                [ca.vertcat(*xs, duration), ca.vertcat(q0, inv_n, constants.symbol)],
                [ca.vertcat(*rows), ca.SX(0)],
            )
            index = [layout.interval_index(p, points) for _, p, points, _ in swinging]
            params = [
                np.r_[qref[points[0]], 1.0 / grid.intervals_per_phase[p], constants.values]
                for _, p, points, _ in swinging
            ]
            block = Block(function, np.array(index, int), np.array(params))
            base = self.row_names(c)
            corners = len(base) // len(surfaces)
            for instance, (n, _, points, kept_names) in enumerate(swinging):
                kept = [surfaces.index(name) for name in kept_names]
                for j, fraction in enumerate(fractions):
                    for k in kept:
                        start = k * corners
                        names = [
                            f"{name} of {c} at s = {fraction:.3g} of interval {n} starting"
                            for name in base[start : start + corners]
                        ]
                        block.select(instance, j * len(base) + start, names, 0.0, np.inf, int(points[0]))
            blocks.append(block)
        return blocks
