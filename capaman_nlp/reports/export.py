"""Plans in the shapes controllers read: a ROS ``trajectory_msgs/JointTrajectory`` and CSV.

``joint_trajectory(sol, t)`` returns plain data shaped like the ROS message (no ROS
dependency): ``joint_names`` and ``points``, each with ``positions`` [rad], ``velocities``
[rad/s], ``accelerations`` [rad/s^2], ``effort`` [N m] and ``time_from_start``
(``sec``, ``nanosec``). The samples keep the requested period 1/rate exactly and end with
one shorter step at Tt (:func:`export_times`; ``exact_end_rate`` rounds the rate instead,
so that Tt is a whole number of steps); a task's arrivals at its points and the ends of its
dwells are samples too. Beside the samples, ``spline.json`` holds the plan itself (knots,
control points, degree per segment, :func:`spline_data`), ready for
``scipy.interpolate.BSpline`` and Drake's ``BsplineTrajectory``.

Every exported file says the plan's status (a key of the JSON, the first line of the CSV,
the GIF's title); a plan that is not ok is exported only when asked (``force``), and at
most :data:`MAX_SAMPLES` samples are written.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..model.sampling import fine_grid, uniform_grid
from ..records import Solution
from .loading import load_solution
from .output import atomic_dir, dump_json
from .safety import MARKERS
from .solution_files import trajectory_csv

FORMATS = ("joint-trajectory", "csv", "gif")
MAX_SAMPLES = 200_000  # 200 s at 1 kHz: a controller's plan, not a data set
JOINT_NAMES = ["crank_1", "crank_2", "crank_3"]


def event_times(sol: Solution) -> list[float]:
    """A task's arrivals at its points and the ends of its dwells [s] (a single move: none)."""
    if not sol.problem.is_task:
        return []
    path = sol.path
    return sorted({round(float(x), 12) for x in (*path.arrivals, *path.starts)} - {0.0})


def export_times(
    sol: Solution, rate: float, exact_end_rate: bool = False
) -> tuple[np.ndarray, dict[str, Any]]:
    """Sample times [s] of an export and how they were chosen (``export.json``'s ``timing``).

    By default t = 0, 1/rate, 2/rate, ... and Tt itself, so every step but the last is the
    requested period; a task's :func:`event_times` are added (a grid time within 1 ns of one
    gives way to it). With ``exact_end_rate`` Tt is cut into equal steps as close to
    1/rate as a whole number allows (the rate written is then that one).
    """
    if exact_end_rate:
        t, used = uniform_grid(sol.travel_time, rate)
        return t, {"rate_hz": used, "period_s": 1.0 / used, "exact_end_rate": True, "events_s": []}
    grid, events = fine_grid(sol.travel_time, rate), np.array(event_times(sol))
    if events.size:
        near = np.min(np.abs(grid[:, None] - events[None, :]), axis=1) <= 1e-9
        grid = np.union1d(grid[~near], events)
    last = float(grid[-1] - grid[-2]) if grid.size > 1 else 0.0
    return grid, {
        "rate_hz": float(rate),
        "period_s": 1.0 / rate,
        "last_step_s": last,
        "exact_end_rate": False,
        "events_s": events.tolist(),
    }


def joint_trajectory(sol: Solution, t: np.ndarray, timing: dict[str, Any]) -> dict[str, Any]:
    """The plan at times ``t`` [s] as a ``trajectory_msgs/JointTrajectory``-shaped mapping
    (see module doc); ``timing`` from :func:`export_times`.
    """
    S = sol.sample(t)
    points = []
    for k, tk in enumerate(S.t):
        ns = int(round(float(tk) * 1e9))
        points.append(
            {
                "positions": S.alpha[:, k].tolist(),
                "velocities": S.dalpha[:, k].tolist(),
                "accelerations": S.ddalpha[:, k].tolist(),
                "effort": S.tau[:, k].tolist(),
                "time_from_start": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000},
            }
        )
    return {
        "header": {"frame_id": "base"},
        "status": sol.status.value,
        "ok": sol.ok,
        "joint_names": JOINT_NAMES,
        "points": points,
        "rate_hz": timing["rate_hz"],
        "timing": timing,
        "units": {
            "positions": "rad",
            "velocities": "rad/s",
            "accelerations": "rad/s^2",
            "effort": "N m",
        },
    }


