"""``Solution.cwc_margins`` against the contact wrench cone written out in closed form (Caron et
al. 2015: friction, CoP and yaw-torque bounds of a rectangular sole), over the points the
contact carries load (active there and at both neighbours), in the planning cone."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from conftest import synthetic_solution

import robots
from planner.constants import GRAVITY
from planner.solution import Solution

ROBOT = robots.load("talos")
WEIGHT = ROBOT.mass * GRAVITY


def closed_form(spec: dict, w: np.ndarray, normalized: bool) -> float:
    """Smallest slack of the cone's bounds over the wrenches ``w`` (K, 6); ``normalized``: each
    slack over what the normal force buys of it (1 at the centre line, 0 on the boundary)."""
    X, Y, mu = spec["half_length"], spec["half_width"], spec["mu"]
    if spec.get("friction") == "inscribed":
        mu /= math.sqrt(2.0)
    fx, fy, fz, tx, ty, tz = w.T
    tz_min = -mu * (X + Y) * fz + np.abs(Y * fx - mu * tx) + np.abs(X * fy - mu * ty)
    tz_max = mu * (X + Y) * fz - np.abs(Y * fx + mu * tx) - np.abs(X * fy + mu * ty)
    bounds = [
        (mu * fz - np.abs(fx), mu * fz),
        (mu * fz - np.abs(fy), mu * fz),
        (X * fz - np.abs(ty), X * fz),
        (Y * fz - np.abs(tx), Y * fz),
        (tz - tz_min, mu * (X + Y) * fz),
        (tz_max - tz, mu * (X + Y) * fz),
    ]
    return float(min(np.min(slack / scale if normalized else slack) for slack, scale in bounds))


def expected(solution: Solution, normalized: bool, min_force: float) -> dict[str, float]:
    out = {}
    for contact, spec in solution.cones.items():
        on = solution.active[contact]
        loaded = on & np.r_[True, on[:-1]] & np.r_[on[1:], True]
        w = solution.wrenches[contact]
        w = w[loaded & (w[:, 2] >= min_force)]
        if len(w):
            out[contact] = closed_form(spec, w, normalized)
    return out


@pytest.fixture(scope="module")
def solution() -> Solution:
    return synthetic_solution(ROBOT, 41, 2.0)


@pytest.mark.parametrize("normalized", [False, True])
@pytest.mark.parametrize("share", [0.0, 0.3, 0.7, 1.5])
def test_margins_are_the_closed_form_cone_over_the_loaded_points(solution, normalized, share):
    """0.3 of the weight keeps both feet (each carries half in double support), 0.7 only the
    left one (alone in single support), 1.5 none."""
    margins = solution.cwc_margins(normalized=normalized, min_force=share * WEIGHT)
    want = expected(solution, normalized, share * WEIGHT)
    assert list(margins) == list(want) == {0.0: ["left_foot", "right_foot"], 0.3: ["left_foot", "right_foot"],
                                            0.7: ["left_foot"], 1.5: []}[share]  # fmt: skip
    for contact, margin in want.items():
        assert margins[contact] == pytest.approx(margin, rel=1e-9, abs=1e-9)


def test_a_wrench_outside_the_cone_has_a_negative_margin(solution):
    wrenches = {c: w.copy() for c, w in solution.wrenches.items()}
    wrenches["left_foot"][5, 0] = 0.6 * wrenches["left_foot"][5, 2]  # fx beyond mu fz = 0.4 fz
    lift_off = solution.phase_knots[1]  # the right foot is active there, not at the next knot
    assert solution.active["right_foot"][lift_off] and not solution.active["right_foot"][lift_off + 1]
    wrenches["right_foot"][lift_off, 0] = wrenches["right_foot"][lift_off, 2]  # not loaded: not counted
    slipping = dataclasses.replace(solution, wrenches=wrenches)
    for normalized in (False, True):
        margins = slipping.cwc_margins(normalized=normalized)
        want = expected(slipping, normalized, 0.0)
        assert margins["left_foot"] == pytest.approx(want["left_foot"], rel=1e-9) and margins["left_foot"] < 0
    assert slipping.cwc_margins(normalized=True)["left_foot"] == pytest.approx(1 - 0.6 / 0.4)
    assert slipping.cwc_margins()["right_foot"] == solution.cwc_margins()["right_foot"]


def test_a_contact_without_a_planning_cone_is_left_out(solution):
    partial = dataclasses.replace(solution, cones={"right_foot": solution.cones["right_foot"]})
    assert list(partial.cwc_margins()) == ["right_foot"]
