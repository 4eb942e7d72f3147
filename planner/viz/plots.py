"""Matplotlib plots of a planned motion: CWC usage, torques, centroidal quantities, GIWC margins.

Every function returns a ``matplotlib.figure.Figure`` built without pyplot, so nothing
depends on a GUI backend (files are rendered with Agg) and figures are not kept alive
by pyplot's registry. Time is in seconds from the motion's start. Lines carry a ``gid``
naming the quantity (e.g. ``"left_foot:fx/(mu fz)"``) so that they can be found again.

Contact wrenches are the ground's wrench on the foot in the sole frame at the sole
centre (:class:`planner.solution.Solution`); the normalized quantities are those of
:mod:`planner.viz.wrench_metrics` for the planning cone. Grey bands mark the intervals
in which a contact does not support the robot; dotted lines the phase boundaries.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from planner.errors import ResultFileError
from planner.files import atomic_open
from planner.stance_report import stance_stability
from planner.viz import geometry
from planner.viz.wrench_metrics import (
    normalized_components,
    smallest_margin,
    solution_cone,
)
from planner.wrench import centre_of_pressure

_COMPONENT_LABELS = {
    "fx/(mu fz)": r"$f_x / (\mu f_z)$",
    "fy/(mu fz)": r"$f_y / (\mu f_z)$",
    "cop_x/X": r"CoP$_x$ / X",
    "cop_y/Y": r"CoP$_y$ / Y",
}


def _robot_of(solution: Any) -> Any:
    import robots

    return robots.load_for(solution.robot, solution.robot_source)


def _times(solution: Any) -> np.ndarray:
    return np.asarray(solution.t, dtype=float) - float(solution.t[0])


def _shade_phases(ax: Axes, solution: Any, active: np.ndarray | None) -> None:
    """Grey over the knot intervals in which the contact is inactive at either end;
    dotted lines at the phase boundaries."""
    t = _times(solution)
    if active is not None:
        idle = np.concatenate([[0], ~(active[:-1] & active[1:]), [0]]).astype(int)
        starts, stops = np.flatnonzero(np.diff(idle) == 1), np.flatnonzero(np.diff(idle) == -1)
        for start, stop in zip(starts, stops, strict=True):
            ax.axvspan(t[start], t[stop], color="0.85", lw=0, zorder=0)
    for k in solution.phase_knots[1:]:
        if 0 < k < len(t):
            ax.axvline(t[k], color="0.5", ls=":", lw=0.8, zorder=0)


def _line(ax: Axes, t: np.ndarray, y: np.ndarray, gid: str, **kwargs: Any) -> None:
    (line,) = ax.plot(t, y, **kwargs)
    line.set_gid(gid)


def plot_cwc(solution: Any) -> Figure:
    """Per contact (columns), the wrench relative to its planning CWC over time (rows).

    Rows: friction ``fx/(mu fz)``, ``fy/(mu fz)``; CoP ``cop_x/X``, ``cop_y/Y`` (both inside
    [-1, 1] in the cone); yaw torque ``tz`` (N m) in its band ``[tz_min, tz_max]`` with the
    safe yaw torque ``tz_safe``; the smallest normalized margin of the planning cone and,
    when recorded, of the true cone (0 on the boundary, negative outside).
    """
    contacts = solution.contacts
    fig = Figure(figsize=(5.0 * len(contacts), 9.0), layout="constrained")
    axes = fig.subplots(4, len(contacts), sharex=True, squeeze=False)
    t = _times(solution)
    for col, contact in enumerate(contacts):
        active = np.asarray(solution.active[contact], dtype=bool)
        w = np.where(active[:, None], np.asarray(solution.wrenches[contact], dtype=float), np.nan)
        cone = solution_cone(solution, contact)
        values = normalized_components(cone, w)
        ax_f, ax_c, ax_z, ax_m = axes[:, col]
        for ax, keys in ((ax_f, ("fx/(mu fz)", "fy/(mu fz)")), (ax_c, ("cop_x/X", "cop_y/Y"))):
            for key in keys:
                _line(ax, t, values[key], f"{contact}:{key}", label=_COMPONENT_LABELS[key])
            ax.axhline(1.0, color="k", lw=0.8, ls="--")
            ax.axhline(-1.0, color="k", lw=0.8, ls="--")
            ax.set_ylim(-1.15, 1.15)
        ax_f.set_ylabel("friction use")
        ax_c.set_ylabel("CoP / half size")
        ax_f.set_title(contact)

        ax_z.fill_between(t, values["tz_min"], values["tz_max"], color="C2", alpha=0.25, label="CWC band")
        _line(
            ax_z,
            t,
            values["tz_safe"],
            f"{contact}:tz_safe",
            color="C2",
            ls="--",
            label=r"$\tau_z^{safe}$",
        )
        _line(ax_z, t, values["tz"], f"{contact}:tz", color="C3", label=r"$\tau_z$")
        ax_z.set_ylabel(r"$\tau_z$ (N m)")

        _line(
            ax_m,
            t,
            smallest_margin(cone, w),
            f"{contact}:margin",
            color="C0",
            label="planning cone",
        )
        if contact in solution.true_cones:
            true_margin = smallest_margin(solution_cone(solution, contact, true=True), w)
            _line(ax_m, t, true_margin, f"{contact}:true_margin", color="C1", label="true cone")
        ax_m.axhline(0.0, color="k", lw=0.8)
        ax_m.set_ylabel("smallest margin")
        ax_m.set_xlabel("time (s)")
        for ax in axes[:, col]:
            _shade_phases(ax, solution, active)
    for ax in axes[:, 0]:  # the same lines in every column: one legend per row
        ax.legend(loc="upper right", fontsize="small")
    return fig


def plot_torques(solution: Any, robot: Any = None) -> Figure:
    """Joint torques relative to their limits: ``tau / tau_max`` over time and the peak per joint.

    The six joints closest to their limits are named; the others are drawn in grey.

    Raises
    ------
    ValueError
        If the solution has no torques (centroidal dynamics).
    """
    if solution.tau is None:
        raise ResultFileError(
            "the solution has no joint torques (centroidal dynamics)", name="tau", value=None
        )
    robot = _robot_of(solution) if robot is None else robot
    limits = robot.tau_max
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.asarray(solution.tau, dtype=float) / np.where(limits > 0, limits, np.nan)
    peak = np.nanmax(np.abs(ratio), axis=0)
    names = robot.joint_names
    t = _times(solution)
    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    ax_t, ax_p = fig.subplots(2, 1)
    named = set(np.argsort(np.nan_to_num(peak, nan=-1.0))[::-1][:6])
    for j, name in enumerate(names):
        style = {"label": name} if j in named else {"color": "0.7", "lw": 0.7}
        _line(ax_t, t, ratio[:, j], f"tau:{name}", **style)
    for bound in (1.0, -1.0):
        ax_t.axhline(bound, color="k", lw=0.8, ls="--")
    ax_t.set_xlabel("time (s)")
    ax_t.set_ylabel(r"$\tau / \tau_{max}$")
    ax_t.legend(loc="upper right", fontsize="small", ncols=2)
    _shade_phases(ax_t, solution, None)
    ax_p.bar(np.arange(len(names)), peak, color=np.where(peak > 1.0, "C3", "C0"))
    ax_p.axhline(1.0, color="k", lw=0.8, ls="--")
    ax_p.set_xticks(np.arange(len(names)), names, rotation=90, fontsize="x-small")
    ax_p.set_ylabel(r"peak $|\tau| / \tau_{max}$")
    return fig


def centroidal_quantities(solution: Any, robot: Any = None) -> dict[str, np.ndarray]:
    """CoM position (K, 3) m, linear momentum (K, 3) kg m/s and angular momentum about the
    CoM (K, 3) kg m^2/s, in world axes.

    Computed with ``pin.centerOfMass`` and ``pin.computeCentroidalMomentum``.
    """
    robot = _robot_of(solution) if robot is None else robot
    model = robot.model
    data = model.createData()
    com, linear, angular = [], [], []
    for q, v in zip(solution.q, solution.v, strict=True):
        com.append(pin.centerOfMass(model, data, q).copy())
        h = pin.computeCentroidalMomentum(model, data, q, v)
        linear.append(h.linear.copy())
        angular.append(h.angular.copy())
    return {"com": np.array(com), "linear": np.array(linear), "angular": np.array(angular)}


def plot_centroidal(solution: Any, robot: Any = None) -> Figure:
    """CoM position, linear momentum and angular momentum (about the CoM) over time."""
    values = centroidal_quantities(solution, robot)
    t = _times(solution)
    fig = Figure(figsize=(8.0, 7.0), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    rows = (
        ("com", "CoM (m)"),
        ("linear", "linear momentum (kg m/s)"),
        ("angular", r"angular momentum (kg m$^2$/s)"),
    )
    for ax, (key, label) in zip(axes, rows, strict=True):
        for i, axis in enumerate("xyz"):
            _line(ax, t, values[key][:, i], f"{key}:{axis}", label=axis)
        ax.set_ylabel(label)
        ax.legend(loc="upper right", fontsize="small")
        _shade_phases(ax, solution, None)
    axes[-1].set_xlabel("time (s)")
    return fig


def plot_stability(solution: Any, robot: Any = None) -> Figure:
    """Whole-stance stability (:func:`planner.stance_report.stance_stability`): the GIWC
    margin of the planned gravito-inertial wrench over time (m g, one line per stance), and,
    seen from above (world x, y in m), each stance's static CoM region with the CoM's path."""
    robot = _robot_of(solution) if robot is None else robot
    report = stance_stability(solution, robot)
    fig = Figure(figsize=(10.0, 5.5), layout="constrained")
    ax_m, ax_r = fig.subplots(1, 2, width_ratios=(3, 2))
    t0 = float(solution.t[0])
    for i, stance in enumerate(report.stances):
        label = f"{i}: {'+'.join(stance.contacts)} ({stance.face_count} faces)"
        _line(ax_m, stance.t - t0, stance.margin / stance.weight, f"giwc_margin:{i}", color=f"C{i % 10}",
              marker=".", ms=3, label=label)  # fmt: skip
        margin, when = stance.smallest_margin
        ax_m.plot([when - t0], [margin / stance.weight], "v", color=f"C{i % 10}", ms=6)
        if stance.region is not None and len(stance.region):
            outline = np.vstack([stance.region, stance.region[:1]])
            _line(ax_r, outline[:, 0], outline[:, 1], f"static_region:{i}", color=f"C{i % 10}", lw=1.5)
    ax_m.axhline(0.0, color="k", lw=0.8)
    _shade_phases(ax_m, solution, None)
    ax_m.set(xlabel="time (s)", ylabel="GIWC margin (m g)", title="margin of the gravito-inertial wrench")
    ax_m.legend(loc="upper center", bbox_to_anchor=(0.5, -0.15), ncol=2, fontsize="small")
    com = geometry.com_positions(robot.model, solution.q)
    _line(ax_r, com[:, 0], com[:, 1], "com", color="C3", lw=2, label="CoM")
    ax_r.plot(com[:1, 0], com[:1, 1], "o", color="C3", ms=5)
    ax_r.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="static CoM regions and the CoM")
    ax_r.legend(loc="upper right", fontsize="small")
    return fig


def plot_time_scaling(table: Sequence[Mapping[str, float]]) -> Figure:
    """Worst violation of the planning and the true cone against the time-scaling factor.

    ``table`` rows are ``{"factor", "planning_violation", "true_violation"}``: the motion
    replayed ``factor`` times faster, and the largest violation of each cone it then needs
    (positive means outside the cone).
    """
    factor = np.array([row["factor"] for row in table], dtype=float)
    fig = Figure(figsize=(6.0, 4.0), layout="constrained")
    ax = fig.subplots()
    for key, label in (("planning_violation", "planning cone"), ("true_violation", "true cone")):
        _line(
            ax,
            factor,
            np.array([row[key] for row in table], dtype=float),
            key,
            marker="o",
            label=label,
        )
    ax.axhline(0.0, color="k", lw=0.8)
    ax.set_xlabel("time-scaling factor k (motion k times faster)")
    ax.set_ylabel("worst violation")
    ax.legend()
    return fig


def save_figure(fig: Figure, path: str | os.PathLike) -> Path:
    """Write ``fig`` to ``path`` (format from the suffix) atomically; returns the path."""
    with atomic_open(path, "wb") as f:
        fig.savefig(f, format=Path(path).suffix.lstrip("."), dpi=100)
    return Path(path)


def save_plots(
    solution: Any,
    out_dir: str | os.PathLike,
    robot: Any = None,
    time_scaling: Sequence[Mapping[str, float]] | None = None,
) -> list[Path]:
    """Write every plot that applies as PNG and PDF into ``out_dir``; returns the files.

    ``cwc``, ``centroidal``, ``stability`` (:func:`plot_stability`), ``torques`` (full dynamics
    only), ``time_scaling`` (when a table is given, see :func:`plot_time_scaling`) and
    ``footsteps`` (when a sole lands again, see :func:`plot_footsteps`).
    """
    robot = _robot_of(solution) if robot is None else robot
    figures = {
        "cwc": plot_cwc(solution),
        "centroidal": plot_centroidal(solution, robot),
        "stability": plot_stability(solution, robot),
    }
    if solution.tau is not None:
        figures["torques"] = plot_torques(solution, robot)
    if time_scaling:
        figures["time_scaling"] = plot_time_scaling(time_scaling)
    if len(solution.footholds) > len(solution.contacts):  # a sole lands again: footsteps
        figures["footsteps"] = plot_footsteps(solution, robot)
    out = Path(out_dir)
    return [
        save_figure(fig, out / f"{name}.{ext}") for name, fig in figures.items() for ext in ("png", "pdf")
    ]


def net_cop(solution: Any, robot: Any) -> np.ndarray:
    """Centre of pressure of the total contact wrench on the ground z = 0 (the ZMP), (K, 2), m,
    world; NaN where the total normal force is not positive."""
    force, moment = np.zeros((len(solution.t), 3)), np.zeros((len(solution.t), 3))
    for contact in solution.contacts:
        M = geometry.frame_placements(robot.model, solution.q, robot.contacts[contact].frame)
        on = np.asarray(solution.active[contact], dtype=bool)[:, None]
        w = np.asarray(solution.wrenches[contact], dtype=float) * on
        f = np.einsum("kij,kj->ki", M[:, :3, :3], w[:, :3])
        force += f
        moment += np.einsum("kij,kj->ki", M[:, :3, :3], w[:, 3:]) + np.cross(M[:, :3, 3], f)
    return centre_of_pressure(np.hstack([force, moment]))


def plot_footsteps(solution: Any, robot: Any = None) -> Figure:
    """Top view (world x, y in m) of the footstep plan: every foothold as its sole rectangle,
    numbered (0 at the start, then the landings in time order), the swing paths of the sole
    centres (dashed), and the paths of the CoM's ground projection and of the CoP of the total
    contact wrench (:func:`net_cop`)."""
    robot = _robot_of(solution) if robot is None else robot
    fig = Figure(figsize=(9.0, 5.0), layout="constrained")
    ax = fig.subplots()
    numbers = geometry.stance_numbers(solution.footholds)
    colours = {c: f"C{i + 2}" for i, c in enumerate(robot.contacts)}
    for key, (x, y, yaw) in solution.footholds.items():
        contact = key.rpartition("@")[0]
        surface = robot.contacts[contact]
        corners = geometry.rectangle(surface.half_length, surface.half_width)[:, :2]
        rotation = np.array([[np.cos(yaw), -np.sin(yaw)], [np.sin(yaw), np.cos(yaw)]])
        outline = corners @ rotation.T + [x, y]
        (line,) = ax.fill(outline[:, 0], outline[:, 1], fill=False, color=colours[contact], lw=1.5)
        line.set_gid(f"foothold:{key}")
        ax.text(x, y, str(numbers[key]), ha="center", va="center", color=colours[contact], fontsize=11)
    for contact in solution.contacts:
        frame = robot.contacts[contact].frame
        position = geometry.frame_placements(robot.model, solution.q, frame)[:, :2, 3]
        active = np.asarray(solution.active[contact], dtype=bool)
        swing = ~active | np.concatenate([[False], ~active[:-1]]) | np.concatenate([~active[1:], [False]])
        _line(ax, position[:, 0], np.where(swing, position[:, 1], np.nan), f"swing:{contact}",
              color=colours[contact], ls="--", lw=1, label=f"swing, {contact}")  # fmt: skip
    com = geometry.com_positions(robot.model, solution.q)
    _line(ax, com[:, 0], com[:, 1], "com", color="C3", lw=2, label="CoM (ground projection)")
    cop = net_cop(solution, robot)
    _line(ax, cop[:, 0], cop[:, 1], "cop", color="k", lw=1, marker=".", ms=3, label="CoP (total wrench)")
    ax.set(xlabel="x (m)", ylabel="y (m)", aspect="equal", title="footsteps, CoM and CoP, seen from above")
    ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.3), ncol=4, fontsize="small")
    return fig
