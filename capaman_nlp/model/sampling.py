"""Numeric evaluation of a spline trajectory: samples on a grid and the accurate energy.

Everything goes through the same CasADi graphs as the NLP (``pose_function``,
``torque_function``), evaluated on many states at once. :func:`energy` integrates
accurately (Gauss-Legendre on ``DENSE`` sub-intervals per knot span); the integrand
|tau alpha'| has kinks where the power changes sign, which is what limits the NLP's
node quadrature.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..exceptions import quote
from .actuators import actuator_parameters_of, motor_quantities, supply_power
from .bspline import ClampedBSpline
from .columns import columnwise
from .dynamics import actuator_torques
from .kinematics import pose_function
from .machine import parameters_of
from .timeline import Timeline

DENSE = 32  # sub-intervals per knot span for the accurate energy (~1e-6 rel.)
DENSE_NODES = 6  # Gauss-Legendre nodes per sub-interval
RATE = 1000.0  # Hz, default verification and output grid
#: absolute / positive / signed: of the crank torques' mechanical power tau alpha';
#: electrical: of the supply power of the motors (:mod:`.actuators`).
ENERGY_MODES = ("absolute", "positive", "signed", "electrical")


@dataclass(frozen=True)
class Samples:
    """A trajectory sampled at N times; every array is (3, N) unless said otherwise.

    Sampled at a single time (a 0-d ``t``), the time axis is dropped: ``t`` is 0-d and
    every (3, N) array is (3,), ``reach`` (2,), ``actuators`` still (3, 8).

    Attributes:
        t: (N,) times [s]. alpha, dalpha, ddalpha, jerk: crank angles [rad] and their
        1st-3rd time derivatives [rad/s, rad/s^2, rad/s^3]. tau: actuator torques [N m].
        power: tau_i alpha_i' [W]. P: platform centre [m] (x, y, z rows). s: slider
        strokes [m]. reach: (2, N) existence margins of the pose (> 0 where it exists).
        actuators: (3, 8) motor parameters or None; motor: with them, the
        :func:`~capaman_nlp.model.actuators.motor_quantities` (exact Coulomb sign), each (3, N).
    """

    t: np.ndarray
    alpha: np.ndarray
    dalpha: np.ndarray
    ddalpha: np.ndarray
    jerk: np.ndarray
    tau: np.ndarray
    power: np.ndarray
    P: np.ndarray
    s: np.ndarray
    reach: np.ndarray
    actuators: np.ndarray | None = None
    motor: dict[str, np.ndarray] | None = None

    def column(self, k: int) -> Samples:
        """The samples at the k-th time alone, the time axis dropped (see the class doc)."""
        return Samples(
            t=self.t[k],
            alpha=self.alpha[:, k],
            dalpha=self.dalpha[:, k],
            ddalpha=self.ddalpha[:, k],
            jerk=self.jerk[:, k],
            tau=self.tau[:, k],
            power=self.power[:, k],
            P=self.P[:, k],
            s=self.s[:, k],
            reach=self.reach[:, k],
            actuators=self.actuators,
            motor=None if self.motor is None else {name: v[:, k] for name, v in self.motor.items()},
        )


def end_tolerance(total: float) -> float:
    """How far [s] outside [0, total] a time still counts as the end it rounds to: 1e-9
    max(1, total), as a saved plan's Tt may differ from its segments' sum by that much and
    an exported time is rounded to whole nanoseconds.
    """
    return 1e-9 * max(1.0, total)


def check_times(t: Any, total: float, hold: bool = False) -> np.ndarray:
    """``t`` as a float array (0-d or (N,), N >= 1), every time finite and, unless
    ``hold``, in [0, total] (within :func:`end_tolerance`).

    Raises:
        ValueError: naming ``t`` and the offending value.
    """
    try:
        times = np.asarray(t, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"t = {quote(t)}: must be a time [s] or a 1-D array of times") from None
    if times.ndim > 1:
        raise ValueError(
            f"t: must be a time [s] or a 1-D array of times, not an array of shape {times.shape}"
        )
    if times.size == 0:
        raise ValueError("t = []: must hold at least one time [s]")
    finite = np.isfinite(times)
    if not finite.all():
        raise ValueError(f"t = {times[~finite].flat[0]}: every time must be finite [s]")
    tol = end_tolerance(total)
    lo, hi = float(times.min()), float(times.max())
    if not hold and (lo < -tol or hi > total + tol):
        raise ValueError(
            f"t = {lo if lo < -tol else hi!r}: outside [0, {float(total)!r}] s, the plan's time "
            "(hold=True holds the end states)"
        )
    return times


def sample(
    machine: Any,
    model: str,
    control_points: np.ndarray,
    travel_time: float,
    t: np.ndarray,
    degree: int = 3,
    actuators: np.ndarray | None = None,
    *,
    node: Any = None,
) -> Samples:
    """States, torques, power, platform centre and strokes at times ``t`` [s].

    Args:
        machine: a problem or its (13,) parameter vector; model: ``simplified`` or
        ``complete``; control_points: (3, n) [rad]; travel_time: Tt [s]; t: (N,) in
        [0, Tt] or one time (see :func:`sample_path`); degree: of the clamped B-spline;
        actuators: (3, 8) motor parameters (default: the machine's
        ``actuator_parameters``, if any); node: see :func:`sample_path`.
    """
    return sample_path(
        machine, model, Timeline.of(control_points, travel_time, degree), t, actuators, node=node
    )


def state_torques(
    machine: Any,
    model: str,
    alpha: np.ndarray,
    dalpha: np.ndarray,
    ddalpha: np.ndarray,
    node: Any = None,
) -> np.ndarray:
    """(3, N) actuator torques [N m] at N states, ``alpha``, ``dalpha``, ``ddalpha`` (3, N)
    each [rad, rad/s, rad/s^2]: by the compiled per-node function ``node`` where given
    (its outputs 3:6, the same numbers; see :func:`sample_path`), else by ``model``'s graph.
    """
    if node is None:
        return np.asarray(actuator_torques(machine, alpha, dalpha, ddalpha, model))
    return columnwise(node, alpha, dalpha, ddalpha, parameters_of(machine))[0][3:6]


def sample_path(
    machine: Any,
    model: str,
    path: Timeline,
    t: Any,
    actuators: np.ndarray | None = None,
    *,
    hold: bool = False,
    node: Any = None,
) -> Samples:
    """:func:`sample` of a task's :class:`~.timeline.Timeline` (segments and dwells) at times
    ``t`` [s].

    ``t``: one time (the :class:`Samples` then drop the time axis) or (N,) times, finite,
    in [0, path.total] (a time within :func:`end_tolerance` of an end is that end).
    ``hold``: a time before 0 or after the end is allowed and sees the end state held at
    rest: the pose at 0 (or at the end), rates, accelerations and jerks zero, so the
    torques are the static holding torques and the power zero. ``node``: the compiled
    per-node function of ``model`` (``y = (tau_i alpha_i', tau, s, reach)``, built from
    this model's graphs by ``transcription.compiled``), which gives the same torques
    several times faster than the interpreted graph; None evaluates the graph.

    Raises:
        ValueError: naming ``t``, for an empty, non-finite or out-of-range time.
    """
    times = check_times(t, path.total, hold)
    grid = np.atleast_1d(times)
    tol = end_tolerance(path.total)
    a, da, dda, jerk = path.states(np.clip(grid, 0.0, path.total))
    if hold:
        outside = (grid < -tol) | (grid > path.total + tol)
        if outside.any():
            for q in (da, dda, jerk):
                q[:, outside] = 0.0
    tau = state_torques(machine, model, a, da, dda, node)
    P, _, s, reach = columnwise(pose_function(), a, parameters_of(machine))
    act = (
        actuator_parameters_of(machine) if actuators is None else np.asarray(actuators, dtype=float)
    )
    motor = None if act is None else motor_quantities(act, tau, da, dda, exact=True)
    S = Samples(
        t=grid,
        alpha=a,
        dalpha=da,
        ddalpha=dda,
        jerk=jerk,
        tau=tau,
        power=tau * da,
        P=P,
        s=s,
        reach=reach,
        actuators=act,
        motor=motor,
    )
    return S.column(0) if times.ndim == 0 else S


def check_rate(rate: Any, travel_time: float) -> None:
    """Raise a ValueError naming ``rate`` unless it is a finite frequency > 0 [Hz], or
    naming ``travel_time`` unless that is a finite time > 0 [s].
    """
    try:
        r = float(rate)
    except (TypeError, ValueError):
        r = float("nan")
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"rate = {quote(rate)}: must be a finite frequency > 0 [Hz]")
    if not (np.isfinite(travel_time) and travel_time > 0):
        raise ValueError(f"travel_time = {quote(travel_time)}: must be a finite time > 0 [s]")


def fine_grid(travel_time: float, rate: float = RATE) -> np.ndarray:
    """Times 0, 1/rate, ... and Tt itself [s].

    Raises:
        ValueError: naming ``rate`` (or ``travel_time``) for one that is not finite and > 0.
    """
    check_rate(rate, travel_time)
    t = np.arange(0.0, travel_time, 1.0 / rate)
    return np.append(t, travel_time) if travel_time - t[-1] > 1e-12 else t


def uniform_grid(travel_time: float, rate: float) -> tuple[np.ndarray, float]:
    """(t, actual rate [Hz]): Tt split into a whole number of equal steps, the step as close
    to 1/rate as that allows, the last sample exactly at Tt (ValueError as :func:`fine_grid`).
    """
    check_rate(rate, travel_time)
    steps = max(1, int(round(travel_time * rate)))
    return np.linspace(0.0, travel_time, steps + 1), steps / travel_time


def work_integrand(power: np.ndarray, mode: str) -> np.ndarray:
    """The integrand of E for a mechanical energy mode: |p| (absolute), max(p, 0)
    (positive) or p (signed) [W].
    """
    return {"absolute": np.abs(power), "positive": np.maximum(power, 0.0), "signed": power}[mode]


def energy_integrand(S: Samples, mode: str) -> np.ndarray:
    """(3, N) integrand of E [W]: :func:`work_integrand` of the crank power, or for
    ``electrical`` the supply power max(P, 0) + eta min(P, 0) of the motors.
    """
    if mode != "electrical":
        return work_integrand(S.power, mode)
    if S.motor is None or S.actuators is None:
        raise ValueError("the electrical energy needs an actuator model")
    return supply_power(S.actuators, S.motor["power"])


def energy(
    machine: Any,
    model: str,
    control_points: np.ndarray,
    travel_time: float,
    mode: str,
    degree: int = 3,
    actuators: np.ndarray | None = None,
) -> float:
    """Accurate E [J]: the absolute, positive or signed actuator work of a trajectory, or
    the electrical energy from the supply (``electrical``; Coulomb friction exact).
    """
    spline = ClampedBSpline(np.asarray(control_points).shape[1], degree)
    x, w = np.polynomial.legendre.leggauss(DENSE_NODES)
    edges = np.linspace(0.0, 1.0, spline.spans * DENSE + 1)
    h = np.diff(edges)
    u = (edges[:-1, None] + h[:, None] * (x + 1) / 2).ravel()
    wu = (h[:, None] * w / 2).ravel()
    S = sample(machine, model, control_points, travel_time, u * travel_time, degree, actuators)
    return float(travel_time * np.sum(energy_integrand(S, mode).sum(axis=0) * wu))


def max_jerk(control_points: np.ndarray, travel_time: float, degree: int = 3) -> float:
    """J = max_i,t |alpha_i'''| [rad/s^3], exact per knot span (cubic; a bound above)."""
    cp = np.asarray(control_points)
    d3 = ClampedBSpline(cp.shape[1], degree).span_jerk_matrix()
    return float(np.max(np.abs(cp @ d3.T))) / travel_time**3
