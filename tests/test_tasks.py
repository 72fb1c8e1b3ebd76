"""Tasks: waypoints (crank and platform space), stops with dwell, passage windows and
cycles; continuity, waypoints and rest checked on the plan's own splines and 1 kHz grid.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from capaman_nlp.cli import main
from capaman_nlp.exceptions import ProblemError
from capaman_nlp.model.kinematics import platform_pose
from capaman_nlp.planning.planner import Planner
from capaman_nlp.planning.solving import solve
from capaman_nlp.problem import load_problem
from capaman_nlp.reports.loading import load_solution
from capaman_nlp.reports.solution_files import save_solution


@pytest.fixture(scope="module")
def task():
    return load_problem("pick_and_place")


@pytest.fixture(scope="module")
def planned(task):
    return Planner(task, "complete").solve(task)


def test_fly_through_the_moves_own_midpoint_costs_at_most_one_percent(proto):
    """A waypoint at the optimal move's mid-time pose, its time free, the move's E0 and J0
    held: two segments can represent nearly the same motion, so f rises by at most 1 %.
    """
    move = Planner(proto, "complete").solve(proto)
    E0, J0 = Planner(proto, "complete").nlp.reference()
    mid = move.sample(np.array([move.travel_time / 2])).alpha[:, 0]
    via = proto.replace(
        {
            "trajectory.waypoints": [{"alpha_deg": np.degrees(mid).tolist()}],
            "objective.reference": {"energy": E0, "jerk": J0},
        }
    )
    two = Planner(via, "complete").solve(via)
    assert move.ok and two.ok, (two.status, two.verification.violated)
    assert two.optimal.f <= 1.01 * move.optimal.f
    assert two.verification.task["continuity"] < 1e-9


def test_waypoints_stops_and_the_cycle_hold_on_the_plan(task, planned):
    v, path = planned.verification, planned.path
    assert planned.ok, (planned.status, v.violated)
    pts = task.task_points
    # the splines' own end states at every junction, independently of verify_task
    for k in range(1, len(pts) - 1):
        left, right = path.ends(k - 1)[1], path.ends(k)[0]
        assert (
            np.abs(left[0] - pts[k].alpha).max() < 1e-12
            and np.abs(right[0] - pts[k].alpha).max() < 1e-12
        )
        if pts[k].rest:
            assert (
                np.abs(left[1]).max() < 1e-9 and np.abs(left[2]).max() < 1e-9
            )  # v = a = 0 at a stop
        else:
            assert (
                np.abs(left[1] - right[1]).max() < 1e-9 and np.abs(left[2] - right[2]).max() < 1e-9
            )
            assert np.abs(left[1]).max() > 0.1  # it really flies through
    target = pts[2].target_m
    assert np.abs(platform_pose(task, path.ends(1)[1][0])[0] - target).max() < 1e-6
    first, last = path.ends(0)[0], path.ends(len(pts) - 2)[1]
    for d in range(3):  # cycle: start = end state
        assert np.abs(first[d] - last[d]).max() < 1e-9
    lo, hi = pts[2].window
    assert lo <= planned.waypoint_times[2] <= hi
    # the dwell: 0.2 s at rest at the place point on the 1 kHz grid
    t = planned.waypoint_times[2] + np.linspace(0.0, 0.2, 21)
    S = planned.sample(t)
    assert np.abs(S.dalpha).max() < 1e-12 and np.abs(S.alpha - pts[2].alpha[:, None]).max() < 1e-12
    assert planned.travel_time == pytest.approx(
        planned.optimal.Tt, rel=1e-12
    )  # the graph's Tt: dwell in


@pytest.mark.slow
def test_moving_a_waypoint_reuses_the_built_nlp(task):
    pl = Planner(task, "complete")
    nlp = pl.nlp
    moved = task.replace(
        {"trajectory.waypoints.0.alpha_deg.0": 82.0, "trajectory.waypoints.1.platform_m.2": 0.1950}
    )
    s = pl.solve(moved)
    assert pl.nlp is nlp and s.ok, s.verification.violated
    assert np.degrees(s.path.ends(0)[1][0][0]) == pytest.approx(82.0, abs=1e-9)
    P = platform_pose(moved, s.path.ends(1)[1][0])[0]
    assert P[2] == pytest.approx(0.1950, abs=1e-6)
    with pytest.raises(ProblemError, match="task structure"):
        pl.solve(task.replace({"trajectory.waypoints.0.stop": True}))


def test_a_passage_window_binds(task):  # the default suite's only catch of a dropped window bound
    tight = task.replace({"trajectory.waypoints.1.time_s": [0.0, 0.35]})
    s = Planner(tight, "complete").solve(tight)
    assert s.ok and s.waypoint_times[2] <= 0.35 + 1e-6  # within the NLP's tolerance on a time
    assert any(c.name == "trajectory.waypoints.1.time_s.1" for c in s.active_constraints)
    late = task.replace(
        {"trajectory.waypoints.1.time_s": [0.45, 1.0]}
    )  # the free plan arrives at 0.41 s
    s = Planner(late, "complete").solve(late)
    assert s.ok and s.waypoint_times[2] >= 0.45 - 1e-6
    assert any(c.name == "trajectory.waypoints.1.time_s.0" for c in s.active_constraints)


def test_ga_alone_plans_a_task(task):
    from capaman_nlp.planning.ga import GASettings

    s = solve(task, "simplified", solver="ga", ga=GASettings(population=30, generations=6))
    assert s.solver.name == "ga" and s.segment_times is not None and len(s.segment_times) == 3
    assert s.verification.task["continuity"] < 1e-9  # C2 by construction, for any individual
    assert s.verification.task["waypoints_rad"] < 1e-9 and s.verification.task["cycle_wrap"] < 1e-9


def test_outputs_of_a_task(planned, tmp_path):
    out = save_solution(planned, tmp_path / "run", plots=False)
    d = json.loads((out / "solution.json").read_text())
    assert len(d["segments"]) == 3 and d["cycle"] is True and len(d["waypoint_times"]) == 4
    assert "control_points_rad" not in d
    data = np.loadtxt(out / "trajectory.csv", delimiter=",", skiprows=1)
    assert data[-1, 0] == planned.travel_time and data[0, 0] == 0.0  # one time axis, the whole task
    summary = (out / "summary.md").read_text()
    assert "cycles per hour" in summary and "| segment |" in summary
    back = load_solution(out)
    assert np.array_equal(back.control_points, planned.control_points)
    assert np.array_equal(back.segment_times, planned.segment_times)


def test_platform_space_start_resolves_to_the_same_angles(proto):
    P = platform_pose(proto, proto.start_rad)[0]
    d = proto.to_dict()
    del d["trajectory"]["start_deg"]
    d["trajectory"]["start_m"] = P.tolist()
    from capaman_nlp.problem import problem_from_dict

    p = problem_from_dict(d)
    assert np.abs(p.start_rad - proto.start_rad).max() < 1e-9
    assert "start_deg" not in p.to_dict()["trajectory"] and p.replace(
        {}
    ).start_rad == pytest.approx(p.start_rad)


@pytest.mark.parametrize(
    "changes, key",
    [
        (
            {"trajectory.waypoints.1.platform_m": [0.0, 0.0, 0.5]},
            "trajectory.waypoints.1.platform_m",
        ),
        (
            {"trajectory.waypoints.0.alpha_deg": [80.0, 72.0, 120.0]},
            "trajectory.waypoints.0.alpha_deg.2",
        ),
        ({"trajectory.waypoints.0.dwell_s": 0.1}, "trajectory.waypoints.0.dwell_s"),
        ({"trajectory.waypoints.0.platform_m": [0.0, 0.0, 0.19]}, "trajectory.waypoints.0"),
        ({"trajectory.end_deg": [80.0, 70.0, 90.0]}, "trajectory.end_deg"),
        ({"trajectory.waypoints": []}, "trajectory.waypoints"),
        ({"trajectory.waypoints.1.time_s": [0.5, 0.1]}, "trajectory.waypoints.1.time_s"),
    ],
)
def test_bad_tasks_name_the_key(task, changes, key):
    with pytest.raises(ProblemError) as e:
        task.replace(changes)
    assert e.value.key == key, str(e.value)


def test_unreachable_platform_target_exits_2(tmp_path, capsys):
    import yaml

    d = load_problem("pick_and_place").to_dict()
    d["trajectory"]["waypoints"][1]["platform_m"] = [0.0, 0.0, 0.5]  # above the reachable height
    path = tmp_path / "bad.yaml"
    path.write_text(yaml.safe_dump(d))
    assert main(["solve", "--problem", str(path), "--out", str(tmp_path / "out"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert "trajectory.waypoints.1.platform_m" in err and not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_sweep_and_a_sensitivity_move_a_waypoint(tmp_path):
    from capaman_nlp.studies.runner import sweep
    from capaman_nlp.studies.sensitivities import sensitivity, waypoint_keys

    study = {
        "name": "lift",
        "problem": "pick_and_place",
        "model": "simplified",
        "vary": {"trajectory.waypoints.0.alpha_deg.1": [70.0, 74.0]},
    }
    rows = sweep(study, out=tmp_path / "lift")
    assert [r["ok"] for r in rows] == [True, True] and rows[1]["start"] == "neighbour"
    assert len(rows[0]["segment_times"]) == 3
    task = load_problem("pick_and_place")
    key = "trajectory.waypoints.1.dwell_s"
    assert key in waypoint_keys(task) and "trajectory.waypoints.1.platform_m.2" in waypoint_keys(
        task
    )
    _, (s,) = sensitivity(task, "simplified", keys=[key])
    # a longer dwell: Tt grows by it at least (T0 includes the dwell, so time gets cheaper and
    # the motion slower)
    assert s.unit == "s" and 0.99 < s.dTt_dp < 2.0 and np.isfinite(s.df_dp)


@pytest.mark.slow
def test_a_sweep_mixing_one_value_and_three_per_leg_writes_every_column(tmp_path):
    from capaman_nlp.studies.runner import sweep

    study = {
        "name": "mixed",
        "problem": "capaman_prototype_motors",
        "model": "simplified",
        "vary": {"actuators.gear_ratio": [66, [60, 66, 70]]},
    }
    rows = sweep(study, out=tmp_path / "mixed")
    header = (tmp_path / "mixed" / "table.csv").read_text().splitlines()[0].split(",")
    assert (
        "actuators.gear_ratio" in header and "actuators.gear_ratio.2" in header and len(rows) == 2
    )


def test_an_edited_task_solution_is_refused(planned, tmp_path):
    from capaman_nlp.reports.export import export_result

    out = save_solution(planned, tmp_path / "run", plots=False)
    d = json.loads((out / "solution.json").read_text())
    bad = json.loads(json.dumps(d))
    bad["travel_time"] = 5.0
    (out / "solution.json").write_text(json.dumps(bad))
    with pytest.raises(ProblemError, match="travel_time"):
        load_solution(out)
    bad = json.loads(json.dumps(d))
    bad["segments"][1]["control_points_rad"] = (
        np.array(bad["segments"][1]["control_points_rad"]) + 0.3
    ).tolist()
    (out / "solution.json").write_text(json.dumps(bad))
    with pytest.raises(ProblemError, match="digest"):
        export_result(out, "joint-trajectory", 1000.0, tmp_path / "exp")
    assert not (tmp_path / "exp").exists()


def test_near_duplicate_points_and_open_task_flags_are_refused(task):
    P = (
        platform_pose(task, task.start_rad)[0].round(6).tolist()
    )  # the start, rounded to a micrometre
    with pytest.raises(ProblemError, match="must move"):
        task.replace(
            {"trajectory.waypoints": [{"platform_m": P}, {"alpha_deg": [80.0, 72.0, 92.0]}]}
        )
    d = load_problem("capaman_prototype")
    with pytest.raises(ProblemError) as e:
        d.replace({"trajectory.rest_at_start": False})
    assert e.value.key == "trajectory.rest_at_start"


def test_a_cycle_with_the_papers_ends_still_wraps_smoothly(task):
    """boundary: velocity lets stops step in acceleration, but not the wrap of a cycle."""
    p = task.replace({"trajectory.boundary": "velocity"})
    s = Planner(p, "simplified").solve(p)
    assert s.ok, s.verification.violated
    first, last = s.path.ends(0)[0], s.path.ends(p.segments - 1)[1]
    assert np.abs(first[2]).max() < 1e-9 and np.abs(last[2]).max() < 1e-9
    mid = s.path.ends(1)[1]  # the place stop: v = 0, its acceleration may step
    assert np.abs(mid[1]).max() < 1e-9
