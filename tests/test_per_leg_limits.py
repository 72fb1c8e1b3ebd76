"""Limits per leg and per bound: each is checked against its own size, never against the
largest limit of another leg, in the NLP's row scaling and in the fine-grid verification;
a leg (or one side of a torque range) may be left open with ``null`` or ``.inf``.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml

from capaman_nlp import ProblemError, load_problem, problem_from_dict, solve
from capaman_nlp.model.sampling import energy
from capaman_nlp.planning.verify import LIMIT_REL, verify
from capaman_nlp.reports.output import dump_json
from capaman_nlp.transcription.scaling import leg_scales, scales

PROBLEMS = Path(__file__).resolve().parents[1] / "problems"
INSIDE = 1e-4  # a bound this much (relative) inside the plan's own extreme


@pytest.fixture(scope="module")
def plan(proto):
    """The prototype's optimum from the initial trajectory (torque limits +-5 N m)."""
    sol = solve(proto, "complete", start="initial")
    assert sol.ok
    return sol


def _violated(sol, problem) -> list[str]:
    e = energy(problem, sol.model, sol.control_points, sol.travel_time, problem.objective.energy)
    return verify(problem, sol.model, sol.control_points, sol.travel_time, e).violated


@pytest.mark.parametrize("huge", [1e12, None])
def test_a_tight_torque_leg_beside_huge_or_open_ones_is_flagged(plan, proto, huge):
    peak = float(np.abs(plan.sample().tau[1]).max())
    lim = peak * (1 - INSIDE)
    other = None if huge is None else [-huge, huge]
    assert _violated(plan, proto.replace({"limits.torque": [other, [-lim, lim], other]})) == [
        "torque"
    ]
    lim = peak * (1 + INSIDE)
    assert _violated(plan, proto.replace({"limits.torque": [other, [-lim, lim], other]})) == []


def test_each_bound_of_a_leg_has_its_own_tolerance(plan, proto):
    """Leg 3 pulls down to about -0.19 N m: its lower bound is checked against its own size
    while its upper bound is 1e12.
    """
    low = float(plan.sample().tau[2].min())
    assert low < -0.1
    tq = [[-5, 5], [-5, 5], [low * (1 - INSIDE), 1e12]]
    assert _violated(plan, proto.replace({"limits.torque": tq})) == ["torque"]


@pytest.mark.parametrize(
    "kind, check, attr",
    [("velocity", "velocity", "dalpha"), ("acceleration", "acceleration", "ddalpha")],
)
def test_a_tight_kinematic_leg_beside_huge_ones_is_flagged(plan, proto, kind, check, attr):
    peak = float(np.abs(getattr(plan.sample(), attr)[1]).max())
    tight = {f"limits.{kind}": [1e9, peak * (1 - INSIDE), 1e9]}
    assert _violated(plan, proto.replace(tight)) == [check]
    loose = {f"limits.{kind}": [None, peak * (1 + INSIDE), float("inf")]}
    assert _violated(plan, proto.replace(loose)) == []


def test_a_jerk_limit_of_1e_9_on_one_leg_is_reported_violated(plan, proto):
    assert _violated(plan, proto.replace({"limits.jerk": [1e9, 1e-9, 1e9]})) == ["jerk_limit"]


def test_the_solver_keeps_a_tight_velocity_leg_beside_huge_ones(proto):
    """Scaled by the largest limit (1e6), leg 2's bound of 1.3 rad/s was 1.3e-6 in IPOPT's
    rows and the plan passed it (1.5145 rad/s); scaled per leg, the plan holds it.
    """
    free = solve(proto, "complete", start="initial")
    assert float(np.abs(free.sample().dalpha[1]).max()) > 1.3  # the limit binds
    sol = solve(proto.replace({"limits.velocity": [1e6, 1.3, 1e6]}), "complete", start="initial")
    assert sol.ok, (sol.status, sol.verification.violated)
    assert float(np.abs(sol.sample().dalpha[1]).max()) <= 1.3 * (1 + LIMIT_REL)


def test_leg_scales_take_each_legs_own_bound():
    inf = np.inf
    tq = np.array([[-1e12, 1e12], [-0.6, 0.6], [-inf, inf]])
    assert leg_scales(tq, 7.0) == pytest.approx([1e12, 0.6, 1e12])
    assert leg_scales(np.array([[0.0, 5.0], [-0.6, 1e12], [-2.0, 2.0]]), 7.0) == pytest.approx(
        [5.0, 0.6, 2.0]
    )
    assert leg_scales(np.full((3, 2), inf) * [-1, 1], 7.0) == pytest.approx([7.0] * 3)
    assert leg_scales(np.array([inf, 1.5, inf]), 1.0) == pytest.approx([1.5] * 3)


def test_the_nlp_rows_of_a_tight_leg_are_scaled_by_that_leg(proto):
    s = scales(
        proto.replace(
            {
                "limits.torque": [[-1e12, 1e12], [-0.6, 0.6], None],
                "limits.velocity": [1e6, 1.5, None],
            }
        )
    )
    assert s["torque"] == pytest.approx([1e12, 0.6, 1e12])
    assert s["velocity"] == pytest.approx([1e6, 1.5, 1e6])


def test_open_legs_in_a_problem_file(tmp_path, proto):
    text = tmp_path / "p.yaml"
    data = proto.to_dict()
    body = yaml.safe_dump({k: v for k, v in data.items() if k != "limits"}, sort_keys=False)
    body += (
        "limits:\n  alpha_deg: [[60, 90], [50, 120], [80, 100]]\n  time: [0.1, 0.5]\n"
        "  torque: [null, [-0.6, 0.6], [-.inf, 2.0]]\n  velocity: [.inf, 1.5, null]\n"
    )
    text.write_text(body)
    p = load_problem(text)
    assert p.kinematic_limits("velocity").tolist() == [np.inf, 1.5, np.inf]
    assert p.torque_limits.tolist() == [[-np.inf, np.inf], [-0.6, 0.6], [-np.inf, 2.0]]
    # solution.json writes infinities as null; they read back as the same open limits
    back = problem_from_dict(json.loads(dump_json(p.to_dict())))
    assert back.torque_limits.tolist() == p.torque_limits.tolist()
    assert back.kinematic_limits("velocity").tolist() == p.kinematic_limits("velocity").tolist()


@pytest.mark.parametrize(
    "key, value",
    [
        ("limits.torque", [[np.inf, 1.0], [-1, 1], [-1, 1]]),
        ("limits.torque", [[-1.0, -np.inf], [-1, 1], [-1, 1]]),
        ("limits.velocity", [-np.inf, 1.0, 1.0]),
        ("limits.velocity", [0.0, 1.0, 1.0]),
    ],
)
def test_an_infinity_on_the_wrong_side_is_refused(proto, key, value):
    with pytest.raises(ProblemError) as err:
        proto.replace({key: value})
    assert err.value.key.startswith(key)


def test_a_tight_current_leg_beside_huge_ones_is_flagged():
    motors = load_problem(PROBLEMS / "capaman_prototype_motors.yaml")
    sol = solve(motors, "complete", start="initial")
    peak = float(np.abs(sol.sample().motor["current"][1]).max())
    tight = motors.replace({"actuators.limits.current": [1e6, peak * (1 - INSIDE), None]})
    assert _violated(sol, tight) == ["current"]
    loose = motors.replace({"actuators.limits.current": [1e6, peak * (1 + INSIDE), None]})
    assert _violated(sol, loose) == []
