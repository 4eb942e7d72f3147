"""Plots of simulation recordings: the soles' centres of pressure in their rectangles
(:func:`plot_cop`) and the soles' tilt over time (:func:`plot_tilt`)."""

from __future__ import annotations

import numpy as np
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

from planner.contact import ContactSurface
from planner.sim.events import tilt_deg
from planner.sim.measure import Recording
from planner.wrench import centre_of_pressure


def plot_cop(
    recordings: dict[float, Recording],
    soles: dict[str, ContactSurface],
    planning: dict[str, tuple[float, float]] | None = None,
) -> Figure:
    """CoP path of each sole that supports the robot (sole frame, mm; x forward drawn up,
    y left drawn left) inside its true rectangle (solid) and, when given, the planning
    rectangle ``{contact: (half_length, half_width)}`` (dashed); one line per speed
    factor, over the motion while the sole is active and loaded."""
    used = [n for n in soles if any(r.active[n][r.t >= 0].any() for r in recordings.values())]
    fig = Figure(figsize=(4.5 * len(used), 5), layout="constrained")
    for ax, name in zip(fig.subplots(1, len(used), squeeze=False)[0], used, strict=True):
        X, Y = 1e3 * soles[name].half_length, 1e3 * soles[name].half_width
        ax.add_patch(Rectangle((-Y, -X), 2 * Y, 2 * X, fill=False, lw=2, label="true sole"))
        if planning and name in planning:
            px, py = (1e3 * s for s in planning[name])
            ax.add_patch(Rectangle((-py, -px), 2 * py, 2 * px, fill=False, ls="--", label="planning"))
        for speed, recording in recordings.items():
            w = recording.wrench[name]
            use = (recording.t >= 0) & recording.active[name] & (w[:, 2] > 1.0)
            cop = centre_of_pressure(w[use])
            ax.plot(-1e3 * cop[:, 1], 1e3 * cop[:, 0], label=f"x{speed:g}")
        ax.set(title=f"CoP, {name}", xlabel="-y (mm)", ylabel="x (mm, forward)", aspect="equal")
        ax.set_xlim(-1.3 * Y, 1.3 * Y)
        ax.set_ylim(-1.2 * X, 1.2 * X)
        ax.legend(fontsize="small")
    return fig


def plot_tilt(recordings: dict[float, Recording], threshold_deg: float = 2.0) -> Figure:
    """Tilt of each sole from its planned orientation (deg, :func:`tilt_deg`) over time while it
    is active, one line per speed and sole."""
    fig = Figure(figsize=(8, 4), layout="constrained")
    ax = fig.subplots()
    for speed, recording in recordings.items():
        for name in recording.rotation:
            if not recording.active[name].any():
                continue
            tilt = tilt_deg(recording, name)
            ax.plot(recording.t, np.where(recording.active[name], tilt, np.nan), label=f"x{speed:g} {name}")
    ax.axhline(threshold_deg, color="k", ls=":", label="threshold")
    ax.set(xlabel="time from motion start (s)", ylabel="sole tilt (deg)", ylim=(0, None))
    ax.legend(fontsize="small")
    return fig
