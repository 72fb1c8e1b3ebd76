"""Infeasibility proven before any solve: a pose where the task rests that the limits
cannot hold (static torque, and with motors current, voltage, motor torque).
"""

from __future__ import annotations

import pytest

from capaman_nlp import load_problem, load_solution, save_solution, solve
from capaman_nlp.apps.inspect import overview
from capaman_nlp.planning.prechecks import holding_violations
from capaman_nlp.records import IpoptInfo, Status

HELD = {
    "limits.torque": [[-1e12, 1e12], [-0.6, 0.6], [-1e12, 1e12]]
}  # leg 2 holds the start at 0.675 N m


@pytest.fixture(scope="module")
def proto():
    return load_problem("capaman_prototype")


def test_the_paper_problems_can_hold_their_poses(proto):
    assert holding_violations(proto, "complete") == holding_violations(proto, "simplified") == []
    assert holding_violations(load_problem("pick_and_place"), "complete") == []


def test_a_torque_limit_below_the_holding_torque_is_infeasible_without_a_solve(proto, tmp_path):
    sol = solve(proto.replace(HELD), "complete", start="ga")
    assert sol.status is Status.INFEASIBLE and not isinstance(sol.solver, IpoptInfo)
    why = sol.solver.return_status
    assert (
        "leg 2" in why
        and "0.6752 N m" in why
        and "limits.torque.1 = [-0.6, 0.6]" in why
        and "start" in why
    )
    assert "leg 1" not in why and "leg 3" not in why
    back = load_solution(save_solution(sol, tmp_path / "r", plots=False))
    assert back.status is Status.INFEASIBLE and back.solver.return_status == why


def test_the_end_pose_and_the_model_are_named(proto):
    """The simplified model holds the platform only: another torque, another verdict."""
    lines = holding_violations(
        proto.replace({"limits.torque": [[-5, 5], [-0.3, 0.3], [-5, 5]]}), "complete"
    )
    assert any("end" in line and "leg 2" in line for line in lines)
    assert all("complete model" in line for line in lines)


def test_a_current_limit_below_the_holding_current_is_named():
    motors = load_problem("capaman_prototype_motors")
    lines = holding_violations(
        motors.replace({"actuators.limits.current": [10.0, 0.3, 10.0]}), "complete"
    )
    assert lines and all("actuators.limits.current.1" in line for line in lines)


def test_a_stop_of_a_task_is_checked():
    task = load_problem("pick_and_place")
    lines = holding_violations(
        task.replace({"limits.torque": [[-5, 5], [-5, 5], [-0.05, 5]]}), "complete"
    )
    assert any("waypoints.1" in line for line in lines)


def test_inspect_says_so(proto):
    text = overview(proto.replace(HELD))
    assert "INFEASIBLE" in text and "leg 2 needs a static torque" in text
