"""The fine-grid checks only a task has, each on a solved plan tampered to break exactly
that check: continuity at a fly-through point (either side of the junction), rest at a
stop, the waypoints and platform targets, both bounds of a passage window, a cycle's wrap
in position, rate and acceleration. Then the ``hull`` group (derived control points of a
fly-through end held in the crank box) and the time scaling of the junction states
(``NLP.pack`` then ``NLP.control_points`` gives the plan back, segment times far from 1 s).

A tamper moves control points so that only one derivative at one end changes: the end
states of a cubic clamped spline are p0 (angle), b1 . (p0, p1) / T (rate) and
b2 . (p0, p1, p2) / T^2 (acceleration), so shifting p2 alone changes the acceleration
alone, and shifting p1 with p2 moved by -b2_1/b2_2 of it changes the rate alone.
"""

from __future__ import annotations

import numpy as np
import pytest

from capaman_nlp import load_problem
from capaman_nlp.model.bspline import ClampedBSpline
from capaman_nlp.model.timeline import Timeline
from capaman_nlp.planning.planner import Planner
from capaman_nlp.planning.verify import verify

DELTA = 1e-5  # rad: a tamper 1e4 x above every task tolerance, far inside every limit


@pytest.fixture(scope="module")
def task():
    return load_problem("pick_and_place")


@pytest.fixture(scope="module")
def task_planner(task):
    return Planner(task, "complete")


@pytest.fixture(scope="module")
def planned(task, task_planner):
    sol = task_planner.solve(task)  # from the initial task
    assert sol.ok, (sol.status, sol.verification.violated)
    return sol


@pytest.fixture(scope="module")
def flying_task(task):
    """The pick-and-place cycle flying through its start: the wrap has v, a != 0."""
    return task.replace({"trajectory.rest_at_start": False})


@pytest.fixture(scope="module")
def flying_planner(flying_task):
    return Planner(flying_task, "complete")


@pytest.fixture(scope="module")
def flying(flying_task, flying_planner):
    sol = flying_planner.solve(flying_task)
    assert sol.ok, (sol.status, sol.verification.violated)
    first = sol.path.ends(0)[0]
    assert np.abs(first[1]).max() > 0.1 and np.abs(first[2]).max() > 1.0  # it really flies through
    return sol


def check(problem, sol, cp=None, times=None):
    """Verify control points (S, 3, n) and segment times (S,) (default: the plan's) against
    ``problem``, with E's quadrature taken equal to the grid's, so the energy check is
    never what a tamper breaks.
    """
    cp = sol.control_points if cp is None else cp
    times = sol.segment_times if times is None else times
    first = verify(problem, sol.model, cp, times, 0.0)
    return verify(problem, sol.model, cp, times, first.energy_fine_grid_J)


def basis(n: int, u: float, order: int) -> np.ndarray:
    return ClampedBSpline(n, 3).basis_matrix(np.array([u]), order)[0]


def tampered(
    sol,
    seg: int,
    end: str,
    what: str,
    leg: int = 1,
    delta: float = DELTA,
    cp: np.ndarray | None = None,
) -> np.ndarray:
    """The plan's control points (or ``cp``) with segment ``seg``'s ``end`` ("start" or
    "end") changed in ``what`` ("angle": p0, p1, p2 all moved; "rate": p1 and p2 so that
    a stays; "acceleration": p2) of one leg.
    """
    cp = np.array(sol.control_points if cp is None else cp, dtype=float)
    n = cp.shape[2]
    idx, u = ([0, 1, 2], 0.0) if end == "start" else ([n - 1, n - 2, n - 3], 1.0)
    b2 = basis(n, u, 2)
    if what == "angle":
        cp[seg, leg, idx] += delta
    elif what == "rate":
        cp[seg, leg, idx[1]] += delta
        cp[seg, leg, idx[2]] -= delta * b2[idx[1]] / b2[idx[2]]
    else:
        cp[seg, leg, idx[2]] += delta
    return cp


