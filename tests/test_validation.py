"""Problems no plan can meet, or numbers that mean nothing, are refused before any solve
with one error naming the key.
"""
from __future__ import annotations

import pytest

from capaman_nlp import ProblemError, load_problem


@pytest.fixture(scope="module")
def task():
    return load_problem("pick_and_place")


def _refused(problem, changes) -> ProblemError:
    with pytest.raises(ProblemError) as err:
        problem.replace(changes)
    return err.value


def test_contradictory_passage_windows_are_refused(task):
    """The lift must be passed after 0.6 s, the place reached before 0.5 s."""
    e = _refused(task, {"trajectory.waypoints.0.time_s": [0.6, 1.0]})
    assert e.key == "trajectory.waypoints.1.time_s" and "0.601" in e.reason
    # the same windows one step apart are fine
    task.replace({"trajectory.waypoints.0.time_s": [0.2, 0.4]})


def test_a_window_past_the_time_limit_is_refused(task):
    e = _refused(task, {"trajectory.waypoints.1.time_s": [2.95, 3.5]})
    assert e.key == "limits.time" and "3.151" in e.reason        # 2.95 + the 0.2 s dwell + 1 ms


def test_a_dwell_longer_than_the_time_limit_is_refused(task):
    e = _refused(task, {"trajectory.waypoints.1.dwell_s": 4.0, "trajectory.waypoints.1.time_s": None})
    assert e.key == "limits.time"


def test_a_window_that_the_earliest_arrival_misses_is_refused(task):
    """Two segments of at least 1 ms each: the place cannot be reached before 2 ms."""
    e = _refused(task, {"trajectory.waypoints.1.time_s": [0.0, 0.0015]})
    assert e.key == "trajectory.waypoints.1.time_s"


@pytest.mark.parametrize("key, value, named", [
    ("objective.reference", {"jerk": 1e-300}, "objective.reference.jerk"),
    ("objective.reference", {"energy": 1e-300}, "objective.reference.energy"),
    ("objective.weights", [1e300, 0.3, 0.4], "objective.weights.0"),
])
def test_numbers_that_break_the_objective_name_their_key(key, value, named):
    e = _refused(load_problem("capaman_prototype"), {key: value})
    assert e.key == named


def test_a_negative_index_is_no_problem_key():
    e = _refused(load_problem("capaman_prototype"), {"limits.alpha_deg.-1.0": 60.0})
    assert e.key == "limits.alpha_deg.-1.0" and "no such problem key" in e.reason
