"""What a task's result files add: the segments in ``solution.json`` and the per-segment
table of ``summary.md`` (with the energy per cycle and cycles per hour of a cycle, and
what a run-in plan executes).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.sampling import energy_integrand
from ..records import Solution


def segments_dict(sol: Solution) -> list[dict[str, Any]]:
    """``solution.json``'s ``segments``: control points [rad], knots, degree and time [s] of
    each segment in order (one for a single move).
    """
    path = sol.path
    return [
        {
            "control_points_rad": cp.tolist(),
            "knots": np.asarray(sol.knots).tolist(),
            "degree": sol.degree,
            "travel_time": float(T),
        }
        for cp, T in zip(path.control_points, path.times)
    ]


def segment_rows(sol: Solution) -> list[dict[str, float]]:
    """Per segment: start and duration [s], E [J] (the objective's energy, on the 1 kHz
    grid), max |tau| [N m] and max |jerk| [rad/s^3]; then each dwell as its own row.
    """
    path, S = sol.path, sol.sample()
    mode = sol.problem.objective.energy
    p = energy_integrand(S, mode).sum(axis=0)
    rows = []
    for k, (T, t0) in enumerate(zip(path.times, path.starts)):
        m = (S.t >= t0 - 1e-12) & (S.t <= t0 + T + 1e-12)
        rows.append(
            {
                "segment": k + 1,
                "start": float(t0),
                "duration": float(T),
                "E": float(np.trapezoid(p[m], S.t[m])),
                "tau": float(np.abs(S.tau[:, m]).max()),
                "jerk": float(np.abs(S.jerk[:, m]).max()),
            }
        )
    return rows


def task_lines(sol: Solution) -> list[str]:
    """summary.md's task section: the points reached, the segments, a cycle's rate."""
    pr = sol.problem
    if not pr.is_task:
        return []
    pts = pr.task_points
    lines = [
        "## Task",
        "",
        "| point | reached at [s] | crank angles [deg] | kind |",
        "| :-- | --: | :-- | :-- |",
    ]
    for pt, t in zip(pts, sol.waypoint_times):
        kind = (f"stop, dwell {pt.dwell:g} s" if pt.dwell else "rest") if pt.rest else "fly-through"
        lines.append(
            f"| {pt.key} | {t:.4f} | {np.round(np.degrees(pt.alpha), 3).tolist()} | {kind} |"
        )
    lines += [
        "",
        "| segment | start [s] | duration [s] | E [J] | max abs tau [N m] | "
        "max abs jerk [rad/s^3] |",
        "| --: | --: | --: | --: | --: | --: |",
    ]
    lines += [
        f"| {r['segment']} | {r['start']:.4f} | {r['duration']:.4f} | {r['E']:.4g} | "
        f"{r['tau']:.4g} | {r['jerk']:.4g} |"
        for r in segment_rows(sol)
    ]
    lines.append("")
    if pr.trajectory.run_in:
        lines += [run_in_line(sol), ""]
    elif pr.trajectory.cycle:
        lines += [
            f"Cycle: {sol.travel_time:.4f} s (dwell {pr.dwell_time:g} s included), energy per "
            f"cycle E = {sol.optimal.E:.5g} J, {3600.0 / sol.travel_time:.1f} cycles per hour, "
            f"{sol.optimal.E / sol.travel_time:.4g} W on average.",
            "",
        ]
    return lines


def run_in_line(sol: Solution) -> str:
    """A run-in plan in words: the whole motion f counts, and one period of its periodic part."""
    pr, path = sol.problem, sol.path
    K, S = pr.trajectory.run_in_periods, pr.segments // pr.trajectory.run_in_periods
    period = (
        f" One period of the periodic part (segments 2 to {S + 1}): "
        f"{float(path.arrivals[S + 1] - path.arrivals[1]):.4f} s."
        if K >= 2
        else ""
    )
    return (
        f"Run-in plan: from rest at the start, {K} period(s) of the cycle, to rest at the start "
        f"(the run-in is segment 1, the run-out segment {pr.segments}): {sol.travel_time:.4f} s "
        f"(dwells {pr.dwell_time:g} s included), E = {sol.optimal.E:.5g} J, both in f.{period}"
    )