def end_state(cp, times, seg: int, end: str):
    path = Timeline.of(cp, times)
    return path.ends(seg)[0 if end == "start" else 1]


def jump(sol, seg: int, end: str, what: str, cp: np.ndarray) -> float:
    """The change [rad, rad/s or rad/s^2] of the tampered end's state, by hand: delta times
    the basis derivative of the moved point (p0 and p1 (b1, b2 rows) or p2 alone).
    """
    n, T = cp.shape[2], sol.segment_times[seg]
    idx, u = ([0, 1, 2], 0.0) if end == "start" else ([n - 1, n - 2, n - 3], 1.0)
    if what == "angle":
        return DELTA
    if what == "rate":
        return abs(basis(n, u, 1)[idx[1]]) * DELTA / T
    return abs(basis(n, u, 2)[idx[2]]) * DELTA / T**2


# ------------------------------------------------------------------- the plans pass
def test_the_untampered_plans_pass_every_task_check(task, planned, flying_task, flying):
    for problem, sol in ((task, planned), (flying_task, flying)):
        v = check(problem, sol)
        assert v.violated == [], v.violated
        assert max(v.task.values()) < 1e-9, v.task


def test_each_tamper_changes_only_what_it_says(planned):
    """The tampers themselves (module doc): one derivative of one end, the rest unchanged."""
    times = planned.segment_times
    for seg, end in ((0, "end"), (1, "start"), (2, "end")):
        before = end_state(planned.control_points, times, seg, end)
        for d, what in enumerate(("angle", "rate", "acceleration")):
            cp = tampered(planned, seg, end, what)
            after = end_state(cp, times, seg, end)
            for k in range(3):
                change = float(np.abs(after[k] - before[k]).max())
                if k == d:
                    assert change == pytest.approx(jump(planned, seg, end, what, cp), rel=1e-6), (
                        seg,
                        end,
                        what,
                    )
                else:  # p0, p1, p2 moved together keep v and a
                    assert change < 1e-9 * max(1.0, float(np.abs(before[k]).max())), (
                        seg,
                        end,
                        what,
                        k,
                    )


# --------------------------------------------------------- continuity at a fly-through
@pytest.mark.parametrize(
    "seg, end", [(0, "end"), (1, "start")], ids=["arriving-side", "leaving-side"]
)
@pytest.mark.parametrize("what", ["rate", "acceleration"])
def test_a_jump_at_a_fly_through_point_is_flagged(task, planned, seg, end, what):
    """Point 1 (lift) is flown through: one side of it changed in rate or acceleration
    alone breaks continuity (the two sides compared, relative to max(1, |left side|)).
    """
    assert not task.task_points[1].rest
    cp = tampered(planned, seg, end, what)
    v = check(task, planned, cp)
    assert v.violated == ["continuity"]
    d = 1 if what == "rate" else 2
    left = end_state(cp, planned.segment_times, 0, "end")[d]
    expected = jump(planned, seg, end, what, cp) / max(1.0, float(np.abs(left).max()))
    assert v.task["continuity"] == pytest.approx(expected, rel=1e-6)


# ------------------------------------------------------------------- rest at a stop
@pytest.mark.parametrize(
    "seg, end", [(1, "end"), (2, "start")], ids=["arriving-side", "leaving-side"]
)
@pytest.mark.parametrize("what", ["rate", "acceleration"])
def test_motion_at_a_stop_is_flagged(task, planned, seg, end, what):
    """Point 2 (place) is a stop with v = a = 0 (trajectory.boundary: acceleration)."""
    assert task.task_points[2].rest and task.trajectory.fixed_ends == 3
    cp = tampered(planned, seg, end, what)
    v = check(task, planned, cp)
    assert v.violated == ["stops"]
    assert v.task["stops"] == pytest.approx(jump(planned, seg, end, what, cp), rel=1e-6)


