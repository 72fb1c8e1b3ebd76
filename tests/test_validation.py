"""Problems no plan can meet, or numbers that mean nothing, are refused before any solve
with one error naming the key.
"""

from __future__ import annotations

import copy

import numpy as np
import pytest
import yaml
from helpers import base_dict, del_key, set_key

from capaman_nlp import ProblemError, UnreachablePoseError, load_problem, problem_from_dict
from capaman_nlp.problem.sections import (
    MAX_CONTROL_POINTS,
    MAX_DEGREE,
    MAX_GRAVITY,
    MAX_LENGTH,
    MAX_MASS,
    MAX_NODES_PER_SPAN,
    MAX_TIME,
    MIN_LENGTH,
    MIN_MASS,
    MIN_TIME,
)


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
    assert e.key == "limits.time" and "3.151" in e.reason  # 2.95 + the 0.2 s dwell + 1 ms


def test_a_dwell_longer_than_the_time_limit_is_refused(task):
    e = _refused(
        task, {"trajectory.waypoints.1.dwell_s": 4.0, "trajectory.waypoints.1.time_s": None}
    )
    assert e.key == "limits.time"


def test_a_window_that_the_earliest_arrival_misses_is_refused(task):
    """Two segments of at least 1 ms each: the place cannot be reached before 2 ms."""
    e = _refused(task, {"trajectory.waypoints.1.time_s": [0.0, 0.0015]})
    assert e.key == "trajectory.waypoints.1.time_s"


@pytest.mark.parametrize(
    "key, value, named",
    [
        ("objective.reference", {"jerk": 1e-300}, "objective.reference.jerk"),
        ("objective.reference", {"energy": 1e-300}, "objective.reference.energy"),
        ("objective.weights", [1e300, 0.3, 0.4], "objective.weights.0"),
    ],
)
def test_numbers_that_break_the_objective_name_their_key(key, value, named):
    e = _refused(load_problem("capaman_prototype"), {key: value})
    assert e.key == named


def test_a_negative_index_is_no_problem_key():
    e = _refused(load_problem("capaman_prototype"), {"limits.alpha_deg.-1.0": 60.0})
    assert e.key == "limits.alpha_deg.-1.0" and "no such problem key" in e.reason


JUST = 1e-9  # relative step past a validation edge


# ------------------------------------------------------------------------ problem checks


def _with(changes: dict) -> dict:
    """A valid problem dict (conftest.base_dict) with dotted keys set (dicts made as needed)."""
    d = copy.deepcopy(base_dict())
    for dotted, value in changes.items():
        set_key(d, dotted, value, create=True)
    return d


def _without(*dotted: str) -> dict:
    d = copy.deepcopy(base_dict())
    for k in dotted:
        del_key(d, k)
    return d


def _rows(m: int, changes: dict | None = None) -> list[list[float]]:
    """Valid initial control points (n = 8) of base_dict with start and end each ``m``
    times, then ``changes`` {(leg, index): value} applied.
    """
    start, end = base_dict()["trajectory"]["start_deg"], base_dict()["trajectory"]["end_deg"]
    rows = [
        [float(a)] * m + np.linspace(a, b, 10 - 2 * m)[1:-1].tolist() + [float(b)] * m
        for a, b in zip(start, end)
    ]
    for (leg, k), v in (changes or {}).items():
        rows[leg][k] = v
    return rows


LENGTHS = ("a", "b", "h", "r_p", "r_b")
BODIES = ("platform", "crank", "coupler", "bar")

