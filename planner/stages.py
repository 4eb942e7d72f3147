"""The NLP in the stage form of an optimal-control solver (FATROP): states, controls, explicit gaps.

FATROP solves ``min sum_k l_k(s_k, u_k)`` subject to the gaps ``s_{k+1} = F_k(s_k, u_k)`` and the
path rows ``h_k(s_k, u_k)`` of each stage, with the variables ordered ``s_0, u_0, s_1, ..., s_N``
and the rows stage by stage (stage ``k``'s gap rows, then its path rows; stage ``N``'s path rows
last). Its Riccati recursion costs a fixed amount per stage where a sparse factorization of the
whole KKT matrix does not.

The planner's rows come from blocks (:mod:`planner.assembly`) whose instances read the columns of
one point, of the points of one interval, or only the phase durations and footholds (the
*globals*). :class:`StageNLP` derives the stage form from those blocks without writing any
residual again, for every scheme and dynamics model:

* the stages are the intervals: stage ``j`` runs from the interval's first point ``p_j`` to its
  last ``p_{j+1}`` (trapezoidal: the next point; Hermite-Simpson: over the midpoint);
* the state ``s_j`` is the free entries of point ``p_j``'s column, then the free globals (their
  dynamics are zero: ``T`` and the footholds are the same at every stage);
* the control ``u_j`` is a copy of the free entries of the interval's later points
  (Hermite-Simpson: the midpoint, then ``p_{j+1}``), so the gap is explicit and linear:
  ``s_{j+1} = (u_j's last point, s_j's globals)``;
* a block instance is a path row (or a cost) of the stage of the interval holding its points:
  one of point ``p_0`` alone, or of the globals alone, of stage 0 (read from ``s_0``); any other
  of the stage ``j`` whose ``(p_j, p_{j+1}]`` holds its last point, ``p_j`` read from ``s_j`` and
  the later points from ``u_j``; stage ``N`` has no rows;
* entries fixed by their bounds (``lbx == ubx``: the wrench of a contact off the ground, a
  velocity at rest, fixed durations and footholds) are no variables: their values enter the
  blocks as constants (Ipopt removes them likewise); the states and controls are padded to one
  size with variables ``d`` that cost ``d^2 / 2`` (zero at the solution; the gap sets the
  states' padding to zero);
* the bounds sit on ``s_0`` and on the controls, the copies the rows read (``s_{j>0}`` are equal
  to a control by their gap: a bound on both copies of an entry would make the two bounds and
  the gap row linearly dependent where active).

The block functions are the same SX functions as in :class:`planner.nlp.NLP`, mapped over the
instances with their index tables remapped into the stage vector (:class:`planner.assembly.BlockNLP`);
FATROP's CasADi interface computes the derivatives from these expressions (``expand``: as SX).
Whether FATROP solves the result is measured in ``scripts/bench_solve.py --solvers``
(docs/benchmarks.md, "FATROP on the stage form").
"""

from __future__ import annotations

from dataclasses import replace
from typing import TYPE_CHECKING

import casadi as ca
import numpy as np

from planner.assembly import BlockNLP
from planner.errors import ProblemError

if TYPE_CHECKING:
    from planner.nlp import NLP


