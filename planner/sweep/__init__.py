"""Parameter sweeps: many builds and solves of one catalogued problem, isolated and resumable.

>>> from planner.sweep import make_spec, run_sweep
>>> spec = make_spec("talos_sway", grid=["mu=0.4,0.8", "cwc_scale=0.5:1.0:6"], fixed={"knots": 5})
>>> report = run_sweep(spec, "sweeps/sway", workers=2, timeout=300)  # doctest: +SKIP
>>> print(report.summary())  # doctest: +SKIP

Modules: :mod:`~planner.sweep.spec` (axes and cases), :mod:`~planner.sweep.executor`
(local pool or Dask, one process per case), :mod:`~planner.sweep.case` (what a case runs),
:mod:`~planner.sweep.store` (CSV table, manifest, solution files), :mod:`~planner.sweep.run`
(the loop), :mod:`~planner.sweep.progress` (bar, summary), :mod:`~planner.sweep.plots`.

Warm starts across neighbouring cases are not implemented: cases run in parallel, so a
neighbour's solution is rarely available, and on these problems warm-starting Ipopt after
a small parameter change cuts iterations by 0-50 %, inconsistently.
"""

from planner.sweep.case import noop_case, run_case
from planner.sweep.run import SweepReport, run_sweep
from planner.sweep.spec import Case, GridAxis, RandomAxis, SweepSpec, make_spec, parse_grid, parse_random
from planner.sweep.store import read_manifest, read_results

__all__ = [
    "Case",
    "GridAxis",
    "RandomAxis",
    "SweepReport",
    "SweepSpec",
    "make_spec",
    "noop_case",
    "parse_grid",
    "parse_random",
    "read_manifest",
    "read_results",
    "run_case",
    "run_sweep",
]
