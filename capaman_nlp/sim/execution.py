"""Run a plan as a robot would: closed-loop execution in MuJoCo, with model error.

``execute(solution, control=..., perturb=...)`` drives the MuJoCo mechanism
(:mod:`.replay`), built from the perturbed problem (:mod:`.perturb`), with the crank
controller of :mod:`.control`, continuously over the whole plan (a task's segments and
dwells, ``cycles`` times round a cycle) and a settle window after it that holds the end
pose; the plan and the feedforward stay the nominal ones. It returns an
:class:`Execution`: tracking errors, torques, feedback effort, energies, saturation,
residual motion and the errors at a task's points (docs/execution.md).
"""
from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..model.kinematics import pose_function
from ..model.machine import parameters_of
from ..problem import Problem
from ..records import Solution
from .control import Controller, Gains, Saturation, gains
from .execution_record import Execution, Leg, Series
from .execution_record import leg as _leg
from .perturb import Change, perturbed
from .reference import Steps, feedforward, reference
from .saturation import SaturationLog, drive_gain
from .simulation import Trace, feedback_period, mechanism_at_start, simulate
from .task_errors import task_errors

DEFAULT_DT = {"complete": 1e-4, "simplified": 5e-5}   # s, as the open-loop replay (docs/replay.md)
DEFAULT_SETTLE = 0.5        # s held at the end pose after the motion
SETTLE_MM = 0.1             # mm: the platform has settled within this of its end position


def check_run(settle: Any, cycles: Any, dt: Any, ends: tuple[np.ndarray, np.ndarray] | None = None) -> None:
    """Refuse a settle window, a number of cycles or a step :func:`execute` would refuse;
    ``ends``: the plan's (start, end) crank angles [rad], for ``cycles`` > 1.

    Raises:
        ProblemError: naming ``settle``, ``cycles`` or ``dt``.
    """
    if isinstance(settle, bool) or not isinstance(settle, (int, float)) or not 0 <= settle <= 60:
        raise ProblemError("settle", settle, "must be in [0, 60] s")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 1 <= cycles <= 1000:
        raise ProblemError("cycles", cycles, "must be an integer in [1, 1000]")
    if cycles > 1 and ends is not None and np.abs(ends[0] - ends[1]).max() > 1e-9:
        raise ProblemError("cycles", cycles, "repeats only a cycle (a task that ends where it starts)")
    if dt is not None and (isinstance(dt, bool) or not isinstance(dt, (int, float)) or not 0 < dt <= 1e-2):
        raise ProblemError("dt", dt, "must be in (0, 0.01] s")