class StageNLP:
    """``nlp`` in FATROP's stage order: ``w`` (the stage vector), ``f``, ``g`` (MX in ``w``), bounds
    ``lbw``, ``ubw``, ``lbg``, ``ubg``, the structure ``nx``, ``nu``, ``ng`` (N + 1 each) and ``N``.

    Raises
    ------
    ProblemError
        For a block instance whose points do not lie in one interval (no stage can take it).
    """

    def __init__(self, nlp: NLP) -> None:
        self.nlp = nlp
        K, n_x, n = nlp.n_points, nlp.n_x, nlp.n_variables
        lbx, ubx = np.asarray(nlp.lbx, float), np.asarray(nlp.ubx, float)
        fixed = lbx == ubx
        intervals = [np.asarray(points, int) for points in nlp.grid.interval_points()]
        stage_points = [int(points[0]) for points in intervals] + [int(intervals[-1][-1])]
        if any(int(a[-1]) != int(b[0]) for a, b in zip(intervals, intervals[1:], strict=False)) or any(
            np.any(np.diff(points) != 1) for points in intervals
        ):
            raise ProblemError("the stage form needs consecutive intervals of consecutive points",
                               name="solver", value="fatrop")
        self.N = N = len(intervals)
        self.stage_points = stage_points
        point_of = np.arange(n) // n_x
        point_of[K * n_x :] = -1  # the globals
        free_globals = np.flatnonzero(~fixed[K * n_x :]) + K * n_x
        columns = [np.flatnonzero(~fixed[k * n_x : (k + 1) * n_x]) + k * n_x for k in range(K)]
        states = [np.concatenate([columns[k], free_globals]) for k in stage_points]
        controls = [np.concatenate([columns[k] for k in points[1:]]) for points in intervals]
        n_state, n_control = max(map(len, states)), max(map(len, controls))

        # the stage vector s_0, u_0, s_1, u_1, ..., s_N: the x index of each entry (-1: padding)
        self.constants = np.flatnonzero(fixed)
        entries, lower, upper = [], [], []
        self.nx, self.nu = [n_state] * (N + 1), [n_control] * N + [0]
        state_start, control_start = [], []
        for j in range(N + 1):
            state_start.append(sum(map(len, entries)))
            entries.append(np.concatenate([states[j], np.full(n_state - len(states[j]), -1)]))
            bounded = j == 0
            lower.append(lbx[states[j]] if bounded else np.full(len(states[j]), -np.inf))
            upper.append(ubx[states[j]] if bounded else np.full(len(states[j]), np.inf))
            lower.append(np.full(n_state - len(states[j]), -np.inf))
            upper.append(np.full(n_state - len(states[j]), np.inf))
            if j == N:
                break
            control_start.append(sum(map(len, entries)))
            entries.append(np.concatenate([controls[j], np.full(n_control - len(controls[j]), -1)]))
            lower += [lbx[controls[j]], np.full(n_control - len(controls[j]), -np.inf)]
            upper += [ubx[controls[j]], np.full(n_control - len(controls[j]), np.inf)]
        self.entries = np.concatenate(entries)
        self.n_w = len(self.entries)
        self.lbw, self.ubw = np.concatenate(lower), np.concatenate(upper)

        # where stage j's rows read each x entry (-1: not readable there)
        n_ext = self.n_w + len(self.constants)
        maps = np.full((N + 1, n), -1, int)
        maps[:, self.constants] = self.n_w + np.arange(len(self.constants))
        for j in range(N + 1):
            maps[j, states[j]] = state_start[j] + np.arange(len(states[j]))
            if j < N:
                maps[j, controls[j]] = control_start[j] + np.arange(len(controls[j]))

        # the stage of a point's rows: p_0's stage 0, a later point's the interval (p_j, p_{j+1}] holding it
        stage_of_point = np.maximum(np.searchsorted(stage_points, np.arange(K), side="left") - 1, 0)
        blocks, row_stage = [], []
        for block in nlp.block_nlp.blocks:
            stages = np.empty(block.n_instances, int)
            for i, index in enumerate(block.index):
                points = point_of[index][point_of[index] >= 0]
                j = int(stage_of_point[points.max()]) if points.size else 0
                if points.size and points.min() < stage_points[j]:
                    name = block.names[0][0] if block.names else "its cost"
                    raise ProblemError(
                        f"the stage form takes rows of one point or one interval; {block.function.name()} "
                        f"({name}) reads points {points.min()} to {points.max()}",
                        name="solver", value="fatrop",
                    )
                stages[i] = j
            index = maps[stages[:, None], block.index]
            blocks.append(replace(block, index=index))
            row_stage += [int(stages[i]) for i, _ in block.rows]
        block_nlp = BlockNLP(n_ext, blocks)
        original = ca.Function("original", [block_nlp.x, block_nlp.p], [block_nlp.f, block_nlp.g])
        self.w = ca.MX.sym("w", self.n_w)
        f, g = original(ca.vertcat(self.w, ca.DM(lbx[self.constants])), block_nlp.param_values)

        # gaps: s_{j+1} = (u_j's last point, s_j's globals, zero padding)
        gaps = []
        for j in range(N):
            last = len(columns[stage_points[j + 1]])
            end = control_start[j] + len(controls[j])
            globals_start = state_start[j] + len(states[j]) - len(free_globals)
            carried = ca.vertcat(
                self.w[end - last : end],
                self.w[globals_start : globals_start + len(free_globals)],
                ca.MX(n_state - len(states[j + 1]), 1),
            )
            gaps.append(self.w[state_start[j + 1] : state_start[j + 1] + n_state] - carried)
        padding = np.flatnonzero(self.entries < 0)
        f = f + 0.5 * ca.sumsqr(self.w[padding.tolist()])
        row_stage = np.array(row_stage, int)
        path_rows = [np.flatnonzero(row_stage == j) for j in range(N + 1)]
        self.ng = [len(rows) for rows in path_rows]
        #: per stage-form row, its row in the NLP's ``g`` (-1: a gap row)
        self.rows = np.concatenate(
            [np.concatenate([np.full(self.nx[j + 1], -1), path_rows[j]]) for j in range(N)] + [path_rows[N]]
        )
        pieces = [piece for j in range(N) for piece in (gaps[j], g[path_rows[j].tolist()])]
        self.f, self.g = f, ca.vertcat(*pieces, g[path_rows[N].tolist()])
        lbg, ubg = np.asarray(nlp.lbg, float), np.asarray(nlp.ubg, float)
        path = self.rows >= 0
        self.lbg, self.ubg = np.zeros(len(self.rows)), np.zeros(len(self.rows))
        self.lbg[path], self.ubg[path] = lbg[self.rows[path]], ubg[self.rows[path]]

    def to_stage(self, x: np.ndarray) -> np.ndarray:
        """The stage vector of an NLP primal ``x`` (the padding zero)."""
        real = self.entries >= 0
        w = np.zeros(self.n_w)
        w[real] = np.asarray(x, float)[self.entries[real]]
        return w

    def to_nlp(self, w: np.ndarray) -> np.ndarray:
        """The NLP primal of a stage vector ``w`` (a later copy of an entry overwrites an earlier:
        equal at a solution, where the gaps hold; the fixed entries at their bounds)."""
        real = self.entries >= 0
        x = np.array(self.nlp.lbx, float)
        x[self.entries[real]] = np.asarray(w, float)[real]
        return x
