"""Run a plan as a robot would: closed-loop execution in MuJoCo, with model error
(docs/execution.md).

``execute(solution, control=..., perturb=...)`` drives the MuJoCo mechanism (:mod:`.replay`),
built from the perturbed problem (:mod:`.perturb`), with the crank controller of
:mod:`.control`, continuously over the whole plan (a task's segments and dwells, ``cycles``
times round a cycle) and a settle window after it that holds the end pose; the plan and the
feedforward stay the nominal ones. It returns an :class:`.execution_record.Execution`:
tracking errors, torques, feedback effort, energies, saturation, residual motion and the
errors at a task's points. One execution, module by module:

1. :mod:`.reference`: the time steps, the reference the cranks track and the torques the
   controller adds its feedback to (the plan's, or the gravity torque under ``pd``);
2. :mod:`.control`: the gains;
3. :mod:`.simulation`: the stepping loop, the applied torque saturated by :mod:`.saturation`;
4. :mod:`.metrics`: the record's numbers, a task's points and dwells by :mod:`.task_errors`.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ..exceptions import ProblemError
from ..records import Solution
from .control import Controller, Saturation, gains
from .execution_record import Execution
from .metrics import metrics
from .perturb import perturbed
from .reference import Steps, feedforward, reference
from .saturation import SaturationLog, drive_gain
from .simulation import mechanism_at_start, simulate

DEFAULT_DT = {"complete": 1e-4, "simplified": 5e-5}  # s, as the open-loop replay (docs/replay.md)
DEFAULT_SETTLE = 0.5  # s held at the end pose after the motion


def check_run(
    settle: Any,
    cycles: Any,
    dt: Any,
    ends: tuple[np.ndarray, np.ndarray] | None = None,
    mechanism: Any = "complete",
) -> None:
    """Refuse a mechanism, a settle window, a number of cycles or a step :func:`execute` would
    refuse; ``ends``: the plan's (start, end) crank angles [rad], for ``cycles`` > 1.

    Raises:
        ProblemError: naming ``mechanism``, ``settle``, ``cycles`` or ``dt``.
    """
    if mechanism not in DEFAULT_DT:
        raise ProblemError("mechanism", mechanism, f"must be one of {', '.join(DEFAULT_DT)}")
    if isinstance(settle, bool) or not isinstance(settle, (int, float)) or not 0 <= settle <= 60:
        raise ProblemError("settle", settle, "must be in [0, 60] s")
    if isinstance(cycles, bool) or not isinstance(cycles, int) or not 1 <= cycles <= 1000:
        raise ProblemError("cycles", cycles, "must be an integer in [1, 1000]")
    if cycles > 1 and ends is not None and np.abs(ends[0] - ends[1]).max() > 1e-9:
        raise ProblemError(
            "cycles", cycles, "repeats only a cycle (a task that ends where it starts)"
        )
    if dt is not None and (
        isinstance(dt, bool) or not isinstance(dt, (int, float)) or not 0 < dt <= 1e-2
    ):
        raise ProblemError("dt", dt, "must be in (0, 0.01] s")


def execute(
    solution: Solution,
    control: str = "computed-torque",
    perturb: Mapping[str, Any] | Sequence[str] | None = None,
    *,
    mechanism: str = "complete",
    bandwidth: float = Controller.bandwidth,  # Hz
    damping: float = Controller.damping,  # -
    kp: Any = None,  # N m/rad, one number or three
    kd: Any = None,  # N m s/rad, one number or three
    control_rate: float = Controller.control_rate,  # Hz
    noise_deg: float = 0.0,  # deg
    seed: int = 0,
    dt: float | None = None,  # s
    settle: float = DEFAULT_SETTLE,  # s
    cycles: int = 1,
    keep_series: bool = True,
) -> Execution:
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
        keep_series: keep the step-by-step :class:`.execution_record.Series` (figures) in
            the result.

    Raises:
        ProblemError: naming the argument or the ``--perturb`` key that is invalid.
    """
    ctrl = Controller(
        control=control,
        bandwidth=bandwidth,
        damping=damping,
        kp=kp,
        kd=kd,
        control_rate=control_rate,
        noise_deg=noise_deg,
        seed=seed,
    )
    nominal, path = solution.problem, solution.path
    a0, a1 = path.states(np.array([0.0, path.total]))[0].T
    check_run(settle, cycles, dt, (a0, a1), mechanism)
    real, changes = perturbed(nominal, perturb)
    step = DEFAULT_DT[mechanism] if dt is None else dt
    steps = Steps.of(path, cycles, float(settle), step)
    h = steps.h
    ref = reference(path, steps.t, steps.motion)
    base, plan = feedforward(
        solution, ctrl.control, mechanism, reference(path, steps.middles, steps.motion)
    )
    g = gains(ctrl, nominal, ref[0][:, 0], mechanism)
    sim = mechanism_at_start(real, mechanism, step, h, ref[0][:, 0], ref[1][:, 0])
    trace = simulate(
        sim, base, ref, ctrl, g, SaturationLog(Saturation(real), h), drive_gain(nominal, real), h
    )
    return metrics(
        solution,
        ctrl,
        g,
        changes,
        mechanism,
        steps,
        ref,
        trace,
        plan,
        cycles,
        float(settle),
        real,
        keep_series,
    )
