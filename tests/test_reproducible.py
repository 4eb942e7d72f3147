"""The same inputs give the same plan and the same MuJoCo replay, bit for bit: in fresh
processes with different ``PYTHONHASHSEED`` (and heaps laid out differently), with the BLAS and
OpenMP thread counts left as a user has them, and twice in one process; and the controller's QP
solver gives one answer to one QP wherever its buffers lie.

Each process solves ``planner solve step -p knots=3`` through the CLI (interpreted derivatives,
``PLANNER_COMPILE=0``: compiled and interpreted derivatives agree only to rounding, so the mode is
pinned), loads the result file and replays it twice under the QP controller
(:func:`planner.sim.simulate.simulate`); every array of the result file and of both replays'
recordings is written to an ``.npz`` and compared byte for byte.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import robots
from planner.sim.mjcf import build_model
from planner.sim.qp_controller import WholeBodyQP, proxqp
from planner.sim.reference import static_reference

ROOT = Path(__file__).resolve().parents[1]

# argv: result file, replay file, number of 1 kB blocks to hold before anything is built (a heap
# laid out otherwise, as it is in a process that did other things first)
SCRIPT = """
import dataclasses, sys
import numpy as np
blocks = [bytearray(1000) for _ in range(int(sys.argv[3]))]
from planner.cli import main
from planner.solution import Solution
from planner.sim.simulate import simulate
assert main(["solve", "step", "-p", "knots=3", "-q", "--out", sys.argv[1]]) == 0
solution = Solution.load(sys.argv[1])
arrays = {}
for run in range(2):
    recording = simulate(solution, [1.0])[0].recording
    for field in dataclasses.fields(recording):
        value = getattr(recording, field.name)
        if isinstance(value, np.ndarray):
            arrays[f"{run}/{field.name}"] = value
        elif isinstance(value, dict):
            arrays.update({f"{run}/{field.name}/{k}": v for k, v in value.items()})
np.savez(sys.argv[2], **arrays)
"""

THREADS = ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS")


def _run(directory: Path, seed: int) -> tuple[dict[str, np.ndarray], dict[str, np.ndarray]]:
    """Plan and replays of one fresh process: the result file's arrays and metadata (its timings
    dropped), and the replays' arrays."""
    env = {k: v for k, v in os.environ.items() if k not in THREADS}
    env.update(PYTHONHASHSEED=str(seed), PLANNER_COMPILE="0")
    plan, replay = directory / f"plan_{seed}.npz", directory / f"replay_{seed}.npz"
    subprocess.run(
        [sys.executable, "-c", SCRIPT, str(plan), str(replay), str(seed)],
        cwd=ROOT, env=env, check=True, timeout=600, capture_output=True,
    )  # fmt: skip
    with np.load(plan) as archive:
        arrays = {k: archive[k] for k in archive.files if k != "meta"}
        meta = json.loads(archive["meta"].tobytes())
    meta["stats"] = {k: v for k, v in meta["stats"].items() if not k.endswith("_time")}
    arrays["meta"] = np.frombuffer(json.dumps(meta, sort_keys=True).encode(), np.uint8)
    with np.load(replay) as archive:
        return arrays, {k: archive[k] for k in archive.files}


def _differences(a: dict[str, np.ndarray], b: dict[str, np.ndarray]) -> list[str]:
    """Keys missing from one side or whose arrays are not bit-identical (NaN included)."""

    def same(x: np.ndarray, y: np.ndarray) -> bool:
        return x.dtype == y.dtype and x.shape == y.shape and x.tobytes() == y.tobytes()

    return sorted(k for k in a.keys() | b.keys() if k not in a or k not in b or not same(a[k], b[k]))


@pytest.mark.slow
def test_plan_and_replay_are_identical_across_processes_and_runs(tmp_path: Path) -> None:
    (plan_a, replay_a), (plan_b, replay_b) = _run(tmp_path, 1), _run(tmp_path, 2)
    assert _differences(plan_a, plan_b) == []
    assert len(replay_a["0/t"]) > 1000  # the motion was replayed (settling, step, hold)
    assert _differences(replay_a, replay_b) == []
    runs = [{k[2:]: v for k, v in replay_a.items() if k.startswith(f"{run}/")} for run in range(2)]
    assert _differences(*runs) == []


def test_qp_solution_does_not_depend_on_where_the_solver_allocates() -> None:
    """One QP of the controller (Talos on both soles, a random velocity) solved by 20 fresh
    solver objects, each kept alive and allocated after a block of another size: one answer.
    (ProxQP's primal-dual backend, its ``Automatic`` choice here, gives two.)"""
    robot = robots.load("talos")
    reference = static_reference(robot, robot.q0, ["left_foot", "right_foot"], 1.0)
    controller = WholeBodyQP(build_model(robot), reference)
    controller.problems = []
    controller.control(0.5, robot.q0, np.random.default_rng(0).normal(scale=0.1, size=robot.nv))
    _, *problem, _ = controller.problems[0]
    kept, answers = [], set()
    for k in range(20):
        kept.append(bytearray(1000 + 16 * k))
        qp = proxqp(len(problem[1]), len(problem[3]), len(problem[5]))
        qp.init(*problem)
        qp.solve()
        kept.append(qp)
        answers.add(qp.results.x.tobytes())
    assert len(answers) == 1
