"""Block-assembled derivatives against CasADi's own AD of the assembled expressions."""

from __future__ import annotations

import casadi as ca
import numpy as np

from planner.assembly import Block, BlockNLP


def _block(rng: np.random.Generator, n: int) -> Block:
    z, p = ca.SX.sym("z", 4), ca.SX.sym("p", 2)
    g = ca.vertcat(ca.sin(z[0] * z[1]) + p[0], z[2] ** 3 - z[3] * p[1], z[0] * z[3])
    l_ = (z[0] - p[0]) ** 2 * z[2] + ca.exp(0.1 * z[1] * z[3])
    fn = ca.Function("b", [z, p], [g, l_])
    index = rng.integers(0, n, size=(5, 4))
    index[0, 1] = index[0, 0]  # a variable used twice by one instance
    rows = [(i, r) for i in range(5) for r in range(3) if (i + r) % 2 == 0]
    return Block(
        fn,
        index,
        rng.normal(size=(5, 2)),
        rows,
        -np.ones(len(rows)),
        np.ones(len(rows)),
        [("row", i) for i, _ in rows],
    )


def test_assembled_derivatives_match_casadi_ad() -> None:
    rng = np.random.default_rng(0)
    n = 7
    nlp = BlockNLP(n, [_block(rng, n), _block(rng, n)])
    x, lam_f, lam_g = nlp.x, nlp.lam_f, nlp.lam_g
    reference = ca.Function(
        "ref",
        [x, nlp.p, lam_f, lam_g],
        [
            ca.gradient(nlp.f, x),
            ca.jacobian(nlp.g, x),
            ca.triu(ca.hessian(lam_f * nlp.f + ca.dot(lam_g, nlp.g), x)[0]),
        ],
    )
    mine = ca.Function("mine", [x, nlp.p, lam_f, lam_g], [nlp.grad_f, nlp.jac_g, nlp.hess_lag])
    for _ in range(5):
        args = (rng.normal(size=n), nlp.param_values, rng.normal(), rng.normal(size=nlp.n_g))
        for a, b in zip(mine(*args), reference(*args), strict=True):
            np.testing.assert_allclose(np.array(ca.densify(a)), np.array(ca.densify(b)), atol=1e-12)
    assert nlp.hess_lag.sparsity().is_triu()


def test_the_block_parameters_are_the_nlps_parameters() -> None:
    """One Ipopt instance over ``p``: minimizing sum (x_i - p_i)^2 subject to x_0 + x_1 = p_0 + p_1
    (closed form: x = p) with one set of parameters, then with another."""
    z, p = ca.SX.sym("z", 2), ca.SX.sym("p", 2)
    fn = ca.Function("b", [z, p], [z[0] + z[1] - p[0] - p[1], ca.sumsqr(z - p)])
    block = Block(fn, np.array([[0, 1], [2, 3]]), np.array([[0.5, -1.0], [2.0, 3.0]]), [(0, 0), (1, 0)])
    block.lb, block.ub = np.zeros(2), np.zeros(2)
    nlp = BlockNLP(4, [block])
    np.testing.assert_array_equal(nlp.param_values, [0.5, -1.0, 2.0, 3.0])
    solver = ca.nlpsol(
        "p", "ipopt", {"x": nlp.x, "p": nlp.p, "f": nlp.f, "g": nlp.g},
        {**nlp.functions(), "print_time": False, "ipopt": {"print_level": 0, "sb": "yes"}},
    )  # fmt: skip
    for values in (nlp.param_values, np.array([1.0, 2.0, -3.0, 0.25])):
        x = np.array(solver(x0=np.zeros(4), p=values, lbg=nlp.lbg, ubg=nlp.ubg)["x"]).ravel()
        np.testing.assert_allclose(x, values, atol=1e-8)
