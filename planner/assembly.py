"""A block-structured NLP with derivatives assembled from per-block SX functions.

An optimal-control NLP is a sum of many copies of a few small functions: the
path constraints at every point, the collocation defects of every interval. Each
:class:`Block` is one SX function ``(z, p) -> (g, l)`` of a few *local*
variables ``z`` (gathered from the global ``x`` by an index table) and numeric
parameters ``p``, instantiated once per row of its index table. The NLP is::

    minimize   sum_blocks sum_instances l(z_i, p_i)
    subject to lb <= g(z_i, p_i)[selected rows] <= ub

Differentiating through a CasADi ``map`` at the MX level drives one directional
sweep per column colour (about 130 per point for Talos); instead each block's
Jacobian, objective gradient and Lagrangian Hessian are built **once** as SX
functions of the local variables, mapped over the instances, and their
nonzeros scattered into the global sparse patterns by constant sparse
matrices. The result feeds Ipopt through ``nlpsol``'s ``grad_f``, ``jac_g`` and
``hess_lag`` options.

The block functions are created without common-subexpression elimination by default: on
the Talos point block (a 9k-nonzero Lagrangian Hessian), ``cse=True`` took 3.4-7.8 s to
create the function for 5 % fewer instructions and no faster evaluation (4.2 vs 4.3 ms
per call), and gave the same iterates (``BlockNLP(..., cse=True)`` is the previous path,
kept for ``scripts/bench_solve.py``'s baseline).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np


@dataclass
class Block:
    """Instances of ``function(z, p) -> (g, l)``.

    Attributes
    ----------
    function:
        SX function with inputs ``z`` (n_local) and ``p`` (n_param) and outputs
        ``g`` (m) and ``l`` (scalar, added to the objective).
    index:
        (n_instances, n_local) indices of the local variables in the global ``x``.
    params:
        (n_instances, n_param) numeric parameters.
    rows:
        Selected constraint rows as (instance, local row) pairs, in global order.
    lb, ub:
        Bounds of the selected rows.
    names:
        A description of each selected row, e.g. ``("CWC yaw-max 2 of right_foot", point)``.
    """

    function: ca.Function
    index: np.ndarray
    params: np.ndarray
    rows: list[tuple[int, int]] = field(default_factory=list)
    lb: np.ndarray = field(default_factory=lambda: np.zeros(0))
    ub: np.ndarray = field(default_factory=lambda: np.zeros(0))
    names: list[tuple[str, int]] = field(default_factory=list)

    @property
    def n_instances(self) -> int:
        return self.index.shape[0]


def _scatter(n_rows: int, targets: np.ndarray) -> ca.DM:
    """Sparse 0/1 matrix (n_rows x len(targets)) adding entry j into row targets[j] (< 0: dropped)."""
    keep = np.flatnonzero(targets >= 0)
    sp = ca.Sparsity.triplet(n_rows, len(targets), targets[keep].tolist(), keep.tolist())
    return ca.DM(sp, 1.0)


class BlockNLP:
    """Expressions and derivative functions of a block-structured NLP over ``x`` (n)."""

    def __init__(self, n: int, blocks: list[Block], cse: bool = False) -> None:
        self.n = n
        self.function_options = {"cse": cse}
        self.blocks = blocks
        self.x = ca.MX.sym("x", n)
        self.p = ca.MX.sym("p", 0)
        self.lam_f = ca.MX.sym("lam_f")
        n_g = sum(len(b.rows) for b in blocks)
        self.n_g = n_g
        self.lam_g = ca.MX.sym("lam_g", n_g)
        self.lbg = np.concatenate([b.lb for b in blocks]) if blocks else np.zeros(0)
        self.ubg = np.concatenate([b.ub for b in blocks]) if blocks else np.zeros(0)
        self.names = [name for b in blocks for name in b.names]
        self._assemble()

    def _local(self, block: Block) -> ca.MX:
        n_inst, n_local = block.index.shape
        return ca.reshape(self.x[block.index.ravel().tolist()], n_local, n_inst)

    def _assemble(self) -> None:
        f_terms, g_terms = [], []
        grad_terms, jac_nz, jac_triplets, hess_nz, hess_triplets = [], [], [], [], []
        lam_aug = ca.vertcat(self.lam_g, 0)
        row_offset = 0
        for block in self.blocks:
            fn, n_inst = block.function, block.n_instances
            z_sym, p_sym = ca.SX.sym("z", fn.size1_in(0)), ca.SX.sym("p", fn.size1_in(1))
            g_sym, l_sym = fn(z_sym, p_sym)
            m = g_sym.shape[0]
            Z, P = self._local(block), ca.DM(block.params.T)
            G, L = fn.map(n_inst)(Z, P)
            f_terms.append(ca.sum2(L))
            selected = np.array([i * m + r for i, r in block.rows], int)
            if len(selected):
                g_terms.append(ca.vec(G)[selected.tolist()])
            # local row -> global row (or -1 when the row is not selected)
            global_row = -np.ones((n_inst, m), int)
            for j, (i, r) in enumerate(block.rows):
                global_row[i, r] = row_offset + j
            row_offset += len(block.rows)

            grad_fn = ca.Function(
                "block_gradient", [z_sym, p_sym], [ca.gradient(l_sym, z_sym)], self.function_options
            )
            grad_terms.append((ca.vec(grad_fn.map(n_inst)(Z, P)), block.index.ravel()))

            if m:
                jac = ca.jacobian(g_sym, z_sym)
                jac_fn = ca.Function("block_jacobian", [z_sym, p_sym], [jac], self.function_options)
                sp = jac.sparsity()
                r_loc, c_loc = np.array(sp.get_triplet())
                out = jac_fn.map(n_inst)(Z, P)
                jac_nz.append(ca.vec(out.nz[:]) if out.nnz() else ca.MX(0, 1))
                rows = global_row[:, r_loc].ravel()
                cols = block.index[:, c_loc].ravel()
                jac_triplets.append((rows, cols))

            lam_sym = ca.SX.sym("lam", m)
            sigma = ca.SX.sym("sigma")
            lagrangian = sigma * l_sym + (ca.dot(lam_sym, g_sym) if m else 0)
            hess = ca.hessian(lagrangian, z_sym)[0]
            if hess.nnz():
                hess_fn = ca.Function(
                    "block_hessian", [z_sym, p_sym, lam_sym, sigma], [hess], self.function_options
                )
                sp = hess.sparsity()
                a_loc, b_loc = np.array(sp.get_triplet())
                lam_index = np.where(global_row >= 0, global_row, self.n_g)
                Lam = ca.reshape(lam_aug[lam_index.ravel().tolist()], m, n_inst) if m else ca.MX(0, n_inst)
                out = hess_fn.map(n_inst)(Z, P, Lam, self.lam_f)
                hess_nz.append(ca.vec(out.nz[:]))
                rows = block.index[:, a_loc].ravel()
                cols = block.index[:, b_loc].ravel()
                hess_triplets.append((rows, cols))

        self.f = sum(f_terms[1:], f_terms[0]) if f_terms else ca.MX(0)
        self.g = ca.vertcat(*g_terms) if g_terms else ca.MX(0, 1)
        grad = 0
        for values, targets in grad_terms:
            grad = grad + ca.mtimes(_scatter(self.n, targets), values)
        self.grad_f = grad if isinstance(grad, ca.MX) else ca.MX(self.n, 1)
        self.jac_g = self._sparse(self.n_g, jac_nz, jac_triplets, upper=False)
        self.hess_lag = self._sparse(self.n, hess_nz, hess_triplets, upper=True)

    def _sparse(self, n_rows: int, nz: list[ca.MX], triplets, upper: bool) -> ca.MX:
        """Global sparse matrix from local nonzeros (duplicates summed)."""
        if not triplets:
            return ca.MX(n_rows, self.n)
        rows = np.concatenate([t[0] for t in triplets])
        cols = np.concatenate([t[1] for t in triplets])
        keep = rows >= 0
        if upper:
            keep &= rows <= cols  # rows == cols keeps both mirrors of coinciding variables
        # CSC order: by column, then row; duplicates share one global nonzero
        keys, position = np.unique(cols[keep] * n_rows + rows[keep], return_inverse=True)
        col_start = np.searchsorted(keys // n_rows, np.arange(self.n + 1))
        sp = ca.Sparsity(n_rows, self.n, col_start.tolist(), (keys % n_rows).tolist())
        # position of every kept local nonzero among the global nonzeros
        targets = -np.ones(len(rows), int)
        targets[keep] = position.ravel()
        values = ca.mtimes(_scatter(len(keys), targets), ca.vertcat(*nz))
        return ca.MX(sp, values)

    def functions(self) -> dict[str, ca.Function]:
        """``grad_f``, ``jac_g`` and ``hess_lag`` functions in ``nlpsol``'s signatures."""
        x, p = self.x, self.p
        return {
            "grad_f": ca.Function("nlp_grad_f", [x, p], [self.f, self.grad_f]),
            "jac_g": ca.Function("nlp_jac_g", [x, p], [self.g, self.jac_g]),
            "hess_lag": ca.Function("nlp_hess_l", [x, p, self.lam_f, self.lam_g], [self.hess_lag]),
        }
