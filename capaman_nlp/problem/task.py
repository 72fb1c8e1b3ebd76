"""A task: the start, the waypoints and the end (or the start again, for a cycle) as
crank poses, and what the motion does at each of them.

Points 0 .. S bound the S segments of the task. Each point is a *rest* (the task stops:
v = 0, a = 0 with ``trajectory.boundary: acceleration``; the start and end of an open
task, every ``stop: true`` waypoint, the start of a cycle unless ``rest_at_start: false``)
or a *fly-through* point (rate and acceleration continuous). Platform-space points
(``start_m``, ``end_m``, ``platform_m``) become crank angles by inverse kinematics, from
the points before them (the nearest known poses), then from seeds spread over the crank
box; an unreachable one raises a ProblemError naming it.

Run-in (``trajectory.run_in``, a cycle that flies through its start, K =
``trajectory.periods``): the points are those of the motion that executes K periods,
start (rest), w_1 .. w_m, start (flown through), w_1 .. w_m, ..., w_m, start (rest): the
run-in from rest to w_1 takes the place of period 1's first segment, the run-out from
w_m to rest that of period K's last, K S segments in all (S = m + 1 the cycle's). Every
visit of a cycle point shares its junction state, and every repeated segment equals its
first occurrence (:func:`period_repeats`, the NLP's ``period`` rows), so the periods
between are one periodic cycle, C2 at every join. A waypoint's ``time_s`` window bounds
its first passage.

Initial task (what f is normalised by, and the default start of the solve): straight
lines between consecutive points, at rest at every point, the segment times
``trajectory.initial_time`` split in proportion to each segment's crank distance
max_i |alpha_i(k+1) - alpha_i(k)|.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from .poses import pose_check
from .targets import resolve_platform_target

#: Control points a fly-through end of a segment fixes: the point and the two that carry
#: the junction's rate and acceleration.
FLY_FIXED = 3
#: Least crank travel of a segment [rad] (0.057 deg): a shorter one would get a vanishing
#: initial time (the split is by crank distance) and a jerk reference J0 that means nothing.
MIN_MOVE = 1e-3
#: The shortest segment of a task [s] (a bound of the NLP, and of what time windows can ask).
MIN_SEGMENT_TIME = 1e-3


@dataclass(frozen=True)
class TaskPoint:
    """A resolved point of a task: crank angles ``alpha`` (3,) [rad], ``rest`` or fly
    through, ``dwell`` [s] at a rest, the passage-time ``window`` [s] ((-inf, inf) when
    free), the platform target ``target_m`` (3,) [m] if given that way, and its ``key``.
    """

    alpha: np.ndarray
    rest: bool
    dwell: float
    window: tuple[float, float]
    target_m: np.ndarray | None
    key: str


def _target(platform_m: Any) -> np.ndarray | None:
    """A platform-space target [m] as an array, or None for a point given in crank angles."""
    return None if platform_m is None else np.array(platform_m, dtype=float)


def _resolved(problem: Any, key: str, deg: Any, target: Any, seeds: list[np.ndarray]) -> np.ndarray:
    if target is None:
        return np.radians(np.asarray(deg, dtype=float))
    return resolve_platform_target(problem, key, target, np.array(seeds) if seeds else None)


def resolve_points(problem: Any) -> tuple[TaskPoint, ...]:
    """The task's points (module doc), every pose checked; the problem's ``start_deg`` and
    ``end_deg`` must already be resolved (:meth:`Problem.__post_init__` does it).
    """
    t = problem.trajectory
    free = (-np.inf, np.inf)
    points = [
        TaskPoint(
            problem.start_rad,
            not t.cycle or t.rest_at_start,
            0.0,
            free,
            _target(t.start_m),
            "trajectory.start_deg",
        )
    ]
    seeds = [problem.start_rad]
    for w in t.waypoints:
        key = f"{w.key}.{'platform_m' if w.alpha_deg is None else 'alpha_deg'}"
        alpha = _resolved(problem, key, w.alpha_deg, w.platform_m, list(reversed(seeds)))
        check_point(problem, key, alpha)
        seeds.append(alpha)
        points.append(
            TaskPoint(alpha, w.stop, w.dwell_s, w.time_s or free, _target(w.platform_m), key)
        )
    if t.run_in:
        points = _run_in_points(points, t.run_in_periods)
    elif t.cycle:  # the end is the start again
        points.append(dataclasses.replace(points[0], key="trajectory.end_deg"))
    else:
        points.append(
            TaskPoint(problem.end_rad, True, 0.0, free, _target(t.end_m), "trajectory.end_deg")
        )
    for a, b in zip(points[:-1], points[1:]):
        if np.max(np.abs(b.alpha - a.alpha)) < MIN_MOVE:
            raise ProblemError(
                b.key,
                np.degrees(b.alpha).round(6).tolist(),
                f"is within {np.degrees(MIN_MOVE):.2g} deg of the point before it: "
                "a segment must move",
            )
    return tuple(points)


def _run_in_points(cycle: list[TaskPoint], periods: int) -> list[TaskPoint]:
    """The points of a run-in plan of ``periods`` periods (module doc) from the cycle's
    start (flown through) and waypoints; later passages of a waypoint have no window.
    """
    free = (-np.inf, np.inf)
    later = [dataclasses.replace(p, window=free) for p in cycle]
    rest = dataclasses.replace(cycle[0], rest=True)
    return [
        rest,
        *cycle[1:],
        *later * (periods - 1),
        dataclasses.replace(rest, key="trajectory.end_deg"),
    ]


def period_repeats(points: int, periods: int) -> list[tuple[int, int]]:
    """(k, first) for every segment k of a run-in plan of ``points`` points and ``periods``
    periods (module doc) that repeats an earlier segment ``first`` of the same cycle
    segment; none without a run-in (``periods`` = 0).
    """
    if periods <= 0:
        return []
    S = (points - 1) // periods  # the cycle's segments
    first: dict[int, int] = {}
    out = []
    for k in range(1, points - 2):  # the run-in (0) and the run-out repeat nothing
        if k % S in first:
            out.append((k, first[k % S]))
        else:
            first[k % S] = k
    return out


def check_times(
    points: tuple[TaskPoint, ...], time_limits: tuple[float, float], least: float
) -> None:
    """Refuse passage windows and dwells no plan can meet, before any solve.

    The task reaches point j at t_j = t_(j-1) + dwell_(j-1) + T_j with every segment time
    T_j >= ``least`` [s], so the earliest arrival is E_j = max(E_(j-1) + dwell_(j-1) +
    least, lo_j) from E_0 = 0; a window whose hi is below E_j, or an end (with its dwell)
    later than ``limits.time``'s upper bound, cannot be met.

    Raises:
        ProblemError: naming the window (``trajectory.waypoints.K.time_s``) or ``limits.time``.
    """
    earliest = 0.0
    for prev, pt in zip(points[:-1], points[1:]):
        earliest = max(earliest + prev.dwell + least, pt.window[0])
        if earliest > pt.window[1]:
            key = pt.key.rsplit(".", 1)[0] + ".time_s"
            raise ProblemError(
                key,
                list(pt.window),
                f"cannot be met: the task reaches this point at {earliest:.6g} s "
                "at the earliest (the windows and dwells before it)",
            )
    end = earliest + points[-1].dwell
    if end > time_limits[1]:
        raise ProblemError(
            "limits.time",
            list(time_limits),
            f"cannot be met: the task's windows and dwells end it at {end:.6g} s at the earliest",
        )


def resolve_end(problem: Any, end: str) -> np.ndarray:
    """Crank angles [rad] of ``start`` or ``end`` given in platform space
    (``start_m``, ``end_m``).
    """
    t = problem.trajectory
    seeds = (
        []
        if end == "start" or t.start_deg is None
        else [np.radians(np.asarray(t.start_deg, dtype=float))]
    )
    return resolve_platform_target(
        problem, f"trajectory.{end}_m", getattr(t, f"{end}_m"), np.array(seeds) if seeds else None
    )


def check_point(problem: Any, key: str, alpha: np.ndarray) -> None:
    """A waypoint's crank angles lie in the box and its pose exists."""
    box = problem.limits.alpha_deg
    for i, (v, (lo, hi)) in enumerate(zip(np.degrees(alpha), box)):
        if not lo - 1e-9 <= v <= hi + 1e-9:
            raise ProblemError(
                f"{key}.{i}", float(v), f"outside limits.alpha_deg.{i} = [{lo}, {hi}]"
            )
    pose_check(problem, alpha, key, strokes=False)


