"""The metrics of an execution, from what its loop recorded (docs/execution.md#metrics).

Over the motion, steps 0 .. n (t in [0, T_m]), per leg i and over all legs, with the crank
error e = alpha - alpha_ref [deg]:

    crank error            RMS_k(e_ik) = sqrt(mean_k e_ik^2),   max_k |e_ik|
    platform position      |P_k - P_ref,k| [mm], P_ref the plan's platform centre on the
                           nominal machine
    platform tilt          the angle between R e3 and R_ref e3 [deg]
    feedback effort        E_u,i = sum_k u_ik^2 h [N^2 m^2 s], its share E_u,i / sum_k tau_ik^2 h
    mechanical energy      sum_k |tau_ik (alpha_i,k+1 - alpha_ik)| [J]
    electrical energy      sum_k h (max(p_ik, 0) + eta_i min(p_ik, 0)) [J],
                           p = tau alpha' + R I^2, I = tau / (N k_t)  (with motors)

tau the applied torque, u the feedback (the plan's energies: its feedforward along the
reference, with the nominal motors). After the motion (steps n .. K, the settle window
holding the end pose): the settling time, from which |P - P_ref| stays within ``SETTLE_MM``;
the residual motion's time, from which |P - P_K| (the distance from where the platform comes
to rest) does; the peak errors in the window and the error at its end. The saturation and
the loop-closure residual cover the whole run.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..model.kinematics import pose_function
from ..model.machine import parameters_of
from ..problem import Problem
from ..records import Solution
from .control import Controller, Gains
from .execution_record import Execution, Leg, Series, leg
from .perturb import Change
from .reference import Steps
from .simulation import Trace, feedback_period
from .task_errors import task_errors

SETTLE_MM = 0.1  # mm: the platform has settled within this of its end position


def metrics(
    solution: Solution,
    ctrl: Controller,
    g: Gains,
    changes: Sequence[Change],  # the model error: what the real machine changes
    mechanism: str,
    steps: Steps,
    ref: list[np.ndarray],  # [alpha_ref, ...] (3, K + 1) each, rad
    trace: Trace,
    plan: np.ndarray,  # (3, K) N m, the plan's torques of each step
    cycles: int,
    settle: float,  # s, the settle window
    real: Problem,  # the simulated (perturbed) machine
    keep_series: bool,
) -> Execution:
    """The :class:`Execution` of a run (module doc; fields in the class doc)."""
    e = _Errors.of(solution.problem, ref[0], trace)
    points, dwells = task_errors(solution.path, cycles, steps.h, e.deg, e.mm)
    series = (
        Series(
            t=steps.t,
            alpha=trace.alpha,
            alpha_ref=ref[0],
            dalpha=trace.dalpha,
            platform_error_mm=e.mm,
            tilt_error_deg=e.tilt_deg,
            plan=plan,
            applied=trace.applied,
            feedback=trace.feedback,
            motion_steps=steps.n,
        )
        if keep_series
        else None
    )
    sat = trace.saturation
    return Execution(
        **_settings(solution, ctrl, g, changes, mechanism, steps, cycles, settle),
        **_tracking(e, steps.n),
        **_torques(trace, plan, ref[0], steps, solution.problem, real),
        **_after_motion(e, steps),
        saturated_s=leg(sat.saturated_s),
        saturation_max=leg(sat.excess),
        saturation_limits=sat.limit_names(),
        closure_residual_m=trace.closure,
        diverged_s=trace.diverged,
        waypoints=points,
        dwells=dwells,
        series=series,
    )


@dataclass(frozen=True)
class _Errors:
    """A run's errors at each step: crank ``deg`` (3, K + 1) [deg]; platform position ``mm``
    from the plan's, ``rest_mm`` from where it comes to rest, and tilt ``tilt_deg`` (K + 1,).
    """

    deg: np.ndarray
    mm: np.ndarray
    rest_mm: np.ndarray
    tilt_deg: np.ndarray

    @classmethod
    def of(cls, nominal: Problem, alpha_ref: np.ndarray, trace: Trace) -> _Errors:
        P_ref, n_ref = _platform(nominal, alpha_ref)
        return cls(
            deg=np.degrees(trace.alpha - alpha_ref),
            mm=1e3 * np.linalg.norm(trace.P - P_ref, axis=0),
            rest_mm=1e3 * np.linalg.norm(trace.P - trace.P[:, -1:], axis=0),
            tilt_deg=_angle_deg(trace.normal, n_ref),
        )


def _settings(
    solution: Solution,
    ctrl: Controller,
    g: Gains,
    changes: Sequence[Change],
    mechanism: str,
    steps: Steps,
    cycles: int,
    settle: float,
) -> dict[str, Any]:
    """What was run: the controller, its gains, the steps, the model error."""
    h = steps.h
    explicit = ctrl.kp is not None or ctrl.kd is not None
    return dict(
        control=ctrl.control,
        mechanism=mechanism,
        plan_model=solution.model,
        dt=h,
        steps=len(steps.t) - 1,
        motion_time=steps.motion,
        settle_window=settle,
        cycles=cycles,
        control_rate=1.0 / (h * feedback_period(ctrl.control_rate, h)),
        bandwidth=None if explicit or not ctrl.feedback else ctrl.bandwidth,
        damping=None if explicit or not ctrl.feedback else ctrl.damping,
        kp=leg(g.kp),
        kd=leg(g.kd),
        crank_inertia=leg(g.inertia),
        noise_deg=float(ctrl.noise_deg),
        seed=ctrl.seed,
        perturbed=tuple(changes),
    )


def _tracking(e: _Errors, n: int) -> dict[str, Any]:
    """Crank and platform errors over the motion, steps 0 .. ``n``."""
    err, mm, tilt = e.deg[:, : n + 1], e.mm[: n + 1], e.tilt_deg[: n + 1]
    return dict(
        alpha_rms_deg=leg(_rms(err, axis=1)),
        alpha_max_deg=leg(np.abs(err).max(axis=1)),
        alpha_rms_total_deg=float(_rms(err)),
        alpha_max_total_deg=float(np.abs(err).max()),
        platform_rms_mm=float(_rms(mm)),
        platform_max_mm=float(mm.max()),
        tilt_rms_deg=float(_rms(tilt)),
        tilt_max_deg=float(tilt.max()),
    )


def _torques(
    trace: Trace,
    plan: np.ndarray,
    alpha_ref: np.ndarray,
    steps: Steps,
    nominal: Problem,
    real: Problem,
) -> dict[str, Any]:
    """Peak torques, the feedback's effort and share, the energies, over the motion."""
    n, h = steps.n, steps.h
    fb, app = trace.feedback[:, :n], trace.applied[:, :n]
    effort = (fb**2).sum(axis=1) * h
    total = (app**2).sum(axis=1) * h
    mech, elec = _energies(app, trace.alpha[:, : n + 1], h, real.actuator_parameters)
    mech_plan, elec_plan = _energies(
        plan[:, :n], alpha_ref[:, : n + 1], h, nominal.actuator_parameters
    )
    return dict(
        peak_torque=leg(np.abs(app).max(axis=1)),
        peak_feedback=leg(np.abs(fb).max(axis=1)),
        feedback_effort=leg(effort),
        feedback_effort_total=float(effort.sum()),
        feedback_share=leg(effort / np.where(total > 0, total, 1.0)),
        feedback_share_total=float(effort.sum() / max(total.sum(), 1e-300)),
        mechanical_energy=mech,
        mechanical_energy_plan=mech_plan,
        electrical_energy=elec,
        electrical_energy_plan=elec_plan,
    )


