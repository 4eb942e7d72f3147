#!/usr/bin/env python
"""Write the README's images from a result: docs/viewer.png and docs/plot_cwc.png.

    .venv/bin/python scripts/make_docs_images.py [RESULT.npz] [--time T] [--viewer NAME]

RESULT defaults to results/talos_step.npz (written by ``scripts/demo --no-view``).
The viewer image is a screenshot of the static HTML page in headless chromium at
T seconds into the motion (default: the middle); the plot is the CWC figure. With
``--viewer NAME`` only the viewer image is written, as docs/NAME.png (e.g. ``viewer_hand``
from ``planner solve talos_hand_support --out results/hand.npz``, ``--time 2.2``).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs"
MAX_BYTES = 300_000


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("result", nargs="?", default=ROOT / "results" / "talos_step.npz")
    parser.add_argument("--time", type=float, help="seconds into the motion (default: middle)")
    parser.add_argument("--viewer", metavar="NAME", help="write only the viewer image, as docs/NAME.png")
    args = parser.parse_args()

    from PIL import Image

    import robots
    from planner import viz
    from planner.solution import Solution
    from planner.viz import browser, plots

    try:
        solution = Solution.load(args.result)
    except (FileNotFoundError, ValueError) as exc:
        print(f"make_docs_images: {exc} (run scripts/demo --no-view first)", file=sys.stderr)
        return 2
    robot = robots.load(solution.robot)
    DOCS.mkdir(exist_ok=True)
    images = [DOCS / f"{args.viewer or 'viewer'}.png"]
    if args.viewer is None:
        images.append(DOCS / "plot_cwc.png")
        plots.save_figure(plots.plot_cwc(solution), images[1])
    at = 0.5 * solution.duration if args.time is None else args.time
    with tempfile.TemporaryDirectory() as tmp:
        html = viz.write_html(solution, Path(tmp) / "view.html", robot)
        with browser.open_static_page(html, len(robot.visual_model.geometryObjects)) as page:
            Image.fromarray(page.frame(at)).save(images[0], optimize=True)
    for path in images:
        size = path.stat().st_size
        print(f"{path.relative_to(ROOT)}: {size / 1e3:.0f} kB")
        if size > MAX_BYTES:
            print(f"make_docs_images: {path.name} is over {MAX_BYTES / 1e3:.0f} kB", file=sys.stderr)
            return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
