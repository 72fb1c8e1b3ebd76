"""Plans in the shapes controllers read: a ROS ``trajectory_msgs/JointTrajectory`` and CSV.

``joint_trajectory(sol, rate)`` returns plain data shaped like the ROS message (no ROS
dependency): ``joint_names`` and ``points``, each with ``positions`` [rad], ``velocities``
[rad/s], ``accelerations`` [rad/s^2], ``effort`` [N m] and ``time_from_start``
(``sec``, ``nanosec``), on a uniform grid that ends exactly at Tt.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from ..model.sampling import uniform_grid
from ..records import Solution
from .loading import check_against_csv, load_solution
from .output import atomic_dir, dump_json
from .safety import MARKERS
from .solution_files import trajectory_csv

FORMATS = ("joint-trajectory", "csv", "gif")
JOINT_NAMES = ["crank_1", "crank_2", "crank_3"]


def joint_trajectory(sol: Solution, rate: float = 100.0) -> dict[str, Any]:
    """The plan as a ``trajectory_msgs/JointTrajectory``-shaped mapping (see module doc)."""
    t, used = uniform_grid(sol.travel_time, rate)
    S = sol.sample(t)
    points = []
    for k, tk in enumerate(S.t):
        ns = int(round(float(tk) * 1e9))
        points.append({"positions": S.alpha[:, k].tolist(), "velocities": S.dalpha[:, k].tolist(),
                       "accelerations": S.ddalpha[:, k].tolist(), "effort": S.tau[:, k].tolist(),
                       "time_from_start": {"sec": ns // 1_000_000_000, "nanosec": ns % 1_000_000_000}})
    return {"header": {"frame_id": "base"}, "joint_names": JOINT_NAMES, "points": points,
            "rate_hz": used, "units": {"positions": "rad", "velocities": "rad/s", "accelerations": "rad/s^2",
                                       "effort": "N m"}}


def export_result(result: Path, fmt: str, rate: float, out: Path | None = None) -> Path:
    """Write ``result``'s plan as ``fmt`` into ``out`` (default ``RESULT/export/``)."""
    sol = load_solution(result)
    check_against_csv(sol, result / "trajectory.csv")      # an edited solution.json is refused
    target = out or result / "export"
    with atomic_dir(target, MARKERS["export"], reading=result) as tmp:
        if fmt == "gif":
            from .animation import animate  # matplotlib only when a picture is wanted
            animate(sol, tmp / "motion.gif")
            used = 0.0
        elif fmt == "joint-trajectory":
            data = joint_trajectory(sol, rate)
            (tmp / "joint_trajectory.json").write_text(dump_json(data))
            used = data["rate_hz"]
        else:
            used = trajectory_csv(sol, tmp / "trajectory.csv", rate)
        (tmp / "export.json").write_text(dump_json({"source": str(result.resolve()), "format": fmt,
                                                    "rate_hz": used, "status": sol.status.value}))
    return target
