"""Ipopt on a transcribed NLP: options, threads, statistics and failures.

Defaults (converge on the catalogue problems): exact Hessian, MUMPS without
scaling and with the ordering of :func:`mumps_ordering`, ``mu_strategy=adaptive``, ``tol=1e-6``. An HSL
linear solver (``ma27``, ``ma57``, ``ma77``, ``ma86``, ``ma97``) is used when
named and its library loads;
otherwise a message says so and MUMPS is used. BLAS/OpenMP thread pools are
limited to one thread during the solve (on two cores they spin and double the
time) unless ``threads`` says otherwise.

A warm start (``solve(nlp, warm_start=previous)``) starts Ipopt from a previous
:class:`~planner.solution.Solution` of an NLP with the same variables and rows (same
grid, contacts and keyframe kinds; changed targets, weights, mu, cone scale): its primal
mapped onto the new reference configurations and its multipliers, with
``warm_start_init_point=yes``. A primal-only warm start measured slower than a cold start
(Ipopt restarts the multipliers at 1 and pushes the point off its bounds), so none is offered.

A failed solve still returns a :class:`~planner.solution.Solution` with
``success=False``, the Ipopt status and the worst violated constraint named.
``max_iter`` and ``max_wall_time`` (s) bound a solve; a bounded solve that stops
early is such a failure (``Maximum_Iterations_Exceeded``, ``Maximum_WallTime_Exceeded``).

Times in ``Solution.stats`` (wall clock, s), one definition everywhere:
``transcription_time`` (:class:`planner.nlp.NLP`: validation, initial guess, symbolic
blocks), ``solver_creation_time`` (the block derivatives, compiled from the cache or built
interpreted, and ``nlpsol``), ``build_time`` =
their sum, ``solve_time`` (Ipopt); ``robot_time`` (loading the robot model) and
``problem_time`` (the problem script) when the caller measured them (the CLI does).
"""

from __future__ import annotations

import contextlib
import ctypes
import ctypes.util
import functools
import hashlib
import importlib.metadata
import io
import re
import sys
import time
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import IO, TYPE_CHECKING, Any

import casadi as ca
import numpy as np
import pinocchio as pin
from threadpoolctl import threadpool_limits

from planner import checks, codegen
from planner.contact import cone_spec
from planner.environment import GROUND, surface_record
from planner.errors import ProblemError
from planner.solution import Solution

if TYPE_CHECKING:
    from planner.nlp import NLP

HSL_SOLVERS = ("ma27", "ma57", "ma77", "ma86", "ma97")
DERIVATIVES = ("compiled", "assembled", "casadi")
"""How :class:`IpoptSolver` gets the NLP's derivatives (see its docstring)."""
DEFAULT_OPTIONS: dict[str, Any] = {
    "tol": 1e-6,
    "max_iter": 500,
    "mu_strategy": "adaptive",
    "linear_solver": "mumps",
    "hessian_approximation": "exact",
    # MUMPS' default scaling and ordering make each factorization several times slower on
    # these NLPs (docs/benchmarks.md, "What each solver lever gives"); the ordering is
    # :func:`mumps_ordering`'s
    "mumps_scaling": 0,
    "mumps_permuting_scaling": 0,
}
AMD, METIS = 0, 5
"""MUMPS' fill-reducing orderings (``mumps_pivot_order``, its ICNTL(7))."""


def mumps_ordering(nlp: NLP) -> int:
    """The fill-reducing ordering MUMPS factorizes ``nlp``'s KKT systems with: METIS where the torques
    are bounded between the points (full dynamics, Hermite–Simpson, the rows between the points:
    :class:`planner.between.BetweenPoints`), AMD otherwise. Measured by ``scripts/bench_ordering.py``
    (docs/benchmarks.md, "MUMPS orderings"): with those rows AMD's factorizations take 2.3–2.8×
    METIS' time; on the other catalogue NLPs AMD's take 0.6–1.15× METIS'."""
    torque_rows = nlp.between and nlp.dynamics.torques and nlp.grid.scheme.points_per_interval > 1
    return METIS if torque_rows else AMD


