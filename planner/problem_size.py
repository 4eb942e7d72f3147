"""How large a problem's NLP is, counted from the problem before anything is transcribed, and
how large it may be.

The decision vector (:class:`planner.layout.Layout`) has, per grid point, ``3 nv`` joint
coordinates, each contact's variables and the torques, then the phase durations and three
numbers per stance: :func:`layout_of` counts them from the phases (their intervals and
contacts), the scheme, the dynamics and the contact model alone, in microseconds whatever the
size. A stance is counted as a run of consecutive phases a contact is in (a gap of one
trapezoidal interval, which the schedule joins, counts two: the count is then 3 more than the
NLP's).

Transcription, solver creation and every Ipopt iteration grow with the size (docs/benchmarks.md,
"Problem size": 114k variables take 3 s to transcribe, 18 s to create the solver and about 50 s
an interpreted iteration; 1,000 footsteps, 510k variables, 105 s to transcribe). So
:func:`check_size` refuses, with the estimate, a problem of more than :data:`MAX_VARIABLES`
variables, before its transcription starts; the environment variable ``PLANNER_MAX_VARIABLES``
sets another limit (``0``: none).
"""

from __future__ import annotations

import os

from planner.dynamics import dynamics_named
from planner.dynamics.contacts import CONTACT_MODELS
from planner.errors import ProblemError
from planner.layout import Layout
from planner.problem import Problem
from planner.schedule import TimeGrid

MAX_VARIABLES = 100_000
"""Variables of the largest NLP transcribed unless ``PLANNER_MAX_VARIABLES`` says otherwise."""
ENVIRONMENT = "PLANNER_MAX_VARIABLES"


def layout_of(problem: Problem) -> Layout:
    """The :class:`~planner.layout.Layout` of the NLP of ``problem``, from the problem alone."""
    grid = TimeGrid(problem.scheme, tuple(ph.intervals for ph in problem.phases))
    contacts = problem.contacts
    size = CONTACT_MODELS[problem.contact_model].size
    nv = problem.robot.nv
    stances = 0
    for contact in contacts:
        inside = [contact in ph.contacts for ph in problem.phases]
        stances += sum(1 for p, on in enumerate(inside) if on and (p == 0 or not inside[p - 1]))
    n_tau = dynamics_named(problem.dynamics).n_torques(nv)
    return Layout(nv, dict.fromkeys(contacts, size), n_tau, grid.n_points, grid.n_phases, stances)


def max_variables() -> int | None:
    """The limit: ``PLANNER_MAX_VARIABLES`` if set (``0``: none, then ``None``), else
    :data:`MAX_VARIABLES`. Raises :class:`ProblemError` naming the variable if it is not a
    non-negative integer."""
    text = os.environ.get(ENVIRONMENT)
    if text is None:
        return MAX_VARIABLES
    if not text.strip().isdecimal():
        raise ProblemError(f"{ENVIRONMENT} must be a number of variables (0: no limit), got {text!r}",
                           name=ENVIRONMENT, value=text)  # fmt: skip
    return int(text) or None


def check_size(problem: Problem) -> Layout:
    """The layout of ``problem``'s NLP (:func:`layout_of`) if it has at most :func:`max_variables`
    variables.

    Raises
    ------
    ProblemError
        Naming ``variables``: the estimate (points times variables per point), what makes it
        large and how to transcribe it anyway.
    """
    layout = layout_of(problem)
    limit = max_variables()
    if limit is not None and layout.n_variables > limit:
        intervals = sum(ph.intervals for ph in problem.phases)
        raise ProblemError(
            f"the NLP would have {layout.n_variables:,} variables ({layout.n_points:,} points x "
            f"{layout.n_x} per point: {len(problem.phases):,} phases, {intervals:,} intervals), more than "
            f"{limit:,}: its transcription and each Ipopt iteration would take minutes or more "
            "(docs/benchmarks.md, Problem size); give fewer knots or phases, or set "
            f"{ENVIRONMENT}={layout.n_variables} (0: no limit) to transcribe it anyway",
            name="variables",
            value=layout.n_variables,
        )
    return layout