def spline_data(sol: Solution) -> dict[str, Any]:
    """The plan as its splines: per segment the knots in time [s] (absolute, from the task's
    start), the control points [rad] (n rows of the three cranks) and the degree; between
    segments the plan rests for the dwells. Each segment loads as::

        scipy.interpolate.BSpline(seg["knots_s"], seg["control_points_rad"], data["degree"])
        pydrake.trajectories.BsplineTrajectory(
            pydrake.math.BsplineBasis(data["order"], seg["knots_s"]),
            [np.array(c).reshape(3, 1) for c in seg["control_points_rad"]])
    """
    path = sol.path
    segments = [
        {
            "t_start_s": float(t0),
            "duration_s": float(T),
            "knots_s": (t0 + path.spline.knots * T).tolist(),
            "control_points_rad": np.asarray(cp).T.tolist(),
        }
        for cp, T, t0 in zip(path.control_points, path.times, path.starts)
    ]
    return {
        "status": sol.status.value,
        "ok": sol.ok,
        "joint_names": JOINT_NAMES,
        "degree": path.spline.degree,
        "order": path.spline.degree + 1,
        "total_time_s": float(sol.travel_time),
        "segments": segments,
        "units": {"knots_s": "s", "control_points_rad": "rad"},
    }


def check_export(sol: Solution, samples: int, force: bool = False) -> None:
    """Raise :class:`ProblemError` for a plan that is not ok (unless ``force``) or more
    than :data:`MAX_SAMPLES` ``samples``.
    """
    if not sol.ok and not force:
        raise ProblemError(
            "status", sol.status.value, "the plan is not ok: export it anyway with --force"
        )
    if not samples <= MAX_SAMPLES:
        raise ProblemError(
            "--rate",
            f"{samples} samples",
            f"of a {sol.travel_time:.6g} s plan: at most "
            f"{MAX_SAMPLES}; a controller can evaluate spline.json at its own rate",
        )


def default_folder(result: Path, fmt: str) -> Path:
    """Where ``export`` writes by default: one folder per format, so no export removes another."""
    return result / f"export-{fmt}"


def export_result(
    result: Path,
    fmt: str,
    rate: float,
    out: Path | None = None,
    force: bool = False,
    exact_end_rate: bool = False,
) -> Path:
    """Write ``result``'s plan as ``fmt`` into ``out`` (default :func:`default_folder`); see
    :func:`check_export` for what is refused.
    """
    sol = load_solution(result)  # an edited solution.json fails its digest
    samples = 0 if fmt == "gif" else int(sol.travel_time * rate) + 2 + len(event_times(sol))
    check_export(sol, samples, force)
    target = out or default_folder(result, fmt)
    with atomic_dir(target, MARKERS["export"], reading=result) as tmp:
        timing: dict[str, Any] = {}
        if fmt == "gif":
            from .animation import animate  # matplotlib only when a picture is wanted

            animate(sol, tmp / "motion.gif")
        else:
            t, timing = export_times(sol, rate, exact_end_rate)
            if fmt == "joint-trajectory":
                (tmp / "joint_trajectory.json").write_text(
                    dump_json(joint_trajectory(sol, t, timing))
                )
            else:
                trajectory_csv(sol, tmp / "trajectory.csv", times=t, status_line=True)
            (tmp / "spline.json").write_text(dump_json(spline_data(sol)))
        (tmp / "export.json").write_text(
            dump_json(
                {
                    "source": str(result.resolve()),
                    "format": fmt,
                    "rate_hz": timing.get("rate_hz", 0.0),
                    "timing": timing,
                    "status": sol.status.value,
                }
            )
        )
    return target
