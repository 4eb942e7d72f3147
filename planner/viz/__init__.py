"""Looking at planned motions: meshcat viewer (live or one HTML file) and matplotlib plots.

``show(solution)`` plays a :class:`~planner.solution.Solution` in a local meshcat server
and returns its URL; ``write_html(solution, path)`` writes the same view as one offline
HTML file; ``preview(robot, keyframes, t, q)`` shows keyframe postures and an initial
guess before solving; ``save_plots(solution, out_dir)`` writes the plots as PNG and PDF.
Live servers listen on 127.0.0.1 only (:mod:`planner.viz.server`); every page says where
the animation controls are, and the animation loops.
"""

from planner.viz.meshcat_viewer import (
    draw_preview,
    draw_solution,
    preview,
    save_html,
    show,
    start_server,
    static_html,
    write_html,
)
from planner.viz.plots import (
    plot_centroidal,
    plot_cwc,
    plot_time_scaling,
    plot_torques,
    save_plots,
)
from planner.viz.static_html import recording_visualizer

__all__ = [
    "draw_preview",
    "draw_solution",
    "plot_centroidal",
    "plot_cwc",
    "plot_time_scaling",
    "plot_torques",
    "preview",
    "recording_visualizer",
    "save_html",
    "save_plots",
    "show",
    "start_server",
    "static_html",
    "write_html",
]