def _after_motion(e: _Errors, steps: Steps) -> dict[str, Any]:
    """The settle window: settling, its peak and final errors, the residual motion."""
    t, n = steps.t, steps.n
    return dict(
        settle_s=_settle(t, n, e.mm),
        settle_peak_mm=float(e.mm[n:].max()),
        settle_peak_deg=float(np.abs(e.deg[:, n:]).max()),
        settle_final_mm=float(e.mm[-1]),
        residual_s=_settle(t, n, e.rest_mm),
        residual_peak_mm=float(e.rest_mm[n:].max()),
    )


def _platform(problem: Problem, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P (3, N) [m], the platform normal R e3 (3, N)) at crank angles (3, N), vectorised."""
    P, R, _, _ = pose_function()(alpha, parameters_of(problem))
    return np.array(P), np.array(R)[:, 2::3]


def _rms(x: np.ndarray, axis: int | None = None) -> Any:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def _angle_deg(n: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Angle [deg] between unit vectors, columns of (3, N) each (atan2: exact near 0)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(n.T, m.T), axis=1), np.sum(n * m, axis=0)))


def _energies(
    applied: np.ndarray, alpha: np.ndarray, h: float, act: np.ndarray | None
) -> tuple[Leg, Leg | None]:
    """Absolute mechanical work sum_k |tau_k (alpha_k+1 - alpha_k)| per leg [J] (exact for a
    torque held over each step) and, with motors, the supply energy: per step P = tau
    alpha' + R I^2, I = tau / (N k_t), drawn where P > 0, a fraction eta returned where P < 0.
    """
    work = applied * np.diff(alpha, axis=1)
    mech = leg(np.abs(work).sum(axis=1))
    if act is None:
        return mech, None
    current = applied / (act[:, 0:1] * act[:, 4:5])
    P = work / h + act[:, 5:6] * current**2
    supply = np.maximum(P, 0.0) + act[:, 6:7] * np.minimum(P, 0.0)
    return mech, leg(supply.sum(axis=1) * h)


def _settle(t: np.ndarray, n: int, err_mm: np.ndarray) -> float | None:
    """Time [s] after the motion's end (step n) from which ``err_mm`` (a distance [mm] of the
    platform from a position) stays within SETTLE_MM; None when it is outside at the window's end.
    """
    out = np.nonzero(err_mm[n:] > SETTLE_MM)[0]
    if len(out) == 0:
        return 0.0
    if out[-1] == len(err_mm) - n - 1:
        return None
    return float(t[n + out[-1] + 1] - t[n])
