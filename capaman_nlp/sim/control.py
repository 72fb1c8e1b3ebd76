"""The crank controller of a closed-loop execution: settings, gains and saturation.

Per leg i, at the control instants t_k (zero-order hold in between; docs/execution.md):

    e = alpha_ref(t_k) - (alpha(t_k) + n_k),   e' = alpha_ref'(t_k) - alpha'(t_k)
    feedback  u_i = Kp_i e_i + Kd_i e_i'
    computed-torque:  tau = tau_plan(t) + u        pd:  tau = tau_g(alpha_ref(t)) + u
    open-loop:        tau = tau_plan(t)

tau_plan is the plan's torque (its joint torque with a motor model), tau_g the static
torque that holds the planned pose (inverse dynamics at zero rates), n_k white noise of
standard deviation ``noise_deg``. Gains from a closed-loop bandwidth w = 2 pi f and
damping zeta: Kp_i = M_ii w^2, Kd_i = 2 zeta M_ii w, M_ii the diagonal of the crank-space
inertia at the start pose (:func:`crank_inertia`). The applied torque is saturated
(:class:`Saturation`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..model.dynamics import actuator_torques
from ..problem import Problem

CONTROLS = ("open-loop", "computed-torque", "pd")
#: Default closed-loop bandwidth [Hz] (docs/execution.md#gains: 4.5x the mechanism's
#: open-loop instability rate, 100x under the control rate, within a small geared motor's torque).
DEFAULT_BANDWIDTH = 10.0
DEFAULT_RATE = 1000.0  # Hz, control rate (zero-order hold of the feedback)


@dataclass(frozen=True)
class Controller:
    """Settings of the crank controller (module doc); SI units, ``noise_deg`` in degrees.

    ``kp`` [N m/rad], ``kd`` [N m s/rad]: explicit gains (3,), overriding the bandwidth.
    """

    control: str = "computed-torque"
    bandwidth: float = DEFAULT_BANDWIDTH
    damping: float = 1.0
    kp: tuple[float, float, float] | None = None
    kd: tuple[float, float, float] | None = None
    control_rate: float = DEFAULT_RATE
    noise_deg: float = 0.0
    seed: int = 0

    def __post_init__(self) -> None:
        if self.control not in CONTROLS:
            raise ProblemError("control", self.control, f"must be one of {', '.join(CONTROLS)}")
        _positive("bandwidth", self.bandwidth, 1e-3, 1e3, "Hz")
        _positive("damping", self.damping, 1e-3, 100.0, "")
        _positive("control_rate", self.control_rate, 1.0, 1e6, "Hz")
        if not (
            isinstance(self.noise_deg, (int, float))
            and math.isfinite(self.noise_deg)
            and 0 <= self.noise_deg <= 10
        ):
            raise ProblemError("noise_deg", self.noise_deg, "must be in [0, 10] deg")
        if (
            isinstance(self.seed, bool)
            or not isinstance(self.seed, int)
            or not 0 <= self.seed < 2**63
        ):
            raise ProblemError("seed", self.seed, "must be an integer >= 0")
        for name in ("kp", "kd"):
            v = getattr(self, name)
            if v is not None:
                object.__setattr__(self, name, _per_leg(name, v))

    @property
    def feedback(self) -> bool:
        """Whether there is a feedback loop at all."""
        return self.control != "open-loop"


def _positive(key: str, value: Any, low: float, high: float, unit: str) -> None:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not low <= value <= high:
        raise ProblemError(
            key, value, f"must be a number in [{low:g}, {high:g}]{' ' + unit if unit else ''}"
        )


def _per_leg(key: str, value: Any) -> tuple[float, float, float]:
    vals = [value] if isinstance(value, (int, float)) else list(value)
    if len(vals) not in (1, 3):
        raise ProblemError(key, value, "must be one number or three (one per leg)")
    for v in vals:
        if (
            isinstance(v, bool)
            or not isinstance(v, (int, float))
            or not (math.isfinite(v) and v >= 0)
        ):
            raise ProblemError(key, value, "every gain must be a finite number >= 0")
    x = [float(v) for v in vals] * (3 if len(vals) == 1 else 1)
    return (x[0], x[1], x[2])


def crank_inertia(problem: Problem, alpha: np.ndarray, model: str = "complete") -> np.ndarray:
    """(3, 3) crank-space inertia M(alpha) [kg m^2]: tau = M(alpha) alpha'' + h(alpha, alpha').

    Inverse dynamics is exactly linear in the accelerations, so column j is
    ``actuator_torques(alpha, 0, e_j) - actuator_torques(alpha, 0, 0)`` (a unit
    difference, exact up to round-off). With a motor model the reflected rotor inertia
    J_r N^2 is added to the diagonal.
    """
    z = np.zeros(3)
    base = actuator_torques(problem, alpha, z, z, model)
    M = np.column_stack(
        [actuator_torques(problem, alpha, z, np.eye(3)[j], model) - base for j in range(3)]
    )
    act = problem.actuator_parameters
    if act is not None:
        M = M + np.diag(act[:, 1] * act[:, 0] ** 2)
    return M


@dataclass(frozen=True)
class Gains:
    """Kp [N m/rad], Kd [N m s/rad] per leg, and the M_ii [kg m^2] they came from."""

    kp: np.ndarray
    kd: np.ndarray
    inertia: np.ndarray


def gains(ctrl: Controller, problem: Problem, alpha0: np.ndarray, model: str) -> Gains:
    """The gains of ``ctrl``: explicit, or from its bandwidth and damping (module doc),
    with M_ii of the nominal ``problem``'s ``model`` at ``alpha0`` [rad].
    """
    m = np.diag(crank_inertia(problem, alpha0, model)).copy()
    w = 2.0 * math.pi * ctrl.bandwidth
    kp = np.array(ctrl.kp) if ctrl.kp is not None else m * w * w
    kd = np.array(ctrl.kd) if ctrl.kd is not None else 2.0 * ctrl.damping * m * w
    if not ctrl.feedback:
        kp, kd = np.zeros(3), np.zeros(3)
    return Gains(kp=kp, kd=kd, inertia=m)


class Saturation:
    """Bounds on the joint torque [N m] each drive can apply, per leg.

    ``limits.torque`` bounds the torque at the crank. With a motor model, the current
    limit |I| <= I_max, the motor-torque limit |k_t I| <= tau_m,max and the supply voltage
    |k_t N alpha' + R I| <= U_max (R > 0) bound I, hence tau = N k_t I; the voltage bound
    moves with the crank rate alpha' (taken at the start of each step).
    """

    def __init__(self, problem: Problem) -> None:
        tl = problem.torque_limits
        lo, hi = tl[:, 0].copy(), tl[:, 1].copy()
        self.lo_name, self.hi_name = ["torque"] * 3, ["torque"] * 3
        self.nkt = np.ones(3)
        self.voltage = None
        act = problem.actuator_parameters
        if act is not None:
            N, kt, R = act[:, 0], act[:, 4], act[:, 5]
            self.nkt = N * kt
            for kind, bound in (
                ("current", problem.motor_limits("current") * self.nkt),
                ("motor_torque", problem.motor_limits("motor_torque") * N),
            ):
                for i in range(3):
                    if bound[i] < hi[i]:
                        hi[i], self.hi_name[i] = bound[i], kind
                    if -bound[i] > lo[i]:
                        lo[i], self.lo_name[i] = -bound[i], kind
            U = problem.motor_limits("voltage")
            U = np.where(R > 0, problem.motor_limits("voltage"), np.inf)  # R = 0: I does not set U
            if np.isfinite(U).any():
                self.voltage = (U, np.where(R > 0, R, 1.0))
        self.lo, self.hi = lo, hi

    def bounds(self, rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) (3,) each [N m] at crank rates ``rate`` (3,) [rad/s]."""
        if self.voltage is None:
            return self.lo, self.hi
        vlo, vhi = self._voltage(rate)
        return np.maximum(self.lo, vlo), np.minimum(self.hi, vhi)

    def _voltage(self, rate: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        assert self.voltage is not None
        U, R = self.voltage
        back = self.nkt * rate  # back-EMF [V]
        with np.errstate(invalid="ignore"):  # inf - finite stays inf
            return (-U - back) / R * self.nkt, (U - back) / R * self.nkt

    def binding(self, rate: np.ndarray, leg: int, upper: bool) -> str:
        """Name of the limit that bounds ``leg`` on its upper (or lower) side at ``rate``."""
        name = (self.hi_name if upper else self.lo_name)[leg]
        if self.voltage is None:
            return name
        vlo, vhi = self._voltage(rate)
        if upper:
            return "voltage" if vhi[leg] < self.hi[leg] else name
        return "voltage" if vlo[leg] > self.lo[leg] else name
