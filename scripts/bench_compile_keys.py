"""The compiled blocks catalogue problems need: each block's cache key (:func:`planner.codegen.key`).

Transcribes each problem (nothing is solved or compiled) and prints, per problem, its blocks'
keys (short), then how many distinct keys the problems need in all and per structure
(robot, dynamics, scheme, contact model, contacts): a key shared by two problems is one compile for both.

    .venv/bin/python scripts/bench_compile_keys.py [CASE ...]

A case is a catalogue name with ``,``-separated parameters, e.g. ``step,mu=0.6``
(default: :data:`CASES`).
"""

from __future__ import annotations

import argparse
import time
from collections import defaultdict

import problems
from planner import codegen
from planner.arguments import parse_params
from planner.nlp import NLP

CASES = (
    *problems.NAMES,
    "step,mu=0.6",
    "step,cwc_scale=0.8",
    "step,step=0.25",
    "step,shift=0.9",
    "walk,steps=4",
    "sway,mu=0.6,cwc_scale=0.8",
)
"""The catalogue (on Talos), then problems of the same structure as some of it with other
numbers (friction, cone scale, targets, durations)."""


def parse(case: str) -> tuple[str, dict]:
    """``name,key=value,...`` as (name, parameters), the values as ``planner solve -p`` reads them."""
    name, *pairs = case.split(",")
    return name, parse_params(pairs)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("cases", nargs="*", default=list(CASES))
    args = parser.parse_args()
    everything: dict[str, set[str]] = defaultdict(set)  # key -> cases
    per_structure: dict[tuple, set[str]] = defaultdict(set)
    print(f"{'case':24s} {'build s':>7s}  blocks: name key")
    for case in args.cases:
        name, params = parse(case)
        start = time.perf_counter()
        problem = problems.build(name, **params)
        nlp = NLP(problem)
        elapsed = time.perf_counter() - start
        model = (problem.dynamics, str(problem.scheme), problem.contact_model)
        structure = (problem.robot.name, *model, "+".join(nlp.contacts))
        keys = []
        for block in nlp.block_nlp.blocks:
            k = codegen.key(block.function)
            everything[k].add(case)
            per_structure[structure].add(k)
            keys.append(f"{block.function.name()} {k[:8]}")
        print(f"{case:24s} {elapsed:7.1f}  " + ", ".join(keys), flush=True)
    print(f"\ndistinct keys: {len(everything)} over {len(args.cases)} cases")
    for structure, keys in per_structure.items():
        print(f"  {' / '.join(structure)}: {len(keys)} keys")
    shared = sum(len(cases) > 1 for cases in everything.values())
    print(f"keys shared by two cases or more: {shared}")


if __name__ == "__main__":
    main()