def fixed_counts(rests: list[bool], rest_fixed: int, cycle: bool) -> list[int]:
    """Control points each point fixes on its side of a segment: ``rest_fixed`` (3 for
    v = a = 0, 2 for v = 0) at a rest, :data:`FLY_FIXED` at a fly-through point, and 3 at
    the rest where a cycle wraps, whose acceleration must be continuous (0 on both sides).
    """
    last = len(rests) - 1
    return [
        FLY_FIXED if not r else 3 if cycle and k in (0, last) else rest_fixed
        for k, r in enumerate(rests)
    ]


def segment_ends(
    points: tuple[TaskPoint, ...], rest_fixed: int, cycle: bool = False
) -> list[tuple[int, int]]:
    """(left, right) control points fixed by each segment's two ends (:func:`fixed_counts`)."""
    fixed = fixed_counts([p.rest for p in points], rest_fixed, cycle)
    return [(fixed[k], fixed[k + 1]) for k in range(len(points) - 1)]


def initial_segment_times(points: tuple[TaskPoint, ...], total: float) -> np.ndarray:
    """(S,) initial segment times [s]: ``total`` split by crank distance (module doc)."""
    d = np.array([np.max(np.abs(b.alpha - a.alpha)) for a, b in zip(points[:-1], points[1:])])
    return total * d / d.sum()


def initial_control_points(
    points: tuple[TaskPoint, ...], n: int, rest_fixed: int, cycle: bool = False
) -> np.ndarray:
    """(S, 3, n) control points [rad] of the initial task: straight lines, each end held
    (its fixed control points at the point), the free ones evenly spaced between.
    """
    out = []
    for (left, right), a, b in zip(
        segment_ends(points, rest_fixed, cycle), points[:-1], points[1:]
    ):
        inner = np.linspace(0.0, 1.0, n - (left - 1) - (right - 1))[:, None]
        pts = a.alpha + inner * (b.alpha - a.alpha)
        out.append(np.vstack([a.alpha] * (left - 1) + [pts] + [b.alpha] * (right - 1)).T)
    return np.array(out)
