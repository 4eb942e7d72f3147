"""Problems of the same structure build the same block functions: one compiled block for all.

Their numbers (friction, cone scale, targets, durations, weights) are block parameters
(:class:`planner.assembly.Constants`), so the cache keys (:func:`planner.codegen.key`) of two
such problems coincide, and the rows of the shared function given one problem's parameters are
that problem's rows (checked here against the cone's own face matrix).
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

import problems
from planner import codegen
from planner.assembly import Constants
from planner.nlp import NLP


def _keys(nlp: NLP) -> list[str]:
    return [codegen.key(block.function) for block in nlp.block_nlp.blocks]


@pytest.fixture(scope="module")
def steps() -> dict[str, NLP]:
    cases = {
        "default": {},
        "other constants": {"mu": 0.6, "cwc_scale": 0.8, "step": 0.25, "shift": 0.9, "clearance": 0.07},
    }
    return {name: NLP(problems.build("step", knots=2, **params)) for name, params in cases.items()}


def test_problems_differing_in_numbers_share_every_block(steps: dict[str, NLP]) -> None:
    a, b = steps.values()
    assert _keys(a) == _keys(b)
    assert not np.array_equal(a.block_nlp.blocks[0].params, b.block_nlp.blocks[0].params)


def test_keyframes_targeting_the_same_axes_share_one_function() -> None:
    nlp = NLP(problems.build("walk", knots=2, steps=3))
    blocks = zip(nlp.block_nlp.blocks, _keys(nlp), strict=True)
    keyframes = [k for b, k in blocks if b.function.name() == "keyframe"]
    assert len(keyframes) > len(set(keyframes)) >= 1


def test_a_problem_of_another_structure_gets_other_blocks(steps: dict[str, NLP]) -> None:
    other = NLP(problems.build("step", knots=2, contact_model="corner_forces"))
    assert _keys(other)[0] != _keys(steps["default"])[0]


def test_the_shared_point_block_gives_each_problem_its_own_cone_rows(steps: dict[str, NLP]) -> None:
    rng = np.random.default_rng(0)
    for nlp in steps.values():
        block = nlp.block_nlp.blocks[0]
        k = 1  # both feet on the ground, loaded
        z = rng.normal(size=block.index.shape[1])
        g, _ = block.function(z, block.params[k])
        m = nlp.point_function.size1_out(0) + nlp.point_function.size1_out(1)
        for i, c in enumerate(nlp.contacts):
            wrench = z[nlp.slices[c]]
            expected = nlp.cones[c].face_matrix() @ wrench
            rows = np.array(g).ravel()[m + 16 * i : m + 16 * (i + 1)]
            np.testing.assert_allclose(rows, expected, atol=1e-14)


def test_constants_keep_the_zero_pattern_and_record_the_values() -> None:
    constants = Constants()
    matrix = np.array([[1.0, 0.0, -0.8], [0.0, 2.0, 3.0]])
    sparse, dense = constants.sparse(matrix), constants.dense([0.0, 1.5])
    assert sparse.nnz() == 4 and dense.nnz() == 2
    assert constants.sparse(0.0).nnz() == 0  # a zero weight is no term at all
    fn = ca.Function("f", [constants.symbol], [sparse, dense])
    values = fn(constants.values)
    np.testing.assert_array_equal(np.array(values[0]), matrix)
    np.testing.assert_array_equal(np.array(values[1]).ravel(), [0.0, 1.5])


_FAKE_GCC = """#!/bin/sh
# records the C file of each compile, compiles nothing (the block is then marked failed)
if [ "$1" = "-dumpfullversion" ]; then echo 99.0; exit 0; fi
for a in "$@"; do case "$a" in *.c) basename "$a" .c >> "$GCC_CALLS" ;; esac; done
exit 1
"""


def test_a_sweep_over_mu_and_cwc_scale_compiles_one_set_of_blocks(tmp_path) -> None:
    """24 cases (4 friction coefficients x 6 cone scales) of one structure: every block the
    sweep queues for compiling, and every block gcc is run on, is one of a single case's (a
    stand-in gcc on PATH records the block of each call and fails, so that a block is marked
    failed, not compiled again; a compile stopped with the case that started it is retried by
    the next case's compiler, hence calls may repeat a block)."""
    import json
    import os
    import subprocess
    import sys
    from pathlib import Path

    bin_dir, calls, cache = tmp_path / "bin", tmp_path / "gcc_calls", tmp_path / "cache"
    bin_dir.mkdir()
    (bin_dir / "gcc").write_text(_FAKE_GCC)
    (bin_dir / "gcc").chmod(0o755)
    env = {**os.environ, "PATH": f"{bin_dir}:{os.environ['PATH']}", "GCC_CALLS": str(calls),
           "XDG_CACHE_HOME": str(cache), "PLANNER_COMPILE": "1", "PLANNER_COMPILE_IDLE": "0",
           "PLANNER_COMPILE_WAIT": "600"}  # fmt: skip
    command = [sys.executable, "-m", "planner.cli", "sweep", "step",
               "--grid", "mu=0.5,0.6,0.7,0.8", "--grid", "cwc_scale=0.7:0.95:6", "-p", "knots=2",
               "--ipopt", "max_iter=1", "--workers", "2", "--out", str(tmp_path / "sweep")]  # fmt: skip
    root = Path(__file__).resolve().parents[1]  # this source tree's planner
    done = subprocess.run(command, env=env, capture_output=True, text=True, timeout=900, cwd=root)
    assert "24 cases" in done.stdout + done.stderr, done.stdout + done.stderr
    keys = (  # in a fresh process, as the sweep's cases: nothing this process changed counts
        "import json, problems; from planner import codegen; from planner.nlp import NLP; "
        "nlp = NLP(problems.build('step', knots=2, mu=0.65, cwc_scale=0.75)); "
        "print(json.dumps([codegen.key(b.function) for b in nlp.block_nlp.blocks]))"
    )
    listed = subprocess.run([sys.executable, "-c", keys], env=env, cwd=root, capture_output=True, text=True,
                            check=True, timeout=600)  # fmt: skip
    one_case = set(json.loads(listed.stdout.splitlines()[-1]))
    directory = cache / "cwc-planner" / "codegen"
    queued = {p.stem for p in directory.iterdir() if p.suffix in (".casadi", ".failed", ".so")}
    assert queued, "nothing was queued: the sweep's cases did not reach the compiler"
    assert queued <= one_case, f"{len(queued - one_case)} block(s) of the sweep are not one case's"
    compiled = set(calls.read_text().split()) if calls.exists() else set()
    assert compiled <= one_case, f"gcc ran on {len(compiled - one_case)} block(s) no case has"
