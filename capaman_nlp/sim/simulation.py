"""The stepping loop of an execution: the MuJoCo mechanism advanced step by step under the
crank controller (docs/execution.md#discretisation).

At step k of K (t_k = k h), per leg, with the state read at the start of the step:

    feedback, every m = round(1 / (f_c h)) steps, held in between (zero-order hold):
        u = Kp (alpha_ref(t_k) - alpha(t_k) - n_k) + Kd (alpha_ref'(t_k) - alpha'(t_k))
    command    tau_cmd = base_k + u          (base (3, K): the feedforward or the gravity torque)
    applied    tau = clip(g tau_cmd, lo(alpha'), hi(alpha'))          (:mod:`.saturation`)

then one MuJoCo step (RK4) with tau on the crank hinges, and the state is read back: crank
angles and rates, the platform's position and normal R e3, and every ``CLOSURE_EVERY`` steps
the loop-closure residual. n_k is white noise of the controller's ``noise_deg``, one draw per
leg and sample from a generator seeded with its ``seed``. When MuJoCo finds the accelerations
unbounded (its BADQACC warning: it resets its state) the loop stops; the rows after it hold
the last state, at rest, and zero torques.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..problem import Problem
from .control import Controller, Gains
from .replay import Replay, _mujoco
from .saturation import SaturationLog

CLOSURE_EVERY = 10  # steps between two loop-closure readings


def feedback_period(control_rate: float, h: float) -> int:
    """Steps between two feedback samples, m, at ``control_rate`` [Hz] with steps of ``h`` [s]."""
    return max(1, int(round(1.0 / (control_rate * h))))


def mechanism_at_start(
    real: Problem, mechanism: str, dt: float, h: float, alpha: np.ndarray, dalpha: np.ndarray
) -> Replay:
    """The simulated ``mechanism`` of the ``real`` (perturbed) machine with its drives, stepping
    by ``h`` [s] (its constraints' softness set from ``dt`` [s], as the replay's), at crank
    angles ``alpha`` (3,) [rad] and rates ``dalpha`` (3,) [rad/s].
    """
    sim = Replay(real, mechanism, dt, real.actuator_parameters)
    sim.model.opt.timestep = h
    sim.set_state(alpha, dalpha)
    return sim


@dataclass
class Trace:
    """What the stepping loop records over K steps: states (3, K + 1), ``alpha`` [rad] and
    ``dalpha`` [rad/s]; the platform's position ``P`` (3, K + 1) [m] and ``normal`` R e3
    (3, K + 1); torques of each step (3, K) [N m], ``applied`` and ``feedback``; the
    ``saturation`` log; ``closure``, the largest loop-closure residual [m]; ``diverged``, the
    time [s] at which MuJoCo found the accelerations unbounded (None: never).
    """

    alpha: np.ndarray
    dalpha: np.ndarray
    P: np.ndarray
    normal: np.ndarray
    applied: np.ndarray
    feedback: np.ndarray
    saturation: SaturationLog
    closure: float
    diverged: float | None = None


class _States:
    """Rows 0 .. K of MuJoCo's state: qpos, qvel and the platform's orientation matrix."""

    def __init__(self, sim: Replay, K: int) -> None:
        m = sim.model
        self.sim, self.body = sim, m.body("platform").id
        self.qpos, self.qvel, self.xmat = (
            np.empty((K + 1, m.nq)),
            np.empty((K + 1, m.nv)),
            np.empty((K + 1, 9)),
        )
        self.qa, self.va = np.array(sim.q_alpha), np.array(sim.v_alpha)

    def read(self, k: int) -> None:
        """Row ``k`` from MuJoCo's current state."""
        d = self.sim.data
        self.qpos[k], self.qvel[k], self.xmat[k] = d.qpos, d.qvel, d.xmat[self.body]

    def hold(self, k: int) -> None:
        """The rows after ``k`` repeat row ``k``, at rest."""
        self.qpos[k + 1 :], self.qvel[k + 1 :], self.xmat[k + 1 :] = self.qpos[k], 0.0, self.xmat[k]

    def trace(
        self,
        applied: np.ndarray,
        feedback: np.ndarray,
        saturation: SaturationLog,
        closure: float,
        diverged: float | None,
    ) -> Trace:
        qf = self.sim.q_free
        return Trace(
            alpha=self.qpos[:, self.qa].T,
            dalpha=self.qvel[:, self.va].T,
            P=self.qpos[:, qf : qf + 3].T,
            normal=self.xmat[:, 2::3].T,
            applied=applied.T,
            feedback=feedback.T,
            saturation=saturation,
            closure=closure,
            diverged=diverged,
        )


def _noise(ctrl: Controller, samples: int) -> np.ndarray | None:
    """(samples, 3) [rad]: the noise on the measured crank angles at each feedback sample."""
    rng = np.random.default_rng(ctrl.seed)
    return (
        np.radians(ctrl.noise_deg) * rng.standard_normal((samples, 3))
        if ctrl.noise_deg > 0
        else None
    )


def simulate(
    sim: Replay,
    base: np.ndarray,  # (3, K) N m, the feedforward or gravity torque of each step
    ref: list[np.ndarray],  # [alpha_ref, alpha_ref', ...] (3, K + 1) each, rad, rad/s
    ctrl: Controller,
    g: Gains,
    saturation: SaturationLog,
    drive_gain: np.ndarray,  # (3,), the drives' g
    h: float,  # s, the step
) -> Trace:
    """Step ``sim`` through the K steps of ``base`` under the controller (module doc)."""
    mujoco = _mujoco()
    K = base.shape[1]
    m = feedback_period(ctrl.control_rate, h)
    bad = sim.data.warning[mujoco.mjtWarning.mjWARN_BADQACC]
    noise = _noise(ctrl, K // m + 1)
    states = _States(sim, K)
    qpos, qvel, qa, va = states.qpos, states.qvel, states.qa, states.va
    applied, feedback = np.empty((K, 3)), np.zeros((K, 3))
    closure, diverged, resets = sim.closure_residual(), None, bad.number
    states.read(0)
    u = np.zeros(3)
    a_ref, da_ref, base_t = ref[0].T, ref[1].T, base.T
    for k in range(K):
        rate = qvel[k, va]
        if ctrl.feedback and k % m == 0:
            y = qpos[k, qa] if noise is None else qpos[k, qa] + noise[k // m]
            u = g.kp * (a_ref[k] - y) + g.kd * (da_ref[k] - rate)
        tau = saturation.clip((base_t[k] + u) * drive_gain, rate)
        applied[k], feedback[k] = tau, u
        sim.data.ctrl[:] = tau
        mujoco.mj_step(sim.model, sim.data)
        if bad.number != resets:  # MuJoCo reset a diverged state: stop, hold the last one
            diverged = (k + 1) * h
            states.hold(k)
            applied[k:], feedback[k:] = 0.0, 0.0
            break
        states.read(k + 1)
        if (k + 1) % CLOSURE_EVERY == 0 or k + 1 == K:
            closure = max(closure, sim.closure_residual())
    return states.trace(applied, feedback, saturation, closure, diverged)
