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

from .actuators import actuator_parameters_of, motor_quantities, supply_power
from .bspline import ClampedBSpline
from .dynamics import actuator_torques
from .kinematics import pose_function
from .machine import parameters_of
from .path import Path

DENSE = 32            # sub-intervals per knot span for the accurate energy (~1e-6 rel.)
DENSE_NODES = 6       # Gauss-Legendre nodes per sub-interval
RATE = 1000.0         # Hz, default verification and output grid
#: absolute / positive / signed: of the crank torques' mechanical power tau alpha';
#: electrical: of the supply power of the motors (:mod:`.actuators`).
ENERGY_MODES = ("absolute", "positive", "signed", "electrical")


@dataclass(frozen=True)
class Samples:
    """A trajectory sampled at N times; every array is (3, N) unless said otherwise.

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


def sample(machine: Any, model: str, control_points: np.ndarray, travel_time: float,
           t: np.ndarray, degree: int = 3, actuators: np.ndarray | None = None) -> Samples:
    """States, torques, power, platform centre and strokes at times ``t`` [s].

    Args:
        machine: a problem or its (13,) parameter vector; model: ``simplified`` or
        ``complete``; control_points: (3, n) [rad]; travel_time: Tt [s]; t: (N,) in
        [0, Tt]; degree: of the clamped B-spline; actuators: (3, 8) motor parameters
        (default: the machine's ``actuator_parameters``, if any).
    """
    return sample_path(machine, model, Path.of(control_points, travel_time, degree), t, actuators)


def sample_path(machine: Any, model: str, path: Path, t: np.ndarray,
                actuators: np.ndarray | None = None) -> Samples:
    """:func:`sample` of a task's :class:`~.path.Path` (segments and dwells) at times ``t`` [s]."""
    a, da, dda, jerk = path.states(t)
    tau = actuator_torques(machine, a, da, dda, model)
    P, _, s, reach = pose_function()(a, parameters_of(machine))
    act = actuator_parameters_of(machine) if actuators is None else np.asarray(actuators, dtype=float)
    motor = None if act is None else motor_quantities(act, tau, da, dda, exact=True)
    return Samples(t=np.asarray(t, dtype=float), alpha=a, dalpha=da, ddalpha=dda, jerk=jerk,
                   tau=tau, power=tau * da, P=np.array(P), s=np.array(s), reach=np.array(reach),
                   actuators=act, motor=motor)


def fine_grid(travel_time: float, rate: float = RATE) -> np.ndarray:
    """Times 0, 1/rate, ... and Tt itself [s]."""
    t = np.arange(0.0, travel_time, 1.0 / rate)
    return np.append(t, travel_time) if travel_time - t[-1] > 1e-12 else t


def uniform_grid(travel_time: float, rate: float) -> tuple[np.ndarray, float]:
    """(t, actual rate [Hz]): Tt split into a whole number of equal steps, the step as close
    to 1/rate as that allows, the last sample exactly at Tt.
    """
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


def energy(machine: Any, model: str, control_points: np.ndarray, travel_time: float,
           mode: str, degree: int = 3, actuators: np.ndarray | None = None) -> float:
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
    return float(np.max(np.abs(cp @ d3.T))) / travel_time ** 3
