"""Verification of a plan on a fine grid: every limit, the end conditions, E and J.

The reported f, E, Tt, J are the NLP's own (:meth:`capaman_nlp.transcription.NLP.metrics`);
this module checks them on a 1 kHz grid through the model's graphs
(:func:`capaman_nlp.model.sampling.sample`): limits, start/end poses and rest, E there
against the NLP's quadrature, and the grid's jerk against the reported J.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..model.actuators import energy_split
from ..model.sampling import (
    RATE,
    Samples,
    energy_integrand,
    fine_grid,
    sample_path,
    state_torques,
)
from ..model.timeline import Timeline
from ..problem import Problem
from ..records import Verification
from ..transcription import MOTOR_GROUPS
from ..transcription.compiled import loaded_node_function
from .verify_task import task_checks

#: Tolerances of the verification (SI units). A limit's check is per leg and per bound:
#: a quantity may pass a bound b by ``max(LIMIT_REL |b|, LIMIT_FLOOR)`` in b's own unit
#: (:func:`limit_excess`), never by a share of another leg's limit.
TOL = {
    "alpha": 1e-9,
    "stroke": 1e-7,
    "end": 1e-9,
    "rest": 1e-9,
    "time": 1e-9,
    "reach": 0.0,
    "energy_rel": 0.01,
}
LIMIT_REL = 1e-6
LIMIT_FLOOR = 1e-9
UNIT_SUFFIX = {"current": "A", "voltage": "V", "motor_torque": "Nm"}


def _excess(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """(3,) largest amount by which each row of v leaves [lo, hi] (0 inside)."""
    return np.maximum(np.max(v - hi[:, None], axis=1), np.max(lo[:, None] - v, axis=1)).clip(min=0)


def limit_excess(v: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(3,) excess of each leg's row of ``v`` (3, N) over [lo_i, hi_i] in the quantity's unit,
    and (3,) each leg's largest excess over its two bounds in units of that bound's
    tolerance ``max(LIMIT_REL |b|, LIMIT_FLOOR)``: a leg passes when it is at most 1.
    Infinite bounds are no limit.
    """

    def ratio(over: np.ndarray, bound: np.ndarray) -> np.ndarray:
        tol = np.maximum(LIMIT_REL * np.abs(np.where(np.isfinite(bound), bound, 0.0)), LIMIT_FLOOR)
        return over.clip(min=0) / tol

    over_hi, over_lo = np.max(v - hi[:, None], axis=1), np.max(lo[:, None] - v, axis=1)
    worst = np.maximum(ratio(over_hi, hi), ratio(over_lo, lo))
    worst = np.where(np.isnan(worst), np.inf, worst)  # a NaN on the grid breaks every limit
    return np.maximum(over_hi, over_lo).clip(min=0), worst


def _magnitude_excess(v: np.ndarray, lim: np.ndarray) -> tuple[np.ndarray, float]:
    """(3,) excess of |v| over the per-leg magnitude limits ``lim`` (3,) and the largest
    ratio to the tolerance over the legs (:func:`limit_excess`).
    """
    excess, ratio = limit_excess(np.abs(v), np.full(3, -np.inf), lim)
    return excess, float(ratio.max())


def _motors(
    problem: Problem, S: Samples
) -> tuple[dict[str, np.ndarray], list[tuple[str, float, float]]]:
    """Per-leg excesses of |I| [A], |U| [V], |tau_m| [N m] over the motor limits (exact
    Coulomb sign) and their checks (per leg and bound, like the torques).
    """
    if S.motor is None:
        return {}, []
    excess, checks = {}, []
    for kind in MOTOR_GROUPS:
        excess[kind], ratio = _magnitude_excess(S.motor[kind], problem.motor_limits(kind))
        checks.append((kind, ratio, 1.0))
    return excess, checks


def _energy_check(S: Samples, mode: str, energy_quadrature: float) -> tuple[float, float]:
    """(E on the grid [J], its difference from the NLP's quadrature relative to the energy
    that flows, the integral of |p|): a net energy (signed work, a supply energy with
    regeneration) can be near zero while the quadrature error of its kinked integrand
    scales with the flow.
    """
    e_fine = float(np.trapezoid(energy_integrand(S, mode).sum(axis=0), S.t))
    raw = S.motor["power"] if mode == "electrical" and S.motor is not None else S.power
    flow = float(np.trapezoid(np.abs(raw).sum(axis=0), S.t))
    scale = max(abs(e_fine), abs(energy_quadrature), flow, 1e-300)
    return e_fine, float(abs(e_fine - energy_quadrature) / scale)


