"""``scripts/demo``, the README's main job, run as a user would (its own copy of the scripts,
this checkout's .venv, an empty cache): it solves, compiles the step's derivative blocks in the
foreground, plots, and leaves no process running once it returns."""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import uuid
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


def _with_marker(marker: str) -> list[int]:
    """Live processes whose environment holds ``marker`` (inherited by everything the demo
    starts, even a process that left its session)."""
    found = []
    for environ in Path("/proc").glob("[0-9]*/environ"):
        try:
            if marker.encode() in environ.read_bytes():
                state = (environ.parent / "stat").read_text().rsplit(")", 1)[1].split()[0]
                if state != "Z":
                    found.append(int(environ.parent.name))
        except OSError:
            continue
    return found


@pytest.mark.timeout(1800)
def test_the_demo_leaves_no_process_running(tmp_path: Path) -> None:
    if not (ROOT / ".venv" / "bin" / "planner").exists():
        if os.environ.get("CI") == "true":
            pytest.fail(".venv is missing: scripts/test creates it")
        pytest.skip("no .venv in this checkout (scripts/test creates it)")
    want = hashlib.sha256((ROOT / "pyproject.toml").read_bytes()).hexdigest()
    stamps = [ROOT / ".venv" / f".cwc-planner-installed-{extras}" for extras in ("all", "runtime")]
    if not any(stamp.exists() and stamp.read_text().strip() == want for stamp in stamps):
        # the demo would install into the shared .venv from its copy: never from a test
        pytest.fail(".venv is not installed for this pyproject.toml: run scripts/test first")
    home = tmp_path / "demo"
    (home / "scripts").mkdir(parents=True)
    for name in ("demo", "_venv.sh"):
        shutil.copy2(ROOT / "scripts" / name, home / "scripts" / name)
    shutil.copy2(ROOT / "pyproject.toml", home / "pyproject.toml")  # the .venv's stamp: no install
    (home / ".venv").symlink_to(ROOT / ".venv")
    marker = f"CWC_DEMO_TEST={uuid.uuid4().hex}"
    env = {**os.environ, "XDG_CACHE_HOME": str(tmp_path / "cache"), "CWC_DEMO_TEST": marker.split("=")[1]}
    env.pop("PLANNER_COMPILE", None)  # compiling on, as for a user
    done = subprocess.run([str(home / "scripts" / "demo"), "--no-view", "-p", "knots=2"], cwd=home, env=env,
                          capture_output=True, text=True, timeout=1700)  # fmt: skip
    out = done.stdout + done.stderr
    assert done.returncode == 0, out
    assert (home / "results" / "step.npz").exists() and list((home / "results" / "plots").glob("*.png")), out
    assert "planner cache warm:" in out and " block(s) compiled" in out, out
    assert not _with_marker(marker), f"left running after scripts/demo: {_with_marker(marker)}"
    libraries = list((tmp_path / "cache" / "cwc-planner" / "codegen").glob("*.so"))
    assert libraries, "scripts/demo compiled nothing"