# ------------------------------------------------------ waypoints and platform targets
def test_a_stop_moved_off_its_platform_target_is_flagged(task, planned):
    """Both sides of the place stop moved together (still at rest, still continuous)."""
    delta = 1e-4  # rad: moves the platform centre by about b delta / 3 = 2.7 um
    cp = tampered(
        planned,
        2,
        "start",
        "angle",
        delta=delta,
        cp=tampered(planned, 1, "end", "angle", delta=delta),
    )
    v = check(task, planned, cp)
    assert sorted(v.violated) == ["platform_targets", "waypoints"]
    assert v.task["waypoints_rad"] == pytest.approx(delta, rel=1e-6)
    assert 1e-6 < v.task["waypoints_m"] < 1e-5


def test_a_fly_through_point_missed_on_one_side_is_flagged(task, planned):
    cp = tampered(planned, 1, "start", "angle")
    v = check(task, planned, cp)
    assert "waypoints" in v.violated and v.task["waypoints_rad"] == pytest.approx(DELTA, rel=1e-6)


# ------------------------------------------------------------------ passage windows
@pytest.mark.parametrize("scale, side", [(0.65, "early"), (1.3, "late")])
def test_a_passage_window_is_checked_on_both_bounds(task, planned, scale, side):
    """The first two segments' times scaled by the same factor: the place stop is reached
    earlier or later, while every junction stays continuous (rates scale by 1/c on both
    sides of the lift point, accelerations by 1/c^2) and the stop stays at rest.
    """
    lo, hi = 0.3, 0.5
    windowed = task.replace({"trajectory.waypoints.1.time_s": [lo, hi]})
    arrive = planned.waypoint_times[2]
    assert lo < arrive < hi and check(windowed, planned).violated == []
    times = planned.segment_times.copy()
    times[:2] *= scale
    v = check(windowed, planned, times=times)
    assert v.violated == ["windows"], side
    new = scale * (planned.segment_times[0] + planned.segment_times[1])
    assert (new < lo) if side == "early" else (new > hi)
    assert v.task["windows_s"] == pytest.approx(lo - new if side == "early" else new - hi, rel=1e-9)


# -------------------------------------------------------------------- a cycle's wrap
@pytest.mark.parametrize("what", ["angle", "rate", "acceleration"])
def test_a_cycle_that_does_not_wrap_is_flagged(flying_task, flying, what):
    """The end of the last segment changed in one derivative: the cycle's end state no
    longer equals its start state (relative to max(1, |start state|)). The start is flown
    through, so no rest check sees it; a moved end pose is also the end check's.
    """
    assert not flying_task.task_points[0].rest and flying_task.trajectory.cycle
    last = flying_task.segments - 1
    cp = tampered(flying, last, "end", what)
    v = check(flying_task, flying, cp)
    assert sorted(v.violated) == (["cycle_wrap", "end"] if what == "angle" else ["cycle_wrap"])
    d = {"angle": 0, "rate": 1, "acceleration": 2}[what]
    first = flying.path.ends(0)[0][d]
    expected = jump(flying, last, "end", what, cp) / max(1.0, float(np.abs(first).max()))
    assert v.task["cycle_wrap"] == pytest.approx(expected, rel=1e-6)


# ---------------------------------------------- the hull of derived control points
@pytest.fixture(scope="module")
def near_limit():
    """A move with a fly-through point 0.5 deg above leg 1's lower limit (60 deg), passed
    upwards: the arriving segment's derived points p_{n-2} = P - v T / 3 (n - 3) and
    p_{n-3} would drop below 60 deg for any useful rate; the hull group holds them.
    """
    p = load_problem("capaman_prototype").replace(
        {
            "trajectory.start_deg": [60.0, 60.0, 85.0],
            "trajectory.end_deg": [85.0, 75.0, 95.0],
            "trajectory.waypoints": [{"alpha_deg": [60.5, 68.0, 90.0]}],
        }
    )
    assert p.limits.alpha_deg[0] == (60, 90)
    return p


