"""docs/live.png: the live page in headless chromium after a cold solve, a warm re-solve with a
moved keyframe, and both overlaid as ghosts.

    OMP_NUM_THREADS=1 python scripts/live_screenshot.py --problem talos_step -p knots=4 --out docs/live.png
"""

from __future__ import annotations

import argparse
import io
import os
import re
import select
import subprocess
import sys
import time

from PIL import Image
from playwright.sync_api import sync_playwright

from planner.viz import browser

SOLVE_TIMEOUT_MS = 600e3
GHOSTS_SHOWN = """() => {
  let n = 0;
  viewer.scene_tree.find(["meshcat", "compare", "1"]).object.traverse((o) => { if (o.isMesh) n++; });
  return n > 0;
}"""
LAST_FIXED_AXIS = (  # the id of the last keyframe field with a value (a fixed axis)
    "() => [...document.querySelectorAll('[data-kind=keyframe]')].filter((i) => i.value).pop().id"
)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--problem", default="talos_step")
    parser.add_argument("-p", "--param", action="append", default=[])
    parser.add_argument("--out", default="docs/live.png")
    parser.add_argument("--width", type=int, default=1000, help="width of the written image, px")
    args = parser.parse_args()
    command = [sys.executable, "-m", "planner.cli", "live", args.problem, "--heartbeat", "120"]
    command += [flag for p in args.param for flag in ("-p", p)]
    cli = subprocess.Popen(command, stdout=subprocess.PIPE, env=dict(os.environ, OMP_NUM_THREADS="1"))
    try:
        out = b""
        while not (found := re.search(rb"open (http://\S+)", out)):
            select.select([cli.stdout], [], [], 1.0)
            out += os.read(cli.stdout.fileno(), 4096)
        with sync_playwright() as playwright:
            chromium = playwright.chromium.launch(
                executable_path=str(browser.CHROMIUM), headless=True, args=list(browser.CHROMIUM_ARGS)
            )
            page = chromium.new_page(viewport={"width": 1400, "height": 1000})
            page.set_default_timeout(SOLVE_TIMEOUT_MS)  # the page waits while the iframe parses meshes
            page.goto(found.group(1).decode())
            page.wait_for_selector("#solve")
            done = "(n) => document.querySelectorAll('#history tr.solved').length >= n"
            page.click("#solve")
            page.wait_for_function(done, arg=1, timeout=SOLVE_TIMEOUT_MS)
            field = page.locator("#" + page.evaluate(LAST_FIXED_AXIS))
            field.fill(repr(float(field.input_value()) + 0.03))  # 3 cm further
            page.click("#solve")
            page.wait_for_function(done, arg=2, timeout=SOLVE_TIMEOUT_MS)
            for entry in (1, 2):
                page.click(f"#history tr[data-id='{entry}'] input.ghost")
                time.sleep(1.0)
            viewer = next(f for f in page.frames if f != page.main_frame and "/static/" in f.url)
            viewer.wait_for_function(GHOSTS_SHOWN, timeout=SOLVE_TIMEOUT_MS)
            time.sleep(5.0)  # the last ghost's meshes
            png = page.screenshot()
            chromium.close()
        image = Image.open(io.BytesIO(png))
        image = image.resize((args.width, round(image.height * args.width / image.width)), Image.LANCZOS)
        image.save(args.out, optimize=True)
        print(f"wrote {args.out}")
    finally:
        cli.terminate()
        cli.wait()


if __name__ == "__main__":
    main()
