"""What an execution tracks: its time steps, the reference and the torques a model gives it
(docs/execution.md#discretisation).

Time steps (:class:`Steps`): the motion lasts T_m = cycles T (T the plan's cycle, its total
time) in n = max(1, round(T_m / dt)) steps of h = T_m / n, so that a step lands on the end of
the motion exactly; the settle window of S s continues with round(S / h) more steps of the
same h, K steps in all.

Reference (:func:`reference`): [alpha_ref, alpha_ref', alpha_ref''] at times t, the plan at
t mod T (cycle after cycle) up to T_m, then its end pose held at rest.

Torques (:func:`model_torques`, :func:`feedforward`): the joint torques a model says the
states (alpha, alpha', alpha'') need, taken at the middle of each step as in the open-loop
replay: inverse dynamics tau = M(alpha) alpha'' + h(alpha, alpha'), plus on the simplified
mechanism its 1 g legs' own torques, and with motors the joint torque
tau + J_r N^2 alpha'' + b_v alpha' + tau_c sgn(alpha') (docs/motors.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..model.actuators import motor_quantities
from ..model.dynamics import actuator_torques
from ..model.timeline import Timeline
from ..problem import Problem
from ..records import Solution
from .replay import legs_torques


@dataclass(frozen=True)
class Steps:
    """The run's time axis: ``t`` (K + 1,) [s], of which steps 0 .. ``n`` - 1 are the motion's."""

    t: np.ndarray
    n: int

    @classmethod
    def of(cls, path: Timeline, cycles: int, settle: float, dt: float) -> Steps:
        """The steps of ``cycles`` times round ``path`` and a settle window of ``settle`` [s],
        at about ``dt`` [s] (module doc).
        """
        motion = cycles * path.total
        n = max(1, int(round(motion / dt)))
        return cls(
            t=np.arange(n + int(round(settle / (motion / n))) + 1) * motion / n, n=n
        )  # as replay()'s

    @property
    def h(self) -> float:
        """The step [s]."""
        return float(self.t[1] - self.t[0])

    @property
    def motion(self) -> float:
        """The motion's end, T_m [s]."""
        return float(self.t[self.n])

    @property
    def middles(self) -> np.ndarray:
        """(K,) [s]: the middle of each step, where the torques are taken (as replay()'s)."""
        return (np.arange(len(self.t) - 1) + 0.5) * self.motion / self.n


def reference(path: Timeline, t: np.ndarray, motion: float) -> list[np.ndarray]:
    """[alpha, alpha', alpha''] (3, len(t)) each [rad, rad/s, rad/s^2] of the plan repeated up
    to ``motion`` [s], then held at rest at its end pose.
    """
    total = path.total
    c = np.clip(t, 0.0, motion)
    turns = np.floor(c / total * (1 - 1e-15))
    local = np.clip(c - turns * total, 0.0, total)
    a, da, dda, _ = path.states(local)
    after = t > motion * (1 + 1e-14)
    da[:, after], dda[:, after] = 0.0, 0.0
    return [a, da, dda]


def model_torques(
    problem: Problem, model: str, mechanism: str, a: np.ndarray, da: np.ndarray, dda: np.ndarray
) -> np.ndarray:
    """Joint torques (3, N) [N m] the controller's ``model`` says states (3, N) need on the
    ``mechanism``: inverse dynamics (+ the simplified mechanism's small leg bodies), and with
    motors the rotor and friction terms.
    """
    tau = actuator_torques(problem, a, da, dda, model)
    if mechanism == "simplified":
        tau = tau + legs_torques(problem, a, da, dda)
    act = problem.actuator_parameters
    if act is not None:
        tau = motor_quantities(act, tau, da, dda, exact=True)["joint_torque"]
    return np.asarray(tau)


def feedforward(
    solution: Solution, control: str, mechanism: str, middle: list[np.ndarray]
) -> tuple[np.ndarray, np.ndarray]:
    """(base, plan) (3, K) each [N m], on the nominal machine at the reference ``middle`` of
    each step: ``plan`` the plan's own torques (its model's), ``base`` the torque the feedback
    is added to: the plan's, or under ``pd`` the static torque tau_g that holds the reference
    pose (the executed mechanism's model at zero rates and accelerations).
    """
    nominal = solution.problem
    plan = model_torques(nominal, solution.model, mechanism, *middle)
    if control != "pd":
        return plan, plan
    z = np.zeros_like(middle[0])
    return model_torques(nominal, mechanism, mechanism, middle[0], z, z), plan
