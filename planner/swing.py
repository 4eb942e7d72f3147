"""Swings and their height: a sole that leaves a surface and lands again rises in between.

A *swing* of a contact is a run of grid points where it is off its surfaces between two of its
stances (:class:`planner.schedule.Stance`): active before and after, inactive in between
(:func:`swing_runs`). Its height (m) is the largest ``swing_height`` set on the phases it
swings in (:meth:`planner.problem.Problem.phase`), the problem's
(:attr:`planner.problem.Problem.swing_height`) when none is.

At the grid point nearest the middle of the swing in time (:func:`middle_point`, the times of
the initial guess's durations), every swing point of the sole (its four corners, its centre for
a point contact: :meth:`planner.contact.ContactSurface.swing_points`) is at least the swing's
height ``h`` above the plane of the surface it leaves and of the one it lands on:

.. math::

    n_s \\cdot (p_i(q) - c_s) - h \\ge 0

for the surface's outward normal :math:`n_s` and centre :math:`c_s`, both in the world. A lower
bound, so no tolerance of a keyframe on the sole lowers it; a swing of height 0 (a shuffle)
gets no row.
"""

from __future__ import annotations

from dataclasses import dataclass

import casadi as ca
import numpy as np

from planner.assembly import Block
from planner.layout import Layout
from planner.problem import Problem
from planner.schedule import Schedule, Stance
from planner.symbolic import SymbolicModel


@dataclass(frozen=True)
class Swing:
    """A swing of ``contact`` from stance ``lift_off`` to stance ``touch_down`` (its points are
    strictly between ``lift_off.last`` and ``touch_down.first``), ``height`` (m) at point ``middle``."""

    contact: str
    lift_off: Stance
    touch_down: Stance
    middle: int
    height: float

    @property
    def surfaces(self) -> list[str]:
        """The surfaces the sole leaves and lands on (one when they are the same)."""
        return list(dict.fromkeys((self.lift_off.surface, self.touch_down.surface)))


def swing_runs(active: np.ndarray) -> list[tuple[int, int]]:
    """``(a, b)`` of every swing in one contact's ``active`` flags (n_points,): ``a`` its last
    active point before the swing, ``b`` its first active point after, ``b > a + 1``."""
    on = np.flatnonzero(np.asarray(active, bool))
    return [(int(a), int(b)) for a, b in zip(on[:-1], on[1:], strict=True) if b > a + 1]


def middle_point(times: np.ndarray, a: int, b: int) -> int:
    """The point strictly between ``a`` and ``b`` nearest their middle time ``times`` (s), the
    earlier one of two as near."""
    inner = np.arange(a + 1, b)
    return int(inner[np.argmin(np.abs(times[inner] - (times[a] + times[b]) / 2))])


def swings(problem: Problem, schedule: Schedule) -> list[Swing]:
    """Every swing of ``problem`` on its ``schedule``, contact by contact in time order."""
    grid = schedule.grid
    times = grid.times(problem.duration_guesses())
    out = []
    for i, contact in enumerate(schedule.contacts):
        own = {s.last: s for s in schedule.stances if s.contact == contact}
        first = {s.first: s for s in schedule.stances if s.contact == contact}
        for a, b in swing_runs(schedule.active[i]):
            phases = [
                ph
                for p, ph in enumerate(problem.phases)
                if grid.phase_start_point(p) >= a and grid.phase_start_point(p + 1) <= b
            ]
            asked = [ph.swing_height for ph in phases if ph.swing_height is not None]
            height = max(asked) if asked else problem.swing_height
            out.append(Swing(contact, own[a], first[b], middle_point(times, a, b), height))
    return out


def height_blocks(
    problem: Problem,
    schedule: Schedule,
    model: SymbolicModel,
    layout: Layout,
    qref: np.ndarray,
) -> list[Block]:
    """The swing height rows (m, >= 0; see the module docstring), one :class:`Block` per contact
    that swings higher than 0: ``z = x_k`` at each swing's middle point ``k`` (the point's
    variables, :meth:`planner.layout.Layout.x_index`), ``p = (qref_k, n_s,
    c_s, h)``, one instance per swing and surface it leaves or lands on."""
    blocks = []
    by_contact: dict[str, list[tuple[Swing, str]]] = {}
    for swing in swings(problem, schedule):
        if swing.height > 0:
            by_contact.setdefault(swing.contact, []).extend((swing, s) for s in swing.surfaces)
    for contact, instances in by_contact.items():
        sole = problem.robot.contacts[contact]
        x, p = ca.SX.sym("x", layout.n_x), ca.SX.sym("p", model.nq + 7)
        q = model.integrate(p[: model.nq], x[layout.slices["dq"]])
        position, rotation = model.frame_placement(sole.frame)(q)
        normal, centre, height = p[model.nq : model.nq + 3], p[model.nq + 3 : model.nq + 6], p[-1]
        corners = [position + ca.mtimes(rotation[:, :2], ca.DM(xy)) for xy in sole.swing_points()]
        rows = ca.vertcat(*[ca.dot(normal, corner - centre) - height for corner in corners])
        function = ca.Function(f"swing_height_{contact}", [x, p], [rows, ca.SX(0)])
        params = []
        for swing, name in instances:
            surface = problem.environment.surface(name)
            plane = [surface.normal, surface.translation, [swing.height]]
            params.append(np.concatenate([qref[swing.middle], *plane]))
        columns = np.array([layout.x_index(s.middle) for s, _ in instances], int)
        block = Block(function, columns, np.array(params))
        n = len(corners)
        block.rows = [(j, r) for j in range(len(instances)) for r in range(n)]
        block.lb, block.ub = np.zeros(len(block.rows)), np.full(len(block.rows), np.inf)
        block.names = [
            (f"swing height corner C{r + 1} above {name} of {contact}", swing.middle)
            for swing, name in instances
            for r in range(n)
        ]
        blocks.append(block)
    return blocks