def test_derived_control_points_next_to_a_waypoint_stay_in_the_crank_box(near_limit):
    sol = Planner(near_limit, "complete").solve(near_limit)
    assert sol.ok, (sol.status, sol.verification.violated)
    cp, lim = sol.control_points, near_limit.alpha_limits_rad
    n = cp.shape[2]
    # free points are bounds (exact); derived ones are hull rows, met to IPOPT's tol (1e-8 rad here)
    tol = 1e-7
    assert np.all(cp >= lim[None, :, :1] - tol) and np.all(cp <= lim[None, :, 1:] + tol)
    arriving = cp[0, 0, n - 3 : n - 1]  # derived points of segment 1's fly-through end
    assert arriving.min() == pytest.approx(lim[0, 0], abs=tol)  # held at 60 deg: it binds
    v_way = sol.path.ends(0)[1][1][0]
    assert v_way > 0.05  # the point is still passed upwards, rad/s
    hull = [c for c in sol.active_constraints if c.kind == "hull"]
    assert [c.name for c in hull] == ["limits.alpha_deg.0.0"] and hull[0].df_dlimit > 0


def test_the_dwell_sits_on_the_time_axis_the_checks_sample(task, planned):
    """The 1 kHz grid runs over motion and dwell alike: during the place stop's 0.2 s the
    plan rests at the place pose, and the last segment starts when the dwell ends, its
    spline on its own u = (t - start) / T.
    """
    from capaman_nlp.model.bspline import evaluate

    T, w = planned.segment_times, task.dwells
    assert w[2] == 0.2 and w[0] == w[1] == w[3] == 0.0
    reach = T[0] + T[1]
    dwell = reach + np.linspace(0.0, 0.2, 11)
    S = planned.sample(dwell)
    assert (
        np.abs(S.dalpha).max() < 1e-12
        and np.abs(S.alpha - task.task_points[2].alpha[:, None]).max() < 1e-12
    )
    local = np.linspace(0.0, T[2], 7)
    S = planned.sample(reach + 0.2 + local)
    want = evaluate(
        ClampedBSpline(planned.control_points.shape[2], 3), planned.control_points[2], T[2], local
    )
    for got, ref in zip((S.alpha, S.dalpha, S.ddalpha), want):
        np.testing.assert_allclose(got, ref, rtol=1e-9, atol=1e-9)
    assert planned.travel_time == pytest.approx(T.sum() + 0.2, rel=1e-12)


# ------------------------------------------------ junction states and time scaling
@pytest.mark.parametrize("which", ["task", "flying"])
def test_pack_then_unpack_gives_the_plan_back(which, planned, task_planner, flying, flying_planner):
    """The junction states are read off the control points as rates cp b1 / T and
    accelerations cp b2 / T^2: with segment times far from 1 s a missing power of T
    would change every derived control point.
    """
    sol, pl = (planned, task_planner) if which == "task" else (flying, flying_planner)
    nlp = pl.nlp
    T = sol.segment_times
    assert np.all(np.abs(T - 1.0) > 0.5), T
    p = nlp.with_problem(sol.problem)[0]
    x = nlp.pack(sol.control_points, T, p)
    cp, times = nlp.plan_of(x, p)
    assert np.array_equal(times, T)
    assert np.abs(cp - sol.control_points).max() < 1e-12
    # and the junction states are the plan's own rates and accelerations [rad/s, rad/s^2]
    states = x[nlp.blocks.slice("va")].reshape(3, -1)
    k = 1 if which == "task" else 0  # the segment leaving the first junction
    start = sol.path.ends(k)[0]
    assert states[:, 0] == pytest.approx(start[1], rel=1e-12, abs=1e-12)
    assert states[:, 1] == pytest.approx(start[2], rel=1e-12, abs=1e-9)