@functools.cache
def _casadi_openblas() -> ctypes.CDLL | None:
    """CasADi's bundled OpenBLAS (used by MUMPS), which threadpoolctl does not detect."""
    for path in sorted(Path(ca.__file__).parent.glob("libcasadi-tp-openblas.so*")):
        try:
            library = ctypes.CDLL(str(path))
            library.openblas_get_num_threads.restype = ctypes.c_int
            return library
        except (OSError, AttributeError):
            continue
    return None


@contextlib.contextmanager
def blas_threads(threads: int | None) -> Iterator[None]:
    """Limit BLAS/OpenMP pools (numpy's via threadpoolctl, CasADi's own OpenBLAS) to ``threads``."""
    if threads is None:
        yield
        return
    library = _casadi_openblas()
    before = library.openblas_get_num_threads() if library else None
    with threadpool_limits(threads):
        if library:
            library.openblas_set_num_threads(threads)
        try:
            yield
        finally:
            if library:
                library.openblas_set_num_threads(before)


def hsl_available() -> bool:
    """Whether an HSL library (``libhsl`` or ``libcoinhsl``) can be found."""
    return any(ctypes.util.find_library(name) for name in ("hsl", "coinhsl"))


MAX_ITER = 10**6
"""Largest ``max_iter`` taken (a walk of the catalogue takes a few hundred iterations)."""

INTEGER_OPTIONS: dict[str, tuple[int, int]] = {
    "max_iter": (0, MAX_ITER),
    "acceptable_iter": (0, MAX_ITER),
    "max_soc": (0, 1000),
    "print_frequency_iter": (1, MAX_ITER),
}
"""Ipopt options that count (iterations, corrections): an integer in these bounds."""

POSITIVE_OPTIONS: tuple[str, ...] = (
    "tol",
    "acceptable_tol",
    "constr_viol_tol",
    "dual_inf_tol",
    "compl_inf_tol",
    "acceptable_constr_viol_tol",
    "acceptable_dual_inf_tol",
    "acceptable_compl_inf_tol",
    "max_wall_time",
    "max_cpu_time",
    "mu_init",
    "bound_push",
    "bound_frac",
)
"""Ipopt options that are tolerances, times or step sizes: a finite number > 0."""

INT_RANGE = (-(2**31), 2**31 - 1)
"""Ipopt's integer options are C ``int``s."""


def check_numbers(options: dict[str, Any]) -> dict[str, Any]:
    """``options`` with every number checked before Ipopt sees it (Ipopt takes NaN for a
    tolerance and wraps a too large integer): the :data:`INTEGER_OPTIONS` integers in their
    bounds, the :data:`POSITIVE_OPTIONS` finite and > 0, any other number finite (an
    integer within a C ``int``). Names (strings) are left to Ipopt (:func:`check_options`).

    Raises
    ------
    ProblemError
        Named ``ipopt.NAME``, for the first number out of its bounds.
    """
    out = dict(options)
    for key, value in options.items():
        name = f"ipopt.{key}"
        if key in INTEGER_OPTIONS:
            out[key] = checks.integer(name, value, ProblemError, *INTEGER_OPTIONS[key])
        elif key in POSITIVE_OPTIONS:
            out[key] = checks.positive(name, value, ProblemError)
        elif isinstance(value, (int, np.integer)) and checks.is_number(value):
            out[key] = checks.integer(name, value, ProblemError, *INT_RANGE)
        elif checks.is_number(value):
            out[key] = checks.finite(name, value, ProblemError)
    return out