INVALID = [  # (changes, key the error must name)
    # top level and sections: unknown keys, wrong kinds
    ({"colour": "red"}, "colour"),
    ({"geometry.c": 0.2}, "geometry.c"),
    ({"masses.payloads": 1.0}, "masses.payloads"),
    ({"trajectory.knots": [0, 1]}, "trajectory.knots"),
    ({"limits.speed": [0, 1]}, "limits.speed"),
    ({"objective.mode": "fast"}, "objective.mode"),
    ({"transcription.nodes": 5}, "transcription.nodes"),
    ({"geometry": [1, 2]}, "geometry"),
    ({"transcription": 5}, "transcription"),
    # name: a plain file name
    ({"name": ""}, "name"),
    ({"name": "  "}, "name"),
    ({"name": ".hidden"}, "name"),
    ({"name": ".."}, "name"),
    ({"name": "a/b"}, "name"),
    ({"name": "a\\b"}, "name"),
    ({"name": "a\0b"}, "name"),
    ({"name": " t"}, "name"),
    ({"name": "t "}, "name"),
    ({"name": "x" * 201}, "name"),
    ({"name": 5}, "name"),
    # geometry: lengths within [MIN_LENGTH, MAX_LENGTH], numbers only; stroke a pair lo < hi
    *[({f"geometry.{k}": 0.0}, f"geometry.{k}") for k in LENGTHS],
    *[({f"geometry.{k}": -MIN_LENGTH}, f"geometry.{k}") for k in LENGTHS],
    *[({f"geometry.{k}": MIN_LENGTH * (1 - JUST)}, f"geometry.{k}") for k in LENGTHS],
    *[({f"geometry.{k}": MAX_LENGTH * (1 + JUST)}, f"geometry.{k}") for k in LENGTHS],
    ({"geometry.b": "80 mm"}, "geometry.b"),
    ({"geometry.b": True}, "geometry.b"),
    ({"geometry.b": None}, "geometry.b"),
    ({"geometry.b": float("nan")}, "geometry.b"),
    ({"geometry.h": float("inf")}, "geometry.h"),
    ({"geometry.stroke": [0.05, 0.05]}, "geometry.stroke"),
    ({"geometry.stroke": [0.05, -0.05]}, "geometry.stroke"),
    ({"geometry.stroke": [-0.05]}, "geometry.stroke"),
    ({"geometry.stroke": 0.05}, "geometry.stroke"),
    ({"geometry.stroke": [-MAX_LENGTH * (1 + JUST), 0.05]}, "geometry.stroke.0"),
    ({"geometry.stroke": [-0.05, MAX_LENGTH * (1 + JUST)]}, "geometry.stroke.1"),
    ({"geometry.stroke": [-0.05, "5 cm"]}, "geometry.stroke.1"),
    # masses: bodies > 0 within [MIN_MASS, MAX_MASS]; payload >= 0 up to MAX_MASS
    *[({f"masses.{k}": 0.0}, f"masses.{k}") for k in BODIES],
    *[({f"masses.{k}": MIN_MASS * (1 - JUST)}, f"masses.{k}") for k in BODIES],
    *[({f"masses.{k}": MAX_MASS * (1 + JUST)}, f"masses.{k}") for k in BODIES],
    ({"masses.payload": -1e-9}, "masses.payload"),
    ({"masses.payload": -1.0}, "masses.payload"),
    ({"masses.payload": MAX_MASS * (1 + JUST)}, "masses.payload"),
    ({"masses.payload": "1 kg"}, "masses.payload"),
    # trajectory: degree 3..MAX_DEGREE, control points max(4, degree + 1)..MAX_CONTROL_POINTS
    ({"trajectory.degree": 2}, "trajectory.degree"),
    ({"trajectory.degree": MAX_DEGREE + 1}, "trajectory.degree"),
    ({"trajectory.degree": 3.0}, "trajectory.degree"),
    ({"trajectory.degree": True}, "trajectory.degree"),
    # control points: at least one free one (2 x 3 fixed, or 2 x 2 with v = 0 ends) and degree + 1
    ({"trajectory.control_points": 6}, "trajectory.control_points"),
    (
        {"trajectory.control_points": 4, "trajectory.boundary": "velocity"},
        "trajectory.control_points",
    ),
    (
        {"trajectory.degree": 5, "trajectory.control_points": 5, "trajectory.boundary": "velocity"},
        "trajectory.control_points",
    ),
    ({"trajectory.degree": 7, "trajectory.control_points": 7}, "trajectory.control_points"),
    (
        {
            "trajectory.degree": MAX_DEGREE,
            "trajectory.control_points": MAX_DEGREE,
            "trajectory.boundary": "velocity",
        },
        "trajectory.control_points",
    ),
    ({"trajectory.control_points": MAX_CONTROL_POINTS + 1}, "trajectory.control_points"),
    ({"trajectory.control_points": 7.5}, "trajectory.control_points"),
    ({"trajectory.start_deg": [70, 60]}, "trajectory.start_deg"),
    ({"trajectory.end_deg": [85, 75, 95, 0]}, "trajectory.end_deg"),
    ({"trajectory.start_deg.1": "60"}, "trajectory.start_deg.1"),
    ({"trajectory.end_deg.2": float("nan")}, "trajectory.end_deg.2"),
    ({"trajectory.initial_time": 0.0}, "trajectory.initial_time"),
    ({"trajectory.initial_time": MIN_TIME * (1 - JUST)}, "trajectory.initial_time"),
    ({"trajectory.initial_time": MAX_TIME * (1 + JUST)}, "trajectory.initial_time"),
    # start and end inside the crank-angle box (either side, to the degree's billionth)
    ({"limits.alpha_deg.0": [70 * (1 + JUST), 90]}, "trajectory.start_deg.0"),
    ({"limits.alpha_deg.1": [50, 60 * (1 - JUST)]}, "trajectory.start_deg.1"),
    ({"limits.alpha_deg.0": [60, 85 * (1 - JUST)]}, "trajectory.end_deg.0"),
    ({"limits.alpha_deg.2": [80, 95 * (1 - JUST)]}, "trajectory.end_deg.2"),
    # initial control points: 3 rows of n, start and end repeated as the boundary fixes them
    # (3 times for smooth ends, 2 for the paper's v = 0 ends), inside the box
    (
        {"trajectory.initial_control_points_deg": _rows(3)[:2]},
        "trajectory.initial_control_points_deg",
    ),
    ({"trajectory.initial_control_points_deg": "linear"}, "trajectory.initial_control_points_deg"),
    (
        {"trajectory.initial_control_points_deg": [_rows(3)[0][:-1], *_rows(3)[1:]]},
        "trajectory.initial_control_points_deg.0",
    ),
    (
        {"trajectory.initial_control_points_deg": _rows(3, {(0, 2): 70.5})},
        "trajectory.initial_control_points_deg.0",
    ),
    (
        {"trajectory.initial_control_points_deg": _rows(3, {(1, -3): 74.5})},
        "trajectory.initial_control_points_deg.1",
    ),
    (
        {"trajectory.initial_control_points_deg": _rows(3, {(2, 0): 85.5})},
        "trajectory.initial_control_points_deg.2",
    ),
    (
        {
            "trajectory.initial_control_points_deg": _rows(2, {(0, 1): 70.5}),
            "trajectory.boundary": "velocity",
        },
        "trajectory.initial_control_points_deg.0",
    ),
    (
        {
            "trajectory.initial_control_points_deg": _rows(2, {(2, -2): 94.5}),
            "trajectory.boundary": "velocity",
        },
        "trajectory.initial_control_points_deg.2",
    ),
    (
        {"trajectory.initial_control_points_deg": _rows(3, {(2, 4): 100 * (1 + JUST)})},
        "trajectory.initial_control_points_deg.2",
    ),
    (
        {"trajectory.initial_control_points_deg": _rows(3, {(0, 3): 60 * (1 - JUST)})},
        "trajectory.initial_control_points_deg.0",
    ),
    ({"trajectory.boundary": "jerk"}, "trajectory.boundary"),
    ({"trajectory.boundary": None}, "trajectory.boundary"),
    # limits: three pairs lo < hi; time > 0 within [MIN_TIME, MAX_TIME]; torque pairs lo < hi
    ({"limits.alpha_deg": [[60, 90], [50, 120]]}, "limits.alpha_deg"),
    ({"limits.alpha_deg": "60..90"}, "limits.alpha_deg"),
    ({"limits.alpha_deg.1": [120, 50]}, "limits.alpha_deg.1"),
    ({"limits.alpha_deg.1": [75, 75]}, "limits.alpha_deg.1"),
    ({"limits.alpha_deg.2": [80]}, "limits.alpha_deg.2"),
    ({"limits.alpha_deg.0": [60, "90"]}, "limits.alpha_deg.0.1"),
    ({"limits.time": [0.3, 0.3]}, "limits.time"),
    ({"limits.time": [0.5, 0.1]}, "limits.time"),
    ({"limits.time": [0.1, 0.3, 0.5]}, "limits.time"),
    ({"limits.time": [[0.1, 0.5]]}, "limits.time"),
    ({"limits.time": [[0.1], 0.5]}, "limits.time.0"),
    ({"limits.time": [0.0, 0.5]}, "limits.time.0"),
    ({"limits.time": [-0.1, 0.5]}, "limits.time.0"),
    ({"limits.time": [MIN_TIME * (1 - JUST), 0.5]}, "limits.time.0"),
    ({"limits.time": [0.1, MAX_TIME * (1 + JUST)]}, "limits.time.1"),
    ({"limits.torque": [5, -5]}, "limits.torque.0"),
    ({"limits.torque": [2, 2]}, "limits.torque.0"),
    ({"limits.torque": [[-1, 1], [1, -1], [-1, 1]]}, "limits.torque.1"),
    ({"limits.torque": [[-1, 1], [-1, 1], [1, 1]]}, "limits.torque.2"),
    ({"limits.torque": [[-1, 1], [-1, 1]]}, "limits.torque"),
    ({"limits.torque": 5.0}, "limits.torque"),
    ({"limits.torque": [-5, float("-inf")]}, "limits.torque.0.1"),  # +inf (or null) is an open side
    ({"limits.torque": [float("inf"), 5]}, "limits.torque.0.0"),
    # kinematic limits: one magnitude > 0 for all legs, or three
    *[
        ({f"limits.{k}": v}, f"limits.{k}{sub}")
        for k in ("velocity", "acceleration", "jerk")
        for v, sub in (
            (0.0, ""),
            (-1e-9, ""),
            ([1.0, 2.0], ""),
            ([1.0, 0.0, 1.0], ".1"),
            ("fast", ""),
            (True, ""),
            (float("-inf"), ""),
            (float("nan"), ""),
        )
    ],
    # objective: three weights >= 0, not all zero; a known energy mode
    ({"objective.weights": [0, 0, 0]}, "objective.weights"),
    ({"objective.weights": [0.5, -1e-9, 0.6]}, "objective.weights.1"),
    ({"objective.weights": [-1e-9, 0, 0]}, "objective.weights.0"),
    ({"objective.weights": [1, 0]}, "objective.weights"),
    ({"objective.weights": [1, 0, True]}, "objective.weights.2"),
    ({"objective.energy": "kinetic"}, "objective.energy"),
    ({"objective.energy": None}, "objective.energy"),
    # fixed references E0 [J] and J0 [rad/s^3]: a mapping of either, each > 0
    ({"objective.reference": {}}, "objective.reference"),
    ({"objective.reference": {"power": 1.0}}, "objective.reference"),
    ({"objective.reference": [1.0, 2.0]}, "objective.reference"),
    ({"objective.reference": {"energy": 0.0}}, "objective.reference.energy"),
    ({"objective.reference": {"energy": 1.0, "jerk": -1e-9}}, "objective.reference.jerk"),
    ({"objective.reference": {"jerk": 1e-6 * (1 - JUST)}}, "objective.reference.jerk"),
    ({"objective.reference": {"energy": 1e-9 * (1 - JUST)}}, "objective.reference.energy"),
    # platform inertia: three moments > 0, each triangle inequality, at most MAX_MASS MAX_LENGTH^2
    ({"platform_inertia": [1.0, 1.0, 2.0 * (1 + JUST)]}, "platform_inertia"),
    ({"platform_inertia": [2.0 * (1 + JUST), 1.0, 1.0]}, "platform_inertia"),
    ({"platform_inertia": [1.0, 2.0 * (1 + JUST), 1.0]}, "platform_inertia"),
    ({"platform_inertia": [1.0, 0.0, 1.0]}, "platform_inertia.1"),
    ({"platform_inertia": [1.0, 1.0, -1.0]}, "platform_inertia.2"),
    ({"platform_inertia": [1.0, 1.0]}, "platform_inertia"),
    ({"platform_inertia": [MAX_MASS * MAX_LENGTH**2 * (1 + JUST)] * 3}, "platform_inertia.0"),
    # gravity >= 0, at most MAX_GRAVITY
    ({"gravity": -1e-9}, "gravity"),
    ({"gravity": MAX_GRAVITY * (1 + JUST)}, "gravity"),
    ({"gravity": "9.81"}, "gravity"),
    # transcription: 1..MAX_NODES_PER_SPAN nodes per span
    ({"transcription.nodes_per_span": 0}, "transcription.nodes_per_span"),
    ({"transcription.nodes_per_span": MAX_NODES_PER_SPAN + 1}, "transcription.nodes_per_span"),
    ({"transcription.nodes_per_span": 5.0}, "transcription.nodes_per_span"),
]

