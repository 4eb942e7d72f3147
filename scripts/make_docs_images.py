#!/usr/bin/env python
"""Write the images of README.md and docs/ from solves made here.

    .venv/bin/python scripts/make_docs_images.py [RESULT.npz] [--time T] [--viewer NAME]
    .venv/bin/python scripts/make_docs_images.py --all [--only NAME,...] [--work DIR]

With a RESULT (default results/talos_step.npz, written by ``scripts/demo --no-view``): the viewer
image docs/viewer.png, a screenshot of the static HTML page in headless chromium at T seconds
into the motion (default: the middle), and the CWC figure docs/plot_cwc.png. With
``--viewer NAME`` only the viewer image is written, as docs/NAME.png.

With ``--all``: every image the docs show, each from its own solve in ``--work`` (default
results/docs-images), by the recipe in IMAGES (``--only`` picks some of them by name; ``--list``
prints the recipe), among them docs/step.gif, the planned step drawn by ``planner view --video``.
The solves, simulations and sweeps run as ``python -m planner.cli`` of this checkout; the
screenshots need the ``test`` extra (Playwright) and Debian's chromium, the simulation and the
animation the ``sim`` extra (and ``export``, for ffmpeg). The paper's solve and its simulation take minutes.
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MAX_BYTES = 300_000
"""Largest PNG image; an animation may take :data:`MAX_ANIMATION_BYTES`."""
MAX_ANIMATION_BYTES = 1_000_000


@dataclass(frozen=True)
class Image:
    """One image of the docs: the result it is drawn from (a catalogue problem solved with
    ``params``) and how it is drawn: a viewer screenshot at ``time`` (s; None: the middle), or
    the figure ``figure`` of :mod:`planner.viz.plots`, or a file that ``command`` writes."""

    name: str
    problem: str
    params: tuple[str, ...] = ()
    time: float | None = None
    figure: str | None = None
    command: Callable[[Path, Path], Path] | None = None  # (result, work dir) -> the image it wrote
    suffix: str = ".png"

    @property
    def target(self) -> Path:
        return DOCS / f"{self.name}{self.suffix}"


def _planner(*args: str) -> None:
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    print("$ planner " + " ".join(args), flush=True)
    subprocess.run([sys.executable, "-m", "planner.cli", *args], cwd=ROOT, env=env, check=True)


def _paper_tilt(result: Path, work: Path) -> Path:
    out = work / "paper_sim"
    _planner("simulate", str(result), "--controller", "pd", "--speed", "1.0,1.1,1.15", "--out", str(out))
    return out / "tilt.png"


def _step_animation(result: Path, work: Path) -> Path:
    out = work / "step.gif"
    _planner("view", str(result), "--video", str(out), "--fps", "10", "--size", "320x240")
    return out


def _sweep_heatmap(result: Path, work: Path) -> Path:
    out = work / "sweep-talos_sway"
    _planner(
        "sweep", "talos_sway", "--grid", "mu=0.3,0.6,0.9", "--grid", "cwc_scale=0.2:1.0:3",
        "-p", "knots=3", "--workers", "2", "--out", str(out),
    )  # fmt: skip
    _planner("sweep-plot", str(out), "--metric", "iterations", "--out", str(out / "plots"))
    return out / "plots" / "iterations_vs_mu_cwc_scale.png"


def _live_page(result: Path, work: Path) -> Path:
    out = work / "live.png"
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    script = ROOT / "scripts" / "live_screenshot.py"
    command = [sys.executable, str(script), "--problem", "talos_step", "-p", "knots=4", "--out", str(out)]
    subprocess.run(command, cwd=ROOT, env=env, check=True)
    return out


IMAGES: tuple[Image, ...] = (
    Image("viewer", "talos_step"),
    Image("plot_cwc", "talos_step", figure="plot_cwc"),
    Image("walk_viewer", "talos_walk"),
    Image("walk_footsteps", "talos_walk", figure="plot_footsteps"),
    Image("viewer_stairs", "talos_stairs", time=2.1),
    Image("plot_stability", "talos_stairs", figure="plot_stability"),
    Image("viewer_hand", "talos_hand_support", time=2.2),
    Image("sim_tilt", "paper_single_support", command=_paper_tilt),
    Image("sweep", "", command=_sweep_heatmap),
    Image("live", "", command=_live_page),
    Image("step", "talos_step", command=_step_animation, suffix=".gif"),
)


def screenshot(result: Path, image: Path, at: float | None) -> None:
    """The static viewer page of ``result`` in headless chromium, ``at`` s into the motion."""
    from PIL import Image as PILImage

    import robots
    from planner import viz
    from planner.solution import Solution
    from planner.viz import browser

    solution = Solution.load(result)
    robot = robots.load(solution.robot)
    at = 0.5 * solution.duration if at is None else at
    with tempfile.TemporaryDirectory() as tmp:
        html = viz.write_html(solution, Path(tmp) / "view.html", robot)
        with browser.open_static_page(html, len(robot.visual_model.geometryObjects)) as page:
            PILImage.fromarray(page.frame(at)).save(image, optimize=True)


def figure(result: Path, image: Path, name: str) -> None:
    from planner.solution import Solution
    from planner.viz import plots

    plots.save_figure(getattr(plots, name)(Solution.load(result)), image)


def checked(paths: list[Path]) -> int:
    """Print each image's size; 1 when one is over MAX_BYTES."""
    status = 0
    for path in paths:
        size = path.stat().st_size
        print(f"{path.relative_to(ROOT)}: {size / 1e3:.0f} kB")
        limit = MAX_ANIMATION_BYTES if path.suffix == ".gif" else MAX_BYTES
        if size > limit:
            print(f"make_docs_images: {path.name} is over {limit / 1e3:.0f} kB", file=sys.stderr)
            status = 1
    return status