def _platform(problem: Problem, alpha: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(P (3, N) [m], the platform normal R e3 (3, N)) at crank angles (3, N), vectorised."""
    P, R, _, _ = pose_function()(alpha, parameters_of(problem))
    return np.array(P), np.array(R)[:, 2::3]


def _rms(x: np.ndarray, axis: int | None = None) -> Any:
    return np.sqrt(np.mean(np.square(x), axis=axis))


def _angle_deg(n: np.ndarray, m: np.ndarray) -> np.ndarray:
    """Angle [deg] between unit vectors, columns of (3, N) each (atan2: exact near 0)."""
    return np.degrees(np.arctan2(np.linalg.norm(np.cross(n.T, m.T), axis=1), np.sum(n * m, axis=0)))


def _energies(applied: np.ndarray, alpha: np.ndarray, h: float, act: np.ndarray | None) -> tuple[Leg, Leg | None]:
    """Absolute mechanical work sum_k |tau_k (alpha_k+1 - alpha_k)| per leg [J] (exact for a
    torque held over each step) and, with motors, the supply energy: per step P = tau
    alpha' + R I^2, I = tau / (N k_t), drawn where P > 0, a fraction eta returned where P < 0.
    """
    work = applied * np.diff(alpha, axis=1)
    mech = _leg(np.abs(work).sum(axis=1))
    if act is None:
        return mech, None
    current = applied / (act[:, 0:1] * act[:, 4:5])
    P = work / h + act[:, 5:6] * current ** 2
    supply = np.maximum(P, 0.0) + act[:, 6:7] * np.minimum(P, 0.0)
    return mech, _leg(supply.sum(axis=1) * h)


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


def execute(solution: Solution, control: str = "computed-torque",
            perturb: Mapping[str, Any] | Sequence[str] | None = None, *, mechanism: str = "complete",
            bandwidth: float = Controller.bandwidth, damping: float = Controller.damping,
            kp: Any = None, kd: Any = None, control_rate: float = Controller.control_rate,
            noise_deg: float = 0.0, seed: int = 0, dt: float | None = None, settle: float = DEFAULT_SETTLE,
            cycles: int = 1, keep_series: bool = True) -> Execution:
    """Execute ``solution``'s plan on the MuJoCo mechanism under a crank controller.

    Args:
        control: ``open-loop`` (the plan's torques alone), ``computed-torque`` (the plan's
            torques plus PD feedback) or ``pd`` (PD feedback plus the static torque of the
            planned pose); see :mod:`.control`.
        perturb: model error, {dotted machine key: value} or ``["KEY=VALUE", ...]`` in the
            forms of :mod:`.perturb`: the simulated mechanism is built from the perturbed
            problem, the plan and feedforward stay nominal.
        mechanism: ``complete`` (every body: the robot) or ``simplified`` (the platform
            alone, legs of 1 g whose torques the controller adds).
        bandwidth [Hz], damping [-]: the gains Kp = M_ii w^2, Kd = 2 zeta M_ii w, M_ii of the
            nominal ``mechanism`` model at the start pose; or explicit ``kp`` [N m/rad], ``kd``
            [N m s/rad], one number or three.
        control_rate [Hz]: the feedback's sampling rate (zero-order hold between samples).
        noise_deg, seed: white noise [deg] on the measured crank angles, and its seed.
        dt: step [s] (default 1e-4 for the complete mechanism, 5e-5 for the simplified).
        settle: window [s] after the motion holding the end pose; cycles: times round a cycle.
        keep_series: keep the step-by-step :class:`Series` (figures) in the result.

    Raises:
        ProblemError: naming the argument or the ``--perturb`` key that is invalid.
    """
    ctrl = Controller(control=control, bandwidth=bandwidth, damping=damping, kp=kp, kd=kd,
                      control_rate=control_rate, noise_deg=noise_deg, seed=seed)
    if mechanism not in DEFAULT_DT:
        raise ProblemError("mechanism", mechanism, f"must be one of {', '.join(DEFAULT_DT)}")
    nominal, path = solution.problem, solution.path
    a0, a1 = path.states(np.array([0.0, path.total]))[0].T
    check_run(settle, cycles, dt, (a0, a1))
    real, changes = perturbed(nominal, perturb)
    step = DEFAULT_DT[mechanism] if dt is None else dt
    steps = Steps.of(path, cycles, float(settle), step)
    t, n, h = steps.t, steps.n, steps.h
    ref = reference(path, t, steps.motion)
    base, plan_ff = feedforward(solution, ctrl.control, mechanism, reference(path, steps.middles, steps.motion))
    g = gains(ctrl, nominal, ref[0][:, 0], mechanism)
    sim = mechanism_at_start(real, mechanism, step, h, ref[0][:, 0], ref[1][:, 0])
    raw = simulate(sim, base, ref, ctrl, g, SaturationLog(Saturation(real), h), drive_gain(nominal, real), h)
    return _metrics(solution, ctrl, g, changes, mechanism, t, n, h, ref, raw, plan_ff, cycles, float(settle),
                    real, keep_series)


def _metrics(solution: Solution, ctrl: Controller, g: Gains, changes: list[Change], mechanism: str,
             t: np.ndarray, n: int, h: float, ref: list[np.ndarray], raw: Trace, plan: np.ndarray, cycles: int,
             settle: float, real: Problem, keep: bool) -> Execution:
    """The :class:`Execution` of a run (definitions in the class doc and docs/execution.md)."""
    nominal = solution.problem
    P_ref, n_ref = _platform(nominal, ref[0])
    err = np.degrees(raw.alpha - ref[0])
    err_mm = 1e3 * np.linalg.norm(raw.P - P_ref, axis=0)
    rest_mm = 1e3 * np.linalg.norm(raw.P - raw.P[:, -1:], axis=0)          # from where it comes to rest
    tilt = _angle_deg(raw.normal, n_ref)
    mo = slice(0, n + 1)
    fb, app = raw.feedback[:, :n], raw.applied[:, :n]
    effort = (fb ** 2).sum(axis=1) * h
    total = (app ** 2).sum(axis=1) * h
    mech, elec = _energies(app, raw.alpha[:, mo], h, real.actuator_parameters)
    mech_plan, elec_plan = _energies(plan[:, :n], ref[0][:, mo], h, nominal.actuator_parameters)
    points, dwells = task_errors(solution.path, cycles, h, err, err_mm)
    explicit = ctrl.kp is not None or ctrl.kd is not None
    series = Series(t=t, alpha=raw.alpha, alpha_ref=ref[0], dalpha=raw.dalpha, platform_error_mm=err_mm,
                    tilt_error_deg=tilt, plan=plan, applied=raw.applied, feedback=raw.feedback,
                    motion_steps=n) if keep else None
    after = slice(n, None)
    return Execution(
        control=ctrl.control, mechanism=mechanism, plan_model=solution.model, dt=h, steps=len(t) - 1,
        motion_time=float(t[n]), settle_window=settle, cycles=cycles,
        control_rate=1.0 / (h * feedback_period(ctrl.control_rate, h)),
        bandwidth=None if explicit or not ctrl.feedback else ctrl.bandwidth,
        damping=None if explicit or not ctrl.feedback else ctrl.damping,
        kp=_leg(g.kp), kd=_leg(g.kd), crank_inertia=_leg(g.inertia), noise_deg=float(ctrl.noise_deg),
        seed=ctrl.seed, perturbed=tuple(changes),
        alpha_rms_deg=_leg(_rms(err[:, mo], axis=1)), alpha_max_deg=_leg(np.abs(err[:, mo]).max(axis=1)),
        alpha_rms_total_deg=float(_rms(err[:, mo])), alpha_max_total_deg=float(np.abs(err[:, mo]).max()),
        platform_rms_mm=float(_rms(err_mm[mo])), platform_max_mm=float(err_mm[mo].max()),
        tilt_rms_deg=float(_rms(tilt[mo])), tilt_max_deg=float(tilt[mo].max()),
        peak_torque=_leg(np.abs(app).max(axis=1)), peak_feedback=_leg(np.abs(fb).max(axis=1)),
        feedback_effort=_leg(effort), feedback_effort_total=float(effort.sum()),
        feedback_share=_leg(effort / np.where(total > 0, total, 1.0)),
        feedback_share_total=float(effort.sum() / max(total.sum(), 1e-300)),
        mechanical_energy=mech, mechanical_energy_plan=mech_plan, electrical_energy=elec,
        electrical_energy_plan=elec_plan, saturated_s=_leg(raw.saturation.saturated_s), saturation_max=_leg(raw.saturation.excess),
        saturation_limits=raw.saturation.limit_names(),
        settle_s=_settle(t, n, err_mm), settle_peak_mm=float(err_mm[after].max()),
        settle_peak_deg=float(np.abs(err[:, after]).max()), settle_final_mm=float(err_mm[-1]),
        residual_s=_settle(t, n, rest_mm), residual_peak_mm=float(rest_mm[after].max()),
        closure_residual_m=raw.closure, diverged_s=raw.diverged, waypoints=points, dwells=dwells, series=series)