def ipopt_options(verbose: bool, options: dict[str, Any], ordering: int = AMD) -> dict[str, Any]:
    """Ipopt options from the defaults, MUMPS' ``ordering`` (:func:`mumps_ordering`), the user's
    overrides (:func:`check_numbers`) and the HSL fallback."""
    ipopt = {**DEFAULT_OPTIONS, "mumps_pivot_order": ordering, **check_numbers(options)}
    # Ipopt's own pairing (tol 1e-8, acceptable_tol 1e-6): a tighter tol must not stop
    # early at a loose "acceptable" point
    ipopt.setdefault("acceptable_tol", 100 * ipopt["tol"])
    if ipopt["linear_solver"] in HSL_SOLVERS and not hsl_available():
        print(
            f"[planner] linear solver {ipopt['linear_solver']} needs the HSL library, which is not "
            "installed here: using MUMPS",
            file=sys.stderr,
        )
        ipopt["linear_solver"] = "mumps"
    ipopt["print_level"] = 5 if verbose else 0
    ipopt["sb"] = "yes"
    ipopt["print_timing_statistics"] = "no"
    return ipopt


def versions() -> dict[str, str]:
    out = {}
    for package in ("cwc-planner", "casadi", "pin", "numpy"):
        try:
            out[package] = importlib.metadata.version(package)
        except importlib.metadata.PackageNotFoundError:
            out[package] = "unknown"
    return out


@dataclass(frozen=True)
class Iteration:
    """One line of Ipopt's iteration table: iteration number, objective, and the
    primal (constraint violation, the NLP's units) and dual (gradient of the
    Lagrangian) infeasibilities; ``restoration`` marks Ipopt's restoration phase."""

    number: int
    objective: float
    primal_infeasibility: float
    dual_infeasibility: float
    restoration: bool


# "iter objective inf_pr inf_du lg(mu) ||d|| lg(rg) alpha_du alpha_pr ls", e.g.
# "  12r 3.4567890e-01 1.23e-04 5.67e+00  -3.8 1.00e-01    -  1.00e+00 1.00e+00h  1"
_ITERATION = re.compile(r"^\s*(\d+)(r?)\s+(\S+)\s+(\S+)\s+(\S+)\s+\S+\s+\S+\s+\S+\s+\S+\s+\S+\s+\S+\s*$")


def parse_iteration(line: str) -> Iteration | None:
    """The :class:`Iteration` of a line of Ipopt's output, ``None`` for any other line."""
    match = _ITERATION.match(line)
    if not match:
        return None
    try:
        objective, primal, dual = (float(match.group(i)) for i in (3, 4, 5))
    except ValueError:
        return None
    return Iteration(int(match.group(1)), objective, primal, dual, bool(match.group(2)))


class _IpoptOutput(io.TextIOBase):
    """Stands in for ``sys.stdout`` during a solve (CasADi writes Ipopt's output there).

    Whole lines go to ``on_iteration`` as :class:`Iteration` (other lines are dropped)
    or, without a callback, on to the real stdout, flushed line by line so that a pipe
    shows the iterations as they happen.
    """

    def __init__(self, target: IO[str], on_iteration: Callable[[Iteration], None] | None) -> None:
        self._target = target
        self._on_iteration = on_iteration
        self._pending = ""

    def writable(self) -> bool:
        return True

    def write(self, text: str) -> int:
        self._pending += text
        *lines, self._pending = self._pending.split("\n")
        for line in lines:
            if self._on_iteration is None:
                self._target.write(line + "\n")
                self._target.flush()
            elif (iteration := parse_iteration(line)) is not None:
                self._on_iteration(iteration)
        return len(text)

    def flush(self) -> None:
        if self._on_iteration is None:
            self._target.flush()


