"""A block-structured NLP with derivatives assembled from per-block SX functions.

An optimal-control NLP is a sum of many copies of a few small functions: the
path constraints at every point, the collocation defects of every interval. Each
:class:`Block` is one SX function ``(z, p) -> (g, l)`` of a few *local*
variables ``z`` (gathered from the global ``x`` by an index table) and numeric
parameters ``p``, instantiated once per row of its index table. The NLP is::

    minimize   sum_blocks sum_instances l(z_i, p_i)
    subject to lb <= g(z_i, p_i)[selected rows] <= ub

The parameters of all instances, stacked, are the NLP's parameter vector :attr:`BlockNLP.p`
(value :attr:`BlockNLP.param_values`): problems that differ only in numbers the blocks take as
parameters (targets, reference configurations, weights, friction; :class:`Constants`) have the
same expressions and derivative functions, so one Ipopt instance solves them all
(:meth:`planner.solver.IpoptSolver.takes`).

Differentiating through a CasADi ``map`` at the MX level drives one directional
sweep per column colour (about 130 per point for Talos); instead each block's
Jacobian, objective gradient and Lagrangian Hessian are built **once** as SX
functions of the local variables, mapped over the instances, and their
nonzeros scattered into the global sparse patterns by constant sparse
matrices. The result feeds Ipopt through ``nlpsol``'s ``grad_f``, ``jac_g`` and
``hess_lag`` options.

The derivative functions are built when the solver asks for them (:meth:`BlockNLP.functions`):
interpreted by CasADi's SX virtual machine, or compiled (``compiled=True``: the shared
libraries of :mod:`planner.codegen`, cached on disk by a hash of the block; a block not
cached yet is interpreted this time and compiled by :mod:`planner.compiler` for the next run).

The block functions are created without common-subexpression elimination by default: on
the Talos point block CSE makes creating the function seconds slower for a few per cent fewer
instructions, no faster evaluation and the same iterates (docs/benchmarks.md, "What each
solver lever gives"); ``BlockNLP(..., cse=True)`` is ``scripts/bench_solve.py``'s baseline.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from planner import codegen, compiler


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

    def select(self, instance: int, offset: int, names: list[str], lb: float, ub: float, point: int) -> None:
        """Select rows ``offset + r`` of ``instance``, one per name, between ``lb`` and ``ub``, named
        after grid ``point``."""
        self.rows += [(instance, offset + r) for r in range(len(names))]
        self.lb = np.concatenate([self.lb, np.full(len(names), lb)])
        self.ub = np.concatenate([self.ub, np.full(len(names), ub)])
        self.names += [(name, point) for name in names]


class Constants:
    """Numbers a block function takes as parameters rather than as constants in its expression.

    Problems that differ only in such numbers (friction, cone sizes, weights, targets, surface
    placements) then build the same function, so they share its compiled derivatives (the cache
    key is a hash of the expression, :func:`planner.codegen.key`). Each call returns an SX
    matrix of the numbers' shape and records them; the function takes :attr:`symbol` among its
    parameters and every instance gets :attr:`values`.
    """

    def __init__(self, name: str = "c") -> None:
        self.name = name
        self._symbols: list[ca.SX] = []
        self._values: list[np.ndarray] = []

    def dense(self, values: ArrayLike) -> ca.SX:
        """Every entry a parameter (an offset, a target)."""
        dm = ca.DM(np.atleast_1d(np.asarray(values, float)))
        return self._add(ca.DM(ca.Sparsity.dense(*dm.shape), dm.nonzeros()))

    def sparse(self, values: ArrayLike) -> ca.SX:
        """The zeros structural, the other entries parameters: ``U z`` keeps the Jacobian pattern
        of ``U``, a zero weight drops its term, so the zero pattern is part of the function."""
        return self._add(ca.sparsify(ca.DM(np.atleast_1d(np.asarray(values, float)))))

    def sparse_each(self, values: Mapping[str, ArrayLike]) -> Mapping[str, ca.SX]:
        """:meth:`sparse` of each of ``values`` when it is first looked up (an unused one is no
        parameter)."""
        return _OnDemand(self, values)

    def _add(self, dm: ca.DM) -> ca.SX:
        nz = ca.SX.sym(f"{self.name}{len(self._symbols)}", dm.nnz())
        self._symbols.append(nz)
        self._values.append(np.array(dm.nonzeros(), float))
        return ca.SX(dm.sparsity(), nz) if dm.nnz() else ca.SX(dm.sparsity())

    @property
    def symbol(self) -> ca.SX:
        """The parameters (column), in the order of the calls."""
        return ca.vertcat(*self._symbols) if self._symbols else ca.SX(0, 1)

    @property
    def values(self) -> np.ndarray:
        """Their values, in the same order."""
        return np.concatenate(self._values) if self._values else np.zeros(0)


class _OnDemand(Mapping):
    def __init__(self, constants: Constants, values: Mapping[str, ArrayLike]) -> None:
        self._constants, self._values, self._made = constants, values, {}

    def __getitem__(self, name: str) -> ca.SX:
        if name not in self._made:
            self._made[name] = self._constants.sparse(self._values[name])
        return self._made[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._values)

    def __len__(self) -> int:
        return len(self._values)


def _scatter(n_rows: int, targets: np.ndarray) -> ca.DM:
    """Sparse 0/1 matrix (n_rows x len(targets)) adding entry j into row targets[j] (< 0: dropped)."""
    keep = np.flatnonzero(targets >= 0)
    sp = ca.Sparsity.triplet(n_rows, len(targets), targets[keep].tolist(), keep.tolist())
    return ca.DM(sp, 1.0)


class BlockNLP:
    """Expressions and derivative functions of a block-structured NLP over ``x`` (n).

    ``f`` and ``g`` are built at once; the derivatives when first asked for
    (:meth:`derivatives`, :meth:`functions`), interpreted or compiled."""

    def __init__(self, n: int, blocks: list[Block], cse: bool = False) -> None:
        self.n = n
        self.cse = cse
        self.blocks = blocks
        self.x = ca.MX.sym("x", n)
        #: Every block's parameters, instance after instance (:attr:`param_values`).
        self.p = ca.MX.sym("p", sum(b.params.size for b in blocks))
        self.lam_f = ca.MX.sym("lam_f")
        n_g = sum(len(b.rows) for b in blocks)
        self.n_g = n_g
        self.lam_g = ca.MX.sym("lam_g", n_g)
        self.lbg = np.concatenate([b.lb for b in blocks]) if blocks else np.zeros(0)
        self.ubg = np.concatenate([b.ub for b in blocks]) if blocks else np.zeros(0)
        self.names = [name for b in blocks for name in b.names]
        #: Blocks whose derivatives came compiled from the cache (:meth:`derivatives`).
        self.compiled_blocks = 0
        #: Blocks interpreted this time whose function waits for the compiler.
        self.queued_blocks = 0
        #: Their keys (:func:`planner.codegen.key`).
        self.queued_keys: set[str] = set()
        self._derivatives: dict[bool, tuple[ca.MX, ca.MX, ca.MX]] = {}
        self._assemble()

    def _local(self, block: Block) -> ca.MX:
        n_inst, n_local = block.index.shape
        return ca.reshape(self.x[block.index.ravel().tolist()], n_local, n_inst)

    def _assemble(self) -> None:
        """``f``, ``g`` and, per block, the mapped arguments of its derivative functions."""
        f_terms, g_terms = [], []
        self._arguments = []  # per block: local variables, parameters, multipliers, global rows
        lam_aug = ca.vertcat(self.lam_g, 0)
        row_offset = param_offset = 0
        for block in self.blocks:
            fn, n_inst = block.function, block.n_instances
            m = fn.size1_out(0)
            n_param = block.params.size
            Z = self._local(block)
            P = ca.reshape(self.p[param_offset : param_offset + n_param], fn.size1_in(1), n_inst)
            param_offset += n_param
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
            lam_index = np.where(global_row >= 0, global_row, self.n_g)
            Lam = ca.reshape(lam_aug[lam_index.ravel().tolist()], m, n_inst) if m else ca.MX(0, n_inst)
            self._arguments.append((Z, P, Lam, global_row))
        self.f = sum(f_terms[1:], f_terms[0]) if f_terms else ca.MX(0)
        self.g = ca.vertcat(*g_terms) if g_terms else ca.MX(0, 1)

    @property
    def param_values(self) -> np.ndarray:
        """The value of :attr:`p`: each block's ``params``, row after row."""
        return np.concatenate([b.params.ravel() for b in self.blocks]) if self.blocks else np.zeros(0)

    def _block_derivatives(self, compiled: bool) -> list[tuple[ca.Function, ca.Function, ca.Function]]:
        """(gradient, Jacobian, Hessian) functions of every block: from the compiled cache when
        ``compiled`` (:mod:`planner.codegen`; a miss is interpreted and queued for compiling),
        built once for blocks of the same function (the same :func:`planner.codegen.key`)."""
        keys = [codegen.key(block.function) for block in self.blocks]
        functions = dict(zip(keys, (block.function for block in self.blocks), strict=True))
        on = compiled and codegen.available()
        cached = {k: codegen.load(fn) if on else None for k, fn in functions.items()}
        missing = [fn for k, fn in functions.items() if cached[k] is None]
        if on and missing:
            compiler.compile_later(missing)
            waiting = codegen.queued()
            self.queued_blocks = sum(cached[k] is None and k in waiting for k in keys)
            self.queued_keys = {k for k in keys if cached[k] is None and k in waiting}
        self.compiled_blocks = sum(cached[k] is not None for k in keys)
        built = {
            k: cached[k] if cached[k] is not None else codegen.derivative_functions(fn, self.cse)
            for k, fn in functions.items()
        }
        return [built[k] for k in keys]

    def derivatives(self, compiled: bool = False) -> tuple[ca.MX, ca.MX, ca.MX]:
        """The objective gradient (n), the constraint Jacobian (n_g x n) and the upper triangle
        of the Lagrangian Hessian (n x n) in ``x``, ``lam_f``, ``lam_g``, assembled from the
        block functions (built once per ``compiled``)."""
        if compiled not in self._derivatives:
            self._derivatives[compiled] = self._assemble_derivatives(self._block_derivatives(compiled))
        return self._derivatives[compiled]

    def _assemble_derivatives(self, derivatives: list) -> tuple[ca.MX, ca.MX, ca.MX]:
        grad_terms, jac_nz, jac_triplets, hess_nz, hess_triplets = [], [], [], [], []
        for block, (Z, P, Lam, global_row), (grad_fn, jac_fn, hess_fn) in zip(
            self.blocks, self._arguments, derivatives, strict=True
        ):
            n_inst = block.n_instances
            grad_terms.append((ca.vec(grad_fn.map(n_inst)(Z, P)), block.index.ravel()))
            if jac_fn.sparsity_out(0).nnz():
                r_loc, c_loc = np.array(jac_fn.sparsity_out(0).get_triplet())
                jac_nz.append(ca.vec(jac_fn.map(n_inst)(Z, P).nz[:]))
                jac_triplets.append((global_row[:, r_loc].ravel(), block.index[:, c_loc].ravel()))
            if hess_fn.sparsity_out(0).nnz():
                a_loc, b_loc = np.array(hess_fn.sparsity_out(0).get_triplet())
                hess_nz.append(ca.vec(hess_fn.map(n_inst)(Z, P, Lam, self.lam_f).nz[:]))
                hess_triplets.append((block.index[:, a_loc].ravel(), block.index[:, b_loc].ravel()))
        grad = 0
        for values, targets in grad_terms:
            grad = grad + ca.mtimes(_scatter(self.n, targets), values)
        grad_f = grad if isinstance(grad, ca.MX) else ca.MX(self.n, 1)
        jac_g = self._sparse(self.n_g, jac_nz, jac_triplets, upper=False)
        hess_lag = self._sparse(self.n, hess_nz, hess_triplets, upper=True)
        return grad_f, jac_g, hess_lag

    @property
    def grad_f(self) -> ca.MX:
        """Objective gradient (interpreted block derivatives)."""
        return self.derivatives()[0]

    @property
    def jac_g(self) -> ca.MX:
        """Constraint Jacobian (interpreted block derivatives)."""
        return self.derivatives()[1]

    @property
    def hess_lag(self) -> ca.MX:
        """Upper triangle of the Lagrangian Hessian (interpreted block derivatives)."""
        return self.derivatives()[2]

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

    def functions(self, compiled: bool = False) -> dict[str, ca.Function]:
        """``grad_f``, ``jac_g`` and ``hess_lag`` functions in ``nlpsol``'s signatures, from
        interpreted or (``compiled``, where cached) compiled block derivatives."""
        x, p = self.x, self.p
        grad_f, jac_g, hess_lag = self.derivatives(compiled)
        return {
            "grad_f": ca.Function("nlp_grad_f", [x, p], [self.f, grad_f]),
            "jac_g": ca.Function("nlp_jac_g", [x, p], [self.g, jac_g]),
            "hess_lag": ca.Function("nlp_hess_l", [x, p, self.lam_f, self.lam_g], [hess_lag]),
        }
