"""Sampling a plan: one time or a grid, bad times and rates refused by name, the end
states held on request (``Solution.sample``, ``sample_path``, ``fine_grid``).

The plans are the problems' initial trajectories wrapped in a :class:`Solution` (no
solve): sampling needs only the problem, the model and the path.
"""

from __future__ import annotations

from dataclasses import MISSING, fields

import numpy as np
import pytest

from capaman_nlp.model.bspline import ClampedBSpline
from capaman_nlp.model.dynamics import actuator_torques
from capaman_nlp.model.sampling import fine_grid, sample, sample_path, uniform_grid
from capaman_nlp.problem import load_problem
from capaman_nlp.records import Metrics, Solution, SolverInfo, Status, Verification

ARRAYS = ("alpha", "dalpha", "ddalpha", "jerk", "tau", "power", "P", "s", "reach")


def initial_solution(problem, model: str = "complete") -> Solution:
    """The problem's initial trajectory (or task) as a Solution, without solving."""
    t, task = problem.trajectory, problem.is_task
    m = Metrics(f=1.0, E=0.0, Tt=t.initial_time, J=0.0)
    verification = Verification(
        **{
            f.name: 0.0
            for f in fields(Verification)
            if f.default is MISSING and f.default_factory is MISSING
        }
    )
    return Solution(
        problem=problem,
        model=model,
        status=Status.FEASIBLE,
        solver=SolverInfo(name="none", return_status="", build_time_s=0.0, solve_time_s=0.0),
        control_points=problem.initial_task_control_points
        if task
        else problem.initial_control_points_rad,
        travel_time=problem.initial_path.total,
        knots=ClampedBSpline(t.control_points, t.degree).knots,
        degree=t.degree,
        initial=m,
        optimal=m,
        verification=verification,
        active_constraints=[],
        segment_times=problem.initial_segment_times if task else None,
    )


@pytest.fixture(scope="module")
def move(proto):
    return initial_solution(proto)


@pytest.fixture(scope="module")
def task():
    return initial_solution(load_problem("pick_and_place"))


@pytest.fixture(scope="module")
def motors():
    return initial_solution(load_problem("capaman_prototype_motors"))


@pytest.mark.parametrize("plan", ["move", "task", "motors"])
def test_a_scalar_time_is_the_matching_column_of_a_grid(plan, request):
    sol = request.getfixturevalue(plan)
    grid = np.linspace(0.0, sol.travel_time, 7)
    G = sol.sample(grid)
    for k in (0, 3, 6):
        S = sol.sample(float(grid[k]))
        assert S.t.shape == () and float(S.t) == grid[k]
        for name in ARRAYS:
            arr = getattr(S, name)
            assert arr.shape == getattr(G, name).shape[:1]
            np.testing.assert_allclose(
                arr, getattr(G, name)[:, k], rtol=1e-10, atol=1e-9
            )  # noise at rest
        assert (S.motor is None) == (G.motor is None)
        for name, v in (S.motor or {}).items():
            np.testing.assert_allclose(v, G.motor[name][:, k], rtol=1e-10, atol=1e-9)
    assert sol.sample(np.float64(grid[3])).alpha.shape == (3,)  # numpy scalars and 0-d arrays alike
    assert sol.sample(np.array(grid[3])).alpha.shape == (3,)
    assert sol.sample([grid[3]]).alpha.shape == (3, 1)  # a list is a grid, of one here


def test_the_default_grid_and_internal_callers_are_unchanged(move, proto):
    S = move.sample()
    np.testing.assert_array_equal(S.t, fine_grid(move.travel_time))
    T = sample_path(proto, "complete", proto.initial_path, fine_grid(move.travel_time))
    np.testing.assert_array_equal(S.tau, T.tau)
    U = sample(proto, "complete", proto.initial_control_points_rad, move.travel_time, S.t)
    np.testing.assert_array_equal(S.alpha, U.alpha)


@pytest.mark.parametrize(
    "t, shown",
    [
        ([], "t = []"),
        (np.array([]), "t = []"),
        (np.array([np.nan]), "t = nan"),
        ([0.0, np.inf], "t = inf"),
        (-np.inf, "t = -inf"),
        (np.nan, "t = nan"),
        ([[0.1]], "t: "),
        ("abc", "t = 'abc'"),
        ([0.1, None], "t = nan"),
    ],
)
def test_empty_and_non_finite_times_are_refused_by_name(move, t, shown):
    with pytest.raises(ValueError, match="^" + shown.replace("[", r"\[").replace("]", r"\]")):
        move.sample(t)
    with pytest.raises(ValueError, match="^t"):
        move.sample(t, hold=True)  # holding needs a time too


