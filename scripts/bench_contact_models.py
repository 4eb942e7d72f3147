"""Contact-model benchmark: closed-form wrench vs careful and naive corner forces.

The paper claims that the closed-form CWC is simpler and faster than contact
forces. Here the same problem (``talos_sway``: three double-support phases,
N collocation intervals in total) is transcribed with each contact model of
:mod:`planner.dynamics.contacts`, for centroidal and full dynamics:

* ``wrench``: 6 variables and 16 CWC rows per foot;
* ``corner_forces``: 18 variables (net wrench lifted into its own variables,
  12 corner forces), 6 equalities and 16 pyramid rows per foot;
* ``corner_forces_naive``: 12 corner-force variables, ``w = G f`` substituted
  into the dynamics and costs.

Columns: NLP variables and constraints, nonzeros of the Lagrangian Hessian
(upper triangle), Ipopt iterations, solve time (median of ``--repeat``) and per
iteration, its ratio to the wrench model's, NLP
build time (transcription + solver creation) and the objective, with its
relative difference to the wrench model's (Proposition 2: all three describe
the same set of wrenches, so the optima must agree).

Measured here (2 shared cores, tol 1e-6): careful corner forces leave the Hessian
pattern unchanged (their rows are linear), naive ones add 16-19% nonzeros; time per
iteration is within 10% for wrench and careful corner forces and 5-30% higher for
naive ones; total times follow the iteration counts, which vary between models by up
to 2x either way (wrench / careful / naive at N = 99: 25 / 43 / 62 s centroidal,
14 / 17 / 19 s full). Objectives agree to the solver's tolerance (1e-5 to 4e-4 here,
where runs stop at Ipopt's acceptable level; 5e-9 at N = 12 with tol 1e-8).

Every row uses the same derivatives, printed in the header: interpreted block derivatives
(``--derivatives assembled``, the default: no row depends on what the compiled cache happens to
hold) or ``compiled`` (each model's blocks compiled first, with ``planner cache warm``'s
:func:`planner.cache_admin.warm`, so that no row runs interpreted).

    python scripts/bench_contact_models.py [--quick] [--sizes 50,100,200] [--dynamics centroidal,full]
                                           [--repeat 3] [--tol 1e-6] [--derivatives assembled|compiled]
"""

from __future__ import annotations

import argparse
import os
import statistics

os.environ.setdefault("OMP_NUM_THREADS", "1")
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import problems  # noqa: E402
from planner.cache_admin import warm  # noqa: E402
from planner.dynamics import CONTACT_MODELS  # noqa: E402
from planner.nlp import NLP  # noqa: E402
from planner.solver import DEFAULT_OPTIONS, solve_nlp  # noqa: E402

PHASES = 3  # talos_sway has three phases of equal knots


def measure(dynamics: str, intervals: int, model: str, repeat: int, derivatives: str, **ipopt) -> dict:
    """Transcribe and solve ``talos_sway`` with about ``intervals`` intervals ``repeat`` times
    with ``derivatives`` (``compiled``: its blocks compiled first, none interpreted)."""
    params = {"knots": max(1, round(intervals / PHASES)), "dynamics": dynamics, "contact_model": model}
    if derivatives == "compiled":
        warm(["talos_sway"], params)
    nlp = NLP(problems.build("talos_sway", **params))
    stats = [solve_nlp(nlp, verbose=False, derivatives=derivatives, **ipopt).stats for _ in range(repeat)]
    compiled, blocks = nlp.block_nlp.compiled_blocks, len(nlp.block_nlp.blocks)
    if derivatives == "compiled" and compiled < blocks:
        raise SystemExit(f"{model}: {compiled} of {blocks} blocks compiled: the rows would not compare")
    return {
        "N": nlp.grid.n_intervals,
        "vars": stats[0]["n_variables"],
        "cons": stats[0]["n_constraints"],
        "hess": nlp.block_nlp.hess_lag.nnz(),
        "iters": stats[0]["iterations"],
        "status": stats[0]["status"],
        "solve": statistics.median(s["solve_time"] for s in stats),
        "build": stats[0]["build_time"],  # transcription + solver creation
        "objective": stats[0]["objective"],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="N = 21, 51, one run each")
    parser.add_argument("--sizes", default="50,100,200", help="comma-separated N (intervals)")
    parser.add_argument("--dynamics", default="centroidal,full")
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--tol", type=float, default=DEFAULT_OPTIONS["tol"], help="Ipopt tol")
    parser.add_argument("--derivatives", choices=["assembled", "compiled"], default="assembled",
                        help="the same for every row: interpreted (assembled) or compiled")
    args = parser.parse_args()
    sizes = [21, 51] if args.quick else [int(n) for n in args.sizes.split(",")]
    repeat = 1 if args.quick else args.repeat
    header = (
        f"{'dynamics':<10} {'N':>4} {'contact model':<20} {'vars':>6} {'cons':>6} {'hess nnz':>9} "
        f"{'iters':>5} {'solve s':>8} {'s/iter':>7} {'x wrench':>8} {'build s':>8} {'objective':>13} "
        f"{'rel diff':>9} status"
    )
    print(
        f"talos_sway, Ipopt tol {args.tol:g}, median of {repeat} solve(s), {args.derivatives} derivatives "
        "in every row; x wrench: solve time over the wrench model's"
    )
    print(header)
    print("-" * len(header))
    for dynamics in args.dynamics.split(","):
        for n in sizes:
            reference = None
            for model in CONTACT_MODELS:
                row = measure(dynamics, n, model, repeat, args.derivatives, tol=args.tol)
                reference = reference or row
                diff = abs(row["objective"] - reference["objective"]) / abs(reference["objective"])
                print(
                    f"{dynamics:<10} {row['N']:>4} {model:<20} {row['vars']:>6} {row['cons']:>6} "
                    f"{row['hess']:>9} {row['iters']:>5} {row['solve']:>8.2f} "
                    f"{row['solve'] / max(row['iters'], 1):>7.3f} "
                    f"{row['solve'] / reference['solve']:>8.2f} {row['build']:>8.1f} "
                    f"{row['objective']:>13.8g} {diff:>9.1e} {row['status']}",
                    flush=True,
                )


if __name__ == "__main__":
    main()