class IpoptSolver:
    """Ipopt created for one transcribed NLP; :meth:`solve` runs it.

    Creating the solver (CasADi's ``nlpsol``: code for the derivative functions, Ipopt's
    options) is the second half of the build time, after the transcription; the CLI
    reports it as a stage of its own.

    Parameters
    ----------
    nlp:
        The transcribed problem (:meth:`planner.Problem.transcribe`).
    verbose:
        Print Ipopt's iteration table (iteration, objective, infeasibilities).
    on_iteration:
        Called with each :class:`Iteration` instead of printing the table (a progress
        display); Ipopt's other output is dropped.
    derivatives:
        ``"compiled"`` (per-block derivatives compiled to C, from the disk cache of
        :mod:`planner.codegen`; a block not cached yet is interpreted this time and compiled
        at idle priority while the process runs, :mod:`planner.compiler`; ``PLANNER_COMPILE=0``
        or no gcc: interpreted),
        ``"assembled"`` (per-block SX derivatives interpreted, :mod:`planner.assembly`) or
        ``"casadi"`` (CasADi's own AD of the mapped expressions; slower, kept as a baseline).
    options:
        Ipopt options, e.g. ``max_iter=100``, ``max_wall_time=60.0`` (s),
        ``linear_solver="ma57"``.

    Raises
    ------
    ProblemError
        For an unknown ``derivatives`` or an option Ipopt rejects.
    """

    def __init__(
        self,
        nlp: NLP,
        verbose: bool = True,
        on_iteration: Callable[[Iteration], None] | None = None,
        derivatives: str = "compiled",
        **options: Any,
    ) -> None:
        checks.one_of("derivatives", derivatives, DERIVATIVES, ProblemError)
        self.nlp = nlp
        self.on_iteration = on_iteration
        self.printing = verbose or on_iteration is not None
        start = time.perf_counter()
        self._derivatives, self._structure = derivatives, ""
        block_nlp = nlp.block_nlp
        self._expressions = {"x": block_nlp.x, "p": block_nlp.p, "f": block_nlp.f, "g": block_nlp.g}
        self._functions = block_nlp.functions(derivatives == "compiled") if derivatives != "casadi" else {}
        self._waiting = set(block_nlp.queued_keys)  # interpreted until the compiler has them
        self._options = dict(options)
        self._solver = self._create()
        #: Wall time of the derivative functions and ``nlpsol`` (s).
        self.creation_time = time.perf_counter() - start

    def _create(self) -> ca.Function:
        try:
            return ca.nlpsol(
                "planner",
                "ipopt",
                self._expressions,
                {
                    **self._functions,
                    "ipopt": ipopt_options(self.printing, self._options, mumps_ordering(self.nlp)),
                    "print_time": False,
                    "error_on_fail": False,
                },
            )
        except RuntimeError as exc:
            raise _rejected(self._options, exc) from None

    @property
    def structure(self) -> str:
        """:func:`structure` of the NLP this solver was created for (computed when first asked)."""
        if not self._structure:
            self._structure = structure(self.nlp, self._derivatives)
        return self._structure

    def takes(self, nlp: NLP) -> bool:
        """Whether ``nlp`` differs from this solver's NLP only in numbers (parameters, bounds, start:
        the same :func:`structure`), so that :meth:`rebind` can solve it."""
        return structure(nlp, self._derivatives) == self.structure

    def compiled_since(self) -> bool:
        """Whether blocks this solver interprets, queued for the compiler when it was created, have
        all left the queue since (compiled, or failed): a new solver would load them compiled."""
        return bool(self._waiting) and not self._waiting & codegen.queued()

    def rebind(self, nlp: NLP, **options: Any) -> IpoptSolver:
        """This solver, set to solve ``nlp`` (:meth:`takes` it) with Ipopt ``options``: the same
        derivative functions, the parameters, bounds and start of ``nlp``; ``nlpsol`` is created
        again only when the options differ (milliseconds: the derivative functions are the cost
        of creating a solver). Returns ``self``.

        Raises
        ------
        ProblemError
            Named ``nlp`` when the structure differs, or for an option Ipopt rejects.
        """
        if not self.takes(nlp):
            raise ProblemError(
                "this solver's NLP has other variables, rows or block functions: create a solver for it",
                name="nlp",
                value=nlp.problem.name,
            )
        start = time.perf_counter()
        if options != self._options:
            previous, self._options = self._options, dict(options)
            try:
                self._solver = self._create()
            except ProblemError:
                self._options = previous
                raise
        self.nlp = nlp
        self.creation_time = time.perf_counter() - start
        return self

    def solve(
        self,
        threads: int | None = 1,
        x0: np.ndarray | None = None,
        timings: dict[str, float] | None = None,
        multipliers: tuple[np.ndarray, np.ndarray] | None = None,
    ) -> Solution:
        """Run Ipopt and return the :class:`Solution` (also when Ipopt fails).

        ``threads``: BLAS/OpenMP threads during the solve (``None`` leaves them alone);
        ``x0``: primal starting point (default: the NLP's initial guess); ``timings``: times
        measured before the transcription (``robot_time``, ``problem_time``, s) to record
        in ``Solution.stats`` with the transcription, creation, build and solve times;
        ``multipliers``: ``(lam_x, lam_g)`` to start from (Ipopt uses them only when the solver
        was created with ``warm_start_init_point="yes"``; see :func:`warm_start_point`).
        """
        nlp = self.nlp
        start = nlp.x0 if x0 is None else np.asarray(x0, float)
        duals = {} if multipliers is None else {"lam_x0": multipliers[0], "lam_g0": multipliers[1]}
        # CasADi writes Ipopt's output to sys.stdout (process-wide: one printing solve at a time)
        printing = contextlib.redirect_stdout(_IpoptOutput(sys.stdout, self.on_iteration))
        solve_start = time.perf_counter()
        with blas_threads(threads), printing if self.printing else contextlib.nullcontext():
            result = self._solver(
                x0=start, p=nlp.block_nlp.param_values, lbx=nlp.lbx, ubx=nlp.ubx, lbg=nlp.lbg, ubg=nlp.ubg,
                **duals,
            )
        solve_time = time.perf_counter() - solve_start
        stats = self._solver.stats()
        x = np.array(result["x"]).ravel()
        g = np.array(result["g"]).ravel()
        values = nlp.unpack(x)
        violation = np.maximum(nlp.lbg - g, g - nlp.ubg)
        worst = int(np.argmax(violation)) if violation.size else 0
        iterations = stats.get("iterations", {})
        summary = {
            "status": stats.get("return_status", "unknown"),
            "success": bool(stats.get("success", False)),
            "iterations": int(stats.get("iter_count", 0)),
            **(timings or {}),
            "transcription_time": nlp.transcription_time,
            "solver_creation_time": self.creation_time,
            "build_time": nlp.transcription_time + self.creation_time,
            "solve_time": solve_time,
            "objective": float(result["f"]),
            "primal_infeasibility": float(iterations["inf_pr"][-1])
            if iterations.get("inf_pr")
            else np.nan,
            "dual_infeasibility": float(iterations["inf_du"][-1])
            if iterations.get("inf_du")
            else np.nan,
            "max_violation": float(violation[worst]) if violation.size else 0.0,
            "worst_violation": nlp.describe_row(worst, values["t"]) if violation.size else "",
            "n_variables": int(nlp.x.shape[0]),
            "n_free_variables": free_variables(nlp),
            "n_constraints": int(nlp.g.shape[0]),
            "function_time": float(
                sum(
                    stats.get(f"t_wall_{name}", 0.0)
                    for name in ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g", "nlp_hess_l")
                )
            ),
        }
        solution = to_solution(nlp, values, summary)
        solution.solver_state = {
            "x": x,
            "lam_x": np.array(result["lam_x"]).ravel(),
            "lam_g": np.array(result["lam_g"]).ravel(),
            "layout": layout(nlp),
        }
        return solution


