"""The NLP in the stage form (planner.stages): the same rows and objective, ordered by stage."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import problems
from planner.assembly import Block, BlockNLP
from planner.errors import ProblemError
from planner.nlp import NLP
from planner.solver import IpoptSolver, ipopt_options
from planner.stages import StageNLP


def _values(nlp: NLP, at: np.ndarray) -> tuple[float, np.ndarray]:
    """The NLP's objective and rows at ``at`` (its parameters at their values)."""
    block_nlp = nlp.block_nlp
    value, rows = ca.Function("values", [nlp.x, block_nlp.p], [nlp.f, nlp.g])(at, block_nlp.param_values)
    return float(value), np.array(rows).ravel()


def _free_point(nlp: NLP, seed: int) -> np.ndarray:
    """The initial guess with its free entries moved at random (fixed entries at their bounds)."""
    x = np.array(nlp.x0, float)
    free = np.asarray(nlp.lbx) != np.asarray(nlp.ubx)
    x[free] += 0.01 * np.random.default_rng(seed).standard_normal(int(free.sum()))
    return x


@pytest.mark.parametrize(
    ("name", "params"),
    [
        ("talos_sway", {"knots": 1, "scheme": "trapezoidal"}),
        ("talos_step", {"knots": 1, "scheme": "hermite-simpson"}),
        ("paper_single_support", {}),  # free durations: globals in the states
    ],
)
def test_stage_rows_are_the_nlps_rows_in_stage_order(name: str, params: dict) -> None:
    nlp = NLP(problems.build(name, **params))
    stage = StageNLP(nlp)
    x = _free_point(nlp, 0)
    f, g = _values(nlp, x)
    w = stage.to_stage(x)
    f_stage, rows = ca.Function("stage", [stage.w], [stage.f, stage.g])(w)
    f_stage, g_stage = float(f_stage), np.array(rows).ravel()
    path = stage.rows >= 0
    assert np.array_equal(np.sort(stage.rows[path]), np.arange(len(g)))  # every row once
    assert f_stage == f
    assert np.array_equal(g_stage[path], g[stage.rows[path]])
    assert np.array_equal(stage.lbg[path], nlp.lbg[stage.rows[path]])
    assert np.array_equal(stage.ubg[path], nlp.ubg[stage.rows[path]])
    assert not np.any(g_stage[~path])  # the copies agree: every gap closed
    assert np.array_equal(stage.to_nlp(w), x)
    # FATROP's layout: N + 1 stages, the vector s_0, u_0, ..., s_N, the rows stage by stage
    assert len(stage.nx) == len(stage.nu) == len(stage.ng) == stage.N + 1
    assert stage.n_w == sum(stage.nx) + sum(stage.nu) == stage.w.shape[0]
    assert len(stage.rows) == sum(stage.nx[1:]) + sum(stage.ng)


def test_the_stage_form_has_the_nlps_solution() -> None:
    nlp = NLP(problems.build("talos_sway", knots=1))
    reference = IpoptSolver(nlp, verbose=False, derivatives="assembled", tol=1e-8).solve()
    assert reference.stats["success"], reference.stats["status"]
    stage = StageNLP(nlp)
    solver = ca.nlpsol("stage", "ipopt", {"x": stage.w, "f": stage.f, "g": stage.g},
                       {"expand": True, "print_time": False, "ipopt": ipopt_options(False, {"tol": 1e-8})})
    result = solver(x0=stage.to_stage(nlp.x0), lbx=stage.lbw, ubx=stage.ubw, lbg=stage.lbg, ubg=stage.ubg)
    assert solver.stats()["success"]
    assert float(result["f"]) == pytest.approx(reference.stats["objective"], rel=1e-6)
    x = stage.to_nlp(np.array(result["x"]).ravel())
    _, g = _values(nlp, x)
    assert np.all(g >= nlp.lbg - 1e-6) and np.all(g <= nlp.ubg + 1e-6)
    assert np.all(x >= nlp.lbx - 1e-6) and np.all(x <= nlp.ubx + 1e-6)


def test_a_row_over_two_intervals_is_refused() -> None:
    nlp = NLP(problems.build("talos_sway", knots=1))
    z = ca.SX.sym("z", 2)
    spanning = Block(ca.Function("span", [z, ca.SX.sym("p", 0)], [z[0] - z[1], ca.SX(0)]),
                     np.array([[0, 2 * nlp.n_x]]), np.zeros((1, 0)))
    spanning.select(0, 0, ["points 0 and 2"], 0.0, 0.0, 0)
    nlp.block_nlp = BlockNLP(nlp.n_variables, [*nlp.block_nlp.blocks, spanning])
    with pytest.raises(ProblemError, match="reads points 0 to 2"):
        StageNLP(nlp)