MISSING = [
    "name",
    "geometry",
    "masses",
    "trajectory",
    "limits",
    "objective",
    *[f"geometry.{k}" for k in (*LENGTHS, "stroke")],
    *[f"masses.{k}" for k in BODIES],
    "trajectory.control_points",
    "trajectory.start_deg",
    "trajectory.end_deg",
    "trajectory.initial_time",
    "limits.alpha_deg",
    "limits.time",
    "objective.weights",
]

VALID = [  # just inside each edge of INVALID: (changes, check of the loaded problem)
    ({"masses.payload": 0.0}, lambda p: p.masses.payload == 0.0),
    ({"masses.payload": 1e-9}, lambda p: p.model_parameters[5] == 2.912 + 1e-9),
    ({"masses.payload": MAX_MASS}, lambda p: p.masses.payload == MAX_MASS),
    ({"gravity": 0.0}, lambda p: p.gravity == 0.0),
    ({"gravity": MAX_GRAVITY}, lambda p: p.gravity == MAX_GRAVITY),
    ({"objective.weights": [0, 0, 1e-9]}, lambda p: p.objective.weights == (0, 0, 1e-9)),
    (
        {"objective.weights": [1, 0, 0], "objective.energy": "positive"},
        lambda p: p.objective.energy == "positive",
    ),
    ({"trajectory.control_points": 7}, lambda p: p.initial_control_points_rad.shape == (3, 7)),
    (
        {"trajectory.control_points": 5, "trajectory.boundary": "velocity"},
        lambda p: p.initial_control_points_rad.shape == (3, 5) and p.trajectory.fixed_ends == 2,
    ),
    (
        {"trajectory.degree": 5, "trajectory.control_points": 6, "trajectory.boundary": "velocity"},
        lambda p: p.trajectory.degree == 5,
    ),
    ({"trajectory.initial_control_points_deg": _rows(3)}, lambda p: p.trajectory.fixed_ends == 3),
    (
        {"trajectory.initial_control_points_deg": _rows(2), "trajectory.boundary": "velocity"},
        lambda p: p.trajectory.initial_control_points_deg[0][2] != 70,
    ),
    (
        {"trajectory.degree": MAX_DEGREE, "trajectory.control_points": MAX_DEGREE + 1},
        lambda p: p.trajectory.control_points == MAX_DEGREE + 1,
    ),
    (
        {"trajectory.control_points": MAX_CONTROL_POINTS},
        lambda p: p.trajectory.control_points == MAX_CONTROL_POINTS,
    ),
    (
        {"trajectory.initial_time": MAX_TIME, "limits.time": [0.1, MAX_TIME]},
        lambda p: p.limits.time == (0.1, MAX_TIME),
    ),
    ({"limits.time": [0.3, 0.3 * (1 + JUST)]}, lambda p: p.limits.time[0] < p.limits.time[1]),
    ({"limits.time": [MIN_TIME, 0.5]}, lambda p: p.limits.time[0] == MIN_TIME),
    (
        {"limits.alpha_deg.0": [70, 85]},
        lambda p: p.limits.alpha_deg[0] == (70, 85),
    ),  # the end points themselves
    ({"limits.torque": [-1e-9, 1e-9]}, lambda p: p.limits.torque == ((-1e-9, 1e-9),) * 3),
    (
        {"geometry.stroke": [-MAX_LENGTH, MAX_LENGTH]},
        lambda p: p.geometry.stroke == (-MAX_LENGTH, MAX_LENGTH),
    ),
    ({"platform_inertia": [1.0, 1.0, 2.0]}, lambda p: p.platform_inertia == (1.0, 1.0, 2.0)),
    ({"platform_inertia": [2.0, 1.0, 1.0]}, lambda p: p.platform_inertia == (2.0, 1.0, 1.0)),
    ({"platform_inertia": [1.0, 2.0, 1.0]}, lambda p: p.platform_inertia == (1.0, 2.0, 1.0)),
    ({"transcription.nodes_per_span": 1}, lambda p: p.transcription.nodes_per_span == 1),
    (
        {"transcription.nodes_per_span": MAX_NODES_PER_SPAN},
        lambda p: p.transcription.nodes_per_span == MAX_NODES_PER_SPAN,
    ),
    ({"name": "x" * 200}, lambda p: len(p.name) == 200),
    ({"limits.velocity": 1e-9}, lambda p: p.limits.velocity == (1e-9,) * 3),
    ({"limits.jerk": [1.0, 2.0, 3.0]}, lambda p: p.limits.jerk == (1.0, 2.0, 3.0)),
    ({"objective.reference": {"jerk": 1e-6}}, lambda p: p.objective.reference == {"jerk": 1e-6}),
    (
        {"objective.reference": {"energy": 1e-9}},
        lambda p: p.objective.reference == {"energy": 1e-9},
    ),
]