def layout(nlp: NLP) -> str:
    """Digest of the NLP's variables (points, per-point slices, phases, stances) and its rows
    (names and points, in order): multipliers carry over only between equal layouts."""
    text = repr((nlp.n_points, nlp.n_x, nlp.n_variables, sorted(nlp.slices.items()), nlp.row_names))
    return hashlib.sha256(text.encode()).hexdigest()


def structure(nlp: NLP, derivatives: str = "compiled") -> str:
    """Digest of what an Ipopt instance of ``nlp`` is made of: its :func:`layout`, every block's
    function (:func:`planner.codegen.key`), index table and selected rows, and ``derivatives``.
    NLPs of equal structure differ only in numbers: parameters (:attr:`BlockNLP.p`), bounds, start."""
    digest = hashlib.sha256(f"{layout(nlp)} {derivatives}".encode())
    for block in nlp.block_nlp.blocks:
        digest.update(codegen.key(block.function).encode())
        digest.update(np.ascontiguousarray(block.index, np.int64).tobytes())
        digest.update(np.asarray(block.rows, np.int64).tobytes())
    return digest.hexdigest()


def warm_start_point(nlp: NLP, previous: Solution) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Ipopt's start ``(x0, lam_x, lam_g)`` in ``nlp`` from a solution of a neighbouring NLP.

    The configurations are carried over as configurations: ``dq_k = difference(q_ref_k, q_k)``
    with the new NLP's reference ``q_ref_k`` (its initial guess) and the previous ``q_k``; every
    other variable (v, a, contact variables, torques, durations, footholds) and the multipliers
    as they were; ``x0`` is clipped to the new bounds.

    Raises
    ------
    ProblemError
        ``warm_start`` without a solver state (a loaded result file: multipliers are not saved),
        or from an NLP of another layout (grid, contacts, rows).
    """
    state = previous.solver_state
    if not state:
        raise ProblemError(
            "warm_start needs a Solution returned by a solve in this process (result files do not keep "
            "Ipopt's multipliers, and a start without them is slower than a cold one)",
            name="warm_start",
            value=previous.problem,
        )
    if state["layout"] != layout(nlp):
        raise ProblemError(
            "warm_start is a solution of an NLP with other variables or rows (grid, contacts, keyframes): "
            "its multipliers do not apply, and a start without them is slower than a cold one",
            name="warm_start",
            value=previous.problem,
        )
    K, n_x = nlp.n_points, nlp.n_x
    x = np.array(state["x"], float)
    points = x[: K * n_x].reshape(K, n_x)
    for k in range(K):
        points[k, nlp.slices["dq"]] = pin.difference(nlp.model, nlp.guess.q[k], previous.q[k])
    return np.clip(x, nlp.lbx, nlp.ubx), state["lam_x"], state["lam_g"]


def free_variables(nlp: NLP) -> int:
    """Variables Ipopt optimizes: those whose bounds differ (Ipopt removes fixed ones,
    ``lbx == ubx``, from its problem and from its "Total number of variables")."""
    return int(np.count_nonzero(np.asarray(nlp.lbx) != np.asarray(nlp.ubx)))


def check_options(options: dict[str, Any]) -> None:
    """Check the numbers (:func:`check_numbers`), then let Ipopt itself accept the options
    on a one-variable NLP (milliseconds), so that a misspelt option or an out-of-range value
    fails before a long transcription; raises :class:`ProblemError`."""
    if not options:
        return
    x = ca.SX.sym("x")
    try:
        ca.nlpsol("check", "ipopt", {"x": x, "f": x**2}, {"ipopt": ipopt_options(False, options)})
    except RuntimeError as exc:
        raise _rejected(options, exc) from None


def _rejected(options: dict[str, Any], exc: RuntimeError) -> ProblemError:
    """The error for options Ipopt refused, written as the command line takes them (ipopt.NAME=V)."""
    reason = str(exc).strip().splitlines()[-1].split(": ", 1)[-1]
    given = ", ".join(f"ipopt.{key}={value!r}" for key, value in options.items())
    return ProblemError(
        f"Ipopt rejects the options {given}: {reason}",
        name=", ".join(f"ipopt.{key}" for key in options),
        value=options,
    )


def solve_nlp(
    nlp: NLP,
    verbose: bool = True,
    threads: int | None = 1,
    x0: np.ndarray | None = None,
    derivatives: str = "compiled",
    warm_start: Solution | None = None,
    on_iteration: Callable[[Iteration], None] | None = None,
    **options: Any,
) -> Solution:
    """Create Ipopt for ``nlp`` and solve (:class:`IpoptSolver`); returns the :class:`Solution`
    also when Ipopt fails. ``options`` are Ipopt options, e.g. ``max_iter=100``. ``warm_start``:
    a previous :class:`Solution` of an NLP of the same layout (:func:`warm_start_point`; then
    ``x0`` must not be given). ``on_iteration``: called with each :class:`Iteration` while Ipopt
    runs (a progress display, as :class:`IpoptSolver`'s)."""
    x0, multipliers, options = warm_start_arguments(nlp, warm_start, x0, options)
    solver = IpoptSolver(nlp, verbose=verbose, on_iteration=on_iteration, derivatives=derivatives, **options)
    return solver.solve(threads, x0, multipliers=multipliers)


def warm_start_arguments(
    nlp: NLP, warm_start: Solution | None, x0: np.ndarray | None, options: dict[str, Any]
) -> tuple[np.ndarray | None, tuple[np.ndarray, np.ndarray] | None, dict[str, Any]]:
    """``(x0, multipliers, options)`` of a solve of ``nlp`` warm from ``warm_start``
    (:func:`warm_start_point`, ``warm_start_init_point=yes`` added to the Ipopt ``options``), or
    as given without it.

    Raises
    ------
    ProblemError
        Named ``warm_start`` when ``x0`` is given too, or as :func:`warm_start_point`.
    """
    if warm_start is None:
        return x0, None, options
    if x0 is not None:
        raise ProblemError("give x0 or warm_start, not both", name="warm_start", value=warm_start.problem)
    x0, *duals = warm_start_point(nlp, warm_start)
    return x0, (duals[0], duals[1]), {"warm_start_init_point": "yes", **options}


def to_solution(nlp: NLP, values: dict[str, Any], stats: dict[str, Any]) -> Solution:
    """Package unpacked NLP values as a :class:`Solution`."""
    problem = nlp.problem
    true_cones = {
        c: problem.robot.contacts[c].cone(1.0, None, problem.friction) for c in nlp.contacts
    }
    return Solution(
        robot=problem.robot.name,
        robot_source=None if isinstance(problem.robot.source, str) else problem.robot.source.as_dict(),
        t=values["t"],
        q=values["q"],
        v=values["v"],
        a=values["a"],
        wrenches=values["wrenches"],
        active={c: nlp.active[i].copy() for i, c in enumerate(nlp.contacts)},
        tau=values["tau"],
        phase_durations=[float(d) for d in values["durations"]],
        phase_knots=[nlp.grid.phase_start_point(p) for p in range(nlp.grid.n_phases)],
        cones={c: cone_spec(cone) for c, cone in nlp.cones.items()},
        true_cones={c: cone_spec(cone) for c, cone in true_cones.items()},
        scheme=problem.scheme.name,
        dynamics=problem.dynamics,
        stats=stats,
        problem=problem.name,
        parameters=dict(problem.parameters),
        versions=versions(),
        keyframes=[
            {
                "t": float(values["t"][k]),
                "point": int(k),
                "q": values["q"][k].tolist(),
                "com": None
                if kf.com is None
                else [None if np.isnan(x) else float(x) for x in kf.com],
                "frames": {
                    name: [None if np.isnan(x) else float(x) for x in target.position]
                    for name, target in kf.frames.items()
                },
                "posture": kf.posture,  # as enforced (see NLP._independent_posture)
                "tolerance": kf.tolerance,
            }
            for kf, k in zip(nlp.keyframes, nlp.keyframe_points, strict=True)
        ],
        footholds={
            f"{s.contact}@{s.first}": values["footholds"][j].tolist()
            for j, s in enumerate(nlp.stances)
        },
        surfaces={
            f"{s.contact}@{s.first}": surface_record(nlp.problem.environment.surface(s.surface))
            for s in nlp.stances
            if s.surface != GROUND
        },
    )
