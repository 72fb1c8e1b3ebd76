"""Checks only a task has: waypoints met, C2 at fly-through points, rest at the stops,
passage-time windows, and a cycle's start and end states agreeing (for a run-in plan: its
periods agreeing, every repeated segment equal to its first occurrence).

Every number is taken from the plan's own splines at the junctions (the segments' end
states), in SI units; a single move has none of these checks.
"""

from __future__ import annotations

import numpy as np

from ..model.kinematics import platform_pose
from ..model.timeline import Timeline
from ..problem import Problem
from ..problem.task import period_repeats

#: Tolerances (SI): waypoint angles [rad] and platform targets [m], continuity (relative
#: to max(1, |v|) in rad/s and rad/s^2), rest [rad/s, rad/s^2], windows [s]: 1 us, the NLP's
#: constraint tolerance on a time (the others hold by construction).
TASK_TOL = {
    "waypoint_rad": 1e-9,
    "waypoint_m": 1e-6,
    "continuity": 1e-9,
    "stop": 1e-9,
    "window_s": 1e-6,
}


def task_checks(
    problem: Problem, path: Timeline
) -> tuple[dict[str, float], list[tuple[str, float, float]]]:
    """(the task fields of :class:`~capaman_nlp.records.Verification`, their checks)."""
    pts = problem.task_points
    S = len(path.times)
    arrive = path.arrivals
    ends = [path.ends(k) for k in range(S)]  # (start states, end states) per segment
    way_rad = way_m = cont = stop = window = 0.0
    for j in range(1, S):
        pt, (left, right) = pts[j], (ends[j - 1][1], ends[j][0])
        way_rad = max(
            way_rad,
            float(np.abs(left[0] - pt.alpha).max()),
            float(np.abs(right[0] - pt.alpha).max()),
        )
        if pt.target_m is not None:
            way_m = max(
                way_m, float(np.abs(platform_pose(problem, left[0])[0] - pt.target_m).max())
            )
        if pt.rest:
            need = problem.trajectory.fixed_ends  # 3: v = a = 0, 2: v = 0
            stop = max(
                stop, *(float(np.abs(s[d]).max()) for s in (left, right) for d in range(1, need))
            )
        else:
            cont = max(
                cont,
                *(
                    float(np.abs(left[d] - right[d]).max() / max(1.0, float(np.abs(left[d]).max())))
                    for d in (1, 2)
                ),
            )
        lo, hi = pt.window
        window = max(window, lo - arrive[j], arrive[j] - hi, 0.0)
    wrap = _wrap(problem, path, ends)
    fields = {
        "waypoints_rad": way_rad,
        "waypoints_m": way_m,
        "continuity": cont,
        "stops": stop,
        "windows_s": window,
        "cycle_wrap": wrap,
    }
    checks = [
        ("waypoints", way_rad, TASK_TOL["waypoint_rad"]),
        ("platform_targets", way_m, TASK_TOL["waypoint_m"]),
        ("continuity", cont, TASK_TOL["continuity"]),
        ("stops", stop, TASK_TOL["stop"]),
        ("windows", window, TASK_TOL["window_s"]),
        ("cycle_wrap", wrap, TASK_TOL["continuity"]),
    ]
    return fields, checks


def _wrap(
    problem: Problem, path: Timeline, ends: list[tuple[list[np.ndarray], list[np.ndarray]]]
) -> float:
    """A cycle's wrap: its end state against its start state (relative, as continuity); a
    run-in plan's periods: each repeated segment's control points [rad] and time [s]
    against its first occurrence's (0 for an open task).
    """
    t = problem.trajectory
    if t.run_in:
        repeats = period_repeats(len(path.times) + 1, t.run_in_periods)
        return max(
            (
                max(
                    float(np.abs(path.control_points[k] - path.control_points[j]).max()),
                    abs(float(path.times[k] - path.times[j])),
                )
                for k, j in repeats
            ),
            default=0.0,
        )
    if not t.cycle:
        return 0.0
    first, last = ends[0][0], ends[-1][1]
    return max(
        float(np.abs(first[d] - last[d]).max() / max(1.0, float(np.abs(first[d]).max())))
        for d in range(3)
    )