def _motor_record(S: Samples, excess: dict[str, np.ndarray]) -> dict[str, Any]:
    """The motor fields of :class:`~capaman_nlp.records.Verification` (empty without motors)."""
    if S.motor is None or S.actuators is None:
        return {}
    return {
        "motors": {f"{k}_{UNIT_SUFFIX[k]}": float(v.max()) for k, v in excess.items()},
        "energy_split": energy_split(S.actuators, S.motor, S.t).to_dict(),
        "motor_peaks": {
            f"{k}_{UNIT_SUFFIX[k]}": float(np.abs(S.motor[k]).max()) for k in UNIT_SUFFIX
        },
    }


def _kinematic_excess(
    problem: Problem, S: Samples, jerks: np.ndarray
) -> list[tuple[str, np.ndarray, float]]:
    """(check name, (3,) excess, ratio to tolerance) of the crank rates [rad/s] and
    accelerations [rad/s^2] on the grid and of the exact per-span jerks ``jerks``
    [rad/s^3] over the kinematic limits (magnitudes, :func:`limit_excess`).
    """
    quantities = {"velocity": S.dalpha, "acceleration": S.ddalpha, "jerk": jerks}
    return [
        (
            "jerk_limit" if kind == "jerk" else kind,
            *_magnitude_excess(q, problem.kinematic_limits(kind)),
        )
        for kind, q in quantities.items()
    ]


def span_jerks(path: Timeline) -> np.ndarray:
    """(3, S (n - 3)) exact |jerk| of every knot span of every segment [rad/s^3]."""
    d3 = path.spline.span_jerk_matrix()
    return np.hstack([np.abs(cp @ d3.T) / T**3 for cp, T in zip(path.control_points, path.times)])


def _end_steps(problem: Problem, model: str, S: Samples, node: Any) -> dict[str, list[float]]:
    """Largest jump over the legs at [start, end]: of the acceleration [rad/s^2] from rest
    and of the torque from the static holding torque [N m] (by ``node``, the compiled
    per-node function, where given: :func:`~capaman_nlp.model.sampling.state_torques`).
    """
    ends, rest = np.stack([problem.start_rad, problem.end_rad], axis=1), np.zeros((3, 2))
    held = state_torques(problem, model, ends, rest, rest, node)
    return {
        "acceleration": [
            float(np.abs(S.ddalpha[:, 0]).max()),
            float(np.abs(S.ddalpha[:, -1]).max()),
        ],
        "torque": [
            float(np.abs(S.tau[:, 0] - held[:, 0]).max()),
            float(np.abs(S.tau[:, -1] - held[:, 1]).max()),
        ],
    }


def _end_checks(
    problem: Problem, checks: list[tuple[str, float, float]], steps: dict[str, list[float]]
) -> list[tuple[str, float, float]]:
    """Rest at the start and end only where the task rests there (a cycle may fly through
    its start); smooth ends (no acceleration step) at those rests with v = a = 0 ends.
    """
    rests = (problem.task_points[0].rest, problem.task_points[-1].rest)
    out = [
        c for c in checks if (c[0] != "rest_start" or rests[0]) and (c[0] != "rest_end" or rests[1])
    ]
    if problem.trajectory.boundary == "acceleration":
        steps_at_rest = [a for a, r in zip(steps["acceleration"], rests) if r]
        out.append(("smooth_ends", max(steps_at_rest, default=0.0), TOL["rest"]))
    return out


def _checks(
    v: Verification, ratios: dict[str, float], extra: list[tuple[str, float, float]]
) -> list[tuple[str, float, float]]:
    """(name, value, tolerance) of every check of ``v``, a value within its tolerance passing:
    the limits' ``ratios`` compare the excess in units of each bound's own tolerance with 1,
    the other values have their tolerance in :data:`TOL`; then the motors' and the task's
    checks (``extra``).
    """
    return [
        ("alpha", v.alpha_rad, TOL["alpha"]),
        ("stroke", v.stroke_m, TOL["stroke"]),
        ("torque", ratios["torque"], 1.0),
        ("reach", v.reach, TOL["reach"]),
        ("time", v.time_s, TOL["time"]),
        ("start", v.start_rad, TOL["end"]),
        ("end", v.end_rad, TOL["end"]),
        ("rest_start", v.rest_start_rad_s, TOL["rest"]),
        ("rest_end", v.rest_end_rad_s, TOL["rest"]),
        ("energy_quadrature", v.energy_rel_diff, TOL["energy_rel"]),
        # J is exact for cubics and a control-polygon bound above: never below the grid
        ("jerk", _jerk_gap(v), 1e-9),
        ("velocity", ratios["velocity"], 1.0),
        ("acceleration", ratios["acceleration"], 1.0),
        ("jerk_limit", ratios["jerk_limit"], 1.0),
        *extra,
    ]