def _label(changes: dict) -> str:
    return ",".join(f"{k}={v!r}"[:40] for k, v in changes.items())


@pytest.mark.parametrize("changes,key", INVALID, ids=[_label(c) for c, _ in INVALID])
def test_just_invalid_value_names_its_key(changes, key):
    d = _with(changes)
    with pytest.raises(ProblemError) as e:
        problem_from_dict(d)
    assert e.value.key == key, str(e.value)
    assert str(e.value).startswith(f"{key} = ")


@pytest.mark.parametrize("key", MISSING)
def test_missing_required_key_is_named(key):
    with pytest.raises(ProblemError) as e:
        problem_from_dict(_without(key))
    assert e.value.key == key and e.value.reason == "missing required key"


@pytest.mark.parametrize("changes,check", VALID, ids=[_label(c) for c, _ in VALID])
def test_value_on_the_edge_is_accepted(changes, check):
    assert check(problem_from_dict(_with(changes)))


def test_just_valid_lengths_and_masses_are_accepted():
    """The physical ranges' own edges load (the poses need the prototype's link ratios,
    so the edges are tried on one length or mass at a time where the pose allows).
    """
    p = problem_from_dict(_with({f"masses.{k}": MIN_MASS for k in BODIES}))
    assert (p.masses.platform, p.masses.crank, p.masses.coupler, p.masses.bar) == (MIN_MASS,) * 4
    scale = MIN_LENGTH / 0.08  # the whole machine scaled down to b = MIN_LENGTH
    geo = {k: v * scale for k, v in base_dict()["geometry"].items() if k != "stroke"}
    geo["b"] = MIN_LENGTH
    small = problem_from_dict(_with({f"geometry.{k}": v for k, v in geo.items()}))
    assert (
        small.geometry.b == MIN_LENGTH
        and min(small.geometry.a, small.geometry.h, small.geometry.r_p) > MIN_LENGTH
    )