@pytest.mark.parametrize("plan", ["move", "task"])
def test_times_outside_the_plan_are_refused_naming_t_and_the_range(plan, request):
    sol = request.getfixturevalue(plan)
    Tt = sol.travel_time
    for t, shown in (
        (Tt + 1e-6, Tt + 1e-6),
        ([0.0, -1e-6], -1e-6),
        (np.array([0.0, 2 * Tt]), 2 * Tt),
        (-0.1, -0.1),
    ):
        with pytest.raises(ValueError, match=r"^t = (\S+): outside \[0, (\S+)\] s") as exc:
            sol.sample(t)
        assert str(exc.value).startswith(
            f"t = {shown!r}: outside [0, {Tt!r}] s"
        ) and "hold=True" in str(exc.value)


def test_rounding_at_the_ends_is_the_end_itself(move):
    Tt = move.travel_time
    S = move.sample([-1e-12, Tt + 1e-12])
    E = move.sample([0.0, Tt])
    np.testing.assert_array_equal(S.alpha, E.alpha)
    np.testing.assert_array_equal(S.tau, E.tau)


@pytest.mark.parametrize("rate", [0, 0.0, -1, -1000.0, float("inf"), float("nan"), None, "fast"])
def test_bad_rates_are_refused_by_name(move, rate):
    with pytest.raises(ValueError, match=f"^rate = {rate!r}: must be a finite frequency > 0"):
        move.sample(rate=rate)
    with pytest.raises(ValueError, match="^rate = "):
        fine_grid(move.travel_time, rate)
    with pytest.raises(ValueError, match="^rate = "):
        uniform_grid(move.travel_time, rate)


@pytest.mark.parametrize("T", [0.0, -1.0, float("nan"), float("inf")])
def test_a_grid_needs_a_positive_finite_time(T):
    with pytest.raises(ValueError, match="^travel_time = "):
        fine_grid(T)


@pytest.mark.parametrize("plan", ["move", "task", "motors"])
def test_hold_gives_the_end_states_at_rest_outside_the_plan(plan, request):
    sol = request.getfixturevalue(plan)
    Tt = sol.travel_time
    ends = sol.sample([0.0, Tt])
    H = sol.sample([-5.0, -1e-3, 0.0, Tt / 2, Tt, Tt + 1e-3, Tt + 60.0], hold=True)
    np.testing.assert_array_equal(H.t, [-5.0, -1e-3, 0.0, Tt / 2, Tt, Tt + 1e-3, Tt + 60.0])
    before, after = [0, 1], [5, 6]
    for cols, k in ((before, 0), (after, 1)):
        np.testing.assert_allclose(H.alpha[:, cols], ends.alpha[:, [k, k]], rtol=0, atol=1e-15)
        np.testing.assert_allclose(H.P[:, cols], ends.P[:, [k, k]], rtol=0, atol=1e-15)
        for name in ("dalpha", "ddalpha", "jerk", "power"):
            assert np.all(getattr(H, name)[:, cols] == 0.0), name
        # the plan is at rest at its ends: the held torque is the static one there
        np.testing.assert_allclose(H.tau[:, cols], ends.tau[:, [k, k]], rtol=1e-9, atol=1e-9)
    inside = sol.sample([0.0, Tt / 2, Tt])
    for name in ARRAYS:  # the same times, batched otherwise: rounding apart
        np.testing.assert_allclose(
            getattr(H, name)[:, 2:5], getattr(inside, name), rtol=1e-10, atol=1e-9
        )
    held = sol.sample(Tt + 1.0, hold=True)
    assert held.alpha.shape == (3,) and np.all(held.dalpha == 0.0)


def test_the_held_torque_is_the_static_torque_of_the_pose(move, proto):
    """Holding zeroes the rates before the torques are computed (not after)."""
    H = move.sample([-1.0, move.travel_time + 1.0], hold=True)
    static = actuator_torques(proto, H.alpha, np.zeros((3, 2)), np.zeros((3, 2)), "complete")
    np.testing.assert_allclose(H.tau, static, rtol=1e-12, atol=1e-12)