def _jerk_gap(v: Verification) -> float:
    """How far the fine grid's peak jerk exceeds the reported J, relative to J."""
    return (v.jerk_fine_grid_rad_s3 - v.jerk_reported_rad_s3) / max(v.jerk_reported_rad_s3, 1e-300)


def plan_path(problem: Problem, control_points: np.ndarray, travel_time: Any) -> Timeline:
    """The :class:`~capaman_nlp.model.timeline.Timeline` of a single move (3, n), Tt or a task's
    segments (S, 3, n), times (S,), with the dwells of its stops.
    """
    task = np.asarray(control_points).ndim == 3
    dwells = problem.dwells if task else None
    return Timeline.of(control_points, travel_time, problem.trajectory.degree, dwells)


def verify(
    problem: Problem,
    model: str,
    control_points: np.ndarray,
    travel_time: Any,
    energy_quadrature: float,
    rate: float = RATE,
) -> Verification:
    """Check every limit and end condition on a ``rate`` grid; compare E there to the
    NLP's quadrature value (the difference, relative to the energy that flows, the integral
    of |p|, must be within ``TOL['energy_rel']``).
    """
    path = plan_path(problem, control_points, travel_time)
    travel_time = path.total
    node = loaded_node_function(model)  # compiled where the cache has it: the same torques
    S = sample_path(problem, model, path, fine_grid(travel_time, rate), node=node)
    lim = problem.alpha_limits_rad
    ex_a = _excess(S.alpha, lim[:, 0], lim[:, 1])
    lo, hi = problem.geometry.stroke
    ex_s = _excess(S.s, np.full(3, lo), np.full(3, hi))
    tl = problem.torque_limits
    ex_t, torque_ratios = limit_excess(S.tau, tl[:, 0], tl[:, 1])
    torque_ratio = float(torque_ratios.max())
    tmin, tmax = problem.limits.time
    e_fine, e_rel = _energy_check(S, problem.objective.energy, energy_quadrature)
    motor_excess, motor_checks = _motors(problem, S)
    jerk_fine = float(np.abs(S.jerk).max())
    jerks = span_jerks(path)
    jerk_rep = float(jerks.max())
    (_, ex_v, r_v), (_, ex_acc, r_acc), (_, ex_j, r_j) = _kinematic_excess(problem, S, jerks)
    steps = _end_steps(problem, model, S, node)
    v = Verification(
        alpha_rad=float(ex_a.max()),
        stroke_m=float(ex_s.max()),
        torque_Nm=float(ex_t.max()),
        reach=float(max(0.0, -S.reach.min())),
        time_s=float(max(tmin - travel_time, travel_time - tmax, 0.0)),
        start_rad=float(np.abs(S.alpha[:, 0] - problem.start_rad).max()),
        end_rad=float(np.abs(S.alpha[:, -1] - problem.end_rad).max()),
        rest_start_rad_s=float(np.abs(S.dalpha[:, 0]).max()),
        rest_end_rad_s=float(np.abs(S.dalpha[:, -1]).max()),
        energy_fine_grid_J=e_fine,
        energy_quadrature_J=float(energy_quadrature),
        energy_rel_diff=e_rel,
        jerk_fine_grid_rad_s3=jerk_fine,
        jerk_reported_rad_s3=jerk_rep,
        grid_points=len(S.t),
        velocity_rad_s=float(ex_v.max()),
        acceleration_rad_s2=float(ex_acc.max()),
        jerk_limit_rad_s3=float(ex_j.max()),
        end_steps=steps,
        peak_torque_Nm=np.abs(S.tau).max(axis=1).tolist(),
        peak_current_A=np.abs(S.motor["current"]).max(axis=1).tolist()
        if S.motor is not None
        else [],
        worst={
            "alpha_rad": ex_a.tolist(),
            "stroke_m": ex_s.tolist(),
            "torque_Nm": ex_t.tolist(),
            "velocity_rad_s": ex_v.tolist(),
            "acceleration_rad_s2": ex_acc.tolist(),
            "jerk_limit_rad_s3": ex_j.tolist(),
            **{f"{k}_{UNIT_SUFFIX[k]}": v.tolist() for k, v in motor_excess.items()},
        },
        **_motor_record(S, motor_excess),
    )
    task_fields, task_list = task_checks(problem, path) if problem.is_task else ({}, [])
    v.task = task_fields
    ratios = {"torque": torque_ratio, "velocity": r_v, "acceleration": r_acc, "jerk_limit": r_j}
    checks = _checks(v, ratios, [*motor_checks, *task_list])
    checks = _end_checks(problem, checks, steps)
    v.violated = [name for name, val, tol in checks if not val <= tol]
    return v