def test_data_that_is_not_a_mapping_is_rejected():
    for data in ([1, 2], "name: t", None):
        with pytest.raises(ProblemError) as e:
            problem_from_dict(data)
        assert e.value.key == "" and e.value.reason == "must be a mapping"


def test_unreachable_pose_is_a_problem_error_naming_the_pose():
    with pytest.raises(UnreachablePoseError) as e:
        problem_from_dict(_with({"geometry.r_p": 0.005}))
    assert isinstance(e.value, ProblemError) and e.value.key == "trajectory.start_deg"


@pytest.mark.parametrize(
    "t0,ok", [(0.1, True), (0.5, True), (0.1 * (1 - JUST), False), (0.5 * (1 + JUST), False)]
)
def test_a_problem_file_needs_t0_within_limits_time(tmp_path, t0, ok):
    """The file rule (not the dataclasses': a study may move limits.time past T0)."""
    d = _with({"trajectory.initial_time": t0})
    assert problem_from_dict(d).trajectory.initial_time == t0
    path = tmp_path / "p.yaml"
    path.write_text(yaml.safe_dump(d))
    if ok:
        assert load_problem(path).trajectory.initial_time == t0
    else:
        with pytest.raises(ProblemError) as e:
            load_problem(path)
        assert e.value.key == "trajectory.initial_time" and e.value.value == t0


def test_replace_revalidates(proto):
    for key, value in (
        ("masses.payload", -1e-9),
        ("gravity", -1e-9),
        ("geometry.b", 0.0),
        ("trajectory.degree", 2),
        ("transcription.nodes_per_span", 0),
    ):
        with pytest.raises(ProblemError) as e:
            proto.replace({key: value})
        assert e.value.key == key
    assert proto.replace({"masses.payload": 0.5}).model_parameters[5] == pytest.approx(2.912 + 0.5)
