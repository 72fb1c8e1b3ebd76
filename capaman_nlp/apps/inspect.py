"""Text overview of a problem (the ``inspect`` command): poses and the initial trajectory."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np

from ..model.dynamics import MODELS
from ..model.kinematics import platform_pose
from ..model.sampling import fine_grid, sample_path
from ..planning.planner import check_reference
from ..planning.prechecks import holding_violations
from ..planning.verify import plan_path
from ..problem import Problem
from ..transcription import build_nlp


def average_abs_torque(
    problem: Problem, model: str, control_points: np.ndarray, travel_time: Any
) -> np.ndarray:
    """(3,) time average of |tau_i| [N m] over the motion (paper's Table 7); a task's
    segments (S, 3, n) and times (S,) with its dwells.
    """
    path = plan_path(problem, control_points, travel_time)
    S = sample_path(problem, model, path, fine_grid(path.total, 10000.0))
    return np.asarray(np.trapezoid(np.abs(S.tau), S.t, axis=1) / path.total)


def pose_lines(problem: Problem, label: str, alpha_deg: Sequence[float]) -> list[str]:
    """Lines of ``inspect`` for one pose: angles, P [mm], tilt [deg], strokes [mm]."""
    P, R, s = platform_pose(problem, np.radians(alpha_deg))
    tilt = np.degrees(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))
    lines = [
        f"{label}: alpha = {list(alpha_deg)} deg",
        f"    P = ({P[0] * 1e3:.3f}, {P[1] * 1e3:.3f}, {P[2] * 1e3:.3f}) mm, tilt = {tilt:.3f} deg,"
        f" strokes s = ({s[0] * 1e3:.3f}, {s[1] * 1e3:.3f}, {s[2] * 1e3:.3f}) mm",
    ]
    lo, hi = problem.geometry.stroke
    if np.any(s < lo) or np.any(s > hi):
        lines.append(
            f"    WARNING: strokes outside geometry.stroke = [{lo}, {hi}] m: "
            "no plan can be feasible"
        )
    return lines


def overview(problem: Problem) -> str:
    """Start and end poses, and E, J and the average |tau| per leg of the initial trajectory
    for both models (the analogue of the paper's Table 7).
    """
    t = problem.trajectory
    lines = [
        f"problem {problem.name}: {t.control_points} control points, degree {t.degree}, "
        f"T0 = {t.initial_time} s, energy = {problem.objective.energy} work"
    ]
    lines += pose_lines(
        problem, "start", [round(float(a), 6) for a in np.degrees(problem.start_rad)]
    )
    lines += pose_lines(problem, "end  ", [round(float(a), 6) for a in np.degrees(problem.end_rad)])
    for pt in problem.task_points[1:-1]:
        kind = (f"stop, dwell {pt.dwell:g} s" if pt.dwell else "stop") if pt.rest else "fly-through"
        lines += pose_lines(
            problem, f"{pt.key} ({kind})", [round(float(a), 6) for a in np.degrees(pt.alpha)]
        )
    lines += _scenario_lines(problem)
    lines += [
        "",
        "initial trajectory (E by the NLP's quadrature, as solve reports it):",
        "| model | E [J] | J [rad/s^3] | avg abs tau_1 [N m] | avg abs tau_2 [N m] | "
        "avg abs tau_3 [N m] |",
        "| :-- | --: | --: | --: | --: | --: |",
    ]
    for model in MODELS:
        nlp = build_nlp(problem, model, hessian="limited-memory")
        check_reference(problem, nlp.reference())  # the checks solve makes first
        m = nlp.metrics(*nlp.initial_plan(problem))
        avg = average_abs_torque(problem, model, *nlp.initial_plan(problem))
        lines.append(
            f"| {model} | {m.E:.5g} | {m.J:.1f} | {avg[0]:.4f} | {avg[1]:.4f} | {avg[2]:.4f} |"
        )
    held = [line for model in MODELS for line in holding_violations(problem, model)]
    if held:
        lines += [
            "",
            "INFEASIBLE: no plan can rest where the task rests:",
            *[f"- {line}" for line in held],
        ]
    from ..transcription.compiled import compiled_node_function, library_path

    fast = [m for m in MODELS if compiled_node_function(m) is not None]
    lines.append(
        "\ncompiled derivatives: "
        + (
            f"in use ({', '.join(fast)}; {library_path(fast[0])[0].parent})"
            if fast
            else "not available: the interpreted graph is used"
        )
    )
    return "\n".join(lines)


def _scenario_lines(problem: Problem) -> list[str]:
    """The machines of a robust problem, each with what it changes (none without scenarios)."""
    if problem.scenarios is None:
        return []
    lines = [
        f"scenarios: {len(problem.machines)} machines, the plan must hold on each "
        f"(objective.scenarios: {problem.objective.scenarios})"
    ]
    for entry in problem.scenarios.entries:
        lines.append(
            f"    {entry.name}: "
            + (", ".join(f"{k} = {v}" for k, v in entry.changes) or "no change")
        )
    return lines
