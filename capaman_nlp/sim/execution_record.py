"""The record of one execution: :class:`Execution` (its metrics), the errors at a task's points
(:class:`PointError`) and over its dwells (:class:`DwellError`), and the step-by-step
:class:`Series` the figures draw.

Plain frozen data: :func:`.execution.execute` fills it, :mod:`.metrics` says how each field is
computed (docs/execution.md#metrics), :mod:`.execution_report` writes it. Per-leg values are
tuples (leg 1, leg 2, leg 3); ``summary()`` is ``replay.json``'s ``execution``.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field, fields
from typing import Any

import numpy as np

from .perturb import Change

#: A value per leg: legs 1, 2, 3.
Leg = tuple[float, float, float]


def leg(x: Any) -> Leg:
    """The three numbers of ``x`` (any shape holding 3 values) as a per-leg tuple of floats."""
    v = [float(a) for a in np.ravel(x)]
    return (v[0], v[1], v[2])


@dataclass(frozen=True)
class PointError:
    """Tracking at point ``point`` of the plan (a task's start, waypoint, stop or end) in cycle
    ``cycle`` (from 1), reached at time ``t`` [s]: the crank errors |alpha - alpha_ref| per
    leg [deg] and the platform position error |P - P_ref| [mm].
    """

    point: int
    cycle: int
    t: float
    alpha_error_deg: tuple[float, float, float]
    platform_error_mm: float


@dataclass(frozen=True)
class DwellError:
    """Tracking during a dwell at point ``point`` of cycle ``cycle``, from ``start`` to ``end`` [s]:
    the largest crank errors per leg [deg], the largest and the final platform position error [mm].
    """

    point: int
    cycle: int
    start: float
    end: float
    alpha_max_deg: tuple[float, float, float]
    platform_max_mm: float
    platform_end_mm: float


@dataclass(frozen=True)
class Series:
    """The run, step by step, over K steps (``motion_steps`` of them the motion's):

    - ``t`` (K + 1,) [s]; states (3, K + 1): ``alpha`` and ``alpha_ref`` [rad], ``dalpha`` [rad/s];
    - platform errors (K + 1,): position ``platform_error_mm`` [mm], tilt ``tilt_error_deg`` [deg];
    - torques of each step (3, K) [N m]: ``plan`` the plan's (feedforward or gravity
      compensation), ``applied`` after saturation, ``feedback`` the feedback command.
    """

    t: np.ndarray
    alpha: np.ndarray
    alpha_ref: np.ndarray
    dalpha: np.ndarray
    platform_error_mm: np.ndarray
    tilt_error_deg: np.ndarray
    plan: np.ndarray
    applied: np.ndarray
    feedback: np.ndarray
    motion_steps: int


@dataclass(frozen=True)
class Execution:
    """Metrics of one execution (docs/execution.md#metrics); per-leg tuples are legs 1, 2, 3.

    Over the motion [0, ``motion_time``]: crank errors [deg], platform position [mm] and
    tilt [deg] errors, peak applied and feedback torques [N m], the feedback effort
    (integral of u^2 [N^2 m^2 s]) and its share of the integral of the applied torque
    squared, the energies [J] beside the plan's. Over the whole run: saturation (time [s],
    largest excess [N m], the binding limits) and the loop-closure residual [m]. After the
    motion: the time to settle within 0.1 mm of the planned end position (None: not within
    the window), the peak errors in the settle window and the error at its end; and the
    residual motion alone: the time after which the platform stays within 0.1 mm of where
    it comes to rest (its position at the window's end) and the largest distance from there.
    ``diverged_s``: when MuJoCo found the motion unbounded and stopped (the metrics then
    hold the last state before it); None for a run to the end.
    """

    control: str
    mechanism: str
    plan_model: str
    dt: float
    steps: int
    motion_time: float
    settle_window: float
    cycles: int
    control_rate: float
    bandwidth: float | None
    damping: float | None
    kp: Leg
    kd: Leg
    crank_inertia: Leg
    noise_deg: float
    seed: int
    perturbed: tuple[Change, ...]
    alpha_rms_deg: Leg
    alpha_max_deg: Leg
    alpha_rms_total_deg: float
    alpha_max_total_deg: float
    platform_rms_mm: float
    platform_max_mm: float
    tilt_rms_deg: float
    tilt_max_deg: float
    peak_torque: Leg
    peak_feedback: Leg
    feedback_effort: Leg
    feedback_effort_total: float
    feedback_share: Leg
    feedback_share_total: float
    mechanical_energy: Leg
    mechanical_energy_plan: Leg
    electrical_energy: Leg | None
    electrical_energy_plan: Leg | None
    saturated_s: Leg
    saturation_max: Leg
    saturation_limits: tuple[tuple[str, ...], tuple[str, ...], tuple[str, ...]]
    settle_s: float | None
    settle_peak_mm: float
    settle_peak_deg: float
    settle_final_mm: float
    residual_s: float | None
    residual_peak_mm: float
    closure_residual_m: float
    diverged_s: float | None = None
    waypoints: tuple[PointError, ...] = ()
    dwells: tuple[DwellError, ...] = ()
    series: Series | None = field(default=None, repr=False, compare=False)

    def summary(self) -> dict[str, Any]:
        """Plain data of the metrics (no time series): ``replay.json``'s ``execution``."""
        d = {
            f.name: getattr(self, f.name)
            for f in fields(self)
            if f.name not in ("series", "perturbed")
        }
        d["waypoints"] = [asdict(p) for p in self.waypoints]
        d["dwells"] = [asdict(w) for w in self.dwells]
        d["perturbed"] = {c.key: c.to_dict() for c in self.perturbed}
        return d
