#!/usr/bin/env python
"""Rewrite the command outputs that README.md and docs/*.md print.

    .venv/bin/python scripts/make_docs_outputs.py [--check]

A printed output sits between two HTML comments that name its command:

    <!-- output: planner robots -->
    ```text
    $ planner robots
    ...
    ```
    <!-- /output -->

Each such block is replaced by the command's output now (``planner`` runs as
``python -m planner.cli`` of this checkout). ``--check`` rewrites nothing and exits 1 naming
the stale blocks (``tests/test_docs.py`` does the same). Keep these commands quick: listings,
not solves; a solve's figures belong to ``docs/benchmarks.md`` with the command that measured them.
"""

from __future__ import annotations

import argparse
import os
import re
import shlex
import subprocess
import sys
from collections.abc import Iterable
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
BLOCK = re.compile(r"(<!-- output: (?P<command>.+?) -->\n)(?P<body>.*?)(<!-- /output -->)", re.DOTALL)


def pages() -> list[Path]:
    return [ROOT / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def run(command: str) -> str:
    """The output block of ``command``: a ``text`` fence with the prompt line and what it prints."""
    argv = shlex.split(command)
    if argv[0] == "planner":
        argv = [sys.executable, "-m", "planner.cli", *argv[1:]]
    env = dict(os.environ, PYTHONPATH=str(ROOT), OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1")
    done = subprocess.run(argv, cwd=ROOT, env=env, capture_output=True, text=True, timeout=300, check=True)
    return f"```text\n$ {command}\n{done.stdout.rstrip()}\n```\n"


def rewrite(text: str) -> tuple[str, list[str]]:
    """``text`` with every output block regenerated, and the commands whose block changed."""
    changed: list[str] = []

    def replace(match: re.Match[str]) -> str:
        body = run(match["command"])
        if body != match["body"]:
            changed.append(match["command"])
        return match.group(1) + body + match.group(4)

    return BLOCK.sub(replace, text), changed


def stale(paths: Iterable[Path]) -> list[tuple[str, str]]:
    """``(page, command)`` of every output block that differs from its command's output now."""
    return [
        (str(path.relative_to(ROOT)), command)
        for path in paths
        for command in rewrite(path.read_text(encoding="utf-8"))[1]
    ]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--check", action="store_true", help="only report stale blocks (exit 1)")
    args = parser.parse_args()
    if args.check:
        found = stale(pages())
        for page, command in found:
            print(f"{page}: the output of `{command}` is stale")
        return 1 if found else 0
    sys.path.insert(0, str(ROOT))
    from planner.files import atomic_write

    for path in pages():
        text, changed = rewrite(path.read_text(encoding="utf-8"))
        if changed:
            atomic_write(path, text.encode("utf-8"))
            for command in changed:
                print(f"{path.relative_to(ROOT)}: rewrote the output of `{command}`")
    return 0


if __name__ == "__main__":
    sys.exit(main())
