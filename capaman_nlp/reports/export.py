"""Plans in the shapes controllers read: a ROS ``trajectory_msgs/JointTrajectory`` and CSV.

``joint_trajectory(sol, rate)`` returns plain data shaped like the ROS message (no ROS
dependency): ``joint_names`` and ``points``, each with ``positions`` [rad], ``velocities``
[rad/s], ``accelerations`` [rad/s^2], ``effort`` [N m] and ``time_from_start``
(``sec``, ``nanosec``), on a uniform grid that ends exactly at Tt.

Every exported file says the plan's status (a key of the JSON, the first line of the CSV,
the GIF's title); a plan that is not ok is exported only when asked (``force``), and at
most :data:`MAX_SAMPLES` samples are written.
"""
from __future__ import annotations

from pathlib import Path
from typing import Any

from ..exceptions import ProblemError
from ..model.sampling import uniform_grid
from ..records import Solution
from .loading import load_solution
from .output import atomic_dir, dump_json
from .safety import MARKERS
from .solution_files import trajectory_csv

FORMATS = ("joint-trajectory", "csv", "gif")
MAX_SAMPLES = 200_000        # 200 s at 1 kHz: a controller's plan, not a data set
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
    return {"header": {"frame_id": "base"}, "status": sol.status.value, "ok": sol.ok,
            "joint_names": JOINT_NAMES, "points": points,
            "rate_hz": used, "units": {"positions": "rad", "velocities": "rad/s", "accelerations": "rad/s^2",
                                       "effort": "N m"}}


def check_export(sol: Solution, rate: float, force: bool = False) -> None:
    """Raise :class:`ProblemError` for a plan that is not ok (unless ``force``) or a
    ``rate`` [Hz] that would write more than :data:`MAX_SAMPLES` samples.
    """
    if not sol.ok and not force:
        raise ProblemError("status", sol.status.value, "the plan is not ok: export it anyway with --force")
    samples = sol.travel_time * rate + 1
    if not samples <= MAX_SAMPLES:
        raise ProblemError("--rate", rate, f"gives {samples:.0f} samples of a {sol.travel_time:.6g} s plan "
                           f"(at most {MAX_SAMPLES}); a controller can evaluate the spline at its own rate")


def export_result(result: Path, fmt: str, rate: float, out: Path | None = None, force: bool = False) -> Path:
    """Write ``result``'s plan as ``fmt`` into ``out`` (default ``RESULT/export/``); see
    :func:`check_export` for what is refused.
    """
    sol = load_solution(result)                 # an edited solution.json fails its digest
    check_export(sol, rate, force)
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
            used = trajectory_csv(sol, tmp / "trajectory.csv", rate, status_line=True)
        (tmp / "export.json").write_text(dump_json({"source": str(result.resolve()), "format": fmt,
                                                    "rate_hz": used, "status": sol.status.value}))
    return target
