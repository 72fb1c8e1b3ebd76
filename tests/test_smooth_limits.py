"""Smooth ends, kinematic limits and minimum time: closed forms, Ruckig, the CSV's ends."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from helpers import PROBLEMS, base_dict

from capaman_nlp import ProblemError, problem_from_dict, save_solution, solve
from capaman_nlp.model import actuator_torques

MIN_TIME = {"objective.weights": [0.0, 1.0, 0.0]}


@pytest.mark.parametrize(
    "boundary, n, k", [("velocity", 8, 12.0), ("acceleration", 7, 32.0), ("acceleration", 11, 32.0)]
)
def test_min_time_under_a_jerk_bound_is_the_closed_form(proto, boundary, n, k):
    """|jerk| <= J, rest to rest over d: with v = 0 only, one constant-jerk arc, T = (12 d/J)^(1/3);
    with v = a = 0, jerk +J, -J, +J switching at T/4 and 3T/4, T = (32 d/J)^(1/3). The
    spline holds both exactly when its knots fall on the switches (4 | spans).
    """
    J = 300.0
    problem = proto.replace(
        {
            **MIN_TIME,
            "limits.jerk": J,
            "trajectory.boundary": boundary,
            "trajectory.control_points": n,
        }
    )
    sol = solve(problem, "complete", start="initial")
    d = float(np.abs(problem.end_rad - problem.start_rad).max())
    assert sol.ok
    assert sol.travel_time == pytest.approx((k * d / J) ** (1 / 3), rel=1e-7)
    assert any(c.name.startswith("limits.jerk") for c in sol.active_constraints)


def test_min_time_under_kinematic_limits_is_within_2_percent_of_ruckig(proto):
    ruckig = pytest.importorskip("ruckig")
    v, a, j = 1.5, 25.0, 600.0
    inp = ruckig.InputParameter(3)
    inp.current_position, inp.target_position = proto.start_rad.tolist(), proto.end_rad.tolist()
    inp.current_velocity = inp.current_acceleration = inp.target_velocity = (
        inp.target_acceleration
    ) = [0.0] * 3
    inp.max_velocity, inp.max_acceleration, inp.max_jerk = [v] * 3, [a] * 3, [j] * 3
    traj = ruckig.Trajectory(3)
    assert ruckig.Ruckig(3).calculate(inp, traj) == ruckig.Result.Working
    problem = proto.replace(
        {
            **MIN_TIME,
            "limits.velocity": v,
            "limits.acceleration": a,
            "limits.jerk": j,
            "trajectory.control_points": 20,
            "limits.time": [0.05, 0.5],
            "limits.torque": [-50, 50],
        }
    )
    sol = solve(problem, "complete", start="initial")
    assert sol.ok
    S = sol.sample(rate=20000.0)
    assert np.abs(S.dalpha).max() <= v * (1 + 1e-6) and np.abs(S.ddalpha).max() <= a * (1 + 1e-6)
    assert np.abs(S.jerk).max() <= j * (1 + 1e-6)
    assert traj.duration * (1 - 1e-6) <= sol.travel_time <= 1.02 * traj.duration


def _csv_rows(path):
    with open(path) as fh:
        rows = list(csv.reader(fh))
    head = rows[0]
    return head, np.array(rows[1:], dtype=float)


@pytest.mark.parametrize("boundary", ["acceleration", "velocity"])
def test_the_csv_shows_the_ends_the_summary_reports(proto, tmp_path, boundary):
    problem = proto.replace({"trajectory.boundary": boundary, "trajectory.control_points": 10})
    sol = solve(problem, "complete", start="initial")
    save_solution(sol, tmp_path / "run", plots=False)
    head, data = _csv_rows(tmp_path / "run" / "trajectory.csv")
    col = {h.split(" [")[0]: k for k, h in enumerate(head)}
    acc = data[:, [col[f"ddalpha_{i}"] for i in (1, 2, 3)]]
    tau = data[:, [col[f"tau_{i}"] for i in (1, 2, 3)]]
    held = actuator_torques(
        problem,
        np.stack([problem.start_rad, problem.end_rad], 1),
        np.zeros((3, 2)),
        np.zeros((3, 2)),
        "complete",
    )
    steps = sol.verification.end_steps
    if boundary == "acceleration":
        assert np.abs(acc[[0, -1]]).max() < 1e-9
        np.testing.assert_allclose(tau[0], held[:, 0], atol=1e-9)
        np.testing.assert_allclose(tau[-1], held[:, 1], atol=1e-9)
        assert max(steps["acceleration"] + steps["torque"]) < 1e-9
    else:
        assert steps["acceleration"] == pytest.approx(
            [np.abs(acc[0]).max(), np.abs(acc[-1]).max()], rel=1e-8
        )
        assert steps["torque"] == pytest.approx(
            [np.abs(tau[0] - held[:, 0]).max(), np.abs(tau[-1] - held[:, 1]).max()], rel=1e-8
        )
        assert min(steps["acceleration"]) > 1.0  # the paper's ends do step
    assert "End steps:" in (tmp_path / "run" / "summary.md").read_text()


@pytest.mark.parametrize(
    "section, change, key",
    [
        ("limits", {"velocity": -1.0}, "limits.velocity"),
        ("limits", {"velocity": 0}, "limits.velocity"),
        ("limits", {"acceleration": [1.0, 2.0]}, "limits.acceleration"),
        ("limits", {"jerk": "fast"}, "limits.jerk"),
        ("limits", {"jerk": [100, 0, 100]}, "limits.jerk.1"),
        ("trajectory", {"boundary": "jerk"}, "trajectory.boundary"),
        ("trajectory", {"control_points": 6}, "trajectory.control_points"),
        ("objective", {"reference": {"energy": -1.0}}, "objective.reference.energy"),
        ("objective", {"reference": {"power": 1.0}}, "objective.reference"),
    ],
)
def test_bad_values_of_the_new_keys_name_the_key(section, change, key):
    d = base_dict()
    d[section] = {**d[section], **change}
    with pytest.raises(ProblemError) as err:
        problem_from_dict(d)
    assert err.value.key == key


def test_velocity_ends_keep_the_papers_minimum_of_control_points():
    d = base_dict()
    d["trajectory"] = {**d["trajectory"], "control_points": 5, "boundary": "velocity"}
    assert problem_from_dict(d).trajectory.fixed_ends == 2


def test_min_time_example_file_solves():
    from capaman_nlp import load_problem

    sol = solve(load_problem(PROBLEMS / "min_time.yaml"), "complete", start="initial")
    assert sol.ok and any(
        c.kind in ("velocity", "acceleration", "jerk", "torque") for c in sol.active_constraints
    )