def make_all(names: list[str] | None, work: Path) -> int:
    chosen = [image for image in IMAGES if names is None or image.name in names]
    unknown = sorted(set(names or ()) - {image.name for image in IMAGES})
    if unknown:
        print(f"make_docs_images: unknown image(s) {', '.join(unknown)}", file=sys.stderr)
        return 2
    work.mkdir(parents=True, exist_ok=True)
    solved: dict[tuple[str, tuple[str, ...]], Path] = {}
    written = []
    for image in chosen:
        result = work / "none.npz"
        if image.problem:
            key = (image.problem, image.params)
            if key not in solved:
                solved[key] = work / f"{image.problem}.npz"
                params = [arg for p in image.params for arg in ("-p", p)]
                _planner("solve", image.problem, *params, "-q", "--out", str(solved[key]))
            result = solved[key]
        target = image.target
        if image.command is not None:
            shutil.copyfile(image.command(result, work), target)
        elif image.figure is not None:
            figure(result, target, image.figure)
        else:
            screenshot(result, target, image.time)
        written.append(target)
    return checked(written)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("result", nargs="?", default=ROOT / "results" / "talos_step.npz")
    parser.add_argument("--time", type=float, help="seconds into the motion (default: middle)")
    parser.add_argument("--viewer", metavar="NAME", help="write only the viewer image, as docs/NAME.png")
    parser.add_argument("--all", action="store_true", help="every image of the docs, each from its own solve")
    parser.add_argument("--only", metavar="NAMES", help="with --all: these images only (comma-separated)")
    parser.add_argument("--work", type=Path, default=ROOT / "results" / "docs-images",
                        help="with --all: where the solves go")  # fmt: skip
    parser.add_argument("--list", action="store_true", help="print the recipe of --all and exit")
    args = parser.parse_args()
    sys.path.insert(0, str(ROOT))

    if args.list:
        for image in IMAGES:
            viewer = f"viewer at {image.time or 'middle'}"
            how = image.command.__name__ if image.command else image.figure or viewer
            target = image.target.relative_to(ROOT)
            print(f"{target}: {image.problem or '-'} {' '.join(image.params)} -> {how}")
        return 0
    if args.all:
        return make_all(args.only.split(",") if args.only else None, args.work)

    from planner.solution import Solution

    try:
        Solution.load(args.result)
    except (FileNotFoundError, ValueError) as exc:
        print(f"make_docs_images: {exc} (run scripts/demo --no-view first)", file=sys.stderr)
        return 2
    DOCS.mkdir(exist_ok=True)
    images = [DOCS / f"{args.viewer or 'viewer'}.png"]
    if args.viewer is None:
        images.append(DOCS / "plot_cwc.png")
        figure(Path(args.result), images[1], "plot_cwc")
    screenshot(Path(args.result), images[0], args.time)
    return checked(images)


if __name__ == "__main__":
    sys.exit(main())
